"""Per-world math of the high-level gate task (10 Hz over the 50 Hz low level): gate sampling, the held command,
events checked after every low-level step (passage, collisions, fall, flight, clearance), the reward table, episode
ends and the observation o_H of SPEC eq. (8).

Episode state lives in one float array per world, `ep` (N, NUM_EP), so a reset is one masked copy and the eval
report reads the same columns (`EP_NAMES`). Times are in seconds, positions in the world frame; worlds share one
origin, the robot starts there facing +x and the gate plane is x = gate x.
"""

import warp as wp

from consjump.kernels.frames import (
    base_heading,
    base_lin_vel_world,
    base_pos,
    joint_vel,
)
from consjump.kernels.gate import (GATE_PARAMS, NUM_BARS, bar_centre_and_half_extents, gate_direction,
                                   yaw_alignment)
from consjump.kernels.observations import COMMAND as LOW_LEVEL_COMMAND, PROPRIO_DIM, write_proprioception

NUM_ACTIONS = 2  # (v_x_cmd, w_z_cmd)
# o_H's layout after the proprioception (w 3, g 3, q 12, qd 12, as the low level's): where each value starts.
YAW_ALIGNMENT = PROPRIO_DIM  # dphi_z
GATE_DIRECTION = YAW_ALIGNMENT + 1  # d_BG, 3
LAST_ACTION = GATE_DIRECTION + 3  # a_H_{t-1}: v_x, w_z
GATE_SIZE = LAST_ACTION + NUM_ACTIONS  # l_out, l_in
POLICY_DIM = GATE_SIZE + 2  # 38
CRITIC_DIM = POLICY_DIM + 3  # + base linear velocity (world frame): 41
# With GateEnvConfig.gate_distance_obs (our extension, off by default) o_H gains one value at this index, the
# distance base -> gate centre, and the critic's base velocity moves up by one.
GATE_DISTANCE = POLICY_DIM


def policy_dim(gate_distance_obs: bool) -> int:
    return POLICY_DIM + int(gate_distance_obs)


def critic_dim(gate_distance_obs: bool) -> int:
    return CRITIC_DIM + int(gate_distance_obs)


# Reward terms in buffer order (name, default weight); r = sum of weight * raw term.
REWARD_TERMS = (
    ("centre_tracking", 2.2),  # v_B . d_BG
    ("yaw_rectification", -0.15),  # dphi_z
    # sum over the 5 inner steps of (tau . qd)^2. SPEC's weight is -3e-5; we apply it to the mean of the inner steps
    # (-3e-5 / 5): with SPEC's weight on the sum the bound that carries the robot through costs ~22 per step against
    # ~2 of centre tracking, and no CPU run (up to 204 iterations) kept jumping; with the mean, passes rose from 2%
    # to 15-20% within 36 iterations (TRAINING.md). -3e-5 restores SPEC's figure.
    ("energy", -6.0e-6),
    ("action_limits", -8.0),  # sum over actions of max(0, a - max, min - a)
    # 1 on the high-level step of passage, else 0. Our addition (SPEC's table has no passage term): with SPEC's
    # terms alone a passage loses reward, since the bound that carries the robot through costs ~22 per step in
    # energy against ~2 of centre tracking (benchmarks/gate_reward_by_speed.py, shipped low level), so PPO learned
    # to walk at 1 m/s into the frame. The weight pays for a bound over the longest approach (6 m at 2 m/s, ~30
    # steps); with 300 the first passes (5% of episodes) were unlearnt for slower walking. 0.0: SPEC's table.
    ("passage", 1000.0),
    # 1 on the high-level step that ends the post-passage run with the frame cleared and no fall (the episode's
    # success), else 0. Our addition: paid at passage alone, the policy learnt to crash through the frame and fall
    # behind it (23% success of 1000 gates; 8 of 16 lateral trials passed and fell); paid only here, success was too
    # rare to keep the policy attempting (it stalled at the frame until the time limit in 62% of episodes,
    # TRAINING.md). 0.0: SPEC.
    ("landing", 1000.0),
    # onsets of robot-gate contact in this high-level step. Our addition: the frame is hard, and issue 5 asks for <= 0.3
    # collisions per episode; 10 per onset leaves a clean pass far ahead of a brushed one. 0.0: SPEC's table.
    ("gate_collisions", -10.0),
)
REWARD_NAMES = tuple(name for name, _ in REWARD_TERMS)
NUM_REWARDS = len(REWARD_TERMS)

