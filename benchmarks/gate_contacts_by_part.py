"""Which part of the robot strikes which bar of the gate: the robot-gate contacts of a gate policy on random gates,
tallied by robot link (trunk, hip, thigh, calf, foot of the front or rear legs), by bar (top, bottom, sides) and by
how the episode ended (TRAINING.md, session 10: nearly every episode touches the frame, and most falls come after
the base has crossed it).

usage: python benchmarks/gate_contacts_by_part.py [CHECKPOINT] [--low LOW] [--episodes N] [--num-envs N] [--seed S]
(defaults: the shipped checkpoints/high/policy.pt over the low level its training_config.json names, 200 gates of
the `random` suite, seed 0, as `consjump eval gate --suite random`). Contacts are sampled once per low-level step
(the solver's contact list after the step's last substep), only in each world's first episode. Prints, per outcome,
the share of episodes in which each (link, bar) pair touched, and the mean number of touching steps per episode."""

from __future__ import annotations

import argparse
import collections
from pathlib import Path

import numpy as np
import torch
import warp as wp

from consjump.envs.gate_env import GateEnv, gate_env_config, load_high_level_policy, stuck_in_frame, succeeded
from consjump.evaluation.gate_suites import STAT_NAMES, build_suite, first_episodes
from consjump.gate_cli import resolve_low_checkpoint
from consjump.kernels import contacts as ck
from consjump.policy import load_low_level_policy

REPO = Path(__file__).resolve().parents[1]
BARS = ("top", "bottom", "side", "side")  # in the order scenes.builder.add_gate_bars adds them
KIND_NAMES = {ck.SHAPE_TRUNK: "trunk", ck.SHAPE_HIP: "hip", ck.SHAPE_THIGH: "thigh", ck.SHAPE_CALF: "calf",
              ck.SHAPE_FOOT: "foot"}


def robot_part_names(env: GateEnv) -> np.ndarray:
    """A readable part per shape: 'front calf', 'rear foot', 'trunk', ... ('' for shapes that are not the robot's)."""
    kinds = env.sim.layout.shape_kind
    names = []
    for s, label in enumerate(env.sim.model.shape_label):
        kind = KIND_NAMES.get(int(kinds[s]))
        if kind is None:
            names.append("")
            continue
        leg = label.rsplit("/", 1)[-1][:2]
        end = {"FL": "front ", "FR": "front ", "RL": "rear ", "RR": "rear "}.get(leg, "")
        names.append(end + kind)
    return np.array(names)


def contacts_with(env: GateEnv, kind: int, min_force: float) -> tuple[np.ndarray, np.ndarray]:
    """The solver's current contacts between a shape of `kind` (ck.SHAPE_GATE, ck.SHAPE_GROUND, ...) and a shape of
    another kind, pressing with more than min_force N: (that kind's shapes, the other shapes), one entry per contact
    point, read once after the low-level step."""
    c = env.sim.contacts
    count = int(c.rigid_contact_count.numpy()[0])
    s0 = c.rigid_contact_shape0.numpy()[:count]
    s1 = c.rigid_contact_shape1.numpy()[:count]
    force = np.linalg.norm(env.sim.obs_last.contact_f.numpy()[:count, :3], axis=1)
    valid = (s0 >= 0) & (s1 >= 0) & (force > min_force)
    s0, s1 = s0[valid], s1[valid]
    kinds = env.sim.layout.shape_kind
    is0, is1 = kinds[s0] == kind, kinds[s1] == kind
    pair = is0 ^ is1
    return np.where(is0, s0, s1)[pair], np.where(is0, s1, s0)[pair]


class FirstEpisodeProbe:
    """What a probe of probe_random_gates shares: `ended` marks the worlds whose first episode is over, so that
    inner_step(env, k), called after every low-level step, records only first episodes."""

    def __init__(self, env: GateEnv):
        self.env = env
        self.ended = np.zeros(env.num_envs, dtype=bool)

    def after_step(self) -> None:
        self.ended |= self.env.done_t.bool().cpu().numpy()


