"""Previews of a clip: a rollout file the viewer (`consjump view`) and the USD exporter show, and a PNG of foot
heights, foot paths and joint angles drawn with OpenCV."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

from consjump.atomic import write_bytes
from consjump.motions.clip import MotionClip
from consjump.motions.validate import contacts, foot_heights
from consjump.scenes import aliengo

if TYPE_CHECKING:
    from consjump.rollout import ModelDescription

COLOURS = ((40, 40, 220), (40, 160, 40), (220, 120, 30), (160, 40, 160))  # BGR per leg FL, FR, RL, RR
PANEL_W, PANEL_H, MARGIN = 900, 220, 50


def _panel(title: str, x: np.ndarray, ys: list[np.ndarray], colours, shade: np.ndarray | None = None) -> np.ndarray:
    img = np.full((PANEL_H, PANEL_W, 3), 255, np.uint8)
    lo, hi = min(y.min() for y in ys), max(y.max() for y in ys)
    hi = hi if hi > lo else lo + 1e-3
    x0, x1 = x.min(), x.max() if x.max() > x.min() else x.min() + 1e-3

    def px(xv, yv):
        u = MARGIN + (xv - x0) / (x1 - x0) * (PANEL_W - 2 * MARGIN)
        v = PANEL_H - MARGIN + (yv - lo) / (hi - lo) * (2 * MARGIN - PANEL_H)
        return np.stack([u, v], -1).round().astype(np.int32)

    if shade is not None:
        for leg, c in enumerate(shade.T):
            xs = px(x[c], np.full(c.sum(), lo))[:, 0]
            img[PANEL_H - MARGIN + 4 + 5 * leg: PANEL_H - MARGIN + 8 + 5 * leg, xs] = colours[leg]
    cv2.rectangle(img, (MARGIN, MARGIN), (PANEL_W - MARGIN, PANEL_H - MARGIN), (0, 0, 0), 1)
    for y, c in zip(ys, colours):
        cv2.polylines(img, [px(x, y)], False, c, 1, cv2.LINE_AA)
    cv2.putText(img, title, (MARGIN, MARGIN - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    for val, row in ((hi, MARGIN), (lo, PANEL_H - MARGIN)):
        cv2.putText(img, f"{val:.2f}", (2, row + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, f"{x0:.2f}", (MARGIN - 10, PANEL_H - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (0, 0, 0), 1)
    cv2.putText(img, f"{x1:.2f}", (PANEL_W - MARGIN - 20, PANEL_H - 12), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (0, 0, 0), 1)
    return img


def preview_png(clip: MotionClip, path: str | Path) -> Path:
    """Write a PNG: foot heights over time (contact bars below), top view of foot and base paths, joint angles
    per leg (hip, thigh, calf as three panels)."""
    t, feet = clip.times, clip.foot_pos_world
    panels = [
        _panel(f"{clip.name}: foot bottom height [m] vs time [s] (bars: contact FL FR RL RR)", t,
               list(foot_heights(clip).T), COLOURS, contacts(clip)),
    ]
    top = np.full((PANEL_H, PANEL_W, 3), 255, np.uint8)
    cv2.putText(top, "top view: foot paths and base (black), equal axes", (MARGIN, MARGIN - 12),
                cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    panels.append(top)
    xs = np.concatenate([feet[..., 0].ravel(), clip.root_pos[:, 0]])
    ys = np.concatenate([feet[..., 1].ravel(), clip.root_pos[:, 1]])
    span = max(np.ptp(xs), np.ptp(ys), 1e-3)
    for path_xy, c in [(feet[:, i, :2], COLOURS[i]) for i in range(4)] + [(clip.root_pos[:, :2], (0, 0, 0))]:
        u = MARGIN + (path_xy[:, 0] - xs.min()) / span * (PANEL_W - 2 * MARGIN)
        v = PANEL_H / 2 - (path_xy[:, 1] - ys.mean()) / span * (PANEL_W - 2 * MARGIN)
        cv2.polylines(top, [np.stack([u, v], -1).round().astype(np.int32)], False, c, 1, cv2.LINE_AA)
    for k, kind in enumerate(aliengo.JOINT_KINDS):
        panels.append(_panel(f"{kind} angle [rad] vs time [s] (FL FR RL RR)", t,
                             [clip.joint_q[:, 3 * i + k] for i in range(4)], COLOURS))
    img = np.concatenate(panels, 0)
    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise RuntimeError(f"OpenCV could not encode the preview PNG for {path}")
    return write_bytes(path, buf.tobytes())


def generalized_state(clip: MotionClip) -> tuple[np.ndarray, np.ndarray]:
    """Newton's joint_q (T, 19: root position, root quaternion xyzw, 12 joints) and joint_qd (T, 18) of each frame."""
    q = np.concatenate([clip.root_pos, clip.root_quat, clip.joint_q], 1).astype(np.float32)
    qd = np.concatenate([clip.root_lin_vel_world, clip.root_ang_vel_world, clip.joint_qd], 1).astype(np.float32)
    return q, qd


def clip_body_poses(clip: MotionClip) -> tuple[ModelDescription, np.ndarray]:
    """Our model's description and every body's pose (T, 1, B, 7) at each frame of the clip, from Newton's forward
    kinematics of our model, evaluated for all frames at once (one world per frame)."""
    import warp as wp

    import newton
    from consjump.rollout import ModelDescription
    from consjump.scenes.builder import build_scene

    n = clip.num_frames
    model, layout = build_scene(n, with_gate=False, contact_gap=0.01, device="cpu")
    q, qd = generalized_state(clip)
    state = model.state()
    newton.eval_fk(model, wp.array(q.ravel(), dtype=float), wp.array(qd.ravel(), dtype=float), state)
    body_q = state.body_q.numpy().reshape(n, 1, layout.bodies_per_world, 7)
    return ModelDescription.from_model(model, layout.bodies_per_world), body_q


def preview_rollout(clip: MotionClip, path: str | Path) -> Path:
    """The clip as a one-world rollout, one step per frame, its bodies placed by clip_body_poses."""
    from consjump.rollout import PolicyGroup, RolloutRecorder

    description, body_q = clip_body_poses(clip)
    q, qd = generalized_state(clip)
    rec = RolloutRecorder(description, 1, clip.frame_duration,
                          policies=[PolicyGroup(clip.name, [0], source="motion clip")])
    foot_contact = contacts(clip)
    for t in range(clip.num_frames):
        rec.record_step(body_q=body_q[t], joint_q=q[t:t + 1], joint_qd=qd[t:t + 1],
                        foot_pos=clip.foot_pos_world[t:t + 1], foot_contact=foot_contact[t:t + 1])
    return rec.finish().save(path)
