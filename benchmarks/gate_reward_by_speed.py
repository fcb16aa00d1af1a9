"""The high-level reward terms per 10 Hz step when the gate policy holds one forward command, per command speed:
what the reward table pays for pacing versus bounding with a given low level (TRAINING.md cites its output).

usage: python benchmarks/gate_reward_by_speed.py [--low CHECKPOINT] [--energy-weight W]
(defaults: the shipped checkpoints/low/policy.pt and the configured weight; SPEC's is -3e-5). Gates are drawn over
SPEC's ranges; steps 10 .. 40 (1 .. 4 s) of each episode are averaged, while it lasts."""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from consjump.envs.gate_env import GateEnv, GateEnvConfig
from consjump.policy import load_low_level_policy

SPEEDS = (0.0, 0.5, 1.0, 1.5, 2.0, 2.4)
TRIALS = 4


def main(low_checkpoint: str, energy_weight: float | None) -> None:
    cfg = GateEnvConfig()
    cfg.low.sim.num_envs = len(SPEEDS) * TRIALS
    if energy_weight is not None:
        cfg.rewards.weights["energy"] = energy_weight
    env = GateEnv(cfg, load_low_level_policy(low_checkpoint, device=torch.device("cpu")))
    speeds = torch.tensor(SPEEDS).repeat_interleave(TRIALS)
    offset = torch.tensor(cfg.actions.offset)
    actions = torch.stack([speeds, torch.zeros_like(speeds)], 1) - offset  # command = action + offset
    sums = torch.zeros(env.num_envs, len(env.reward_names))
    steps = torch.zeros(env.num_envs)
    alive = torch.ones(env.num_envs, dtype=torch.bool)
    for t in range(40):
        _, _, dones, _ = env.step(actions)
        if t >= 10:
            sums[alive] += env.terms_t[alive]
            steps[alive] += 1
        alive &= ~dones.bool()
    per_step = sums / steps.clamp(min=1)[:, None]
    for s in SPEEDS:
        m = speeds == s
        terms = ", ".join(f"{k} {v:+.3f}" for k, v in zip(env.reward_names, per_step[m].mean(0).tolist()))
        print(f"v_x command {s:.1f} m/s: {terms}  (total {per_step[m].sum(1).mean():+.3f})")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--low", default=str(Path(__file__).resolve().parents[1] / "checkpoints/low/policy.pt"))
    parser.add_argument("--energy-weight", type=float, default=None)
    args = parser.parse_args()
    main(args.low, args.energy_weight)
