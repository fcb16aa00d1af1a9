"""Importers for the two public text formats of retargeted quadruped motion.

Both are the JSON-like files of motion_imitation / AMP_for_hardware: {LoopMode, FrameDuration, MotionWeight,
Frames: [[...], ...]}.
- AMP_for_hardware, 61 columns: root pos 3, root quat xyzw 4, joint pos 12 (FL, FR, RL, RR x hip, thigh, calf),
  foot pos in the base frame 12, base lin vel 3, base ang vel 3 (both base frame), joint vel 12, foot vel 12.
  Checked against ../shared/data/motions: the joint columns are already in our order with our signs (our FK
  reproduces the file's foot columns to < 1e-4 m), and its velocities are forward differences
  (x[i+1] - x[i]) / dt in the base frame of frame i. We keep only pose columns and re-derive the rest.
- motion_imitation, 19 columns: root pos 3, root quat xyzw 4, joint pos 12 in the simulator's leg order, which
  for Unitree robots in PyBullet is FR, FL, RR, RL (the default here); pass another `leg_order` if needed.

Some published files flip the quaternion sign between frames (q -> -q, the same rotation; e.g. right_turn1 at
frame 82), which breaks differentiation and slerp. Importers repair that by default (the frames are recorded in
clip.meta["quat_sign_fixes"]); strict=True raises instead, as our own clip format always does.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np

from consjump.motions.clip import TAGS, MotionClip, MotionFormatError, first_bad_row, load_clip
from consjump.scenes import aliengo

AMP_HW_COLUMNS = 61
MOTION_IMITATION_COLUMNS = 19
MOTION_IMITATION_LEG_ORDER = ("FR", "FL", "RR", "RL")
AMP_HW_BLOCKS = {
    "root_pos": slice(0, 3), "root_quat": slice(3, 7), "joint_q": slice(7, 19), "foot_pos_base": slice(19, 31),
    "base_lin_vel": slice(31, 34), "base_ang_vel": slice(34, 37), "joint_qd": slice(37, 49),
    "foot_vel_base": slice(49, 61),
}


def tags_from_name(name: str) -> tuple[str, ...]:
    """Guess tags from a clip name ("left_turn1" -> turn); gait names are the usual ones."""
    low = name.lower()
    return tuple(t for t in TAGS if t in low) or ("other",)


def read_text_frames(path: str | os.PathLike) -> tuple[dict, np.ndarray]:
    """Parse a JSON-like motion file into (header, frames (T, C)); checks row lengths and finiteness."""
    src = str(path)
    text = Path(path).read_text()
    try:
        doc = json.loads(text)
    except json.JSONDecodeError:
        try:
            doc = json.loads(re.sub(r",\s*([\]}])", r"\1", text))
        except json.JSONDecodeError as e:
            raise MotionFormatError(src, f"not a JSON motion file ({e})") from e
    if not isinstance(doc, dict) or "Frames" not in doc:
        raise MotionFormatError(src, "no 'Frames' list")
    rows = doc["Frames"]
    if not rows:
        raise MotionFormatError(src, "empty clip (no frames)")
    widths = np.array([len(r) if isinstance(r, list) else -1 for r in rows])
    if (widths != widths[0]).any():
        i = int(np.flatnonzero(widths != widths[0])[0])
        raise MotionFormatError(src, f"has {widths[i]} columns where frame 0 has {widths[0]}", i)
    try:
        frames = np.array(rows, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise MotionFormatError(src, f"non-numeric value in frames ({e})") from e
    bad = ~np.isfinite(frames)
    if bad.any():
        raise MotionFormatError(src, "NaN or infinite value", first_bad_row(bad))
    header = {k: v for k, v in doc.items() if k != "Frames"}
    if "FrameDuration" not in header:
        raise MotionFormatError(src, "no FrameDuration")
    return header, frames


def continuous_quats(q: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """Flip quaternion signs so consecutive frames lie in one hemisphere; returns (q, frames where a flip began)."""
    dots = np.sum(q[1:] * q[:-1], -1)
    sign = np.cumprod(np.concatenate([[1.0], np.where(dots < 0, -1.0, 1.0)]))
    return q * sign[:, None], (np.flatnonzero(dots < 0) + 1).tolist()


def _clip(path, header, frames, joint_q, strict: bool) -> MotionClip:
    name = Path(path).stem
    quat, fixes = (frames[:, 3:7], []) if strict else continuous_quats(frames[:, 3:7])
    return MotionClip(
        name=name, frame_duration=float(header["FrameDuration"]), root_pos=frames[:, 0:3],
        root_quat=quat, joint_q=joint_q, weight=float(header.get("MotionWeight", 1.0)),
        tags=tags_from_name(name), source=str(path),
        meta={"loop_mode": header.get("LoopMode", ""), "quat_sign_fixes": fixes},
    )


def _amp_for_hardware(path, header: dict, frames: np.ndarray, strict: bool) -> MotionClip:
    if frames.shape[1] != AMP_HW_COLUMNS:
        raise MotionFormatError(str(path), f"has {frames.shape[1]} columns, expected {AMP_HW_COLUMNS}", 0)
    return _clip(path, header, frames, frames[:, AMP_HW_BLOCKS["joint_q"]], strict)


def _motion_imitation(path, header: dict, frames: np.ndarray, leg_order, strict: bool) -> MotionClip:
    if frames.shape[1] != MOTION_IMITATION_COLUMNS:
        raise MotionFormatError(str(path), f"has {frames.shape[1]} columns, expected {MOTION_IMITATION_COLUMNS}", 0)
    leg_order = tuple(leg_order)
    if sorted(leg_order) != sorted(aliengo.LEG_NAMES):
        raise MotionFormatError(str(path), f"leg order {leg_order} is not a permutation of {aliengo.LEG_NAMES}")
    cols = np.array([[7 + 3 * leg_order.index(leg) + k for k in range(3)] for leg in aliengo.LEG_NAMES]).ravel()
    return _clip(path, header, frames, frames[:, cols], strict)


def import_amp_for_hardware(path: str | os.PathLike, with_columns: bool = False, strict: bool = False):
    """Read a 61-column file; with_columns also returns the file's own blocks (dict of arrays) for checks."""
    header, frames = read_text_frames(path)
    clip = _amp_for_hardware(path, header, frames, strict)
    if with_columns:
        return clip, {k: frames[:, s] for k, s in AMP_HW_BLOCKS.items()}
    return clip


