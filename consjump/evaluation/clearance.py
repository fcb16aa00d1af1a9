"""How high a gate's lower edge a motion clears, if the gate stood at the best place along it.

The gate's lower edge ranges 0.05 .. 0.40 m (SPEC's centre height minus half the inner side), and a leg striking the
lower bar is how the gate policy's episodes fail (TRAINING.md, sessions 6, 11 and 17). For a straight run, recorded
or a reference clip, a gate plane is placed at every centimetre along the path; the highest lower edge the robot's
collision geometry (a grid of points through the trunk box, points along the thigh and calf capsules, the foot
spheres) stays above while any of it is within the bar's depth of that plane is what a perfectly timed take-off
clears. Each point's path between two samples is taken as a straight segment, since a swinging foot moves a bar's
depth in one 50 Hz step. Checked against the simulator's own contacts to about 2 cm by
benchmarks/bar_clearance_check.py (TRAINING.md, session 17)."""

from __future__ import annotations

import dataclasses

import numpy as np

from consjump.motions.rotations import quat_rotate
from consjump.rollout import ModelDescription

CAPSULE_POINTS = 9  # points along each capsule's axis
BOX_GRID = (9, 3, 3)  # points across a box's x, y and z extent
PLANE_STEP_M = 0.01
BAR_DEPTH_M = 0.06  # the default bar depth along the run: mid-range of SPEC's 0.02 .. 0.1 m


def shape_points(shapes: list[dict]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The robot's collision geometry (rollout meta model shapes) as points in their bodies' frames: (P, 3) centres,
    (P,) radii (box points have radius 0) and (P,) body indices."""
    centres, radii, bodies = [], [], []
    for s in shapes:
        size, xf = np.asarray(s["size"]), np.asarray(s["xform"])
        if s["type"] == "BOX":  # a grid through the box, so a flat face passing over a bar is seen between corners
            grid = np.array(np.meshgrid(*(np.linspace(-1.0, 1.0, n) for n in BOX_GRID))).reshape(3, -1).T * size
            local, r = quat_rotate(xf[3:], grid) + xf[:3], np.zeros(len(grid))
        elif s["type"] == "CAPSULE":
            axis = np.linspace(-size[1], size[1], CAPSULE_POINTS)[:, None] * np.array([0.0, 0.0, 1.0])
            local, r = quat_rotate(xf[3:], axis) + xf[:3], np.full(CAPSULE_POINTS, size[0])
        elif s["type"] == "SPHERE":
            local, r = xf[None, :3], np.array([size[0]])
        else:  # the hip cylinders sit beside the trunk, inside its height
            continue
        centres.append(local)
        radii.append(r)
        bodies.append(np.full(len(r), s["body"]))
    return np.concatenate(centres), np.concatenate(radii), np.concatenate(bodies)


def sim_shape_points(sim) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """shape_points of a live `consjump.envs.sim.Simulation`'s robot, as a rollout would describe it."""
    model = ModelDescription.from_model(sim.model, sim.layout.bodies_per_world)
    return shape_points([dataclasses.asdict(s) for s in model.shapes])


def world_points(body_q: np.ndarray, local: np.ndarray, bodies: np.ndarray) -> np.ndarray:
    """Body poses (..., B, 7) and shape_points' centres -> the centres in the world (..., P, 3)."""
    q = body_q[..., bodies, :]
    return q[..., :3] + quat_rotate(q[..., 3:], np.broadcast_to(local, q.shape[:-1] + (3,)))


def best_plane(x: np.ndarray, low: np.ndarray, high: np.ndarray, half_depth: float) -> tuple[float, float, float]:
    """For one world's points (T, P) at positions x along the run: the plane's position, the highest lower edge the
    points clear within half_depth of it and the opening they need, over planes every PLANE_STEP_M that the whole
    robot passes (NaN, -inf, NaN if it passes none). Each point's path between two samples is the straight segment
    joining them, so the part of it inside the bar's depth counts even when neither sample is there (a swinging foot
    moves a bar's depth in one 20 ms step and would otherwise slip through the plane unseen)."""
    planes = np.arange(x[0].max(), x[-1].min(), PLANE_STEP_M)
    x0, dx = x[:-1], np.diff(x, axis=0)
    l0, dl = low[:-1], np.diff(low, axis=0)
    h0, dh = high[:-1], np.diff(high, axis=0)
    moving = np.abs(dx) > 1e-9
    safe_dx = np.where(moving, dx, 1.0)
    best = (np.nan, -np.inf, np.nan)
    for xg in planes:
        sa, sb = (xg - half_depth - x0) / safe_dx, (xg + half_depth - x0) / safe_dx
        s_lo = np.where(moving, np.clip(np.minimum(sa, sb), 0.0, 1.0), 0.0)
        s_hi = np.where(moving, np.clip(np.maximum(sa, sb), 0.0, 1.0), 1.0)
        inside = np.where(moving, (np.maximum(sa, sb) >= 0.0) & (np.minimum(sa, sb) <= 1.0),
                          np.abs(x0 - xg) <= half_depth)
        if not inside.any():
            continue
        edge = np.minimum(l0 + s_lo * dl, l0 + s_hi * dl)[inside].min()
        if edge > best[1]:
            top = np.maximum(h0 + s_lo * dh, h0 + s_hi * dh)[inside].max()
            best = (float(xg), float(edge), float(top - edge))
    return best


def cleared_edge(points: np.ndarray, radii: np.ndarray, base: np.ndarray, thickness: float) -> tuple[float, float]:
    """One world's run, points (T, P, 3) and base positions (T, 3): the highest lower edge a best-placed gate of bar
    depth `thickness` has below the robot's geometry, and the opening the robot needs there (-inf and NaN if it does
    not pass a whole body length). Positions are taken along the base's displacement over the run."""
    if len(points) < 2:
        return -np.inf, np.nan
    heading = base[-1, :2] - base[0, :2]
    heading = heading / max(float(np.linalg.norm(heading)), 1e-9)
    along = points[..., :2] @ heading
    z = points[..., 2]
    _, edge, opening = best_plane(along, z - radii, z + radii, 0.5 * thickness)
    return edge, opening


def clip_clearance(clip, thickness: float = BAR_DEPTH_M) -> tuple[float, float]:
    """cleared_edge of a reference clip, its bodies placed by our model's forward kinematics (clip_body_poses)."""
    from consjump.motions.preview import clip_body_poses

    model, body_q = clip_body_poses(clip)
    local, radii, bodies = shape_points([dataclasses.asdict(s) for s in model.shapes])
    return cleared_edge(world_points(body_q[:, 0], local, bodies), radii, clip.root_pos, thickness)
