"""Observation assembly for the low-level policy, its critic and the AMP discriminator.

Policy (45): base angular velocity (3, base frame), projected gravity (3), q - q_nominal (12), qd (12),
last action (12), command (v_x, v_y, w_z). Critic (48): the policy's 45 + base linear velocity (3, base frame).
AMP state (43): see consjump.amp_state.
"""

import warp as wp

from consjump import amp_state as amp_layout
from consjump.kernels.frames import (
    base_ang_vel_world,
    base_lin_vel_world,
    base_pos,
    base_quat,
    joint_pos,
    joint_vel,
    projected_gravity,
)

# Where each term starts. Proprioception comes first in both levels' observations.
BASE_ANG_VEL = 0  # 3, base frame
GRAVITY = BASE_ANG_VEL + 3  # 3, projected
JOINT_POS = GRAVITY + 3  # 12, q - q_nominal
JOINT_VEL = JOINT_POS + 12  # 12
PROPRIO_DIM = JOINT_VEL + 12  # 30
LAST_ACTIONS = PROPRIO_DIM  # 12
COMMAND = LAST_ACTIONS + 12  # v_x, v_y, w_z
POLICY_DIM = COMMAND + 3  # 45
BASE_LIN_VEL = POLICY_DIM  # 3, base frame, the critic's only
CRITIC_DIM = BASE_LIN_VEL + 3  # 48

# consjump.amp_state's layout as the first index of each term, the form a kernel can index with.
AMP_JOINT_POS = amp_layout.JOINT_POS.start
AMP_FOOT_POS_BASE = amp_layout.FOOT_POS_BASE.start
AMP_BASE_LIN_VEL = amp_layout.BASE_LIN_VEL.start
AMP_BASE_ANG_VEL = amp_layout.BASE_ANG_VEL.start
AMP_JOINT_VEL = amp_layout.JOINT_VEL.start
AMP_BASE_HEIGHT = amp_layout.BASE_HEIGHT.start


@wp.func
def write_proprioception(
    joint_q: wp.array(dtype=float),
    joint_qd: wp.array(dtype=float),
    nominal_q: wp.array(dtype=float),
    obs: wp.array2d(dtype=float),
    w: int,
):
    """obs[w, 0:PROPRIO_DIM] = base angular velocity (base frame), projected gravity, q - q_nominal, qd: the
    proprioception both levels observe, in the same order."""
    q = base_quat(joint_q, w)
    ang = wp.quat_rotate_inv(q, base_ang_vel_world(joint_qd, w))
    g = projected_gravity(q)
    for i in range(3):
        obs[w, BASE_ANG_VEL + i] = ang[i]
        obs[w, GRAVITY + i] = g[i]
    for j in range(12):
        obs[w, JOINT_POS + j] = joint_pos(joint_q, w, j) - nominal_q[j]
        obs[w, JOINT_VEL + j] = joint_vel(joint_qd, w, j)


@wp.kernel
def low_level_observations(
    joint_q: wp.array(dtype=float),
    joint_qd: wp.array(dtype=float),
    nominal_q: wp.array(dtype=float),
    last_actions: wp.array2d(dtype=float),
    commands: wp.array2d(dtype=float),
    policy_obs: wp.array2d(dtype=float),
    critic_obs: wp.array2d(dtype=float),
):
    w = wp.tid()
    write_proprioception(joint_q, joint_qd, nominal_q, policy_obs, w)
    lin = wp.quat_rotate_inv(base_quat(joint_q, w), base_lin_vel_world(joint_qd, w))
    for i in range(3):
        policy_obs[w, COMMAND + i] = commands[w, i]
    for j in range(12):
        policy_obs[w, LAST_ACTIONS + j] = last_actions[w, j]
    for i in range(POLICY_DIM):
        critic_obs[w, i] = policy_obs[w, i]
    for i in range(3):
        critic_obs[w, BASE_LIN_VEL + i] = lin[i]


@wp.kernel
def amp_state(
    joint_q: wp.array(dtype=float),
    joint_qd: wp.array(dtype=float),
    foot_pos_base: wp.array2d(dtype=wp.vec3),
    out: wp.array2d(dtype=float),
):
    w = wp.tid()
    q = base_quat(joint_q, w)
    lin = wp.quat_rotate_inv(q, base_lin_vel_world(joint_qd, w))
    ang = wp.quat_rotate_inv(q, base_ang_vel_world(joint_qd, w))
    for j in range(12):
        out[w, AMP_JOINT_POS + j] = joint_pos(joint_q, w, j)
        out[w, AMP_JOINT_VEL + j] = joint_vel(joint_qd, w, j)
    for k in range(4):
        p = foot_pos_base[w, k]
        for i in range(3):
            out[w, AMP_FOOT_POS_BASE + 3 * k + i] = p[i]
    for i in range(3):
        out[w, AMP_BASE_LIN_VEL + i] = lin[i]
        out[w, AMP_BASE_ANG_VEL + i] = ang[i]
    out[w, AMP_BASE_HEIGHT] = base_pos(joint_q, w)[2]
