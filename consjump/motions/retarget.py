"""Retarget raw dog keypoints (AI4Animation / Zhang 2018 layout, 27 points x xyz, y up) to our Aliengo, in the
manner of Peng et al. 2020 (motion_imitation): root pose from shoulders and hips, scale to the robot, per-foot
targets, IK (our batched DLS solver, consjump.motions.ik, joint limits clamped, each frame seeded from the last).

Choices (the paper gives none): the root is the centre of the four limb roots (both shoulders, both hips), which is
where the robot's hips are; the scale makes the dog's median limb-root height the robot's base height; the root
heading is taken from the shoulder-hip axis; a foot target is the scaled toe plus a constant offset in the heading
frame that moves the dog's narrow, short stance under the robot's thighs (constant in the heading frame, so a
stance toe that stays put on the ground stays put after retargeting); stance feet are then locked in place (see
lock_stance_feet). The clip is turned to face +x at the origin.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from consjump.motions import ik
from consjump.motions import rotations as rot
from consjump.motions.clip import MotionClip, MotionFormatError, first_bad_row
from consjump.motions.importers import continuous_quats, tags_from_name
from consjump.motions.synth import NOMINAL_FOOT_XY
from consjump.motions.validate import CONTACT_HEIGHT, run_index
from consjump.scenes import aliengo

NUM_KEYPOINTS = 27
FRAME_DURATION = 0.01677
# Keypoint indices in our leg order FL, FR, RL, RR (checked on the data: 6/16 lie on the left of the body).
LIMB_ROOTS = (6, 11, 16, 20)
TOES = (10, 15, 19, 23)
ROBOT_BASE_HEIGHT = 0.34
GROUND_PERCENTILE = 5.0


def read_keypoints(path: str | os.PathLike) -> np.ndarray:
    """(T, 27, 3) points, converted from y-up to our z-up (x, y, z) -> (x, -z, y); rows are comma separated."""
    src = str(path)
    rows = [line.replace(",", " ").split() for line in Path(path).read_text().splitlines() if line.strip()]
    if not rows:
        raise MotionFormatError(src, "empty keypoint file")
    widths = np.array([len(r) for r in rows])
    bad = widths != 3 * NUM_KEYPOINTS
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise MotionFormatError(src, f"has {widths[i]} values, expected {3 * NUM_KEYPOINTS} (27 points x xyz)", i)
    try:
        p = np.array(rows, dtype=np.float64).reshape(len(rows), NUM_KEYPOINTS, 3)
    except ValueError as e:
        raise MotionFormatError(src, f"non-numeric value ({e})") from e
    nonfinite = ~np.isfinite(p)
    if nonfinite.any():
        raise MotionFormatError(src, "NaN or infinite value", first_bad_row(nonfinite))
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], -1)


def body_frames(points: np.ndarray) -> np.ndarray:
    """(T, 3, 3) rotations with columns forward, left, up from the limb roots (Gram-Schmidt, forward kept)."""
    roots = points[:, LIMB_ROOTS]
    fwd = 0.5 * (roots[:, 0] + roots[:, 1]) - 0.5 * (roots[:, 2] + roots[:, 3])
    left = 0.5 * ((roots[:, 0] - roots[:, 1]) + (roots[:, 2] - roots[:, 3]))
    fwd /= np.linalg.norm(fwd, axis=-1, keepdims=True)
    up = np.cross(fwd, left)
    up /= np.linalg.norm(up, axis=-1, keepdims=True)
    return np.stack([fwd, np.cross(up, fwd), up], -1)


def retarget_keypoints(points: np.ndarray, name: str = "retargeted", frame_duration: float = FRAME_DURATION,
                       start: int = 0, end: int | None = None, scale: float | None = None,
                       base_height: float = ROBOT_BASE_HEIGHT, weight: float = 1.0, tags=None,
                       source: str = "<keypoints>") -> MotionClip:
    """Keypoints (T, 27, 3), z up -> a clip of frames [start, end)."""
    points = np.asarray(points, dtype=np.float64)[start:end]
    if len(points) < 2:
        raise MotionFormatError(source, f"frame range [{start}, {end}) leaves {len(points)} frames; need 2")
    toes = points[:, TOES]
    toe_ground = np.percentile(toes[..., 2], GROUND_PERCENTILE, axis=0)  # paw markers sit at different heights
    ground = toe_ground.mean()
    toes = toes - (toe_ground - ground)[:, None]
    centre = points[:, LIMB_ROOTS].mean(1)
    s = base_height / np.median(centre[:, 2] - ground) if scale is None else scale
    frames = body_frames(points)
    yaw0 = np.arctan2(frames[0, 1, 0], frames[0, 0, 0])
    turn = rot.quat_to_matrix(rot.quat_from_euler_zyx(-yaw0, 0.0, 0.0))
    origin = np.array([centre[0, 0], centre[0, 1], ground])

    def to_robot(p):
        return s * np.einsum("ij,...j->...i", turn, p - origin)

    frames = turn @ frames
    root, toes = to_robot(centre), to_robot(toes)
    yaw = np.arctan2(frames[:, 1, 0], frames[:, 0, 0])
    c, sn = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    d = toes[..., :2] - root[:, None, :2]
    toe_heading = np.stack([c * d[..., 0] + sn * d[..., 1], -sn * d[..., 0] + c * d[..., 1]], -1)
    offset = NOMINAL_FOOT_XY - toe_heading.mean(0)
    target = np.empty_like(toes)
    target[..., 0] = toes[..., 0] + c * offset[:, 0] - sn * offset[:, 1]
    target[..., 1] = toes[..., 1] + sn * offset[:, 0] + c * offset[:, 1]
    target[..., 2] = np.maximum(toes[..., 2], 0.0) + aliengo.FOOT_RADIUS
    target[..., :2] = lock_stance_feet(target)
    quat, _ = continuous_quats(rot.matrix_to_quat(frames))
    local = rot.quat_rotate_inv(quat[:, None], target - root[:, None])
    joint_q, _ = ik.solve_sequence(local)
    return MotionClip(name=name, frame_duration=frame_duration, root_pos=root, root_quat=quat, joint_q=joint_q,
                      weight=weight, tags=tuple(tags) if tags else tags_from_name(name), source=source,
                      meta={"scale": float(s), "frames": [start, start + len(points)]})


def lock_stance_feet(target: np.ndarray) -> np.ndarray:
    """Foot locking: hold each stance run (foot bottom below validate.CONTACT_HEIGHT) at its mean position.

    Mocap paws creep by a few cm while on the ground; the correction (locked - raw) is interpolated linearly over
    the swing frames between runs, so the swing paths stay continuous. Returns the corrected xy (T, 4, 2)."""
    xy = target[..., :2].copy()
    contact = target[..., 2] - aliengo.FOOT_RADIUS < CONTACT_HEIGHT
    frames = np.arange(len(target))
    for leg in range(4):
        c = contact[:, leg]
        if not c.any():
            continue
        run = run_index(c)
        sums = np.zeros((run.max() + 1, 2))
        np.add.at(sums, run, xy[c, leg])
        corr = (sums / np.bincount(run)[:, None])[run] - xy[c, leg]
        xy[:, leg] += np.stack([np.interp(frames, frames[c], corr[:, k]) for k in range(2)], -1)
    return xy


def retarget_file(path: str | os.PathLike, name: str | None = None, **kwargs) -> MotionClip:
    """retarget_keypoints on a keypoint file; the clip is named after the file (dog_pace_joint_pos.txt ->
    dog_pace) unless a name is given."""
    name = name or Path(path).stem.replace("_joint_pos", "")
    return retarget_keypoints(read_keypoints(path), name=name, source=str(path), **kwargs)
