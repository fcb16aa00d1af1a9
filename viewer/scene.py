"""The 3D content of the viewer: every world of every loaded rollout drawn from its shapes, in its own lane.

Each world's poses are world-frame; a world's root frame is offset along y (one lane per world, an empty lane
between policy groups) so policies and worlds sit side by side. `set_step(k)` moves every body, gate bar and
contact marker to step k; it is the only per-frame entry point, shared by the live server and the HTML export.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import viser

from consjump.rollout import Rollout, Shape
from consjump.viewer.geometry import capsule_mesh, cylinder_mesh, rgb255, xyzw_to_wxyz

GATE_COLOR = (40, 40, 48)
CONTACT_COLOR = (230, 40, 40)
BASE_TRAJ_COLOR = (30, 30, 30)
FOOT_TRAJ_COLORS = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40))
CONTACT_MARKER_RADIUS = 0.03


@dataclass
class WorldView:
    """One drawn world: where its data lives (rollout, world index) and its scene handles."""

    label: str
    group: str
    rollout: Rollout
    world: int
    offset: np.ndarray
    root: viser.FrameHandle
    bodies: list
    bars: list
    contacts: list
    trajectories: list


def _add_shape(scene: viser.SceneApi, name: str, shape: Shape):
    """One Newton shape as a viser node under its body frame (local pose from the shape's xform)."""
    pos, wxyz = np.asarray(shape.xform[:3]), xyzw_to_wxyz(np.asarray(shape.xform[3:]))
    color, size = rgb255(shape.color), shape.size
    common = dict(position=pos, wxyz=wxyz)
    if shape.type == "BOX":
        return scene.add_box(name, color=color, dimensions=tuple(2.0 * np.asarray(size)), **common)
    if shape.type == "SPHERE":
        return scene.add_icosphere(name, radius=size[0], color=color, subdivisions=2, **common)
    if shape.type in ("CAPSULE", "CYLINDER"):
        make = capsule_mesh if shape.type == "CAPSULE" else cylinder_mesh
        verts, faces = make(size[0], size[1])
        return scene.add_mesh_simple(name, verts, faces, color=color, **common)
    raise ValueError(f"shape {shape.name!r}: type {shape.type} cannot be drawn (BOX, SPHERE, CAPSULE, CYLINDER)")


class RolloutScene:
    """Builds the scene for a list of rollouts and moves it to a given step."""

    def __init__(self, server: viser.ViserServer, rollouts: list[Rollout], labels: list[str], spacing: float = 3.0):
        if not rollouts:
            raise ValueError("no rollouts to show")
        dts = {round(r.control_dt, 9) for r in rollouts}
        if len(dts) > 1:
            rates = ", ".join(f"{r.path or label}: dt {r.control_dt:g} s" for r, label in zip(rollouts, labels))
            raise ValueError(f"rollouts have different control rates ({rates}); show them separately")
        self.server = server
        self.control_dt = rollouts[0].control_dt
        self.num_steps = max(r.num_steps for r in rollouts)
        self.spacing = spacing
        self.worlds: list[WorldView] = []
        self._last_gate: dict[int, np.ndarray] = {}
        lane = 0
        scene = server.scene
        for ri, (rollout, file_label) in enumerate(zip(rollouts, labels)):
            for gi, group in enumerate(rollout.policies):
                group_name = f"{file_label}:{group.name}" if len(rollouts) > 1 else group.name
                scene.add_label(f"/labels/r{ri}g{gi}", group_name, position=(0.0, lane * spacing, 0.75))
                for w in group.worlds:
                    self.worlds.append(self._add_world(rollout, ri, w, group_name, lane))
                    lane += 1
                lane += 1
        self.num_lanes = lane
        self._add_static(rollouts[0])
        self.step = -1
        self.set_step(0)

    def _add_world(self, rollout: Rollout, ri: int, w: int, group: str, lane: int) -> WorldView:
        scene = self.server.scene
        prefix = f"/worlds/r{ri}w{w}"
        offset = np.array([0.0, lane * self.spacing, 0.0])
        root = scene.add_frame(prefix, show_axes=False, position=offset)
        bodies = [scene.add_frame(f"{prefix}/body{b}", show_axes=False)
                  for b in range(len(rollout.model.body_names))]
        for si, shape in enumerate(rollout.model.shapes):
            _add_shape(scene, f"{prefix}/body{shape.body}/shape{si}", shape)
        bars = [scene.add_box(f"{prefix}/gate/bar{i}", color=GATE_COLOR, dimensions=(0.01, 0.01, 0.01),
                              visible=False) for i in range(4)]
        contacts = [scene.add_icosphere(f"{prefix}/contact{i}", radius=CONTACT_MARKER_RADIUS, color=CONTACT_COLOR,
                                        subdivisions=1, visible=False) for i in range(4)]
        trajectories = [self._polyline(f"{prefix}/traj/base", rollout["joint_q"][:, w, :3], BASE_TRAJ_COLOR)]
        trajectories += [self._polyline(f"{prefix}/traj/foot{i}", rollout["foot_pos"][:, w, i], FOOT_TRAJ_COLORS[i])
                         for i in range(4)]
        return WorldView(f"{group} / world {w}", group, rollout, w, offset, root, bodies, bars, contacts,
                         trajectories)

    def _polyline(self, name: str, points: np.ndarray, color):
        pts = np.asarray(points, np.float32)
        pts = pts[np.isfinite(pts).all(axis=1)]
        if len(pts) < 2:
            pts = np.zeros((2, 3), np.float32)
        segments = np.stack([pts[:-1], pts[1:]], axis=1)
        return self.server.scene.add_line_segments(name, segments, colors=color, thickness=2.0,
                                                   thickness_units="screen")

    def _add_static(self, rollout: Rollout) -> None:
        """Ground grid sized to the lanes (an infinite plane is drawn as a large finite grid)."""
        if any(s.type == "PLANE" for s in rollout.model.static_shapes) or not rollout.model.static_shapes:
            reach = max(8.0, float(np.nanmax(np.abs(np.concatenate(
                [wv.rollout["joint_q"][:, wv.world, :2].ravel() for wv in self.worlds])))) + 2.0)
            width = 2.0 * reach
            height = self.num_lanes * self.spacing + 2.0 * reach
            self.server.scene.add_grid("/ground", width=width, height=height, plane="xy", cell_size=0.5,
                                       section_size=2.0, plane_color=(235, 235, 230), plane_opacity=1.0,
                                       position=(0.0, 0.5 * (self.num_lanes - 1) * self.spacing, 0.0))

    def base_position(self, index: int, step: int | None = None) -> np.ndarray:
        """Scene position of a world's base (world pose plus its lane offset) at a step (default: current)."""
        wv = self.worlds[index]
        k = min(self.step if step is None else step, wv.rollout.num_steps - 1)
        return wv.rollout["joint_q"][k, wv.world, :3].astype(float) + wv.offset

    def set_step(self, step: int) -> None:
        step = int(np.clip(step, 0, self.num_steps - 1))
        with self.server.atomic():
            for i, wv in enumerate(self.worlds):
                r, w = wv.rollout, wv.world
                k = min(step, r.num_steps - 1)
                q = r["body_q"][k, w]
                wxyz = xyzw_to_wxyz(q[:, 3:])
                for b, handle in enumerate(wv.bodies):
                    handle.position = q[b, :3]
                    handle.wxyz = wxyz[b]
                contact = r["foot_contact"][k, w]
                for f, marker in enumerate(wv.contacts):
                    marker.visible = bool(contact[f])
                    if contact[f]:
                        marker.position = r["foot_pos"][k, w, f]
                self._update_gate(i, wv, r["gate_bars"][k, w])
        self.step = step

    def _update_gate(self, i: int, wv: WorldView, bars: np.ndarray) -> None:
        """Gates change only at resets: resend bar boxes only when the numbers change."""
        if i in self._last_gate and np.array_equal(self._last_gate[i], bars, equal_nan=True):
            return
        self._last_gate[i] = bars.copy()
        present = bool(np.isfinite(bars).all())
        for b, handle in enumerate(wv.bars):
            handle.visible = present
            if present:
                handle.position = bars[b, :3]
                handle.dimensions = tuple(2.0 * bars[b, 3:].astype(float))

    def set_visible_worlds(self, indices: set[int]) -> None:
        with self.server.atomic():
            for i, wv in enumerate(self.worlds):
                wv.root.visible = i in indices

    def set_trajectories_visible(self, visible: bool) -> None:
        with self.server.atomic():
            for wv in self.worlds:
                for t in wv.trajectories:
                    t.visible = visible
