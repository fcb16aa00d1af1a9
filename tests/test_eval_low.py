"""`consjump eval low`: gait statistics on hand-made contact sequences, tracking errors against numpy on staged
traces, the issue bar, and an end-to-end run of an untrained checkpoint on a tiny suite."""

import argparse
import json

import cv2
import numpy as np
import pytest
import torch

from consjump.evaluation.low_level import (
    LowEvalSuite,
    LowLevelEnv,
    Trace,
    check_bar,
    command_grid,
    evaluate,
    gait_statistics,
    longest_run,
    steady_mask,
    suite_env_config,
    summarise,
    tracking_errors,
)
from consjump.low_cli import add_eval_low_args, run_eval_low
from consjump.policy import load_low_level_policy
from fakes import one_torch_thread  # noqa: F401 (autouse fixture)
from test_export import write_rsl_rl_checkpoint

DT = 0.02
TINY = LowEvalSuite(v_x=(0.4, 2.0), w_z=(0.0,), trials=1, episode_s=0.6, skip_s=0.1, gait_plot_s=0.4)


def cycle(pattern: str, repeats: int) -> np.ndarray:
    """Contact flags (T, 4) from a pattern of per-step columns, e.g. "1010" = FL and RL in stance."""
    steps = np.array([[c == "1" for c in step] for step in pattern.split()], dtype=bool)
    return np.tile(steps, (repeats, 1))


def stats(contact: np.ndarray, mask: np.ndarray | None = None) -> dict:
    c = torch.as_tensor(contact)[:, None]
    m = torch.ones(c.shape[:2], dtype=torch.bool) if mask is None else torch.as_tensor(mask)[:, None]
    return {k: v[0].numpy() for k, v in gait_statistics(c, m, DT).items()}


# -- gait statistics on hand-made sequences -------------------------------------------------------------------------
def test_pace_sequence():
    # FL+RL stance for 5 steps, then FR+RR for 5 steps: lateral pairs in phase, diagonals in anti-phase
    s = stats(cycle(" ".join(["1010"] * 5 + ["0101"] * 5), 4))
    np.testing.assert_allclose(s["duty_factor"], [0.5] * 4)
    assert s["lateral_agreement"] == 1.0 and s["diagonal_agreement"] == 0.0 and s["front_rear_agreement"] == 0.0
    assert s["airborne_fraction"] == 0.0 and s["longest_flight_s"] == 0.0


def test_trot_sequence_with_double_support():
    # FL+RR 4 steps, all four 1 step, FR+RL 4 steps, all four 1 step
    s = stats(cycle(" ".join(["1001"] * 4 + ["1111"] + ["0110"] * 4 + ["1111"]), 3))
    np.testing.assert_allclose(s["duty_factor"], [0.6] * 4)
    assert s["diagonal_agreement"] == pytest.approx(1.0)
    assert s["lateral_agreement"] == pytest.approx(0.2)  # only the double-support steps agree


def test_bound_with_flights():
    # front pair 3 steps, flight 4, rear pair 3, flight 2: duty 0.3, airborne 6/12, longest flight 4 steps
    s = stats(cycle(" ".join(["1100"] * 3 + ["0000"] * 4 + ["0011"] * 3 + ["0000"] * 2), 2))
    np.testing.assert_allclose(s["duty_factor"], [0.25] * 4)
    assert s["front_rear_agreement"] == 1.0 and s["airborne_fraction"] == pytest.approx(0.5)
    assert s["longest_flight_s"] == pytest.approx(4 * DT)


def test_mask_excludes_steps_and_breaks_flights():
    contact = cycle("0000 " * 6 + "1111 " * 4, 1)
    mask = np.ones(10, dtype=bool)
    mask[2] = False  # splits the 6-step flight into 2 + 3 counted steps
    s = stats(contact, mask)
    assert s["longest_flight_s"] == pytest.approx(3 * DT)
    assert s["airborne_fraction"] == pytest.approx(5 / 9) and s["duty_factor"][0] == pytest.approx(4 / 9)
    empty = stats(contact, np.zeros(10, dtype=bool))
    assert np.isnan(empty["airborne_fraction"]) and np.isnan(empty["longest_flight_s"])


def test_longest_run_matches_a_loop():
    flags = torch.rand(50, 7, generator=torch.Generator().manual_seed(1)) < 0.6
    expected = []
    for col in flags.T.tolist():
        best = run = 0
        for f in col:
            run = run + 1 if f else 0
            best = max(best, run)
        expected.append(best)
    assert longest_run(flags).tolist() == expected


