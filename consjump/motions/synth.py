"""The built-in reference library, synthesised from contact schedules so it needs no external data.

Each clip is planned in the world: a base path (unicycle: constant speed and yaw rate), a base height and pitch
given by cubic Hermite knots, and per-leg stance intervals. A stance foot sits on a foothold (the nominal foot
position under the hip at mid-stance) and never moves; a swing foot travels between footholds on a minimum-jerk
path with a sine lift above the line its hip would follow. Wherever no foot is in stance the base height gets
knots of a ballistic parabola (take-off and landing at the same height, vertical speed +-g T/2), and a cubic Hermite
through those knots is that parabola exactly, so flights follow g by construction. Joint angles come from our DLS
IK on the base-frame targets, so stance feet stay put up to the IK tolerance. Small per-clip variations (period,
step height, base height) are drawn from a seeded generator: the same seed gives the same library.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from consjump.motions import ik
from consjump.motions import rotations as rot
from consjump.motions.clip import SCHEMA_VERSION, MotionClip, load_clip
from consjump.scenes import aliengo

G = 9.81
FPS = 60.0
SYNTH_VERSION = 2
JUMP_WEIGHT = 6.0
# Nominal footholds relative to the base (heading frame): under the thigh joints.
NOMINAL_FOOT_XY = np.stack([aliengo.HIP_OFFSETS[:, 0], aliengo.HIP_OFFSETS[:, 1] + aliengo.THIGH_OFFSET_Y], -1)
PACE = (0.0, 0.5, 0.0, 0.5)  # touchdown phase per leg (FL, FR, RL, RR): lateral pairs together
BOUND = (0.0, 0.0, 0.5, 0.5)  # front pair, then rear pair
CANTER = (0.3, 0.6, 0.0, 0.3)  # rear left, then the right-rear / left-front diagonal, then the lead front


def hermite(t: np.ndarray, knots: np.ndarray) -> np.ndarray:
    """Piecewise cubic Hermite through knots (K, 3) = (time, value, slope); constant outside the knots."""
    kt, kv, kd = knots[:, 0], knots[:, 1], knots[:, 2]
    t = np.clip(t, kt[0], kt[-1])
    i = np.clip(np.searchsorted(kt, t, side="right") - 1, 0, len(kt) - 2)
    h = kt[i + 1] - kt[i]
    s = (t - kt[i]) / h
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * kv[i] + (s3 - 2 * s2 + s) * h * kd[i] + (-2 * s3 + 3 * s2) * kv[i + 1]
            + (s3 - s2) * h * kd[i + 1])


def min_jerk(s: np.ndarray) -> np.ndarray:
    return s * s * s * (10 - 15 * s + 6 * s * s)


@dataclass
class Plan:
    """Everything that defines one synthetic clip; `stances[leg]` is an (n, 3) array (touchdown, lift-off,
    lift height of the swing that follows)."""

    name: str
    duration: float
    speed: float
    yaw_rate: float
    stances: list[np.ndarray]
    height: float
    # Base height at the take-off and touchdown of the clip's longest flight (None: `height`): a jump leaves the
    # ground on extended legs, so its flight starts higher than the gait's base height.
    launch_height: float | None = None
    z_anchors: list[tuple[float, float, float]] = field(default_factory=list)
    pitch_knots: list[tuple[float, float, float]] = field(default_factory=list)
    sway_period: float = 1.0
    roll_amp: float = 0.0
    pitch_amp: float = 0.0
    tags: tuple[str, ...] = ()
    weight: float = 1.0

    def planar(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        yaw = self.yaw_rate * t
        if abs(self.yaw_rate) < 1e-9:
            return self.speed * t, np.zeros_like(t), yaw
        r = self.speed / self.yaw_rate
        return r * np.sin(yaw), r * (1.0 - np.cos(yaw)), yaw

    def flights(self) -> np.ndarray:
        """(F, 2) intervals with no foot in stance (vectorised sweep over all stance intervals)."""
        iv = np.concatenate([s[:, :2] for s in self.stances])
        iv = iv[np.argsort(iv[:, 0])]
        reach = np.maximum.accumulate(iv[:, 1])
        gap = iv[1:, 0] > reach[:-1] + 1e-9
        return np.stack([reach[:-1][gap], iv[1:, 0][gap]], -1)

    def z_knots(self) -> np.ndarray:
        fl = self.flights()
        vz = 0.5 * G * (fl[:, 1] - fl[:, 0])
        h = np.full(len(fl), self.height)
        if self.launch_height is not None and len(fl):
            h[np.argmax(fl[:, 1] - fl[:, 0])] = self.launch_height
        knots = ([(a, hk, v) for (a, _), hk, v in zip(fl, h, vz)]
                 + [(b, hk, -v) for (_, b), hk, v in zip(fl, h, vz)])
        for ta, _, _ in self.z_anchors:
            if ((fl[:, 0] < ta) & (ta < fl[:, 1])).any():
                raise ValueError(f"{self.name}: z anchor at t={ta} lies inside a flight phase")
        knots = np.array(sorted(knots + list(self.z_anchors)))
        if len(knots) < 2:
            knots = np.array([(0.0, self.height, 0.0), (self.duration, self.height, 0.0)])
        return knots

    def base(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Root positions (N, 3) and orientations (N, 4) at times t."""
        x, y, yaw = self.planar(t)
        z = hermite(t, self.z_knots())
        roll = self.roll_amp * self._sway(t)
        return np.stack([x, y, z], -1), rot.quat_from_euler_zyx(yaw, self.pitch(t), roll)

    def _sway(self, t: np.ndarray) -> np.ndarray:
        """The gait's roll and pitch oscillation, unit amplitude."""
        return np.sin(2 * np.pi * t / self.sway_period)

    def pitch(self, t: np.ndarray) -> np.ndarray:
        """Base pitch (rad, positive nose down) at times t: the sway plus the pitch knots."""
        pitch = self.pitch_amp * self._sway(t)
        return pitch + hermite(t, np.array(self.pitch_knots)) if self.pitch_knots else pitch

    def feet(self, t: np.ndarray) -> np.ndarray:
        """World foot centres (N, 4, 3) at times t.

        A swing blends two minimum-jerk paths with weight sin^2(pi u): one fixed in the world (zero foot speed at
        lift-off and touchdown) and one that moves with the hip (keeps long swings, the jump's, within reach). Its
        height adds a sine lift to how far its hip has risen above the line from the hip's height at lift-off to
        its height at touchdown, so a leg tucks under a hip that the flight and the pitch carry up."""
        zb_knots = self.z_knots()
        out = np.empty(t.shape + (4, 3))
        bx, by, byaw = self.planar(t)
        hip_z = self._hip_z(t, zb_knots)
        for leg, st in enumerate(self.stances):
            td, lo, lift = st[:, 0], st[:, 1], st[:, 2]
            hold = self._footholds(leg, td, lo)
            i = np.searchsorted(td, t, side="right") - 1
            if (i < 0).any() or (i >= len(td) - 1).any():
                raise ValueError(f"{self.name}: stance schedule of leg {leg} does not cover the clip")
            swing = t >= lo[i]
            u = np.clip((t - lo[i]) / (td[i + 1] - lo[i]), 0.0, 1.0)
            s = min_jerk(u)[:, None]
            world = hold[i] + (hold[i + 1] - hold[i]) * s
            rel0 = self._to_heading(hold[i], *self.planar(lo[i]))
            rel1 = self._to_heading(hold[i + 1], *self.planar(td[i + 1]))
            rel = rel0 + (rel1 - rel0) * s
            c, sn = np.cos(byaw), np.sin(byaw)
            moving = np.stack([bx + c * rel[:, 0] - sn * rel[:, 1], by + sn * rel[:, 0] + c * rel[:, 1]], -1)
            b = (np.sin(np.pi * u) ** 2)[:, None]
            xy = (1 - b) * world + b * moving
            z_lo, z_td = self._hip_z(lo[i], zb_knots, [leg])[:, 0], self._hip_z(td[i + 1], zb_knots, [leg])[:, 0]
            tuck = np.maximum(0.0, hip_z[:, leg] - (z_lo + (z_td - z_lo) * u))
            out[:, leg, :2] = np.where(swing[:, None], xy, hold[i])
            out[:, leg, 2] = aliengo.FOOT_RADIUS + np.where(swing, lift[i] * np.sin(np.pi * u) + tuck, 0.0)
        return out

    def _hip_z(self, t: np.ndarray, zb_knots: np.ndarray, legs=slice(None)) -> np.ndarray:
        """Height (N, len(legs)) of the chosen legs' hips at times t (base height, and the pitch's lever on the
        hip's forward offset)."""
        return hermite(t, zb_knots)[:, None] - np.sin(self.pitch(t))[:, None] * aliengo.HIP_OFFSETS[legs, 0]

    def _footholds(self, leg: int, td: np.ndarray, lo: np.ndarray) -> np.ndarray:
        x, y, yaw = self.planar(0.5 * (td + lo))
        c, s = np.cos(yaw), np.sin(yaw)
        nx, ny = NOMINAL_FOOT_XY[leg]
        return np.stack([x + c * nx - s * ny, y + s * nx + c * ny], -1)

    @staticmethod
    def _to_heading(p: np.ndarray, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        dx, dy = p[:, 0] - x, p[:, 1] - y
        c, s = np.cos(yaw), np.sin(yaw)
        return np.stack([c * dx + s * dy, -s * dx + c * dy], -1)


def periodic_stances(offsets, duty: float, period: float, t0: float, t1: float, lift: float) -> list[np.ndarray]:
    """Stance intervals of a periodic gait covering [t0, t1] with a cycle of margin on both sides."""
    out = []
    for o in offsets:
        k = np.arange(np.floor(t0 / period - o) - 1, np.ceil(t1 / period - o) + 2)
        td = (k + o) * period
        out.append(np.stack([td, td + duty * period, np.full_like(td, lift)], -1))
    return out


def gait_plan(name, offsets, speed, yaw_rate, period, duty, cycles, height, lift, tags, roll=0.0, pitch=0.0):
    duration = cycles * period
    return Plan(name=name, duration=duration, speed=speed, yaw_rate=yaw_rate,
                stances=periodic_stances(offsets, duty, period, 0.0, duration, lift), height=height,
                sway_period=period, roll_amp=roll, pitch_amp=pitch, tags=tags)


def jump_plan(name: str, speed: float, flight: float, height: float, lift: float, tuck: float, launch_height: float,
              pitch_off: float, pitch_land: float) -> Plan:
    """Pace approach, front legs lift first, rear-leg push-off, ballistic tucked flight, front-leg landing, then
    rear landing into a bound at the same speed. Times below are the per-leg touchdown / lift-off plan.

    The flight clears a gate's lower bar as the dog's jumps do (../shared/data, jump01 .. 04): take-off on extended
    legs (launch_height), nose up at take-off (pitch_off, rad, negative) and down at landing (pitch_land), so each
    leg pair passes the bar while the pitch holds its hips high, with the swing lifted `tuck` more than a step."""
    pace_t = 0.34
    approach = [s[s[:, 0] < 2 * pace_t - 0.1] for s in periodic_stances(PACE, 0.54, pace_t, 0.0, 2 * pace_t, lift)]
    t0 = 2 * pace_t
    k = 1.8 / speed  # shorter gather at higher speed keeps the stance feet within reach
    t_off = t0 + 0.40 * k
    t_land = t_off + flight
    gather = [(t0 - 0.02, t0 + 0.20 * k), (t0 + 0.12 * k, t0 + 0.24 * k), (t0 + 0.10 * k, t_off),
              (t0 + 0.16 * k, t_off)]
    landing = [(t_land, t_land + 0.20)] * 2 + [(t_land + 0.10, t_land + 0.30)] * 2
    bound_t = 0.36
    t_b = t_land + 0.36
    bound = [s[s[:, 0] >= -1e-9] + [t_b, t_b, 0.0]
             for s in periodic_stances(BOUND, 0.33, bound_t, 0.0, 3 * bound_t, lift)]
    stances = [np.concatenate([approach[leg], [[*gather[leg], lift + tuck], [*landing[leg], lift]], bound[leg]])
               for leg in range(4)]
    t_crouch = t0 + 0.08 * k
    rate = (pitch_land - pitch_off) / flight
    return Plan(name=name, duration=t_b + 2 * bound_t, speed=speed, yaw_rate=0.0, stances=stances, height=height,
                launch_height=launch_height, z_anchors=[(0.0, height, 0.0), (t_crouch, height, 0.0)],
                pitch_knots=[(t_crouch, 0.0, 0.0), (t_off, pitch_off, rate), (t_land, pitch_land, rate),
                             (t_land + 0.35, 0.0, 0.0)],
                tags=("jump",), weight=JUMP_WEIGHT)


def leap_plan(name: str, speed: float, flight: float, cycles: int, height: float, lift: float, tuck: float,
              pitch_off: float, pitch_land: float) -> Plan:
    """A running jump repeated: each cycle lands on the front pair, then the rear pair, pushes off the rear pair and
    flies `flight` s tucked, nose up at take-off (pitch_off, rad, negative) and down at landing (pitch_land), as
    the jump clips fly. The paper's low level runs this way from 1.42 m/s up (SPEC: "a running jump", airborne
    ~0.44 s), where the built-in bounds fly 0.05 s; its flight term pays about what the policy's own bound earns
    (TRAINING.md, session 25). `height` is the base height at take-off and landing (extended legs); the stance,
    shortened at higher speed as in jump_plan, dips below it on the Hermite through the ballistic knots."""
    k = 1.8 / speed
    stance = 0.30 * k
    period = stance + flight
    t_land = np.arange(-2, cycles + 2) * period  # cycles of margin either side cover the clip's ends
    swing = np.full(len(t_land), lift + tuck)
    front = np.stack([t_land, t_land + 0.20 * k, swing], -1)
    rear = np.stack([t_land + 0.10 * k, t_land + stance, swing], -1)
    rate = (pitch_land - pitch_off) / flight
    pitch = sorted([(t + stance, pitch_off, rate) for t in t_land] + [(t + period, pitch_land, rate) for t in t_land])
    return Plan(name=name, duration=cycles * period, speed=speed, yaw_rate=0.0, stances=[front, front, rear, rear],
                height=height, pitch_knots=pitch, tags=("jump",), weight=JUMP_WEIGHT)


def default_plans(seed: int = 0) -> list[Plan]:
    """The built-in set: pace at four speeds, canter and bound, two running jumps, turns left and right."""
    rng = np.random.default_rng(seed)

    def j(x, rel=0.03):
        return float(x * rng.uniform(1 - rel, 1 + rel))

    plans = []
    for v, period, duty in ((0.4, 0.55, 0.62), (0.8, 0.48, 0.58), (1.2, 0.42, 0.55), (1.6, 0.38, 0.54)):
        plans.append(gait_plan(f"pace_{v:.1f}", PACE, v, 0.0, j(period), duty, 5, j(0.34), j(0.08),
                               ("pace",), roll=0.03))
    plans.append(gait_plan("canter_1.8", CANTER, 1.8, 0.0, j(0.40), 0.36, 5, j(0.34), j(0.08), ("canter",),
                           pitch=0.04))
    for v, period, duty in ((2.0, 0.36, 0.33), (2.4, 0.34, 0.30)):
        plans.append(gait_plan(f"bound_{v:.1f}", BOUND, v, 0.0, j(period), duty, 5, j(0.34), j(0.08),
                               ("canter",), pitch=0.05))
    for v, flight in ((1.8, 0.42), (2.2, 0.44)):
        height = j(0.34)  # drawn in the order of synthesis version 1, so the clips after the jumps are unchanged
        plans.append(jump_plan(f"jump_{v:.1f}", v, flight, height, j(0.08), 0.10, height + 0.10, -0.45, 0.50))
    for side, sign in (("left", 1.0), ("right", -1.0)):
        for w in (1.0, 1.5):
            plans.append(gait_plan(f"turn_{side}_{w:.1f}", PACE, 0.6, sign * w, j(0.45), 0.58, 5, j(0.34),
                                   j(0.08), ("pace", "turn"), roll=0.03))
    return plans


def synthesize(plans: list[Plan]) -> list[MotionClip]:
    """Sample the plans at FPS and solve IK for all clips at once (padded to the longest, sequential in time)."""
    times = [np.arange(int(round(p.duration * FPS)) + 1) / FPS for p in plans]
    n_max = max(len(t) for t in times)
    poses = [p.base(t) for p, t in zip(plans, times)]
    targets = np.empty((n_max, len(plans), 4, 3))
    for k, (p, t, (pos, quat)) in enumerate(zip(plans, times, poses)):
        local = rot.quat_rotate_inv(quat[:, None], p.feet(t) - pos[:, None])
        targets[:, k] = np.concatenate([local, np.repeat(local[-1:], n_max - len(t), 0)])
    joint_q, err = ik.solve_sequence(targets)
    clips = []
    for k, (p, t, (pos, quat)) in enumerate(zip(plans, times, poses)):
        worst = err[: len(t), k].max()
        if worst > 1e-4:
            raise RuntimeError(f"synthetic clip {p.name}: IK misses a foot target by {worst * 1e3:.1f} mm")
        clips.append(MotionClip(name=p.name, frame_duration=1.0 / FPS, root_pos=pos, root_quat=quat,
                                joint_q=joint_q[: len(t), k], weight=p.weight, tags=p.tags, source="synth",
                                meta={"speed": p.speed, "yaw_rate": p.yaw_rate}))
    return clips


def cache_root() -> Path:
    return Path(os.environ.get("CONSJUMP_CACHE") or Path.home() / ".cache" / "consjump")


def default_library_dir(seed: int = 0) -> Path:
    """Cached folder of the built-in library; synthesised on first use and moved into place atomically."""
    final = cache_root() / "motions" / f"default-s{SCHEMA_VERSION}-g{SYNTH_VERSION}-seed{seed}"
    if final.is_dir():
        return final
    tmp = final.with_name(f"{final.name}.tmp{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    for clip in synthesize(default_plans(seed)):
        clip.save(tmp / f"{clip.name}.npz")
    try:
        os.replace(tmp, final)
    except OSError:
        if not final.is_dir():
            raise
        shutil.rmtree(tmp, ignore_errors=True)
    return final


def load_default_clips(seed: int = 0) -> list[MotionClip]:
    return [load_clip(f) for f in sorted(default_library_dir(seed).glob("*.npz"))]
