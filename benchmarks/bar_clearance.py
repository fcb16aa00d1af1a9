"""How high a gate's lower edge a recorded run clears, if the gate stood at the best place along it.

consjump.evaluation.clearance per world of a recorded run: the highest lower edge a best-placed gate may have, and
how tall an opening the robot then needs (its highest point there minus that edge). That is what a perfectly timed
take-off of the gait could clear; the gate policy only has to find it.

usage: python benchmarks/bar_clearance.py ROLLOUT [ROLLOUT ...] [--skip-s 2] [--thickness 0.06]
Reads `consjump record` rollouts (benchmarks/leap_limits.py records one; benchmarks/jump_limit.py --record writes
its best jump). Positions are taken along the run's direction (the base's displacement over the window, so a world
may start at any yaw), lateral ones ignored: the run is taken as straight at the gate's centre. Steps after a
world's first reset are left out."""

from __future__ import annotations

import argparse

import numpy as np

from consjump.evaluation.clearance import BAR_DEPTH_M, cleared_edge, shape_points, world_points
from consjump.rollout import EVENTS, load_rollout


def report(path: str, skip_s: float, thickness: float) -> None:
    rollout = load_rollout(path)
    k = int(round(skip_s / float(rollout.meta["control_dt"])))
    if k >= rollout.num_steps:
        raise SystemExit(f"{path}: --skip-s {skip_s} leaves none of its {rollout.num_steps} steps")
    local, radii, bodies = shape_points(rollout.meta["model"]["shapes"])
    points = world_points(rollout.arrays["body_q"][k:], local, bodies)
    base = rollout.arrays["joint_q"][k:, :, :3]
    resets = (rollout.arrays["events"][k:] & EVENTS["reset"]) > 0
    edges, openings = [], []
    for w in range(points.shape[1]):
        stop = int(np.argmax(resets[:, w])) if resets[:, w].any() else len(resets)
        edge, opening = cleared_edge(points[:stop, w], radii, base[:stop, w], thickness)
        edges.append(edge)
        openings.append(opening)
    edges, openings = np.array(edges), np.array(openings)
    ok = np.isfinite(edges)
    if not ok.any():
        print(f"{path}: no world passes a whole body length after {skip_s} s")
        return
    print(f"{path}: {ok.sum()} of {len(edges)} worlds pass a whole body length; bar depth {thickness} m; "
          f"best-placed gate per world: lower edge cleared mean {edges[ok].mean():.3f} m (min {edges[ok].min():.3f}, "
          f"max {edges[ok].max():.3f}), opening needed there mean {openings[ok].mean():.3f} m")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("rollouts", nargs="+")
    p.add_argument("--skip-s", type=float, default=0.0, help="leave out the first seconds (the start from rest)")
    p.add_argument("--thickness", type=float, default=BAR_DEPTH_M, help="the bar's depth along the run (m)")
    args = p.parse_args()
    for path in args.rollouts:
        report(path, args.skip_s, args.thickness)


if __name__ == "__main__":
    main()