# -- tracking errors and the bar on staged traces -------------------------------------------------------------------
def staged_trace(suite: LowEvalSuite, seed: int = 0) -> Trace:
    """Random velocities around the suite commands; world 1 falls at step 7."""
    steps, n = suite.steps(DT), suite.num_worlds
    commands = suite.commands()
    gen = torch.Generator().manual_seed(seed)
    velocity = commands[None] + 0.1 * torch.randn(steps, n, 3, generator=gen)
    alive = torch.ones(steps, n, dtype=torch.bool)
    alive[7:, 1] = False
    contact = torch.rand(steps, n, 4, generator=gen) < 0.5
    return Trace(velocity, contact, alive, ~alive[-1], commands, DT)


def test_tracking_errors_match_numpy():
    suite = LowEvalSuite(v_x=(0.0, 1.0, 2.0), w_z=(-0.5, 0.5), trials=2, episode_s=0.4, skip_s=0.1)
    trace = staged_trace(suite)
    v, c, alive = trace.velocity.numpy(), trace.commands.numpy(), trace.alive.numpy()
    skip = suite.skip_steps(DT)
    use = alive.copy()
    use[:skip] = False
    ref = np.array([np.abs(v[use[:, w], w] - c[w]).mean(0) for w in range(suite.num_worlds)])
    err = tracking_errors(trace.velocity, trace.commands, steady_mask(trace.alive, skip)).numpy()
    np.testing.assert_allclose(err, ref, rtol=1e-5)
    report = summarise(trace, suite)
    per_bin = ref.reshape(6, 2, 3).mean(1)
    np.testing.assert_allclose([b["abs_vx_error"] for b in report["bins"]], per_bin[:, 0], rtol=1e-5)
    np.testing.assert_allclose([b["abs_wz_error"] for b in report["bins"]], per_bin[:, 2], rtol=1e-5)
    assert report["summary"]["mean_abs_vx_error"] == pytest.approx(per_bin[:, 0].mean(), rel=1e-5)
    assert report["summary"]["falls"] == 1 and report["bins"][0]["falls"] == 1
    assert report["summary"]["fall_rate"] == pytest.approx(1 / 12)
    assert [b["v_x"] for b in report["bins"]] == [0.0, 0.0, 1.0, 1.0, 2.0, 2.0]
    assert report["gait_by_speed"][2]["mean_v_x"] == pytest.approx(np.mean(
        [v[use[:, w], w, 0].mean() for w in range(8, 12)]), rel=1e-5)


def test_bar_passes_a_pacing_and_jumping_trace_and_fails_on_falls():
    suite = LowEvalSuite(v_x=(0.0, 0.6, 2.2), w_z=(0.0,), trials=2, episode_s=1.2, skip_s=0.2)
    steps = suite.steps(DT)
    pace = torch.as_tensor(cycle(" ".join(["1010"] * 5 + ["0101"] * 5), 6))[:steps]
    jump = torch.as_tensor(cycle(" ".join(["1100"] * 4 + ["0000"] * 8 + ["0011"] * 4 + ["0000"] * 4), 3))[:steps]
    contact = torch.stack([torch.ones_like(pace), torch.ones_like(pace), pace, pace, jump, jump], dim=1)
    commands = suite.commands()
    velocity = commands[None].expand(steps, -1, -1) + 0.05
    alive = torch.ones(steps, 6, dtype=torch.bool)
    trace = Trace(velocity, contact, alive, torch.zeros(6, dtype=torch.bool), commands, DT)
    bar = check_bar(summarise(trace, suite))
    assert bar["passed"], bar
    assert bar["criteria"]["flight_at_high_speed"]["value"][0]["longest_flight_s"] == pytest.approx(8 * DT)
    alive[30:, 3] = False
    fallen = Trace(velocity, contact, alive, ~alive[-1], commands, DT)
    criteria = check_bar(summarise(fallen, suite))["criteria"]
    assert not criteria["falls"]["passed"] and criteria["pace_at_low_speed"]["passed"]
    trot = contact.clone()
    trot[:, 2:4] = torch.as_tensor(cycle(" ".join(["1001"] * 5 + ["0110"] * 5), 6))[:steps, None]
    criteria = check_bar(summarise(Trace(velocity, trot, alive, ~alive[-1], commands, DT), suite))["criteria"]
    assert not criteria["pace_at_low_speed"]["passed"]
    # hopping with the four feet (nearly) together, like the first GPU policy, agrees on the lateral pairs a
    # little more than on the diagonal ones (1.0 vs 0.9 here): no pace either
    hop = contact.clone()
    hop[:, 2:4] = torch.as_tensor(cycle(" ".join(["1111"] * 3 + ["1010"] + ["0000"] * 6), 6))[:steps, None]
    criteria = check_bar(summarise(Trace(velocity, hop, alive, ~alive[-1], commands, DT), suite))["criteria"]
    assert not criteria["pace_at_low_speed"]["passed"]


