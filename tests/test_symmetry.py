"""The gate task's mirror map (consjump.training.symmetry) against the task itself: the o_H kernel run on a world
mirrored through the x-z plane gives the mirror of the o_H of the world, and a mirrored joint configuration puts
the feet where the numpy forward kinematics mirrors them."""

from types import SimpleNamespace

import numpy as np
import pytest
import torch
from kernel_calls import high_level_observations
from reference import random_gates, random_states
from tensordict import TensorDict

from consjump.kernels import gate_events as ge
from consjump.kinematics import foot_positions_base
from consjump.scenes import aliengo
from consjump.training.symmetry import LEG_MIRROR, joint_mirror, mirror_gate_batch, symmetry_cfg

REFLECT_Y = np.array([1.0, -1.0, 1.0])


def fake_env(gate_distance_obs=False, offset=(1.2, 0.3), w_z=(-1.57, 1.57)):
    actions = SimpleNamespace(offset=offset, w_z=w_z)
    return SimpleNamespace(cfg=SimpleNamespace(actions=actions, gate_distance_obs=gate_distance_obs))


def mirror_world(q, qd, gate):
    """The state and gate reflected through the world's x-z plane, written out term by term."""
    j_index, j_sign = joint_mirror()
    qm, qdm, gm = q.copy(), qd.copy(), gate.copy()
    qm[:, :3] = q[:, :3] * REFLECT_Y
    qm[:, 3:7] = q[:, 3:7] * [-1.0, 1.0, -1.0, 1.0]  # xyzw: R -> M R M with M = diag(1, -1, 1)
    qm[:, 7:] = q[:, 7:][:, j_index] * j_sign
    qdm[:, :3] = qd[:, :3] * REFLECT_Y
    qdm[:, 3:6] = qd[:, 3:6] * -REFLECT_Y  # an axial vector: (-x, y, -z)
    qdm[:, 6:] = qd[:, 6:][:, j_index] * j_sign
    gm[:, 1] = -gate[:, 1]
    return qm, qdm, gm


def observe(q, qd, gate, last, gate_distance_obs):
    pol, cri = high_level_observations(q, qd, gate, last, gate_distance_obs)
    return TensorDict({"policy": torch.from_numpy(pol), "critic": torch.from_numpy(cri)}, batch_size=[len(q)])


def test_joint_mirror_puts_each_foot_at_the_mirror_of_its_twin():
    q = np.random.default_rng(0).uniform(-1.2, 1.2, (64, aliengo.NUM_JOINTS))
    index, sign = joint_mirror()
    feet, feet_m = foot_positions_base(q), foot_positions_base(q[:, index] * np.array(sign))
    np.testing.assert_allclose(feet_m, feet[:, list(LEG_MIRROR)] * REFLECT_Y, atol=1e-12)


@pytest.mark.parametrize("gate_distance_obs", [False, True])
def test_mirrored_world_observes_the_mirrored_o_h(gate_distance_obs):
    rng = np.random.default_rng(1)
    n, offset = 32, np.array([1.2, 0.3])
    q, qd = random_states(rng, n)
    gate = random_gates(rng, n)
    raw = rng.normal(size=(n, 2)).astype(np.float32)  # last raw outputs; the command is raw + offset
    raw_m = (raw + offset) * [1.0, -1.0] - offset  # the mirrored command (v_x, -w_z), as a raw output
    obs = observe(q, qd, gate, raw, gate_distance_obs)
    obs_m = observe(*mirror_world(q, qd, gate), raw_m, gate_distance_obs)
    env = fake_env(gate_distance_obs, tuple(offset))
    both, actions = mirror_gate_batch(env, obs, torch.from_numpy(raw))
    assert both.batch_size == (2 * n,) and actions.shape == (2 * n, 2)
    for key in ("policy", "critic"):
        torch.testing.assert_close(both[key][:n], obs[key])
        torch.testing.assert_close(both[key][n:], obs_m[key], rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(actions[n:], torch.from_numpy(raw_m.astype(np.float32)))
    again, again_a = mirror_gate_batch(env, both[n:], actions[n:])  # a mirror's mirror is the original
    torch.testing.assert_close(again["critic"][n:], obs["critic"], rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(again_a[n:], torch.from_numpy(raw), rtol=1e-6, atol=1e-6)


def test_either_half_may_be_absent():
    obs = TensorDict({"policy": torch.zeros(3, ge.POLICY_DIM)}, batch_size=[3])
    o, a = mirror_gate_batch(fake_env(), obs, None)
    assert a is None and o["policy"].shape == (6, ge.POLICY_DIM)
    o, a = mirror_gate_batch(fake_env(), None, torch.zeros(3, 2))
    assert o is None and a.shape == (6, 2)


def test_bad_symmetry_settings_fail_clearly():
    with pytest.raises(ValueError, match=r"actions.w_z.*\(-1.0, 1.5\)"):
        mirror_gate_batch(fake_env(w_z=(-1.0, 1.5)), None, torch.zeros(1, 2))
    with pytest.raises(ValueError, match="'height_scan'"):
        mirror_gate_batch(fake_env(), TensorDict({"height_scan": torch.zeros(1, 4)}, batch_size=[1]))
    with pytest.raises(ValueError, match="'both'"):
        symmetry_cfg("both")
    with pytest.raises(ValueError, match="--mirror-loss-coeff weighs --symmetry mirror-loss, not --symmetry augment"):
        symmetry_cfg("augment", 2.0)
    assert symmetry_cfg("off") is None
    with pytest.raises(ValueError, match="must be >= 0, got -1.0"):
        symmetry_cfg("mirror-loss", -1.0)
    assert symmetry_cfg("mirror-loss")["mirror_loss_coeff"] == 1.0
    assert symmetry_cfg("mirror-loss", 0.0)["mirror_loss_coeff"] == 0.0
    assert symmetry_cfg("augment")["use_data_augmentation"] and not symmetry_cfg("augment")["use_mirror_loss"]
    cfg = symmetry_cfg("mirror-loss", 2.5)
    assert cfg["use_mirror_loss"] and cfg["mirror_loss_coeff"] == 2.5 and not cfg["use_data_augmentation"]
