"""Triangle meshes and colour/quaternion conversions for drawing Newton shapes with viser.

Boxes and spheres have viser primitives; capsules and cylinders are built here along the local z axis, because
that is Newton's axis for both (viser's cylinder primitive follows three.js, whose axis is y).
"""

from __future__ import annotations

import numpy as np


def xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    """Newton/rollout quaternions are xyzw; viser wants wxyz."""
    q = np.asarray(q)
    return np.concatenate([q[..., 3:4], q[..., :3]], axis=-1)


def rgb255(color) -> tuple[int, int, int]:
    c = np.clip(np.asarray(color, dtype=float)[:3], 0.0, 1.0)
    return tuple(int(round(255 * x)) for x in c)


def _lathe(profile_r: np.ndarray, profile_z: np.ndarray, segments: int) -> tuple[np.ndarray, np.ndarray]:
    """Revolve a (r, z) profile about z; rings with r = 0 collapse to one pole vertex."""
    phi = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    verts, ring_start = [], []
    for r, z in zip(profile_r, profile_z):
        ring_start.append(len(verts))
        if r == 0.0:
            verts.append((0.0, 0.0, z))
        else:
            verts.extend(zip(r * np.cos(phi), r * np.sin(phi), np.full(segments, z)))
    faces = []
    for k in range(len(profile_r) - 1):
        a, b = ring_start[k], ring_start[k + 1]
        a_pole, b_pole = profile_r[k] == 0.0, profile_r[k + 1] == 0.0
        for i in range(segments):
            j = (i + 1) % segments
            if a_pole:
                faces.append((a, b + j, b + i))
            elif b_pole:
                faces.append((a + i, a + j, b))
            else:
                faces.append((a + i, a + j, b + j))
                faces.append((a + i, b + j, b + i))
    return np.asarray(verts, np.float32), np.asarray(faces, np.uint32)


def capsule_mesh(radius: float, half_height: float, segments: int = 24, cap_rings: int = 8):
    """Capsule along z: a cylinder of length 2 half_height with hemispherical caps (Newton's CAPSULE)."""
    theta = np.linspace(-0.5 * np.pi, 0.5 * np.pi, 2 * cap_rings + 1)
    lower, upper = theta[: cap_rings + 1], theta[cap_rings:]
    r = np.concatenate([radius * np.cos(lower), radius * np.cos(upper)])
    z = np.concatenate([radius * np.sin(lower) - half_height, radius * np.sin(upper) + half_height])
    r[0] = r[-1] = 0.0
    return _lathe(r, z, segments)


def cylinder_mesh(radius: float, half_height: float, segments: int = 24):
    """Closed cylinder along z (Newton's CYLINDER)."""
    r = np.array([0.0, radius, radius, 0.0])
    z = np.array([-half_height, -half_height, half_height, half_height])
    return _lathe(r, z, segments)
