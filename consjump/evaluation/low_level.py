"""`consjump eval low`: the seeded low-level suite on flat ground, domain randomisation on.

One world per (command bin, trial), all in one batched env: v_x over a grid, w_z over a grid, v_y = 0, each world
one episode of `episode_s` with its command held fixed. Every step records base-frame velocities and foot contacts;
all metrics are computed afterwards from these traces on (T, N, ...) tensors:

- tracking error: mean |v - v_cmd| over the steady part (after `skip_s`) of each episode, before any fall; per
  bin the mean over its trials, in the summary the mean over bins (a bin whose trials all fell before `skip_s`
  has no samples: counted in `bins_without_samples`, and the fall criterion catches it);
- fall rate: share of episodes that terminated (fall contact, tilt, non-finite state) before `episode_s`;
- gait, over the same steady samples: duty factor per foot (share of steps in stance), pair agreement (share of
  steps on which two feet share their contact state) of the lateral pairs FL-RL / FR-RR (pace index), the diagonal
  pairs FL-RR / FR-RL (trot index) and the front / rear pairs (bound index), share of steps with all four feet
  airborne, longest flight (consecutive all-airborne steps x control dt; resolution one 20 ms step);
- max forward speed: the largest bin-mean steady v_x; peak forward speed: the largest single steady sample.

Contact and velocity come from the end of each control step, so the step on which a world falls (whose state is
already the reset one) and everything after it are left out.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
import warp as wp

from consjump.atomic import write_json
from consjump.config import LowLevelEnvConfig, apply_overrides
from consjump.envs.low_level import LowLevelEnv
from consjump.kernels import observations
from consjump.perception.image_io import write_png
from consjump.perception.plotting import line_chart
from consjump.scenes import aliengo

FEET = aliengo.LEG_NAMES  # FL, FR, RL, RR: the column order of env.sim.foot_contact
PAIRS = {
    "lateral": ((0, 2), (1, 3)),  # FL-RL, FR-RR: in phase = pace
    "diagonal": ((0, 3), (1, 2)),  # FL-RR, FR-RL: in phase = trot
    "front_rear": ((0, 1), (2, 3)),  # FL-FR, RL-RR: in phase = bound / pronk
}
# The observation values the tracking rewards use (consjump.kernels.observations' layout): the policy's base angular
# velocity and command, the critic's base linear velocity (all in the base frame).
_POLICY_ANG_VEL_Z = observations.BASE_ANG_VEL + 2
_POLICY_COMMAND = slice(observations.COMMAND, observations.COMMAND + 3)
_CRITIC_LIN_VEL_XY = slice(observations.BASE_LIN_VEL, observations.BASE_LIN_VEL + 2)
V_X_GRID = (0.0, 2.4, 0.2)  # m/s: start, stop (included), step; the issue's bins
W_Z_GRID = (-1.5, 1.5, 0.5)  # rad/s


def command_grid(start: float, stop: float, step: float) -> tuple[float, ...]:
    """start, start + step, ... up to stop (included), rounded so 0.2-steps print as 0.2, not 0.6000000000000001."""
    if step <= 0 or stop < start:
        raise ValueError(f"command grid needs step > 0 and stop >= start, got {start}:{stop}:{step}")
    return tuple(float(v) for v in np.round(np.arange(start, stop + 0.5 * step, step), 6))


@dataclass
class LowEvalSuite:
    """Command grid and episode timing. World w is bin w // trials; bins run v_x-major (then w_z)."""

    v_x: tuple[float, ...] = command_grid(*V_X_GRID)
    w_z: tuple[float, ...] = command_grid(*W_Z_GRID)
    trials: int = 2
    episode_s: float = 20.0
    skip_s: float = 2.0  # transient after the start, left out of every metric
    seed: int = 0
    gait_plot_speeds: tuple[float, float] = (0.8, 2.2)  # gait diagrams at the suite speeds nearest these
    gait_plot_s: float = 2.0

    def validate(self, control_dt: float) -> None:
        if not self.v_x or not self.w_z:
            raise ValueError("the suite needs at least one v_x and one w_z value")
        if self.trials <= 0:
            raise ValueError(f"trials must be positive, got {self.trials}")
        if not 0 <= self.skip_s < self.episode_s:
            raise ValueError(f"need 0 <= skip_s < episode_s, got skip_s {self.skip_s}, episode_s {self.episode_s}")
        if self.steps(control_dt) - self.skip_steps(control_dt) < 1:
            raise ValueError(f"episode_s {self.episode_s} leaves no steady step after skip_s {self.skip_s}")

    @property
    def num_worlds(self) -> int:
        return len(self.v_x) * len(self.w_z) * self.trials

    def steps(self, control_dt: float) -> int:
        return int(round(self.episode_s / control_dt))

    def skip_steps(self, control_dt: float) -> int:
        return int(round(self.skip_s / control_dt))

    def commands(self, device: torch.device | str = "cpu") -> torch.Tensor:
        """(num_worlds, 3) commands (v_x, v_y = 0, w_z), world order as documented on the class."""
        vx, wz = torch.meshgrid(torch.tensor(self.v_x), torch.tensor(self.w_z), indexing="ij")
        bins = torch.stack([vx.reshape(-1), torch.zeros(vx.numel()), wz.reshape(-1)], dim=1)
        return bins.repeat_interleave(self.trials, dim=0).to(device=device, dtype=torch.float32)


