"""Every Warp kernel of the env against an independent numpy reference on random batched states (CPU)."""

import numpy as np
import pytest
import warp as wp

from consjump.kernels import actuator, contacts as ck, gate, observations, resets, rewards, terminations
from consjump.scenes import aliengo
from tests.kernel_calls import arr
from tests.reference import motor_clip, quat_to_matrix, random_states, roll_pitch, rotate_inv

N = 64
DEV = "cpu"
MOTOR_LIMITS = np.stack([aliengo.TORQUE_LIMITS, aliengo.VELOCITY_LIMITS], 1).astype(np.float32)


@pytest.fixture
def rng():
    return np.random.default_rng(0)


def test_pd_torques_with_latency_and_torque_speed_limits_match_numpy(rng):
    q, qd = random_states(rng, N)
    qd[:, 6:] *= 12.0  # joint speeds up to and past the no-load speeds (16-20 rad/s)
    prev = rng.uniform(-1, 1, (N, 12)).astype(np.float32)
    new = rng.uniform(-1, 1, (N, 12)).astype(np.float32)
    delay = rng.integers(0, 5, N).astype(np.int32)
    strength = rng.uniform(0.9, 1.1, (N, 12)).astype(np.float32)
    offset = rng.uniform(-0.02, 0.02, (N, 12)).astype(np.float32)
    kp, kd = 40.0, 1.0
    for substep in range(4):
        torques = wp.zeros((N, 12), dtype=float, device=DEV)
        joint_f = wp.zeros(N * 18, dtype=float, device=DEV)
        wp.launch(actuator.pd_torques, (N, 12), [
            arr(q.ravel()), arr(qd.ravel()), arr(prev), arr(new), arr(delay, int), substep, kp, kd, arr(strength),
            arr(offset), arr(MOTOR_LIMITS, wp.vec2), torques, joint_f], device=DEV)
        target = np.where((substep < delay)[:, None], prev, new)
        ref = strength * (kp * (target + offset - q[:, 7:]) - kd * qd[:, 6:])
        ref = motor_clip(ref, qd[:, 6:])
        np.testing.assert_allclose(torques.numpy(), ref, rtol=1e-5, atol=1e-4)
        jf = joint_f.numpy().reshape(N, 18)
        np.testing.assert_allclose(jf[:, 6:], ref, rtol=1e-5, atol=1e-4)
        assert np.all(jf[:, :6] == 0.0)
    lo, hi = aliengo.motor_torque_bounds(qd[:, 6:])
    assert (np.abs(ref) == aliengo.TORQUE_LIMITS).any(), "the peak-torque clip was never exercised"
    at_speed_bound = ((ref == hi) & (hi < aliengo.TORQUE_LIMITS)) | ((ref == lo) & (lo > -aliengo.TORQUE_LIMITS))
    assert at_speed_bound.any(), "the torque-speed line was never exercised"


def test_motor_torque_bounds_on_the_dc_line_analytically():
    """The numpy line the torque tests clip with: peak torque at rest, no driving torque at the no-load speed
    (braking keeps the peak), half the peak at half of it, and the scale moves the no-load speed."""
    peak, v0 = aliengo.TORQUE_LIMITS, aliengo.VELOCITY_LIMITS
    speeds = np.stack([0 * v0, v0, -v0, 0.5 * v0, 2 * v0])
    lo, hi = aliengo.motor_torque_bounds(speeds)
    np.testing.assert_allclose(hi, [peak, 0 * peak, peak, 0.5 * peak, 0 * peak])
    np.testing.assert_allclose(lo, [-peak, -peak, 0 * peak, -peak, -peak])
    lo, hi = aliengo.motor_torque_bounds(v0[None], no_load_speed_scale=2.0)
    np.testing.assert_allclose(hi[0], 0.5 * peak)
    np.testing.assert_allclose(lo[0], -peak)


