"""Build one Newton model with N identical worlds: the Aliengo, optionally a square gate frame of four static
bars, and a shared ground plane. Worlds never collide with each other; SolverMuJoCo replicates world 0."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import warp as wp

import newton
from consjump.kernels import contacts as ck
from consjump.scenes import aliengo

_KIND_BY_LINK = {"trunk": ck.SHAPE_TRUNK, "hip": ck.SHAPE_HIP, "thigh": ck.SHAPE_THIGH, "calf": ck.SHAPE_CALF}

@dataclass
class SceneLayout:
    """Index maps the kernels need, computed once from the finalised model."""

    bodies_per_world: int
    foot_body_local: np.ndarray  # (4,) body index of each foot inside a world, ConsJump leg order
    shape_kind: np.ndarray  # (shape_count,) contacts.SHAPE_* of every shape
    shape_foot: np.ndarray  # (shape_count,) leg index of foot shapes, else -1
    gate_shape_start: np.ndarray  # (num_worlds,) first of the four bar shapes of each world, or -1

def load_robot(robot_file: str | Path | None, contact_gap: float) -> newton.ModelBuilder:
    """The Aliengo as a Newton builder, joints in ConsJump order, self-collisions off."""
    path = Path(robot_file) if robot_file is not None else aliengo.MODEL_FILE
    if not path.is_file():
        raise FileNotFoundError(f"robot model file not found: {path}")
    robot = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(robot)
    robot.rigid_gap = contact_gap
    robot.add_mjcf(str(path), floating=True, enable_self_collisions=False)
    names = [label.rsplit("/", 1)[-1] for label in robot.joint_label]
    revolute = [n for n in names if n.endswith(("_hip_joint", "_thigh_joint", "_calf_joint"))]
    if tuple(revolute) != aliengo.JOINT_NAMES:
        raise ValueError(f"{path}: joints {revolute} do not match ConsJump's order {list(aliengo.JOINT_NAMES)}")
    robot.joint_q[7:] = aliengo.NOMINAL_Q.tolist()
    robot.joint_q[2] = 0.40
    return robot

def add_gate_bars(builder: newton.ModelBuilder, contact_gap: float) -> None:
    """Four static boxes of a gate; their pose and size are written per world at reset (kernels.gate)."""
    cfg = newton.ModelBuilder.ShapeConfig(gap=contact_gap)
    for bar in ("top", "bottom", "left", "right"):
        builder.add_shape_box(
            body=-1, xform=wp.transform((100.0, 0.0, 0.5), wp.quat_identity()), hx=0.05, hy=0.4, hz=0.05,
            cfg=cfg, label=f"gate_{bar}",
        )

def build_scene(num_worlds: int, *, robot_file=None, with_gate: bool, contact_gap: float, device=None):
    """Finalise the N-world model; returns (model, SceneLayout)."""
    if num_worlds <= 0:
        raise ValueError(f"num_envs must be positive, got {num_worlds}")
    robot = load_robot(robot_file, contact_gap)
    if with_gate:
        add_gate_bars(robot, contact_gap)
    scene = newton.ModelBuilder()
    newton.solvers.SolverMuJoCo.register_custom_attributes(scene)
    scene.replicate(robot, num_worlds)
    scene.add_ground_plane()
    model = scene.finalize(device=device)
    return model, _layout(model, num_worlds, with_gate)

def _layout(model, num_worlds: int, with_gate: bool) -> SceneLayout:
    bodies_per_world = model.body_count // num_worlds
    body_names = [label.rsplit("/", 1)[-1] for label in model.body_label[:bodies_per_world]]
    foot_body_local = np.array([body_names.index(f) for f in aliengo.FOOT_NAMES], dtype=np.int32)
    shape_world = model.shape_world.numpy()
    shape_body = model.shape_body.numpy()
    kind = np.full(model.shape_count, ck.SHAPE_OTHER, dtype=np.int32)
    foot = np.full(model.shape_count, -1, dtype=np.int32)
    gate_start = np.full(num_worlds, -1, dtype=np.int32)
    for s, label in enumerate(model.shape_label):
        name = label.rsplit("/", 1)[-1]
        if shape_world[s] < 0 and shape_body[s] < 0:
            kind[s] = ck.SHAPE_GROUND
        elif name.startswith("gate_"):
            kind[s] = ck.SHAPE_GATE
            if name == "gate_top":
                gate_start[shape_world[s]] = s
        elif name in aliengo.FOOT_NAMES:
            kind[s] = ck.SHAPE_FOOT
            foot[s] = aliengo.FOOT_NAMES.index(name)
        else:
            link = "trunk" if name == "trunk" else name.split("_", 1)[-1]
            kind[s] = _KIND_BY_LINK.get(link, ck.SHAPE_OTHER)
    if with_gate and (gate_start < 0).any():
        raise RuntimeError("gate bars missing in some worlds")
    return SceneLayout(bodies_per_world, foot_body_local, kind, foot, gate_start)
