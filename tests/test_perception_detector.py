"""Gate detector on synthetic renders with distortion and noise: accuracy at 2 m, not-detected cases, bad inputs."""

import numpy as np
import pytest

from consjump.perception import Camera, CameraIntrinsics, GateDetector, GateGeometry, SensorNoise, render_gate

DIST = (-0.05, 0.03, 0.0005, -0.0005, 0.0)
INTR = CameraIntrinsics.d435i(distortion=DIST)


def _frame(distance=2.0, yaw=0.0, lateral=0.0, size=0.85, seed=0, gate=True):
    camera = Camera.looking_along(INTR, (-distance, lateral, 0.45))
    g = GateGeometry((0.0, 0.0, 0.6), size, size - 0.2, 0.0, yaw)
    rgb, depth = render_gate(camera, g if gate else None, noise=SensorNoise(), rng=np.random.default_rng(seed))
    return rgb, depth, camera, g


@pytest.mark.parametrize(("yaw", "lateral", "size", "seed"), [(0.0, 0.0, 0.85, 0), (0.35, 0.15, 0.7, 1),
                                                              (-0.5, -0.2, 1.0, 2)])
def test_accuracy_at_two_metres(yaw, lateral, size, seed):
    rgb, depth, camera, gate = _frame(2.0, yaw, lateral, size, seed)
    est = GateDetector().detect(rgb, depth, camera)
    assert est.detected, est.reason
    assert np.linalg.norm(est.center - gate.face_center(camera.position_w)) < 5e-3
    assert abs(est.l_in - gate.l_in) < 5e-3
    assert abs(est.l_out - gate.l_out) < 5e-3
    assert est.confidence > 0.9
    np.testing.assert_allclose(est.normal, -gate.normal, atol=0.03)  # faces the camera
    np.testing.assert_allclose(est.vector(), [*est.center, est.l_in, est.l_out])


def test_absent_gate_not_detected():
    rgb, depth, camera, _ = _frame(gate=False)
    est = GateDetector().detect(rgb, depth, camera)
    assert not est.detected and "no dark square frame" in est.reason
    assert np.all(np.isnan(est.vector()))


def test_partly_visible_gate_not_detected():
    rgb, depth, camera, _ = _frame(distance=2.0, lateral=1.0)  # right bar leaves the image
    est = GateDetector().detect(rgb, depth, camera)
    assert not est.detected and "image border" in est.reason


def test_occluded_gate_not_detected():
    rgb, depth, camera, _ = _frame(distance=2.5)
    rgb, depth = rgb.copy(), depth.copy()
    rgb[:, 200:230] = (190, 190, 190)  # a bright pole in front of the left bar
    depth[:, 200:230] = 1.0
    assert not GateDetector().detect(rgb, depth, camera).detected


def test_no_depth_on_frame_not_detected():
    rgb, depth, camera, _ = _frame()
    est = GateDetector().detect(rgb, np.zeros_like(depth), camera)
    assert not est.detected and "no valid depth" in est.reason


def test_uint16_millimetre_depth_matches_float_metres():
    rgb, depth, camera, _ = _frame(seed=3)
    a = GateDetector().detect(rgb, depth, camera)
    b = GateDetector().detect(rgb, np.rint(depth * 1000).astype(np.uint16), camera)
    assert a.detected and b.detected
    np.testing.assert_allclose(a.vector(), b.vector(), atol=2e-3)


def test_malformed_inputs_raise_clear_errors():
    rgb, depth, camera, _ = _frame()
    det = GateDetector()
    with pytest.raises(ValueError, match=r"rgb has shape \(480, 640\)"):
        det.detect(rgb[..., 0], depth, camera)
    with pytest.raises(ValueError, match=r"depth has shape \(240, 320\)"):
        det.detect(rgb, depth[::2, ::2], camera)
    with pytest.raises(ValueError, match="depth is empty"):
        det.detect(rgb, np.zeros((0, 0), np.float32), camera)
    bad = depth.copy()
    bad[10, 10] = np.nan
    with pytest.raises(ValueError, match="1 NaN/inf"):
        det.detect(rgb, bad, camera)
    with pytest.raises(ValueError, match="negative"):
        det.detect(rgb, -depth, camera)
    with pytest.raises(ValueError, match="uint8"):
        det.detect(rgb.astype(np.float32), depth, camera)
    with pytest.raises(TypeError, match="camera must be"):
        det.detect(rgb, depth, INTR)
    with pytest.raises(ValueError, match="dark_threshold"):
        GateDetector(dark_threshold=300)
