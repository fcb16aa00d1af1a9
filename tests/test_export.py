"""consjump.policy and `consjump export low`: the rebuilt actor is rsl_rl's, the TorchScript and ONNX exports
reproduce it, the contract says what a deployment needs, and bad checkpoints fail clearly."""

import argparse
import json

import numpy as np
import onnx
import pytest
import torch
from tensordict import TensorDict

from consjump import export
from consjump.export import ATOL, RTOL, _training_config, contract, export_low
from consjump.low_cli import add_export_low_args, run_export_low
from consjump.policy import load_low_level_policy, load_policy
from consjump.scenes import aliengo
from fakes import one_torch_thread  # noqa: F401 (autouse fixture)
from onnx.reference import ReferenceEvaluator
from rsl_rl.models import MLPModel


def rsl_rl_actor(obs_dim: int = 45, seed: int = 0) -> MLPModel:
    """The actor `consjump train low` builds (training.amp: MLPModel [512, 256, 128] ELU, Gaussian head), with
    normaliser statistics far from identity so a missing or wrong normaliser shows."""
    torch.manual_seed(seed)
    model = MLPModel(TensorDict({"policy": torch.zeros(1, obs_dim)}, batch_size=[1]), {"actor": ["policy"]},
                     "actor", aliengo.NUM_JOINTS, [512, 256, 128], "elu", True,
                     {"class_name": "GaussianDistribution", "init_std": 1.0, "std_type": "scalar"})
    model.obs_normalizer.update(torch.randn(64, obs_dim) * torch.linspace(0.1, 3.0, obs_dim) + 0.5)
    return model.eval()


def write_rsl_rl_checkpoint(path, obs_dim: int = 45, seed: int = 0) -> MLPModel:
    """An untrained checkpoint in rsl_rl's OnPolicyRunner layout (the parts inference reads)."""
    model = rsl_rl_actor(obs_dim, seed)
    torch.save({"actor_state_dict": model.state_dict(), "iter": 0, "infos": None}, path)
    return model


def rsl_rl_mean_action(model: MLPModel, obs: torch.Tensor) -> torch.Tensor:
    with torch.no_grad():
        return model(TensorDict({"policy": obs}, batch_size=[obs.shape[0]]))


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    path = tmp_path_factory.mktemp("ckpt") / "model_0.pt"
    return path, write_rsl_rl_checkpoint(path)


@pytest.fixture(scope="module")
def exported(checkpoint, tmp_path_factory):
    out = tmp_path_factory.mktemp("export")
    p = argparse.ArgumentParser()
    add_export_low_args(p)
    assert run_export_low(p.parse_args([str(checkpoint[0]), "--out", str(out)])) == 0
    return out


def test_rebuilt_actor_is_rsl_rls_deterministic_actor(checkpoint):
    path, model = checkpoint
    obs = torch.randn(32, 45) * 2
    actor = load_low_level_policy(path)
    with torch.no_grad():
        assert torch.allclose(actor(obs), rsl_rl_mean_action(model, obs), atol=1e-6, rtol=0)


def test_export_writes_torchscript_onnx_and_contract(exported):
    assert sorted(p.name for p in exported.iterdir()) == ["policy.json", "policy.onnx", "policy.pt"]
    c = json.loads((exported / "policy.json").read_text())
    assert c["joint_order"] == list(aliengo.JOINT_NAMES)
    assert c["action"]["action_scale"] == 0.25 and c["pd"]["kp"] == 40.0 and c["pd"]["kd"] == 1.0
    assert c["control_rate_hz"] == pytest.approx(50.0)
    assert c["nominal_q"]["RL_thigh_joint"] == 1.0 and c["input"]["normalised_inside"]
    layout = c["observation"]
    assert [e["name"] for e in layout][-1] == "command" and layout[-1]["stop"] == 45
    assert all(a["stop"] == b["start"] for a, b in zip(layout, layout[1:]))
    assert max(c["verification"]["max_abs_diff"].values()) <= ATOL  # an untrained actor's outputs are small
    assert (c["verification"]["atol"], c["verification"]["rtol"]) == (ATOL, RTOL)
    assert c["checkpoint"]["iteration"] == 0 and len(c["checkpoint"]["sha256"]) == 64


def test_exports_reproduce_the_torch_actor(checkpoint, exported):
    _, model = checkpoint
    obs = torch.randn(100, 45) * 3
    expected = rsl_rl_mean_action(model, obs)
    scripted = torch.jit.load(str(exported / "policy.pt"))
    with torch.no_grad():
        assert (scripted(obs) - expected).abs().max() <= 1e-5
    onnx.checker.check_model(onnx.load(str(exported / "policy.onnx")), full_check=True)
    out = ReferenceEvaluator(str(exported / "policy.onnx")).run(None, {"obs": obs.numpy()})[0]
    assert out.shape == (100, 12) and np.abs(out - expected.numpy()).max() <= 1e-5
    # the exported TorchScript is itself a loadable policy for eval / the gate task
    again = load_low_level_policy(exported / "policy.pt")
    with torch.no_grad():
        assert (again(obs) - expected).abs().max() <= 1e-5


