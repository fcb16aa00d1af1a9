"""`python -m consjump.motions validate` etc."""

import sys

from consjump.motions.cli import main

sys.exit(main())
