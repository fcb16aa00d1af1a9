"""bar_clearance.py's figure against the simulator's own contacts: replay a run with a gate at its best plane.

benchmarks/bar_clearance.py reads a recorded run and says which lower edge a best-placed gate may have without the
robot touching it. This replays the same deterministic run (benchmarks/jump_limit.py's settings: no randomisation,
yaw 0) in one world per lower edge tried, each with a gate 2 m wide (so only its lower bar is in reach) at that plane,
and counts the steps with a robot-gate contact force: edges below the figure should stay untouched and higher ones
touched, up to what 50 Hz sampling and straight segments between samples miss.

usage: python benchmarks/bar_clearance_check.py RESULT.json [--offsets -0.04 -0.02 0 0.02 0.04] [--thickness 0.06]
       [--skip-s 1.8]
       python benchmarks/bar_clearance_check.py --policy checkpoints/low/policy.pt --command 1.6 [--seconds 6]
RESULT.json is a benchmarks/jump_limit.py --out file (its lead-in and best schedule are replayed); with --policy the
low level runs alone at the command. The first --skip-s seconds are left out of the plane search: the start from
rest, or most of the lead-in (the default 1.8 s leaves the robot's front short of where a jump that starts at 2.0 s
takes off; any plane the robot's front has passed when the window opens is not searched)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import warp as wp

from consjump.evaluation.clearance import BAR_DEPTH_M, best_plane, sim_shape_points, world_points
from consjump.policy import load_low_level_policy

from jump_limit import jump_env, lead_in_driver, rollout, schedule_actions  # benchmarks/, beside this file

GATE_WIDTH = 2.0  # m: the inner side, so the side bars stay out of a straight run's reach


def lead_in_and_schedule(args, result: dict | None, env):
    """(lead-in driver, its steps, open-loop schedule (T, W, 12)) of the run to replay in every world of env: a
    jump_limit result's lead-in and best schedule, or --policy alone for --seconds."""
    if result is None:
        steps = int(round(args.seconds / env.control_dt))
        return load_low_level_policy(args.policy), steps, np.zeros((0, env.num_envs, env.num_actions), np.float32)
    lead_args = argparse.Namespace(policy=None if result["lead_in"] == "standing" else result["lead_in"],
                                   lead_in_s=result["lead_in_s"])
    lead_in, start = lead_in_driver(lead_args, env)
    params = np.repeat(np.asarray(result["best_schedule"])[None], env.num_envs, axis=0)
    return lead_in, start, schedule_actions(params, result.get("leaps", 1))


def place_gates(env, gates: np.ndarray) -> None:
    """One gate per world, rows (x, y, z, l_out, l_in, thickness)."""
    with wp.ScopedDevice(env.wp_device):
        env.sim.set_gates(wp.array(np.ones(env.num_envs, np.float32), dtype=float),
                          wp.array(gates.astype(np.float32), dtype=float))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("result", nargs="?")
    p.add_argument("--policy")
    p.add_argument("--command", type=float, default=2.4)
    p.add_argument("--seconds", type=float, default=6.0)
    p.add_argument("--offsets", type=float, nargs="+", default=[-0.04, -0.02, 0.0, 0.02, 0.04])
    p.add_argument("--thickness", type=float, default=BAR_DEPTH_M)
    p.add_argument("--skip-s", type=float, default=1.8)
    args = p.parse_args()
    if bool(args.result) == bool(args.policy):
        p.error("give a jump_limit result file or --policy, not both")
    result = json.loads(Path(args.result).read_text()) if args.result else None
    scale, v_x = (result["no_load_speed_scale"], result["command_v_x"]) if result else (1.0, args.command)
    env = jump_env(len(args.offsets), scale, 0, v_x, gate=True)
    lead_in, start, schedule = lead_in_and_schedule(args, result, env)
    local, radii, bodies = sim_shape_points(env.sim)
    place_gates(env, np.tile([100.0, 0.0, 0.5, 0.9, 0.7, args.thickness], (env.num_envs, 1)))  # out of reach
    free = rollout(env, lead_in, start, schedule)
    k = int(round(args.skip_s / env.control_dt))
    poses = free["body_q"][k:free["alive"][:, 0].sum(), 0]  # a reset puts the robot back at the start
    points = world_points(poses, local, bodies)
    z = points[..., 2]
    plane, edge, _ = best_plane(points[..., 0], z - radii, z + radii, 0.5 * args.thickness)  # yaw 0: gates face +x
    y = poses[:, 0, 1]
    print(f"best plane x {plane:.2f} m, lower edge cleared {edge:.3f} m; base y {y.min():.2f} .. {y.max():.2f} m")
    place_gates(env, np.array([[plane, y.mean(), edge + d + 0.5 * GATE_WIDTH, GATE_WIDTH + 0.2, GATE_WIDTH,
                                args.thickness] for d in args.offsets]))
    gated = rollout(env, lead_in, start, schedule)
    touching = (gated["gate"] & gated["alive"]).sum(0)  # steps with a gate contact before any reset
    for d, n in zip(args.offsets, touching):
        print(f"  lower edge {edge + d:.3f} m: {n} steps touching the gate")


if __name__ == "__main__":
    main()
