"""Pinhole camera model: intrinsics with OpenCV distortion, the robot-mounted pose, and the projection
P1 P2 [x y z 1]^T = d [u v 1]^T that the detector inverts to place image corners in the world.

Frames: world and robot base are Z up (base: x forward, y left); the camera frame is OpenCV's optical
frame (x right, y down, z forward), so d is the planar depth an RGB-D sensor reports. Pixel (row i,
column j) has its centre at (u, v) = (j, i).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-12)

# Columns are the camera axes (x right, y down, z forward) written in the base frame (x fwd, y left, z up).
_R_BASE_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def _finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    return value


def rot_z(yaw: float) -> np.ndarray:
    """Rotation about the world's vertical axis by yaw [rad]."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_y(pitch: float) -> np.ndarray:
    """Rotation about the y axis by pitch [rad] (positive tilts a forward axis down in a Z-up frame)."""
    c, s = math.cos(pitch), math.sin(pitch)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def quat_wxyz_to_matrix(quat_wxyz) -> np.ndarray:
    """Rotation matrix of a (w, x, y, z) quaternion, normalised first so sim states with drift are fine."""
    q = np.asarray(quat_wxyz, dtype=np.float64).reshape(-1)
    if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-9:
        raise ValueError(f"base_quat_wxyz must be 4 finite numbers with non-zero norm, got {quat_wxyz!r}")
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True)
class CameraIntrinsics:
    """Image size, focal lengths, principal point [px] and OpenCV distortion (k1, k2, p1, p2, k3)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    distortion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value <= 0:
                raise ValueError(f"intrinsics.{name} must be a positive integer, got {value!r}")
        for name in ("fx", "fy"):
            if _finite(f"intrinsics.{name}", getattr(self, name)) <= 0.0:
                raise ValueError(f"intrinsics.{name} must be positive, got {getattr(self, name)}")
        for name in ("cx", "cy"):
            _finite(f"intrinsics.{name}", getattr(self, name))
        dist = tuple(float(v) for v in np.asarray(self.distortion, dtype=np.float64).reshape(-1))
        if len(dist) != 5 or not all(math.isfinite(v) for v in dist):
            raise ValueError(f"intrinsics.distortion must be 5 finite numbers (k1, k2, p1, p2, k3), got {dist}")
        object.__setattr__(self, "distortion", dist)

    @classmethod
    def d435i(cls, width: int = 640, height: int = 480, distortion=(0.0, 0.0, 0.0, 0.0, 0.0)) -> CameraIntrinsics:
        """RealSense D435i colour stream (69 x 42 deg FOV at 640x480, depth aligned to it), scaled to the size."""
        s = width / 640.0
        return cls(width, height, 615.0 * s, 615.0 * s, (width - 1) / 2.0, (height - 1) / 2.0, tuple(distortion))

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def dist_coeffs(self) -> np.ndarray:
        return np.asarray(self.distortion, dtype=np.float64)

    @property
    def P1(self) -> np.ndarray:
        """3x4 projection K [I | 0] from camera coordinates to homogeneous (undistorted) pixels."""
        return np.hstack([self.K, np.zeros((3, 1))])

    def to_dict(self) -> dict:
        return {
            "width": self.width,
            "height": self.height,
            "fx": self.fx,
            "fy": self.fy,
            "cx": self.cx,
            "cy": self.cy,
            "distortion": list(self.distortion),
        }

    @classmethod
    def from_dict(cls, data: dict) -> CameraIntrinsics:
        required = ("width", "height", "fx", "fy", "cx", "cy")
        missing = [k for k in required if k not in data]
        if missing:
            raise ValueError(f"intrinsics is missing {', '.join(missing)} (needs {', '.join(required)})")
        unknown = sorted(set(data) - set(required) - {"distortion"})
        if unknown:
            raise ValueError(f"intrinsics has unknown keys {unknown}")
        return cls(
            int(data["width"]),
            int(data["height"]),
            float(data["fx"]),
            float(data["fy"]),
            float(data["cx"]),
            float(data["cy"]),
            tuple(data.get("distortion", (0.0,) * 5)),
        )

    def normalized_to_pixels(self, xy: np.ndarray) -> np.ndarray:
        """Apply distortion and K to normalised image coordinates (N, 2); returns raw pixels (N, 2)."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        k1, k2, p1, p2, k3 = self.distortion
        x, y = xy[:, 0], xy[:, 1]
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        return np.stack([self.fx * xd + self.cx, self.fy * yd + self.cy], axis=-1)

    def pixels_to_normalized(self, uv: np.ndarray) -> np.ndarray:
        """Invert distortion for raw pixels (N, 2); returns undistorted normalised coordinates (N, 2)."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 1, 2)
        if uv.shape[0] == 0:
            return np.zeros((0, 2))
        if not any(self.distortion):
            return ((uv[:, 0] - (self.cx, self.cy)) / (self.fx, self.fy)).astype(np.float64)
        return cv2.undistortPoints(uv, self.K, self.dist_coeffs, criteria=_UNDISTORT_CRITERIA).reshape(-1, 2)

    def undistort_pixels(self, uv: np.ndarray) -> np.ndarray:
        """Raw pixels to the pixels an ideal pinhole (same K) would see, where straight edges stay straight."""
        xy = self.pixels_to_normalized(uv)
        return xy * (self.fx, self.fy) + (self.cx, self.cy)

    def distort_pixels(self, uv_ideal: np.ndarray) -> np.ndarray:
        """Ideal pinhole pixels back to raw pixels (inverse of undistort_pixels)."""
        uv_ideal = np.asarray(uv_ideal, dtype=np.float64).reshape(-1, 2)
        return self.normalized_to_pixels((uv_ideal - (self.cx, self.cy)) / (self.fx, self.fy))


@dataclass(frozen=True)
class CameraMount:
    """Where the camera sits on the robot base: offset [m] in the base frame and downward pitch [rad].

    The default is a forward-facing head camera at the front of an Aliengo-sized trunk.
    """

    offset: tuple[float, float, float] = (0.32, 0.0, 0.06)
    pitch: float = 0.0

    def rotation_base_camera(self) -> np.ndarray:
        """Camera axes (optical frame) in the base frame."""
        return rot_y(_finite("mount.pitch", self.pitch)) @ _R_BASE_OPTICAL


@dataclass(frozen=True)
class Camera:
    """Intrinsics plus pose: rotation_wc (camera axes in the world) and position_w (optical centre)."""

    intrinsics: CameraIntrinsics
    rotation_wc: np.ndarray = field(default_factory=lambda: np.eye(3))
    position_w: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        if not isinstance(self.intrinsics, CameraIntrinsics):
            raise TypeError(f"camera.intrinsics must be CameraIntrinsics, got {type(self.intrinsics).__name__}")
        r = np.asarray(self.rotation_wc, dtype=np.float64)
        p = np.asarray(self.position_w, dtype=np.float64).reshape(-1)
        if r.shape != (3, 3) or not np.all(np.isfinite(r)) or not np.allclose(r.T @ r, np.eye(3), atol=1e-6):
            raise ValueError(f"camera.rotation_wc must be a finite 3x3 rotation matrix, got {r.tolist()}")
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"camera.position_w must be 3 finite numbers, got {p.tolist()}")
        object.__setattr__(self, "rotation_wc", r)
        object.__setattr__(self, "position_w", p)

    @classmethod
    def on_robot(
        cls, intrinsics: CameraIntrinsics, base_pos, base_quat_wxyz, mount: CameraMount | None = None
    ) -> Camera:
        """Camera carried by a robot base at base_pos with orientation base_quat_wxyz (w, x, y, z)."""
        mount = mount or CameraMount()
        r_wb = quat_wxyz_to_matrix(base_quat_wxyz)
        base_pos = np.asarray(base_pos, dtype=np.float64).reshape(-1)
        if base_pos.shape != (3,) or not np.all(np.isfinite(base_pos)):
            raise ValueError(f"base_pos must be 3 finite numbers, got {base_pos.tolist()}")
        return cls(intrinsics, r_wb @ mount.rotation_base_camera(), base_pos + r_wb @ np.asarray(mount.offset))

    @classmethod
    def looking_along(cls, intrinsics: CameraIntrinsics, position_w, yaw: float = 0.0, pitch: float = 0.0) -> Camera:
        """Level camera at position_w looking along world +x turned by yaw, tilted down by pitch [rad]."""
        return cls(intrinsics, rot_z(_finite("yaw", yaw)) @ rot_y(_finite("pitch", pitch)) @ _R_BASE_OPTICAL,
                   np.asarray(position_w, dtype=np.float64))

    @property
    def P2(self) -> np.ndarray:
        """4x4 world-to-camera transform."""
        t = np.eye(4)
        t[:3, :3] = self.rotation_wc.T
        t[:3, 3] = -self.rotation_wc.T @ self.position_w
        return t

    def world_to_camera(self, points_w: np.ndarray) -> np.ndarray:
        return (np.asarray(points_w, dtype=np.float64) - self.position_w) @ self.rotation_wc

    def camera_to_world(self, points_c: np.ndarray) -> np.ndarray:
        return np.asarray(points_c, dtype=np.float64) @ self.rotation_wc.T + self.position_w

    def project(self, points_w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World points (N, 3) to raw (distorted) pixels (N, 2) and depth d (N,); d <= 0 is behind the camera."""
        pc = self.world_to_camera(np.asarray(points_w, dtype=np.float64).reshape(-1, 3))
        d = pc[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = pc[:, :2] / d[:, None]
        return self.intrinsics.normalized_to_pixels(xy), d

    def back_project(self, uv: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """Raw pixels (N, 2) with depth d (N,) to world points: solves P1 P2 [x y z 1]^T = d [u v 1]^T."""
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        d = np.asarray(depth, dtype=np.float64).reshape(-1)
        if d.shape[0] != uv.shape[0]:
            raise ValueError(
                f"back_project needs one depth per pixel, got {uv.shape[0]} pixels and {d.shape[0]} depths"
            )
        xy = self.intrinsics.pixels_to_normalized(uv)
        return self.camera_to_world(np.column_stack([xy * d[:, None], d]))
