"""`consjump export-usd`: a rollout (or a freshly built scene) as a USD stage for usdview, Blender or Omniverse.

Stage: Z up, metersPerUnit 1, timeCodesPerSecond = the control rate, one time code per control step. Layout:
`/World/<group>_w<k>` (an Xform translated to the world's lane, as in the viewer) holds one Xform per link with
time-sampled `xformOp:translate` (double3) and `xformOp:orient` (quatf) equal to the rollout's body poses, the
link's shapes as UsdGeom prims under it (Cube scaled to the half extents, Sphere, Capsule and Cylinder along z),
and the gate bars as Cubes; `/World/Ground` is a static Plane.

Newton's ViewerUSD is not used: it needs a live Newton model and state rather than a rollout file, and it writes
a time sample for every shape every frame, static shapes included; here links carry the only per-frame samples,
shapes inherit them, and the gate gets samples only when a reset moves it.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from consjump.atomic import atomic_path
from consjump.rollout import Rollout, Shape, load_rollout

USD_SUFFIXES = (".usd", ".usda", ".usdc")


def _safe(name: str) -> str:
    from pxr import Tf

    return Tf.MakeValidIdentifier(name)


def _set_local_xform(prim, xform) -> None:
    from pxr import Gf, UsdGeom

    x = UsdGeom.Xformable(prim)
    x.AddTranslateOp().Set(Gf.Vec3d(*map(float, xform[:3])))
    q = xform[3:]
    x.AddOrientOp().Set(Gf.Quatf(float(q[3]), float(q[0]), float(q[1]), float(q[2])))


def _add_shape(stage, path: str, shape: Shape):
    """A Newton shape as a UsdGeom gprim with its local pose and display colour."""
    from pxr import Gf, UsdGeom, Vt

    size = shape.size
    if shape.type == "BOX":
        prim = UsdGeom.Cube.Define(stage, path)
        prim.CreateSizeAttr(2.0)
        _set_local_xform(prim.GetPrim(), shape.xform)
        UsdGeom.Xformable(prim).AddScaleOp().Set(Gf.Vec3f(*map(float, size)))
    elif shape.type == "SPHERE":
        prim = UsdGeom.Sphere.Define(stage, path)
        prim.CreateRadiusAttr(float(size[0]))
        _set_local_xform(prim.GetPrim(), shape.xform)
    elif shape.type in ("CAPSULE", "CYLINDER"):
        prim = (UsdGeom.Capsule if shape.type == "CAPSULE" else UsdGeom.Cylinder).Define(stage, path)
        prim.CreateRadiusAttr(float(size[0]))
        prim.CreateHeightAttr(2.0 * float(size[1]))
        prim.CreateAxisAttr(UsdGeom.Tokens.z)
        _set_local_xform(prim.GetPrim(), shape.xform)
    else:
        raise ValueError(f"shape {shape.name!r}: type {shape.type} has no USD export (BOX, SPHERE, CAPSULE, CYLINDER)")
    prim.CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(*map(float, shape.color[:3]))]))
    return prim


def _add_gate(stage, path: str, bars: np.ndarray) -> None:
    """Four bar Cubes; time samples only at steps where a reset moved the gate (held by two samples)."""
    from pxr import Gf, Usd, UsdGeom, Vt

    finite = np.isfinite(bars).all(axis=(1, 2))
    if not finite.any():
        return
    changes = [0] + [k for k in range(1, len(bars)) if not np.array_equal(bars[k], bars[k - 1], equal_nan=True)]
    for b, name in enumerate(("top", "bottom", "left", "right")):
        cube = UsdGeom.Cube.Define(stage, f"{path}/{name}")
        cube.CreateSizeAttr(2.0)
        cube.CreateDisplayColorAttr(Vt.Vec3fArray([Gf.Vec3f(0.16, 0.16, 0.19)]))
        xf = UsdGeom.Xformable(cube)
        translate, scale = xf.AddTranslateOp(), xf.AddScaleOp()
        vis = cube.CreateVisibilityAttr()

        def write(time_code, src: int) -> None:
            ok = bool(finite[src])
            translate.Set(Gf.Vec3d(*map(float, bars[src, b, :3])) if ok else Gf.Vec3d(0.0), time_code)
            scale.Set(Gf.Vec3f(*map(float, bars[src, b, 3:])) if ok else Gf.Vec3f(1e-6), time_code)
            vis.Set(UsdGeom.Tokens.inherited if ok else UsdGeom.Tokens.invisible, time_code)

        if len(changes) == 1:
            write(Usd.TimeCode.Default(), 0)
            continue
        for k in changes:
            if k > 0:
                write(Usd.TimeCode(k - 1), k - 1)  # hold the old gate up to the step before the reset
            write(Usd.TimeCode(k), k)


def check_usd_path(out: str | Path) -> Path:
    out = Path(out)
    if out.suffix not in USD_SUFFIXES:
        raise ValueError(f"{out}: USD output must end in {', '.join(USD_SUFFIXES)}")
    return out


def export_usd(rollout: Rollout, out: str | Path, spacing: float = 3.0) -> Path:
    """Write the stage atomically (a temporary file with the same suffix, then rename)."""
    from pxr import Gf, Sdf, Usd, UsdGeom

    out = check_usd_path(out)
    with atomic_path(out) as tmp:
        tmp.unlink()  # USD refuses to create a layer over an existing file
        stage = Usd.Stage.CreateNew(str(tmp))
        UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
        UsdGeom.SetStageMetersPerUnit(stage, 1.0)
        stage.SetTimeCodesPerSecond(1.0 / rollout.control_dt)
        stage.SetStartTimeCode(0)
        stage.SetEndTimeCode(rollout.num_steps - 1)
        root = UsdGeom.Xform.Define(stage, "/World")
        stage.SetDefaultPrim(root.GetPrim())
        root.GetPrim().SetCustomDataByKey("consjump:rollout_format", rollout.meta["format"])
        root.GetPrim().SetCustomDataByKey("consjump:rollout_version", rollout.meta["version"])
        ground = UsdGeom.Plane.Define(stage, "/World/Ground")
        ground.CreateAxisAttr(UsdGeom.Tokens.z)
        ground.CreateWidthAttr(100.0)
        ground.CreateLengthAttr(100.0)
        body_q = rollout["body_q"]
        lane = 0
        for group in rollout.policies:
            for w in group.worlds:
                wpath = f"/World/{_safe(group.name)}_w{w}"
                world = UsdGeom.Xform.Define(stage, wpath)
                world.AddTranslateOp().Set(Gf.Vec3d(0.0, lane * spacing, 0.0))
                world.GetPrim().SetCustomDataByKey("consjump:world", int(w))
                for b, body in enumerate(rollout.model.body_names):
                    link = UsdGeom.Xform.Define(stage, f"{wpath}/{_safe(body)}")
                    translate, orient = link.AddTranslateOp(), link.AddOrientOp()
                    for k in range(rollout.num_steps):
                        p, q = body_q[k, w, b, :3], body_q[k, w, b, 3:]
                        translate.Set(Gf.Vec3d(*map(float, p)), Usd.TimeCode(k))
                        orient.Set(Gf.Quatf(float(q[3]), float(q[0]), float(q[1]), float(q[2])), Usd.TimeCode(k))
                for si, shape in enumerate(rollout.model.shapes):
                    body = _safe(rollout.model.body_names[shape.body])
                    _add_shape(stage, f"{wpath}/{body}/{_safe(shape.name)}_{si}", shape)
                _add_gate(stage, f"{wpath}/Gate", rollout["gate_bars"][:, w])
                lane += 1
            lane += 1
        stage.GetRootLayer().Save()
        del stage
    layer = Sdf.Layer.Find(str(out))
    if layer is not None:
        layer.Reload()  # a stage of the old file opened in this process would keep showing stale data
    return out


def load_config_json(path: str | Path):
    """A LowLevelEnvConfig from a JSON file of {section: {field: value}} (e.g. a rollout's info.config)."""
    from consjump.config import LowLevelEnvConfig

    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: cannot read the config JSON: {e}") from e
    cfg = LowLevelEnvConfig()
    for section, fields in data.items():
        if not hasattr(cfg, section) or not isinstance(fields, dict):
            raise ValueError(f"{path}: unknown config section {section!r}")
        target = getattr(cfg, section)
        for name, value in fields.items():
            if not hasattr(target, name):
                raise ValueError(f"{path}: no field {name!r} in config section {section!r}")
            setattr(target, name, tuple(value) if isinstance(value, list) else value)
    return cfg


def scene_rollout(cfg, seed: int) -> Rollout:
    """A one-step rollout of the config's scene at reset (robots in their initial pose, gates placed)."""
    from consjump.envs.low_level import LowLevelEnv
    from consjump.record import place_random_gates, record_low_level, zero_policy

    env = LowLevelEnv(cfg)
    if cfg.gate.enabled:
        place_random_gates(env, seed)
    return record_low_level(env, {"scene": zero_policy(env.num_actions)}, 0)


def run_export(args: argparse.Namespace) -> int:
    from consjump.config import LowLevelEnvConfig, apply_overrides

    if args.scene:
        if len(args.inputs) not in (1, 2):
            raise ValueError("export-usd --scene takes [CONFIG.json] OUT.usd[a|c]")
        *config, out = args.inputs
        check_usd_path(out)
        cfg = load_config_json(config[0]) if config else LowLevelEnvConfig()
        cfg.sim.num_envs, cfg.sim.seed = args.num_worlds, args.seed
        cfg.gate.enabled = cfg.gate.enabled or args.gate
        apply_overrides(cfg, args.set)
        rollout = scene_rollout(cfg, args.seed)
    else:
        if len(args.inputs) != 2:
            raise ValueError("export-usd takes ROLLOUT OUT.usd[a|c]")
        rollout, out = load_rollout(args.inputs[0]), args.inputs[1]
    path = export_usd(rollout, out, spacing=args.spacing)
    print(f"wrote {path}: {rollout.num_worlds} worlds, {rollout.num_steps} time codes at "
          f"{1.0 / rollout.control_dt:g} per second")
    return 0