def test_on_torque_line_marks_torques_at_the_bound_in_its_direction():
    peak, v0 = aliengo.TORQUE_LIMITS, aliengo.VELOCITY_LIMITS
    qd = np.stack([0 * v0, 0.5 * v0, 0.5 * v0, 0.5 * v0, v0])
    tau = np.stack([peak, 0.5 * peak, 0.45 * peak, -peak, 0 * peak])  # at rest, on it, below it, braking, no-load
    line = aliengo.on_torque_line(tau, qd)
    np.testing.assert_array_equal(line.all(-1), [True, True, False, True, False])
    np.testing.assert_array_equal(aliengo.on_torque_line(0.97 * tau, qd).all(-1), [False] * 5)
    assert aliengo.on_torque_line(0.97 * tau, qd, share=0.96)[:2].all()


def test_latch_targets_shifts_and_scales(rng):
    a = rng.normal(size=(N, 12)).astype(np.float32)
    prev, new = wp.zeros((N, 12), dtype=float, device=DEV), arr(rng.normal(size=(N, 12)).astype(np.float32))
    old_new = new.numpy().copy()
    wp.launch(actuator.latch_targets, (N, 12), [arr(a), arr(aliengo.NOMINAL_Q.astype(np.float32)), 0.25, prev, new],
              device=DEV)
    np.testing.assert_array_equal(prev.numpy(), old_new)
    np.testing.assert_allclose(new.numpy(), aliengo.NOMINAL_Q + 0.25 * a, rtol=1e-6, atol=1e-6)


def test_air_mask_threshold_just_below_and_above_one_newton():
    forces = np.zeros((4, 4, 3), np.float32)
    forces[0, :, 2] = 0.999  # all feet just below 1 N: airborne
    forces[1, :, 2] = 0.999
    forces[1, 2, 2] = 1.001  # one foot just above: not airborne
    forces[2, :, 0] = 0.7
    forces[2, :, 1] = 0.7  # |F| = 0.99 N from two components
    forces[3, :, 2] = 50.0
    kneeling = np.array([0, 0, 0, 0], np.int32)
    norm = wp.zeros((4, 4), dtype=float, device=DEV)
    contact = wp.zeros((4, 4), dtype=float, device=DEV)
    air = wp.zeros(4, dtype=float, device=DEV)
    wp.launch(ck.foot_contact_state, 4, [arr(forces, wp.vec3), arr(kneeling, int), ck.AIR_FORCE_THRESHOLD, norm,
                                         contact, air], device=DEV)
    np.testing.assert_array_equal(air.numpy(), [1.0, 0.0, 1.0, 0.0])
    # feet up but a calf on the ground (kneeling) is no flight
    kneeling[0] = 1
    wp.launch(ck.foot_contact_state, 4, [arr(forces, wp.vec3), arr(kneeling, int), ck.AIR_FORCE_THRESHOLD, norm,
                                         contact, air], device=DEV)
    np.testing.assert_array_equal(air.numpy(), [0.0, 0.0, 1.0, 0.0])
    np.testing.assert_array_equal(contact.numpy()[1], [0, 0, 1, 0])
    np.testing.assert_allclose(norm.numpy(), np.linalg.norm(forces, axis=-1), rtol=1e-6)


