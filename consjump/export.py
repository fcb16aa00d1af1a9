"""`consjump export low`: the low-level actor as TorchScript (`policy.pt`) and ONNX (`policy.onnx`), observation
normaliser inside, plus `policy.json`, the contract a deployment needs (joint order, action mapping, gains, rate,
observation layout and units). Both exports are reloaded and checked against the torch actor before they count."""

from __future__ import annotations

import dataclasses
import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np
import torch

from consjump.atomic import write_json
from consjump.config import LowLevelEnvConfig
from consjump.kernels.observations import POLICY_DIM
from consjump.policy import MLPActor, actor_from_state_dict, is_torchscript
from consjump.scenes import aliengo
from consjump.training.checkpoints import load_checkpoint

CONTRACT_FORMAT = "consjump-low-level-policy/1"
ONNX_OPSET = 18
ATOL, RTOL = 1.0e-5, 1.0e-5
"""An export passes where max |export - torch| <= ATOL + RTOL max |torch| over the verification batch: float32
rounding grows with the size of the sums, and a trained actor's outputs reach ~20 (the shipped low level's largest
difference is 1.05e-5, more than an absolute 1e-5 lets through), while a wrong export (a missing normaliser, a
dropped layer) is off by about the outputs' own size."""

OBSERVATION_LAYOUT = [
    ("base_ang_vel", 3, "rad/s", "base angular velocity (x, y, z), base frame"),
    ("projected_gravity", 3, "1", "unit gravity direction in the base frame; (0, 0, -1) when level"),
    ("joint_pos_offset", 12, "rad", "q - q_nominal, joint order below"),
    ("joint_vel", 12, "rad/s", "joint velocities, joint order below"),
    ("last_action", 12, "1", "the previous output of this policy (raw, unscaled)"),
    ("command", 3, "m/s, m/s, rad/s", "v_x, v_y (base frame, horizontal), w_z (yaw rate)"),
]
"""consjump.kernels.observations' policy observation, in order; sizes sum to POLICY_DIM."""


def _run_onnx(path: Path, obs: np.ndarray) -> np.ndarray:
    """Outputs of the ONNX file: onnxruntime when installed, else onnx's reference evaluator (pure numpy, whose Elu
    evaluates expm1 on both branches and so warns of an overflow that np.where then discards)."""
    try:
        import onnxruntime
    except ImportError:
        from onnx.reference import ReferenceEvaluator

        with np.errstate(over="ignore"):
            return ReferenceEvaluator(str(path)).run(None, {"obs": obs})[0]
    session = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    return session.run(None, {"obs": obs})[0]


def export_torchscript(actor: MLPActor, path: Path) -> None:
    """Written in place: export_low writes into a staging folder it moves into place only once verified."""
    torch.jit.script(actor).save(str(path))


def export_onnx(actor: MLPActor, path: Path) -> None:
    """Dynamo export with a dynamic batch axis, weights inside the one file (written in place, as above)."""
    example = torch.zeros(2, actor.obs_dim)
    program = torch.onnx.export(actor, (example,), input_names=["obs"], output_names=["actions"],
                                opset_version=ONNX_OPSET, dynamic_shapes={"obs": {0: torch.export.Dim("batch")}},
                                dynamo=True, verbose=False)
    program.save(str(path), external_data=False)


def verify_exports(actor: MLPActor, torchscript: Path, onnx_path: Path, samples: int = 256, seed: int = 0) -> dict:
    """Max |difference| of both exports from the actor on random observations (and batch size 1); raises when
    the ONNX graph fails onnx.checker or an output differs by more than ATOL + RTOL max |torch|."""
    import onnx

    onnx.checker.check_model(onnx.load(str(onnx_path)), full_check=True)
    gen = torch.Generator().manual_seed(seed)
    obs = torch.randn(samples, actor.obs_dim, generator=gen) * 2.0
    with torch.no_grad():
        expected = actor.cpu()(obs).numpy()
        scripted = torch.jit.load(str(torchscript), map_location="cpu")
        outputs = {"torchscript": (scripted(obs).numpy(), expected),
                   "onnx": (_run_onnx(onnx_path, obs.numpy()), expected),
                   "onnx_batch_1": (_run_onnx(onnx_path, obs[:1].numpy()), expected[:1])}
    diffs = {k: float(np.abs(got - want).max()) for k, (got, want) in outputs.items()}
    bound = ATOL + RTOL * float(np.abs(expected).max())
    bad = {k: v for k, v in diffs.items() if not v <= bound}
    if bad:
        raise RuntimeError(f"exported policy differs from the torch actor by more than {bound:.3g} ({ATOL} + {RTOL} "
                           f"x the largest output): {bad}")
    return {"samples": samples, "atol": ATOL, "rtol": RTOL, "bound": bound, "max_abs_diff": diffs}


