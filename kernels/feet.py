"""Foot positions in the world and the base frame, and foot heights above the (flat) ground."""

import warp as wp

from consjump.kernels.frames import base_pos, base_quat


@wp.kernel
def foot_kinematics(
    joint_q: wp.array(dtype=float),
    body_q: wp.array(dtype=wp.transform),
    foot_body_local: wp.array(dtype=int),
    bodies_per_world: int,
    foot_radius: float,
    foot_pos_world: wp.array2d(dtype=wp.vec3),
    foot_pos_base: wp.array2d(dtype=wp.vec3),
    foot_height: wp.array2d(dtype=float),
):
    w, k = wp.tid()
    p = wp.transform_get_translation(body_q[w * bodies_per_world + foot_body_local[k]])
    foot_pos_world[w, k] = p
    foot_pos_base[w, k] = wp.quat_rotate_inv(base_quat(joint_q, w), p - base_pos(joint_q, w))
    foot_height[w, k] = p[2] - foot_radius
