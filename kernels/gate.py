"""Vision-free gate geometry: the frame's four bars for the simulator, and the gate terms of the high-level
observation (d_BG, dphi_z, l_out, l_in), computed from ground truth.

A gate is (centre x, y, z, outer side l_out, inner side l_in, thickness) in a world; its plane faces +x.
Bars: 0 top, 1 bottom, 2 left (+y), 3 right (-y); the top and bottom bars span the full outer width.
"""

import warp as wp

from consjump.kernels.frames import base_heading, base_lin_vel_world, base_pos

GATE_PARAMS = 6  # cx, cy, cz, l_out, l_in, thickness
NUM_BARS = 4
HEADING_SPEED_EPS = 1.0e-3  # m/s: below this the base heading stands in for the velocity direction


@wp.func
def bar_centre_and_half_extents(gate: wp.array2d(dtype=float), w: int, bar: int):
    cx = gate[w, 0]
    cy = gate[w, 1]
    cz = gate[w, 2]
    l_out = gate[w, 3]
    l_in = gate[w, 4]
    half_t = 0.5 * gate[w, 5]
    bar_w = 0.5 * (l_out - l_in)
    off = 0.5 * (l_in + bar_w)
    if bar == 0:
        return wp.vec3(cx, cy, cz + off), wp.vec3(half_t, 0.5 * l_out, 0.5 * bar_w)
    if bar == 1:
        return wp.vec3(cx, cy, cz - off), wp.vec3(half_t, 0.5 * l_out, 0.5 * bar_w)
    if bar == 2:
        return wp.vec3(cx, cy + off, cz), wp.vec3(half_t, 0.5 * bar_w, 0.5 * l_in)
    return wp.vec3(cx, cy - off, cz), wp.vec3(half_t, 0.5 * bar_w, 0.5 * l_in)


@wp.kernel
def place_gate_bars(
    new_gate: wp.array2d(dtype=float),
    world_mask: wp.array(dtype=float),
    gate_shape_start: wp.array(dtype=int),
    gate: wp.array2d(dtype=float),
    shape_transform: wp.array(dtype=wp.transform),
    shape_scale: wp.array(dtype=wp.vec3),
):
    """Adopt new_gate in the masked worlds and write their bar boxes into the model (the solver must then be
    told of the change)."""
    w, bar = wp.tid()
    if world_mask[w] == 0.0:
        return
    if bar == 0:
        for i in range(GATE_PARAMS):
            gate[w, i] = new_gate[w, i]
    centre, half = bar_centre_and_half_extents(new_gate, w, bar)
    s = gate_shape_start[w] + bar
    shape_transform[s] = wp.transform(centre, wp.quat_identity())
    shape_scale[s] = half


@wp.func
def yaw_alignment(d: wp.vec3, v: wp.vec3, heading: wp.vec3) -> float:
    """Angle between the x-y projections of the gate direction and the base velocity (heading when at rest)."""
    dx = d[0]
    dy = d[1]
    vx = v[0]
    vy = v[1]
    if wp.sqrt(vx * vx + vy * vy) < HEADING_SPEED_EPS:
        vx = heading[0]
        vy = heading[1]
    nd = wp.sqrt(dx * dx + dy * dy)
    nv = wp.sqrt(vx * vx + vy * vy)
    if nd < 1.0e-9 or nv < 1.0e-9:
        return 0.0
    c = wp.clamp((dx * vx + dy * vy) / (nd * nv), -1.0, 1.0)
    return wp.acos(c)


@wp.func
def gate_direction(joint_q: wp.array(dtype=float), gate: wp.array2d(dtype=float), w: int) -> wp.vec3:
    """d_BG: unit vector from the base to the gate centre, world frame (zero when they coincide)."""
    rel = wp.vec3(gate[w, 0], gate[w, 1], gate[w, 2]) - base_pos(joint_q, w)
    n = wp.length(rel)
    if n > 1.0e-9:
        return rel / n
    return wp.vec3(0.0)


@wp.kernel
def gate_geometry(
    joint_q: wp.array(dtype=float),
    joint_qd: wp.array(dtype=float),
    gate: wp.array2d(dtype=float),
    out: wp.array2d(dtype=float),
):
    """out[w] = d_BG (3, unit vector base->gate centre, world frame), dphi_z, l_out, l_in."""
    w = wp.tid()
    d = gate_direction(joint_q, gate, w)
    heading = base_heading(joint_q, w)
    dphi = yaw_alignment(d, base_lin_vel_world(joint_qd, w), heading)
    for i in range(3):
        out[w, i] = d[i]
    out[w, 3] = dphi
    out[w, 4] = gate[w, 3]
    out[w, 5] = gate[w, 4]