def _training_config(checkpoint: Path) -> tuple[LowLevelEnvConfig, str]:
    """The env config the policy was trained with (config.json of its run folder, or training_config.json beside a
    shipped policy), else the defaults; the contract must state the gains and scale the policy was trained with."""
    from consjump.training.runs import config_beside

    cfg = LowLevelEnvConfig()
    run_config, training = config_beside(checkpoint)
    if run_config is None:
        return cfg, "defaults (no config.json or training_config.json beside the checkpoint)"
    env = training.get("env", {})
    for section in ("sim", "actuator", "commands", "randomization"):
        for key, value in env.get(section, {}).items():
            target = getattr(cfg, section)
            if hasattr(target, key):
                setattr(target, key, tuple(value) if isinstance(value, list) else value)
    return cfg, str(Path(run_config).resolve())


def contract(checkpoint: Path, iteration: int | None, files: dict[str, str], verification: dict) -> dict:
    """The deployment contract of an exported low-level policy (see the module docstring)."""
    cfg, source = _training_config(checkpoint)
    act, joints = cfg.actuator, aliengo.JOINT_NAMES
    layout, start = [], 0
    for name, size, units, meaning in OBSERVATION_LAYOUT:
        layout.append({"name": name, "start": start, "stop": start + size, "units": units, "meaning": meaning})
        start += size
    if start != POLICY_DIM:
        raise RuntimeError(f"OBSERVATION_LAYOUT covers {start} values, the policy observation has {POLICY_DIM}")
    return {
        "format": CONTRACT_FORMAT,
        "checkpoint": {"path": str(checkpoint.resolve()), "sha256": hashlib.sha256(checkpoint.read_bytes()).hexdigest(),
                       "iteration": iteration},
        "training_config": source,
        "files": files,
        "input": {"name": "obs", "shape": ["batch", POLICY_DIM], "dtype": "float32", "normalised_inside": True},
        "output": {"name": "actions", "shape": ["batch", aliengo.NUM_JOINTS], "dtype": "float32",
                   "clipped": False},
        "joint_order": list(joints),
        "foot_order": list(aliengo.FOOT_NAMES),
        "action": {"target": "q_target = q_nominal + action_scale * action (rad), per joint in joint_order",
                   "action_scale": act.action_scale},
        "nominal_q": dict(zip(joints, aliengo.NOMINAL_Q.tolist())),
        "pd": {"kp": act.kp, "kd": act.kd,
               "law": "tau = kp (q_target - q) - kd qd, clipped to the motor's torque-speed line: "
                      "[clip(T (-1 - qd/v0), -T, 0), clip(T (1 - qd/v0), 0, T)] with T = torque_limit, "
                      "v0 = no_load_speed",
               "units": "Nm/rad, Nm s/rad"},
        "torque_limit": dict(zip(joints, aliengo.TORQUE_LIMITS.tolist())),
        "no_load_speed": dict(zip(joints, aliengo.no_load_speeds(act.no_load_speed_scale).tolist())),
        "control_rate_hz": 1.0 / cfg.sim.control_dt,
        "observation": layout,
        "command_ranges": {"v_x": list(cfg.commands.v_x), "v_y": list(cfg.commands.v_y),
                           "w_z": list(cfg.commands.w_z)},
        "trained_with_randomization": dataclasses.asdict(cfg.randomization),
        "verification": verification,
    }


def export_low(checkpoint: str | os.PathLike, out_dir: str | os.PathLike, name: str = "policy") -> dict:
    """Write <name>.pt, <name>.onnx and <name>.json into out_dir; returns the contract."""
    checkpoint, out_dir = Path(checkpoint), Path(out_dir)
    if not checkpoint.is_file():
        raise FileNotFoundError(f"low-level checkpoint not found: {checkpoint}")
    if is_torchscript(checkpoint):
        raise ValueError(f"{checkpoint} is already a TorchScript export; export needs the rsl_rl checkpoint "
                         f"(model_<it>.pt)")
    ckpt = load_checkpoint(checkpoint, {"actor": POLICY_DIM}, map_location="cpu")
    actor = actor_from_state_dict(ckpt["actor_state_dict"], str(checkpoint), aliengo.NUM_JOINTS)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = {"torchscript": f"{name}.pt", "onnx": f"{name}.onnx"}
    # written and verified beside out_dir's files first, so a failed export leaves an earlier one as it was
    with tempfile.TemporaryDirectory(dir=out_dir, prefix=f".{name}.export.") as staging:
        staged = {kind: Path(staging) / file for kind, file in files.items()}
        export_torchscript(actor, staged["torchscript"])
        export_onnx(actor, staged["onnx"])
        verification = verify_exports(actor, staged["torchscript"], staged["onnx"])
        for kind, file in files.items():
            os.replace(staged[kind], out_dir / file)
    result = contract(checkpoint, ckpt.get("iter"), files, verification)
    write_json(out_dir / f"{name}.json", result)
    return result
