"""Command-line pieces of the gate task, for consjump.cli to register: `train high`, `eval gate` and `demo`.

Each job is a pair add_<job>_args(parser) / run_<job>(args) -> exit code; errors are ValueError or
FileNotFoundError with a message naming the bad input (consjump.cli prints them)."""

from __future__ import annotations

import argparse
import os

from consjump.config import apply_overrides


def _env_cfg(args, num_envs: int, policy_checkpoint: str | None = None):
    """The gate env of a job; given the policy it evaluates or resumes, with that policy's interface as its training
    recorded it (o_H's gate distance, the action limits and offset, the decimation), then --set on top."""
    from consjump.envs.gate_env import gate_env_config

    return apply_overrides(gate_env_config(num_envs, args.device, args.seed, policy_checkpoint), args.set)


_SET_HELP = (
    "gate env config override, e.g. episode.post_passage_s=0.5, low.randomization.latency=(0,0) or "
    "rewards.weights.gate_collisions=-50"
)


def _add_set(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE", help=_SET_HELP)


# -- train high ---------------------------------------------------------------------------------------------------
def add_train_high_args(p: argparse.ArgumentParser) -> None:
    from consjump.training.high_level import LOG_ROOT
    from consjump.training.runs import add_common_train_args

    p.add_argument("--low", default=None, metavar="CHECKPOINT",
                   help="frozen low level: rsl_rl model_<it>.pt or a TorchScript export (a resume may leave it out: "
                        "then the low level its checkpoint was trained over, as its config records it)")
    add_common_train_args(p, LOG_ROOT, _SET_HELP)
    p.add_argument("--symmetry", choices=("off", "augment", "mirror-loss"), default="off",
                   help="the task's left-right symmetry (consjump.training.symmetry): mirrored samples in every "
                        "mini-batch (augment: for training from scratch; resumed from a lopsided policy it made the "
                        "gap wider, TRAINING.md session 21), or an auxiliary loss holding the actor to act alike on "
                        "both sides (mirror-loss, weight --mirror-loss-coeff)")
    p.add_argument("--mirror-loss-coeff", type=float, default=None,
                   help="weight of the --symmetry mirror-loss term (default 1)")


def run_train_high(args) -> int:
    from consjump.training.high_level import high_runner_cfg, train_high
    from consjump.training.runs import launch_ranks, resume_checkpoint, runner_cfg_from_args
    from consjump.training.symmetry import symmetry_cfg

    if (code := launch_ranks(args)) is not None:
        return code
    resume_from = resume_checkpoint(args)
    low = args.low or (resume_from and recorded_low(resume_from))
    if not low:
        raise ValueError("train high: --low CHECKPOINT is required" + (
            f" ({resume_from} has no config.json or training_config.json beside it that records low_checkpoint)"
            if resume_from else " (or resume with --checkpoint from a run that records its low level)"))
    cfg = _env_cfg(args, args.num_envs, resume_from)  # a resumed policy's outputs keep the commands they meant
    runner_cfg = runner_cfg_from_args(high_runner_cfg(), args)
    runner_cfg["algorithm"]["symmetry_cfg"] = symmetry_cfg(args.symmetry, args.mirror_loss_coeff)
    run_dir = train_high(low, cfg, runner_cfg, args.max_iterations, log_root=args.log_root,
                         run_name=args.run_name, resume_from=resume_from,
                         action_std=args.reset_action_std, fresh_critic=args.fresh_critic,
                         critic_warmup=args.critic_warmup, frozen_normalizer=args.freeze_actor_normalizer)
    if run_dir is not None:
        print(f"run folder: {run_dir}")
    return 0


# -- eval gate ----------------------------------------------------------------------------------------------------
def add_eval_gate_args(p: argparse.ArgumentParser) -> None:
    from consjump.evaluation.gate_suites import PERCEPTION_MODES, SUITES

    p.add_argument("checkpoint", help="high-level policy: rsl_rl model_<it>.pt or a TorchScript export")
    p.add_argument("--low", default=None, metavar="CHECKPOINT",
                   help="the frozen low level (default: low_checkpoint of the config.json or training_config.json "
                        "beside CHECKPOINT, else the shipped checkpoints/low/policy.pt)")
    p.add_argument("--suite", action="append", choices=SUITES, default=[],
                   help="suite to run (repeatable; default: all)")
    p.add_argument("--episodes", type=int, default=100, help="episodes of the random, height and moving suites")
    p.add_argument("--num-envs", type=int, default=16, help="episodes run in parallel")
    p.add_argument("--device", default="cpu")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--perception", choices=PERCEPTION_MODES, default="ground-truth",
                   help="gate geometry in o_H: ground truth, or 'camera': the filtered RGB-D detector output "
                        "(the suites then also run with ground truth, reported side by side)")
    p.add_argument("--camera-set", action="append", default=[], metavar="FIELD=VALUE",
                   help="camera loop override with --perception camera, e.g. rate_hz=10, latency_s=0.1, width=320, "
                        "height=240, noise=False, filter_cutoff_hz=None (see consjump.perception.loop)")
    p.add_argument("--out", default=None, help="report folder (default logs/eval/<date_time>_gate)")
    _add_set(p)


