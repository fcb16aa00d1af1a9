"""Vision in the loop: a GateEnv gate source that replaces the ground-truth gate in o_H by what an onboard camera
sees. Every camera frame renders RGB-D for all worlds in one Newton SensorCamera pass (view i sees only world i),
runs GateDetector per image, feeds each world's GateFilter and queues the filtered estimate for publication after
the latency; o_H holds the latest published estimate, and a nominal gate straight ahead until the first one.

The camera clock is global (the camera does not restart with an episode): frame k is taken at the low-level step
nearest to k / rate_hz. Events, rewards and episode ends keep using the ground truth.
"""

from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import asdict, dataclass

import numpy as np
import warp as wp

from consjump.perception.camera import Camera, CameraIntrinsics, CameraMount
from consjump.perception.detector import GateDetector
from consjump.perception.lowpass import GateFilter
from consjump.perception.newton_camera import NewtonCamera, paint_gate_scene
from consjump.perception.noise import SensorNoise

RENDERER = "newton SensorCamera, one view per world"


@dataclass
class CameraLoopConfig:
    """The onboard camera of the perception loop. latency_s is exposure to o_H (sensor, transfer, detector);
    filter_cutoff_hz None publishes raw detections; fallback_distance [m] places the nominal gate straight ahead
    of the base while no estimate is published (its height and sizes are the middle of the gate ranges)."""

    rate_hz: float = 30.0
    latency_s: float = 0.05
    width: int = 640
    height: int = 480
    samples: int = 1
    noise: bool = True
    filter_cutoff_hz: float | None = 3.0
    fallback_distance: float = 3.0
    mount_offset: tuple[float, float, float] = CameraMount().offset
    mount_pitch: float = 0.0
    seed: int = 0

    def validate(self, control_dt: float) -> None:
        for name in ("width", "height", "samples"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0:
                raise ValueError(f"camera {name} must be a positive integer, got {value!r}")
        if not (math.isfinite(self.rate_hz) and 0.0 < self.rate_hz <= 1.0 / control_dt + 1e-9):
            raise ValueError(f"camera rate_hz must be in (0, {1.0 / control_dt:g}] (one frame per low-level step "
                             f"at most), got {self.rate_hz}")
        if not (math.isfinite(self.latency_s) and self.latency_s >= 0.0):
            raise ValueError(f"camera latency_s must be >= 0, got {self.latency_s}")
        if self.filter_cutoff_hz is not None and not 0.0 < self.filter_cutoff_hz < 0.5 * self.rate_hz:
            raise ValueError(f"camera filter_cutoff_hz must be in (0, {0.5 * self.rate_hz:g}) (Nyquist of the "
                             f"camera rate) or None, got {self.filter_cutoff_hz}")
        if not (math.isfinite(self.fallback_distance) and self.fallback_distance > 0.0):
            raise ValueError(f"camera fallback_distance must be positive, got {self.fallback_distance}")

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return CameraIntrinsics.d435i(self.width, self.height)

    @property
    def mount(self) -> CameraMount:
        return CameraMount(tuple(float(v) for v in self.mount_offset), float(self.mount_pitch))


@dataclass
class _Published:
    at: float  # s on the camera clock when it reaches o_H
    captured: float  # s on the camera clock when its frame was taken
    value: np.ndarray  # [p_G (3), l_in, l_out]


class CameraGateSource:
    """GateEnv.gate_source fed by simulated camera frames (see the module docstring). Statistics over frames and
    observations taken while the gate is still ahead of the base (after passage it is out of view by design)."""

    def __init__(self, env, cfg: CameraLoopConfig | None = None, detector=None):
        self.cfg = cfg = cfg or CameraLoopConfig()
        cfg.validate(env.low_dt)
        self.dt = env.low_dt
        self.num_envs = n = env.num_envs
        self.detector = detector if detector is not None else GateDetector()
        self.intrinsics, self.mount = cfg.intrinsics, cfg.mount
        self.noise = SensorNoise() if cfg.noise else None
        self.rng = np.random.default_rng(cfg.seed)
        model, layout = env.sim.model, env.sim.layout
        ground = np.nonzero((model.shape_world.numpy() < 0) & (model.shape_body.numpy() < 0))[0]
        paint_gate_scene(model, (layout.gate_shape_start[:, None] + np.arange(4)).ravel(), ground)
        self.camera = NewtonCamera(model, self.intrinsics, samples=cfg.samples)
        self.filters = [self._new_filter() for _ in range(n)]
        self.queues: list[deque[_Published]] = [deque() for _ in range(n)]
        self.current: list[_Published | None] = [None] * n
        self.observed = wp.zeros((n, 6), dtype=float, device=env.wp_device)
        g = env.cfg.low.gate
        self.nominal = (0.5 * (g.z[0] + g.z[1]), 0.5 * (g.l_out[0] + g.l_out[1]),
                        0.5 * (g.l_out[0] + g.l_out[1]) - (g.bar_width[0] + g.bar_width[1]))
        self.step = 0  # low-level steps since the source was made: the camera clock
        self.next_frame = 1
        self.reset_stats()

    def _new_filter(self):
        return None if self.cfg.filter_cutoff_hz is None else GateFilter(self.cfg.filter_cutoff_hz, self.cfg.rate_hz)

    def reset_stats(self) -> None:
        self.frames = self.detections = self.updates = 0
        self.render_s = self.detect_s = 0.0
        self.errors: list[np.ndarray] = []  # (centre [m], |l_in error|, |l_out error|) per observation
        self.ages: list[float] = []
        self.observations = self.fallbacks = 0

    # -- GateSource ---------------------------------------------------------------------------------------------
    def inner_step(self, env) -> None:
        self.step += 1
        if self.step >= round(self.next_frame / (self.cfg.rate_hz * self.dt)):
            self.next_frame += 1
            self._capture(env, self.step * self.dt)

    def observed_gate(self, env) -> wp.array:
        now = self.step * self.dt + 1e-9
        q, gate = self._poses(env), env.gate_t.cpu().numpy()
        new_episode = (env.episode_length_buf == 0).cpu().numpy()
        out = np.zeros((self.num_envs, 6), np.float32)
        for i in range(self.num_envs):
            if new_episode[i]:
                self.queues[i].clear()
                self.current[i] = None
                self.filters[i] = self._new_filter()
            queue = self.queues[i]
            while queue and queue[0].at <= now:
                self.current[i] = queue.popleft()
            cur = self.current[i]
            if cur is None:
                value = self._fallback(q[i])
            else:
                value = cur.value
            out[i, :5] = (*value[:3], value[4], value[3])  # sim.gate order: l_out, l_in; thickness unobserved
            if q[i, 0] < gate[i, 0]:
                self.observations += 1
                if cur is None:
                    self.fallbacks += 1
                else:
                    self.errors.append(np.array([np.linalg.norm(value[:3] - gate[i, :3]),
                                                 abs(value[3] - gate[i, 4]), abs(value[4] - gate[i, 3])]))
                    self.ages.append(now - cur.captured)
        self.observed.assign(out)
        return self.observed

    # -- camera -------------------------------------------------------------------------------------------------
    @staticmethod
    def _poses(env) -> np.ndarray:
        """(N, 7) base position and quaternion (x, y, z, w) of every world."""
        return wp.to_torch(env.sim.state_0.joint_q).view(env.num_envs, -1)[:, :7].cpu().numpy().astype(np.float64)

    def cameras(self, env) -> list[Camera]:
        return [Camera.on_robot(self.intrinsics, p[:3], p[[6, 3, 4, 5]], self.mount) for p in self._poses(env)]

    def _capture(self, env, t: float) -> None:
        cams = self.cameras(env)
        t0 = time.perf_counter()
        frames = self.camera.render_views(cams, env.sim.state_0, noise=self.noise, rng=self.rng)
        t1 = time.perf_counter()
        gate = env.gate_t.cpu().numpy()
        for i, ((rgb, depth), cam) in enumerate(zip(frames, cams)):
            est = self.detector.detect(rgb, depth, cam)
            if est.detected:  # a miss publishes nothing: o_H keeps the last estimate
                f = self.filters[i]
                value = est.vector() if f is None else f.update(est)
                self.queues[i].append(_Published(t + self.cfg.latency_s, t, value))
            if cam.position_w[0] < gate[i, 0]:
                self.frames += 1
                self.detections += int(est.detected)
        self.updates += 1
        self.render_s += t1 - t0
        self.detect_s += time.perf_counter() - t1

    def _fallback(self, pose: np.ndarray) -> np.ndarray:
        """The nominal gate straight ahead of the base (yaw only), as [p_G, l_in, l_out]."""
        x, y, z, w = pose[3:7]
        yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        h, l_out, l_in = self.nominal
        d = self.cfg.fallback_distance
        return np.array([pose[0] + d * math.cos(yaw), pose[1] + d * math.sin(yaw), h, l_in, l_out])

    def stats(self) -> dict:
        """Detection rate, errors of the published estimate against the ground truth, its age, how often the
        fallback stood in, and the time per camera update (render all views, detect in all views)."""
        err = np.array(self.errors).reshape(-1, 3)

        def mean(a):
            return float(np.mean(a)) if len(a) else None

        def p95(a):
            return float(np.percentile(a, 95)) if len(a) else None

        return {
            "renderer": RENDERER,
            "scope": "camera frames and 10 Hz observations while the base is before the gate plane, all worlds "
                     "(including the filler episodes that run until a batch of episodes ends)",
            "camera": {**asdict(self.cfg), "intrinsics": self.intrinsics.to_dict()},
            "frames_gate_ahead": self.frames,
            "detection_rate": self.detections / self.frames if self.frames else None,
            "observations_gate_ahead": self.observations,
            "fallback_rate": self.fallbacks / self.observations if self.observations else None,
            "centre_err_mean_m": mean(err[:, 0]), "centre_err_p95_m": p95(err[:, 0]),
            "l_in_err_mean_abs_m": mean(err[:, 1]), "l_out_err_mean_abs_m": mean(err[:, 2]),
            "mean_estimate_age_s": mean(self.ages),
            "camera_updates": self.updates,
            "render_ms_per_update": 1e3 * self.render_s / self.updates if self.updates else None,
            "detect_ms_per_update": 1e3 * self.detect_s / self.updates if self.updates else None,
            "views_per_update": self.num_envs,
        }
