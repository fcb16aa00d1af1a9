"""consjump.evaluation.clearance: the highest gate lower edge a run clears at the best-placed gate, against paths
whose answer is known in closed form, and the built-in jumps' figure (CPU, no external data)."""

import numpy as np
import pytest

from consjump.evaluation.clearance import PLANE_STEP_M, best_plane, cleared_edge, clip_clearance


def test_tent_path_is_cleared_by_its_apex_minus_the_slope_over_half_the_bar():
    # One point flies a tent z = h - s |x - xc| (piecewise linear, so the samples' segments are the path itself).
    h, s, xc, depth = 0.5, 0.8, 1.0, 0.06
    x = np.arange(0.0, 2.0 + 1e-9, 0.005)
    z = h - s * np.abs(x - xc)
    plane, edge, opening = best_plane(x[:, None], z[:, None], z[:, None] + 0.2, 0.5 * depth)
    assert plane == pytest.approx(xc, abs=PLANE_STEP_M / 2)
    assert edge == pytest.approx(h - s * depth / 2, abs=1e-9)
    assert opening == pytest.approx(0.2 + s * depth / 2, abs=1e-9)


def test_a_point_that_crosses_the_bar_between_two_samples_still_counts():
    # A trunk point at 0.5 m and a foot at 0.1 m move together along x in steps of 0.2 m, over three times the
    # bar's depth: without the segments between samples, a plane between two foot samples would see the trunk alone.
    x = np.arange(0.0, 4.0 + 1e-9, 0.2)
    points = np.stack([np.stack([x, 0 * x, np.full_like(x, 0.5)], -1), np.stack([x, 0 * x, np.full_like(x, 0.1)], -1)],
                      1)
    edge, opening = cleared_edge(points, np.zeros(2), points[:, 0], 0.06)
    assert edge == pytest.approx(0.1)
    assert opening == pytest.approx(0.4)


def test_radii_lower_the_edge_and_a_run_shorter_than_two_samples_clears_nothing():
    x = np.linspace(0.0, 1.0, 101)
    points = np.stack([x, 0 * x, np.full_like(x, 0.3)], -1)[:, None]
    edge, _ = cleared_edge(points, np.array([0.05]), points[:, 0], 0.06)
    assert edge == pytest.approx(0.25)
    assert cleared_edge(points[:1], np.array([0.05]), points[:1, 0], 0.06)[0] == -np.inf


def test_the_built_in_jumps_clear_the_highest_lower_edges_of_spec_gates(default_clips):
    # SPEC's gates have lower edges of 0.05 .. 0.40 m; the built-in jumps' reference must clear nearly all of them
    # (TRAINING.md, session 18: the first version's jumps cleared 0.23 / 0.29 m), and a pace clears only its steps.
    jumps = [c for c in default_clips.clips if "jump" in c.tags]
    assert len(jumps) == 2
    for clip in jumps:
        assert clip_clearance(clip)[0] >= 0.39, clip.name
    pace = next(c for c in default_clips.clips if c.name == "pace_1.2")
    assert clip_clearance(pace)[0] < 0.1


def test_motions_validate_prints_each_clips_cleared_edge(default_clips, tmp_path, capsys):
    from consjump.motions import cli

    clips = {c.name: c for c in default_clips.clips}
    for name in ("jump_2.2", "turn_left_1.5"):
        clips[name].save(tmp_path / f"{name}.npz")
    assert cli.main(["validate", str(tmp_path), "--clearance"]) == 0
    lines = capsys.readouterr().out.splitlines()  # Warp may print its kernel loads first
    head, jump_row, turn_row = (next(line for line in lines if line.startswith(start))
                                for start in ("clip ", "jump_2.2 ", "turn_left_1.5 "))
    assert "bar m  duty" in head

    def bar_cell(row):  # the bar column sits before the duty's four shares
        cells = row.split()
        return cells[next(i for i, cell in enumerate(cells) if cell.count("/") == 3) - 1]

    assert float(bar_cell(jump_row)) == pytest.approx(clip_clearance(clips["jump_2.2"])[0], abs=5e-4)
    assert bar_cell(turn_row) == "-"  # a turning run is not the straight run the analysis assumes
