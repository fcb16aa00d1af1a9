"""Rollout files: what a policy did, step by step, in a form the viewer, the USD exporter and analyses can read
without the simulator.

Format `consjump.rollout`, version 1
------------------------------------
One compressed NumPy archive (`np.savez_compressed`, conventionally `*.rollout.npz`), readable with
`np.load(path, allow_pickle=False)`:

* `meta` -- uint8 array holding UTF-8 JSON:
  `format` ("consjump.rollout"), `version` (1), `created` (ISO time), `consjump_version`, `control_dt` (s),
  `num_steps` T, `num_worlds` W, `bodies_per_world` B, `joint_names` (12), `leg_names` (4),
  `reward_terms` (K names, column order of `reward_terms`), `hl_action_names` (A names), `events` (bit of each
  event name), `policies` (list of {"name", "worlds": [world indices], "source"}; the worlds of a file are
  split into named groups so baselines can be shown side by side), `model` (below), `info` (free-form, e.g.
  the config).
* `model` -- what is needed to draw the robot: `body_names` (B), `shapes` (robot shapes of one world) and
  `static_shapes` (ground), each shape {"name", "body" (body index inside a world, -1 for static),
  "type" (Newton GeoType name: BOX, SPHERE, CAPSULE, CYLINDER, PLANE, ...), "size" (Newton's shape_scale:
  BOX half extents; SPHERE radius; CAPSULE and CYLINDER radius, half height, axis = local z; PLANE half
  width, half length, 0 = infinite), "xform" (7: position, quaternion xyzw, in the body frame), "color" (RGB 0..1)}.
  The gate bars move at resets, so they are per-step arrays (`gate_bars`), not static shapes.
* Per-step arrays, first axis T, second W (float32 unless noted); quaternions are xyzw, frames world unless
  "base" is said:

  ============== ============ ==========================================================================
  time           (T,) f64     s since the start of the recording
  body_q         (T,W,B,7)    every body's pose: position, quaternion xyzw
  joint_q        (T,W,19)     Newton coordinates: base position, base quaternion xyzw, 12 joint angles
  joint_qd       (T,W,18)     base linear (COM) and angular velocity (world), 12 joint velocities
  torques        (T,W,12)     applied joint torques (N m)
  base_lin_vel   (T,W,3)      base linear velocity in the base frame (v_x forward)
  base_ang_vel   (T,W,3)      base angular velocity in the base frame (w_z = yaw rate)
  foot_pos       (T,W,4,3)    foot centres, legs in `leg_names` order
  foot_contact   (T,W,4) u8   1 while a foot carries load
  command        (T,W,3)      low-level command v_x, v_y, w_z
  hl_action      (T,W,A)      high-level action; NaN where no high level acted
  reward_terms   (T,W,K)      per-term reward of the step (unweighted as the env reports them)
  gate           (T,W,6)      gate centre xyz, l_out, l_in, thickness; NaN where there is no gate
  gate_bars      (T,W,4,6)    the four bar boxes (top, bottom, left, right): centre xyz, half extents xyz
  events         (T,W) u8     bit mask of `meta.events`: passage, gate_collision, fall, timeout, reset
  ============== ============ ==========================================================================

Writes are atomic (a temporary file in the target folder, then `os.replace`). `load_rollout` reads everything
eagerly and raises `RolloutError` naming the file for a missing, truncated, foreign or wrong-version file.

Recording API (for any env-like source)
---------------------------------------
    rec = RolloutRecorder(ModelDescription.from_model(model, bodies_per_world), num_worlds, control_dt,
                          policies=[PolicyGroup("zero", range(W))], reward_terms=names, hl_action_names=names)
    rec.record_step(body_q=..., joint_q=..., joint_qd=..., torques=..., foot_pos=..., foot_contact=...,
                    command=..., hl_action=..., reward_terms=..., gate=..., gate_bars=..., events=...)
    rollout = rec.finish(); rollout.save("run.rollout.npz")

Arrays are per step without the T axis (numpy or torch, any float dtype); `body_q`, `joint_q`, `joint_qd` are
required, the others default to zeros (NaN for `hl_action`, `gate`, `gate_bars`); `base_lin_vel` and
`base_ang_vel` default to the base-frame velocities derived from `joint_q`/`joint_qd`; `time` defaults to
step * control_dt. `consjump.record.record_low_level` records a `LowLevelEnv`; `sim_step_arrays(sim)` gives
the arrays any env over `consjump.envs.sim.Simulation` can pass straight to `record_step`.
"""

