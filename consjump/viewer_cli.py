"""CLI subcommands for looking at policies: `record`, `view`, `export-usd`. `consjump.cli` registers them with
`add_parsers(subparsers)`; imports are deferred so `consjump --help` stays fast."""

from __future__ import annotations

import argparse


def _record(args: argparse.Namespace) -> int:
    from consjump.record import run_record

    return run_record(args)


def _view(args: argparse.Namespace) -> int:
    from consjump.viewer.app import run_view

    return run_view(args)


def _export_usd(args: argparse.Namespace) -> int:
    from consjump.usd_export import run_export

    return run_export(args)


def add_record_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("checkpoints", nargs="*", help="rsl_rl checkpoints (model_<it>.pt), one world group each")
    p.add_argument("--policy", action="append", choices=("zero", "random"), default=[],
                   help="built-in policy (repeatable): zero = nominal pose, random = uniform actions")
    p.add_argument("--num-worlds", type=int, default=4, help="worlds per policy")
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--gate", action="store_true", help="a random gate per world, from the config's ranges")
    p.add_argument("--out", required=True, help="rollout file to write (.npz)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--device", default="cpu")
    p.add_argument("--activation", default="elu", help="activation of the checkpoints' actor MLP")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE", help="config override")


def add_view_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("rollouts", nargs="+", help="rollout files (.npz); several are shown side by side")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=8080)
    p.add_argument("--spacing", type=float, default=3.0, help="m between the lanes of the worlds")
    p.add_argument("--html", metavar="OUT.html", help="write a self-contained offline replay instead of serving")
    p.add_argument("--stride", type=int, default=1, help="with --html: record every n-th step")


def add_export_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("inputs", nargs="+", metavar="PATH",
                   help="ROLLOUT OUT.usd[a|c], or with --scene: [CONFIG.json] OUT.usd[a|c]")
    p.add_argument("--scene", action="store_true",
                   help="export the config's scene at reset (defaults, or a JSON {section: {field: value}} config)")
    p.add_argument("--num-worlds", type=int, default=4, help="with --scene")
    p.add_argument("--gate", action="store_true", help="with --scene: a random gate per world")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE", help="with --scene")
    p.add_argument("--spacing", type=float, default=3.0, help="m between the lanes of the worlds")


def add_parsers(subparsers) -> None:
    p = subparsers.add_parser("record", help="run policies (checkpoints, zero, random) and write a rollout file")
    add_record_arguments(p)
    p.set_defaults(func=_record)
    p = subparsers.add_parser("view", help="browse rollouts in a local viser viewer, or export an HTML replay")
    add_view_arguments(p)
    p.set_defaults(func=_view)
    p = subparsers.add_parser("export-usd", help="write a rollout or the config's scene as a USD stage")
    add_export_arguments(p)
    p.set_defaults(func=_export_usd)
