"""Base-frame quantities every other kernel needs: the base pose and velocities of world w, read from Newton's
generalised coordinates (free joint first: position, quaternion xyzw; then the 12 leg joints)."""

import warp as wp

COORDS_PER_WORLD = 19  # 7 free-joint coordinates + 12 joints
DOFS_PER_WORLD = 18  # 6 free-joint velocities (COM linear, angular; world frame) + 12 joints


@wp.func
def base_pos(joint_q: wp.array(dtype=float), w: int) -> wp.vec3:
    o = w * COORDS_PER_WORLD
    return wp.vec3(joint_q[o], joint_q[o + 1], joint_q[o + 2])


@wp.func
def base_quat(joint_q: wp.array(dtype=float), w: int) -> wp.quat:
    o = w * COORDS_PER_WORLD
    return wp.quat(joint_q[o + 3], joint_q[o + 4], joint_q[o + 5], joint_q[o + 6])


@wp.func
def base_lin_vel_world(joint_qd: wp.array(dtype=float), w: int) -> wp.vec3:
    o = w * DOFS_PER_WORLD
    return wp.vec3(joint_qd[o], joint_qd[o + 1], joint_qd[o + 2])


@wp.func
def base_ang_vel_world(joint_qd: wp.array(dtype=float), w: int) -> wp.vec3:
    o = w * DOFS_PER_WORLD
    return wp.vec3(joint_qd[o + 3], joint_qd[o + 4], joint_qd[o + 5])


@wp.func
def joint_pos(joint_q: wp.array(dtype=float), w: int, j: int) -> float:
    return joint_q[w * COORDS_PER_WORLD + 7 + j]


@wp.func
def joint_vel(joint_qd: wp.array(dtype=float), w: int, j: int) -> float:
    return joint_qd[w * DOFS_PER_WORLD + 6 + j]


@wp.func
def projected_gravity(q: wp.quat) -> wp.vec3:
    """Unit gravity direction in the base frame (0, 0, -1 when level)."""
    return wp.quat_rotate_inv(q, wp.vec3(0.0, 0.0, -1.0))


@wp.func
def base_heading(joint_q: wp.array(dtype=float), w: int) -> wp.vec3:
    """The base's forward axis (+x of the trunk) in the world frame."""
    return wp.quat_rotate(base_quat(joint_q, w), wp.vec3(1.0, 0.0, 0.0))
