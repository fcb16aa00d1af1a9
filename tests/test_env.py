"""The env core on CPU: standing under PD, subset resets, determinism, NaN containment, gates and contacts."""

import numpy as np
import pytest
import torch
import warp as wp

from consjump.config import LowLevelEnvConfig
from consjump.envs.low_level import LowLevelEnv
from consjump.kinematics import foot_positions_base
from consjump.kernels import actuator, contacts as ck
from consjump.scenes import aliengo


def quiet_cfg(num_envs: int, **gate) -> LowLevelEnvConfig:
    """No randomisation: the nominal robot, standing still, facing +x."""
    cfg = LowLevelEnvConfig()
    cfg.sim.num_envs = num_envs
    cfg.randomization.added_mass = (0.0, 0.0)
    cfg.randomization.motor_strength = (1.0, 1.0)
    cfg.randomization.motor_offset = (0.0, 0.0)
    cfg.randomization.latency = (0.0, 0.0)
    cfg.init.joint_noise = 0.0
    cfg.init.yaw_range = 0.0
    cfg.commands.v_x = cfg.commands.v_y = cfg.commands.w_z = (0.0, 0.0)
    cfg.gate.enabled = bool(gate)
    return cfg


def base_q(env) -> np.ndarray:
    return env.sim.state_0.joint_q.numpy().reshape(env.num_envs, 19)


@pytest.fixture(scope="module")
def standing_env():
    return LowLevelEnv(quiet_cfg(2))


def test_robot_stands_two_seconds_under_default_pd(standing_env):
    env = standing_env
    zero = torch.zeros(env.num_envs, 12)
    start = base_q(env)[:, :3].copy()
    heights = []
    for _ in range(100):  # 2 s at 50 Hz
        env.step(zero)
        heights.append(base_q(env)[:, 2].copy())
        assert env.sim.fall_contact.numpy().sum() == 0
        # nothing but the feet touches the ground
        n = env.sim.contacts.rigid_contact_count.numpy()[0]
        kinds = env.sim.layout.shape_kind
        s0 = env.sim.contacts.rigid_contact_shape0.numpy()[:n]
        s1 = env.sim.contacts.rigid_contact_shape1.numpy()[:n]
        f = np.linalg.norm(env.sim.obs_last.contact_f.numpy()[:n, :3], axis=1)
        touching = f > 0
        robot_kinds = np.where(kinds[s0] == ck.SHAPE_GROUND, kinds[s1], kinds[s0])[touching]
        assert set(robot_kinds.tolist()) <= {ck.SHAPE_FOOT}
    heights = np.array(heights)
    last_second = heights[50:]
    assert np.ptp(last_second, axis=0).max() < 0.01, "base height still changing in the last second"
    drift = np.linalg.norm(base_q(env)[:, :2] - start[:, :2], axis=1)
    assert drift.max() < 0.05
    assert not env.done_t.any()
    nominal = aliengo.FOOT_RADIUS - foot_positions_base(aliengo.NOMINAL_Q)[:, 2].mean()
    sag = nominal - heights[-1].mean()
    print(f"standing height {heights[-1].mean():.4f} m, kinematic nominal {nominal:.4f} m, PD sag {sag * 100:.1f} cm")
    assert 0.0 < sag < 0.08
    # the four feet carry the weight
    weight = aliengo.TOTAL_MASS * 9.81
    np.testing.assert_allclose(env.sim.foot_force_norm.numpy().sum(1), weight, rtol=0.05)


@pytest.fixture(scope="module")
def random_env():
    cfg = LowLevelEnvConfig()
    cfg.sim.num_envs = 6
    cfg.sim.seed = 3
    return LowLevelEnv(cfg)


def _snapshot(env):
    return [a.numpy().copy() for a in (env.sim.state_0.joint_q, env.sim.state_0.joint_qd, env.policy_obs,
                                       env.sim.motor_strength, env.commands)]


def test_reset_of_a_subset_leaves_the_others_bit_identical(random_env):
    env = random_env
    gen = torch.Generator().manual_seed(0)
    for _ in range(5):
        env.step(torch.rand(env.num_envs, 12, generator=gen) - 0.5)
    before = _snapshot(env)
    mask = torch.tensor([1, 0, 1, 0, 0, 0], dtype=torch.bool)
    env.reset_worlds(mask)
    after = _snapshot(env)
    keep = ~mask.numpy()
    for b, a in zip(before, after):
        b, a = b.reshape(env.num_envs, -1), a.reshape(env.num_envs, -1)
        np.testing.assert_array_equal(a[keep], b[keep])
    q = after[0].reshape(env.num_envs, 19)
    np.testing.assert_allclose(q[mask.numpy(), :2], 0.0)  # reset worlds start at their origin
    assert (env.episode_length_buf[mask] == 0).all()


def test_two_runs_with_one_seed_are_identical():
    def rollout():
        cfg = LowLevelEnvConfig()
        cfg.sim.num_envs = 3
        cfg.sim.seed = 11
        env = LowLevelEnv(cfg)
        gen = torch.Generator().manual_seed(5)
        out = []
        for _ in range(30):
            obs, rew, done, _ = env.step(2 * torch.rand(3, 12, generator=gen) - 1)
            out.append(torch.cat([obs["critic"].flatten(), rew, done]).clone())
        return torch.stack(out)

    a, b = rollout(), rollout()
    assert torch.equal(a, b)