# Episode columns (float). Flags are 0/1.
EP_NAMES = (
    "passed",  # base centre crossed the gate plane inside the inner square
    "cleared",  # after passage, the whole robot got past the frame's far face (frame_cleared)
    "missed",  # base centre crossed the gate plane outside the inner square
    "fell",  # low-level termination (fall or non-finite state)
    "timeout",  # episode length limit
    "collisions",  # onsets of robot-gate contact
    "contact_time",  # s with robot-gate contact
    "airborne_time",  # s, longest stretch with all feet in the air
    "take_off_distance",  # m, gate x minus base x where the flight that carried the base through began (NaN: none)
    "peak_speed",  # m/s, largest horizontal base speed
    "min_clearance",  # m, least distance of base centre and feet (less foot radius) to a bar; < 0: inside a bar
    "crossing_y",  # m, base centre at the gate plane relative to the gate centre (NaN: no crossing)
    "crossing_z",
    "time",  # s since the episode began
    "ended",  # the episode ends at the end of this high-level step
    # working state, not a statistic
    "in_contact",  # gate contact in the previous low-level step
    "air_run",  # s of the current all-feet-air stretch
    "air_start_x",  # base x when the current stretch began
    "since_passage",  # s since passage
    "passage_paid",  # the passage term has paid out in this episode
    "collisions_paid",  # collision onsets the gate_collisions term has charged
)
NUM_EP = len(EP_NAMES)
NUM_STATS = EP_NAMES.index("ended")
(PASSED, CLEARED, MISSED, FELL, TIMEOUT, COLLISIONS, CONTACT_TIME, AIRBORNE, TAKE_OFF, PEAK_SPEED, MIN_CLEARANCE,
 CROSS_Y, CROSS_Z, TIME, ENDED, IN_CONTACT, AIR_RUN, AIR_START_X, SINCE_PASSAGE, PASSAGE_PAID,
 COLLISIONS_PAID) = range(NUM_EP)
CLEARANCE_INIT = 1.0e3
# How far ahead (m, along x) a parked gate lies: out of any episode's reach. LowUnderGateEnv's plain worlds park theirs.
PARKED_GATE_SHIFT = 1.0e3


@wp.kernel
def sample_gates(
    done: wp.array(dtype=float),
    parked: wp.array(dtype=float),
    rng: wp.array(dtype=wp.uint32),
    centre_lo: wp.vec3,
    centre_hi: wp.vec3,
    l_out_range: wp.vec2,
    bar_width_range: wp.vec2,
    thickness_range: wp.vec2,
    gate_out: wp.array2d(dtype=float),
):
    """A uniform gate (SPEC ranges) for every done world; l_in = l_out - 2 * bar width. A parked world's gate is
    moved PARKED_GATE_SHIFT ahead, so that its size stays that of SPEC's gates."""
    w = wp.tid()
    if done[w] == 0.0:
        return
    s = rng[w]
    for i in range(3):
        gate_out[w, i] = centre_lo[i] + (centre_hi[i] - centre_lo[i]) * wp.randf(s)
    l_out = l_out_range[0] + (l_out_range[1] - l_out_range[0]) * wp.randf(s)
    bar = bar_width_range[0] + (bar_width_range[1] - bar_width_range[0]) * wp.randf(s)
    gate_out[w, 3] = l_out
    gate_out[w, 4] = l_out - 2.0 * bar
    gate_out[w, 5] = thickness_range[0] + (thickness_range[1] - thickness_range[0]) * wp.randf(s)
    gate_out[w, 0] += PARKED_GATE_SHIFT * parked[w]
    rng[w] = s


@wp.kernel
def begin_step(
    actions: wp.array2d(dtype=float),
    offset: wp.vec2,
    a_min: wp.vec2,
    a_max: wp.vec2,
    held: wp.array2d(dtype=float),
    limit_excess: wp.array(dtype=float),
    energy: wp.array(dtype=float),
):
    """Held command = action + offset, clipped to the limits (the low level knows no other range); the excess is
    penalised."""
    w = wp.tid()
    excess = float(0.0)
    for i in range(NUM_ACTIONS):
        a = actions[w, i] + offset[i]
        excess += wp.max(0.0, wp.max(a - a_max[i], a_min[i] - a))
        held[w, i] = wp.clamp(a, a_min[i], a_max[i])
    limit_excess[w] = excess
    energy[w] = 0.0