@dataclass
class IssueBar:
    """The acceptance bar of issue 4. The pace thresholds are ours (the issue says "pace-like"): at every suite
    speed in (0, pace_max_speed] the lateral agreement must reach pace_min_agreement and exceed the diagonal one
    by pace_min_margin (a pronk or a hop, all four feet together, agrees on every pair and is no pace); v_x = 0 is
    left out (standing agrees on every pair)."""

    max_vx_error: float = 0.10  # m/s, mean over the command bins
    max_wz_error: float = 0.15  # rad/s, mean over the command bins
    max_fall_rate: float = 0.02
    pace_max_speed: float = 1.2
    pace_min_agreement: float = 0.7
    pace_min_margin: float = 0.3
    flight_min_speed: float = 2.0
    min_flight_s: float = 0.15  # episode-mean longest flight at every suite speed >= flight_min_speed


@dataclass
class Trace:
    """Per-step records of every world (time first), on the CPU."""

    velocity: torch.Tensor  # (T, N, 3): v_x, v_y (m/s) and w_z (rad/s), base frame
    contact: torch.Tensor  # (T, N, 4) bool, stance, feet in FEET order
    alive: torch.Tensor  # (T, N) bool: not fallen, and the recorded state is the episode's own (not the reset one)
    fell: torch.Tensor  # (N,) bool
    commands: torch.Tensor  # (N, 3)
    dt: float


# -- rollout --------------------------------------------------------------------------------------------------------
def suite_env_config(suite: LowEvalSuite, device: str = "cpu", overrides: list[str] = ()) -> LowLevelEnvConfig:
    """Env settings of the suite: one world per bin and trial, the suite seed, commands only from the suite, no
    time-out inside an episode. Randomisation stays at its defaults (on); `overrides` are `--set` strings."""
    cfg = LowLevelEnvConfig()
    cfg.sim.num_envs, cfg.sim.device, cfg.sim.seed = suite.num_worlds, device, suite.seed
    cfg.commands.resample_time = 0.0
    cfg.termination.episode_length_s = suite.episode_s + 1.0
    apply_overrides(cfg, list(overrides))
    return cfg


def _check_env(env: LowLevelEnv, suite: LowEvalSuite) -> None:
    suite.validate(env.control_dt)
    fix = "build it from consjump.evaluation.low_level.suite_env_config(suite)"
    if env.num_envs != suite.num_worlds:
        raise ValueError(f"the suite needs {suite.num_worlds} worlds ({len(suite.v_x)} v_x x {len(suite.w_z)} w_z x "
                         f"{suite.trials} trials), the env has {env.num_envs}; {fix}")
    if env.cfg.commands.resample_time > 0:
        raise ValueError(f"the env resamples commands every {env.cfg.commands.resample_time} s; {fix}")
    if env.max_episode_length <= suite.steps(env.control_dt):
        raise ValueError(f"the env times out after {env.cfg.termination.episode_length_s} s, within the suite's "
                         f"{suite.episode_s} s episodes; {fix}")


