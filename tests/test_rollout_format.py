"""Rollout format: record -> save -> load round trip on a real LowLevelEnv, the recorder API, atomic writes, and
clear errors for missing, truncated, foreign, wrong-version and inconsistent files."""

from __future__ import annotations

import functools
import json
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import pytest

from consjump import rollout as ro
from consjump.rollout import RolloutError, RolloutRecorder, load_rollout

STEPS = 30


@functools.lru_cache(maxsize=1)
def shared_recording():
    """One small recording per test process (zero and random policies, one world each, gates), reused by the
    viewer and USD tests: (rollout, saved path, the env's final body_q)."""
    from consjump.config import LowLevelEnvConfig
    from consjump.envs.low_level import LowLevelEnv
    from consjump.record import place_random_gates, random_policy, record_low_level, zero_policy

    cfg = LowLevelEnvConfig()
    cfg.sim.num_envs = 2
    cfg.gate.enabled = True
    cfg.init.yaw_range = 0.0
    cfg.gate.x = (1.2, 1.5)  # close enough to show up in the camera's view
    env = LowLevelEnv(cfg)
    place_random_gates(env, seed=3)
    rollout = record_low_level(env, {"zero": zero_policy(12), "random": random_policy(12, seed=1)}, STEPS)
    path = Path(tempfile.mkdtemp(prefix="consjump-rollout-")) / "run.rollout.npz"
    rollout.save(path)
    return rollout, path, env.sim.state_0.body_q.numpy().reshape(2, -1, 7)


@pytest.fixture(scope="module")
def recording():
    return shared_recording()


def test_round_trip_keeps_every_array_and_the_metadata(recording):
    rollout, path, _ = recording
    loaded = load_rollout(path)
    assert loaded.meta == json.loads(json.dumps(rollout.meta))
    assert set(loaded.arrays) == set(rollout.arrays)
    for name, a in rollout.arrays.items():
        np.testing.assert_array_equal(loaded[name], a, err_msg=name)
    assert loaded.model == rollout.model


def test_recording_holds_the_simulated_state(recording):
    rollout, _, final_body_q = recording
    assert rollout.num_steps == STEPS + 1 and rollout.num_worlds == 2
    np.testing.assert_array_equal(rollout["body_q"][-1], final_body_q)
    np.testing.assert_allclose(rollout["time"], np.arange(STEPS + 1) * 0.02)
    np.testing.assert_array_equal(rollout["joint_q"][:, :, :3], rollout["body_q"][:, :, 0, :3])
    assert [p.name for p in rollout.policies] == ["zero", "random"]
    assert [list(p.worlds) for p in rollout.policies] == [[0], [1]]
    assert rollout.meta["reward_terms"][0] == "track_lin_vel_xy"
    assert np.isnan(rollout["hl_action"]).all()  # no high level in a LowLevelEnv
    assert np.isfinite(rollout["gate"]).all() and np.isfinite(rollout["gate_bars"]).all()
    assert rollout["foot_contact"][15:, 0].mean() > 0.9  # the zero policy stands after settling


def test_model_description_draws_the_robot(recording):
    model = recording[0].model
    assert len(model.body_names) == 17 and model.body_names[0] == "trunk"
    types = {s.type for s in model.shapes}
    assert {"BOX", "CAPSULE", "SPHERE"} <= types
    assert all(0 <= s.body < 17 and len(s.xform) == 7 and len(s.color) == 3 for s in model.shapes)
    assert [s.type for s in model.static_shapes] == ["PLANE"]
    assert not any(s.name.startswith("gate_") for s in model.shapes + model.static_shapes)


