"""Ray-cast renderer of a black gate frame over a checkered ground and a bright sky, in numpy: fast, exact
ground truth for detector tests and evaluation without a simulator, with the camera's distortion and
anti-aliased gate edges (supersampling of the pixels next to them) so sub-pixel corner refinement is exercised."""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from consjump.perception.camera import Camera, CameraIntrinsics
from consjump.perception.gate_geometry import GateGeometry
from consjump.perception.noise import SensorNoise


@dataclass(frozen=True)
class SceneColors:
    """RGB colours (0-255): a dark frame, two ground tiles of tile [m] side, and the sky."""

    gate: tuple[int, int, int] = (18, 18, 22)
    ground_a: tuple[int, int, int] = (150, 140, 120)
    ground_b: tuple[int, int, int] = (175, 165, 150)
    sky: tuple[int, int, int] = (200, 215, 235)
    tile: float = 0.5


@lru_cache(maxsize=4)
def _ray_map(intrinsics: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Undistorted normalised coordinates at every pixel centre (H, W, 2) and their derivatives along u and v,
    so sub-pixel samples are a first-order step away instead of another distortion inversion."""
    h, w = intrinsics.height, intrinsics.width
    v, u = np.mgrid[0:h, 0:w].astype(np.float64)
    xy = intrinsics.pixels_to_normalized(np.stack([u.ravel(), v.ravel()], -1)).reshape(h, w, 2)
    d_dv, d_du = np.gradient(xy, axis=(0, 1))
    return xy, d_du, d_dv


def _shade(camera: Camera, gate: GateGeometry | None, xy: np.ndarray, colors: SceneColors):
    """Colour (N, 3) float, camera depth (N,) (0 = sky) and gate hits (N,) for normalised coordinates (N, 2)."""
    dirs = np.column_stack([xy, np.ones(len(xy))]) @ camera.rotation_wc.T
    o = camera.position_w
    t = np.full(len(xy), np.inf)
    color = np.tile(np.asarray(colors.sky, dtype=np.float64), (len(xy), 1))

    with np.errstate(divide="ignore", invalid="ignore"):
        t_ground = np.where(dirs[:, 2] < 0.0, -o[2] / dirs[:, 2], np.inf) if o[2] > 0.0 else np.full(len(xy), np.inf)
    hit = np.isfinite(t_ground)
    if np.any(hit):
        p = o[:2] + t_ground[hit, None] * dirs[hit, :2]
        tiles = (np.floor(p[:, 0] / colors.tile) + np.floor(p[:, 1] / colors.tile)).astype(np.int64) % 2
        color[hit] = np.where(tiles[:, None] == 0, colors.ground_a, colors.ground_b)
        t[hit] = t_ground[hit]

    if gate is not None:
        r = gate.rotation
        face = gate.face_center(o)
        denom = dirs @ r[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t_gate = np.dot(face - o, r[:, 0]) / denom
        local = (o - face) @ r[:, 1:] + t_gate[:, None] * (dirs @ r[:, 1:])
        extent = np.max(np.abs(local), axis=1)
        on_frame = (t_gate > 0.0) & (t_gate < t) & (extent <= 0.5 * gate.l_out) & (extent > 0.5 * gate.l_in)
        color[on_frame] = colors.gate
        t[on_frame] = t_gate[on_frame]
    else:
        on_frame = np.zeros(len(xy), dtype=bool)
    return color, np.where(np.isfinite(t), t, 0.0), on_frame


def render_gate(
    camera: Camera,
    gate: GateGeometry | None,
    *,
    noise: SensorNoise | None = None,
    rng: np.random.Generator | None = None,
    colors: SceneColors = SceneColors(),
    supersample: int = 4,
) -> tuple[np.ndarray, np.ndarray]:
    """Render (rgb (H, W, 3) uint8, depth (H, W) float32 [m], 0 = no return) of a planar frame drawn at the
    face the camera sees; gate None renders an empty scene. Noise is applied when given."""
    if supersample < 1:
        raise ValueError(f"supersample must be >= 1, got {supersample}")
    intr = camera.intrinsics
    h, w = intr.height, intr.width
    xy, d_du, d_dv = _ray_map(intr)
    color, depth, on_gate = _shade(camera, gate, xy.reshape(-1, 2), colors)
    color = color.reshape(h, w, 3)

    if supersample > 1:
        on_gate = on_gate.reshape(h, w).astype(np.uint8)
        kernel = np.ones((3, 3), np.uint8)
        rows, cols = np.nonzero(cv2.dilate(on_gate, kernel) != cv2.erode(on_gate, kernel))
        offsets = (np.arange(supersample) + 0.5) / supersample - 0.5
        base, du, dv = xy[rows, cols], d_du[rows, cols], d_dv[rows, cols]
        acc = np.zeros((len(rows), 3))
        for oy in offsets:
            for ox in offsets:
                acc += _shade(camera, gate, base + ox * du + oy * dv, colors)[0]
        color[rows, cols] = acc / supersample**2

    rgb = np.clip(np.rint(color), 0, 255).astype(np.uint8)
    depth = depth.reshape(h, w).astype(np.float32)
    if noise is not None:
        rgb, depth = noise.apply(rgb, depth, rng if rng is not None else np.random.default_rng())
    return rgb, depth
