"""Reading RGB-D frames and intrinsics from disk, and writing PNGs atomically (consjump.atomic: temp file +
os.replace), so a reader never sees half a file."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from consjump import atomic
from consjump.perception.camera import CameraIntrinsics


def load_rgb(path) -> np.ndarray:
    """(H, W, 3) uint8 RGB from any image OpenCV reads."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"rgb image not found: {path}")
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"rgb image {path} could not be decoded")
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def load_depth(path) -> np.ndarray:
    """(H, W) float32 depth [m]: .npy in metres, or a 16-bit PNG/TIFF in millimetres (RealSense's format)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"depth image not found: {path}")
    if path.suffix.lower() == ".npy":
        depth = np.load(path, allow_pickle=False)
        if not np.issubdtype(depth.dtype, np.floating):
            raise ValueError(f"depth {path}: .npy depth must hold float metres, got {depth.dtype}")
        return depth.astype(np.float32)
    depth = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if depth is None:
        raise ValueError(f"depth image {path} could not be decoded")
    if depth.ndim != 2:
        raise ValueError(f"depth {path} must have one channel, got shape {depth.shape}")
    if depth.dtype == np.uint16:
        return depth.astype(np.float32) * np.float32(1e-3)
    if depth.dtype == np.float32:
        return depth
    raise ValueError(f"depth {path} must be uint16 millimetres or float32 metres, got {depth.dtype}")


def load_intrinsics(path) -> CameraIntrinsics:
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"intrinsics file not found: {path}") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"intrinsics file {path} is not valid JSON: {e}") from None
    if not isinstance(data, dict):
        raise ValueError(f"intrinsics file {path} must hold a JSON object")
    return CameraIntrinsics.from_dict(data)


def write_png(path, rgb: np.ndarray) -> Path:
    ok, buf = cv2.imencode(".png", rgb[..., ::-1] if rgb.ndim == 3 else rgb)
    if not ok:
        raise ValueError(f"could not encode {path} as PNG")
    return atomic.write_bytes(path, buf.tobytes())
