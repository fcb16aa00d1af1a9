"""The actuator network option: TorchScript loading and validation, the Warp MLP against torch, history shifting
across substeps, reset of the history, and an env stepping with it (CPU)."""

from itertools import pairwise

import numpy as np
import pytest
import torch
import warp as wp

from consjump.actuator_net import load_actuator_net
from consjump.config import LowLevelEnvConfig
from consjump.envs.low_level import LowLevelEnv
from consjump.kernels import actuator
from consjump.scenes import aliengo
from tests.kernel_calls import arr
from tests.reference import motor_clip, random_states

N = 32
DEV = "cpu"
MOTOR_LIMITS = np.stack([aliengo.TORQUE_LIMITS, aliengo.VELOCITY_LIMITS], 1).astype(np.float32)


def save_mlp(path, sizes, act=torch.nn.Softsign, scale=1.0, extra=None):
    torch.manual_seed(0)
    layers = []
    for k, (a, b) in enumerate(pairwise(sizes)):
        layers.append(torch.nn.Linear(a, b))
        if k < len(sizes) - 2:
            layers.append(act())
    net = torch.nn.Sequential(*layers)
    with torch.no_grad():
        net[-1].weight.mul_(scale)
    torch.jit.save(torch.jit.script(net), str(path), _extra_files=extra or {})
    return net


@pytest.fixture
def net_file(tmp_path):
    path = tmp_path / "actuator.pt"
    return path, save_mlp(path, [6, 32, 32, 1], scale=800.0)  # large enough to hit the torque limits


def launch(net, q, qd, prev, new, delay, substep, strength, offset, err_hist, vel_hist):
    torques = wp.zeros((N, 12), dtype=float, device=DEV)
    joint_f = wp.zeros(N * 18, dtype=float, device=DEV)
    wp.launch(actuator.net_torques, (N, 12), [
        arr(q.ravel()), arr(qd.ravel()), arr(prev), arr(new), arr(delay, int), substep, net.weights, net.biases,
        net.layer_sizes, net.weight_offsets, net.bias_offsets, net.num_layers, net.activation, err_hist, vel_hist,
        arr(strength), arr(offset), arr(MOTOR_LIMITS, wp.vec2), torques, joint_f], device=DEV)
    return torques.numpy(), joint_f.numpy().reshape(N, 18)


