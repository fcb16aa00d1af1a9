"""Newton SensorCamera frames (small resolution, CPU) agree with the numpy renderer and give the same estimate."""

import numpy as np
import pytest

from consjump.perception import Camera, CameraIntrinsics, GateDetector, GateGeometry, SensorNoise, render_gate

newton_camera = pytest.importorskip("consjump.perception.newton_camera")

INTR = CameraIntrinsics.d435i(320, 240, distortion=(-0.05, 0.03, 0.0005, -0.0005, 0.0))


@pytest.fixture(scope="module")
def scene():
    gate = GateGeometry((0.0, 0.05, 0.6), 0.85, 0.65, 0.01, 0.25)
    renderer = newton_camera.NewtonCamera(newton_camera.build_gate_scene(gate, device="cpu"), INTR)
    return gate, renderer


def test_newton_frame_matches_numpy_render(scene):
    gate, renderer = scene
    camera = Camera.looking_along(INTR, (-2.0, -0.1, 0.45))
    rgb, depth = renderer.render(camera)
    ref_rgb, ref_depth = render_gate(camera, gate)
    assert rgb.shape == (240, 320, 3) and rgb.dtype == np.uint8 and depth.dtype == np.float32
    # Same pixels are gate in both (half-pixel and axis conventions): only edge pixels may differ.
    dark, ref_dark = rgb.mean(axis=2) < 70, ref_rgb.mean(axis=2) < 70
    assert np.mean(dark != ref_dark) < 0.01
    inside = dark & ref_dark
    np.testing.assert_allclose(depth[inside].mean(), ref_depth[inside].mean(), atol=3e-3)
    assert depth[0, 0] == 0.0 and ref_depth[0, 0] == 0.0


def test_newton_frame_estimate_within_tolerance(scene):
    gate, renderer = scene
    camera = Camera.looking_along(INTR, (-2.0, -0.1, 0.45))
    rgb, depth = renderer.render(camera, noise=SensorNoise(), rng=np.random.default_rng(0))
    est = GateDetector().detect(rgb, depth, camera)
    assert est.detected, est.reason
    # 320x240 and a 1 cm thick frame (its far inner edge looks smaller): 10 mm instead of 640x480's 5 mm.
    assert np.linalg.norm(est.center - gate.face_center(camera.position_w)) < 10e-3
    assert abs(est.l_in - gate.l_in) < 10e-3
    assert abs(est.l_out - gate.l_out) < 10e-3
    ref_rgb, ref_depth = render_gate(camera, gate, noise=SensorNoise(), rng=np.random.default_rng(0))
    ref = GateDetector().detect(ref_rgb, ref_depth, camera)
    np.testing.assert_allclose(est.vector(), ref.vector(), atol=10e-3)


def test_newton_scene_rejects_flat_gate():
    with pytest.raises(ValueError, match="thickness"):
        newton_camera.build_gate_scene(GateGeometry((0, 0, 0.6), 0.85, 0.65, 0.0))
