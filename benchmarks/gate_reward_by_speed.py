"""The high-level reward terms per 10 Hz step when the gate policy holds one forward command, per command speed:
what the reward table pays for pacing versus bounding with a given low level (TRAINING.md cites its output).

usage: python benchmarks/gate_reward_by_speed.py [LOW_CHECKPOINT] (default: the shipped checkpoints/low/policy.pt)
Gates are drawn over SPEC's ranges; steps 10 .. 40 (1 .. 4 s) of each episode are averaged, while it lasts."""

from __future__ import annotations

import sys
from pathlib import Path

import torch

from consjump.envs.gate_env import GateEnv, GateEnvConfig
from consjump.policy import load_low_level_policy

SPEEDS = (0.0, 0.5, 1.0, 1.5, 2.0, 2.4)
TRIALS = 4


def main(low_checkpoint: str) -> None:
    cfg = GateEnvConfig()
    cfg.low.sim.num_envs = len(SPEEDS) * TRIALS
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
    main(sys.argv[1] if len(sys.argv) > 1 else str(Path(__file__).resolve().parents[1] / "checkpoints/low/policy.pt"))
