"""USD export re-read with pxr: stage metadata, every link's transform at sampled times equal to the rollout's
body poses, shapes as UsdGeom prims, static gate and ground, the --scene export, and errors."""

from __future__ import annotations

import argparse

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from consjump import viewer_cli
from consjump.rollout import Rollout, RolloutError
from consjump.usd_export import export_usd
from test_rollout_format import shared_recording


def _quat_xyzw(gf_quat) -> np.ndarray:
    return np.array([*gf_quat.GetImaginary(), gf_quat.GetReal()])


@pytest.fixture(scope="module", params=[".usda", ".usdc"])
def stage(request, tmp_path_factory):
    rollout, _, _ = shared_recording()
    out = export_usd(rollout, tmp_path_factory.mktemp("usd") / f"run{request.param}")
    return Usd.Stage.Open(str(out)), rollout


def test_stage_metadata(stage):
    st, rollout = stage
    assert UsdGeom.GetStageUpAxis(st) == UsdGeom.Tokens.z
    assert UsdGeom.GetStageMetersPerUnit(st) == 1.0
    assert st.GetTimeCodesPerSecond() == pytest.approx(1.0 / rollout.control_dt)
    assert (st.GetStartTimeCode(), st.GetEndTimeCode()) == (0, rollout.num_steps - 1)
    assert st.GetDefaultPrim().GetPath() == "/World"


def test_every_link_transform_matches_the_rollout(stage):
    st, rollout = stage
    times = sorted({0, 1, rollout.num_steps // 2, rollout.num_steps - 1})
    checked = 0
    for group in rollout.policies:
        for w in group.worlds:
            for b, name in enumerate(rollout.model.body_names):
                prim = st.GetPrimAtPath(f"/World/{group.name}_w{w}/{name}")
                assert prim.IsValid(), name
                translate, orient = UsdGeom.Xformable(prim).GetOrderedXformOps()
                assert translate.GetNumTimeSamples() == rollout.num_steps
                for k in times:
                    pose = rollout["body_q"][k, w, b]
                    np.testing.assert_allclose(translate.Get(k), pose[:3], atol=1e-5)
                    q = _quat_xyzw(orient.Get(k))
                    assert min(np.abs(q - pose[3:]).max(), np.abs(q + pose[3:]).max()) < 1e-5
                checked += 1
    assert checked == rollout.num_worlds * 17


def test_shapes_gate_and_ground(stage):
    st, rollout = stage
    kinds = {p.GetTypeName() for p in st.Traverse()}
    assert {"Cube", "Capsule", "Sphere", "Cylinder", "Plane", "Xform"} <= kinds
    trunk_box = next(p for p in st.GetPrimAtPath("/World/zero_w0/trunk").GetChildren() if p.GetTypeName() == "Cube")
    scale = UsdGeom.Xformable(trunk_box).GetOrderedXformOps()[-1].Get()
    np.testing.assert_allclose(scale, rollout.model.shapes[0].size, atol=1e-6)
    top = st.GetPrimAtPath("/World/zero_w0/Gate/top")
    translate = UsdGeom.Xformable(top).GetOrderedXformOps()[0]
    assert translate.GetNumTimeSamples() == 0  # the gate never moved: static
    np.testing.assert_allclose(translate.Get(), rollout["gate_bars"][0, 0, 0, :3], atol=1e-6)
    assert st.GetPrimAtPath("/World/Ground").GetTypeName() == "Plane"


def test_a_moved_gate_is_held_until_the_step_before_the_move(tmp_path):
    rollout, _, _ = shared_recording()
    k = rollout.num_steps // 2
    bars = rollout["gate_bars"].copy()
    bars[k:, :, :, 1] += 0.5  # every gate moves 0.5 m sideways at step k, as at a reset
    moved = Rollout(rollout.meta, {**rollout.arrays, "gate_bars": bars})
    st = Usd.Stage.Open(str(export_usd(moved, tmp_path / "moved.usda")))
    group = moved.policies[0]
    w = group.worlds[0]
    top = st.GetPrimAtPath(f"/World/{group.name}_w{w}/Gate/top")
    translate = UsdGeom.Xformable(top).GetOrderedXformOps()[0]
    assert sorted(translate.GetTimeSamples()) == [0, k - 1, k]
    for t in (0, 0.5 * (k - 1), k - 1):  # the old gate, also between its two samples
        np.testing.assert_allclose(translate.Get(t), bars[0, w, 0, :3], atol=1e-6)
    for t in (k, moved.num_steps - 1):
        np.testing.assert_allclose(translate.Get(t), bars[k, w, 0, :3], atol=1e-6)


def _cli(argv):
    parser = argparse.ArgumentParser()
    viewer_cli.add_parsers(parser.add_subparsers(dest="command"))
    args = parser.parse_args(argv)
    return args.func(args)


def test_scene_export_from_the_config(tmp_path):
    out = tmp_path / "scene.usda"
    config = tmp_path / "cfg.json"
    config.write_text('{"gate": {"enabled": true, "x": [2.0, 2.0]}}')
    assert _cli(["export-usd", "--scene", str(config), str(out), "--num-worlds", "2"]) == 0
    st = Usd.Stage.Open(str(out))
    assert st.GetEndTimeCode() == 0 and UsdGeom.GetStageUpAxis(st) == UsdGeom.Tokens.z
    assert st.GetPrimAtPath("/World/scene_w1/RR_foot").IsValid()
    left = st.GetPrimAtPath("/World/scene_w1/Gate/left")
    assert UsdGeom.Xformable(left).GetOrderedXformOps()[0].Get()[0] == pytest.approx(2.0)


def test_export_errors(tmp_path):
    _, path, _ = shared_recording()
    with pytest.raises(ValueError, match="must end in"):
        _cli(["export-usd", str(path), str(tmp_path / "out.obj")])
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    with pytest.raises(RolloutError, match="bad.npz"):
        _cli(["export-usd", str(bad), str(tmp_path / "out.usda")])
    with pytest.raises(ValueError, match="takes ROLLOUT"):
        _cli(["export-usd", str(path)])
    with pytest.raises(ValueError, match="must end in"):
        _cli(["export-usd", "--scene", str(tmp_path / "scene.txt")])
    (tmp_path / "cfg.json").write_text('{"nosuch": {}}')
    with pytest.raises(ValueError, match="unknown config section 'nosuch'"):
        _cli(["export-usd", "--scene", str(tmp_path / "cfg.json"), str(tmp_path / "s.usda")])
    assert not list(tmp_path.glob("*.usd*")) and not list(tmp_path.glob(".*"))