def import_motion_imitation(path: str | os.PathLike, leg_order=MOTION_IMITATION_LEG_ORDER,
                            strict: bool = False) -> MotionClip:
    """Read a 19-column file whose joint columns come in `leg_order` (leg names FL, FR, RL, RR)."""
    header, frames = read_text_frames(path)
    return _motion_imitation(path, header, frames, leg_order, strict)


def import_file(path: str | os.PathLike, fmt: str = "auto", leg_order=MOTION_IMITATION_LEG_ORDER,
                strict: bool = False) -> MotionClip:
    """One clip from .npz (ours) or a text file; fmt 'auto' picks the text format by column count. The text is
    parsed once: detecting the format and importing share the frames."""
    path = Path(path)
    if path.suffix == ".npz":
        return load_clip(path)
    if fmt not in ("auto", "amp61", "mi19"):
        raise ValueError(f"unknown motion format {fmt!r} (auto, amp61, mi19)")
    header, frames = read_text_frames(path)
    if fmt == "auto":
        fmt = {AMP_HW_COLUMNS: "amp61", MOTION_IMITATION_COLUMNS: "mi19"}.get(frames.shape[1], "")
        if not fmt:
            raise MotionFormatError(
                str(path), f"has {frames.shape[1]} columns; known formats have {AMP_HW_COLUMNS} or "
                f"{MOTION_IMITATION_COLUMNS}", 0)
    if fmt == "amp61":
        return _amp_for_hardware(path, header, frames, strict)
    return _motion_imitation(path, header, frames, leg_order, strict)
