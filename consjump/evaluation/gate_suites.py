"""Seeded gate-traversal suites for a trained hierarchy (frozen low level + gate policy), as the paper tests it:

- random:  N gates over the SPEC ranges;
- lateral: gate at y in {1.4 - 0.4 k, k = 0..7}, two trials each (the paper's real-robot sweep);
- height:  gate centre heights across the range, to relate take-off distance l_T to gate height h_G;
- moving:  the gate jumps 0.3-0.6 m sideways once the robot has covered half the distance to it.

Each episode runs once from a fresh reset; its statistics come from GateEnv's event kernels. Results: report.json
(per episode and per suite) and PNG plots (success by gate pose, l_T vs h_G, command and velocity traces).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch

from consjump.atomic import write_json
from consjump.config import GateConfig
from consjump.envs.gate_env import STAT_NAMES, GateEnv, stuck_in_frame, succeeded
from consjump.perception.image_io import write_png
from consjump.perception.loop import CameraGateSource, CameraLoopConfig
from consjump.perception.plotting import line_chart

SUITES = ("random", "lateral", "height", "moving")
PERCEPTION_MODES = ("ground-truth", "camera")
LATERAL_X = 3.0  # m ahead of the start, a mid-range distance
TRACE_EPISODES = 4  # episodes per suite whose 50 Hz traces are plotted


@dataclass
class SuiteSpec:
    """Gates (M, 6) of a suite and, for the moving suite, the per-episode sideways jump and its trigger."""

    name: str
    gates: np.ndarray
    shift_y: np.ndarray
    trigger_distance: np.ndarray


def _mid(r: tuple[float, float]) -> float:
    return 0.5 * (r[0] + r[1])


def _gates(x, y, z, l_out, bar, thickness) -> np.ndarray:
    x, y, z, l_out, bar, thickness = np.broadcast_arrays(*(np.asarray(v, np.float64) for v in
                                                           (x, y, z, l_out, bar, thickness)))
    return np.stack([x, y, z, l_out, l_out - 2.0 * bar, thickness], axis=1).astype(np.float32)


def build_suite(name: str, gate: GateConfig, episodes: int, seed: int) -> SuiteSpec:
    """The gates of one suite; `episodes` sets the size of random, height and moving (lateral is always 16)."""
    if name not in SUITES:
        raise ValueError(f"unknown suite {name!r}; known: {', '.join(SUITES)}")
    if episodes <= 0:
        raise ValueError(f"episodes must be positive, got {episodes}")
    rng = np.random.default_rng([seed, SUITES.index(name)])

    def uniform(r, n):
        return rng.uniform(r[0], r[1], n)

    mid = dict(z=_mid(gate.z), l_out=_mid(gate.l_out), bar=_mid(gate.bar_width), thickness=_mid(gate.thickness))
    if name == "random":
        n = episodes
        gates = _gates(uniform(gate.x, n), uniform(gate.y, n), uniform(gate.z, n), uniform(gate.l_out, n),
                       uniform(gate.bar_width, n), uniform(gate.thickness, n))
    elif name == "lateral":
        y = np.repeat(1.4 - 0.4 * np.arange(8), 2)
        gates = _gates(LATERAL_X, y, mid["z"], mid["l_out"], mid["bar"], mid["thickness"])
    elif name == "height":
        n = episodes
        z = np.linspace(gate.z[0], gate.z[1], n)
        gates = _gates(LATERAL_X, 0.0, z, mid["l_out"], mid["bar"], mid["thickness"])
    else:
        n = episodes
        x = uniform((max(gate.x[0], 3.0), gate.x[1]), n)
        y = uniform((0.5 * gate.y[0], 0.5 * gate.y[1]), n)
        gates = _gates(x, y, uniform(gate.z, n), uniform(gate.l_out, n), uniform(gate.bar_width, n),
                       uniform(gate.thickness, n))
    m = len(gates)
    shift = np.zeros(m, np.float32)
    trigger = np.zeros(m, np.float32)
    if name == "moving":
        shift = (rng.uniform(0.3, 0.6, m) * rng.choice([-1.0, 1.0], m)).astype(np.float32)
        trigger = (0.5 * gates[:, 0]).astype(np.float32)
    return SuiteSpec(name, gates, shift, trigger)


def first_episodes(env: GateEnv, policy, obs, after_step=None) -> tuple[torch.Tensor, torch.Tensor]:
    """Step the deterministic policy until every world's current episode has ended (at most the env's episode
    length), calling after_step() after each step; returns each world's statistics of that episode (N, STAT_NAMES;
    zeros where it had not ended) and which worlds' episodes ended. Later episodes of fast worlds are ignored."""
    n = env.num_envs
    finished = torch.zeros(n, dtype=torch.bool, device=env.device)
    stats = torch.zeros(n, len(STAT_NAMES), device=env.device)
    for _ in range(env.max_episode_length):
        with torch.no_grad():
            obs, _, done, extras = env.step(policy(obs["policy"]))
        if after_step is not None:
            after_step()
        new = done.bool() & ~finished
        stats[new] = extras["stats"][new]
        finished |= new
        if bool(finished.all()):
            break
    return stats, finished


