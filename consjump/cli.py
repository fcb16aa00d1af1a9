"""The `consjump` command line: one entry point, one subcommand per job."""

from __future__ import annotations

import argparse
import json
import sys


def _cmd_info(args) -> int:
    from importlib.metadata import version

    import warp as wp

    from consjump import __version__
    from consjump.scenes import aliengo
    from consjump.scenes.builder import build_scene

    print(f"consjump {__version__}")
    for pkg in ("warp-lang", "newton", "mujoco", "mujoco-warp", "rsl-rl-lib", "torch", "viser", "usd-core"):
        print(f"  {pkg:12s} {version(pkg)}")
    print("devices:", ", ".join(f"{d} ({d.name})" for d in wp.get_devices()))
    model, layout = build_scene(1, with_gate=True, contact_gap=0.01, device="cpu")
    robot_mass = model.body_mass.numpy()[: layout.bodies_per_world].sum()
    print(f"model: {aliengo.MODEL_FILE.name}: {layout.bodies_per_world} bodies, {len(aliengo.JOINT_NAMES)} joints "
          f"({', '.join(aliengo.JOINT_NAMES)}), mass {robot_mass:.3f} kg, "
          f"{model.shape_count} shapes per world incl. 4 gate bars and the ground")
    return 0


def _cmd_bench(args) -> int:
    from consjump.bench import run_bench
    from consjump.config import LowLevelEnvConfig, apply_overrides

    cfg = LowLevelEnvConfig()
    cfg.sim.device, cfg.sim.num_envs, cfg.sim.seed = args.device, args.num_envs, args.seed
    cfg.gate.enabled = args.gate
    apply_overrides(cfg, args.set)
    cfg.validate()
    result = run_bench(cfg, args.steps)
    if args.out:
        from consjump.atomic import write_json

        write_json(args.out, result)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"{result['device']} ({result['device_name']}), {result['num_envs']} worlds, {args.steps} steps")
        print(f"  compile + build + capture : {result['compile_and_build_s']:.1f} s (first step "
              f"{result['first_step_s'] * 1e3:.1f} ms)")
        print(f"  bare solver stepping      : {result['bare_solver_env_steps_per_s']:,.0f} env-steps/s")
        print(f"  full env step             : {result['full_env_steps_per_s']:,.0f} env-steps/s "
              f"({100 * result['full_over_bare']:.0f}% of bare)")
        print(f"  full env step, zero action: {result['full_standing_env_steps_per_s']:,.0f} env-steps/s "
              f"({100 * result['full_standing_over_bare']:.0f}% of bare; robots stand as in the bare run)")
        print(f"  bare, random actions      : {result['bare_random_actions_env_steps_per_s']:,.0f} env-steps/s "
              f"(full step = {100 * result['full_over_bare_random_actions']:.0f}% of it)")
        if result["gpu_mem_mib_per_1000_worlds"] is not None:
            print(f"  GPU memory                : {result['gpu_mem_mib_per_1000_worlds']:.1f} MiB per 1000 worlds")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="consjump", description=__doc__)
    parser.add_argument("--verbose", action="store_true", help="show Warp's kernel compile/load messages")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("info", help="versions, devices and a model summary")
    p.set_defaults(func=_cmd_info)

    p = sub.add_parser("bench", help="simulation throughput: compile time, bare solver, full env step")
    p.add_argument("--device", default="cpu")
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--gate", action="store_true", help="include the gate frame in every world")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE", help="config override")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--out", help="also write the JSON result to this file")
    p.set_defaults(func=_cmd_bench)

    from consjump import gate_cli, low_cli, viewer_cli
    from consjump.motions.cli import add_parser as add_motions_parser
    from consjump.perception.cli import add_detect_parser, add_eval_parser
    from consjump.training.low_level import add_train_low_args, run_train_low

    def task(group, name: str, help: str, add_args, run) -> None:
        p = group.add_parser(name, help=help)
        add_args(p)
        p.set_defaults(func=run)

    train = sub.add_parser("train", help="train a policy").add_subparsers(dest="task", required=True)
    task(train, "low", "the AMP skill policy (velocity tracking with motion style)", add_train_low_args,
         run_train_low)
    task(train, "high", "the gate policy over a frozen low level", gate_cli.add_train_high_args,
         gate_cli.run_train_high)

    evaluate = sub.add_parser("eval", help="evaluate a policy or the detector").add_subparsers(dest="task",
                                                                                             required=True)
    task(evaluate, "low", "command tracking, falls and gait statistics of a low-level checkpoint",
         low_cli.add_eval_low_args, low_cli.run_eval_low)
    task(evaluate, "gate", "gate suites (random, lateral, height, moving) of a high-level checkpoint",
         gate_cli.add_eval_gate_args, gate_cli.run_eval_gate)
    add_eval_parser(evaluate, "perception")

    export = sub.add_parser("export", help="export a policy").add_subparsers(dest="task", required=True)
    task(export, "low", "TorchScript + ONNX (normaliser inside) + JSON contract", low_cli.add_export_low_args,
         low_cli.run_export_low)

    task(sub, "demo", "shipped low + high policies through a handful of random gates (CPU)", gate_cli.add_demo_args,
         gate_cli.run_demo)
    add_motions_parser(sub)
    add_detect_parser(sub)
    viewer_cli.add_parsers(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from consjump.envs.sim import quiet_warp

    # A first run compiles the kernels (about a minute, cached afterwards); --verbose shows each module.
    if not args.verbose:
        quiet_warp()
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError) as e:
        print(f"consjump {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
