"""How lopsided a gate policy is (TRAINING.md, session 20): along its own deterministic rollout over random gates,
the command it gives on each observation's mirror image (consjump.training.symmetry) against the mirror of the
command it gives on the observation, both clipped to the command limits. A policy that acts alike on both sides of
the task scores 0 up to the low level's own asymmetry, which this does not measure.

usage: python benchmarks/gate_policy_symmetry.py CKPT [CKPT ...] [--low LOW] [--worlds 64] [--steps 40] [--seed 0]
"""

from __future__ import annotations

import argparse

import torch

from consjump.envs.gate_env import GateEnv, gate_env_config, load_high_level_policy
from consjump.envs.sim import quiet_warp
from consjump.gate_cli import resolve_low_checkpoint
from consjump.policy import load_low_level_policy
from consjump.training.symmetry import mirror_gate_batch

quiet_warp()


def command_asymmetry(ckpt: str, low: str, worlds: int, steps: int, seed: int) -> torch.Tensor:
    """|command(mirror(o)) - mirror(command(o))| per state and command, (worlds * steps, 2)."""
    cfg = gate_env_config(worlds, "cpu", seed, ckpt)
    env = GateEnv(cfg, load_low_level_policy(low))
    policy = load_high_level_policy(ckpt)
    a = cfg.actions
    offset, lo, hi = torch.tensor(a.offset), torch.tensor([a.v_x[0], a.w_z[0]]), torch.tensor([a.v_x[1], a.w_z[1]])
    gaps = []
    with torch.no_grad():
        for _ in range(steps):
            both, _ = mirror_gate_batch(env, env.get_observations(), None)
            raw = policy(both["policy"])
            _, mirrored = mirror_gate_batch(env, None, raw[:worlds])
            gaps.append((torch.clamp(raw[worlds:] + offset, lo, hi) - torch.clamp(mirrored[worlds:] + offset, lo, hi))
                        .abs())
            env.step(raw[:worlds])
    return torch.cat(gaps)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoints", nargs="+")
    p.add_argument("--low", default=None, help="frozen low level (default: the one each gate policy was trained over)")
    p.add_argument("--worlds", type=int, default=64)
    p.add_argument("--steps", type=int, default=40, help="high-level steps (10 Hz) of the rollout")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    for ckpt in args.checkpoints:
        gap = command_asymmetry(ckpt, resolve_low_checkpoint(ckpt, args.low), args.worlds, args.steps, args.seed)
        print(f"{ckpt}: |command on the mirror image - mirrored command| over {len(gap)} states: mean v_x "
              f"{gap[:, 0].mean():.3f} m/s, w_z {gap[:, 1].mean():.3f} rad/s; 95th percentile "
              f"{gap[:, 0].quantile(0.95):.3f} m/s, {gap[:, 1].quantile(0.95):.3f} rad/s")


if __name__ == "__main__":
    main()