def episode_outcome(stats: torch.Tensor) -> dict:
    """One episode's statistics (a row of first_episodes' stats, in STAT_NAMES order) by name, with its success."""
    row = {name: float(value) for name, value in zip(STAT_NAMES, stats.tolist())}
    row["success"] = bool(succeeded(row["cleared"], row["fell"], row["timeout"]) == 1.0)
    return row


def run_suite(env: GateEnv, policy, spec: SuiteSpec) -> tuple[list[dict], list[dict]]:
    """Run every gate of the suite once, env.num_envs at a time; returns per-episode rows and the 50 Hz traces
    of the first TRACE_EPISODES episodes."""
    n = env.num_envs
    rows: list[dict] = []
    traces: list[dict] = []
    for start in range(0, len(spec.gates), n):
        count = min(n, len(spec.gates) - start)
        idx = np.arange(start, start + n) % len(spec.gates)  # pad the last batch by repeating gates
        obs = env.reset_with_gates(torch.from_numpy(spec.gates[idx]))
        env.set_gate_shift(torch.from_numpy(spec.trigger_distance[idx]).to(env.device),
                           torch.from_numpy(spec.shift_y[idx]).to(env.device))
        want = max(0, min(TRACE_EPISODES - len(traces), count))
        samples: list[dict] = []
        approach = ApproachProfile(n)

        def after_step():
            approach.add(env)
            if want:
                _keep_inner_trace(env, want, samples)

        stats, finished = first_episodes(env, policy, obs, after_step)
        if not bool(finished.all()):
            raise RuntimeError("an episode outlived the env's episode length: the time-out event did not fire")
        for i, profile in enumerate(approach.rows(count)):
            rows.append({"suite": spec.name, "episode": start + i, "gate": spec.gates[start + i].tolist(),
                         "shift_y": float(spec.shift_y[start + i]), **episode_outcome(stats[i]), **profile})
        if want:
            traces.extend(_split_traces(samples, want, env.low_dt, start, spec))
    return rows, traces


APPROACH_EDGES_M = (0.5, 1.0, 2.0, 3.0)  # distance-to-gate bins of the approach profile: < 0.5, 0.5-1, 1-2, 2-3, >= 3 m


def approach_bin_names() -> list[str]:
    edges = ("0", *(f"{e:g}" for e in APPROACH_EDGES_M))
    return [f"{lo}-{hi} m" for lo, hi in zip(edges[:-1], edges[1:])] + [f">={edges[-1]} m"]


