"""Low-level reward terms (SPEC): each is a named, weighted column of a (num_envs, num_terms) buffer.

r = ratio_task * (sum of task terms) + ratio_reg * (sum of regularisation terms); the style term of AMP is added
by the trainer (training.amp), because the discriminator lives in torch.
"""

import warp as wp

from consjump.kernels.frames import base_ang_vel_world, base_lin_vel_world, base_pos, base_quat, joint_vel

TASK = 0
REGULARISATION = 1
# (name, group, default weight) in buffer order.
TERMS = (
    ("track_lin_vel_xy", TASK, 1.0),  # exp(-4 |v_cmd_xy - v_xy|^2)
    ("track_ang_vel_z", TASK, 0.5),  # exp(-4 (w_cmd_z - w_z)^2)
    ("feet_air_height", TASK, 2.4),  # m_air * sum_i h_foot_i * ramp(commanded v_x) [* track_lin_vel_xy's kernel]
    ("flight_base_height", TASK, 0.0),  # m_air * max(z_base - floor, 0) * ramp(commanded v_x) [* track_lin's kernel]
    ("flight_duration", TASK, 0.0),  # at touchdown: max(T_flight - floor, 0) * ramp(command v_x) [* track_lin's kernel]
    ("gait_pace", TASK, 0.5),  # (lateral - diagonal contact agreement) * (1 - ramp(commanded v_x)), v_x command > 0
    ("torques", REGULARISATION, -1.0e-5),  # ||tau||^2
    ("action_rate", REGULARISATION, -0.01),  # ||a_t - a_{t-1}||^2
    ("joint_acc", REGULARISATION, -2.5e-7),  # ||qdd||^2
)
# flight_base_height is not SPEC's (weight 0 is SPEC's reward): feet_air_height pays the sum of the foot heights, which
# a policy earns by folding its legs up under a body that barely rises (TRAINING.md, session 7), while the gate needs
# a longer flight (~0.44 s in the paper, 0.35 s ours). In flight the base follows its ballistic arc, so its height
# can only be bought at take-off, and the term's sum over one flight grows with the flight's length and apex. With
# floor = 0 a flight's pay is nearly its length times the take-off height, so two short hops earn what one long leap
# does; a floor near the take-off height pays the rise above it, which grows with the square of the flight's length.
# flight_duration is not SPEC's either: paid once per flight, at the step that ends it, for the flight's length above a
# floor (rewards.flight_time_floor). Each term above pays every airborne step, so a bound that flies more often earns
# what one long leap does; above a floor near the bound's flights, fewer and longer flights earn more per second (the
# bound's 0.31 s flights every 0.45 s against the paper's ~0.44 s ones: TRAINING.md, session 50).
TERM_NAMES = tuple(t[0] for t in TERMS)
NUM_TERMS = wp.constant(len(TERMS))


@wp.func
def air_command_ramp(v_cmd: float, lo: float, hi: float) -> float:
    """0 at commanded v_x <= lo, 1 at >= hi, linear between: the flight reward pays only where SPEC expects a
    running jump (1.42 .. 2.40 m/s), so it cannot buy hopping at pace speeds. lo = hi = 0 is SPEC's ungated term."""
    if v_cmd >= hi:
        return 1.0
    if v_cmd <= lo:
        return 0.0
    return (v_cmd - lo) / (hi - lo)


@wp.func
def pace_coupling(c_fl: float, c_fr: float, c_rl: float, c_rr: float) -> float:
    """Half the lateral pairs' (FL-RL, FR-RR) contact agreement minus half the diagonal pairs' (FL-RR, FR-RL): +1 in
    a pace, -1 in a trot, 0 in a bound, a pronk or a stand. Not SPEC's: its style reward alone left a slow bound
    where the issue asks for a pace (TRAINING.md, session 9), so this term names the gait the pace clips show."""
    lateral = (1.0 - wp.abs(c_fl - c_rl)) + (1.0 - wp.abs(c_fr - c_rr))
    diagonal = (1.0 - wp.abs(c_fl - c_rr)) + (1.0 - wp.abs(c_fr - c_rl))
    return 0.5 * (lateral - diagonal)


@wp.kernel
def low_level_rewards(
    joint_q: wp.array(dtype=float),
    joint_qd: wp.array(dtype=float),
    joint_qd_prev: wp.array2d(dtype=float),
    commands: wp.array2d(dtype=float),
    foot_height: wp.array2d(dtype=float),
    foot_contact: wp.array2d(dtype=float),
    all_feet_air: wp.array(dtype=float),
    torques: wp.array2d(dtype=float),
    actions: wp.array2d(dtype=float),
    last_actions: wp.array2d(dtype=float),
    control_dt: float,
    tracking_sharpness: float,
    air_ramp_lo: float,
    air_ramp_hi: float,
    air_gated_by_tracking: int,
    flight_floor: float,
    flight_time_floor: float,
    flight_timer: wp.array(dtype=float),
    weights: wp.array(dtype=float),
    groups: wp.array(dtype=int),
    task_ratio: float,
    reg_ratio: float,
    terms: wp.array2d(dtype=float),
    reward: wp.array(dtype=float),
    episode_sums: wp.array2d(dtype=float),
):
    w = wp.tid()
    q = base_quat(joint_q, w)
    v = wp.quat_rotate_inv(q, base_lin_vel_world(joint_qd, w))
    om = wp.quat_rotate_inv(q, base_ang_vel_world(joint_qd, w))
    ex = commands[w, 0] - v[0]
    ey = commands[w, 1] - v[1]
    ez = commands[w, 2] - om[2]
    heights = float(0.0)
    for k in range(4):
        heights += foot_height[w, k]
    tau2 = float(0.0)
    rate2 = float(0.0)
    acc2 = float(0.0)
    for j in range(12):
        tau2 += torques[w, j] * torques[w, j]
        d = actions[w, j] - last_actions[w, j]
        rate2 += d * d
        acc = (joint_vel(joint_qd, w, j) - joint_qd_prev[w, j]) / control_dt
        acc2 += acc * acc
    track_lin = wp.exp(-tracking_sharpness * (ex * ex + ey * ey))
    fast = air_command_ramp(commands[w, 0], air_ramp_lo, air_ramp_hi)
    flight_paid = fast  # what a flight term pays at this command and tracking
    if air_gated_by_tracking != 0:
        flight_paid *= track_lin
    flight = all_feet_air[w] * flight_paid
    landed = float(0.0)  # the length above the floor of a flight that ended at this step
    if all_feet_air[w] != 0.0:
        flight_timer[w] = flight_timer[w] + control_dt
    else:
        landed = wp.max(flight_timer[w] - flight_time_floor, 0.0)
        flight_timer[w] = 0.0
    pace = float(0.0)
    if commands[w, 0] > 0.0:
        pace = (1.0 - fast) * pace_coupling(foot_contact[w, 0], foot_contact[w, 1], foot_contact[w, 2],
                                            foot_contact[w, 3])
    raw = wp.vector(
        track_lin,
        wp.exp(-tracking_sharpness * ez * ez),
        flight * heights,
        flight * wp.max(base_pos(joint_q, w)[2] - flight_floor, 0.0),
        flight_paid * landed,
        pace,
        tau2,
        rate2,
        acc2,
        length=NUM_TERMS,
        dtype=float,
    )
    task = float(0.0)
    reg = float(0.0)
    for i in range(NUM_TERMS):
        t = weights[i] * raw[i]
        terms[w, i] = t
        episode_sums[w, i] += t
        if groups[i] == TASK:
            task += t
        else:
            reg += t
    reward[w] = task_ratio * task + reg_ratio * reg
