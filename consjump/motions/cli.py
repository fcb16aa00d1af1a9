"""`consjump motions list|validate|synth|retarget|import|preview` (also `python -m consjump.motions ...`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from consjump.evaluation.clearance import BAR_DEPTH_M, clip_clearance
from consjump.motions import synth
from consjump.motions.clip import MotionFormatError
from consjump.motions.importers import MOTION_IMITATION_LEG_ORDER, import_file
from consjump.motions.library import MotionLibrary, load_clips
from consjump.motions.preview import preview_png, preview_rollout
from consjump.motions.retarget import FRAME_DURATION, retarget_file
from consjump.motions.validate import airborne_share, format_table, validate_clip, violations

STRAIGHT_YAW_RATE = 0.5  # rad/s: the dog's jumps turn at up to 0.39, the built-in turns at 1.0 and 1.5


def _list(args) -> int:
    library = MotionLibrary(load_clips(args.path, args.seed))
    drawn = library.probabilities.numpy()  # what MotionLibrary.sample_clips draws each clip with
    airborne = np.array([airborne_share(c) for c in library.clips])
    for c, p, a in zip(library.clips, drawn, airborne):
        print(f"{c.name:<18}{','.join(c.tags):<14}weight {c.weight:<5g}drawn {p:6.1%}  airborne {a:6.1%}"
              f"{c.num_frames:>6} frames {c.duration:6.2f} s  {c.source}")
    print(f"with each clip weighted as the AMP sampler draws it, {drawn @ airborne:.1%} of the reference frames "
          f"have all four feet off the ground")
    return 0


def _validate(args) -> int:
    clips = load_clips(args.path, args.seed)
    reports = [validate_clip(c) for c in clips]
    if args.clearance:  # the analysis takes a run as straight: turning clips get none
        for c, r in zip(clips, reports):
            r["bar_cleared"] = clip_clearance(c)[0] if abs(r["yaw_rate"]) <= STRAIGHT_YAW_RATE else float("nan")
    print(format_table(reports))
    return 1 if any(violations(r) for r in reports) else 0


def _synth(args) -> int:
    clips = synth.synthesize(synth.default_plans(args.seed))
    for c in clips:
        print(c.save(Path(args.out) / f"{c.name}.npz"))
    return 0


def _retarget(args) -> int:
    clip = retarget_file(args.keypoints, name=args.name, frame_duration=args.frame_duration, start=args.start,
                         end=args.end, scale=args.scale, weight=args.weight,
                         tags=args.tags.split(",") if args.tags else None)
    out = Path(args.out)
    print(clip.save(out / f"{clip.name}.npz" if out.suffix != ".npz" else out))
    print(format_table([validate_clip(clip)]))
    return 0


def _import(args) -> int:
    for f in args.files:
        clip = import_file(f, args.format, tuple(args.leg_order.split(",")), strict=args.strict)
        print(clip.save(Path(args.out) / f"{clip.name}.npz"))
    return 0


def _preview(args) -> int:
    clips = load_clips(args.path, args.seed)
    if args.clip:
        clips = [c for c in clips if c.name == args.clip]
        if not clips:
            raise SystemExit(f"no clip named {args.clip!r} in {args.path or 'the built-in library'}")
    out = Path(args.out)
    single = len(clips) == 1 and out.suffix in (".png", ".npz")  # --out names the file, else a folder
    rollout = out.suffix == ".npz" if single else args.rollout
    for c in clips:
        target = out if single else out / f"{c.name}{'.rollout.npz' if rollout else '.png'}"
        print((preview_rollout if rollout else preview_png)(c, target))
    return 0


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register `motions` on an argparse subparsers object; the handler is set as `func`."""
    p = subparsers.add_parser("motions", help="reference motion library: list, validate, synth, retarget, import")
    sub = p.add_subparsers(dest="motions_cmd", required=True)
    lib_help = "clip file or folder (default: the built-in synthesised library)"
    for name, fn, hlp in (("list", _list, "list clips"),
                          ("validate", _validate, "per-clip kinematic checks; exit 1 on a violation")):
        s = sub.add_parser(name, help=hlp)
        s.add_argument("path", nargs="?", help=lib_help)
        s.add_argument("--seed", type=int, default=0, help="seed of the built-in library")
        s.set_defaults(func=fn)
        if name == "validate":
            s.add_argument("--clearance", action="store_true",
                           help="also the highest gate lower edge (m) each clip clears at the best-placed gate, bar "
                                f"depth {BAR_DEPTH_M} m (consjump.evaluation.clearance); '-' for clips turning "
                                f"faster than {STRAIGHT_YAW_RATE} rad/s")
    s = sub.add_parser("synth", help="write the built-in library as .npz files")
    s.add_argument("--out", required=True)
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(func=_synth)
    s = sub.add_parser("retarget", help="retarget dog keypoints (27 x xyz, y up) to Aliengo by IK")
    s.add_argument("keypoints")
    s.add_argument("--out", required=True, help="folder or .npz file")
    s.add_argument("--name")
    s.add_argument("--start", type=int, default=0, help="first frame")
    s.add_argument("--end", type=int, default=None, help="frame after the last")
    s.add_argument("--scale", type=float, default=None, help="dog-to-robot scale (default: from heights)")
    s.add_argument("--frame-duration", type=float, default=FRAME_DURATION)
    s.add_argument("--weight", type=float, default=1.0)
    s.add_argument("--tags", help="comma separated (default: from the name)")
    s.set_defaults(func=_retarget)
    s = sub.add_parser("import", help="convert AMP_for_hardware (61) / motion_imitation (19) text files to .npz")
    s.add_argument("files", nargs="+")
    s.add_argument("--out", required=True)
    s.add_argument("--format", choices=("auto", "amp61", "mi19"), default="auto")
    s.add_argument("--leg-order", default=",".join(MOTION_IMITATION_LEG_ORDER), help="leg order of 19-column files")
    s.add_argument("--strict", action="store_true", help="reject quaternion sign flips instead of repairing them")
    s.set_defaults(func=_import)
    s = sub.add_parser("preview", help="a rollout file for `consjump view`, or a PNG of foot paths and joint angles")
    s.add_argument("path", nargs="?", help=lib_help)
    s.add_argument("--clip", help="clip name (default: every clip)")
    s.add_argument("--out", required=True, help="X.rollout.npz or X.png for one clip, else a folder")
    s.add_argument("--rollout", action="store_true", help="with a folder: write rollout files instead of PNGs")
    s.add_argument("--seed", type=int, default=0)
    s.set_defaults(func=_preview)
    return p


def run(args) -> int:
    try:
        return args.func(args)
    except (MotionFormatError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m consjump.motions")
    add_parser(parser.add_subparsers(dest="cmd", required=True))
    return run(parser.parse_args(["motions", *(sys.argv[1:] if argv is None else argv)]))