class ApproachProfile:
    """Per world, the commanded v_x and the horizontal base speed summed into bins of the horizontal distance from
    the base to the gate centre, at every low-level step of the approach (base short of the gate plane) of the
    world's first episode. The paper's behaviour reads off it: pacing far from the gate, a speed-up near it."""

    def __init__(self, num_envs: int):
        bins = len(APPROACH_EDGES_M) + 1
        self.command_sum = np.zeros((num_envs, bins))
        self.speed_sum = np.zeros((num_envs, bins))
        self.steps = np.zeros((num_envs, bins))
        self.over = np.zeros(num_envs, dtype=bool)

    def add(self, env: GateEnv) -> None:
        """After a high-level step: fold in its low-level states (env.inner_trace, decimation x worlds)."""
        tr = {k: env.inner_trace[k].cpu().numpy() for k in ("gate", "base_pos", "base_vel", "command", "ended")}
        worlds = np.arange(self.over.shape[0])
        for k in range(tr["ended"].shape[0]):
            ahead = tr["gate"][k, :, :2] - tr["base_pos"][k, :, :2]
            approaching = (ahead[:, 0] > 0.0) & ~self.over
            b = np.searchsorted(APPROACH_EDGES_M, np.hypot(ahead[:, 0], ahead[:, 1]), side="right")
            np.add.at(self.steps, (worlds, b), approaching)
            np.add.at(self.command_sum, (worlds, b), approaching * tr["command"][k, :, 0])
            np.add.at(self.speed_sum, (worlds, b), approaching * np.hypot(*tr["base_vel"][k, :, :2].T))
            self.over |= tr["ended"][k] > 0

    def rows(self, count: int) -> list[dict]:
        """Per world (the first `count`): the approach means per bin, None where the world had no step there."""
        with np.errstate(invalid="ignore", divide="ignore"):
            command, speed = self.command_sum / self.steps, self.speed_sum / self.steps
        names = approach_bin_names()
        return [{"v_x_cmd_by_distance": dict(zip(names, map(_finite_or_none, command[i]))),
                 "speed_by_distance": dict(zip(names, map(_finite_or_none, speed[i])))} for i in range(count)]


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def approach_summary(rows: list[dict]) -> dict:
    """Per distance bin: the mean over episodes of each episode's mean commanded v_x and base speed there."""
    out = {}
    for name in approach_bin_names():
        cmd = [r["v_x_cmd_by_distance"][name] for r in rows if r["v_x_cmd_by_distance"][name] is not None]
        speed = [r["speed_by_distance"][name] for r in rows if r["speed_by_distance"][name] is not None]
        out[name] = {"episodes": len(cmd), "v_x_cmd": float(np.mean(cmd)) if cmd else None,
                     "speed": float(np.mean(speed)) if speed else None}
    return out


def _keep_inner_trace(env: GateEnv, count: int, samples: list[dict]) -> None:
    """After a step: append the first `count` worlds' 50 Hz traces of that step (CPU copies) to samples."""
    samples.append({k: v[:, :count].cpu() for k, v in env.inner_trace.items()})


def _split_traces(samples: list[dict], count: int, dt: float, start: int, spec: SuiteSpec) -> list[dict]:
    """Per-episode 50 Hz series up to the low-level step where the episode ended."""
    cat = {k: torch.cat([s[k] for s in samples]) for k in samples[0]}
    out = []
    for i in range(count):
        ended = cat["ended"][:, i].numpy()
        stop = int(np.argmax(ended > 0)) + 1 if (ended > 0).any() else len(ended)
        t = dt * np.arange(1, stop + 1)
        out.append({"episode": start + i, "gate": spec.gates[start + i].tolist(), "t": t,
                    "v_x_cmd": cat["command"][:stop, i, 0].numpy(), "w_z_cmd": cat["command"][:stop, i, 1].numpy(),
                    "v_x": cat["base_vel"][:stop, i, 0].numpy(), "v_y": cat["base_vel"][:stop, i, 1].numpy(),
                    "base_x": cat["base_pos"][:stop, i, 0].numpy(), "base_z": cat["base_pos"][:stop, i, 2].numpy(),
                    "all_feet_air": cat["all_feet_air"][:stop, i].numpy()})
    return out


LOWER_BAR_BIN_M = 0.05  # width of the lower-bar height bins in the report's by_lower_bar breakdown