@torch.no_grad()
def rollout(env: LowLevelEnv, policy, suite: LowEvalSuite, on_step=None) -> Trace:
    """Reset every world, hold each world's suite command and run one episode of the deterministic policy;
    on_step(t, obs), if given, sees the observations after every step (e.g. to keep the AMP states)."""
    _check_env(env, suite)
    steps, n = suite.steps(env.control_dt), env.num_envs
    commands = suite.commands(env.device)
    env.reset_worlds(torch.ones(n, dtype=torch.bool, device=env.device))
    env.commands_t.copy_(commands)
    obs = env.get_observations()
    obs["policy"][:, _POLICY_COMMAND] = commands  # the reset drew commands from the config ranges
    contact_view = wp.to_torch(env.sim.foot_contact)
    velocity = torch.zeros(steps, n, 3, device=env.device)
    contact = torch.zeros(steps, n, 4, dtype=torch.bool, device=env.device)
    alive = torch.zeros(steps, n, dtype=torch.bool, device=env.device)
    fell = torch.zeros(n, dtype=torch.bool, device=env.device)
    for t in range(steps):
        obs, _, done, _ = env.step(policy(obs["policy"]))
        fell |= done > 0
        alive[t] = ~fell
        velocity[t, :, :2] = obs["critic"][:, _CRITIC_LIN_VEL_XY]
        velocity[t, :, 2] = obs["policy"][:, _POLICY_ANG_VEL_Z]
        contact[t] = contact_view > 0.5
        if on_step is not None:
            on_step(t, obs)
    return Trace(velocity.cpu(), contact.cpu(), alive.cpu(), fell.cpu(), commands.cpu(), env.control_dt)


# -- metrics on traces ----------------------------------------------------------------------------------------------
def steady_mask(alive: torch.Tensor, skip_steps: int) -> torch.Tensor:
    """(T, N) samples that count: alive and at least skip_steps into the episode."""
    mask = alive.clone()
    mask[:skip_steps] = False
    return mask


