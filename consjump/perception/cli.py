"""Perception subcommands for the `consjump` CLI: `detect` (one RGB-D frame from disk) and `eval-perception`
(simulated approaches, benchmark). The main CLI mounts them with add_parsers(subparsers)."""

from __future__ import annotations

import argparse
import json
import sys

from consjump.perception.evaluation import RENDERERS, EvalConfig


def _cmd_detect(args) -> int:
    from consjump.atomic import write_json  # noqa: PLC0415
    from consjump.perception.camera import Camera, CameraIntrinsics  # noqa: PLC0415
    from consjump.perception.detector import GateDetector  # noqa: PLC0415
    from consjump.perception.image_io import load_depth, load_intrinsics, load_rgb  # noqa: PLC0415

    try:
        rgb, depth = load_rgb(args.rgb), load_depth(args.depth)
        h, w = rgb.shape[:2]
        intr = load_intrinsics(args.intrinsics) if args.intrinsics else CameraIntrinsics.d435i(w, h)
        estimate = GateDetector(dark_threshold=args.dark_threshold).detect(rgb, depth, Camera(intr))
    except (FileNotFoundError, ValueError) as e:
        print(f"consjump detect: error: {e}", file=sys.stderr)
        return 2
    result = {"frame": "camera (OpenCV optical: x right, y down, z forward) [m]", **estimate.to_dict()}
    if args.json:
        write_json(args.json, result)
    print(json.dumps(result, indent=2))
    return 0 if estimate.detected else 1


def _cmd_eval(args) -> int:
    from consjump.perception.benchmark import benchmark_detector, benchmark_newton_camera  # noqa: PLC0415
    from consjump.perception.evaluation import run_evaluation, write_report  # noqa: PLC0415

    config = EvalConfig(
        distances=tuple(args.distances), yaws_deg=tuple(args.yaws), sizes=tuple(args.sizes), trials=args.trials,
        renderer=args.renderer, width=args.width, height=args.height, seed=args.seed,
    )
    results = run_evaluation(config)
    if args.benchmark:
        results["benchmark"] = {"detector": benchmark_detector(),
                                "newton_camera": benchmark_newton_camera(width=args.width, height=args.height)}
    paths = write_report(results, args.out)
    print(f"{results['frames']} frames ({config.renderer} renderer), detection rate {results['detection_rate']:.3f}, "
          f"detector {results['detect_ms_median']:.1f} ms/frame (median)")
    print(f"{'distance':>8} {'rate':>5} {'centre':>8} {'l_in':>8} {'l_out':>8}   (mean |error| mm)")
    for row in results["by_distance"]:
        def mm(key):
            return "-" if row[key] is None else f"{row[key]:.2f}"

        print(f"{row['distance']:>8g} {row['detection_rate']:>5.2f} {mm('center_err_mean_abs_mm'):>8} "
              f"{mm('l_in_err_mean_abs_mm'):>8} {mm('l_out_err_mean_abs_mm'):>8}")
    if args.benchmark:
        b = results["benchmark"]
        print(f"benchmark: detector {b['detector']['ms_median']:.1f} ms/frame, Newton camera "
              f"{b['newton_camera']['ms_median']:.1f} ms/frame on {b['newton_camera']['device']}")
    for p in paths:
        print("wrote", p)
    return 0


def add_parsers(subparsers) -> None:
    """Register `detect` and `eval-perception` on an argparse subparsers object."""
    add_detect_parser(subparsers)
    add_eval_parser(subparsers, "eval-perception")


def add_detect_parser(subparsers) -> None:
    p = subparsers.add_parser("detect", help="detect the gate in one RGB-D frame (prints the estimate as JSON)")
    p.add_argument("rgb", help="colour image (PNG/JPEG)")
    p.add_argument("depth", help="aligned depth: .npy float metres or 16-bit PNG millimetres")
    p.add_argument("--intrinsics", help="JSON with width, height, fx, fy, cx, cy[, distortion k1 k2 p1 p2 k3]; "
                                        "default: D435i colour intrinsics scaled to the image")
    p.add_argument("--json", metavar="OUT", help="also write the estimate to this file")
    p.add_argument("--dark-threshold", type=int, default=70, help="grey level below which a pixel is gate")
    p.set_defaults(func=_cmd_detect)


def add_eval_parser(subparsers, name: str) -> None:
    defaults = EvalConfig()
    p = subparsers.add_parser(name, help="detector accuracy on simulated approaches (JSON + plots)")
    p.add_argument("--out", default="runs/perception_eval", help="output directory")
    p.add_argument("--renderer", choices=RENDERERS, default=defaults.renderer)
    p.add_argument("--distances", type=float, nargs="+", default=list(defaults.distances))
    p.add_argument("--yaws", type=float, nargs="+", default=list(defaults.yaws_deg), help="gate yaw [deg]")
    p.add_argument("--sizes", type=float, nargs="+", default=list(defaults.sizes), help="l_out [m]")
    p.add_argument("--trials", type=int, default=defaults.trials)
    p.add_argument("--width", type=int, default=defaults.width)
    p.add_argument("--height", type=int, default=defaults.height)
    p.add_argument("--seed", type=int, default=defaults.seed)
    p.add_argument("--benchmark", action="store_true", help="also time the detector and the Newton camera")
    p.set_defaults(func=_cmd_eval)


def main(argv: list[str] | None = None) -> int:
    """Run the perception subcommands on their own (python -m consjump.perception.cli)."""
    parser = argparse.ArgumentParser(prog="consjump-perception", description=__doc__)
    add_parsers(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    raise SystemExit(main())
