"""Reference-state initialisation: start episodes from motion-library frames (Peng et al.), placed at each
world's origin with a random heading, instead of always from the standing pose."""

from __future__ import annotations

import torch


def _yaw_quat(yaw: torch.Tensor) -> torch.Tensor:
    half = 0.5 * yaw
    zero = torch.zeros_like(yaw)
    return torch.stack([zero, zero, torch.sin(half), torch.cos(half)], -1)


def _quat_mul(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    ax, ay, az, aw = a.unbind(-1)
    bx, by, bz, bw = b.unbind(-1)
    return torch.stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ], -1)


def _rotate_yaw(v: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    c, s = torch.cos(yaw), torch.sin(yaw)
    return torch.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1], v[:, 2]], -1)


def frames_to_states(frames: dict[str, torch.Tensor], yaw: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Motion frames -> Newton coordinates (n, 19) and velocities (n, 18), rotated by yaw about z, at x = y = 0.

    The clip's root velocity stands in for the COM velocity Newton's free joint expects (the trunk COM is ~1 cm
    from the root)."""
    n = yaw.shape[0]
    q = torch.empty(n, 19, device=yaw.device)
    qd = torch.empty(n, 18, device=yaw.device)
    q[:, 0:2] = 0.0
    q[:, 2] = frames["root_pos"][:, 2]
    q[:, 3:7] = _quat_mul(_yaw_quat(yaw), frames["root_quat"])
    q[:, 7:] = frames["joint_q"]
    qd[:, 0:3] = _rotate_yaw(frames["root_lin_vel_world"], yaw)
    qd[:, 3:6] = _rotate_yaw(frames["root_ang_vel_world"], yaw)
    qd[:, 6:] = frames["joint_qd"]
    return q, qd
