"""Layout of the AMP state s that the discriminator sees (the pair (s, s') is its input).

Shared by the env's Warp kernel, the motion library's samplers and AMPPPO, so the three agree by construction.
Order (43 values): joint angles (12), foot positions in the base frame (4 x 3), base linear velocity in the base
frame (3), base angular velocity in the base frame (3), joint velocities (12), base height above ground (1).
"""

JOINT_POS = slice(0, 12)
FOOT_POS_BASE = slice(12, 24)
BASE_LIN_VEL = slice(24, 27)
BASE_ANG_VEL = slice(27, 30)
JOINT_VEL = slice(30, 42)
BASE_HEIGHT = slice(42, 43)
DIM = 43
