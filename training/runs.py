"""Run folders, resume resolution, config dumps and Ctrl-C-safe learning, shared by every trainer.

Layout, as legged_gym users expect: logs/<task>/<YYYY-mm-dd_HH-MM-SS>_<name>/ with model_<it>.pt,
config.json (the resolved configs) and TensorBoard events."""

from __future__ import annotations

import ast
import datetime
import glob
import os
import re


def apply_runner_overrides(cfg: dict, overrides: list[str]) -> dict:
    """`key.sub=value` strings (value a Python literal) into the nested runner dict; keys must exist."""
    for item in overrides:
        if "=" not in item:
            raise ValueError(f"runner override {item!r} is not of the form key.sub=value")
        path, raw = item.split("=", 1)
        *parents, leaf = path.split(".")
        target = cfg
        for p in parents:
            if not isinstance(target.get(p), dict):
                raise ValueError(f"runner override {item!r}: no section {p!r}")
            target = target[p]
        if leaf not in target:
            raise ValueError(f"runner override {item!r}: no key {leaf!r} (known: {sorted(target)})")
        try:
            target[leaf] = ast.literal_eval(raw)
        except (ValueError, SyntaxError):
            target[leaf] = raw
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
