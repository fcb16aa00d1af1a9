"""Per-frame timings of the detector and of the Newton camera (issue 7 asks for < 20 ms detection at 640x480),
measured on noisy synthetic frames so they are reproducible on any machine."""

from __future__ import annotations

import os
import time

import numpy as np

from consjump.perception.camera import Camera, CameraIntrinsics
from consjump.perception.detector import GateDetector
from consjump.perception.gate_geometry import GateGeometry
from consjump.perception.noise import SensorNoise
from consjump.perception.synthetic import render_gate

_DISTORTION = (-0.05, 0.03, 0.0005, -0.0005, 0.0)


def _stats(ms: list[float], **extra) -> dict:
    a = np.asarray(ms)
    return {"ms_mean": float(a.mean()), "ms_median": float(np.median(a)), "ms_p95": float(np.percentile(a, 95)),
            "frames": len(a), "cpu_count": os.cpu_count(), **extra}


def benchmark_detector(repeats: int = 20, width: int = 640, height: int = 480, seed: int = 0) -> dict:
    """Detection time per frame over gates at 2-6 m (frames rendered beforehand, not timed)."""
    intr = CameraIntrinsics.d435i(width, height, _DISTORTION)
    rng = np.random.default_rng(seed)
    detector = GateDetector()
    frames = []
    for distance, yaw in ((2.0, 0.0), (3.0, 0.4), (4.5, -0.3), (6.0, 0.2)):
        camera = Camera.looking_along(intr, (-distance, 0.1, 0.45))
        gate = GateGeometry((0.0, 0.0, 0.6), 0.85, 0.65, 0.0, yaw)
        frames.append((*render_gate(camera, gate, noise=SensorNoise(), rng=rng), camera))
    detector.detect(*frames[0])
    ms = []
    for _ in range(repeats):
        for rgb, depth, camera in frames:
            t0 = time.perf_counter()
            detector.detect(rgb, depth, camera)
            ms.append(1e3 * (time.perf_counter() - t0))
    return _stats(ms, width=width, height=height)


def benchmark_newton_camera(frames: int = 20, width: int = 640, height: int = 480, device=None) -> dict:
    """Newton SensorCamera colour + depth render time per frame; the first render (kernel compile or cache
    load) is reported apart."""
    import warp as wp  # noqa: PLC0415 (Warp loads only when this benchmark runs)

    from consjump.perception.newton_camera import NewtonCamera, build_gate_scene  # noqa: PLC0415

    device = device or wp.get_preferred_device()
    intr = CameraIntrinsics.d435i(width, height, _DISTORTION)
    gate = GateGeometry((0.0, 0.0, 0.6), 0.85, 0.65, 0.02, 0.0)
    renderer = NewtonCamera(build_gate_scene(gate, device=device), intr)
    t0 = time.perf_counter()
    renderer.render(Camera.looking_along(intr, (-3.0, 0.0, 0.45)))
    first_s = time.perf_counter() - t0
    ms = []
    for i in range(frames):
        camera = Camera.looking_along(intr, (-3.0 + 0.05 * i, 0.0, 0.45))
        t0 = time.perf_counter()
        renderer.render(camera)
        ms.append(1e3 * (time.perf_counter() - t0))
    return _stats(ms, width=width, height=height, device=str(device), first_render_s=first_s)