def test_nan_world_is_reset_and_counted_not_propagated(random_env):
    env = random_env
    qd = env.sim.state_0.joint_qd.numpy().reshape(env.num_envs, 18)
    others_before = base_q(env).copy()
    qd[2, 7] = np.nan
    env.sim.state_0.joint_qd.assign(qd.ravel())
    count = env.non_finite_resets
    obs, rew, done, extras = env.step(torch.zeros(env.num_envs, 12))
    assert env.non_finite_resets == count + 1
    assert done[2] == 1 and extras["time_outs"][2] == 0
    for group in ("policy", "critic", "amp"):
        assert torch.isfinite(obs[group]).all()
    assert torch.isfinite(rew).all()
    assert np.isfinite(base_q(env)).all()
    assert np.isfinite(env.sim.state_0.joint_qd.numpy()).all()
    assert not np.allclose(base_q(env)[[0, 1]], others_before[[0, 1]])  # the others kept simulating


def test_random_actions_never_crash(random_env):
    env = random_env
    gen = torch.Generator().manual_seed(1)
    dones = 0
    for _ in range(150):
        obs, rew, done, extras = env.step(6 * torch.rand(env.num_envs, 12, generator=gen) - 3)
        assert torch.isfinite(obs["policy"]).all() and torch.isfinite(rew).all()
        dones += int(done.sum())
        log = extras["log"]
        if done.any():  # one entry per ended episode, so rsl_rl's mean is a mean over episodes
            assert set(log) >= {"/reward/track_lin_vel_xy", "/termination/fall"}
            assert log["/termination/fall"].shape == (int(done.sum()),)
            torch.testing.assert_close(log["/termination/fall"] + log["/termination/timeout"],
                                       torch.ones(int(done.sum())))
        else:
            assert log == {}
    assert dones > 0, "violent random actions should end episodes"
    assert extras["amp_terminal"].shape == (env.num_envs, 43)


def test_vecenv_interface(random_env):
    env = random_env
    obs = env.get_observations()
    assert obs["policy"].shape == (6, 45) and obs["critic"].shape == (6, 48) and obs["amp"].shape == (6, 43)
    assert env.num_actions == 12 and env.max_episode_length == 1000
    assert env.episode_length_buf.dtype == torch.int32
    with pytest.raises(ValueError, match="actions must have shape"):
        env.step(torch.zeros(6, 11))


@pytest.fixture(scope="module")
def gate_env():
    return LowLevelEnv(quiet_cfg(2, gate=True))


def _set_gate(env, rows):
    g = np.asarray(rows, np.float32)
    env.sim.set_gates(wp.array(np.ones(env.num_envs, np.float32), dtype=float), wp.array(g, dtype=float))


def test_gate_collision_detected_when_a_leg_is_inside_a_bar(gate_env):
    env = gate_env
    env.reset_worlds(torch.ones(2, dtype=torch.bool))
    feet = env.sim.foot_pos_world.numpy()
    fl = feet[0, 0]
    # world 0: the left-front foot sits inside the bottom bar; world 1: the gate is 3 m away
    l_out, l_in = 0.8, 0.6
    bottom_bar_centre_z = 0.5 - (l_in + (l_out - l_in) / 2) / 2
    rows = [[fl[0], fl[1], fl[2] + (0.5 - bottom_bar_centre_z), l_out, l_in, 0.1], [3.0, 0.0, 0.5, l_out, l_in, 0.05]]
    _set_gate(env, rows)
    env.step(torch.zeros(2, 12))
    pts = env.sim.gate_contact_points.numpy()
    assert pts[0] > 0 and pts[1] == 0
    np.testing.assert_allclose(env.sim.gate.numpy(), np.asarray(rows, np.float32))


def test_gate_moves_for_a_subset_without_rebuilding(gate_env):
    env = gate_env
    env.reset_worlds(torch.ones(2, dtype=torch.bool))
    _set_gate(env, [[3.0, 0.0, 0.5, 0.8, 0.6, 0.05]] * 2)
    env.step(torch.zeros(2, 12))
    assert env.sim.gate_contact_points.numpy().sum() == 0
    feet = env.sim.foot_pos_world.numpy()
    new = env.sim.gate.numpy().copy()
    new[1, :3] = [feet[1, 3, 0], feet[1, 3, 1], feet[1, 3, 2] + 0.35]  # bottom bar around world 1's RR foot
    mask = np.array([0.0, 1.0], np.float32)
    env.sim.set_gates(wp.array(mask, dtype=float), wp.array(new, dtype=float))
    env.step(torch.zeros(2, 12))
    pts = env.sim.gate_contact_points.numpy()
    assert pts[0] == 0 and pts[1] > 0
    np.testing.assert_allclose(env.sim.gate.numpy()[0], [3.0, 0.0, 0.5, 0.8, 0.6, 0.05], rtol=1e-6)