from __future__ import annotations

import datetime
import io
import json
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
from consjump.atomic import write_bytes

FORMAT = "consjump.rollout"
VERSION = 1
META_KEY = "meta"

EVENTS = {"passage": 1, "gate_collision": 2, "fall": 4, "timeout": 8, "reset": 16}


class RolloutError(ValueError):
    """A rollout file that cannot be read as one (missing, truncated, foreign, wrong version, inconsistent)."""


# name -> (trailing shape after (T, W) with symbolic sizes, dtype, fill value when the source does not give it)
def _array_spec(bodies: int, num_hl: int, num_terms: int) -> dict[str, tuple[tuple[int, ...], type, float]]:
    return {
        "body_q": ((bodies, 7), np.float32, np.nan),
        "joint_q": ((19,), np.float32, np.nan),
        "joint_qd": ((18,), np.float32, np.nan),
        "torques": ((12,), np.float32, 0.0),
        "base_lin_vel": ((3,), np.float32, np.nan),
        "base_ang_vel": ((3,), np.float32, np.nan),
        "foot_pos": ((4, 3), np.float32, np.nan),
        "foot_contact": ((4,), np.uint8, 0),
        "command": ((3,), np.float32, 0.0),
        "hl_action": ((num_hl,), np.float32, np.nan),
        "reward_terms": ((num_terms,), np.float32, 0.0),
        "gate": ((6,), np.float32, np.nan),
        "gate_bars": ((4, 6), np.float32, np.nan),
        "events": ((), np.uint8, 0),
    }


REQUIRED = ("body_q", "joint_q", "joint_qd")