def recorded_low(checkpoint: str) -> str | None:
    """The low level a high level was trained over, as recorded (`low_checkpoint`) by its run's config.json or a
    shipped policy's training_config.json beside CHECKPOINT (None if neither records one). A relative recorded path
    is relative to that file's folder, so a shipped gate policy carries its frozen low level beside it: a gate
    policy is only as good as the low level it was trained over."""
    from consjump.training.runs import config_beside, recorded_low_checkpoint

    config, training = config_beside(checkpoint)
    path = recorded_low_checkpoint(config, training)
    if path is not None and not os.path.isfile(path):
        raise FileNotFoundError(f"{config}: low_checkpoint {training['low_checkpoint']!r} not found at {path} "
                                "(pass --low CHECKPOINT)")
    return path


def resolve_low_checkpoint(checkpoint: str, low: str | None) -> str:
    """--low if given; else the recorded low level (recorded_low); else the shipped low level."""
    from consjump.demo import DEFAULT_LOW

    return low if low is not None else recorded_low(checkpoint) or str(DEFAULT_LOW)


def run_eval_gate(args) -> int:
    from consjump.envs.gate_env import GateEnv, load_high_level_policy
    from consjump.policy import load_low_level_policy, torch_device
    from consjump.evaluation.gate_suites import SUITES, evaluate
    from consjump.training.runs import default_eval_dir

    camera = None
    if args.perception == "camera":
        from consjump.perception.loop import CameraLoopConfig

        camera = apply_overrides(CameraLoopConfig(), args.camera_set)
    elif args.camera_set:
        raise ValueError("--camera-set needs --perception camera")
    if args.episodes <= 0 or args.num_envs <= 0:
        raise ValueError(f"--episodes and --num-envs must be positive, got {args.episodes}, {args.num_envs}")
    suites = args.suite or list(SUITES)
    device = torch_device(args.device)
    cfg = _env_cfg(args, args.num_envs, args.checkpoint)
    high = load_high_level_policy(args.checkpoint, device=device, gate_distance_obs=cfg.gate_distance_obs)
    low_path = resolve_low_checkpoint(args.checkpoint, args.low)
    low = load_low_level_policy(low_path, device=device)
    cfg.record_inner_trace = True
    env = GateEnv(cfg, low)
    out = args.out or default_eval_dir("gate")
    report = evaluate(env, high, suites, args.episodes, args.seed, out, perception=args.perception,
                      meta={"checkpoint": os.path.abspath(args.checkpoint), "low": os.path.abspath(low_path)},
                      camera=camera)
    if "ground_truth" in report:
        print("ground-truth gate:")
        _print_suites(report["ground_truth"]["suites"])
        print(f"camera gate ({report['perception']['renderer']}):")
    _print_suites(report["suites"])
    if "perception" in report:
        _print_perception(report["perception"])
    print(f"report: {os.path.join(out, 'report.json')}")
    return 0


