"""`consjump record`: run policies in a LowLevelEnv and write a rollout file (format in consjump.rollout).

Several policies (checkpoints, `zero`, `random`) run in one env, each on its own contiguous group of worlds, so
one build serves a side-by-side comparison. An action source is any callable obs (TensorDict of the group's
worlds) -> actions (worlds, 12).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Callable, Mapping

import numpy as np
import torch

from consjump.rollout import (ModelDescription, PolicyGroup, Rollout, RolloutRecorder, event_mask, gate_passages,
                              sim_step_arrays)

ActionSource = Callable[[object], torch.Tensor]


def zero_policy(num_actions: int) -> ActionSource:
    """Hold the nominal pose (the action is an offset from it)."""
    return lambda obs: torch.zeros(obs.batch_size[0], num_actions)


def random_policy(num_actions: int, seed: int, scale: float = 1.0) -> ActionSource:
    """Uniform actions in [-scale, scale], reproducible from the seed."""
    gen = torch.Generator().manual_seed(seed)
    return lambda obs: (torch.rand(obs.batch_size[0], num_actions, generator=gen) * 2.0 - 1.0) * scale


def checkpoint_policy(path: str | Path, num_actions: int, obs_dim: int, activation: str = "elu") -> ActionSource:
    """The deterministic actor of an rsl_rl checkpoint (MLP + optional observation normaliser) on the `policy`
    observation group, run on the CPU; rebuilt from the state dict alone, so only the activation must be given."""
    from consjump.policy import actor_from_state_dict
    from consjump.training.checkpoints import load_checkpoint

    ckpt = load_checkpoint(path, {"actor": obs_dim}, map_location="cpu")
    actor = actor_from_state_dict(ckpt["actor_state_dict"], str(path), None, activation)
    if actor.num_actions != num_actions:
        raise ValueError(f"{path}: actor outputs {actor.num_actions} values, the env takes {num_actions}")

    def act(obs) -> torch.Tensor:
        with torch.no_grad():
            return actor(obs["policy"].to(torch.float32).cpu())

    return act


def place_random_gates(env, seed: int) -> None:
    """One gate per world drawn from the config's ranges (l_in = l_out - 2 bar width), placed in the model."""
    import warp as wp

    g, n = env.cfg.gate, env.num_envs
    rng = np.random.default_rng(seed)
    u = lambda r: rng.uniform(r[0], r[1], n)  # noqa: E731
    l_out = u(g.l_out)
    rows = np.stack([u(g.x), u(g.y), u(g.z), l_out, l_out - 2.0 * u(g.bar_width), u(g.thickness)], axis=1)
    with wp.ScopedDevice(env.wp_device):
        env.sim.set_gates(wp.array(np.ones(n, np.float32), dtype=float), wp.array(rows.astype(np.float32), dtype=float))


def _step_record(rec: RolloutRecorder, env, prev_base: np.ndarray | None) -> np.ndarray:
    """Record the env's current state with this step's events; returns the base positions for the next call."""
    arrays = sim_step_arrays(env.sim)
    base = arrays["joint_q"][:, :3]
    done = env.done_t.cpu().numpy() > 0.5
    fall = env.terminated_t.cpu().numpy() > 0.5
    passage = np.zeros_like(done)
    if prev_base is not None and "gate" in arrays:
        passage = gate_passages(prev_base, base, arrays["gate"]) & ~done
    events = event_mask({"reset": done, "fall": fall, "timeout": done & ~fall, "passage": passage,
                         "gate_collision": env.sim.gate_contact_points.numpy() > 0})
    rec.record_step(**arrays, command=env.commands_t, reward_terms=env.terms_t, events=events)
    return base


def record_low_level(env, sources: Mapping[str, ActionSource], steps: int, *,
                     source_labels: Mapping[str, str] | None = None, info: dict | None = None) -> Rollout:
    """Step `env` `steps` times with each source driving an equal, contiguous group of worlds; the rollout holds
    the initial state plus one entry per step (steps + 1 entries; steps = 0 gives a snapshot of the scene)."""
    n = env.num_envs
    if not sources or n % len(sources):
        raise ValueError(f"{n} worlds cannot be split evenly among {len(sources)} policies")
    if steps < 0:
        raise ValueError(f"steps must not be negative, got {steps}")
    per = n // len(sources)
    groups = [PolicyGroup(name, range(i * per, (i + 1) * per), (source_labels or {}).get(name, name))
              for i, name in enumerate(sources)]
    rec = RolloutRecorder(ModelDescription.from_model(env.sim.model, env.sim.layout.bodies_per_world), n,
                          env.control_dt, policies=groups, reward_terms=env.term_names, info=info)
    base = _step_record(rec, env, None)
    obs = env.get_observations()
    for _ in range(steps):
        with torch.no_grad():
            actions = torch.cat([sources[g.name](obs[g.worlds[0]:g.worlds[-1] + 1]) for g in groups])
        obs, _, _, _ = env.step(actions.to(env.device, torch.float32))
        base = _step_record(rec, env, base)
    return rec.finish()


def run_record(args: argparse.Namespace) -> int:
    from consjump.config import LowLevelEnvConfig, apply_overrides, as_dict
    from consjump.envs.low_level import LowLevelEnv

    names = [*(Path(c).stem for c in args.checkpoints), *args.policy]
    if not names:
        raise ValueError("give checkpoint(s) or --policy zero|random")
    if len(set(names)) != len(names):
        raise ValueError(f"policy names must be unique, got {names}")
    if args.num_worlds <= 0 or args.seconds <= 0:
        raise ValueError(f"--num-worlds and --seconds must be positive, got {args.num_worlds}, {args.seconds}")
    for c in args.checkpoints:
        if not Path(c).is_file():
            raise FileNotFoundError(f"checkpoint not found: {c}")
    cfg = LowLevelEnvConfig()
    cfg.sim.device, cfg.sim.num_envs, cfg.sim.seed = args.device, args.num_worlds * len(names), args.seed
    cfg.gate.enabled = args.gate
    apply_overrides(cfg, args.set)
    env = LowLevelEnv(cfg)
    if args.gate:
        place_random_gates(env, args.seed)
    obs_dim = env.get_observations()["policy"].shape[1]
    sources: dict[str, ActionSource] = {}
    labels: dict[str, str] = {}
    for c in args.checkpoints:
        sources[Path(c).stem] = checkpoint_policy(c, env.num_actions, obs_dim, args.activation)
        labels[Path(c).stem] = str(Path(c).resolve())
    for i, name in enumerate(args.policy):
        sources[name] = (zero_policy(env.num_actions) if name == "zero"
                         else random_policy(env.num_actions, args.seed + i))
    steps = max(1, int(round(args.seconds / env.control_dt)))
    rollout = record_low_level(env, sources, steps, source_labels=labels, info={"config": as_dict(cfg)})
    path = rollout.save(args.out)
    print(f"wrote {path}: {len(names)} policies x {args.num_worlds} worlds, {rollout.num_steps} steps "
          f"({steps * env.control_dt:.2f} s)")
    return 0
