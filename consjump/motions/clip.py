"""The motion clip: one reference motion in ConsJump's joint order, and its own file format.

A clip stores only what was captured or synthesised (frame duration, root position, root orientation xyzw, 12
joint angles); everything the AMP state needs (base-frame velocities, joint velocities, foot positions from our FK,
base height) is derived on demand and cached, so a file can never disagree with itself.

File format (schema version 1): one `.npz` per clip holding float64 arrays `root_pos` (T, 3), `root_quat` (T, 4,
xyzw, unit, no sign flips between consecutive frames), `joint_q` (T, 12) and `meta`, a JSON string with keys
`schema` ("consjump.motion"), `schema_version` (1), `name`, `frame_duration` (s), `weight`, `tags` (list),
`joint_names` (the column names of joint_q; any permutation of ours is reordered on load) and `source`.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from consjump import kinematics
from consjump.atomic import atomic_write
from consjump.motions import rotations as rot
from consjump.scenes import aliengo

SCHEMA = "consjump.motion"
SCHEMA_VERSION = 1
QUAT_NORM_TOL = 1e-3

TAGS = ("pace", "trot", "canter", "jump", "turn")
# Frame quantities that make up an AMP state, in consjump.amp_state's order; the clip and the library's sampler
# both build states from this one list.
AMP_STATE_KEYS = ("joint_q", "foot_pos_base", "base_lin_vel", "base_ang_vel", "joint_qd", "base_height")


def feet_in_world(root_pos: np.ndarray, root_quat: np.ndarray, foot_pos_base: np.ndarray) -> np.ndarray:
    """(N, 4, 3) world foot centres from root poses (N, 3), (N, 4 xyzw) and base-frame feet (N, 4, 3)."""
    return root_pos[:, None] + rot.quat_rotate(root_quat[:, None], foot_pos_base)


class MotionFormatError(ValueError):
    """Bad motion input; the message names the file and, where it applies, the frame."""

    def __init__(self, source: str, message: str, frame: int | None = None):
        where = f"{source}" if frame is None else f"{source}, frame {frame}"
        super().__init__(f"{where}: {message}")
        self.source, self.frame = source, frame


def first_bad_row(mask: np.ndarray) -> int:
    """The first frame (index along axis 0) where a per-frame mask of any shape has a True entry."""
    return int(np.flatnonzero(mask.reshape(mask.shape[0], -1).any(-1))[0])


@dataclass
class MotionClip:
    """A reference clip. Construction checks the data and normalises quaternions (within QUAT_NORM_TOL of 1)."""

    name: str
    frame_duration: float
    root_pos: np.ndarray
    root_quat: np.ndarray
    joint_q: np.ndarray
    weight: float = 1.0
    tags: tuple[str, ...] = ()
    source: str = "<memory>"
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        src = self.source
        self.root_pos = np.array(self.root_pos, dtype=np.float64)
        self.root_quat = np.array(self.root_quat, dtype=np.float64)
        self.joint_q = np.array(self.joint_q, dtype=np.float64)
        self.tags = tuple(self.tags)
        if self.root_pos.ndim != 2:
            raise MotionFormatError(src, f"root_pos has shape {self.root_pos.shape}, expected (frames, 3)")
        n = self.root_pos.shape[0]
        if n == 0:
            raise MotionFormatError(src, "empty clip (no frames)")
        if n < 2:
            raise MotionFormatError(src, "a clip needs at least 2 frames to define velocities")
        for key, width in (("root_pos", 3), ("root_quat", 4), ("joint_q", aliengo.NUM_JOINTS)):
            arr = getattr(self, key)
            if arr.shape != (n, width):
                raise MotionFormatError(src, f"{key} has shape {arr.shape}, expected ({n}, {width})")
            bad = ~np.isfinite(arr)
            if bad.any():
                raise MotionFormatError(src, f"{key} has NaN or infinite values", first_bad_row(bad))
        if not (np.isfinite(self.frame_duration) and self.frame_duration > 0):
            raise MotionFormatError(src, f"frame duration must be positive, got {self.frame_duration}")
        if not (np.isfinite(self.weight) and self.weight > 0):
            raise MotionFormatError(src, f"weight must be positive, got {self.weight}")
        norm = np.linalg.norm(self.root_quat, axis=-1)
        off = np.abs(norm - 1.0) > QUAT_NORM_TOL
        if off.any():
            i = int(np.flatnonzero(off)[0])
            raise MotionFormatError(src, f"root quaternion is not unit (norm {norm[i]:.5f})", i)
        self.root_quat = self.root_quat / norm[:, None]
        flips = np.sum(self.root_quat[1:] * self.root_quat[:-1], -1) < 0
        if flips.any():
            i = int(np.flatnonzero(flips)[0]) + 1
            raise MotionFormatError(src, "root quaternion flips sign against the previous frame (q and -q)", i)

    @property
    def num_frames(self) -> int:
        return self.root_pos.shape[0]

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame."""
        return (self.num_frames - 1) * self.frame_duration

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.num_frames) * self.frame_duration

    @cached_property
    def root_lin_vel_world(self) -> np.ndarray:
        """Central differences (one-sided at the ends): second-order accurate, no half-frame lag."""
        return np.gradient(self.root_pos, self.frame_duration, axis=0)

    @cached_property
    def root_ang_vel_world(self) -> np.ndarray:
        """World-frame angular velocity from log(q[i+1] q[i-1]^-1) / (2 dt), one-sided at the ends."""
        q, dt = self.root_quat, self.frame_duration
        ahead = np.concatenate([q[1:], q[-1:]])
        behind = np.concatenate([q[:1], q[:-1]])
        span = np.full(self.num_frames, 2.0 * dt)
        span[[0, -1]] = dt
        return rot.quat_log(rot.quat_mul(ahead, rot.quat_conj(behind))) / span[:, None]

    @cached_property
    def base_lin_vel(self) -> np.ndarray:
        return rot.quat_rotate_inv(self.root_quat, self.root_lin_vel_world)

    @cached_property
    def base_ang_vel(self) -> np.ndarray:
        return rot.quat_rotate_inv(self.root_quat, self.root_ang_vel_world)

    @cached_property
    def joint_qd(self) -> np.ndarray:
        return np.gradient(self.joint_q, self.frame_duration, axis=0)

    @cached_property
    def foot_pos_base(self) -> np.ndarray:
        """(T, 4, 3) foot centres in the base frame, from our Aliengo FK."""
        return kinematics.foot_positions_base(self.joint_q)

    @cached_property
    def foot_pos_world(self) -> np.ndarray:
        return feet_in_world(self.root_pos, self.root_quat, self.foot_pos_base)

    @property
    def base_height(self) -> np.ndarray:
        """Base height above the (flat, z = 0) ground."""
        return self.root_pos[:, 2]

    def amp_states(self) -> np.ndarray:
        """(T, 43) AMP states at the frames, in consjump.amp_state's layout."""
        return np.concatenate([getattr(self, k).reshape(self.num_frames, -1) for k in AMP_STATE_KEYS], -1)

    def save(self, path: str | os.PathLike) -> Path:
        """Write the clip as schema-v1 .npz atomically (temp file in the same folder, then os.replace)."""
        path = Path(path)
        meta = {
            "schema": SCHEMA, "schema_version": SCHEMA_VERSION, "name": self.name,
            "frame_duration": float(self.frame_duration), "weight": float(self.weight), "tags": list(self.tags),
            "joint_names": list(aliengo.JOINT_NAMES), "source": self.source, "extra": self.meta,
        }
        atomic_write(path, lambda f: np.savez(f, meta=np.array(json.dumps(meta)), root_pos=self.root_pos,
                                              root_quat=self.root_quat, joint_q=self.joint_q))
        return path


