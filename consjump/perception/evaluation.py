"""Detector evaluation on simulated approaches: a camera walks toward gates of several sizes and yaw angles;
at each distance a noisy frame is rendered and the estimate scored against the ground truth. Reports the
detection rate and centre / l_in / l_out errors against distance, yaw and size (JSON + PNG plots)."""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from consjump.atomic import write_json
from consjump.perception.camera import Camera, CameraIntrinsics
from consjump.perception.detector import GateDetector
from consjump.perception.gate_geometry import GateGeometry
from consjump.perception.image_io import write_png
from consjump.perception.noise import SensorNoise
from consjump.perception.plotting import line_chart
from consjump.perception.synthetic import render_gate

RENDERERS = ("synthetic", "newton")


@dataclass(frozen=True)
class EvalConfig:
    """Approach grid. distances [m] run from the camera to the gate centre along x; sizes are l_out [m] with
    l_in = l_out - 2 bar_width; each (size, yaw, trial) is one approach with its own lateral offset (up to
    lateral_jitter [m]) and noise. thickness only matters to the Newton renderer (the numpy one is planar)."""

    distances: tuple[float, ...] = (1.5, 2.0, 3.0, 4.0, 5.0, 6.0)
    yaws_deg: tuple[float, ...] = (0.0, 15.0, 30.0, 45.0)
    sizes: tuple[float, ...] = (0.7, 0.85, 1.0)
    bar_width: float = 0.1
    thickness: float = 0.02
    trials: int = 2
    lateral_jitter: float = 0.2
    camera_height: float = 0.45
    gate_height: float = 0.6
    width: int = 640
    height: int = 480
    distortion: tuple[float, float, float, float, float] = (-0.05, 0.03, 0.0005, -0.0005, 0.0)
    renderer: str = "synthetic"
    seed: int = 0
    noise: SensorNoise = field(default_factory=SensorNoise)

    def __post_init__(self):
        if self.renderer not in RENDERERS:
            raise ValueError(f"renderer must be one of {RENDERERS}, got {self.renderer!r}")
        for name in ("distances", "yaws_deg", "sizes"):
            values = getattr(self, name)
            if len(values) == 0 or not all(math.isfinite(v) for v in values):
                raise ValueError(f"{name} must be a non-empty list of finite numbers, got {values!r}")
        if min(self.distances) <= 0.0:
            raise ValueError(f"distances must be positive, got {self.distances}")
        if min(self.sizes) <= 2.0 * self.bar_width:
            raise ValueError(f"every size must exceed 2 * bar_width = {2 * self.bar_width}, got {self.sizes}")
        if self.trials < 1:
            raise ValueError(f"trials must be >= 1, got {self.trials}")

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return CameraIntrinsics.d435i(self.width, self.height, self.distortion)


def _renderer(config: EvalConfig):
    """render(camera, gate, rng) -> (rgb, depth) for the configured renderer."""
    if config.renderer == "synthetic":
        return lambda camera, gate, rng: render_gate(camera, gate, noise=config.noise, rng=rng)
    from consjump.perception.newton_camera import NewtonCamera, build_gate_scene  # noqa: PLC0415 (loads Warp)

    cameras: dict[GateGeometry, NewtonCamera] = {}

    def render(camera, gate, rng):
        if gate not in cameras:
            cameras.clear()
            cameras[gate] = NewtonCamera(build_gate_scene(gate, device="cpu"), config.intrinsics)
        return cameras[gate].render(camera, noise=config.noise, rng=rng)

    return render


