"""The low-level env reward per control step when Gaussian noise of a fixed std is added to a policy's actions:
whether the reward table pays for action noise, or for one behaviour over another (TRAINING.md, session 8).

usage: python benchmarks/low_reward_by_action_noise.py [CHECKPOINT ...] [--num-envs N] [--steps T]
[--noise-std S ...] [--set SECTION.FIELD=VALUE ...]
(defaults: the shipped checkpoints/low/policy.pt, the configured reward). Commands are drawn from the training
ranges, the same for every case; steps 50 .. T of each world are averaged while its first episode lasts. The style
reward (the discriminator's) is not included."""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from consjump.config import LowLevelEnvConfig, apply_overrides
from consjump.envs.low_level import LowLevelEnv
from consjump.policy import load_low_level_policy

SKIP_STEPS = 50


@torch.no_grad()
def per_step_terms(env: LowLevelEnv, policy, noise_std: float, steps: int, seed: int):
    """Mean weighted term values per step of the still-alive worlds, the fall share, and the commands."""
    gen = torch.Generator().manual_seed(seed)
    env.reset_worlds(torch.ones(env.num_envs, dtype=torch.bool))
    obs = env.get_observations()
    commands = env.commands_t.clone()
    sums = torch.zeros(env.num_envs, len(env.term_names))
    counted = torch.zeros(env.num_envs)
    alive = torch.ones(env.num_envs, dtype=torch.bool)
    fell = torch.zeros(env.num_envs, dtype=torch.bool)
    for t in range(steps):
        mean = policy(obs["policy"])
        obs, _, dones, extras = env.step(mean + noise_std * torch.randn(mean.shape, generator=gen))
        if t >= SKIP_STEPS:
            sums[alive] += env.terms_t[alive]
            counted[alive] += 1
        ended = dones.bool() & alive
        fell |= ended & ~extras["time_outs"].bool()
        alive &= ~dones.bool()
    return sums / counted.clamp(min=1)[:, None], counted > 0, fell, commands


def main(checkpoints: list[str], num_envs: int, steps: int, noise_stds: list[float], overrides: list[str]) -> None:
    cfg = LowLevelEnvConfig()
    cfg.sim.num_envs = num_envs
    cfg.commands.resample_time = 0.0
    apply_overrides(cfg, overrides)
    ramp_lo = cfg.rewards.air_command_ramp[0]  # commands split where the flight term starts to pay
    for path in checkpoints:
        policy = load_low_level_policy(path, device=torch.device("cpu"))
        for std in noise_stds:
            env = LowLevelEnv(cfg)  # a new env per case: the same seed, so the same commands and randomisation
            terms, counted, fell, commands = per_step_terms(env, policy, std, steps, seed=0)
            fast = commands[:, 0] >= ramp_lo
            parts = []
            for label, m in ((f"v_x < {ramp_lo}", counted & ~fast), (f"v_x >= {ramp_lo}", counted & fast)):
                mean = terms[m].mean(0)
                parts.append(f"{label}: " + ", ".join(f"{k} {v:+.3f}" for k, v in zip(env.term_names, mean.tolist()))
                             + f" (total {mean.sum():+.3f})")
            print(f"{Path(path).name} noise std {std:.1f}: falls {fell.float().mean():.1%}\n  " + "\n  ".join(parts))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="*",
                        default=[str(Path(__file__).resolve().parents[1] / "checkpoints/low/policy.pt")])
    parser.add_argument("--num-envs", type=int, default=128)
    parser.add_argument("--steps", type=int, default=250)
    parser.add_argument("--noise-std", type=float, nargs="+", default=[0.0, 0.5, 1.0, 1.5])
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE")
    args = parser.parse_args()
    main(args.checkpoints, args.num_envs, args.steps, args.noise_std, args.set)
