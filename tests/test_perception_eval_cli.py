"""Evaluation report, benchmark and the detect / eval-perception subcommands on a tiny grid."""

import argparse
import json

import cv2
import numpy as np
import pytest

from consjump.perception import Camera, CameraIntrinsics, GateGeometry, SensorNoise, render_gate
from consjump.perception.benchmark import benchmark_detector
from consjump.perception.cli import add_parsers
from consjump.perception.evaluation import EvalConfig, run_evaluation, write_report
from consjump.perception.image_io import write_png


def _run(argv):
    parser = argparse.ArgumentParser()
    add_parsers(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


def test_evaluation_report(tmp_path):
    config = EvalConfig(distances=(2.0, 4.0), yaws_deg=(0.0, 30.0), sizes=(0.85,), trials=1)
    results = run_evaluation(config)
    assert results["frames"] == 4 and results["detection_rate"] == 1.0
    assert [r["distance"] for r in results["by_distance"]] == [2.0, 4.0]
    assert all(r["center_err_mean_abs_mm"] < 10.0 for r in results["by_distance"])
    paths = write_report(results, tmp_path)
    assert json.loads((tmp_path / "results.json").read_text())["frames"] == 4
    for p in paths[1:]:
        assert cv2.imread(str(p)).shape[0] > 100
    with pytest.raises(ValueError, match="renderer"):
        EvalConfig(renderer="blender")


def test_benchmark_reports_ms_per_frame():
    result = benchmark_detector(repeats=1)
    assert result["frames"] == 4 and 0.0 < result["ms_median"] < 1000.0


def test_detect_cli_writes_estimate(tmp_path, capsys):
    intr = CameraIntrinsics.d435i()
    camera = Camera.looking_along(intr, (-2.5, 0.0, 0.45))
    rgb, depth = render_gate(camera, GateGeometry((0.0, 0.0, 0.6), 0.85, 0.65), noise=SensorNoise(),
                             rng=np.random.default_rng(0))
    write_png(tmp_path / "rgb.png", rgb)
    cv2.imwrite(str(tmp_path / "depth.png"), np.rint(depth * 1000).astype(np.uint16))
    (tmp_path / "intr.json").write_text(json.dumps(intr.to_dict()))
    out = tmp_path / "est.json"
    argv = ["detect", str(tmp_path / "rgb.png"), str(tmp_path / "depth.png"), "--intrinsics",
            str(tmp_path / "intr.json"), "--json", str(out)]
    assert _run(argv) == 0
    est = json.loads(out.read_text())
    assert est["detected"] and abs(est["center"][2] - 2.5) < 0.01 and abs(est["l_out"] - 0.85) < 0.01
    (tmp_path / "bad.json").write_text('{"width": 640}')
    assert _run(argv[:3] + ["--intrinsics", str(tmp_path / "bad.json")]) == 2
    assert "missing" in capsys.readouterr().err


def test_eval_cli(tmp_path, capsys):
    argv = ["eval-perception", "--out", str(tmp_path), "--distances", "3", "--yaws", "0", "--sizes", "0.85",
            "--trials", "1"]
    assert _run(argv) == 0
    assert "detection rate 1.000" in capsys.readouterr().out
    assert (tmp_path / "perception_vs_distance.png").is_file()