def test_accumulate_contacts_sorts_forces_by_world_and_role():
    # shapes: 0 ground; world 0: 1 trunk, 2 thigh, 3 calf, 4 foot FL, 5 foot RR, 6 gate; world 1: 7 foot FL, 8 gate
    kind = np.array([ck.SHAPE_GROUND, ck.SHAPE_TRUNK, ck.SHAPE_THIGH, ck.SHAPE_CALF, ck.SHAPE_FOOT, ck.SHAPE_FOOT,
                     ck.SHAPE_GATE, ck.SHAPE_FOOT, ck.SHAPE_GATE], np.int32)
    foot = np.array([-1, -1, -1, -1, 0, 3, -1, 0, -1], np.int32)
    world = np.array([-1, 0, 0, 0, 0, 0, 0, 1, 1], np.int32)
    pairs = [(0, 4, [0, 0, 30]), (4, 0, [1, 0, 20]), (5, 0, [0, 0, 5]), (0, 3, [0, 0, 80]),  # calf: no fall
             (7, 0, [0, 0, 10]), (8, 7, [0, 0, 3]), (1, 6, [0, 0, 0]), (0, 2, [0, 0, 0.5]),  # thigh below threshold
             (4, 5, [0, 0, 99])]  # robot-robot: ignored
    f = np.zeros((len(pairs) + 3, 6), np.float32)
    s0 = np.full(len(pairs) + 3, -1, np.int32)
    s1 = s0.copy()
    for i, (a, b, force) in enumerate(pairs):
        s0[i], s1[i], f[i, :3] = a, b, force
    foot_force = wp.zeros((2, 4), dtype=wp.vec3, device=DEV)
    body = wp.zeros(2, dtype=int, device=DEV)
    fall = wp.zeros(2, dtype=int, device=DEV)
    gate_pts = wp.zeros(2, dtype=int, device=DEV)
    wp.launch(ck.accumulate_contacts, len(s0), [
        arr([len(pairs)], int), arr(s0, int), arr(s1, int), arr(f, wp.spatial_vector), arr(kind, int), arr(foot, int),
        arr(world, int), 1.0, foot_force, body, fall, gate_pts], device=DEV)
    ff = foot_force.numpy()
    np.testing.assert_allclose(ff[0, 0], [1, 0, 50])
    np.testing.assert_allclose(ff[0, 3], [0, 0, 5])
    np.testing.assert_allclose(ff[1, 0], [0, 0, 10])
    np.testing.assert_array_equal(body.numpy(), [1, 0])  # the calf of world 0 rests on the ground
    np.testing.assert_array_equal(fall.numpy(), [0, 0])  # ... which is not a fall
    np.testing.assert_array_equal(gate_pts.numpy(), [0, 1])
    # a trunk on the ground with 2 N is a fall
    s0[0], s1[0], f[0, :3] = 0, 1, [0, 0, 2.0]
    wp.launch(ck.clear_contacts, 2, [foot_force, body, fall, gate_pts], device=DEV)
    wp.launch(ck.accumulate_contacts, len(s0), [
        arr([1], int), arr(s0, int), arr(s1, int), arr(f, wp.spatial_vector), arr(kind, int), arr(foot, int),
        arr(world, int), 1.0, foot_force, body, fall, gate_pts], device=DEV)
    np.testing.assert_array_equal(fall.numpy(), [1, 0])
    np.testing.assert_array_equal(body.numpy(), [1, 0])


def _obs_reference(q, qd, last_actions, commands):
    quat = q[:, 3:7]
    ang = rotate_inv(quat, qd[:, 3:6])
    g = rotate_inv(quat, np.tile([0.0, 0.0, -1.0], (len(q), 1)))
    policy = np.concatenate([ang, g, q[:, 7:] - aliengo.NOMINAL_Q, qd[:, 6:], last_actions, commands], 1)
    critic = np.concatenate([policy, rotate_inv(quat, qd[:, :3])], 1)
    return policy, critic


