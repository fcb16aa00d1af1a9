"""Batched damped-least-squares IK for the four Aliengo legs, on our own numpy FK (consjump.kinematics).

Our own solver rather than newton.ik: the legs are independent 3-DOF chains in the base frame, so a 3x3 DLS step
per leg, batched over legs and sequences, is small and has no model-building cost. Joint limits are enforced by
clamping after every step. Sequences are solved frame by frame, each frame seeded from the previous solution
(the first from the nominal pose): that keeps the solver on one branch (knee backwards) and makes later frames
converge in a few steps. This loop over frames is inherent to the seeding, the work inside it is vectorised.
"""

from __future__ import annotations

import numpy as np

from consjump.kinematics import foot_positions_base
from consjump.scenes import aliengo

FD_EPS = 1e-7
MAX_STEP = 0.3


def feet_and_jacobian(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Feet (..., 4, 3) and per-leg Jacobians d foot / d (hip, thigh, calf) (..., 4, 3, 3) by forward differences.

    Perturbing one joint kind of all four legs at once is exact because the legs do not share joints."""
    stack = np.repeat(q[None], 4, axis=0)
    for k in range(3):
        stack[k + 1][..., k::3] += FD_EPS
    f = foot_positions_base(stack)
    jac = np.moveaxis((f[1:] - f[0]) / FD_EPS, 0, -1)
    return f[0], jac


def solve_frame(target: np.ndarray, q0: np.ndarray, iters: int = 50, tol: float = 1e-6,
                damping: float = 1e-2) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles (..., 12) putting foot centres at target (..., 4, 3) (base frame); returns (q, |error| per foot)."""
    q = np.clip(np.array(q0, dtype=np.float64), aliengo.JOINT_LOWER, aliengo.JOINT_UPPER)
    eye = np.eye(3) * damping**2
    for _ in range(iters):
        feet, jac = feet_and_jacobian(q)
        err = target - feet
        if np.abs(err).max() < tol:
            break
        jjt = jac @ np.swapaxes(jac, -1, -2) + eye
        dq = np.einsum("...ji,...j->...i", jac, np.linalg.solve(jjt, err[..., None])[..., 0])
        q = q + np.clip(dq.reshape(q.shape), -MAX_STEP, MAX_STEP)
        q = np.clip(q, aliengo.JOINT_LOWER, aliengo.JOINT_UPPER)
    return q, np.linalg.norm(target - foot_positions_base(q), axis=-1)


def solve_sequence(targets: np.ndarray, q_init: np.ndarray | None = None, iters_first: int = 100,
                   iters: int = 30, tol: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """IK over time: targets (T, ..., 4, 3) in the base frame -> (q (T, ..., 12), foot error (T, ..., 4))."""
    targets = np.asarray(targets, dtype=np.float64)
    batch = targets.shape[1:-2]
    q = np.broadcast_to(aliengo.NOMINAL_Q if q_init is None else q_init, batch + (12,)).copy()
    out_q = np.empty(targets.shape[:1] + batch + (12,))
    out_e = np.empty(targets.shape[:-1])
    for t in range(targets.shape[0]):
        q, out_e[t] = solve_frame(targets[t], q, iters_first if t == 0 else iters, tol)
        out_q[t] = q
    return out_q, out_e