def test_net_torques_match_torch_with_history_strength_and_clip(net_file):
    path, module = net_file
    net = load_actuator_net(path, device=DEV)
    rng = np.random.default_rng(0)
    prev = rng.uniform(-1, 1, (N, 12)).astype(np.float32)
    new = rng.uniform(-1, 1, (N, 12)).astype(np.float32)
    delay = rng.integers(0, 5, N).astype(np.int32)
    strength = rng.uniform(0.9, 1.1, (N, 12)).astype(np.float32)
    offset = rng.uniform(-0.02, 0.02, (N, 12)).astype(np.float32)
    err_h = rng.normal(size=(N, 12, 3)).astype(np.float32)
    vel_h = rng.normal(size=(N, 12, 3)).astype(np.float32)
    err_hist, vel_hist = arr(err_h, wp.vec3), arr(vel_h, wp.vec3)
    clipped = False
    for substep in range(4):
        q, qd = random_states(rng, N)
        torques, jf = launch(net, q, qd, prev, new, delay, substep, strength, offset, err_hist, vel_hist)
        target = np.where((substep < delay)[:, None], prev, new)
        err_h = np.concatenate([(target + offset - q[:, 7:])[..., None], err_h[..., :2]], axis=-1)
        vel_h = np.concatenate([qd[:, 6:, None], vel_h[..., :2]], axis=-1)
        np.testing.assert_allclose(err_hist.numpy(), err_h, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(vel_hist.numpy(), vel_h, rtol=1e-6, atol=1e-6)
        x = torch.from_numpy(np.concatenate([err_h, vel_h], axis=-1).reshape(-1, 6))
        with torch.no_grad():
            raw = module(x).numpy().reshape(N, 12)
        ref = motor_clip(strength * raw, qd[:, 6:])
        np.testing.assert_allclose(torques, ref, rtol=1e-4, atol=1e-3)
        np.testing.assert_allclose(jf[:, 6:], ref, rtol=1e-4, atol=1e-3)
        assert np.all(jf[:, :6] == 0.0)
        lo, hi = aliengo.motor_torque_bounds(qd[:, 6:])
        at_bound = (ref == lo) | (ref == hi)
        clipped |= bool(at_bound.any() and (~at_bound).any())
    assert clipped, "both clipped and unclipped torques must occur"


@pytest.mark.parametrize("act", ["tanh", "elu", "relu"])
def test_other_activations_read_from_the_modules(tmp_path, act):
    path = tmp_path / "a.pt"
    module = save_mlp(path, [6, 16, 1], act={"tanh": torch.nn.Tanh, "elu": torch.nn.ELU, "relu": torch.nn.ReLU}[act])
    net = load_actuator_net(path, device=DEV)
    assert actuator.NET_ACTIVATIONS[net.activation] == act
    rng = np.random.default_rng(1)
    q, qd = random_states(rng, N)
    zeros = np.zeros((N, 12), np.float32)
    err_hist, vel_hist = wp.zeros((N, 12), dtype=wp.vec3, device=DEV), wp.zeros((N, 12), dtype=wp.vec3, device=DEV)
    torques, _ = launch(net, q, qd, zeros, zeros, np.zeros(N, np.int32), 0, zeros + 1, zeros, err_hist, vel_hist)
    x = np.zeros((N, 12, 6), np.float32)
    x[..., 0], x[..., 3] = -q[:, 7:], qd[:, 6:]
    with torch.no_grad():
        ref = module(torch.from_numpy(x.reshape(-1, 6))).numpy().reshape(N, 12)
    np.testing.assert_allclose(torques, motor_clip(ref, qd[:, 6:]), rtol=1e-4, atol=1e-4)


def test_clear_history_only_for_masked_worlds():
    h = np.ones((4, 12, 3), np.float32)
    err_hist, vel_hist = arr(h, wp.vec3), arr(2 * h, wp.vec3)
    mask = wp.array([True, False, True, False, False], dtype=wp.bool, device=DEV)
    wp.launch(actuator.clear_net_history, (4, 12), [mask, err_hist, vel_hist], device=DEV)
    np.testing.assert_array_equal(err_hist.numpy()[:, 0, 0], [0, 1, 0, 1])
    np.testing.assert_array_equal(vel_hist.numpy()[:, 0, 0], [0, 2, 0, 2])


def test_env_with_net_actuator_steps_without_nan(net_file):
    path, _ = net_file
    cfg = LowLevelEnvConfig()
    cfg.sim.num_envs = 4
    cfg.actuator.model = "net"
    cfg.actuator.net_file = str(path)
    env = LowLevelEnv(cfg)
    torch.manual_seed(0)
    for _ in range(20):
        env.step(torch.randn(4, env.num_actions).clamp(-1, 1))
        assert np.isfinite(env.sim.state_0.joint_q.numpy()).all()
        assert np.isfinite(env.sim.torques.numpy()).all()


def quiet(cfg):
    cfg.sim.num_envs = 3
    r = cfg.randomization
    r.added_mass, r.motor_strength, r.motor_offset, r.latency = (0.0, 0.0), (1.0, 1.0), (0.0, 0.0), (0.0, 0.0)
    cfg.init.joint_noise = cfg.init.yaw_range = 0.0
    return cfg


def test_linear_net_reproduces_pd_in_the_env_and_reset_clears_history(tmp_path):
    """A single Linear layer with weights (kp, 0, 0, -kd, 0, 0) is the PD law: both envs must agree."""
    path = tmp_path / "pd.pt"
    lin = torch.nn.Linear(6, 1)
    with torch.no_grad():
        lin.weight.copy_(torch.tensor([[40.0, 0, 0, -1.0, 0, 0]]))
        lin.bias.zero_()
    torch.jit.save(torch.jit.script(torch.nn.Sequential(lin)), str(path))
    net_cfg = quiet(LowLevelEnvConfig())
    net_cfg.actuator.model, net_cfg.actuator.net_file, net_cfg.actuator.net_activation = "net", str(path), "tanh"
    pd_env, net_env = LowLevelEnv(quiet(LowLevelEnvConfig())), LowLevelEnv(net_cfg)
    actions = torch.zeros(3, 12)
    for _ in range(20):
        pd_env.step(actions)
        net_env.step(actions)
    np.testing.assert_allclose(net_env.sim.torques.numpy(), pd_env.sim.torques.numpy(), rtol=1e-4, atol=1e-3)
    np.testing.assert_allclose(net_env.sim.state_0.joint_q.numpy(), pd_env.sim.state_0.joint_q.numpy(), atol=1e-4)
    mask = torch.tensor([False, True, False])
    net_env.reset_worlds(mask)
    err = np.abs(net_env.sim.err_hist.numpy()).sum(axis=(1, 2))
    assert err[1] == 0.0 and err[0] > 0 and err[2] > 0


@pytest.mark.parametrize("sizes, match", [
    ([5, 32, 1], "input size 5, expected 6"),
    ([6, 65, 1], "65 units, at most 64"),
    ([6, 32, 2], "output size 2, expected 1"),
])
def test_bad_network_shapes_are_refused(tmp_path, sizes, match):
    path = tmp_path / "bad.pt"
    save_mlp(path, sizes)
    with pytest.raises(ValueError, match=match) as e:
        load_actuator_net(path, device=DEV)
    assert str(path) in str(e.value)


def test_missing_file_activation_and_config_are_refused(tmp_path):
    with pytest.raises(ValueError, match="not found"):
        load_actuator_net(tmp_path / "none.pt", device=DEV)
    path = tmp_path / "lin.pt"
    save_mlp(path, [6, 1])
    with pytest.raises(ValueError, match="no activation"):
        load_actuator_net(path, device=DEV)
    assert load_actuator_net(path, activation="tanh", device=DEV).num_layers == 1
    meta = tmp_path / "meta.pt"
    save_mlp(meta, [6, 1], extra={"activation": "elu"})
    assert load_actuator_net(meta, device=DEV).activation == actuator.NET_ACTIVATIONS.index("elu")
    soft = tmp_path / "soft.pt"
    save_mlp(soft, [6, 8, 1], extra={"activation": "softsign"})
    with pytest.raises(ValueError, match="conflicting"):
        load_actuator_net(soft, activation="relu", device=DEV)
    cfg = LowLevelEnvConfig()
    cfg.actuator.model = "net"
    with pytest.raises(ValueError, match="net_file"):
        cfg.validate()
    cfg.actuator.model = "mlp"
    with pytest.raises(ValueError, match="'pd' or 'net'"):
        cfg.validate()
