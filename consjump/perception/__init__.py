"""Gate perception: camera model, RGB-D gate detector, low-pass filter of its estimates, simulated cameras
(numpy ray caster; Newton's SensorCamera in `consjump.perception.newton_camera`, imported on demand because it
loads Warp) and the evaluation of the detector on simulated approaches.

An environment uses it as::

    estimate = detector.detect(rgb, depth, camera)   # GateEstimate in the world frame
    p_and_sizes = gate_filter.update(estimate)        # [p_G (3), l_in, l_out], held over missed frames
"""

from consjump.perception.camera import Camera, CameraIntrinsics, CameraMount
from consjump.perception.detector import GateDetector, GateEstimate
from consjump.perception.gate_geometry import GateGeometry
from consjump.perception.lowpass import GateFilter, LowPassFilter, butter_lowpass
from consjump.perception.noise import SensorNoise
from consjump.perception.synthetic import render_gate

__all__ = [
    "Camera",
    "CameraIntrinsics",
    "CameraMount",
    "GateDetector",
    "GateEstimate",
    "GateFilter",
    "GateGeometry",
    "LowPassFilter",
    "SensorNoise",
    "butter_lowpass",
    "render_gate",
]