@wp.kernel
def hold_command(held: wp.array2d(dtype=float), parked: wp.array(dtype=float), commands: wp.array2d(dtype=float),
                 low_obs: wp.array2d(dtype=float), low_critic_obs: wp.array2d(dtype=float)):
    """Write (v_x, 0, w_z) into the low level's command and into its policy and critic observations' command, which
    were assembled at the end of the previous low-level step, possibly with an older command (the critic's first
    columns are the policy's). A world with a parked gate keeps the command the low level sampled for itself."""
    w = wp.tid()
    if parked[w] != 0.0:
        return
    commands[w, 0] = held[w, 0]
    commands[w, 1] = 0.0
    commands[w, 2] = held[w, 1]
    for i in range(3):
        low_obs[w, LOW_LEVEL_COMMAND + i] = commands[w, i]
        low_critic_obs[w, LOW_LEVEL_COMMAND + i] = commands[w, i]


@wp.kernel
def add_gate_contact_penalty(gate_contact_points: wp.array(dtype=int), non_finite: wp.array(dtype=int),
                             weight: float, reward: wp.array(dtype=float), contact_steps: wp.array(dtype=float)):
    """The low level's reward under the gate policy: weight (< 0) in every low-level step with robot-gate contact,
    counted into contact_steps (per episode, for the log). A world reset for a non-finite state keeps its zero."""
    w = wp.tid()
    if gate_contact_points[w] > 0 and non_finite[w] == 0:
        reward[w] += weight
        contact_steps[w] += 1.0


@wp.func
def ended_in_success(gate_ep_final: wp.array2d(dtype=float), w: int) -> float:
    """1 for a gate episode that ended in success (passage, the frame cleared, no fall or time limit:
    gate_env.succeeded), else 0."""
    return gate_ep_final[w, CLEARED] * (1.0 - gate_ep_final[w, FELL]) * (1.0 - gate_ep_final[w, TIMEOUT])


@wp.kernel
def add_gate_success_reward(gate_done: wp.array(dtype=float), gate_ep_final: wp.array2d(dtype=float),
                            weight: float, reward: wp.array(dtype=float)):
    """The low level's reward under the gate policy: weight (>= 0) in the step whose gate episode ends in success,
    so that landing is paid for itself and not only through the bootstrapped value a fall forfeits."""
    w = wp.tid()
    if gate_done[w] != 0.0:
        reward[w] += weight * ended_in_success(gate_ep_final, w)


@wp.kernel
def merge_gate_episode_ends(gate_done: wp.array(dtype=float), gate_ep_final: wp.array2d(dtype=float),
                            parked: wp.array(dtype=float), low_terminated: wp.array(dtype=float),
                            success_is_terminal: int, done: wp.array(dtype=float), time_out: wp.array(dtype=float)):
    """The low level's episode ends under the gate policy, at the end of a high-level step: done and time_out hold
    its own (a fall terminates); an ended gate episode ends it too. One that reached the time limit is a failure of
    the low level as well, a termination (it stayed at the frame or came too slowly; bootstrapped, it taught the low
    level to stay against the frame, TRAINING.md session 43); passage with run-out and a miss end it as a time-out,
    unless the robot fell in this very step. With success_is_terminal (a success reward is paid in that step) a
    success terminates: rsl_rl bootstraps a time-out with gamma * V of the state before it, whose value counts the
    reward paid there, so each success raised its own target (the shipped low level's critic: V 490 at a success's
    last step, where the return was 99.6; TRAINING.md session 52). With a parked gate the time limit is only a
    time-out: there was no gate to be late for."""
    w = wp.tid()
    if gate_done[w] != 0.0:
        done[w] = 1.0
        if success_is_terminal != 0 and ended_in_success(gate_ep_final, w) != 0.0:
            return
        if low_terminated[w] == 0.0 and (gate_ep_final[w, TIMEOUT] == 0.0 or parked[w] != 0.0):
            time_out[w] = 1.0


@wp.func
def box_distance(p: wp.vec3, c: wp.vec3, h: wp.vec3) -> float:
    """Signed distance of point p to an axis-aligned box (centre c, half extents h); negative inside."""
    q = wp.vec3(wp.abs(p[0] - c[0]) - h[0], wp.abs(p[1] - c[1]) - h[1], wp.abs(p[2] - c[2]) - h[2])
    outside = wp.length(wp.vec3(wp.max(q[0], 0.0), wp.max(q[1], 0.0), wp.max(q[2], 0.0)))
    inside = wp.min(wp.max(q[0], wp.max(q[1], q[2])), 0.0)
    return outside + inside