# -- quaternions (xyzw, as Newton stores them) ------------------------------------------------------------------
def quat_rotate_inv(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate v (..., 3) by the inverse of unit quaternions q (..., 4, xyzw): world -> body frame."""
    u, w = -q[..., :3], q[..., 3:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def base_velocities(joint_q: np.ndarray, joint_qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Base-frame linear and angular velocity from Newton's free-joint coordinates (world-frame velocities)."""
    q = joint_q[..., 3:7]
    return quat_rotate_inv(q, joint_qd[..., 0:3]), quat_rotate_inv(q, joint_qd[..., 3:6])


# -- model description ------------------------------------------------------------------------------------------
@dataclass
class Shape:
    name: str
    body: int  # body index inside a world; -1 for static shapes
    type: str  # Newton GeoType name
    size: list[float]  # Newton shape_scale convention
    xform: list[float]  # position + quaternion xyzw in the body frame
    color: list[float]  # RGB in 0..1


@dataclass
class ModelDescription:
    """Bodies and shapes of one world plus the shared static shapes: enough to draw the robot anywhere."""

    body_names: list[str]
    shapes: list[Shape]
    static_shapes: list[Shape] = field(default_factory=list)

    @classmethod
    def from_model(cls, model, bodies_per_world: int) -> "ModelDescription":
        """World 0's bodies and shapes of a Newton model, and its world -1 shapes (ground); gate bars (static,
        per world) are left out because they are recorded per step."""
        import newton

        types = model.shape_type.numpy()
        scale = model.shape_scale.numpy()
        xform = model.shape_transform.numpy()
        body = model.shape_body.numpy()
        world = model.shape_world.numpy()
        color = model.shape_color.numpy() if model.shape_color is not None else np.full((model.shape_count, 3), 0.7)
        body_names = [label.rsplit("/", 1)[-1] for label in model.body_label[:bodies_per_world]]
        shapes, static = [], []
        for s in range(model.shape_count):
            shape = Shape(
                name=model.shape_label[s].rsplit("/", 1)[-1], body=int(body[s]) if body[s] >= 0 else -1,
                type=newton.GeoType(int(types[s])).name, size=[float(x) for x in scale[s]],
                xform=[float(x) for x in xform[s]], color=[float(x) for x in color[s]])
            if world[s] == 0 and body[s] >= 0:
                shapes.append(shape)
            elif world[s] < 0 and body[s] < 0:
                static.append(shape)
        if not shapes:
            raise ValueError("the model has no body shapes in world 0")
        return cls(body_names, shapes, static)

    def to_json(self) -> dict:
        return {"body_names": list(self.body_names), "shapes": [vars(s) for s in self.shapes],
                "static_shapes": [vars(s) for s in self.static_shapes]}

    @classmethod
    def from_json(cls, d: dict) -> "ModelDescription":
        return cls(list(d["body_names"]), [Shape(**s) for s in d["shapes"]],
                   [Shape(**s) for s in d.get("static_shapes", [])])


@dataclass
class PolicyGroup:
    """A named group of worlds driven by one policy (e.g. a baseline), shown side by side with the others."""

    name: str
    worlds: Sequence[int]
    source: str = ""


# -- the rollout ------------------------------------------------------------------------------------------------
class Rollout:
    """A loaded or freshly recorded rollout: `meta` (the JSON dict) and `arrays` (name -> ndarray)."""

    def __init__(self, meta: dict, arrays: dict[str, np.ndarray], path: str | Path | None = None):
        self.meta = meta
        self.arrays = arrays
        self.path = Path(path) if path is not None else None
        self.model = ModelDescription.from_json(meta["model"])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays[name]

    @property
    def num_steps(self) -> int:
        return int(self.meta["num_steps"])

    @property
    def num_worlds(self) -> int:
        return int(self.meta["num_worlds"])

    @property
    def control_dt(self) -> float:
        return float(self.meta["control_dt"])

    @property
    def policies(self) -> list[PolicyGroup]:
        return [PolicyGroup(p["name"], list(p["worlds"]), p.get("source", "")) for p in self.meta["policies"]]

    def save(self, path: str | Path) -> Path:
        """Write atomically: a reader never sees a half-written file under `path`."""
        path = Path(path)
        buf = io.BytesIO()
        payload = {META_KEY: np.frombuffer(json.dumps(self.meta).encode("utf-8"), dtype=np.uint8)}
        payload.update(self.arrays)
        np.savez_compressed(buf, **payload)
        write_bytes(path, buf.getvalue())
        self.path = path
        return path


def _validate(meta: dict, arrays: dict[str, np.ndarray], where: str) -> None:
    try:
        t, w, b = int(meta["num_steps"]), int(meta["num_worlds"]), int(meta["bodies_per_world"])
        spec = _array_spec(b, len(meta["hl_action_names"]), len(meta["reward_terms"]))
        ModelDescription.from_json(meta["model"])
        groups = [int(i) for p in meta["policies"] for i in p["worlds"]]
        float(meta["control_dt"])
    except (KeyError, TypeError, ValueError) as e:
        raise RolloutError(f"{where}: incomplete metadata ({type(e).__name__}: {e})") from e
    if sorted(groups) != list(range(w)):
        raise RolloutError(f"{where}: policy groups must cover worlds 0..{w - 1} once each, got {sorted(groups)}")
    expected = {"time": (t,), **{k: (t, w, *shape) for k, (shape, _, _) in spec.items()}}
    for name, shape in expected.items():
        if name not in arrays:
            raise RolloutError(f"{where}: array {name!r} missing")
        if arrays[name].shape != shape:
            raise RolloutError(f"{where}: array {name!r} has shape {arrays[name].shape}, expected {shape}")


def load_rollout(path: str | Path) -> Rollout:
    """Read and check a rollout file; every failure is a RolloutError (FileNotFoundError if absent)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"rollout file not found: {path}")
    try:
        z = np.load(path, allow_pickle=False)
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise RolloutError(f"{path}: not a ConsJump rollout (a bare .npy array, expected an .npz archive)")
        with z:
            if META_KEY not in z.files:
                raise RolloutError(f"{path}: not a ConsJump rollout (an .npz archive without {META_KEY!r} metadata)")
            arrays = {k: z[k] for k in z.files}
    except RolloutError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, KeyError) as e:
        raise RolloutError(f"{path}: not a readable rollout archive (truncated or corrupt?): "
                           f"{type(e).__name__}: {e}") from e
    try:
        meta = json.loads(arrays.pop(META_KEY).tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise RolloutError(f"{path}: metadata is not valid JSON: {e}") from e
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        got = meta.get("format") if isinstance(meta, dict) else type(meta).__name__
        raise RolloutError(f"{path}: not a ConsJump rollout (format {got!r}, expected {FORMAT!r})")
    if meta.get("version") != VERSION:
        raise RolloutError(f"{path}: rollout format version {meta.get('version')!r}; this ConsJump reads version "
                           f"{VERSION} (re-record it with `consjump record`)")
    _validate(meta, arrays, str(path))
    return Rollout(meta, arrays, path)


def _to_numpy(x) -> np.ndarray:
    if hasattr(x, "detach"):
        x = x.detach().cpu().numpy()
    elif hasattr(x, "numpy") and not isinstance(x, np.ndarray):
        x = x.numpy()
    return np.asarray(x)


class RolloutRecorder:
    """Accumulates named per-step arrays of W worlds and turns them into a validated `Rollout`."""

    def __init__(self, model_description: ModelDescription, num_worlds: int, control_dt: float, *,
                 policies: Iterable[PolicyGroup] | None = None, reward_terms: Sequence[str] = (),
                 hl_action_names: Sequence[str] = ("v_x", "v_y", "w_z"), info: dict[str, Any] | None = None):
        from consjump import __version__
        from consjump.scenes import aliengo

        if num_worlds <= 0 or control_dt <= 0:
            raise ValueError(f"num_worlds and control_dt must be positive, got {num_worlds}, {control_dt}")
        self.model = model_description
        self.num_worlds = num_worlds
        self.control_dt = float(control_dt)
        policies = list(policies) if policies is not None else [PolicyGroup("policy", range(num_worlds))]
        self.meta = {
            "format": FORMAT, "version": VERSION,
            "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "consjump_version": __version__, "control_dt": self.control_dt, "num_steps": 0,
            "num_worlds": num_worlds, "bodies_per_world": len(model_description.body_names),
            "joint_names": list(aliengo.JOINT_NAMES), "leg_names": list(aliengo.LEG_NAMES),
            "reward_terms": list(reward_terms), "hl_action_names": list(hl_action_names), "events": dict(EVENTS),
            "policies": [{"name": p.name, "worlds": [int(i) for i in p.worlds], "source": p.source} for p in policies],
            "model": model_description.to_json(), "info": info or {},
        }
        self._spec = _array_spec(self.meta["bodies_per_world"], len(hl_action_names), len(reward_terms))
        self._steps: dict[str, list[np.ndarray]] = {k: [] for k in ("time", *self._spec)}
        groups = sorted(i for p in self.meta["policies"] for i in p["worlds"])
        if groups != list(range(num_worlds)):
            raise ValueError(f"policy groups must cover worlds 0..{num_worlds - 1} once each, got {groups}")

    @property
    def num_steps(self) -> int:
        return len(self._steps["time"])

    def record_step(self, time: float | None = None, **arrays) -> None:
        """Append one step; see the module docstring for names and shapes (without the T axis)."""
        unknown = set(arrays) - set(self._spec)
        if unknown:
            raise ValueError(f"record_step: unknown arrays {sorted(unknown)} (known: {sorted(self._spec)})")
        missing = [k for k in REQUIRED if arrays.get(k) is None]
        if missing:
            raise ValueError(f"record_step: required arrays missing: {missing}")
        w = self.num_worlds
        row = {}
        for name, (shape, dtype, fill) in self._spec.items():
            value = arrays.get(name)
            if value is None:
                row[name] = np.full((w, *shape), fill, dtype=dtype)
                continue
            a = _to_numpy(value)
            if a.size != w * int(np.prod(shape, dtype=int)):
                raise ValueError(f"record_step: {name} has shape {a.shape}, expected {(w, *shape)}")
            row[name] = a.reshape(w, *shape).astype(dtype)
        if arrays.get("base_lin_vel") is None or arrays.get("base_ang_vel") is None:
            lin, ang = base_velocities(row["joint_q"], row["joint_qd"])
            if arrays.get("base_lin_vel") is None:
                row["base_lin_vel"] = lin.astype(np.float32)
            if arrays.get("base_ang_vel") is None:
                row["base_ang_vel"] = ang.astype(np.float32)
        for name, a in row.items():
            self._steps[name].append(a)
        self._steps["time"].append(np.float64(self.num_steps * self.control_dt if time is None else time))

    def finish(self) -> Rollout:
        if self.num_steps == 0:
            raise ValueError("no steps recorded")
        meta = dict(self.meta, num_steps=self.num_steps)
        arrays = {"time": np.asarray(self._steps["time"], dtype=np.float64)}
        arrays.update({k: np.stack(v) for k, v in self._steps.items() if k != "time"})
        _validate(meta, arrays, "recorded rollout")
        return Rollout(meta, arrays)


def sim_step_arrays(sim) -> dict[str, np.ndarray]:
    """The per-step arrays a `consjump.envs.sim.Simulation` holds after a step: poses, joints, torques, feet,
    contacts, gate and its bars (read from the model's bar shapes, so they are exactly what was simulated)."""
    from consjump.kernels.frames import COORDS_PER_WORLD, DOFS_PER_WORLD
    from consjump.kernels.gate import NUM_BARS

    n, b = sim.num_envs, sim.layout.bodies_per_world
    out = {
        "body_q": sim.state_0.body_q.numpy().reshape(n, b, 7),
        "joint_q": sim.state_0.joint_q.numpy().reshape(n, COORDS_PER_WORLD),
        "joint_qd": sim.state_0.joint_qd.numpy().reshape(n, DOFS_PER_WORLD),
        "torques": sim.torques.numpy(),
        "foot_pos": sim.foot_pos_world.numpy(),
        "foot_contact": sim.foot_contact.numpy() > 0.5,
    }
    if sim.with_gate:
        start = sim.layout.gate_shape_start[:, None] + np.arange(NUM_BARS)[None, :]
        xf = sim.model.shape_transform.numpy()[start]
        half = sim.model.shape_scale.numpy()[start]
        out["gate"] = sim.gate.numpy()
        out["gate_bars"] = np.concatenate([xf[..., :3], half], axis=-1)
    return out


def event_mask(flags: dict[str, Any]) -> np.ndarray:
    """One step's `events` (W,) u8: the OR of the `EVENTS` bit of every named flag over the worlds where its
    boolean mask (W,), numpy or torch, is set."""
    unknown = set(flags) - set(EVENTS)
    if unknown:
        raise ValueError(f"event_mask: unknown events {sorted(unknown)} (known: {sorted(EVENTS)})")
    return np.bitwise_or.reduce([np.where(_to_numpy(m), EVENTS[k], 0).astype(np.uint8) for k, m in flags.items()])


def gate_passages(prev_base: np.ndarray, base: np.ndarray, gate: np.ndarray) -> np.ndarray:
    """Worlds whose base crossed the gate plane (x = gate x, facing +x) inside the opening between two steps."""
    cx, cy, cz, l_in = gate[:, 0], gate[:, 1], gate[:, 2], gate[:, 4]
    crossed = (prev_base[:, 0] < cx) & (base[:, 0] >= cx)
    inside = (np.abs(base[:, 1] - cy) < 0.5 * l_in) & (np.abs(base[:, 2] - cz) < 0.5 * l_in)
    return crossed & inside