def reorder_joints(joint_q: np.ndarray, names: list[str], source: str) -> np.ndarray:
    """Map columns named `names` onto ConsJump's joint order; unknown or missing names are an error."""
    unknown = [n for n in names if n not in aliengo.JOINT_NAMES]
    if unknown:
        raise MotionFormatError(source, f"unknown joint names {unknown}; expected names from {aliengo.JOINT_NAMES}")
    missing = [n for n in aliengo.JOINT_NAMES if n not in names]
    if missing or len(names) != aliengo.NUM_JOINTS:
        raise MotionFormatError(source, f"joint names must be a permutation of ours; missing {missing}")
    return joint_q[:, [names.index(n) for n in aliengo.JOINT_NAMES]]


def load_clip(path: str | os.PathLike) -> MotionClip:
    """Read a schema-v1 .npz clip."""
    path = Path(path)
    src = str(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError) as e:
        raise MotionFormatError(src, f"not a readable .npz clip ({e})") from e
    missing = {"meta", "root_pos", "root_quat", "joint_q"} - data.keys()
    if missing:
        raise MotionFormatError(src, f"missing arrays {sorted(missing)}")
    try:
        meta = json.loads(str(data["meta"]))
    except json.JSONDecodeError as e:
        raise MotionFormatError(src, f"meta is not JSON ({e})") from e
    if not isinstance(meta, dict):
        raise MotionFormatError(src, f"meta must be a JSON object, got {type(meta).__name__}")
    if meta.get("schema") != SCHEMA or meta.get("schema_version") != SCHEMA_VERSION:
        raise MotionFormatError(src, f"unsupported schema {meta.get('schema')} v{meta.get('schema_version')}")
    lacking = [k for k in ("name", "frame_duration", "weight", "tags", "joint_names") if k not in meta]
    if lacking:
        raise MotionFormatError(src, f"meta lacks {lacking}")
    joint_q = np.asarray(data["joint_q"], dtype=np.float64)
    if joint_q.ndim != 2 or joint_q.shape[-1] != len(meta["joint_names"]):
        raise MotionFormatError(src, f"joint_q has shape {joint_q.shape} for {len(meta['joint_names'])} joint names")
    return MotionClip(
        name=meta["name"], frame_duration=float(meta["frame_duration"]), root_pos=data["root_pos"],
        root_quat=data["root_quat"], joint_q=reorder_joints(joint_q, list(meta["joint_names"]), src),
        weight=float(meta["weight"]), tags=tuple(meta["tags"]), source=src,
        meta={**meta.get("extra", {}), "origin": meta.get("source", src)},
    )