def wilson_interval(successes: int, episodes: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95% at z = 1.96): how far a rate of `episodes` gates can move
    by chance, so two policies' rates are compared with their spread, not as bare numbers. Unlike the normal
    interval it stays inside [0, 1] and is not empty at 0 or all successes."""
    if episodes <= 0:
        raise ValueError(f"a success rate needs at least one episode, got {episodes}")
    p = successes / episodes
    z2n = z * z / episodes
    centre = (p + 0.5 * z2n) / (1.0 + z2n)
    half = z * np.sqrt(p * (1.0 - p) / episodes + 0.25 * z2n / episodes) / (1.0 + z2n)
    return float(max(0.0, centre - half)), float(min(1.0, centre + half))


def outcome_counts(rows: list[dict]) -> dict:
    """Episodes, successes and how the others ended; shared by the suite summary and its binned breakdowns."""
    successes = int(sum(r["success"] for r in rows))
    return {"episodes": len(rows), "successes": successes,
            "success_rate": successes / len(rows),
            "success_rate_ci95": list(wilson_interval(successes, len(rows))),
            "falls": int(sum(r["fell"] for r in rows)), "misses": int(sum(r["missed"] for r in rows)),
            "timeouts": int(sum(r["timeout"] for r in rows)), "stuck": int(sum(stuck(r) for r in rows))}


def stuck(row: dict) -> bool:
    """One episode's row (episode_outcome) ended stuck in the frame (gate_env.stuck_in_frame)."""
    return bool(stuck_in_frame(row["passed"], row["cleared"], row["fell"], row["timeout"]))


def _binned_outcomes(rows: list[dict], value, width: float, key: str) -> list[dict]:
    """Outcome counts of the rows in bins [k * width, (k + 1) * width) of value(row), named by key; empty bins left
    out."""
    bins: dict[int, list[dict]] = {}
    for r in rows:
        bins.setdefault(int(np.floor(value(r) / width + 1e-9)), []).append(r)
    return [{key: [round(b * width, 6), round((b + 1) * width, 6)], **outcome_counts(bins[b])} for b in sorted(bins)]


def by_lower_bar(rows: list[dict], width: float = LOWER_BAR_BIN_M) -> list[dict]:
    """Outcomes binned by the height of the opening's lower edge (gate centre z minus half the inner side): the
    frame part a bounding robot's legs clip, so it shows what the low level's jump clears."""
    return _binned_outcomes(rows, lambda r: r["gate"][2] - 0.5 * r["gate"][4], width, "lower_bar_m")


def crossed_in_flight(row: dict) -> bool:
    """The base passed through the opening during an all-feet-airborne stretch (a jump), not with a foot down."""
    take_off = row["take_off_distance"]
    return bool(row["passed"]) and take_off is not None and bool(np.isfinite(take_off))


TAKE_OFF_BIN_M = 0.2  # width of the take-off distance bins in the report's by_take_off breakdown


def by_take_off(rows: list[dict], width: float = TAKE_OFF_BIN_M) -> dict:
    """Outcomes of the passes made in flight, binned by where that leap began (metres before the gate plane), and of
    the passes made with a foot down: where the gate policy places its take-off, and what each place is worth.
    foot_down is null when every pass was made in flight."""
    foot_down = [r for r in rows if r["passed"] and not crossed_in_flight(r)]
    return {"in_flight": _binned_outcomes([r for r in rows if crossed_in_flight(r)], lambda r: r["take_off_distance"],
                                          width, "take_off_m"),
            "foot_down": outcome_counts(foot_down) if foot_down else None}


def summarise(rows: list[dict]) -> dict:
    def mean(key):
        vals = np.array([r[key] for r in rows], np.float64)
        vals = vals[np.isfinite(vals)]
        return float(vals.mean()) if len(vals) else None

    in_flight = [crossed_in_flight(r) for r in rows]
    return {**outcome_counts(rows), "passes": int(sum(bool(r["passed"]) for r in rows)),
            "passes_in_flight": int(sum(in_flight)),
            "successes_in_flight": int(sum(f and r["success"] for f, r in zip(in_flight, rows))),
            "mean_collisions": mean("collisions"),
            "mean_contact_time": mean("contact_time"), "mean_airborne_time": mean("airborne_time"),
            "mean_take_off_distance": mean("take_off_distance"), "mean_peak_speed": mean("peak_speed"),
            "mean_min_clearance": mean("min_clearance"), "by_lower_bar": by_lower_bar(rows),
            "by_take_off": by_take_off(rows),
            "approach": approach_summary(rows)}