def test_suite_grid_and_validation():
    assert command_grid(0.0, 2.4, 0.2)[-1] == 2.4 and len(command_grid(0.0, 2.4, 0.2)) == 13
    assert LowEvalSuite().w_z == (-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5)
    cmd = LowEvalSuite(v_x=(0.0, 1.0), w_z=(-1.0, 1.0), trials=2).commands()
    assert cmd[:, 0].tolist() == [0, 0, 0, 0, 1, 1, 1, 1] and cmd[:, 2].tolist() == [-1, -1, 1, 1] * 2
    with pytest.raises(ValueError, match="step > 0"):
        command_grid(0.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="skip_s"):
        LowEvalSuite(episode_s=1.0, skip_s=1.0).validate(DT)


# -- end to end -----------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def untrained(tmp_path_factory):
    path = tmp_path_factory.mktemp("ckpt") / "model_0.pt"
    write_rsl_rl_checkpoint(path, seed=3)
    return path


@pytest.fixture(scope="module")
def env():
    return LowLevelEnv(suite_env_config(TINY))


@pytest.fixture(scope="module")
def e2e(env, untrained, tmp_path_factory):
    out = tmp_path_factory.mktemp("eval")
    return evaluate(env, load_low_level_policy(untrained), TINY, out, meta={"checkpoint": str(untrained)}), out


def test_end_to_end_writes_report_and_plots(e2e):
    report, out = e2e
    saved = json.loads((out / "report.json").read_text())
    assert saved["summary"]["episodes"] == 2 and len(saved["bins"]) == 2 and len(saved["gait_by_speed"]) == 2
    assert saved["meta"]["randomization"]["motor_strength"] == [0.9, 1.1]  # randomisation stays on
    assert set(saved["bar"]["criteria"]) == {"tracking_v_x", "tracking_w_z", "falls", "pace_at_low_speed",
                                             "flight_at_high_speed"}
    assert saved["plots"] == report["plots"] and len(report["plots"]) == 5
    for name in report["plots"]:
        img = cv2.imread(str(out / name))
        assert img is not None and img.shape[0] > 100, name
    assert all(0 <= b["fall_rate"] <= 1 for b in saved["bins"])


def test_rollout_hook_sees_every_steps_observations(env, untrained):
    from consjump.evaluation.low_level import _CRITIC_LIN_VEL_XY, rollout

    seen = []
    trace = rollout(env, load_low_level_policy(untrained), TINY,
                    on_step=lambda t, obs: seen.append((t, obs["critic"][:, _CRITIC_LIN_VEL_XY].clone(),
                                                        obs["amp"].shape)))
    assert [t for t, _, _ in seen] == list(range(TINY.steps(DT)))
    assert all(shape == (TINY.num_worlds, 43) for _, _, shape in seen)
    # the hook's observations are the ones the trace recorded, step by step
    torch.testing.assert_close(torch.stack([v for _, v, _ in seen]), trace.velocity[:, :, :2])


def test_env_that_does_not_fit_the_suite_fails_clearly(env, untrained, tmp_path):
    bigger = LowEvalSuite(v_x=TINY.v_x, w_z=TINY.w_z, trials=3, episode_s=TINY.episode_s, skip_s=TINY.skip_s)
    with pytest.raises(ValueError, match="the suite needs 6 worlds .* the env has 2; build it from"):
        evaluate(env, load_low_level_policy(untrained), bigger, tmp_path)
    longer = LowEvalSuite(v_x=TINY.v_x, w_z=TINY.w_z, trials=1, episode_s=30.0, skip_s=TINY.skip_s)
    with pytest.raises(ValueError, match="times out after"):
        evaluate(env, load_low_level_policy(untrained), longer, tmp_path)


def test_cli_reproduces_the_seeded_suite_in_a_fresh_env(e2e, untrained, tmp_path, capsys):
    p = argparse.ArgumentParser()
    add_eval_low_args(p)
    args = p.parse_args([str(untrained), "--out", str(tmp_path), "--v-x", "0.4", "2.0", "1.6", "--w-z", "0", "0",
                         "1", "--trials", "1", "--episode-s", "0.6", "--skip-s", "0.1", "--seed", str(TINY.seed)])
    assert run_eval_low(args) == 0
    out = capsys.readouterr().out
    assert "issue bar: not passed" in out and "tracking_v_x (<= 0.1)" in out
    saved = json.loads((tmp_path / "report.json").read_text())
    assert saved["meta"]["suite"]["v_x"] == [0.4, 2.0]
    assert saved["summary"] == e2e[0]["summary"]