def test_low_level_observations_match_numpy(rng):
    q, qd = random_states(rng, N)
    last = rng.normal(size=(N, 12)).astype(np.float32)
    cmd = rng.normal(size=(N, 3)).astype(np.float32)
    pol = wp.zeros((N, observations.POLICY_DIM), dtype=float, device=DEV)
    cri = wp.zeros((N, observations.CRITIC_DIM), dtype=float, device=DEV)
    wp.launch(observations.low_level_observations, N, [
        arr(q.ravel()), arr(qd.ravel()), arr(aliengo.NOMINAL_Q.astype(np.float32)), arr(last), arr(cmd), pol, cri],
        device=DEV)
    ref_p, ref_c = _obs_reference(q.astype(np.float64), qd.astype(np.float64), last, cmd)
    np.testing.assert_allclose(pol.numpy(), ref_p, rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(cri.numpy(), ref_c, rtol=1e-4, atol=1e-5)


def test_amp_state_matches_numpy(rng):
    from consjump import amp_state as L

    q, qd = random_states(rng, N)
    feet = rng.normal(size=(N, 4, 3)).astype(np.float32)
    out = wp.zeros((N, L.DIM), dtype=float, device=DEV)
    wp.launch(observations.amp_state, N, [arr(q.ravel()), arr(qd.ravel()), arr(feet, wp.vec3), out], device=DEV)
    o = out.numpy()
    np.testing.assert_allclose(o[:, L.JOINT_POS], q[:, 7:], rtol=1e-6)
    np.testing.assert_allclose(o[:, L.FOOT_POS_BASE], feet.reshape(N, 12), rtol=1e-6)
    np.testing.assert_allclose(o[:, L.BASE_LIN_VEL], rotate_inv(q[:, 3:7], qd[:, :3]), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(o[:, L.BASE_ANG_VEL], rotate_inv(q[:, 3:7], qd[:, 3:6]), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(o[:, L.JOINT_VEL], qd[:, 6:], rtol=1e-6)
    np.testing.assert_allclose(o[:, L.BASE_HEIGHT], q[:, 2:3], rtol=1e-6)


@pytest.mark.parametrize("floor", [0.0, 0.45])
@pytest.mark.parametrize("gated", [0, 1])
def test_low_level_rewards_term_by_term(rng, gated, floor):
    q, qd = random_states(rng, N)
    qd_prev = rng.normal(size=(N, 12)).astype(np.float32)
    cmd = rng.uniform(-1, 2.6, (N, 3)).astype(np.float32)
    cmd[:5, 0] = 0.0  # turning in place: no gait_pace
    h = rng.uniform(0, 0.3, (N, 4)).astype(np.float32)
    contact = (rng.random((N, 4)) < 0.5).astype(np.float32)
    air = (rng.random(N) < 0.5).astype(np.float32)
    tau = rng.normal(scale=20, size=(N, 12)).astype(np.float32)
    a, a_prev = rng.normal(size=(2, N, 12)).astype(np.float32)
    # a term off by default (weight 0) is tested at weight 3
    weights = np.array([w or 3.0 for _, _, w in rewards.TERMS], np.float32) * rng.uniform(0.5, 2.0, rewards.NUM_TERMS)
    groups = np.array([g for _, g, _ in rewards.TERMS], np.int32)
    dt, sharp, r_task, r_reg, ramp_lo, ramp_hi = 0.02, 4.0, 0.8, 0.5, 1.2, 2.0
    terms = wp.zeros((N, rewards.NUM_TERMS), dtype=float, device=DEV)
    rew = wp.zeros(N, dtype=float, device=DEV)
    sums = wp.array(np.ones((N, rewards.NUM_TERMS), np.float32), dtype=float, device=DEV)
    timer = rng.uniform(0, 0.5, N).astype(np.float32)  # s airborne before this step
    time_floor = 0.25
    flight_timer = arr(timer)
    wp.launch(rewards.low_level_rewards, N, [
        arr(q.ravel()), arr(qd.ravel()), arr(qd_prev), arr(cmd), arr(h), arr(contact), arr(air), arr(tau), arr(a),
        arr(a_prev), dt, sharp, ramp_lo, ramp_hi, gated, floor, time_floor, flight_timer, arr(weights),
        arr(groups, int), r_task, r_reg, terms, rew, sums], device=DEV)
    v = rotate_inv(q[:, 3:7], qd[:, :3])
    om = rotate_inv(q[:, 3:7], qd[:, 3:6])
    track_lin = np.exp(-4 * ((cmd[:, 0] - v[:, 0]) ** 2 + (cmd[:, 1] - v[:, 1]) ** 2))
    fast = np.clip((cmd[:, 0] - ramp_lo) / (ramp_hi - ramp_lo), 0.0, 1.0)
    fl, fr, rl, rr = contact.T
    pace = ((fl == rl).astype(float) + (fr == rr) - (fl == rr) - (fr == rl)) / 2 * (1 - fast) * (cmd[:, 0] > 0)
    raw = np.stack([
        track_lin,
        np.exp(-4 * (cmd[:, 2] - om[:, 2]) ** 2),
        air * h.sum(1) * fast * (track_lin if gated else 1),
        air * np.maximum(q[:, 2] - floor, 0) * fast * (track_lin if gated else 1),
        (1 - air) * np.maximum(timer - time_floor, 0) * fast * (track_lin if gated else 1),
        pace,
        (tau ** 2).sum(1),
        ((a - a_prev) ** 2).sum(1),
        (((qd[:, 6:] - qd_prev) / dt) ** 2).sum(1),
    ], 1)
    ref_terms = raw * weights
    np.testing.assert_allclose(terms.numpy(), ref_terms, rtol=2e-4, atol=1e-6)
    task = groups == rewards.TASK
    ref_r = r_task * ref_terms[:, task].sum(1) + r_reg * ref_terms[:, ~task].sum(1)
    np.testing.assert_allclose(rew.numpy(), ref_r, rtol=2e-4, atol=1e-5)
    np.testing.assert_allclose(sums.numpy(), 1.0 + ref_terms, rtol=2e-4, atol=1e-5)
    np.testing.assert_allclose(flight_timer.numpy(), np.where(air == 1, timer + dt, 0.0), rtol=1e-6)
    assert rewards.TERM_NAMES == ("track_lin_vel_xy", "track_ang_vel_z", "feet_air_height", "flight_base_height",
                                  "flight_duration", "gait_pace", "torques", "action_rate", "joint_acc")
    assert list(groups) == [rewards.TASK] * 6 + [rewards.REGULARISATION] * 3


def single_term_reward(name: str, cmd, contact, air, flight_timer, gated: int, dt: float = 0.02,
                       time_floor: float = 0.25) -> np.ndarray:
    """low_level_rewards with only the term `name` weighted (1, task ratio 1), the robot at rest, level, with its
    feet at height 0: each world's reward is that term alone. flight_timer (a Warp array) carries over calls."""
    n = len(cmd)
    q = np.zeros((n, 19), np.float32)
    q[:, 6] = 1.0  # identity base orientation (x, y, z, w)
    zeros12, zeros4 = np.zeros((n, 12), np.float32), np.zeros((n, 4), np.float32)
    weights = np.array([1.0 if t == name else 0.0 for t in rewards.TERM_NAMES], np.float32)
    groups = np.array([g for _, g, _ in rewards.TERMS], np.int32)
    terms = wp.zeros((n, rewards.NUM_TERMS), dtype=float, device=DEV)
    rew = wp.zeros(n, dtype=float, device=DEV)
    sums = wp.zeros((n, rewards.NUM_TERMS), dtype=float, device=DEV)
    wp.launch(rewards.low_level_rewards, n, [
        arr(q.ravel()), arr(np.zeros(n * 18, np.float32)), arr(zeros12), arr(cmd), arr(zeros4),
        arr(np.asarray(contact, np.float32)), arr(np.asarray(air, np.float32)), arr(zeros12), arr(zeros12),
        arr(zeros12), dt, 4.0, 1.2, 2.0, gated, 0.0, time_floor, flight_timer, arr(weights), arr(groups, int), 1.0,
        0.5, terms, rew, sums], device=DEV)
    return rew.numpy()


def test_flight_duration_pays_each_flight_once_at_touchdown():
    """Staged airborne sequences, one control step per launch: the term pays each flight once, at the step that ends
    it, its length above the floor, and nothing while airborne or on the ground (reference: run lengths of the
    airborne flags)."""
    dt, floor, steps = 0.02, 0.25, 60
    air = np.zeros((steps, 4), np.float32)
    air[5:15, 0] = 1  # 0.20 s: below the floor
    air[2:22, 1] = 1  # 0.40 s
    air[0:15, 2], air[18:43, 2] = 1, 1  # 0.30 s, then 0.50 s
    n = air.shape[1]  # world 3 never leaves the ground
    cmd = np.tile(np.float32([2.4, 0.0, 0.0]), (n, 1))  # above the command ramp: the term is paid in full
    timer = wp.zeros(n, dtype=float, device=DEV)
    paid = np.array([single_term_reward("flight_duration", cmd, np.zeros((n, 4)), air[t], timer, 0, dt, floor)
                     for t in range(steps)])
    expected = np.zeros((steps, n))
    for w in range(n):
        edges = np.diff(np.concatenate([[0], air[:, w], [0]]))
        for start, end in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
            expected[end, w] = max((end - start) * dt - floor, 0.0)  # end: the first step back on the ground
    np.testing.assert_allclose(paid, expected, atol=1e-5)
    np.testing.assert_allclose(paid.sum(0), [0.0, 0.15, 0.05 + 0.25, 0.0], atol=1e-5)


def test_gait_pace_scores_canonical_gaits():
    """Contact patterns (FL, FR, RL, RR) of textbook gaits: the term pays a pace, charges a trot and is neutral to a
    bound, a pronk, a stand and any gait at a fast command (where the flight term pays instead)."""
    patterns = {  # gait: (contacts, reward at v_x = 0.6, reward at v_x = 2.2)
        "pace": ([1, 0, 1, 0], 1.0, 0.0),
        "pace, other side": ([0, 1, 0, 1], 1.0, 0.0),
        "trot": ([1, 0, 0, 1], -1.0, 0.0),
        "bound": ([1, 1, 0, 0], 0.0, 0.0),
        "stand": ([1, 1, 1, 1], 0.0, 0.0),
        "three legs": ([1, 1, 1, 0], 0.0, 0.0),
    }
    n = 2 * len(patterns)
    contact = np.array([c for c, _, _ in patterns.values()] * 2, np.float32)
    cmd = np.zeros((n, 3), np.float32)
    cmd[: n // 2, 0], cmd[n // 2:, 0] = 0.6, 2.2
    rew = single_term_reward("gait_pace", cmd, contact, np.zeros(n), wp.zeros(n, dtype=float, device=DEV), 1)
    expected = [slow for _, slow, _ in patterns.values()] + [fast for _, _, fast in patterns.values()]
    np.testing.assert_allclose(rew, expected, atol=1e-6)


def test_terminations_tilt_nan_and_timeout(rng):
    q, qd = random_states(rng, N, max_tilt=2.0)
    q[3, 8] = np.nan
    qd[4, 10] = np.inf
    qd[5, 0] = 5e3
    fall = np.zeros(N, np.int32)
    fall[6] = 1
    ep_len = np.zeros(N, np.int32)
    ep_len[7:10] = 99
    outs = [wp.zeros(N, dtype=float, device=DEV) for _ in range(3)]
    bad = wp.zeros(N, dtype=int, device=DEV)
    count = wp.zeros(1, dtype=int, device=DEV)
    ep = arr(ep_len, int)
    max_tilt = 1.0
    wp.launch(terminations.low_level_terminations, N, [
        arr(q.ravel()), arr(qd.ravel()), arr(fall, int), max_tilt, 100, ep, *outs, bad, count], device=DEV)
    term, trunc, done = (o.numpy() for o in outs)
    finite = np.isfinite(q).all(1) & np.isfinite(qd).all(1) & (np.abs(qd) < 1e3).all(1)
    roll, pitch = roll_pitch(np.where(finite[:, None], q[:, 3:7], [0, 0, 0, 1]))
    ref_term = ~finite | (fall == 1) | (np.abs(roll) > max_tilt) | (np.abs(pitch) > max_tilt)
    np.testing.assert_array_equal(term.astype(bool), ref_term)
    np.testing.assert_array_equal(trunc.astype(bool), ~ref_term & (ep_len + 1 >= 100))
    np.testing.assert_array_equal(done.astype(bool), ref_term | (~ref_term & (ep_len + 1 >= 100)))
    np.testing.assert_array_equal(bad.numpy().astype(bool), ~finite)
    assert count.numpy()[0] == 3
    np.testing.assert_array_equal(ep.numpy(), ep_len + 1)
    assert 0 < ref_term.sum() < N, "random tilts should end some episodes and not others"


def _gate_geometry_reference(q, qd, g):
    rel = g[:, :3] - q[:, :3]
    d = rel / np.linalg.norm(rel, axis=1, keepdims=True)
    v = qd[:, :2].astype(np.float64).copy()
    heading = quat_to_matrix(q[:, 3:7])[:, :2, 0]
    slow = np.linalg.norm(v, axis=1) < gate.HEADING_SPEED_EPS
    v[slow] = heading[slow]
    c = (d[:, :2] * v).sum(1) / (np.linalg.norm(d[:, :2], axis=1) * np.linalg.norm(v, axis=1))
    return np.concatenate([d, np.arccos(np.clip(c, -1, 1))[:, None], g[:, 3:5]], 1)


def test_gate_geometry_matches_numpy_including_rest(rng):
    q, qd = random_states(rng, N)
    qd[:8, :3] = 0.0  # at rest: heading stands in for velocity
    qd[8, :2] = [1e-5, 0.0]
    g = np.zeros((N, gate.GATE_PARAMS), np.float32)
    g[:, :3] = rng.uniform([1, -2, 0.5], [6, 2, 0.6], (N, 3))
    g[:, 3] = rng.uniform(0.7, 1.0, N)
    g[:, 4] = g[:, 3] - 0.2
    g[:, 5] = 0.05
    out = wp.zeros((N, 6), dtype=float, device=DEV)
    wp.launch(gate.gate_geometry, N, [arr(q.ravel()), arr(qd.ravel()), arr(g), out], device=DEV)
    o = out.numpy()
    assert np.isfinite(o).all()
    np.testing.assert_allclose(o, _gate_geometry_reference(q, qd, g), rtol=1e-4, atol=2e-4)
    # straight ahead, moving straight: zero; moving backwards: pi; gate exactly above the base: no NaN
    q1 = np.zeros((3, 19), np.float32)
    q1[:, 6] = 1.0
    qd1 = np.zeros((3, 18), np.float32)
    qd1[0, 0], qd1[1, 0] = 1.0, -1.0
    g1 = np.array([[3, 0, 0.5, 1, 0.8, 0.05], [3, 0, 0.5, 1, 0.8, 0.05], [0, 0, 0.5, 1, 0.8, 0.05]], np.float32)
    out1 = wp.zeros((3, 6), dtype=float, device=DEV)
    wp.launch(gate.gate_geometry, 3, [arr(q1.ravel()), arr(qd1.ravel()), arr(g1), out1], device=DEV)
    np.testing.assert_allclose(out1.numpy()[:, 3], [0.0, np.pi, 0.0], atol=1e-3)
    np.testing.assert_allclose(out1.numpy()[2, :3], [0, 0, 1], atol=1e-6)


def test_gate_bars_tile_the_square_frame(rng):
    n = 5
    g = np.zeros((n, 6), np.float32)
    g[:, :3] = rng.uniform(0, 3, (n, 3))
    g[:, 3] = rng.uniform(0.7, 1.0, n)
    g[:, 4] = g[:, 3] - 2 * rng.uniform(0.05, 0.12, n)
    g[:, 5] = rng.uniform(0.02, 0.1, n)
    mask = np.array([1, 0, 1, 1, 0], np.float32)
    start = np.arange(n, dtype=np.int32) * 4
    xf = wp.zeros(4 * n, dtype=wp.transform, device=DEV)
    sc = wp.zeros(4 * n, dtype=wp.vec3, device=DEV)
    cur = wp.zeros((n, 6), dtype=float, device=DEV)
    wp.launch(gate.place_gate_bars, (n, 4), [arr(g), arr(mask), arr(start, int), cur, xf, sc], device=DEV)
    pos, half = xf.numpy()[:, :3].reshape(n, 4, 3), sc.numpy().reshape(n, 4, 3)
    for w in range(n):
        if not mask[w]:
            assert np.all(half[w] == 0) and np.all(cur.numpy()[w] == 0)
            continue
        np.testing.assert_array_equal(cur.numpy()[w], g[w])
        lo, hi = pos[w] - half[w], pos[w] + half[w]
        # outer square: the union of the bars spans l_out in y and z, the thickness in x
        np.testing.assert_allclose(hi[:, 1].max() - lo[:, 1].min(), g[w, 3], atol=1e-6)
        np.testing.assert_allclose(hi[:, 2].max() - lo[:, 2].min(), g[w, 3], atol=1e-6)
        np.testing.assert_allclose(hi[:, 0] - lo[:, 0], g[w, 5], atol=1e-6)
        # inner square: the opening between bottom-top and right-left is l_in
        np.testing.assert_allclose(lo[0, 2] - hi[1, 2], g[w, 4], atol=1e-6)
        np.testing.assert_allclose(lo[2, 1] - hi[3, 1], g[w, 4], atol=1e-6)
        np.testing.assert_allclose((lo[0, 2] + hi[1, 2]) / 2, g[w, 2], atol=1e-6)


@pytest.mark.parametrize("share", [0.0, 0.3])
def test_resample_commands_turns_in_place_on_its_share_of_draws(share):
    n, lo, hi = 20000, (0.0, -0.3, -1.57), (2.4, 0.3, 1.57)
    done = np.zeros(n, np.float32)
    done[: n // 2] = 1.0  # half reset now; of the others, those at a multiple of the resample period draw too
    length = np.where(np.arange(n) % 4 == 0, 50, 7).astype(np.int32)
    before = np.full((n, 3), 9.0, np.float32)
    commands = arr(before)
    rng_state = arr(np.arange(n, dtype=np.uint32) * 7919 + 1, wp.uint32)
    wp.launch(resets.resample_commands, n, [arr(done), arr(length, int), 25, rng_state, wp.vec3(*lo), wp.vec3(*hi),
                                             share, commands], device=DEV)
    c = commands.numpy()
    drew = (done == 1.0) | (length % 25 == 0)
    np.testing.assert_array_equal(c[~drew], before[~drew])
    c = c[drew]
    assert np.all((c >= np.array(lo)) & (c <= np.array(hi)))
    in_place = (c[:, 0] == 0.0) & (c[:, 1] == 0.0)
    m = len(c)
    assert abs(in_place.mean() - share) < 5 * np.sqrt(share * (1 - share) / m) + 1e-9
    # w_z keeps its uniform draw on both kinds of draw; v_x of the others stays uniform over its range
    def uniform_moments(i):
        return (lo[i] + hi[i]) / 2, (hi[i] - lo[i]) / np.sqrt(12)

    for w_z in (c[in_place, 2], c[~in_place, 2]) if share else (c[:, 2],):
        mean, std = uniform_moments(2)
        assert abs(w_z.mean() - mean) < 0.05 and abs(w_z.std() - std) < 0.03
    mean, std = uniform_moments(0)
    assert abs(c[~in_place, 0].mean() - mean) < 0.03 and abs(c[~in_place, 0].std() - std) < 0.03
