"""Sensor noise for simulated RGB-D frames, so the detector is scored on images as imperfect as a D435i's:
stereo depth noise that grows with the square of the distance, dropouts and range limits, and pixel noise."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SensorNoise:
    """Noise parameters. Depth sigma = subpixel * z^2 / (depth_focal_px * baseline) (stereo disparity error);
    dropout is the fraction of depth pixels reported invalid (0); depth outside [min_range, max_range] is 0;
    rgb_sigma is Gaussian pixel noise in 8-bit levels."""

    baseline: float = 0.050
    depth_focal_px: float = 385.0
    subpixel: float = 0.08
    dropout: float = 0.02
    min_range: float = 0.2
    max_range: float = 10.0
    rgb_sigma: float = 3.0

    def __post_init__(self):
        for name in ("baseline", "depth_focal_px", "subpixel", "min_range", "max_range", "rgb_sigma"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"noise.{name} must be finite and >= 0, got {value}")
        if self.baseline == 0.0 or self.depth_focal_px == 0.0:
            raise ValueError("noise.baseline and noise.depth_focal_px must be positive")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"noise.dropout must be in [0, 1), got {self.dropout}")
        if self.min_range >= self.max_range:
            raise ValueError(f"noise.min_range ({self.min_range}) must be below noise.max_range ({self.max_range})")

    @classmethod
    def none(cls) -> SensorNoise:
        """No noise, no dropouts and an unlimited range: for exact checks."""
        return cls(subpixel=0.0, dropout=0.0, min_range=0.0, max_range=1e9, rgb_sigma=0.0)

    def depth_sigma(self, z: np.ndarray) -> np.ndarray:
        return self.subpixel * np.square(z) / (self.depth_focal_px * self.baseline)

    def apply(self, rgb: np.ndarray, depth: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Noisy copies of an (H, W, 3) uint8 image and an (H, W) float32 depth [m] (0 = no return)."""
        out_rgb = rgb
        if self.rgb_sigma > 0.0:
            noisy = rgb.astype(np.float32) + rng.normal(0.0, self.rgb_sigma, rgb.shape).astype(np.float32)
            out_rgb = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
        z = depth.astype(np.float32)
        valid = z > 0.0
        noisy_z = z + (rng.standard_normal(z.shape) * self.depth_sigma(z)).astype(np.float32)
        keep = valid & (noisy_z >= self.min_range) & (noisy_z <= self.max_range)
        if self.dropout > 0.0:
            keep &= rng.random(z.shape) >= self.dropout
        return out_rgb, np.where(keep, noisy_z, np.float32(0.0)).astype(np.float32)
