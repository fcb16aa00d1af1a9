"""Camera model: projection / back-projection round trip, the P1 P2 relation, distortion inverse, robot mount."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from consjump.perception import Camera, CameraIntrinsics, CameraMount
from consjump.perception.camera import quat_wxyz_to_matrix

DIST = (-0.06, 0.04, 0.001, -0.0008, 0.002)


def _posed_camera():
    intr = CameraIntrinsics.d435i(distortion=DIST)
    half = np.deg2rad(20.0) / 2
    return Camera.on_robot(intr, (1.0, -0.5, 0.4), (np.cos(half), 0.0, 0.0, np.sin(half)), CameraMount(pitch=0.1))


def test_back_projection_round_trip():
    cam = _posed_camera()
    rng = np.random.default_rng(0)
    pc = np.column_stack([rng.uniform(-1, 1, 200), rng.uniform(-0.7, 0.7, 200), rng.uniform(0.5, 6.0, 200)])
    pw = cam.camera_to_world(pc)
    uv, d = cam.project(pw)
    np.testing.assert_allclose(d, pc[:, 2], atol=1e-12)
    np.testing.assert_allclose(cam.back_project(uv, d), pw, atol=1e-7)


def test_p1_p2_relation_on_undistorted_pixels():
    cam = _posed_camera()
    pw = cam.camera_to_world(np.array([[0.3, -0.2, 2.5], [-0.4, 0.1, 4.0]]))
    lhs = cam.intrinsics.P1 @ cam.P2 @ np.column_stack([pw, np.ones(2)]).T
    uv, d = cam.project(pw)
    uv_ideal = cam.intrinsics.undistort_pixels(uv)
    np.testing.assert_allclose(lhs.T, d[:, None] * np.column_stack([uv_ideal, np.ones(2)]), atol=1e-6)


def test_distortion_inverse():
    intr = CameraIntrinsics.d435i(distortion=DIST)
    uv = np.stack(np.meshgrid(np.linspace(0, 639, 9), np.linspace(0, 479, 7)), -1).reshape(-1, 2)
    np.testing.assert_allclose(intr.distort_pixels(intr.undistort_pixels(uv)), uv, atol=1e-6)


def test_forward_mount_looks_along_base_x():
    cam = Camera.on_robot(CameraIntrinsics.d435i(), (0.0, 0.0, 0.4), (1.0, 0.0, 0.0, 0.0))
    np.testing.assert_allclose(cam.rotation_wc[:, 2], [1, 0, 0], atol=1e-12)  # optical axis = base forward
    np.testing.assert_allclose(cam.rotation_wc[:, 1], [0, 0, -1], atol=1e-12)  # image down = world down
    uv, d = cam.project(np.array([[3.0, 0.0, 0.4 + 0.06]]))
    np.testing.assert_allclose(uv[0], [cam.intrinsics.cx, cam.intrinsics.cy], atol=1e-9)
    np.testing.assert_allclose(quat_wxyz_to_matrix((2.0, 0, 0, 0)), np.eye(3))
    q = np.random.default_rng(0).normal(size=(5, 4)) * 3.0  # not unit: normalised first (scipy does the same)
    for wxyz in q:
        np.testing.assert_allclose(quat_wxyz_to_matrix(wxyz), Rotation.from_quat(wxyz[[1, 2, 3, 0]]).as_matrix(),
                                   atol=1e-12)


def test_bad_camera_inputs_name_the_field():
    with pytest.raises(ValueError, match="fx"):
        CameraIntrinsics(640, 480, -1.0, 600.0, 320.0, 240.0)
    with pytest.raises(ValueError, match="width"):
        CameraIntrinsics(0, 480, 600.0, 600.0, 320.0, 240.0)
    with pytest.raises(ValueError, match="distortion"):
        CameraIntrinsics(640, 480, 600.0, 600.0, 320.0, 240.0, (0.1, 0.2))
    with pytest.raises(ValueError, match="missing fy"):
        CameraIntrinsics.from_dict({"width": 640, "height": 480, "fx": 600, "cx": 320, "cy": 240})
    with pytest.raises(ValueError, match="rotation_wc"):
        Camera(CameraIntrinsics.d435i(), np.ones((3, 3)))
    with pytest.raises(ValueError, match="one depth per pixel"):
        _posed_camera().back_project(np.zeros((3, 2)), np.ones(2))
    intr = CameraIntrinsics.d435i(distortion=DIST)
    assert CameraIntrinsics.from_dict(intr.to_dict()) == intr