def probe_arguments(doc: str) -> argparse.ArgumentParser:
    """The command line every random-gate probe takes: the gate policy (default the shipped one), --low (default the
    low level its run recorded), --episodes and --seed of the `random` suite."""
    p = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    p.add_argument("checkpoint", nargs="?", default=str(REPO / "checkpoints" / "high" / "policy.pt"))
    p.add_argument("--low", default=None)
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    return p


def probe_random_gates(checkpoint: str, low: str | None, episodes: int, seed: int, make_probe):
    """Run the gate policy `checkpoint` over its low level (--low, else the one its run recorded) on the CPU, once
    through `episodes` gates of the `random` suite (seed), with the probe make_probe(env) attached. Returns the
    probe, the suite, each episode's statistics by name (STAT_NAMES, plus "success") and the low level's path."""
    cfg = gate_env_config(episodes, "cpu", seed, checkpoint)
    high = load_high_level_policy(checkpoint, device="cpu", gate_distance_obs=cfg.gate_distance_obs)
    low_path = resolve_low_checkpoint(checkpoint, low)
    env = GateEnv(cfg, load_low_level_policy(low_path, device="cpu"))
    spec = build_suite("random", cfg.low.gate, episodes, seed)
    obs = env.reset_with_gates(torch.from_numpy(spec.gates))
    env.set_gate_shift(torch.from_numpy(spec.trigger_distance), torch.from_numpy(spec.shift_y))
    probe = make_probe(env)
    env.on_inner_step = probe.inner_step
    with wp.ScopedDevice("cpu"):
        stats, _ = first_episodes(env, high, obs, probe.after_step)
    col = {name: stats[:, i].numpy() for i, name in enumerate(STAT_NAMES)}
    col["success"] = succeeded(col["cleared"], col["fell"], col["timeout"]) == 1.0
    return probe, spec, col, low_path


class ContactTally(FirstEpisodeProbe):
    """Per world of the first episode: the set of steps at which each (part, bar) pair was in contact."""

    def __init__(self, env: GateEnv):
        super().__init__(env)
        self.part = robot_part_names(env)
        self.world = env.sim.model.shape_world.numpy()
        self.gate_start = env.sim.layout.gate_shape_start
        self.steps = [collections.Counter() for _ in range(env.num_envs)]

    def inner_step(self, env: GateEnv, k: int) -> None:
        gate, robot = contacts_with(env, ck.SHAPE_GATE, 0.0)
        seen = set()
        for g, r in zip(gate, robot):
            w = int(self.world[r])
            if self.ended[w] or not self.part[r]:
                continue
            seen.add((w, self.part[r], BARS[int(g - self.gate_start[w])]))
        for w, part, bar in seen:
            self.steps[w][(part, bar)] += 1


def main() -> None:
    p = probe_arguments(__doc__)
    p.add_argument("--num-envs", type=int, default=200)
    args = p.parse_args()
    if args.episodes != args.num_envs:
        raise SystemExit("--episodes must equal --num-envs: the tally follows one batch of first episodes")

    tally, _, col, low_path = probe_random_gates(args.checkpoint, args.low, args.episodes, args.seed, ContactTally)
    stuck = stuck_in_frame(col["passed"], col["cleared"], col["fell"], col["timeout"]) == 1.0
    outcome = np.where(col["success"], "success", np.where(col["fell"] == 1.0,
                       np.where(col["passed"] == 1.0, "fell after passing", "fell before passing"),
                       np.where(stuck, "stuck in the frame", "other")))

    print(f"high {args.checkpoint}\nlow {low_path}\n{args.episodes} random gates, seed {args.seed}")
    pairs = sorted({key for counter in tally.steps for key in counter})
    groups = ("success", "stuck in the frame", "fell after passing", "fell before passing", "other")
    for group in groups:
        worlds = np.flatnonzero(outcome == group)
        if len(worlds) == 0:
            continue
        print(f"\n{group}: {len(worlds)} episodes; share of them with contact / mean contact steps per episode")
        for part, bar in pairs:
            hits = np.array([tally.steps[w][(part, bar)] for w in worlds])
            if hits.any():
                print(f"  {part:12s} x {bar:6s}  {np.mean(hits > 0):5.0%}  {hits.mean():5.2f}")


if __name__ == "__main__":
    main()