# -- plots --------------------------------------------------------------------------------------------------------
def scatter_chart(points: dict[str, tuple[np.ndarray, np.ndarray]], *, title: str, xlabel: str, ylabel: str,
                  size=(640, 420)) -> np.ndarray:
    """RGB uint8 scatter plot, one colour per labelled point set; non-finite points are left out."""
    colors = {"success": (44, 160, 44), "failure": (214, 39, 40)}
    palette = [(31, 119, 180), (255, 127, 14), (148, 103, 189)]
    w, h = size
    img = np.full((h, w, 3), 255, np.uint8)
    left, right, top, bottom = 70, 20, 40, 50
    allx = np.concatenate([np.asarray(x, np.float64) for x, _ in points.values()] + [np.zeros(0)])
    ally = np.concatenate([np.asarray(y, np.float64) for _, y in points.values()] + [np.zeros(0)])
    ok = np.isfinite(allx) & np.isfinite(ally)
    if ok.any():
        x0, x1, y0, y1 = allx[ok].min(), allx[ok].max(), ally[ok].min(), ally[ok].max()
    else:
        x0, x1, y0, y1 = 0.0, 1.0, 0.0, 1.0
    pad_x = 0.05 * (x1 - x0) if x1 > x0 else 0.5
    pad_y = 0.05 * (y1 - y0) if y1 > y0 else 0.5
    x0, x1, y0, y1 = x0 - pad_x, x1 + pad_x, y0 - pad_y, y1 + pad_y

    def px(xv, yv):
        return (int(round(left + (xv - x0) / (x1 - x0) * (w - left - right))),
                int(round(h - bottom - (yv - y0) / (y1 - y0) * (h - top - bottom))))

    font = cv2.FONT_HERSHEY_SIMPLEX
    for k in range(5):
        xv, yv = x0 + (x1 - x0) * k / 4, y0 + (y1 - y0) * k / 4
        cv2.line(img, px(x0, yv), px(x1, yv), (225, 225, 225), 1)
        cv2.putText(img, f"{yv:.2f}", (5, px(x0, yv)[1] + 4), font, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
        u, v = px(xv, y0)
        cv2.putText(img, f"{xv:.2f}", (u - 14, v + 18), font, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.rectangle(img, px(x0, y1), px(x1, y0), (0, 0, 0), 1)
    for i, (label, (xs, ys)) in enumerate(points.items()):
        color = colors.get(label, palette[i % len(palette)])
        for xv, yv in zip(np.asarray(xs, np.float64), np.asarray(ys, np.float64)):
            if math.isfinite(xv) and math.isfinite(yv):
                cv2.circle(img, px(xv, yv), 5, color, -1, cv2.LINE_AA)
        cv2.putText(img, f"{label} ({int(np.isfinite(np.asarray(ys, np.float64)).sum())})",
                    (left + 10 + 160 * i, top - 10), font, 0.45, color, 1, cv2.LINE_AA)
    cv2.putText(img, title, (left, 16), font, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, xlabel, (w // 2 - 40, h - 8), font, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, ylabel, (5, h - 8), font, 0.4, (80, 80, 80), 1, cv2.LINE_AA)
    return img


def write_plots(out_dir: Path, rows: list[dict], traces: dict[str, list[dict]]) -> list[str]:
    written = []

    def save(name, img):
        write_png(out_dir / name, img)
        written.append(name)

    for suite in sorted({r["suite"] for r in rows}):
        sr = [r for r in rows if r["suite"] == suite]
        gy = np.array([r["gate"][1] for r in sr])
        gx = np.array([r["gate"][0] for r in sr])
        good = np.array([r["success"] for r in sr])
        save(f"{suite}_success_by_gate_pose.png", scatter_chart(
            {"success": (gy[good], gx[good]), "failure": (gy[~good], gx[~good])},
            title=f"{suite}: success by gate pose", xlabel="gate y (m)", ylabel="gate x (m)"))
        for tr in traces.get(suite, []):
            ep = tr["episode"]
            save(f"{suite}_trace_{ep}_velocity.png", line_chart(
                tr["t"], {"v_x command": tr["v_x_cmd"], "v_x base": tr["v_x"], "all feet air": tr["all_feet_air"]},
                title=f"{suite} episode {ep}: command and base velocity (world x)", xlabel="t (s)",
                ylabel="m/s"))
            save(f"{suite}_trace_{ep}_yaw_rate.png", line_chart(
                tr["t"], {"w_z command": tr["w_z_cmd"], "v_y base": tr["v_y"]},
                title=f"{suite} episode {ep}: yaw-rate command, lateral velocity", xlabel="t (s)", ylabel=""))
    height = [r for r in rows if r["suite"] == "height"]
    if height:
        hg = np.array([r["gate"][2] for r in height])
        lt = np.array([r["take_off_distance"] for r in height])
        save("height_take_off_distance.png", scatter_chart(
            {"take-off distance": (hg, lt)}, title="take-off distance l_T vs gate height h_G (centre)",
            xlabel="h_G (m)", ylabel="l_T (m)"))
    return written


def _json_safe(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_json_safe(v) for v in x]
    return x


def _run_suites(env: GateEnv, policy, specs: list[SuiteSpec], out_dir: Path) -> dict:
    rows, traces = [], {}
    for spec in specs:
        suite_rows, suite_traces = run_suite(env, policy, spec)
        rows += suite_rows
        traces[spec.name] = suite_traces
    return {"suites": {s.name: summarise([r for r in rows if r["suite"] == s.name]) for s in specs},
            "overall": summarise(rows), "episodes": rows, "plots": write_plots(out_dir, rows, traces)}


def _side_by_side(runs: dict[str, dict]) -> dict:
    """Success and collisions of each suite (and overall) per gate source."""
    keys = ("success_rate", "success_rate_ci95", "successes", "episodes", "mean_collisions")
    names = [*next(iter(runs.values()))["suites"], "overall"]
    return {name: {mode: {k: (run["overall"] if name == "overall" else run["suites"][name])[k] for k in keys}
                   for mode, run in runs.items()} for name in names}


def evaluate(env: GateEnv, policy, suites: list[str], episodes: int, seed: int, out_dir: str | Path,
             perception: str = "ground-truth", meta: dict | None = None, camera=None) -> dict:
    """Run the suites and write report.json plus plots into out_dir; returns the report. With perception "camera"
    the suites run twice, with the ground-truth gate (plots in out_dir/ground-truth) and with the camera's
    filtered estimate in o_H (a CameraLoopConfig, default if None); the report then holds both side by side and
    the perception statistics."""
    if perception not in PERCEPTION_MODES:
        raise ValueError(f"unknown perception mode {perception!r}; known: {', '.join(PERCEPTION_MODES)}")
    if camera is not None and perception != "camera":
        raise ValueError("a camera configuration needs perception='camera'")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    specs = [build_suite(name, env.cfg.low.gate, episodes, seed) for name in suites]
    env.cfg.record_inner_trace = True  # the trace plots need the 50 Hz states
    meta = {**(meta or {}), "seed": seed, "perception": perception, "num_envs": env.num_envs,
            "episodes_per_suite": episodes}
    if perception == "ground-truth":
        report = {"meta": meta, **_run_suites(env, policy, specs, out_dir)}
    else:
        camera = camera or CameraLoopConfig()
        camera.validate(env.low_dt)  # before the ground-truth run, not after it
        truth = _run_suites(env, policy, specs, out_dir / "ground-truth")
        source = CameraGateSource(env, camera)
        env.gate_source = source
        try:
            seen = _run_suites(env, policy, specs, out_dir)
        finally:
            env.gate_source = None
        report = {"meta": meta, **seen, "side_by_side": _side_by_side({"ground-truth": truth, "camera": seen}),
                  "perception": source.stats(), "ground_truth": truth}
    write_json(out_dir / "report.json", _json_safe(report))
    return report