def _print_suites(suites: dict) -> None:
    for name, s in suites.items():
        mean_col = s["mean_collisions"] or 0.0
        air = s["mean_airborne_time"] or 0.0
        lo, hi = s["success_rate_ci95"]
        print(f"{name:8s} success {s['successes']}/{s['episodes']} ({100 * s['success_rate']:.1f}%, "
              f"95% interval {100 * lo:.1f} .. {100 * hi:.1f}%), "
              f"collisions/episode {mean_col:.2f}, airborne {air:.2f} s, falls {s['falls']}, misses {s['misses']}, "
              f"timeouts {s['timeouts']}, stuck {s['stuck']}; passes {s['passes']}, {s['passes_in_flight']} of them "
              "in flight")
        bins = [(d, b) for d, b in reversed(s["approach"].items()) if b["episodes"]]
        print(f"{'':8s} approach, distance to the gate: v_x command / base speed (m/s) "
              + ", ".join(f"{d} {b['v_x_cmd']:.2f} / {b['speed']:.2f}" for d, b in bins))


def _print_perception(p: dict) -> None:
    def fmt(value, scale=1.0, unit=""):
        return "n/a" if value is None else f"{scale * value:.1f}{unit}"

    print(f"perception: detection rate {fmt(p['detection_rate'], 100, '%')} of {p['frames_gate_ahead']} frames "
          f"with the gate ahead; fallback gate in {fmt(p['fallback_rate'], 100, '%')} of "
          f"{p['observations_gate_ahead']} observations; centre error {fmt(p['centre_err_mean_m'], 100, ' cm')} "
          f"(p95 {fmt(p['centre_err_p95_m'], 100, ' cm')}), l_in {fmt(p['l_in_err_mean_abs_m'], 100, ' cm')}, "
          f"l_out {fmt(p['l_out_err_mean_abs_m'], 100, ' cm')}; "
          f"estimate age {fmt(p['mean_estimate_age_s'], 1e3, ' ms')}"
          f"; per camera update ({p['views_per_update']} views) render {fmt(p['render_ms_per_update'], 1, ' ms')}, "
          f"detect {fmt(p['detect_ms_per_update'], 1, ' ms')}")


# -- demo ---------------------------------------------------------------------------------------------------------
def add_demo_args(p: argparse.ArgumentParser) -> None:
    from consjump.demo import DEFAULT_HIGH

    p.add_argument("--low", default=None, help="low-level policy (default: the one the high-level policy was "
                                                "trained over, as its training_config.json records it)")
    p.add_argument("--high", default=str(DEFAULT_HIGH), help="high-level policy (default: the shipped one)")
    p.add_argument("--gates", type=int, default=4, help="random gates, one episode each, run in parallel")
    p.add_argument("--device", default="cpu")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=os.path.join("logs", "demo", "demo.rollout.npz"),
                   help="rollout file for the viewer")


def run_demo(args) -> int:
    from pathlib import Path

    from consjump.demo import print_rows, require_file, run_demo_episodes

    high = require_file(Path(args.high), "high-level policy", "--high")
    low = require_file(Path(resolve_low_checkpoint(args.high, args.low)), "low-level policy", "--low")
    rows = run_demo_episodes(low, high, gates=args.gates, device=args.device, seed=args.seed, out=args.out)
    print_rows(rows)
    print(f"rollout: {args.out}")
    return 0


def add_parsers(subparsers) -> None:
    """Register `train-high`, `eval-gate` and `demo` on an argparse subparsers object (consjump.cli may instead
    nest them as `train high` and `eval gate` with the add_*/run_* pairs)."""
    for name, add, run, help_ in (("train-high", add_train_high_args, run_train_high, "train the gate policy"),
                                  ("eval-gate", add_eval_gate_args, run_eval_gate, "gate-traversal suites"),
                                  ("demo", add_demo_args, run_demo, "shipped policies on a few random gates")):
        p = subparsers.add_parser(name, help=help_)
        add(p)
        p.set_defaults(func=run)
