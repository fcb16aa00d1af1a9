"""Kinematic checks of clips: what `consjump motions validate` prints and what the tests hold the built-in set to.

Contact is inferred from kinematics alone (foot bottom within CONTACT_HEIGHT of the z = 0 ground), so the same
checks apply to synthesised, imported and retargeted clips."""

from __future__ import annotations

import numpy as np

from consjump.motions import rotations as rot
from consjump.motions.clip import MotionClip
from consjump.scenes import aliengo

G = 9.81
CONTACT_HEIGHT = 0.01
MAX_SLIP = 0.01
MAX_PENETRATION = 1e-3
MAX_G_ERROR = 0.05
LIMIT_TOL = 1e-6


def true_runs(mask: np.ndarray) -> np.ndarray:
    """(R, 2) [start, stop) index pairs of the True runs of a 1-D mask."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return np.stack([np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)], -1)


def run_index(mask: np.ndarray) -> np.ndarray:
    """For each True entry of a 1-D mask, in order, the number of the True run it belongs to (0, 1, ...)."""
    return np.cumsum(mask & ~np.concatenate([[False], mask[:-1]]))[mask] - 1


def foot_heights(clip: MotionClip) -> np.ndarray:
    """(T, 4) height of each foot's bottom above the z = 0 ground (negative: below it)."""
    return clip.foot_pos_world[..., 2] - aliengo.FOOT_RADIUS


def contacts(clip: MotionClip) -> np.ndarray:
    """(T, 4) bool: foot bottom below CONTACT_HEIGHT."""
    return foot_heights(clip) < CONTACT_HEIGHT


def airborne_frames(clip: MotionClip) -> np.ndarray:
    """(T,) bool: no foot in contact."""
    return ~contacts(clip).any(1)


def airborne_share(clip: MotionClip) -> float:
    """Share of the clip's frames with no foot in contact: about how much of what the AMP sampler draws from it is
    flight (it draws times uniformly and interpolates between frames)."""
    return float(airborne_frames(clip).mean())


def stance_slip(clip: MotionClip, contact: np.ndarray | None = None) -> np.ndarray:
    """(4,) worst horizontal drift of a foot from where its stance began, per foot."""
    contact = contacts(clip) if contact is None else contact
    xy = clip.foot_pos_world[..., :2]
    out = np.zeros(4)
    for leg in range(4):
        c = contact[:, leg]
        if not c.any():
            continue
        first = xy[true_runs(c)[:, 0], leg][run_index(c)]
        out[leg] = np.linalg.norm(xy[c, leg] - first, axis=-1).max()
    return out


def flight_phases(clip: MotionClip, contact: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Durations (s) of runs with no foot in contact, and the relative error of the base's vertical acceleration
    against -g over each run's interior frames (NaN where a run has fewer than 3 frames)."""
    contact = contacts(clip) if contact is None else contact
    runs = true_runs(~contact.any(1))
    dt, z = clip.frame_duration, clip.root_pos[:, 2]
    acc = np.full(clip.num_frames, np.nan)
    acc[1:-1] = (z[2:] - 2 * z[1:-1] + z[:-2]) / dt**2
    errs = np.full(len(runs), np.nan)
    for k, (a, b) in enumerate(runs):  # interior frames a+1 .. b-2 of the run [a, b)
        if b - 1 > a + 1:
            errs[k] = abs(np.mean(acc[a + 1:b - 1]) + G) / G
    return (runs[:, 1] - runs[:, 0]) * dt, errs


def validate_clip(clip: MotionClip) -> dict:
    """Per-clip figures; `violations(report)` says which fail the thresholds above."""
    contact = contacts(clip)
    v = clip.root_lin_vel_world
    yaw = np.unwrap(rot.yaw_of(clip.root_quat))
    q = clip.joint_q
    outside = (q < aliengo.JOINT_LOWER - LIMIT_TOL) | (q > aliengo.JOINT_UPPER + LIMIT_TOL)
    flights, g_err = flight_phases(clip, contact)
    return {
        "name": clip.name, "tags": ",".join(clip.tags), "weight": clip.weight, "frames": clip.num_frames,
        "duration": clip.duration, "fps": 1.0 / clip.frame_duration,
        "speed": float(np.linalg.norm(v[:, :2], axis=-1).mean()),
        "yaw_rate": float((yaw[-1] - yaw[0]) / clip.duration),
        "slip": float(stance_slip(clip, contact).max()),
        "penetration": float(max(0.0, -foot_heights(clip).min())),
        "limit_frames": int(outside.any(1).sum()),
        "flights": flights, "g_error": float(np.nanmax(g_err)) if np.isfinite(g_err).any() else float("nan"),
        "duty": contact.mean(0),
    }


def violations(report: dict) -> list[str]:
    out = []
    if report["slip"] > MAX_SLIP:
        out.append(f"stance slip {report['slip'] * 100:.1f} cm > {MAX_SLIP * 100:.0f} cm")
    if report["penetration"] > MAX_PENETRATION:
        out.append(f"ground penetration {report['penetration'] * 1000:.1f} mm")
    if report["limit_frames"]:
        out.append(f"joint limits exceeded in {report['limit_frames']} frames")
    if report["g_error"] > MAX_G_ERROR:
        out.append(f"flight acceleration off g by {report['g_error'] * 100:.0f}%")
    return out


def _bar(report: dict) -> str:
    edge = report.get("bar_cleared", float("nan"))
    return f"{edge:>7.3f}" if np.isfinite(edge) else f"{'-':>7}"


def format_table(reports: list[dict]) -> str:
    head = (f"{'clip':<16}{'tags':<11}{'w':>4}{'dur s':>7}{'fps':>6}{'v m/s':>7}{'yaw r/s':>8}{'slip cm':>8}"
            f"{'pen mm':>7}{'lim':>5}{'flights s (max)':>17}{'g err':>7}  duty FL/FR/RL/RR  status")
    bar = any("bar_cleared" in r for r in reports)
    head = head.replace("  duty", f"{'bar m':>7}  duty") if bar else head
    lines = [head, "-" * len(head)]
    for r in reports:
        fl = r["flights"]
        flights = f"{len(fl)} ({fl.max():.3f})" if len(fl) else "0"
        g = f"{r['g_error'] * 100:.1f}%" if np.isfinite(r["g_error"]) else "-"
        bad = violations(r)
        lines.append(
            f"{r['name'][:15]:<16}{r['tags'][:10]:<11}{r['weight']:>4.1f}{r['duration']:>7.2f}{r['fps']:>6.1f}"
            f"{r['speed']:>7.2f}{r['yaw_rate']:>8.2f}{r['slip'] * 100:>8.2f}{r['penetration'] * 1000:>7.1f}"
            f"{r['limit_frames']:>5d}{flights:>17}{g:>7}{_bar(r) if bar else ''}  "
            f"{'/'.join(f'{d:.2f}' for d in r['duty'])}"
            f"  {'FAIL: ' + '; '.join(bad) if bad else 'ok'}")
    return "\n".join(lines)
