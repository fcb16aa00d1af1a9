"""ConsJump: quadruped skill transitions for jumping through a narrow gate, on Newton and Warp."""

__version__ = "0.1.0"
