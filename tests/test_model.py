"""The Aliengo model file against our constants and Unitree's URDF figures."""

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from consjump.kinematics import foot_positions_base
from consjump.scenes import aliengo
from consjump.scenes.builder import build_scene

SHARED = Path(os.environ.get("CONSJUMP_SHARED_DATA", Path(__file__).resolve().parents[2] / "shared" / "data"))
URDF = SHARED / "robots" / "aliengo.urdf"


@pytest.fixture(scope="module")
def one_world():
    return build_scene(1, with_gate=True, contact_gap=0.01, device="cpu")


def test_joint_count_order_and_limits(one_world):
    model, _ = one_world
    names = [lbl.rsplit("/", 1)[-1] for lbl in model.joint_label]
    revolute = [n for n in names if n.endswith("_joint") and not n.endswith("foot_joint")]
    assert tuple(revolute) == aliengo.JOINT_NAMES
    assert model.joint_dof_count == 18 and model.joint_coord_count == 19
    np.testing.assert_allclose(model.joint_limit_lower.numpy()[6:], aliengo.JOINT_LOWER, atol=1e-6)
    np.testing.assert_allclose(model.joint_limit_upper.numpy()[6:], aliengo.JOINT_UPPER, atol=1e-6)
    assert np.all(aliengo.NOMINAL_Q > aliengo.JOINT_LOWER) and np.all(aliengo.NOMINAL_Q < aliengo.JOINT_UPPER)
    assert aliengo.DEFAULT_KP == 40.0 and aliengo.DEFAULT_KD == 1.0
    np.testing.assert_array_equal(aliengo.TORQUE_LIMITS[:3], [35.278, 35.278, 44.4])


def test_mass_matches_urdf(one_world):
    model, layout = one_world
    mass = model.body_mass.numpy()[: layout.bodies_per_world].sum()
    assert abs(mass - aliengo.TOTAL_MASS) / aliengo.TOTAL_MASS < 0.02
    if not URDF.is_file():
        pytest.skip(f"reference URDF not found at {URDF}")
    urdf_mass = sum(float(m.get("value")) for m in ET.parse(URDF).getroot().iter("mass"))
    assert abs(mass - urdf_mass) / urdf_mass < 0.02


def test_trunk_half_length_is_the_collision_box_of_the_model_file(one_world):
    """frame_cleared puts the trunk's rear end at base - TRUNK_HALF_LENGTH along its heading: the model's box."""
    trunk = next(g for g in ET.parse(aliengo.MODEL_FILE).getroot().iter("geom") if g.get("name") == "trunk")
    assert trunk.get("type") == "box"
    assert float(trunk.get("size").split()[0]) == aliengo.TRUNK_HALF_LENGTH
    model, _ = one_world
    labels = [lbl.rsplit("/", 1)[-1] for lbl in model.shape_label]
    assert model.shape_scale.numpy()[labels.index("trunk")][0] == pytest.approx(aliengo.TRUNK_HALF_LENGTH)


def test_limits_and_offsets_match_urdf():
    if not URDF.is_file():
        pytest.skip(f"reference URDF not found at {URDF}")
    root = ET.parse(URDF).getroot()
    joints = {j.get("name"): j for j in root.iter("joint")}
    for i, name in enumerate(aliengo.JOINT_NAMES):
        lim = joints[name].find("limit")
        assert float(lim.get("lower")) == pytest.approx(aliengo.JOINT_LOWER[i], abs=1e-9)
        assert float(lim.get("upper")) == pytest.approx(aliengo.JOINT_UPPER[i], abs=1e-9)
    for leg, (hx, hy) in zip(aliengo.LEG_NAMES, aliengo.HIP_OFFSETS):
        xyz = [float(v) for v in joints[f"{leg}_hip_joint"].find("origin").get("xyz").split()]
        np.testing.assert_allclose(xyz, [hx, hy, 0.0])


def test_newton_fk_matches_numpy_fk():
    """Foot centres from Newton's FK of random joint angles equal our numpy FK (two independent codes)."""
    import warp as wp

    import newton

    model, layout = build_scene(8, with_gate=False, contact_gap=0.01, device="cpu")
    rng = np.random.default_rng(0)
    q = np.tile(model.joint_q.numpy().reshape(8, 19), 1)
    q[:, 7:] = rng.uniform(aliengo.JOINT_LOWER, aliengo.JOINT_UPPER, (8, 12))
    q[:, :3] = 0.0
    q[:, 3:7] = [0, 0, 0, 1]
    state = model.state()
    newton.eval_fk(model, wp.array(q.ravel(), dtype=float), model.joint_qd, state)
    body_q = state.body_q.numpy().reshape(8, layout.bodies_per_world, 7)
    feet = body_q[:, layout.foot_body_local, :3]
    np.testing.assert_allclose(feet, foot_positions_base(q[:, 7:]), atol=1e-5)