@wp.func
def frame_distance(gate: wp.array2d(dtype=float), w: int, p: wp.vec3) -> float:
    """Signed distance of p to the nearest of world w's four bars (the opening is not a bar: a point in it is as
    far as the nearest bar edge); CLEARANCE_INIT caps it, the value min_clearance starts an episode with."""
    d = float(CLEARANCE_INIT)
    for bar in range(NUM_BARS):
        c, h = bar_centre_and_half_extents(gate, w, bar)
        d = wp.min(d, box_distance(p, c, h))
    return d


@wp.func
def frame_cleared(joint_q: wp.array(dtype=float), foot_pos_world: wp.array2d(dtype=wp.vec3), foot_radius: float,
                  trunk_half_length: float, gate: wp.array2d(dtype=float), w: int) -> bool:
    """The whole robot is past the frame's far face (gate x + thickness / 2): the trunk's rear end and every foot,
    less its radius. Passage alone (the base centre through the opening) also counted a robot that stopped with its
    front half through and its rear legs behind the lower bar, as the shipped pair did in 94% of its successes
    (TRAINING.md, session 56); the legs lie between the trunk's rear end and the feet, so these points suffice."""
    far = gate[w, 0] + 0.5 * gate[w, 5]
    rear = base_pos(joint_q, w) - trunk_half_length * base_heading(joint_q, w)
    behind = int(0)
    if rear[0] <= far:
        behind = 1
    for k in range(4):
        if foot_pos_world[w, k][0] - foot_radius <= far:
            behind = 1
    return behind == 0


@wp.kernel
def inner_step_events(
    joint_q: wp.array(dtype=float),
    joint_qd: wp.array(dtype=float),
    torques: wp.array2d(dtype=float),
    low_terminated: wp.array(dtype=float),
    gate_contact_points: wp.array(dtype=int),
    all_feet_air: wp.array(dtype=float),
    foot_pos_world: wp.array2d(dtype=wp.vec3),
    foot_radius: float,
    trunk_half_length: float,
    gate: wp.array2d(dtype=float),
    control_dt: float,
    post_passage_s: float,
    end_on_miss: int,
    prev_pos: wp.array(dtype=wp.vec3),
    energy: wp.array(dtype=float),
    ep: wp.array2d(dtype=float),
):
    """Events of one low-level step. Once the episode is marked ended, later inner steps of the same high-level
    step change nothing (the low level may already have reset a fallen world in its graph)."""
    w = wp.tid()
    if ep[w, ENDED] != 0.0:
        return
    if low_terminated[w] != 0.0:
        ep[w, FELL] = 1.0
        ep[w, ENDED] = 1.0
        return
    p = base_pos(joint_q, w)
    v = base_lin_vel_world(joint_qd, w)
    power = float(0.0)
    for j in range(12):
        power += torques[w, j] * joint_vel(joint_qd, w, j)
    energy[w] += power * power
    ep[w, TIME] += control_dt
    ep[w, PEAK_SPEED] = wp.max(ep[w, PEAK_SPEED], wp.sqrt(v[0] * v[0] + v[1] * v[1]))

    contact = gate_contact_points[w] > 0
    if contact:
        if ep[w, IN_CONTACT] == 0.0:
            ep[w, COLLISIONS] += 1.0
        ep[w, CONTACT_TIME] += control_dt
        ep[w, IN_CONTACT] = 1.0
    else:
        ep[w, IN_CONTACT] = 0.0

    if all_feet_air[w] != 0.0:
        if ep[w, AIR_RUN] == 0.0:
            ep[w, AIR_START_X] = prev_pos[w][0]
        ep[w, AIR_RUN] += control_dt
        ep[w, AIRBORNE] = wp.max(ep[w, AIRBORNE], ep[w, AIR_RUN])
    else:
        ep[w, AIR_RUN] = 0.0

    clearance = frame_distance(gate, w, p)
    for k in range(4):
        clearance = wp.min(clearance, frame_distance(gate, w, foot_pos_world[w, k]) - foot_radius)
    ep[w, MIN_CLEARANCE] = wp.min(ep[w, MIN_CLEARANCE], clearance)

    gx = gate[w, 0]
    p0 = prev_pos[w]
    if ep[w, PASSED] == 0.0 and p0[0] < gx and p[0] >= gx:
        t = (gx - p0[0]) / (p[0] - p0[0])
        dy = p0[1] + t * (p[1] - p0[1]) - gate[w, 1]
        dz = p0[2] + t * (p[2] - p0[2]) - gate[w, 2]
        ep[w, CROSS_Y] = dy
        ep[w, CROSS_Z] = dz
        half_in = 0.5 * gate[w, 4]
        if wp.abs(dy) < half_in and wp.abs(dz) < half_in:
            ep[w, PASSED] = 1.0
            ep[w, MISSED] = 0.0
            if ep[w, AIR_RUN] > 0.0:
                ep[w, TAKE_OFF] = gx - ep[w, AIR_START_X]
        else:
            ep[w, MISSED] = 1.0
            if end_on_miss != 0:
                ep[w, ENDED] = 1.0
    elif ep[w, PASSED] != 0.0:
        ep[w, SINCE_PASSAGE] += control_dt
        if ep[w, CLEARED] == 0.0 and frame_cleared(joint_q, foot_pos_world, foot_radius, trunk_half_length, gate, w):
            ep[w, CLEARED] = 1.0  # it stays set: a robot that cleared the frame has traversed it
        if ep[w, SINCE_PASSAGE] >= post_passage_s - 0.5 * control_dt:
            ep[w, ENDED] = 1.0
    prev_pos[w] = p


