"""Run folders, resume resolution, config dumps and Ctrl-C-safe learning, shared by every trainer.

Layout, as legged_gym users expect: logs/<task>/<YYYY-mm-dd_HH-MM-SS>_<name>/ with model_<it>.pt,
config.json (the resolved configs) and TensorBoard events."""

from __future__ import annotations

import datetime
import glob
import os
import re

from consjump.config import parse_override


def apply_runner_overrides(cfg: dict, overrides: list[str]) -> dict:
    """`key.sub=value` strings into the nested runner dict; keys must exist."""
    for item in overrides:
        (*parents, leaf), value = parse_override(item)
        target = cfg
        for p in parents:
            if not isinstance(target.get(p), dict):
                raise ValueError(f"runner override {item!r}: no section {p!r}")
            target = target[p]
        if leaf not in target:
            raise ValueError(f"runner override {item!r}: no key {leaf!r} (known: {sorted(target)})")
        target[leaf] = value
    return cfg


def make_run_dir(root: str, name: str) -> str:
    stamp = datetime.datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
    run_dir = os.path.join(root, f"{stamp}_{name}" if name else stamp)
    os.makedirs(run_dir, exist_ok=False)
    return run_dir


def _models(run: str) -> list[tuple[int, str]]:
    return [(int(m.group(1)), p) for p in glob.glob(os.path.join(run, "model_*.pt"))
            if (m := re.fullmatch(r"model_(\d+)\.pt", os.path.basename(p)))]


def latest_checkpoint(root: str, load_run: str | None = None) -> str:
    """model_<largest it>.pt of run folder `load_run` under root, or of the newest run that has one."""
    if load_run is not None:
        run = load_run if os.path.isdir(load_run) else os.path.join(root, load_run)
        models = _models(run)
        if not models:
            raise FileNotFoundError(f"--load-run: no model_<it>.pt in {run}")
        return max(models)[1]
    runs = sorted(d for d in glob.glob(os.path.join(root, "*")) if os.path.isdir(d))
    for run in reversed(runs):
        if models := _models(run):
            return max(models)[1]
    raise FileNotFoundError(f"--resume: no run with a model_<it>.pt under {root}")


def learn(runner, run_dir: str, iterations: int, resume_from: str | None) -> None:
    """runner.learn with resume (the loaded iteration is not repeated) and a checkpoint on Ctrl-C."""
    if resume_from is not None:
        runner.load(resume_from)
        runner.current_learning_iteration += 1
    try:
        runner.learn(num_learning_iterations=iterations)
    except KeyboardInterrupt:
        path = os.path.join(run_dir, f"model_{runner.current_learning_iteration}.pt")
        runner.save(path)
        print(f"\ninterrupted: saved {path}")


def add_common_train_args(p, log_root: str, set_help: str) -> None:
    """The flags every `consjump train` task takes, named as legged_gym users expect."""
    p.add_argument("--num-envs", type=int, default=16)
    p.add_argument("--device", default="cpu")
    p.add_argument("--max-iterations", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--resume", action="store_true", help="continue from the newest run's last checkpoint")
    p.add_argument("--load-run", default=None, help=f"with --resume: the run folder (name under {log_root} or path)")
    p.add_argument("--checkpoint", default=None, help="continue from this checkpoint file")
    p.add_argument("--run-name", default="")
    p.add_argument("--log-root", default=log_root)
    p.add_argument("--headless", action="store_true", help="accepted for legged_gym habits; training never renders")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE", help=set_help)
    p.add_argument("--runner-set", action="append", default=[], metavar="KEY.SUB=VALUE",
                   help="rsl_rl runner config override, e.g. algorithm.learning_rate=5e-4")


def resume_checkpoint(args) -> str | None:
    """--checkpoint, else with --resume the last checkpoint of --load-run or of the newest run."""
    if args.checkpoint is None and args.resume:
        return latest_checkpoint(args.log_root, args.load_run)
    return args.checkpoint
