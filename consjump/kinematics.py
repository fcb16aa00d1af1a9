"""Numpy forward kinematics of the Aliengo legs: the reference our Warp kernels and motion tools are checked
against, and the FK the motion library uses to derive foot positions."""

from __future__ import annotations

import numpy as np

from consjump.scenes import aliengo


def _rot_x(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([one, zero, zero], -1), np.stack([zero, c, -s], -1), np.stack([zero, s, c], -1)], -2)


def _rot_y(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([c, zero, s], -1), np.stack([zero, one, zero], -1), np.stack([-s, zero, c], -1)], -2)


def foot_positions_base(joint_q: np.ndarray) -> np.ndarray:
    """Foot centres in the base frame for joint angles (..., 12) in ConsJump order; returns (..., 4, 3)."""
    q = np.asarray(joint_q, dtype=np.float64).reshape(*np.shape(joint_q)[:-1], aliengo.NUM_LEGS, 3)
    hip, thigh, calf = q[..., 0], q[..., 1], q[..., 2]
    down_calf = np.zeros(q.shape[:-1] + (3,))
    down_calf[..., 2] = -aliengo.CALF_LENGTH
    down_thigh = down_calf.copy()
    down_thigh[..., 2] = -aliengo.THIGH_LENGTH
    knee_to_foot = np.einsum("...ij,...j->...i", _rot_y(calf), down_calf)
    thigh_to_foot = np.einsum("...ij,...j->...i", _rot_y(thigh), down_thigh + knee_to_foot)
    offset = np.zeros(q.shape[:-1] + (3,))
    offset[..., 1] = aliengo.THIGH_OFFSET_Y
    hip_to_foot = np.einsum("...ij,...j->...i", _rot_x(hip), offset + thigh_to_foot)
    hips = np.zeros(q.shape[:-1] + (3,))
    hips[..., :2] = aliengo.HIP_OFFSETS
    return hips + hip_to_foot
