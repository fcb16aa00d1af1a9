"""Analytic actuator: PD to q_nominal + scale * action with per-joint motor strength, calibration offset, a
latency of whole substeps, and the motor torque limits. Runs once per physics substep, writing joint_f."""

import warp as wp

from consjump.kernels.frames import DOFS_PER_WORLD, joint_pos, joint_vel


@wp.kernel
def latch_targets(
    actions: wp.array2d(dtype=float),
    nominal_q: wp.array(dtype=float),
    action_scale: float,
    target_prev: wp.array2d(dtype=float),
    target_new: wp.array2d(dtype=float),
):
    """Shift the newest joint target into target_prev and latch the policy's action as the new target."""
    w, j = wp.tid()
    target_prev[w, j] = target_new[w, j]
    target_new[w, j] = nominal_q[j] + action_scale * actions[w, j]


@wp.kernel
def pd_torques(
    joint_q: wp.array(dtype=float),
    joint_qd: wp.array(dtype=float),
    target_prev: wp.array2d(dtype=float),
    target_new: wp.array2d(dtype=float),
    delay_substeps: wp.array(dtype=int),
    substep: int,
    kp: float,
    kd: float,
    motor_strength: wp.array2d(dtype=float),
    motor_offset: wp.array2d(dtype=float),
    torque_limit: wp.array(dtype=float),
    torques: wp.array2d(dtype=float),
    joint_f: wp.array(dtype=float),
):
    """A world with latency d substeps still sees the previous target during the first d substeps of a step."""
    w, j = wp.tid()
    target = target_new[w, j]
    if substep < delay_substeps[w]:
        target = target_prev[w, j]
    err = target + motor_offset[w, j] - joint_pos(joint_q, w, j)
    tau = motor_strength[w, j] * (kp * err - kd * joint_vel(joint_qd, w, j))
    lim = torque_limit[j]
    tau = wp.clamp(tau, -lim, lim)
    torques[w, j] = tau
    joint_f[w * DOFS_PER_WORLD + 6 + j] = tau