def test_epa_horizon_events_are_counted_and_capacity_overflows_still_fail():
    import mujoco_warp

    env = LowLevelEnv(quiet_cfg(3))
    epa, narrow = int(mujoco_warp.OverflowType.EPA_HORIZON), int(mujoco_warp.OverflowType.NARROWPHASE)
    env.sim.overflow.assign(np.array([epa, 0, epa], np.int32))
    env.sim.check_overflow()  # a skipped convex pair is not a capacity: no error
    assert env.sim.epa_horizon_events == 2
    env.sim.check_overflow()  # the accumulator was cleared: nothing counted twice
    assert env.sim.epa_horizon_events == 2
    env.sim.overflow.assign(np.array([0, epa | narrow, 0], np.int32))
    with pytest.raises(RuntimeError, match=r"overflow in 1 world\(s\) \(first: \[1\].*NARROWPHASE"):
        env.sim.check_overflow()
    assert env.sim.epa_horizon_events == 3


def test_contact_overflow_fails_loudly():
    cfg = quiet_cfg(2)
    cfg.sim.nconmax = 2  # four feet need four contact points
    env = LowLevelEnv(cfg)
    message = r"overflow in 2 world\(s\).*BROADPHASE.*raise sim.nconmax \(now 2, 8 per world"
    with pytest.raises(RuntimeError, match=message):
        env.step(torch.zeros(2, 12))


def test_no_load_speed_scale_widens_the_torque_speed_line_the_sim_applies():
    """The config's no-load speed scale reaches the actuator kernel: at 14 rad/s a calf drives with the torque of
    the scaled line (42% of peak at scale 1.5, against 12.5% unscaled), and braking keeps the peak."""
    cfg = quiet_cfg(2)
    cfg.actuator.no_load_speed_scale = 1.5
    sim = LowLevelEnv(cfg).sim
    n = sim.num_envs
    q = sim.state_0.joint_q.numpy().reshape(n, 19)
    qd = np.zeros((n, 18), np.float32)
    qd[:, 6:] = 14.0
    qd[1, 6:] = -14.0
    target = np.tile(np.where(np.arange(12) < 6, 3.0, -3.0), (n, 1)).astype(np.float32)  # far off: torque clipped
    torques = wp.zeros((n, 12), dtype=float)
    wp.launch(actuator.pd_torques, (n, 12), [
        wp.array(q.ravel(), dtype=float), wp.array(qd.ravel(), dtype=float), wp.array(target, dtype=float),
        wp.array(target, dtype=float), wp.zeros(n, dtype=int), 0, 40.0, 1.0, wp.ones((n, 12), dtype=float),
        wp.zeros((n, 12), dtype=float), sim.motor_limits, torques, wp.zeros(n * 18, dtype=float)])
    pd = 40.0 * (target - q[:, 7:]) - qd[:, 6:]
    lo, hi = aliengo.motor_torque_bounds(qd[:, 6:], no_load_speed_scale=1.5)
    np.testing.assert_allclose(torques.numpy(), np.clip(pd, lo, hi), rtol=1e-5, atol=1e-4)
    calf = np.arange(12) % 3 == 2
    np.testing.assert_allclose(hi[0, calf], 44.4 * (1 - 14 / 24))
    assert not np.allclose(hi, aliengo.motor_torque_bounds(qd[:, 6:])[1]), "the scale must change the line"
    cfg.actuator.no_load_speed_scale = 0.0
    with pytest.raises(ValueError, match="no_load_speed_scale"):
        cfg.validate()


def test_flight_timer_counts_the_drop_from_a_high_start_and_resets_with_the_world():
    """Dropped from 0.6 m, the robot is airborne for its first steps: the flight timer (flight_duration's state) counts
    the consecutive all-feet-airborne steps in seconds and is zero on the ground; a world reset mid-flight starts
    its count again while the other world's runs on."""
    cfg = quiet_cfg(2)
    cfg.init.base_height = 0.6
    env = LowLevelEnv(cfg)
    zero = torch.zeros(env.num_envs, 12)
    dt = env.control_dt
    for _ in range(3):
        env.step(zero)
    np.testing.assert_allclose(env.flight_timer.numpy(), [3 * dt, 3 * dt], atol=1e-6)
    env.reset_worlds(torch.tensor([True, False]))
    np.testing.assert_allclose(env.flight_timer.numpy(), [0.0, 3 * dt], atol=1e-6)
    env.step(zero)
    np.testing.assert_allclose(env.flight_timer.numpy(), [dt, 4 * dt], atol=1e-6)
    airborne_run = np.array([1.0, 4.0])
    air_seen = []
    for _ in range(30):
        env.step(zero)
        air = env.sim.all_feet_air.numpy() != 0
        airborne_run = np.where(air, airborne_run + 1, 0)
        air_seen.append(air)
        np.testing.assert_allclose(env.flight_timer.numpy(), airborne_run * dt, atol=1e-6)
    air_seen = np.array(air_seen)
    assert air_seen[:3].all() and not air_seen[-5:].any(), "expected the drop to go on, then a landing"