def test_an_actor_with_large_outputs_exports_within_the_relative_bound(tmp_path):
    """A trained actor's outputs reach ~20, where float32 sums of ONNX and torch differ by more than ATOL (the
    shipped low level's did); scaled 1000x, this one's differ by far more, but not by more than float32 rounding
    of outputs that size, which the check accepts."""
    model = rsl_rl_actor()
    with torch.no_grad():
        last = [m for m in model.modules() if isinstance(m, torch.nn.Linear)][-1]
        last.weight.mul_(1000.0)
        last.bias.mul_(1000.0)
    torch.save({"actor_state_dict": model.state_dict(), "iter": 5, "infos": None}, tmp_path / "model_5.pt")
    c = export_low(tmp_path / "model_5.pt", tmp_path / "out")
    obs = torch.randn(256, 45, generator=torch.Generator().manual_seed(1)) * 2
    expected = rsl_rl_mean_action(model, obs).numpy()
    got = ReferenceEvaluator(str(tmp_path / "out" / "policy.onnx")).run(None, {"obs": obs.numpy()})[0]
    scale = np.abs(expected).max()
    assert scale > 500 and np.abs(got - expected).max() > ATOL  # an absolute bound alone would refuse it
    assert np.abs(got - expected).max() <= ATOL + RTOL * scale
    assert c["verification"]["bound"] > ATOL + RTOL * 500  # the export's own batch: outputs that size too
    assert c["checkpoint"]["iteration"] == 5


def test_a_failed_export_leaves_the_earlier_one_as_it_was(tmp_path, checkpoint, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "policy.pt").write_bytes(b"earlier export")

    def differs(*args, **kwargs):
        raise RuntimeError("exported policy differs from the torch actor")

    monkeypatch.setattr(export, "verify_exports", differs)
    with pytest.raises(RuntimeError, match="differs"):
        export_low(checkpoint[0], out)
    assert [p.name for p in out.iterdir()] == ["policy.pt"]  # no .onnx, no contract, no staging folder left
    assert (out / "policy.pt").read_bytes() == b"earlier export"


def test_mismatched_observation_size_fails_clearly(tmp_path):
    path = tmp_path / "model_3.pt"
    write_rsl_rl_checkpoint(path, obs_dim=48)
    with pytest.raises(ValueError, match=r"'actor' observation size mismatch: checkpoint has 48, the env gives 45"):
        load_low_level_policy(path)
    with pytest.raises(ValueError, match="observation size mismatch"):
        export_low(path, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_bad_inputs_fail_clearly(tmp_path, exported):
    with pytest.raises(FileNotFoundError, match="low-level checkpoint not found"):
        export_low(tmp_path / "missing.pt", tmp_path / "out")
    with pytest.raises(ValueError, match="already a TorchScript export"):
        export_low(exported / "policy.pt", tmp_path / "out")
    with pytest.raises(ValueError, match=r"returns shape \(1, 12\) for one observation, expected \(1, 2\)"):
        load_policy(exported / "policy.pt", 45, 2, "high-level")


def test_contract_uses_the_runs_training_config(tmp_path):
    (tmp_path / "config.json").write_text(json.dumps(
        {"env": {"actuator": {"kp": 30.0, "kd": 0.8, "action_scale": 0.3}, "sim": {"control_dt": 0.01}}}))
    cfg, source = _training_config(tmp_path / "model_7.pt")
    assert (cfg.actuator.kp, cfg.actuator.kd, cfg.actuator.action_scale, cfg.sim.control_dt) == (30.0, 0.8, 0.3, 0.01)
    assert source.endswith("config.json")
    _, source = _training_config(tmp_path / "elsewhere" / "model_7.pt")
    assert source.startswith("defaults")
    # a shipped policy keeps its run's config beside it as training_config.json
    shipped = tmp_path / "shipped"
    shipped.mkdir()
    (shipped / "training_config.json").write_text(json.dumps({"env": {"actuator": {"kp": 45.0}}}))
    cfg, source = _training_config(shipped / "policy.pt")
    assert cfg.actuator.kp == 45.0 and source.endswith("training_config.json")


def test_contract_states_the_no_load_speeds_the_policy_was_trained_with(tmp_path):
    """A run trained on a scaled torque-speed line exports that line, not the URDF's velocity limits."""
    (tmp_path / "config.json").write_text(json.dumps({"env": {"actuator": {"no_load_speed_scale": 1.5}}}))
    checkpoint = tmp_path / "model_7.pt"
    checkpoint.write_bytes(b"not read beyond its hash")
    stated = contract(checkpoint, 7, {}, {})["no_load_speed"]
    expected = [20.0 * 1.5, 20.0 * 1.5, 16.0 * 1.5] * aliengo.NUM_LEGS
    assert list(stated) == list(aliengo.JOINT_NAMES)
    np.testing.assert_allclose(list(stated.values()), expected)
