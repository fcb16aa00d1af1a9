"""The gate-task kernels against numpy on staged states (CPU, no simulator): o_H assembly, reward terms and episode
ends, the held command, passage detection, collision counting, flight and clearance bookkeeping, gate sampling."""

import math

import numpy as np
import pytest
import warp as wp
from kernel_calls import arr, high_level_observations
from reference import random_gates, random_states, rotate_inv

from consjump.kernels import gate_events as ge
from consjump.scenes import aliengo

DEV = "cpu"
DT = 0.02


def yaw_angle(d, v):
    a = np.arctan2(d[:, 1], d[:, 0]) - np.arctan2(v[:, 1], v[:, 0])
    return np.abs((a + np.pi) % (2 * np.pi) - np.pi)


@pytest.fixture
def rng():
    return np.random.default_rng(0)


@pytest.mark.parametrize("gate_distance_obs", [False, True])
def test_high_level_observation_matches_numpy(rng, gate_distance_obs):
    n = 32
    q, qd = random_states(rng, n)
    gate = random_gates(rng, n)
    last = rng.normal(size=(n, 2)).astype(np.float32)
    pol, cri = high_level_observations(q, qd, gate, last, gate_distance_obs)
    quat = q[:, 3:7]
    rel = gate[:, :3] - q[:, :3]
    d = rel / np.linalg.norm(rel, axis=1, keepdims=True)
    ref = np.concatenate([
        rotate_inv(quat, qd[:, 3:6]), rotate_inv(quat, np.tile([0.0, 0.0, -1.0], (n, 1))), q[:, 7:] - aliengo.NOMINAL_Q,
        qd[:, 6:], yaw_angle(d, qd[:, :3])[:, None], d, last, gate[:, 3:5]], 1)
    assert ref.shape[1] == ge.POLICY_DIM == 38
    if gate_distance_obs:  # SPEC's 38 values, then the distance to the gate centre
        ref = np.concatenate([ref, np.linalg.norm(rel, axis=1, keepdims=True)], 1)
    np.testing.assert_allclose(pol, ref, rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(cri, np.concatenate([ref, qd[:, :3]], 1), rtol=1e-4, atol=1e-4)


def test_staged_pose_facing_the_gate():
    """Robot level at the origin facing +x, walking straight at a gate 3 m ahead: d_BG = +x, dphi_z = 0; walking
    sideways (+y) gives dphi_z = 90 deg; standing still falls back to the heading."""
    q = np.zeros((3, 19), np.float32)
    q[:, 2] = 0.4
    q[:, 6] = 1.0
    q[:, 7:] = aliengo.NOMINAL_Q
    qd = np.zeros((3, 18), np.float32)
    qd[0, 0] = 1.0
    qd[1, 1] = 1.0
    gate = np.tile([3.0, 0.0, 0.4, 0.9, 0.7, 0.05], (3, 1)).astype(np.float32)
    o, _ = high_level_observations(q, qd, gate, np.zeros((3, 2)))
    assert o.shape[1] == ge.POLICY_DIM
    np.testing.assert_allclose(o[:, 3:6], [[0, 0, -1]] * 3, atol=1e-6)
    np.testing.assert_allclose(o[:, 6:18], 0.0, atol=1e-6)
    np.testing.assert_allclose(o[:, 31:34], [[1, 0, 0]] * 3, atol=1e-6)
    np.testing.assert_allclose(o[:, 30], [0.0, np.pi / 2, 0.0], atol=1e-5)
    np.testing.assert_allclose(o[:, 36:38], [[0.9, 0.7]] * 3, atol=1e-6)


def test_begin_step_clips_the_command_and_measures_the_excess(rng):
    n = 64
    a = rng.uniform(-4, 4, (n, 2)).astype(np.float32)
    lo, hi, offset = np.array([0.0, -1.57]), np.array([2.4, 1.57]), np.array([1.2, 0.1], np.float32)
    held = wp.zeros((n, 2), dtype=float, device=DEV)
    excess = wp.zeros(n, dtype=float, device=DEV)
    energy = arr(np.ones(n, np.float32))
    wp.launch(ge.begin_step, n, [arr(a), wp.vec2(*offset), wp.vec2(*lo), wp.vec2(*hi), held, excess, energy],
              device=DEV)
    cmd = a + offset
    np.testing.assert_allclose(held.numpy(), np.clip(cmd, lo, hi), rtol=1e-6)
    ref = np.maximum(0, np.maximum(cmd - hi, lo - cmd)).sum(1)
    np.testing.assert_allclose(excess.numpy(), ref, rtol=1e-5, atol=1e-6)
    assert (ref > 0).any() and (ref == 0).any()
    assert (energy.numpy() == 0).all()


def test_hold_command_writes_command_and_low_level_observations(rng):
    """Worlds 1 and 4 have parked gates: their command and observations stay as the low level left them."""
    n = 5
    parked = np.array([0, 1, 0, 0, 1], np.float32)
    held = rng.normal(size=(n, 2)).astype(np.float32)
    cmd0 = rng.normal(size=(n, 3)).astype(np.float32)
    obs = rng.normal(size=(n, 45)).astype(np.float32)
    critic = rng.normal(size=(n, 48)).astype(np.float32)
    cmd, obs_wp, critic_wp = arr(cmd0), arr(obs), arr(critic)
    wp.launch(ge.hold_command, n, [arr(held), arr(parked), cmd, obs_wp, critic_wp], device=DEV)
    g = parked == 0
    expect = np.stack([held[:, 0], np.zeros(n), held[:, 1]], 1)[g]
    np.testing.assert_allclose(cmd.numpy()[g], expect)
    np.testing.assert_allclose(obs_wp.numpy()[g, 42:], expect)
    np.testing.assert_array_equal(obs_wp.numpy()[:, :42], obs[:, :42])
    np.testing.assert_allclose(critic_wp.numpy()[g, 42:45], expect)
    np.testing.assert_array_equal(critic_wp.numpy()[:, :42], critic[:, :42])
    np.testing.assert_array_equal(critic_wp.numpy()[:, 45:], critic[:, 45:])  # the base velocity stays
    np.testing.assert_array_equal(cmd.numpy()[~g], cmd0[~g])
    np.testing.assert_array_equal(obs_wp.numpy()[~g], obs[~g])
    np.testing.assert_array_equal(critic_wp.numpy()[~g], critic[~g])


def test_gate_contact_penalty_charges_each_contact_step_of_a_finite_world(rng):
    n = 6
    contact = np.array([0, 3, 1, 0, 2, 5], np.int32)
    non_finite = np.array([0, 0, 0, 1, 1, 0], np.int32)
    reward = rng.normal(size=n).astype(np.float32)
    steps = np.array([0, 2, 0, 1, 0, 7], np.float32)
    reward_wp, steps_wp = arr(reward), arr(steps)
    wp.launch(ge.add_gate_contact_penalty, n, [wp.array(contact, dtype=int, device=DEV),
                                               wp.array(non_finite, dtype=int, device=DEV), -1.5, reward_wp,
                                               steps_wp], device=DEV)
    charged = (contact > 0) & (non_finite == 0)
    np.testing.assert_allclose(reward_wp.numpy(), reward - 1.5 * charged, rtol=1e-6)
    np.testing.assert_array_equal(steps_wp.numpy(), steps + charged)


def test_gate_success_reward_pays_the_step_that_ends_a_successful_episode(rng):
    """Worlds: no end; success; a miss; passage then a fall; passage cut by the time limit; a pass not yet ended;
    a pass whose run-out ended with the robot still in the frame (stuck)."""
    gate_done = np.array([0, 1, 1, 1, 1, 0, 1], np.float32)
    ep_final = np.zeros((7, ge.NUM_EP), np.float32)
    ep_final[:, ge.PASSED] = [0, 1, 0, 1, 1, 1, 1]
    ep_final[:, ge.CLEARED] = [0, 1, 0, 1, 1, 1, 0]
    ep_final[:, ge.FELL] = [0, 0, 0, 1, 0, 0, 0]
    ep_final[:, ge.TIMEOUT] = [0, 0, 0, 0, 1, 0, 0]
    reward = rng.normal(size=7).astype(np.float32)
    reward_wp = arr(reward)
    wp.launch(ge.add_gate_success_reward, 7, [arr(gate_done), arr(ep_final), 2.5, reward_wp], device=DEV)
    success = gate_done * ep_final[:, ge.CLEARED] * (1 - ep_final[:, ge.FELL]) * (1 - ep_final[:, ge.TIMEOUT])
    np.testing.assert_array_equal(success, [0, 1, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(reward_wp.numpy(), reward + 2.5 * success, rtol=1e-6)


@pytest.mark.parametrize("success_is_terminal", [0, 1])
def test_gate_episode_ends_merge_into_the_low_levels_as_the_gate_outcome_says(success_is_terminal):
    """Worlds: no gate end; a passage with run-out (a success); a miss; a time limit; a passage in the step the robot
    fell; a gate end after an earlier fall in the step; a low-level fall alone; a parked gate's time limit; a parked
    gate's time limit in the step the robot fell. A success is a time-out unless a success reward makes it terminal.
    numpy reference below."""
    gate_done = np.array([0, 1, 1, 1, 1, 1, 0, 1, 1], np.float32)
    timeout = np.array([0, 0, 0, 1, 0, 0, 0, 1, 1], np.float32)
    fell_now = np.array([0, 0, 0, 0, 1, 0, 1, 0, 1], np.float32)
    parked = np.array([0, 0, 0, 0, 0, 0, 0, 1, 1], np.float32)
    n = len(gate_done)
    low_done, low_time_out = fell_now.copy(), np.zeros(n, np.float32)
    ep_final = np.zeros((n, ge.NUM_EP), np.float32)
    ep_final[:, ge.TIMEOUT] = timeout
    ep_final[:, ge.PASSED] = [0, 1, 0, 0, 1, 0, 0, 0, 0]
    ep_final[:, ge.CLEARED] = ep_final[:, ge.PASSED]
    ep_final[:, ge.FELL] = [0, 0, 0, 0, 1, 1, 0, 0, 1]
    done, time_out = arr(low_done), arr(low_time_out)
    wp.launch(ge.merge_gate_episode_ends, n, [arr(gate_done), arr(ep_final), arr(parked), arr(fell_now),
                                              success_is_terminal, done, time_out], device=DEV)
    success = gate_done * ep_final[:, ge.CLEARED] * (1 - ep_final[:, ge.FELL]) * (1 - timeout)
    np.testing.assert_array_equal(success, [0, 1, 0, 0, 0, 0, 0, 0, 0])
    expected = gate_done * (1 - fell_now) * (1 - timeout * (1 - parked)) * (1 - success_is_terminal * success)
    np.testing.assert_array_equal(done.numpy(), np.maximum(low_done, gate_done))
    np.testing.assert_array_equal(time_out.numpy(), expected)
    np.testing.assert_array_equal(time_out.numpy(), [0, 1 - success_is_terminal, 1, 0, 0, 1, 0, 1, 0])


# -- events -----------------------------------------------------------------------------------------------------
class Events:
    """Drive inner_step_events with staged base positions, contacts, feet-air flags and falls."""

    def __init__(self, gate, post_passage_s=1.0, end_on_miss=True, start=None):
        self.n = n = len(gate)
        self.gate = arr(np.asarray(gate, np.float32))
        self.post, self.end_on_miss = post_passage_s, int(end_on_miss)
        self.ep = wp.zeros((n, ge.NUM_EP), dtype=float, device=DEV)
        self.ep_final = wp.zeros((n, ge.NUM_EP), dtype=float, device=DEV)
        self.prev = wp.zeros(n, dtype=wp.vec3, device=DEV)
        self.energy = wp.zeros(n, dtype=float, device=DEV)
        self.q = np.zeros((n, 19), np.float32)
        self.q[:, 6] = 1.0
        self.q[:, :3] = start if start is not None else [0.0, 0.0, 0.4]
        done = arr(np.ones(n, np.float32))
        wp.launch(ge.reset_episodes, n, [done, arr(self.q.ravel()), math.nan, self.ep, self.ep_final,
                                         wp.zeros((n, ge.NUM_REWARDS), dtype=float, device=DEV),
                                         wp.zeros((n, ge.NUM_REWARDS), dtype=float, device=DEV),
                                         wp.zeros(n, dtype=int, device=DEV),
                                         wp.zeros((n, 2), dtype=float, device=DEV), self.prev,
                                         wp.zeros(n, dtype=float, device=DEV)], device=DEV)

    def step(self, pos, contact=0, air=0, fall=0, torques=None, qd=None, feet=None):
        n = self.n
        self.q[:, :3] = pos
        qd = np.zeros((n, 18), np.float32) if qd is None else qd
        torques = np.zeros((n, 12), np.float32) if torques is None else torques
        feet = np.full((n, 4, 3), 100.0, np.float32) if feet is None else feet
        wp.launch(ge.inner_step_events, n, [
            arr(self.q.ravel()), arr(qd.ravel()), arr(torques), arr(np.broadcast_to(fall, n).astype(np.float32)),
            arr(np.broadcast_to(contact, n).astype(np.int32), int), arr(np.broadcast_to(air, n).astype(np.float32)),
            arr(feet, wp.vec3), aliengo.FOOT_RADIUS, aliengo.TRUNK_HALF_LENGTH, self.gate, DT, self.post,
            self.end_on_miss, self.prev, self.energy, self.ep], device=DEV)
        return self.col

    @property
    def col(self):
        e = self.ep.numpy()
        return {name: e[:, i] for i, name in enumerate(ge.EP_NAMES)}


GATE = [2.0, 0.0, 0.55, 0.9, 0.7, 0.05]  # inner square: |y| < 0.35, 0.20 < z < 0.90


def test_passage_through_the_inner_square_and_not_over_under_or_beside():
    # worlds: centre, over the top bar, under the bottom bar, beside, endpoints outside but crossing inside,
    # walking back through the plane
    a = np.array([[1.9, 0.0, 0.55], [1.9, 0.0, 0.95], [1.9, 0.0, 0.15], [1.9, 0.6, 0.5], [1.8, 0.0, 0.2],
                  [2.1, 0.0, 0.55]], np.float32)
    b = np.array([[2.1, 0.0, 0.55], [2.1, 0.0, 0.95], [2.1, 0.0, 0.15], [2.1, 0.6, 0.5], [2.2, 0.0, 0.9],
                  [1.9, 0.0, 0.55]], np.float32)
    ev = Events([GATE] * 6, start=a)
    c = ev.step(b)
    np.testing.assert_array_equal(c["passed"], [1, 0, 0, 0, 1, 0])
    np.testing.assert_array_equal(c["missed"], [0, 1, 1, 1, 0, 0])
    np.testing.assert_array_equal(c["ended"], [0, 1, 1, 1, 0, 0])  # a miss ends the episode
    np.testing.assert_allclose(c["crossing_z"][:5], [0.0, 0.4, -0.4, -0.05, 0.0], atol=1e-5)
    np.testing.assert_allclose(c["crossing_y"][:5], [0.0, 0.0, 0.0, 0.6, 0.0], atol=1e-5)
    assert math.isnan(c["crossing_y"][5])


def test_passage_at_a_crossing_interpolated_between_steps():
    """x from 1.5 to 2.5 in one step, z from 1.1 to 0.1: outside at both ends, z = 0.6 (inside) at the plane."""
    ev = Events([GATE, GATE], start=[[1.5, 0.0, 1.1], [1.5, 0.0, 0.0]])
    c = ev.step(np.array([[2.5, 0.0, 0.1], [3.5, 0.0, 1.2]], np.float32))  # world 1 crosses at z = 0.3: inside
    np.testing.assert_array_equal(c["passed"], [1, 1])
    np.testing.assert_allclose(c["crossing_z"], [0.05, -0.25], atol=1e-5)


def test_episode_ends_post_passage_time_after_passage():
    ev = Events([GATE], post_passage_s=0.1, start=[[1.95, 0.0, 0.55]])
    x = 1.95
    ended_at = None
    for k in range(12):
        x += 0.1
        c = ev.step([[x, 0.0, 0.55]])
        if c["ended"][0] and ended_at is None:
            ended_at = k
    assert c["passed"][0] == 1
    assert ended_at == 5  # passage at step 0, then 5 steps of 0.02 s
    assert c["time"][0] == pytest.approx(6 * DT)  # the clock stops once the episode ended


def test_frame_cleared_only_when_trunk_rear_end_and_every_foot_are_past_its_far_face():
    """Base centre through the opening at step 0, then staged at x_end. Far face: 2.0 + 0.05 / 2. Worlds: the base
    0.30 m past the plane, rear feet at the plane (the shipped pair's stop in the frame); the same, feet
    past, but the trunk's rear end (0.3235 behind) still inside; all past; all past but one rear foot on the near
    side; all past with the trunk yawed 90 deg (its rear end beside the base, not behind it). numpy reference:
    the rear end = base - L * heading."""
    far = 2.0 + 0.5 * GATE[5]
    x_end = np.array([2.30, 2.30, 2.40, 2.60, 2.10])
    yaw = np.array([0.0, 0.0, 0.0, 0.0, 0.5 * np.pi])
    n = len(x_end)
    feet = np.zeros((n, 4, 3), np.float32)
    feet[:, :, 0] = x_end[:, None] + [0.25, 0.25, -0.24, -0.24]
    feet[0, 2:, 0] = 2.0
    feet[1:, 2:, 0] = far + aliengo.FOOT_RADIUS + 0.01
    feet[3, 3, 0] = 1.9
    feet[4, :, 0] = far + aliengo.FOOT_RADIUS + 0.01
    ev = Events([GATE] * n, post_passage_s=0.1, start=[[1.95, 0.0, 0.55]] * n)
    half = 0.5 * yaw
    ev.q[:, 3:7] = np.stack([np.zeros(n), np.zeros(n), np.sin(half), np.cos(half)], 1)  # xyzw, about z
    ev.step(np.array([[2.05, 0.0, 0.55]] * n, np.float32), feet=feet)
    for _ in range(6):
        c = ev.step(np.stack([x_end, np.zeros(n), np.full(n, 0.55)], 1).astype(np.float32), feet=feet)
    rear_x = x_end - aliengo.TRUNK_HALF_LENGTH * np.cos(yaw)
    expected = (rear_x > far) & (feet[:, :, 0] - aliengo.FOOT_RADIUS > far).all(1)
    np.testing.assert_array_equal(expected, [False, False, True, False, True])
    np.testing.assert_array_equal(c["cleared"], expected)
    np.testing.assert_array_equal(c["passed"], 1)
    np.testing.assert_array_equal(c["ended"], 1)  # the run-out ends either way; only a cleared one succeeds


def test_frame_not_cleared_without_passage():
    """Everything far past the far face, but the base crossed the plane above the opening (a miss)."""
    ev = Events([GATE], end_on_miss=False, start=[[1.9, 0.0, 0.95]])
    for x in (2.1, 2.6, 3.0):
        c = ev.step([[x, 0.0, 0.95]])
    assert c["missed"][0] == 1 and c["cleared"][0] == 0


def test_miss_does_not_end_the_episode_when_configured():
    ev = Events([GATE], end_on_miss=False, start=[[1.9, 0.6, 0.5]])
    c = ev.step([[2.1, 0.6, 0.5]])
    assert c["missed"][0] == 1 and c["ended"][0] == 0


def test_collision_onsets_and_contact_time_on_staged_contacts():
    contacts = np.array([[0, 3, 2, 0, 0, 1, 0, 1, 1, 1], [0] * 10, [5] * 10])
    ev = Events([GATE] * 3)
    for k in range(contacts.shape[1]):
        c = ev.step([[0.0, 0.0, 0.4]] * 3, contact=contacts[:, k])
    np.testing.assert_array_equal(c["collisions"], [3, 0, 1])
    np.testing.assert_allclose(c["contact_time"], [6 * DT, 0.0, 10 * DT], rtol=1e-5)


def test_fall_ends_the_episode_and_freezes_its_statistics():
    ev = Events([GATE])
    ev.step([[0.5, 0.0, 0.4]], contact=1)
    c = ev.step([[0.6, 0.0, 0.4]], fall=1)
    assert c["fell"][0] == 1 and c["ended"][0] == 1
    c = ev.step([[2.5, 0.0, 0.5]], contact=0)
    c = ev.step([[2.6, 0.0, 0.5]], contact=1)
    assert c["collisions"][0] == 1 and c["passed"][0] == 0 and c["time"][0] == pytest.approx(DT)


def test_flight_take_off_distance_and_peak_speed():
    air = [0, 1, 1, 1, 0, 1, 1, 1, 1, 1]
    xs = 1.0 + 0.1 * np.arange(1, 11)  # crosses x = 2 at the last step, in the second flight
    ev = Events([GATE], start=[[1.0, 0.0, 0.55]])
    for k, x in enumerate(xs):
        qd = np.zeros((1, 18), np.float32)
        qd[0, :2] = [3.0 if k == 4 else 1.0, 4.0 if k == 4 else 0.0]
        c = ev.step([[x, 0.0, 0.55]], air=air[k], qd=qd)
    assert c["passed"][0] == 1
    np.testing.assert_allclose(c["airborne_time"], 5 * DT, rtol=1e-5)
    np.testing.assert_allclose(c["take_off_distance"], 2.0 - 1.5, atol=1e-5)  # flight began after x = 1.5
    np.testing.assert_allclose(c["peak_speed"], 5.0, rtol=1e-6)


def test_energy_sums_squared_mechanical_power(rng):
    ev = Events([GATE] * 4)
    ref = np.zeros(4)
    for _ in range(5):
        tau = rng.normal(size=(4, 12)).astype(np.float32) * 10
        qd = rng.normal(size=(4, 18)).astype(np.float32)
        ev.step([[0.0, 0.0, 0.4]] * 4, torques=tau, qd=qd)
        ref += (tau * qd[:, 6:]).sum(1) ** 2
    np.testing.assert_allclose(ev.energy.numpy(), ref, rtol=1e-4)


def test_min_clearance_of_base_and_feet_to_the_bars():
    feet = np.full((2, 4, 3), 100.0, np.float32)
    feet[1, 2] = [2.0, 0.0, 0.55 - 0.35 + 0.05]  # 5 cm above the bottom bar's top face
    ev = Events([GATE] * 2)
    c = ev.step([[2.0, 0.0, 0.55], [2.0, 0.0, 0.55]], feet=feet)
    np.testing.assert_allclose(c["min_clearance"], [0.35, 0.05 - aliengo.FOOT_RADIUS], atol=1e-5)


# -- rewards and episode ends -------------------------------------------------------------------------------------
def test_rewards_and_episode_ends_match_numpy(rng):
    n = 48
    q, qd = random_states(rng, n)
    gate = random_gates(rng, n)
    actions = rng.uniform(-3, 3, (n, 2)).astype(np.float32)
    energy = rng.uniform(0, 1e4, n).astype(np.float32)
    excess = rng.uniform(0, 1, n).astype(np.float32)
    ep = np.zeros((n, ge.NUM_EP), np.float32)
    flags = rng.integers(0, 2, (n, 3))
    ep[:, ge.PASSED], ep[:, ge.FELL], ep[:, ge.MISSED] = flags.T
    ep[:, ge.CLEARED] = flags[:, 0] * rng.integers(0, 2, n)  # only a passage can clear the frame
    ep[:, ge.ENDED] = np.maximum(flags[:, 1], rng.integers(0, 2, n))
    paid_before = rng.integers(0, 2, n) * flags[:, 0]  # the passage term pays once, on the first step after passage
    ep[:, ge.PASSAGE_PAID] = paid_before
    ep[:, ge.COLLISIONS] = rng.integers(0, 6, n)
    charged_before = np.minimum(ep[:, ge.COLLISIONS], rng.integers(0, 6, n))  # onsets charged on earlier steps
    ep[:, ge.COLLISIONS_PAID] = charged_before
    length = rng.integers(0, 80, n).astype(np.int32)
    weights = np.array([w for _, w in ge.REWARD_TERMS], np.float32)
    out = {k: wp.zeros(n, dtype=float, device=DEV) for k in ("reward", "terminated", "truncated", "done")}
    terms = wp.zeros((n, ge.NUM_REWARDS), dtype=float, device=DEV)
    sums = arr(np.ones((n, ge.NUM_REWARDS), np.float32))
    last = wp.zeros((n, 2), dtype=float, device=DEV)
    ep_wp, len_wp = arr(ep), arr(length, int)
    scale = 0.01
    wp.launch(ge.end_step, n, [arr(q.ravel()), arr(qd.ravel()), arr(gate), arr(actions), arr(energy), arr(excess),
                               arr(weights), scale, 80, len_wp, ep_wp, last, terms, out["reward"], sums,
                               out["terminated"], out["truncated"], out["done"]], device=DEV)
    rel = gate[:, :3] - q[:, :3]
    d = rel / np.linalg.norm(rel, axis=1, keepdims=True)
    d[flags[:, 0] == 1] = [1.0, 0.0, 0.0]
    v = qd[:, :3]
    passage = (flags[:, 0] == 1) & (paid_before == 0)
    landed = (ep[:, ge.CLEARED] == 1) & (ep[:, ge.ENDED] == 1) & (flags[:, 1] == 0)  # cleared, run over, not fallen
    new_collisions = ep[:, ge.COLLISIONS] - charged_before
    raw = np.stack([(v * d).sum(1), yaw_angle(d, v), energy, excess, passage, landed, new_collisions], 1)
    np.testing.assert_allclose(terms.numpy(), raw * weights, rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(out["reward"].numpy(), scale * (raw * weights).sum(1), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(sums.numpy(), 1 + raw * weights, rtol=1e-4, atol=1e-3)
    np.testing.assert_array_equal(last.numpy(), actions)
    np.testing.assert_array_equal(len_wp.numpy(), length + 1)
    # every end event (fall, miss, the post-passage run) terminates; only the length limit truncates
    term = ep[:, ge.ENDED] == 1
    trunc = ~term & (length + 1 >= 80)
    np.testing.assert_array_equal(out["terminated"].numpy(), term)
    np.testing.assert_array_equal(out["truncated"].numpy(), trunc)
    np.testing.assert_array_equal(out["done"].numpy(), term | trunc)
    timeout = ep_wp.numpy()[:, ge.TIMEOUT]
    np.testing.assert_array_equal(timeout, trunc)
    np.testing.assert_array_equal(ep_wp.numpy()[:, ge.PASSAGE_PAID], flags[:, 0])
    np.testing.assert_array_equal(ep_wp.numpy()[:, ge.COLLISIONS_PAID], ep[:, ge.COLLISIONS])


def test_centre_tracking_on_a_staged_approach():
    """1 m/s straight at a gate 2 m ahead, level and facing it: tracking 2.2 * 1, no yaw penalty."""
    q = np.zeros((1, 19), np.float32)
    q[0, 2], q[0, 6] = 0.55, 1.0
    qd = np.zeros((1, 18), np.float32)
    qd[0, 0] = 1.0
    gate = np.array([[2.0, 0.0, 0.55, 0.9, 0.7, 0.05]], np.float32)
    terms = wp.zeros((1, ge.NUM_REWARDS), dtype=float, device=DEV)
    scratch = [wp.zeros(1, dtype=float, device=DEV) for _ in range(4)]
    wp.launch(ge.end_step, 1, [arr(q.ravel()), arr(qd.ravel()), arr(gate), arr(np.array([[1.0, 0.0]], np.float32)),
                               arr(np.zeros(1, np.float32)), arr(np.zeros(1, np.float32)),
                               arr(np.array([w for _, w in ge.REWARD_TERMS], np.float32)), 80, 1,
                               wp.zeros(1, dtype=int, device=DEV), wp.zeros((1, ge.NUM_EP), dtype=float, device=DEV),
                               wp.zeros((1, 2), dtype=float, device=DEV), terms, scratch[0],
                               wp.zeros((1, ge.NUM_REWARDS), dtype=float, device=DEV), *scratch[1:]], device=DEV)
    np.testing.assert_allclose(terms.numpy()[0], [2.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], atol=1e-6)


def test_gate_sampling_stays_in_the_spec_ranges():
    n = 2000
    done = np.zeros(n, np.float32)
    done[::2] = 1.0
    out = wp.zeros((n, 6), dtype=float, device=DEV)
    rng_state = wp.zeros(n, dtype=wp.uint32, device=DEV)
    from consjump.kernels.resets import seed_rng

    wp.launch(seed_rng, n, [3, rng_state], device=DEV)
    parked = np.zeros(n, np.float32)
    parked[::4] = 1.0  # half of the sampled worlds: their gate lies PARKED_GATE_SHIFT further on, its size as sampled
    wp.launch(ge.sample_gates, n, [arr(done), arr(parked), rng_state, wp.vec3(1.2, -1.8, 0.5), wp.vec3(6.0, 1.8, 0.63),
                                   wp.vec2(0.7, 1.0), wp.vec2(0.05, 0.12), wp.vec2(0.02, 0.1), out], device=DEV)
    g = out.numpy()
    assert (g[1::2] == 0).all()
    g[:, 0] -= ge.PARKED_GATE_SHIFT * parked
    assert ge.PARKED_GATE_SHIFT >= 100.0  # out of reach of an 8 s episode at the 2.4 m/s command limit
    g = g[::2]
    for col, (lo, hi) in zip(g[:, [0, 1, 2, 3, 5]].T, [(1.2, 6.0), (-1.8, 1.8), (0.5, 0.63), (0.7, 1.0), (0.02, 0.1)]):
        assert col.min() >= lo and col.max() <= hi and col.max() - col.min() > 0.9 * (hi - lo)
    bar = (g[:, 3] - g[:, 4]) / 2
    assert bar.min() >= 0.05 - 1e-6 and bar.max() <= 0.12 + 1e-6


def test_gate_shift_triggers_once_within_the_distance():
    n = 3
    q = np.zeros((n, 19), np.float32)
    q[:, 0] = [0.9, 1.1, 2.0]
    gate = np.tile([2.0, 0.0, 0.55, 0.9, 0.7, 0.05], (n, 1)).astype(np.float32)
    pending = arr(np.array([1.0, 1.0, 0.0], np.float32))
    out = wp.zeros((n, 6), dtype=float, device=DEV)
    mask = wp.zeros(n, dtype=float, device=DEV)
    wp.launch(ge.trigger_gate_shift, n, [arr(q.ravel()), arr(gate), arr(np.ones(n, np.float32)),
                                         arr(np.full(n, 0.4, np.float32)), pending, out, mask], device=DEV)
    np.testing.assert_array_equal(mask.numpy(), [0, 1, 0])
    np.testing.assert_array_equal(pending.numpy(), [1, 0, 0])
    np.testing.assert_allclose(out.numpy()[1], [2.0, 0.4, 0.55, 0.9, 0.7, 0.05], rtol=1e-6)
