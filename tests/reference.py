"""Independent numpy references for the Warp kernels (quaternions are xyzw, as in Newton)."""

import numpy as np


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = np.moveaxis(np.asarray(q, dtype=np.float64), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def rotate_inv(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """World vector -> base frame."""
    return np.einsum("...ji,...j->...i", quat_to_matrix(q), v)


def random_quats(rng: np.random.Generator, n: int, max_tilt: float = np.pi) -> np.ndarray:
    axis = rng.normal(size=(n, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle = rng.uniform(-max_tilt, max_tilt, size=n)
    return np.concatenate([axis * np.sin(angle / 2)[:, None], np.cos(angle / 2)[:, None]], 1)


def random_states(rng: np.random.Generator, n: int, max_tilt: float = 0.8):
    """Random generalised coordinates (n, 19) and velocities (n, 18) of n worlds."""
    q = np.zeros((n, 19))
    q[:, :3] = rng.uniform(-1, 1, (n, 3)) + [0, 0, 0.4]
    q[:, 3:7] = random_quats(rng, n, max_tilt)
    q[:, 7:] = rng.uniform(-1.5, 1.5, (n, 12))
    qd = rng.normal(size=(n, 18))
    return q.astype(np.float32), qd.astype(np.float32)


def random_gates(rng: np.random.Generator, n: int) -> np.ndarray:
    """Gates (n, 6: centre x, y, z, l_out, l_in, thickness) over SPEC's ranges, frame width 0.05 .. 0.12 m."""
    l_out = rng.uniform(0.7, 1.0, n)
    return np.stack([rng.uniform(1.2, 6, n), rng.uniform(-1.8, 1.8, n), rng.uniform(0.5, 0.63, n), l_out,
                     l_out - 2 * rng.uniform(0.05, 0.12, n), rng.uniform(0.02, 0.1, n)], 1).astype(np.float32)


def roll_pitch(q: np.ndarray):
    """ZYX Euler roll and pitch of xyzw quaternions."""
    r = quat_to_matrix(q)
    return np.arctan2(r[..., 2, 1], r[..., 2, 2]), np.arcsin(np.clip(-r[..., 2, 0], -1, 1))


def motor_clip(tau: np.ndarray, joint_qd: np.ndarray) -> np.ndarray:
    from consjump.scenes import aliengo

    lo, hi = aliengo.motor_torque_bounds(joint_qd)
    return np.clip(tau, lo, hi)
