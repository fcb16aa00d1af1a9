"""A scripted, distance-aware high level over the frozen low level: how far timing alone carries the robot through.

It steers at the gate centre (w_z = gain x heading error, clipped to the command range) and holds v_far until the
base is `switch` metres (horizontally) from the gate centre, then v_near. It reads the robot and gate state from the
simulator, so it knows the distance that SPEC's o_H leaves out (TRAINING.md, session 10). A sweep over (v_far, v_near,
switch) on the `random` suite gives a reference for the trained gate policy: whether pacing far and speeding up near
the gate, the paper's behaviour, works with this low level, and where a take-off from a fixed distance puts it.

usage: python benchmarks/scripted_gate_policy.py [--low CHECKPOINT] [--episodes N] [--seed S]
       [--v-far 1.0 1.8] [--v-near 2.0 2.4] [--switch 0.8 1.2 1.6 2.0]
(defaults: the shipped checkpoints/low/policy.pt, 200 gates of the `random` suite at seed 0, as `consjump eval gate
--suite random --episodes 200`). Prints success, falls, misses, collision onsets per episode and passes in flight."""

from __future__ import annotations

import argparse
import itertools
import math
from pathlib import Path

import torch
import warp as wp

from consjump.envs.gate_env import GateEnv, gate_env_config
from consjump.envs.sim import quiet_warp
from consjump.evaluation.gate_suites import build_suite, run_suite, summarise
from consjump.kernels.frames import COORDS_PER_WORLD
from consjump.motions.rotations import yaw_of
from consjump.policy import load_low_level_policy

quiet_warp()
REPO = Path(__file__).resolve().parents[1]
HEADING_GAIN = 2.0  # rad/s of yaw-rate command per rad of heading error


def scripted_policy(env: GateEnv, v_far: float, v_near: float, switch: float):
    """obs -> actions (command minus the env's action offset) from the simulator's base pose and gate."""
    lim, offset = env.cfg.actions, torch.tensor(env.cfg.actions.offset)

    def policy(_obs: torch.Tensor) -> torch.Tensor:
        q = wp.to_torch(env.sim.state_0.joint_q).view(env.num_envs, COORDS_PER_WORLD)
        yaw = torch.from_numpy(yaw_of(q[:, 3:7].numpy())).to(q.dtype)
        ahead = env.gate_t[:, :2] - q[:, :2]
        error = torch.remainder(torch.atan2(ahead[:, 1], ahead[:, 0]) - yaw + math.pi, 2.0 * math.pi) - math.pi
        v_x = torch.where(ahead.norm(dim=1) > switch, v_far, v_near)
        w_z = (HEADING_GAIN * error).clamp(*lim.w_z)
        return torch.stack([v_x, w_z], 1) - offset

    return policy


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--low", default=str(REPO / "checkpoints/low/policy.pt"))
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--v-far", type=float, nargs="+", default=[1.0, 1.8])
    p.add_argument("--v-near", type=float, nargs="+", default=[2.0, 2.4])
    p.add_argument("--switch", type=float, nargs="+", default=[0.8, 1.2, 1.6, 2.0])
    args = p.parse_args()
    cfg = gate_env_config(args.episodes, "cpu", args.seed)
    cfg.record_inner_trace = True  # the suite's approach profile reads the 50 Hz states
    env = GateEnv(cfg, load_low_level_policy(args.low, device=torch.device("cpu")))
    spec = build_suite("random", cfg.low.gate, args.episodes, args.seed)
    print("v_far v_near switch | success falls misses timeouts | collisions/ep | passes (in flight)")
    for v_far, v_near, switch in itertools.product(args.v_far, args.v_near, args.switch):
        rows, _ = run_suite(env, scripted_policy(env, v_far, v_near, switch), spec)
        s = summarise(rows)
        print(f"{v_far:5.2f} {v_near:6.2f} {switch:6.2f} | {100 * s['success_rate']:6.1f}% {s['falls']:5d} "
              f"{s['misses']:6d} {s['timeouts']:8d} | {s['mean_collisions']:13.2f} | {s['passes']} "
              f"({s['passes_in_flight']})", flush=True)


if __name__ == "__main__":
    main()