@wp.func
def reward_direction(joint_q: wp.array(dtype=float), gate: wp.array2d(dtype=float), w: int, passed: float) -> wp.vec3:
    """d_BG before passage; after it the gate's forward normal +x, so running on past the gate is not penalised
    for leaving the gate behind (our choice: the paper only says the robot lands and keeps running)."""
    if passed != 0.0:
        return wp.vec3(1.0, 0.0, 0.0)
    return gate_direction(joint_q, gate, w)


@wp.kernel
def end_step(
    joint_q: wp.array(dtype=float),
    joint_qd: wp.array(dtype=float),
    gate: wp.array2d(dtype=float),
    actions: wp.array2d(dtype=float),
    energy: wp.array(dtype=float),
    limit_excess: wp.array(dtype=float),
    weights: wp.array(dtype=float),
    reward_scale: float,
    max_episode_length: int,
    episode_length: wp.array(dtype=int),
    ep: wp.array2d(dtype=float),
    last_actions: wp.array2d(dtype=float),
    terms: wp.array2d(dtype=float),
    reward: wp.array(dtype=float),
    episode_sums: wp.array2d(dtype=float),
    terminated: wp.array(dtype=float),
    truncated: wp.array(dtype=float),
    done: wp.array(dtype=float),
):
    """Reward table of SPEC on the state after the inner steps, then episode ends. Every end event terminates: a
    fall, a miss, and the post-passage run, which completes the task; only the length limit truncates (the critic
    bootstraps through it). The success end must not truncate: rsl_rl bootstraps a time-out with gamma * V of the
    state before it, which already counts the landing term paid on that step, so each success raised the critic's
    target by its own value (session 10's gate critic predicted ~17,000 against Monte Carlo returns of ~1,000,
    TRAINING.md, session 14). The reward PPO sees is reward_scale x the sum of the weighted terms; the terms and
    their episode sums stay in the table's units."""
    w = wp.tid()
    d = reward_direction(joint_q, gate, w, ep[w, PASSED])
    v = base_lin_vel_world(joint_qd, w)
    heading = base_heading(joint_q, w)
    passage = float(0.0)
    if ep[w, PASSED] != 0.0 and ep[w, PASSAGE_PAID] == 0.0:
        passage = 1.0
        ep[w, PASSAGE_PAID] = 1.0
    landing = float(0.0)
    if ep[w, CLEARED] != 0.0 and ep[w, ENDED] != 0.0 and ep[w, FELL] == 0.0:
        landing = 1.0  # the episode ends on this step, so this pays once
    collisions = ep[w, COLLISIONS] - ep[w, COLLISIONS_PAID]
    ep[w, COLLISIONS_PAID] = ep[w, COLLISIONS]
    raw = wp.vector(wp.dot(v, d), yaw_alignment(d, v, heading), energy[w], limit_excess[w], passage, landing,
                    collisions, length=NUM_REWARDS, dtype=float)
    r = float(0.0)
    for i in range(NUM_REWARDS):
        t = weights[i] * raw[i]
        terms[w, i] = t
        episode_sums[w, i] += t
        r += t
    if not wp.isfinite(r):
        r = 0.0
    reward[w] = reward_scale * r
    for i in range(NUM_ACTIONS):
        last_actions[w, i] = actions[w, i]
    episode_length[w] += 1
    term = ep[w, ENDED] != 0.0
    trunc = not term and episode_length[w] >= max_episode_length
    if trunc:
        ep[w, TIMEOUT] = 1.0
    terminated[w] = wp.where(term, 1.0, 0.0)
    truncated[w] = wp.where(trunc, 1.0, 0.0)
    done[w] = wp.where(term or trunc, 1.0, 0.0)


