"""The viewer's server-side scene state, without a browser: poses follow the timeline, world selector,
trajectory toggle, step buttons, side-by-side files, HTML export, and errors for bad input."""

from __future__ import annotations

import numpy as np
import pytest

from consjump.rollout import Rollout, RolloutError
from consjump.viewer.app import Viewer, export_html
from consjump.viewer.geometry import capsule_mesh, cylinder_mesh, xyzw_to_wxyz
from consjump.viewer.gui import SHOW_ALL
from test_rollout_format import shared_recording


@pytest.fixture(scope="module")
def viewer():
    rollout, path, _ = shared_recording()
    v = Viewer([path, path])  # the same file twice: side by side
    yield v, rollout
    v.close()


def _assert_scene_at(v, rollout, step):
    for wv in v.scene.worlds:
        q = rollout["body_q"][step, wv.world]
        for b, handle in enumerate(wv.bodies):
            np.testing.assert_allclose(handle.position, q[b, :3], atol=1e-6)
            np.testing.assert_allclose(handle.wxyz, xyzw_to_wxyz(q[b, 3:]), atol=1e-6)
        contact = rollout["foot_contact"][step, wv.world]
        assert [m.visible for m in wv.contacts] == [bool(c) for c in contact]


def test_slider_moves_every_body_to_the_rollout_pose(viewer):
    v, rollout = viewer
    _assert_scene_at(v, rollout, 0)
    for step in (17, rollout.num_steps - 1, 3):
        v.gui.slider.value = step
        _assert_scene_at(v, rollout, step)
    assert "step 3" in v.gui.time_text.content


def test_step_buttons_and_clamping(viewer):
    v, rollout = viewer
    v.gui.slider.value = 5
    v.gui._nudge(+1)
    assert v.scene.step == 6 and not v.gui.playing.value
    v.gui._nudge(-10)
    assert v.scene.step == 0
    v.scene.set_step(10_000)
    assert v.scene.step == rollout.num_steps - 1


def test_side_by_side_lanes_and_world_selector(viewer):
    v, _ = viewer
    worlds = v.scene.worlds
    assert len(worlds) == 4 and len({wv.group for wv in worlds}) == 4
    assert len({float(wv.offset[1]) for wv in worlds}) == 4  # every world in its own lane
    v.gui.world.value = worlds[2].label
    assert [wv.root.visible for wv in worlds] == [False, False, True, False]
    assert v.gui.selected == 2
    v.gui.world.value = SHOW_ALL
    assert all(wv.root.visible for wv in worlds)


def test_trajectories_toggle_and_plots_follow_the_step(viewer):
    v, rollout = viewer
    v.gui.trajectories.value = False
    assert not any(t.visible for wv in v.scene.worlds for t in wv.trajectories)
    v.gui.trajectories.value = True
    assert all(t.visible for wv in v.scene.worlds for t in wv.trajectories)
    v.gui.slider.value = 20
    t, cmd, actual = v.gui.plots.handles["v_x"].data
    k = int(np.argmin(np.abs(t - rollout["time"][20])))
    assert actual[k] == pytest.approx(rollout["base_lin_vel"][20, 0, 0])
    assert set(v.gui.plots.handles) == {"v_x", "w_z", "thigh", "calf", "gait"}


def test_gate_bars_are_drawn_at_the_recorded_boxes(viewer):
    v, rollout = viewer
    bars = rollout["gate_bars"][v.scene.step, v.scene.worlds[0].world]
    for b, handle in enumerate(v.scene.worlds[0].bars):
        assert handle.visible
        np.testing.assert_allclose(handle.position, bars[b, :3], atol=1e-6)
        np.testing.assert_allclose(handle.dimensions, 2 * bars[b, 3:], atol=1e-6)


def test_html_export_is_self_contained(tmp_path):
    _, path, _ = shared_recording()
    out = export_html([path], tmp_path / "replay.html", stride=5)
    html = out.read_text()
    assert "window.__VISER_EMBED_DATA__=" in html and "<script" in html
    assert "http://" not in html.split("__VISER_EMBED_DATA__")[1][:200]
    assert [p.name for p in tmp_path.iterdir()] == ["replay.html"]


def test_bad_inputs_give_clear_errors(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(RolloutError, match="bad.npz"):
        Viewer([bad])
    with pytest.raises(FileNotFoundError, match="absent.npz"):
        export_html([tmp_path / "absent.npz"], tmp_path / "x.html")
    rollout, path, _ = shared_recording()
    slow = Rollout(dict(rollout.meta, control_dt=2 * rollout.control_dt), rollout.arrays)
    slow.save(tmp_path / "slow.npz")
    with pytest.raises(ValueError, match=r"different control rates \(.*run.rollout.npz: dt 0.02 s, .*slow.npz: dt "
                                         r"0.04 s\)"):
        Viewer([path, tmp_path / "slow.npz"])


def test_capsule_and_cylinder_meshes_are_closed_and_outward():
    r, hh, n = 0.1, 0.2, 24  # n: the meshes' default segments
    for kind, (verts, faces), top in (("capsule", capsule_mesh(r, hh), hh + r), ("cylinder", cylinder_mesh(r, hh), hh)):
        edges = [(int(f[i]), int(f[(i + 1) % 3])) for f in faces for i in range(3)]
        assert len(set(edges)) == len(edges)  # no directed edge twice ...
        assert set(edges) == {(b, a) for a, b in edges}  # ... and each one's reverse present: closed, consistent
        a, b, c = (verts[faces[:, i]].astype(float) for i in range(3))
        volume = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0
        assert volume > 0
        prism = 0.5 * n * r * r * np.sin(2 * np.pi / n) * 2 * hh  # the n-gon prism between z = -hh and hh
        if kind == "cylinder":
            assert volume == pytest.approx(prism, rel=1e-5)
        else:  # the prism plus two faceted hemispheres, each inside the true one
            assert prism < volume < prism + 4.0 / 3.0 * np.pi * r**3
        assert verts[:, 2].max() == pytest.approx(top, abs=1e-6)
