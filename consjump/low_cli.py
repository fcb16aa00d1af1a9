"""CLI pieces of `consjump eval low` and `consjump export low` (wired into consjump.cli)."""

from __future__ import annotations

import argparse
import os


def add_eval_low_args(p: argparse.ArgumentParser) -> None:
    from consjump.evaluation.low_level import V_X_GRID, W_Z_GRID, LowEvalSuite

    d = LowEvalSuite()
    p.add_argument("checkpoint", help="low-level policy: rsl_rl model_<it>.pt or a TorchScript export")
    p.add_argument("--out", default=None, help="report folder (default logs/eval/<date_time>_low)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--seed", type=int, default=d.seed)
    p.add_argument("--v-x", type=float, nargs=3, default=V_X_GRID, metavar=("START", "STOP", "STEP"),
                   help=f"v_x command grid in m/s, stop included (default {V_X_GRID})")
    p.add_argument("--w-z", type=float, nargs=3, default=W_Z_GRID, metavar=("START", "STOP", "STEP"),
                   help=f"w_z command grid in rad/s, stop included (default {W_Z_GRID})")
    p.add_argument("--trials", type=int, default=d.trials, help="episodes per command bin (one world each)")
    p.add_argument("--episode-s", type=float, default=d.episode_s)
    p.add_argument("--skip-s", type=float, default=d.skip_s, help="start transient left out of every metric")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                   help="env config override, e.g. randomization.latency=(0,0) or rewards.weights.torques=-2e-5")


def run_eval_low(args) -> int:
    from consjump.evaluation.low_level import LowEvalSuite, command_grid, evaluate_checkpoint
    from consjump.training.runs import default_eval_dir

    suite = LowEvalSuite(v_x=command_grid(*args.v_x), w_z=command_grid(*args.w_z), trials=args.trials,
                         episode_s=args.episode_s, skip_s=args.skip_s, seed=args.seed)
    out = args.out or default_eval_dir("low")
    report = evaluate_checkpoint(args.checkpoint, out, suite, device=args.device, overrides=args.set)
    s = report["summary"]

    def fmt(v, spec=".3f"):
        return "n/a" if v is None else format(v, spec)

    print(f"episodes {s['episodes']}, falls {s['falls']} ({fmt(s['fall_rate'] * 100, '.1f')}%), "
          f"mean |v_x err| {fmt(s['mean_abs_vx_error'])} m/s, mean |w_z err| {fmt(s['mean_abs_wz_error'])} rad/s, "
          f"max speed {fmt(s['max_forward_speed'], '.2f')} m/s")
    print(" v_x  lateral diagonal airborne flight(s)")
    for r in report["gait_by_speed"]:
        print(f"{r['v_x']:4.1f}  {fmt(r['lateral_agreement'], '7.2f')} {fmt(r['diagonal_agreement'], '8.2f')} "
              f"{fmt(r['airborne_fraction'], '8.2f')} {fmt(r['longest_flight_s'], '9.2f')}")
    for name, c in report["bar"]["criteria"].items():
        print(f"{'PASS' if c['passed'] else 'FAIL'}  {name} ({c['limit']})")
    print(f"issue bar: {'passed' if report['bar']['passed'] else 'not passed'}")
    print(f"report: {os.path.join(out, 'report.json')}")
    return 0


def add_export_low_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("checkpoint", help="rsl_rl checkpoint model_<it>.pt of `consjump train low`")
    p.add_argument("--out", required=True, help="folder for policy.pt, policy.onnx and policy.json")
    p.add_argument("--name", default="policy", help="file stem of the three files")


def run_export_low(args) -> int:
    from consjump.export import export_low

    result = export_low(args.checkpoint, args.out, name=args.name)
    diffs = result["verification"]["max_abs_diff"]
    for kind, file in result["files"].items():
        print(f"{kind}: {os.path.join(args.out, file)}")
    print(f"contract: {os.path.join(args.out, args.name + '.json')}")
    print("verified against the torch actor: " + ", ".join(f"{k} {v:.1e}" for k, v in diffs.items()))
    return 0