@wp.kernel
def reset_episodes(
    done: wp.array(dtype=float),
    joint_q: wp.array(dtype=float),
    nan: float,
    ep: wp.array2d(dtype=float),
    ep_final: wp.array2d(dtype=float),
    episode_sums: wp.array2d(dtype=float),
    episode_sums_final: wp.array2d(dtype=float),
    episode_length: wp.array(dtype=int),
    last_actions: wp.array2d(dtype=float),
    prev_pos: wp.array(dtype=wp.vec3),
    shift_pending: wp.array(dtype=float),
):
    """Keep the ended episode's statistics in *_final, then start a new one from the (already reset) robot."""
    w = wp.tid()
    if done[w] == 0.0:
        return
    for i in range(NUM_EP):
        ep_final[w, i] = ep[w, i]
        ep[w, i] = 0.0
    ep[w, TAKE_OFF] = nan
    ep[w, CROSS_Y] = nan
    ep[w, CROSS_Z] = nan
    ep[w, MIN_CLEARANCE] = CLEARANCE_INIT
    for i in range(NUM_REWARDS):
        episode_sums_final[w, i] = episode_sums[w, i]
        episode_sums[w, i] = 0.0
    for i in range(NUM_ACTIONS):
        last_actions[w, i] = 0.0
    episode_length[w] = 0
    prev_pos[w] = base_pos(joint_q, w)
    shift_pending[w] = 0.0


@wp.kernel
def high_level_observations(
    joint_q: wp.array(dtype=float),
    joint_qd: wp.array(dtype=float),
    nominal_q: wp.array(dtype=float),
    gate: wp.array2d(dtype=float),
    last_actions: wp.array2d(dtype=float),
    gate_distance_obs: int,
    policy_obs: wp.array2d(dtype=float),
    critic_obs: wp.array2d(dtype=float),
):
    """o_H (SPEC eq. 8): w and g in the base frame and q - q_nominal, qd as the low level sees them; d_BG (unit,
    world frame), dphi_z, a_H_{t-1} (raw), l_out, l_in; then, if gate_distance_obs, the distance to the gate centre.
    The critic adds the base linear velocity (world frame)."""
    w = wp.tid()
    write_proprioception(joint_q, joint_qd, nominal_q, policy_obs, w)
    v = base_lin_vel_world(joint_qd, w)
    d = gate_direction(joint_q, gate, w)
    for i in range(3):
        policy_obs[w, GATE_DIRECTION + i] = d[i]
    policy_obs[w, YAW_ALIGNMENT] = yaw_alignment(d, v, base_heading(joint_q, w))
    for i in range(NUM_ACTIONS):
        policy_obs[w, LAST_ACTION + i] = last_actions[w, i]
    policy_obs[w, GATE_SIZE] = gate[w, 3]
    policy_obs[w, GATE_SIZE + 1] = gate[w, 4]
    n = POLICY_DIM
    if gate_distance_obs != 0:
        policy_obs[w, GATE_DISTANCE] = wp.length(wp.vec3(gate[w, 0], gate[w, 1], gate[w, 2]) - base_pos(joint_q, w))
        n = POLICY_DIM + 1
    for i in range(n):
        critic_obs[w, i] = policy_obs[w, i]
    for i in range(3):
        critic_obs[w, n + i] = v[i]


@wp.kernel
def trigger_gate_shift(
    joint_q: wp.array(dtype=float),
    gate: wp.array2d(dtype=float),
    trigger_distance: wp.array(dtype=float),
    shift_y: wp.array(dtype=float),
    pending: wp.array(dtype=float),
    gate_out: wp.array2d(dtype=float),
    mask: wp.array(dtype=float),
):
    """Moving-gate trials: once the base is within trigger_distance (along x) of a pending gate, move it sideways."""
    w = wp.tid()
    mask[w] = 0.0
    if pending[w] == 0.0 or gate[w, 0] - base_pos(joint_q, w)[0] > trigger_distance[w]:
        return
    for i in range(GATE_PARAMS):
        gate_out[w, i] = gate[w, i]
    gate_out[w, 1] = gate[w, 1] + shift_y[w]
    pending[w] = 0.0
    mask[w] = 1.0
