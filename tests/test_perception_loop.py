"""Vision in the loop on CPU (2 worlds, untrained low level): the camera schedule with latency and hold (a fake
detector stamps each frame with its capture time), the real detector's filtered estimate converging to the
ground truth in o_H, and `eval gate --perception camera` reporting both gate sources side by side."""

import argparse
import json

import numpy as np
import pytest
import torch
import warp as wp
from fakes import one_torch_thread  # noqa: F401 (autouse fixture)
from test_gate_env import rsl_rl_actor

from consjump import gate_cli
from consjump.envs.gate_env import GateEnv, GateEnvConfig
from consjump.perception.detector import GateEstimate
from consjump.perception.loop import CameraGateSource, CameraLoopConfig
from consjump.policy import untrained_low_level_policy

GATES = torch.tensor([[2.4, 0.3, 0.55, 0.9, 0.7, 0.02], [2.6, -0.4, 0.6, 0.8, 0.62, 0.02]])


@pytest.fixture(scope="module")
def env():
    cfg = GateEnvConfig()
    cfg.low.sim.num_envs = 2
    actor = untrained_low_level_policy(seed=1)
    return GateEnv(cfg, lambda obs: 0.3 * actor(obs))


class StampingDetector:
    """Detects a gate whose centre x is the capture time of the frame, so o_H tells which frame it shows."""

    def __init__(self, source):
        self.source = source

    def detect(self, rgb, depth, camera):
        t = self.source.step * self.source.dt
        return GateEstimate(True, center=np.array([t, 0.1, 0.5]), l_in=0.5, l_out=0.7, confidence=1.0)


@pytest.mark.parametrize("rate_hz, latency_s", [(30.0, 0.05), (10.0, 0.13)])
def test_observation_changes_only_at_camera_frames_after_the_latency(env, rate_hz, latency_s):
    cfg = CameraLoopConfig(rate_hz=rate_hz, latency_s=latency_s, width=32, height=24, noise=False,
                           filter_cutoff_hz=None)
    source = CameraGateSource(env, cfg)
    source.detector = StampingDetector(source)
    env.gate_source = source
    try:
        obs = env.reset_with_gates(GATES)["policy"]
        dt = env.low_dt
        frame_steps = [round(k / (rate_hz * dt)) for k in range(1, 100)]
        for step in range(1, 7):
            now = 5 * step * dt
            expected = [s * dt for s in frame_steps if s * dt + latency_s <= now + 1e-9]
            obs = env.step(torch.zeros(2, 2))[0]["policy"]
            observed = wp.to_torch(source.observed)
            if expected:
                torch.testing.assert_close(observed[:, 0], torch.full((2,), expected[-1]), atol=1e-6, rtol=0)
                torch.testing.assert_close(obs[:, 36:38], torch.tensor([[0.7, 0.5]] * 2))
            else:  # nothing published yet: the nominal gate (middle of the ranges) straight ahead
                base_x = wp.to_torch(env.sim.state_0.joint_q).view(2, -1)[:, 0]
                torch.testing.assert_close(observed[:, 0] - base_x, torch.full((2,), 3.0), atol=0.05, rtol=0)
                torch.testing.assert_close(observed[:, 2:5], torch.tensor([[0.565, 0.85, 0.68]] * 2))
    finally:
        env.gate_source = None
    torch.testing.assert_close(env.gate_t[:, :5], GATES[:, :5])  # the ground truth is left alone
    assert source.stats()["fallback_rate"] > 0.0


def test_real_detector_estimate_converges_to_the_ground_truth(env):
    source = CameraGateSource(env, CameraLoopConfig(width=320, height=240))
    env.gate_source = source
    try:
        obs = env.reset_with_gates(GATES)["policy"]
        for _ in range(5):
            obs = env.step(torch.zeros(2, 2))[0]["policy"]
    finally:
        env.gate_source = None
    observed = wp.to_torch(source.observed)
    assert (observed[:, :3] - GATES[:, :3]).norm(dim=1).max() < 0.03
    assert (observed[:, 3:5] - GATES[:, 3:5]).abs().max() < 0.03
    torch.testing.assert_close(obs[:, 36:38], observed[:, 3:5])
    stats = source.stats()
    assert stats["detection_rate"] > 0.6 and stats["centre_err_mean_m"] < 0.03
    assert stats["camera_updates"] == 15 and stats["views_per_update"] == 2


def test_bad_camera_config_is_rejected_before_anything_runs(env):
    with pytest.raises(ValueError, match="rate_hz must be in"):
        CameraGateSource(env, CameraLoopConfig(rate_hz=100.0))
    with pytest.raises(ValueError, match="filter_cutoff_hz"):
        CameraGateSource(env, CameraLoopConfig(rate_hz=10.0, filter_cutoff_hz=6.0))
    with pytest.raises(ValueError, match="width must be a positive integer"):
        CameraGateSource(env, CameraLoopConfig(width="wide"))


def test_cli_eval_gate_with_camera_reports_both_gate_sources(tmp_path, capsys):
    torch.save({"actor_state_dict": rsl_rl_actor(45, 12).state_dict(), "iter": 0}, tmp_path / "low.pt")
    torch.save({"actor_state_dict": rsl_rl_actor(38, 2).state_dict(), "iter": 0}, tmp_path / "high.pt")
    p = argparse.ArgumentParser()
    gate_cli.add_parsers(p.add_subparsers(dest="command"))
    out = tmp_path / "eval"
    args = p.parse_args(["eval-gate", str(tmp_path / "high.pt"), "--low", str(tmp_path / "low.pt"), "--suite",
                         "random", "--episodes", "2", "--num-envs", "2", "--perception", "camera", "--camera-set",
                         "width=160", "--camera-set", "height=120", "--set", "episode.episode_length_s=0.6",
                         "--out", str(out)])
    assert args.func(args) == 0
    report = json.load(open(out / "report.json"))
    for name in ("random", "overall"):
        assert set(report["side_by_side"][name]) == {"ground-truth", "camera"}
        assert report["side_by_side"][name]["camera"]["episodes"] == 2
    assert report["ground_truth"]["suites"]["random"]["episodes"] == 2
    assert report["perception"]["camera"]["width"] == 160 and report["perception"]["camera_updates"] > 0
    assert all((out / "ground-truth" / name).is_file() for name in report["ground_truth"]["plots"])
    printed = capsys.readouterr().out
    assert "ground-truth gate:" in printed and "perception: detection rate" in printed
    with pytest.raises(ValueError, match="--camera-set needs --perception camera"):
        args.perception = "ground-truth"
        args.func(args)