def test_base_velocities_are_in_the_base_frame():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(5, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    v = rng.normal(size=(5, 3))
    x, y, z, w = q.T
    rot = np.stack([  # body -> world rotation matrices of the xyzw quaternions
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)
    np.testing.assert_allclose(ro.quat_rotate_inv(q, v), np.einsum("nji,nj->ni", rot, v), atol=1e-12)


def _tiny_recorder(**kw) -> RolloutRecorder:
    model = ro.ModelDescription(["trunk"], [ro.Shape("trunk", 0, "BOX", [0.3, 0.1, 0.05], [0, 0, 0, 0, 0, 0, 1],
                                                     [0.2, 0.4, 0.6])])
    return RolloutRecorder(model, 2, 0.1, **kw)


def _tiny_step(rec: RolloutRecorder, **extra) -> None:
    q = np.zeros((2, 19))
    q[:, 6] = 1.0
    rec.record_step(body_q=np.tile([0, 0, 0.4, 0, 0, 0, 1.0], (2, 1, 1)), joint_q=q, joint_qd=np.zeros((2, 18)),
                    **extra)


def test_recorder_fills_absent_arrays_and_checks_names_and_shapes():
    rec = _tiny_recorder(policies=[ro.PolicyGroup("a", [0]), ro.PolicyGroup("b", [1])], hl_action_names=("v", "w"))
    _tiny_step(rec, hl_action=np.ones((2, 2)))
    _tiny_step(rec)
    r = rec.finish()
    assert np.isnan(r["hl_action"][1]).all() and (r["hl_action"][0] == 1).all()
    assert np.isnan(r["gate"]).all() and (r["events"] == 0).all()
    np.testing.assert_allclose(r["time"], [0.0, 0.1])
    with pytest.raises(ValueError, match="unknown arrays"):
        _tiny_step(rec, colour=np.zeros(2))
    with pytest.raises(ValueError, match="torques has shape"):
        _tiny_step(rec, torques=np.zeros((2, 11)))
    with pytest.raises(ValueError, match="required arrays missing"):
        rec.record_step(body_q=np.zeros((2, 1, 7)))
    with pytest.raises(ValueError, match="cover worlds"):
        _tiny_recorder(policies=[ro.PolicyGroup("a", [0])])
    with pytest.raises(ValueError, match="no steps"):
        _tiny_recorder().finish()


def _tiny_file(tmp_path: Path) -> Path:
    rec = _tiny_recorder()
    _tiny_step(rec)
    return rec.finish().save(tmp_path / "tiny.npz")


def test_save_is_atomic(tmp_path, monkeypatch):
    path = _tiny_file(tmp_path)
    before = path.read_bytes()

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        load_rollout(path).save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.npz"]


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.npz"):
        load_rollout(tmp_path / "nope.npz")


def test_truncated_file_names_the_file(tmp_path):
    path = _tiny_file(tmp_path)
    data = path.read_bytes()
    for cut in (len(data) // 2, 100):
        bad = tmp_path / f"cut{cut}.npz"
        bad.write_bytes(data[:cut])
        with pytest.raises(RolloutError, match=f"cut{cut}.npz.*truncated or corrupt"):
            load_rollout(bad)


def test_foreign_files_are_rejected(tmp_path):
    other = tmp_path / "weights.npz"
    np.savez(other, w=np.zeros(3))
    with pytest.raises(RolloutError, match="weights.npz: not a ConsJump rollout"):
        load_rollout(other)
    text = tmp_path / "notes.npz"
    text.write_text("hello")
    with pytest.raises(RolloutError, match="notes.npz"):
        load_rollout(text)
    npy = tmp_path / "array.npz"
    with open(npy, "wb") as f:
        np.save(f, np.zeros(3))
    with pytest.raises(RolloutError, match="array.npz: not a ConsJump rollout"):
        load_rollout(npy)
    fmt = tmp_path / "fmt.npz"
    np.savez(fmt, meta=np.frombuffer(json.dumps({"format": "other.thing"}).encode(), np.uint8))
    with pytest.raises(RolloutError, match="fmt.npz.*format 'other.thing'"):
        load_rollout(fmt)


def _rewrite(src: Path, dst: Path, meta_edit=None, drop=None, reshape=None) -> Path:
    r = load_rollout(src)
    meta = dict(r.meta)
    if meta_edit:
        meta_edit(meta)
    arrays = {k: v for k, v in r.arrays.items() if k != drop}
    if reshape:
        arrays[reshape] = arrays[reshape][..., :-1]
    np.savez_compressed(dst, meta=np.frombuffer(json.dumps(meta).encode(), np.uint8), **arrays)
    return dst


def test_wrong_version_and_inconsistent_files(tmp_path):
    good = _tiny_file(tmp_path)
    with pytest.raises(RolloutError, match=r"v2.npz: rollout format version 2; this ConsJump reads version 1"):
        load_rollout(_rewrite(good, tmp_path / "v2.npz", meta_edit=lambda m: m.update(version=2)))
    with pytest.raises(RolloutError, match="nobody.npz: array 'body_q' missing"):
        load_rollout(_rewrite(good, tmp_path / "nobody.npz", drop="body_q"))
    with pytest.raises(RolloutError, match="short.npz: array 'torques' has shape"):
        load_rollout(_rewrite(good, tmp_path / "short.npz", reshape="torques"))
    with pytest.raises(RolloutError, match="nomodel.npz: incomplete metadata"):
        load_rollout(_rewrite(good, tmp_path / "nomodel.npz", meta_edit=lambda m: m.pop("model")))
    garbled = tmp_path / "garbled.npz"
    with zipfile.ZipFile(garbled, "w") as z:
        z.writestr("meta.npy", b"\x93NUMPY garbage")
    with pytest.raises(RolloutError, match="garbled.npz"):
        load_rollout(garbled)


def test_record_cli_writes_a_loadable_rollout(tmp_path, capsys):
    import argparse

    from consjump import viewer_cli

    parser = argparse.ArgumentParser()
    viewer_cli.add_parsers(parser.add_subparsers(dest="command"))
    out = tmp_path / "cli.npz"
    args = parser.parse_args(["record", "--policy", "zero", "--policy", "random", "--num-worlds", "1",
                              "--seconds", "0.1", "--out", str(out)])
    assert args.func(args) == 0
    r = load_rollout(out)
    assert r.num_steps == 6 and [p.name for p in r.policies] == ["zero", "random"]
    assert "wrote" in capsys.readouterr().out
    for bad, match in ((["record", "--out", str(out)], "checkpoint"),
                       (["record", "missing.pt", "--out", str(out)], "missing.pt"),
                       (["record", "--policy", "zero", "--policy", "zero", "--out", str(out)], "unique")):
        a = parser.parse_args(bad)
        with pytest.raises((ValueError, FileNotFoundError), match=match):
            a.func(a)


def test_events_passage_through_the_opening_only(recording):
    prev = np.array([[0.9, 0.0, 0.5], [0.9, 0.0, 0.9], [0.5, 0.0, 0.5]])
    cur = prev + [0.2, 0.0, 0.0]
    gate = np.tile([1.0, 0.0, 0.5, 0.8, 0.6, 0.05], (3, 1))
    assert ro.gate_passages(prev, cur, gate).tolist() == [True, False, False]  # through, over the top, short
    events = recording[0]["events"]
    assert not (events & ~np.uint8(sum(ro.EVENTS.values()))).any()
    assert not (events[:, 0] & ro.EVENTS["fall"]).any()  # the zero policy stands


def test_event_mask_ors_the_bits_of_the_set_flags():
    import torch

    events = ro.event_mask({"fall": np.array([True, False, False]), "reset": torch.tensor([True, True, False])})
    assert events.dtype == np.uint8
    assert events.tolist() == [4 | 16, 16, 0]
    with pytest.raises(ValueError, match="unknown events \\['jump'\\]"):
        ro.event_mask({"jump": np.array([True])})


def test_checkpoint_policy_rebuilds_the_actor(tmp_path):
    import torch
    from tensordict import TensorDict

    from consjump.record import checkpoint_policy

    torch.manual_seed(0)
    sd = {"mlp.0.weight": torch.randn(8, 45), "mlp.0.bias": torch.randn(8), "mlp.2.weight": torch.randn(12, 8),
          "mlp.2.bias": torch.randn(12), "obs_normalizer._mean": torch.randn(1, 45),
          "obs_normalizer._std": torch.rand(1, 45) + 0.5}
    path = tmp_path / "model_1.pt"
    torch.save({"actor_state_dict": sd}, path)
    act = checkpoint_policy(path, 12, 45)
    obs = TensorDict({"policy": torch.randn(3, 45)}, batch_size=[3])
    x = (obs["policy"] - sd["obs_normalizer._mean"]) / (sd["obs_normalizer._std"] + 1e-2)
    expected = torch.nn.functional.elu(x @ sd["mlp.0.weight"].T + sd["mlp.0.bias"]) @ sd["mlp.2.weight"].T
    torch.testing.assert_close(act(obs), expected + sd["mlp.2.bias"])
    hidden = torch.tanh(x @ sd["mlp.0.weight"].T + sd["mlp.0.bias"])  # the activation is the caller's to name
    torch.testing.assert_close(checkpoint_policy(path, 12, 45, "tanh")(obs),
                               hidden @ sd["mlp.2.weight"].T + sd["mlp.2.bias"])
    with pytest.raises(ValueError, match="model_1.pt.*observation size mismatch"):
        checkpoint_policy(path, 12, 48)
    with pytest.raises(ValueError, match="outputs 12 values, the env takes 6"):
        checkpoint_policy(path, 6, 45)