def run_evaluation(config: EvalConfig, detector: GateDetector | None = None) -> dict:
    """Score the detector over the approach grid; returns per-frame records and summaries."""
    detector = detector or GateDetector()
    render = _renderer(config)
    intr = config.intrinsics
    rng = np.random.default_rng(config.seed)
    records, detect_ms = [], []
    for size in config.sizes:
        for yaw_deg in config.yaws_deg:
            for trial in range(config.trials):
                lateral = float(rng.uniform(-config.lateral_jitter, config.lateral_jitter))
                gate = GateGeometry(
                    (0.0, 0.0, config.gate_height), size, size - 2.0 * config.bar_width,
                    config.thickness if config.renderer == "newton" else 0.0, math.radians(yaw_deg),
                )
                for distance in sorted(config.distances, reverse=True):
                    camera = Camera.looking_along(intr, (-distance, lateral, config.camera_height))
                    rgb, depth = render(camera, gate, rng)
                    t0 = time.perf_counter()
                    est = detector.detect(rgb, depth, camera)
                    detect_ms.append(1e3 * (time.perf_counter() - t0))
                    truth = gate.face_center(camera.position_w)
                    records.append({
                        "size": size, "yaw_deg": yaw_deg, "distance": distance, "trial": trial, "lateral": lateral,
                        "detected": est.detected, "reason": est.reason, "confidence": est.confidence,
                        "center_err_mm": float(1e3 * np.linalg.norm(est.center - truth)) if est.detected else None,
                        "l_in_err_mm": float(1e3 * (est.l_in - gate.l_in)) if est.detected else None,
                        "l_out_err_mm": float(1e3 * (est.l_out - gate.l_out)) if est.detected else None,
                    })
    return {
        "config": {**asdict(config), "noise": asdict(config.noise)},
        "frames": len(records),
        "detection_rate": float(np.mean([r["detected"] for r in records])),
        "detect_ms_median": float(np.median(detect_ms)),
        "by_distance": summarize(records, "distance"),
        "by_yaw_deg": summarize(records, "yaw_deg"),
        "by_size": summarize(records, "size"),
        "records": records,
    }


def summarize(records: list[dict], key: str) -> list[dict]:
    """Detection rate and error statistics [mm] of the records grouped by one variable."""
    rows = []
    for value in sorted({r[key] for r in records}):
        group = [r for r in records if r[key] == value]
        hits = [r for r in group if r["detected"]]
        row = {key: value, "frames": len(group), "detection_rate": len(hits) / len(group)}
        for err in ("center_err_mm", "l_in_err_mm", "l_out_err_mm"):
            e = np.array([r[err] for r in hits], dtype=np.float64)
            name = err.removesuffix("_mm")
            row[f"{name}_mean_abs_mm"] = float(np.mean(np.abs(e))) if len(e) else None
            row[f"{name}_p95_abs_mm"] = float(np.percentile(np.abs(e), 95)) if len(e) else None
            if err != "center_err_mm":
                row[f"{name}_bias_mm"] = float(np.mean(e)) if len(e) else None
        rows.append(row)
    return rows


def write_report(results: dict, out_dir) -> list[Path]:
    """results.json plus one PNG per variable (detection rate above, mean absolute errors below)."""
    out_dir = Path(out_dir)
    written = [write_json(out_dir / "results.json", results)]
    for key, label in (("distance", "distance [m]"), ("yaw_deg", "gate yaw [deg]"), ("size", "l_out [m]")):
        rows = results[f"by_{key}"]
        x = [r[key] for r in rows]

        def col(name):
            return np.array([np.nan if r[name] is None else r[name] for r in rows], dtype=np.float64)

        rate = line_chart(x, {"detection rate": col("detection_rate")}, title=f"Detection rate vs {label}",
                          xlabel=label, ylabel="rate", ylim=(0.0, 1.0))
        errors = line_chart(
            x,
            {"centre": col("center_err_mean_abs_mm"), "l_in": col("l_in_err_mean_abs_mm"),
             "l_out": col("l_out_err_mean_abs_mm")},
            title=f"Mean absolute error vs {label}", xlabel=label, ylabel="mm",
        )
        written.append(write_png(out_dir / f"perception_vs_{key}.png", np.vstack([rate, errors])))
    return written