def masked_time_mean(x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """Mean over time of x (T, N, ...) where mask (T, N); NaN for worlds without samples."""
    m = mask.reshape(mask.shape + (1,) * (x.dim() - 2))
    return torch.where(m, x, 0).sum(0) / m.sum(0)


def tracking_errors(velocity: torch.Tensor, commands: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """(N, 3) mean |v - v_cmd| per world over the masked steps (v_x, v_y, w_z)."""
    return masked_time_mean((velocity - commands[None]).abs(), mask)


def longest_run(flags: torch.Tensor) -> torch.Tensor:
    """(N,) length of the longest run of consecutive True steps in flags (T >= 1, N), without a loop over time:
    at each step the run so far is the distance to the latest False."""
    t = torch.arange(flags.shape[0], device=flags.device).unsqueeze(1).expand_as(flags)
    last_false = torch.where(flags, -1, t).cummax(0).values
    return torch.where(flags, t - last_false, 0).amax(0)


def pair_agreement(contact: torch.Tensor, mask: torch.Tensor, pairs) -> torch.Tensor:
    """(N,) share of masked steps on which the two feet of a pair share their contact state, mean over pairs."""
    same = torch.stack([contact[..., a] == contact[..., b] for a, b in pairs], -1).float().mean(-1)
    return masked_time_mean(same, mask)


def gait_statistics(contact: torch.Tensor, mask: torch.Tensor, dt: float) -> dict[str, torch.Tensor]:
    """Per-world gait figures from stance flags (T, N, 4) over the masked steps (definitions: module docstring)."""
    airborne = ~contact.any(-1)
    stats = {"duty_factor": masked_time_mean(contact.float(), mask)}
    stats.update({f"{name}_agreement": pair_agreement(contact, mask, p) for name, p in PAIRS.items()})
    stats["airborne_fraction"] = masked_time_mean(airborne.float(), mask)
    sampled = mask.any(0)
    stats["longest_flight_s"] = torch.where(sampled, longest_run(airborne & mask).float() * dt, math.nan)
    return stats


def _num(x) -> float | None:
    """JSON number: NaN and inf (no samples) become null."""
    x = float(x)
    return x if math.isfinite(x) else None


def _group_mean(x: torch.Tensor, groups: int) -> torch.Tensor:
    """NaN-ignoring mean over consecutive blocks of worlds: (N, ...) -> (groups, ...)."""
    return torch.nanmean(x.reshape(groups, -1, *x.shape[1:]), dim=1)


def summarise(trace: Trace, suite: LowEvalSuite) -> dict:
    """Per-bin and per-speed tables and the suite summary (JSON-ready; null where a group had no samples)."""
    mask = steady_mask(trace.alive, suite.skip_steps(trace.dt))
    err = tracking_errors(trace.velocity, trace.commands, mask)
    mean_vel = masked_time_mean(trace.velocity, mask)
    gait = gait_statistics(trace.contact, mask, trace.dt)
    fell = trace.fell.float()
    n_bins, n_vx = len(suite.v_x) * len(suite.w_z), len(suite.v_x)
    world_values = {"abs_vx_error": err[:, 0], "abs_vy_error": err[:, 1], "abs_wz_error": err[:, 2],
                    "mean_v_x": mean_vel[:, 0], "mean_w_z": mean_vel[:, 2], **gait}
    by_bin = {k: _group_mean(v, n_bins) for k, v in world_values.items()}
    by_speed = {k: _group_mean(v, n_vx) for k, v in world_values.items()}
    flight_max = torch.nan_to_num(gait["longest_flight_s"].reshape(n_vx, -1), nan=-math.inf).amax(1)
    falls_bin = trace.fell.reshape(n_bins, -1).sum(1)

    def row(values: dict, i: int) -> dict:
        out = {}
        for k, v in values.items():
            out[k] = dict(zip(FEET, map(_num, v[i]))) if v.dim() == 2 else _num(v[i])
        return out

    bin_cmd = trace.commands[:: suite.trials]
    bins = [{"v_x": _num(bin_cmd[b, 0]), "w_z": _num(bin_cmd[b, 2]), "falls": int(falls_bin[b]),
             "fall_rate": int(falls_bin[b]) / suite.trials, **row(by_bin, b)} for b in range(n_bins)]
    speeds = [{"v_x": suite.v_x[i], "episodes": len(suite.w_z) * suite.trials, **row(by_speed, i),
               "longest_flight_max_s": _num(flight_max[i])} for i in range(n_vx)]
    steady_vx = trace.velocity[..., 0][mask]
    summary = {
        "episodes": suite.num_worlds, "falls": int(trace.fell.sum()), "fall_rate": _num(fell.mean()),
        "mean_abs_vx_error": _num(torch.nanmean(by_bin["abs_vx_error"])),
        "mean_abs_vy_error": _num(torch.nanmean(by_bin["abs_vy_error"])),
        "mean_abs_wz_error": _num(torch.nanmean(by_bin["abs_wz_error"])),
        "bins_without_samples": int(by_bin["abs_vx_error"].isnan().sum()),  # every trial fell before skip_s
        "max_forward_speed": _num(torch.nan_to_num(by_bin["mean_v_x"], nan=-math.inf).max()),
        "peak_forward_speed": _num(steady_vx.max()) if steady_vx.numel() else None,
    }
    return {"summary": summary, "bins": bins, "gait_by_speed": speeds}


def check_bar(report: dict, bar: IssueBar | None = None) -> dict:
    """Pass/fail of each criterion of the issue's bar on a report (summarise's, or a loaded report.json).
    A criterion without data (no samples, or no suite speed in its range) fails."""
    bar = bar or IssueBar()
    s, speeds = report["summary"], report["gait_by_speed"]

    def at_most(value, limit):
        return {"value": value, "limit": f"<= {limit}", "passed": value is not None and value <= limit}

    slow = [r for r in speeds if 0 < r["v_x"] <= bar.pace_max_speed]
    fast = [r for r in speeds if r["v_x"] >= bar.flight_min_speed]
    pace_ok = [r["lateral_agreement"] is not None and r["diagonal_agreement"] is not None
               and r["lateral_agreement"] >= bar.pace_min_agreement
               and r["lateral_agreement"] - r["diagonal_agreement"] >= bar.pace_min_margin for r in slow]
    flights = [r["longest_flight_s"] for r in fast]
    criteria = {
        "tracking_v_x": at_most(s["mean_abs_vx_error"], bar.max_vx_error),
        "tracking_w_z": at_most(s["mean_abs_wz_error"], bar.max_wz_error),
        "falls": at_most(s["fall_rate"], bar.max_fall_rate),
        "pace_at_low_speed": {
            "value": [{"v_x": r["v_x"], "lateral": r["lateral_agreement"], "diagonal": r["diagonal_agreement"]}
                      for r in slow],
            "limit": f"lateral >= {bar.pace_min_agreement} and >= diagonal + {bar.pace_min_margin} at "
                     f"0 < v_x <= {bar.pace_max_speed}",
            "passed": bool(slow) and all(pace_ok)},
        "flight_at_high_speed": {
            "value": [{"v_x": r["v_x"], "longest_flight_s": f} for r, f in zip(fast, flights)],
            "limit": f">= {bar.min_flight_s} s at v_x >= {bar.flight_min_speed}",
            "passed": bool(fast) and all(f is not None and f >= bar.min_flight_s for f in flights)},
    }
    return {"passed": all(c["passed"] for c in criteria.values()), "criteria": criteria}


# -- plots ----------------------------------------------------------------------------------------------------------
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def heatmap(values: np.ndarray, rows: list[str], cols: list[str], *, title: str, xlabel: str, ylabel: str,
            limit: float, cell=(46, 28)) -> np.ndarray:
    """RGB table of values (rows x cols) coloured green (0) -> yellow (limit) -> red (2 x limit), grey for NaN,
    each cell labelled; cells above limit are outlined."""
    cw, ch = cell
    left, top, bottom = 60, 40, 40
    h, w = top + ch * len(rows) + bottom, max(left + cw * len(cols) + 10, 360)
    img = np.full((h, w, 3), 255, np.uint8)
    for i, label in enumerate(rows):
        cv2.putText(img, label, (5, top + ch * i + ch // 2 + 4), _FONT, 0.38, (0, 0, 0), 1, cv2.LINE_AA)
        for j in range(len(cols)):
            v = float(values[i, j])
            u = min(max(v / limit, 0.0), 2.0) if math.isfinite(v) else math.nan
            color = (200, 200, 200) if math.isnan(u) else (
                (int(255 * u), 200, 60) if u <= 1 else (230, int(200 * (2 - u)), 60))
            p0, p1 = (left + cw * j, top + ch * i), (left + cw * (j + 1) - 1, top + ch * (i + 1) - 1)
            cv2.rectangle(img, p0, p1, color, -1)
            if math.isfinite(v) and v > limit:
                cv2.rectangle(img, p0, p1, (0, 0, 0), 1)
            text = f"{v:.2f}" if math.isfinite(v) else "-"
            cv2.putText(img, text, (p0[0] + 5, p0[1] + ch // 2 + 4), _FONT, 0.33, (0, 0, 0), 1, cv2.LINE_AA)
    for j, label in enumerate(cols):
        cv2.putText(img, label, (left + cw * j + 8, top + ch * len(rows) + 14), _FONT, 0.35, (0, 0, 0), 1,
                    cv2.LINE_AA)
    cv2.putText(img, title, (left, 18), _FONT, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, xlabel, (left, h - 8), _FONT, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, ylabel, (5, top - 6), _FONT, 0.38, (80, 80, 80), 1, cv2.LINE_AA)
    return img


def gait_diagram(contact: np.ndarray, alive: np.ndarray, dt: float, t0: float, *, title: str,
                 size=(720, 220)) -> np.ndarray:
    """RGB stance diagram of one world: a bar per foot (dark = stance), a flight row marking steps with all four
    feet airborne, grey where the world had fallen."""
    w, h = size
    img = np.full((h, w, 3), 255, np.uint8)
    left, right, top, bottom = 50, 15, 36, 34
    labels = [*FEET, "flight"]
    row_h = (h - top - bottom) / len(labels)
    steps = contact.shape[0]
    col_w = (w - left - right) / max(steps, 1)
    airborne = ~contact.any(-1)
    for k, label in enumerate(labels):
        y0, y1 = int(top + k * row_h + 2), int(top + (k + 1) * row_h - 2)
        cv2.putText(img, label, (5, (y0 + y1) // 2 + 4), _FONT, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
        on = airborne if k == len(FEET) else contact[:, k]
        color = (214, 39, 40) if k == len(FEET) else (31, 60, 120)
        for t in range(steps):
            fill = color if alive[t] and on[t] else ((200, 200, 200) if not alive[t] else None)
            if fill is not None:
                cv2.rectangle(img, (int(left + t * col_w), y0), (int(left + (t + 1) * col_w), y1), fill, -1)
    duration = steps * dt
    for k in range(5):
        u = int(left + (w - left - right) * k / 4)
        cv2.line(img, (u, h - bottom), (u, h - bottom + 4), (0, 0, 0), 1)
        cv2.putText(img, f"{t0 + duration * k / 4:.2f}", (u - 14, h - bottom + 18), _FONT, 0.38, (0, 0, 0), 1,
                    cv2.LINE_AA)
    cv2.putText(img, title, (left, 18), _FONT, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, "t (s)", (w // 2, h - 4), _FONT, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    return img


def _gait_world(trace: Trace, suite: LowEvalSuite, speed: float) -> int:
    """The first non-fallen trial (else trial 0) of the bin nearest (speed, w_z = 0)."""
    i = int(np.argmin(np.abs(np.asarray(suite.v_x) - speed)))
    j = int(np.argmin(np.abs(np.asarray(suite.w_z))))
    first = (i * len(suite.w_z) + j) * suite.trials
    standing = (~trace.fell[first: first + suite.trials]).nonzero()
    return first + (int(standing[0]) if len(standing) else 0)


def write_plots(out_dir: Path, report: dict, trace: Trace, suite: LowEvalSuite) -> list[str]:
    written = []

    def save(name: str, img: np.ndarray) -> None:
        write_png(out_dir / name, img)
        written.append(name)

    bar = IssueBar()
    shape = (len(suite.v_x), len(suite.w_z))
    cols, rows = [f"{v:g}" for v in suite.v_x], [f"{v:+g}" for v in suite.w_z]

    def table(key):
        return np.array([np.nan if b[key] is None else b[key] for b in report["bins"]]).reshape(shape).T

    save("tracking_error_heatmap.png", np.vstack([
        heatmap(table("abs_vx_error"), rows, cols, title=f"mean |v_x error| (m/s), limit {bar.max_vx_error}",
                xlabel="v_x command (m/s)", ylabel="w_z cmd", limit=bar.max_vx_error),
        heatmap(table("abs_wz_error"), rows, cols, title=f"mean |w_z error| (rad/s), limit {bar.max_wz_error}",
                xlabel="v_x command (m/s)", ylabel="w_z cmd", limit=bar.max_wz_error)]))
    speeds = report["gait_by_speed"]

    def series(key):
        return np.array([np.nan if r[key] is None else r[key] for r in speeds], dtype=np.float64)

    vx = np.array(suite.v_x)
    save("tracking_by_speed.png", line_chart(
        vx, {"|v_x err| (m/s)": series("abs_vx_error"), "|w_z err| (rad/s)": series("abs_wz_error"),
             "achieved v_x (m/s)": series("mean_v_x"), "commanded v_x": vx},
        title="tracking per commanded speed (mean over w_z bins and trials)", xlabel="v_x command (m/s)",
        ylabel=""))
    save("gait_by_speed.png", line_chart(
        vx, {"lateral (pace)": series("lateral_agreement"), "diagonal (trot)": series("diagonal_agreement"),
             "all airborne": series("airborne_fraction"), "longest flight (s)": series("longest_flight_s")},
        title="gait per commanded speed: pair agreement, airborne share, longest flight", xlabel="v_x command (m/s)",
        ylabel="", ylim=(0.0, 1.0)))
    start = suite.skip_steps(trace.dt)
    window = slice(start, min(start + int(round(suite.gait_plot_s / trace.dt)), trace.contact.shape[0]))
    for name, speed in zip(("low", "high"), suite.gait_plot_speeds):
        w = _gait_world(trace, suite, speed)
        cmd = trace.commands[w]
        save(f"gait_{name}_speed.png", gait_diagram(
            trace.contact[window, w].numpy(), trace.alive[window, w].numpy(), trace.dt, start * trace.dt,
            title=f"gait at v_x {float(cmd[0]):g} m/s, w_z {float(cmd[2]):+g} rad/s (world {w})"))
    return written


# -- entry points ---------------------------------------------------------------------------------------------------
def evaluate(env: LowLevelEnv, policy, suite: LowEvalSuite, out_dir: str | Path, meta: dict | None = None) -> dict:
    """Run the suite on env (see suite_env_config) and write report.json and the PNG plots into out_dir."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    trace = rollout(env, policy, suite)
    report = {"meta": {**(meta or {}), "suite": dataclasses.asdict(suite), "control_dt": trace.dt,
                       "num_worlds": env.num_envs, "randomization": dataclasses.asdict(env.cfg.randomization)},
              **summarise(trace, suite)}
    report["bar"] = check_bar(report)
    report["plots"] = write_plots(out_dir, report, trace, suite)
    write_json(out_dir / "report.json", report)
    return report


def evaluate_checkpoint(checkpoint: str, out_dir: str | Path, suite: LowEvalSuite | None = None,
                        device: str = "cpu", overrides: list[str] = ()) -> dict:
    """Load a low-level policy (rsl_rl checkpoint or TorchScript export), build the suite env and evaluate."""
    from consjump.policy import load_low_level_policy, torch_device

    suite = suite or LowEvalSuite()
    policy = load_low_level_policy(checkpoint, device=torch_device(device))
    cfg = suite_env_config(suite, device, overrides)
    suite.validate(cfg.sim.control_dt)
    env = LowLevelEnv(cfg)
    return evaluate(env, policy, suite, out_dir, meta={"checkpoint": str(Path(checkpoint).resolve()),
                                                        "device": device, "overrides": list(overrides)})
