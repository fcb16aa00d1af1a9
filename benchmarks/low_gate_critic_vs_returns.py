"""How well an under-gate low level's critic predicts its own returns: V(o) on the states of its stochastic rollout
under the frozen gate policy against the Monte Carlo discounted returns that followed them (env reward plus the
style reward AMPPPO adds), split by where the world stood: before the passage, in the post-passage run-out, and the
step that ends a success.

Why: until session 52 `train low --under-gate` ended a success (passage, then the run-out without a fall) as a
time-out, which rsl_rl bootstraps with gamma * V of the state before it, and paid --gate-success-weight in that same
step. So each success raised its own target, as the gate policy's success end did before session 14
(gate_critic_vs_returns.py), with a fixed point near weight / (1 - gamma). A success now terminates; this measure
shows whether a critic trained either way stays near its returns, which end at the episode's end.

usage: python benchmarks/low_gate_critic_vs_returns.py [LOW] [--under-gate HIGH] [--gate-success-weight W]
       [--num-envs N] [--steps T] [--seed S] [--set SECTION.FIELD=VALUE ...]
(defaults: the shipped checkpoints/low/policy.pt under checkpoints/high/policy.pt, weight 100 as its lineage trained,
64 worlds, 600 low-level steps of 0.02 s, seed 0; give the lineage's --set overrides, TRAINING.md session 51's $L,
so that the rewards are the ones the critic learnt). Only steps whose episode ended inside the recording count."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from consjump.config import LowLevelEnvConfig, apply_overrides
from consjump.envs.gate_env import succeeded
from consjump.envs.sim import quiet_warp
from consjump.kernels import gate_events as ge
from consjump.training.checkpoints import AtomicOnPolicyRunner
from consjump.training.low_level import GATE_CONTACT_WEIGHT, low_runner_cfg, under_gate_env

from gate_critic_vs_returns import discounted_returns  # beside this file

quiet_warp()
REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("checkpoint", nargs="?", default=str(REPO / "checkpoints/low/policy.pt"))
    p.add_argument("--under-gate", default=str(REPO / "checkpoints/high/policy.pt"))
    p.add_argument("--gate-success-weight", type=float, default=100.0)
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--steps", type=int, default=600)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE")
    args = p.parse_args()
    cfg = LowLevelEnvConfig()
    cfg.sim.num_envs, cfg.sim.device, cfg.sim.seed = args.num_envs, "cpu", args.seed
    cfg = apply_overrides(cfg, args.set)
    env = under_gate_env(cfg, args.under_gate, GATE_CONTACT_WEIGHT, args.gate_success_weight, 0.0)
    runner_cfg = low_runner_cfg(args.num_envs)
    runner = AtomicOnPolicyRunner(env, runner_cfg, log_dir=None, device="cpu")
    runner.load(args.checkpoint, map_location="cpu")
    actor, critic, disc = runner.alg.actor, runner.alg.critic, runner.alg.discriminator
    torch.manual_seed(args.seed)  # the rollout's action noise
    obs = env.get_observations()
    columns = {k: [] for k in ("value", "reward", "done", "passed", "success_end")}
    with torch.inference_mode():
        for t in range(args.steps):
            columns["value"].append(critic(obs).squeeze(-1).clone())
            columns["passed"].append(env.gate.ep_t[:, ge.PASSED].clone())
            s = obs["amp"]
            obs, reward, done, extras = env.step(actor(obs, stochastic_output=True))
            s_next = torch.where(done.bool().view(-1, 1), extras["amp_terminal"], obs["amp"])
            style = disc.style_reward(s, s_next)
            columns["reward"].append(reward + cfg.rewards.style_ratio * style)
            columns["done"].append(done.float())
            # a gate episode's end is settled in the last low-level step of a high-level step
            final = env.gate.ep_final_t
            success = succeeded(final[:, ge.CLEARED], final[:, ge.FELL], final[:, ge.TIMEOUT]) > 0
            settled = t % env.cfg.decimation == env.cfg.decimation - 1
            columns["success_end"].append(done.bool() & env.gate.done_t.bool() & success & settled)
    v, r, d, passed, success_end = (torch.stack(columns[k]).numpy() for k in
                                    ("value", "reward", "done", "passed", "success_end"))
    g, complete = discounted_returns(r, d, runner_cfg["algorithm"]["gamma"])
    print(f"{args.checkpoint} under {args.under_gate}: gate success weight {args.gate_success_weight}; "
          f"{complete.sum()} of {complete.size} steps with their episode's end recorded ({int(d.sum())} ends, "
          f"{int(success_end.sum())} of them successes)")
    for name, mask in (("all", complete), ("before passage", complete & (passed == 0)),
                       ("run-out after passage", complete & (passed > 0)), ("a success's last step", success_end)):
        if mask.sum() < 2:
            print(f"{name:24s} fewer than two steps")
            continue
        vm, gm = v[mask], g[mask]
        v_pct, g_pct = (" / ".join(f"{q:.1f}" for q in np.percentile(x, [5, 50, 95])) for x in (vm, gm))
        print(f"{name:24s} n {mask.sum():6d}  V mean {vm.mean():8.2f} (5/50/95% {v_pct})  G mean {gm.mean():8.2f} "
              f"(5/50/95% {g_pct})  mean |V - G| {np.abs(vm - gm).mean():7.2f}")


if __name__ == "__main__":
    main()
