"""Ground-truth geometry of a square gate frame, shared by the renderers and the evaluation so that what is
drawn and what the detector is scored against come from one definition."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from consjump.perception.camera import rot_z


@dataclass(frozen=True)
class GateGeometry:
    """A vertical square frame: centre [m] (middle of its thickness), outer / inner side l_out / l_in [m],
    thickness along its normal [m] and yaw [rad]. At yaw 0 the frame lies in a plane x = const (it faces
    the x axis) and a robot walking along +x passes through it."""

    center: tuple[float, float, float]
    l_out: float
    l_in: float
    thickness: float = 0.0
    yaw: float = 0.0

    def __post_init__(self):
        c = tuple(float(v) for v in np.asarray(self.center, dtype=np.float64).reshape(-1))
        if len(c) != 3 or not all(math.isfinite(v) for v in c):
            raise ValueError(f"gate.center must be 3 finite numbers, got {self.center!r}")
        object.__setattr__(self, "center", c)
        if not (math.isfinite(self.l_in) and math.isfinite(self.l_out) and 0.0 < self.l_in < self.l_out):
            raise ValueError(f"gate needs 0 < l_in < l_out, got l_in={self.l_in}, l_out={self.l_out}")
        if not (math.isfinite(self.thickness) and self.thickness >= 0.0):
            raise ValueError(f"gate.thickness must be >= 0, got {self.thickness}")
        if not math.isfinite(self.yaw):
            raise ValueError(f"gate.yaw must be finite, got {self.yaw}")

    @property
    def rotation(self) -> np.ndarray:
        """Gate axes in the world: columns normal (x), lateral (y), up (z)."""
        return rot_z(self.yaw)

    @property
    def normal(self) -> np.ndarray:
        return self.rotation[:, 0]

    @property
    def bar_width(self) -> float:
        return 0.5 * (self.l_out - self.l_in)

    def face_center(self, viewpoint_w) -> np.ndarray:
        """Centre of the face that viewpoint_w sees: what a camera measures on a thick frame."""
        c = np.asarray(self.center)
        side = 1.0 if np.dot(np.asarray(viewpoint_w, dtype=np.float64) - c, self.normal) >= 0.0 else -1.0
        return c + side * 0.5 * self.thickness * self.normal

    def square_corners(self, side: float, viewpoint_w=None) -> np.ndarray:
        """Corners (4, 3) of a square of the given side in the gate plane (the visible face if a viewpoint is
        given), counter-clockwise seen from -normal, starting bottom-left."""
        origin = self.face_center(viewpoint_w) if viewpoint_w is not None else np.asarray(self.center)
        h = 0.5 * side
        local = np.array([[0.0, h, -h], [0.0, -h, -h], [0.0, -h, h], [0.0, h, h]])
        return origin + local @ self.rotation.T

    def bars(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The frame as four boxes (top, bottom, left, right): (centre_w (3,), half extents in gate axes (3,))."""
        c = np.asarray(self.center)
        r = self.rotation
        w, t = self.bar_width, self.thickness
        off = 0.5 * (self.l_in + w)
        horiz = np.array([0.5 * t, 0.5 * self.l_out, 0.5 * w])
        vert = np.array([0.5 * t, 0.5 * w, 0.5 * self.l_in])
        return [
            (c + r @ np.array([0.0, 0.0, off]), horiz),
            (c + r @ np.array([0.0, 0.0, -off]), horiz),
            (c + r @ np.array([0.0, off, 0.0]), vert),
            (c + r @ np.array([0.0, -off, 0.0]), vert),
        ]
