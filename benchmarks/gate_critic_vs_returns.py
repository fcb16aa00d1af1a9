"""How well a gate checkpoint's critic predicts its own returns: V(o) on the states of the policy's stochastic rollout
against the Monte Carlo discounted returns that followed them, in the reward units the critic was trained on.

Session 14 (TRAINING.md) found session 10's gate critic predicting ~17,000 where the returns were ~1,000: the success
end was a truncation, which rsl_rl bootstraps with gamma * V of the state before it, so every success raised its own
target. The returns are in the reward units the checkpoint's run config records (rewards.scale; 1.0 for runs from
before that setting, session 10's included); `--set rewards.scale=...` overrides it.

usage: python benchmarks/gate_critic_vs_returns.py [CHECKPOINT] [--low LOW] [--num-envs N] [--steps T] [--seed S]
       [--set SECTION.FIELD=VALUE ...]
(defaults: the shipped checkpoints/high/policy.pt over the low level its training_config.json names, 64 worlds, 120
high-level steps of 0.1 s, seed 0). Only steps whose episode ended inside the recording count."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from consjump.config import apply_overrides, parse_override
from consjump.envs.gate_env import GateEnv, gate_env_config
from consjump.envs.sim import quiet_warp
from consjump.gate_cli import resolve_low_checkpoint
from consjump.policy import load_low_level_policy
from consjump.training.checkpoints import AtomicOnPolicyRunner
from consjump.training.high_level import high_runner_cfg, recorded_reward_scale

quiet_warp()
REPO = Path(__file__).resolve().parents[1]


def discounted_returns(rewards: np.ndarray, dones: np.ndarray, gamma: float) -> tuple[np.ndarray, np.ndarray]:
    """(T, N) rewards and 0/1 episode ends -> the discounted return from every step to its episode's end, and
    whether that end lies inside the recording (only those returns are complete)."""
    returns, complete = np.zeros_like(rewards), np.zeros(rewards.shape, bool)
    run, ended = np.zeros(rewards.shape[1]), np.zeros(rewards.shape[1], bool)
    for t in range(len(rewards) - 1, -1, -1):
        run = rewards[t] + gamma * run * (1.0 - dones[t])
        ended = ended | (dones[t] > 0)
        returns[t], complete[t] = run, ended
    return returns, complete


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("checkpoint", nargs="?", default=str(REPO / "checkpoints/high/policy.pt"))
    p.add_argument("--low", default=None)
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--steps", type=int, default=120)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE")
    args = p.parse_args()
    cfg = gate_env_config(args.num_envs, "cpu", args.seed, args.checkpoint)
    config_path, cfg.rewards.scale = recorded_reward_scale(args.checkpoint)
    scale_source = f"recorded in {config_path}" if config_path else "no run config beside it: 1.0 assumed"
    if any(parse_override(item)[0] == ["rewards", "scale"] for item in args.set):
        scale_source = "from --set"
    cfg = apply_overrides(cfg, args.set)
    low = resolve_low_checkpoint(args.checkpoint, args.low)
    env = GateEnv(cfg, load_low_level_policy(low, device=torch.device("cpu")))
    runner_cfg = high_runner_cfg()
    runner = AtomicOnPolicyRunner(env, runner_cfg, log_dir=None, device="cpu")
    runner.load(args.checkpoint, map_location="cpu")
    actor, critic = runner.alg.actor, runner.alg.critic
    torch.manual_seed(args.seed)  # the rollout's action noise
    obs = env.get_observations()
    values, rewards, dones = [], [], []
    with torch.inference_mode():
        for _ in range(args.steps):
            values.append(critic(obs).squeeze(-1).clone())
            obs, reward, done, _ = env.step(actor(obs, stochastic_output=True))
            rewards.append(reward.clone())
            dones.append(done.clone().float())
    values, rewards, dones = (torch.stack(x).numpy() for x in (values, rewards, dones))
    returns, complete = discounted_returns(rewards, dones, runner_cfg["algorithm"]["gamma"])
    if complete.sum() < 2:  # no return to compare with: every episode outlasted the recording
        raise SystemExit(f"{args.checkpoint}: {int(dones.sum())} episode ends in --steps {args.steps}, so fewer than "
                         f"two steps have a complete return; raise --steps")
    v, g = values[complete], returns[complete]
    print(f"{args.checkpoint}: rewards.scale {cfg.rewards.scale} ({scale_source}); {complete.sum()} of "
          f"{complete.size} steps with their episode's end recorded ({int(dones.sum())} ends)")
    print(f"critic V:  mean {v.mean():10.2f}   5/50/95% {np.percentile(v, [5, 50, 95]).round(2)}")
    print(f"return G:  mean {g.mean():10.2f}   5/50/95% {np.percentile(g, [5, 50, 95]).round(2)}")
    print(f"mean |V - G| {np.abs(v - g).mean():.2f}; correlation {np.corrcoef(v, g)[0, 1]:.2f}")


if __name__ == "__main__":
    main()
