import sys

from consjump.cli import main

sys.exit(main())
