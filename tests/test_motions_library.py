"""The synthesised default library, the cache, the CLI and the preview (CPU, no external data)."""

import numpy as np
import pytest
import torch

from consjump.motions import cli, synth
from consjump.motions.clip import feet_in_world
from consjump.motions.rotations import pitch_of
from consjump.motions.validate import (CONTACT_HEIGHT, G, airborne_share, contacts, flight_phases, validate_clip,
                                       violations)
from consjump.scenes import aliengo


def test_default_library_passes_validate_and_covers_the_spec(default_clips):
    reports = {c.name: validate_clip(c) for c in default_clips.clips}
    for name, r in reports.items():
        assert not violations(r), (name, violations(r))
        assert r["slip"] < 0.01 and r["penetration"] == 0.0 and r["limit_frames"] == 0
    by_tag = lambda t: [c for c in default_clips.clips if t in c.tags]  # noqa: E731
    pace_speeds = sorted(reports[c.name]["speed"] for c in by_tag("pace") if "turn" not in c.tags)
    assert len(pace_speeds) >= 3 and 0.3 <= pace_speeds[0] and pace_speeds[-1] <= 1.6
    assert any(1.4 <= reports[c.name]["speed"] <= 2.4 for c in by_tag("canter"))
    yaw = [reports[c.name]["yaw_rate"] for c in by_tag("turn")]
    assert max(yaw) == pytest.approx(1.5, abs=0.02) and min(yaw) == pytest.approx(-1.5, abs=0.02)
    for c in by_tag("jump"):
        assert c.weight == 6.0
        # Independent check of the planned flight: no stance foot, root z second difference equals -g.
        plan = next(p for p in synth.default_plans(0) if p.name == c.name)
        a, b = max(plan.flights(), key=lambda f: f[1] - f[0])
        assert 0.40 <= b - a <= 0.45
        inside = (c.times > a + 1e-6) & (c.times < b - 1e-6)
        z = c.root_pos[:, 2]
        acc = (z[2:] - 2 * z[1:-1] + z[:-2]) / c.frame_duration**2
        np.testing.assert_allclose(acc[inside[1:-1] & inside[2:] & inside[:-2]], -G, rtol=1e-6)
        durations, _ = flight_phases(c)
        assert 0.38 <= durations.max() <= 0.45
        assert (c.foot_pos_world[inside, :, 2] - aliengo.FOOT_RADIUS > 1e-4).all()
        assert contacts(c)[~inside].any(1).sum() > 0


def test_default_weights_in_sampling(default_clips):
    counts = torch.bincount(default_clips.sample_clips(100_000, torch.Generator().manual_seed(0)),
                            minlength=len(default_clips.clips)).double()
    w = default_clips.weights / default_clips.weights.sum()
    np.testing.assert_allclose((counts / 100_000).numpy(), w.numpy(), rtol=0.05, atol=0.002)
    jump = torch.tensor(["jump" in c.tags for c in default_clips.clips])
    pace = torch.tensor([c.tags == ("pace",) for c in default_clips.clips])
    ratio = (counts[jump].sum() / jump.sum()) / (counts[pace].sum() / pace.sum())
    assert ratio.item() == pytest.approx(6.0, rel=0.02)


def test_airborne_share_is_what_the_sampler_draws(default_clips, capsys):
    """`motions list`'s weighted airborne share against a Monte Carlo draw of the library's own sampler, whose
    states' feet are placed in the world and tested for contact as validate.contacts does (the two differ by the
    sampler's interpolation between frames, about 0.4 points here)."""
    n = 200_000
    gen = torch.Generator().manual_seed(0)
    clip = default_clips.sample_clips(n, gen)
    f = default_clips.frames_at(clip, torch.rand(n, generator=gen, dtype=torch.float64) * default_clips.duration[clip])
    feet = feet_in_world(f["root_pos"].numpy(), f["root_quat"].numpy(), f["foot_pos_base"].numpy().reshape(n, 4, 3))
    drawn = (feet[..., 2] - aliengo.FOOT_RADIUS >= CONTACT_HEIGHT).all(1).mean()
    shares = np.array([airborne_share(c) for c in default_clips.clips])
    weighted = float(default_clips.probabilities.numpy() @ shares)
    assert 0.05 < weighted < 0.5  # the jumps and bounds fly, the paces do not
    assert weighted == pytest.approx(drawn, abs=0.01)  # unweighted clips would give 8.4%
    assert cli.main(["list"]) == 0
    assert f"{weighted:.1%} of the reference frames have all four feet off the ground" in capsys.readouterr().out


@pytest.mark.parametrize("speed", [2.0, 2.4])
def test_a_leap_repeats_ballistic_flights_of_the_planned_length(speed):
    """synth.leap_plan against its own schedule: every cycle flies `flight` s with the base on the parabola of g
    from `height` back to `height`, pitched as planned at take-off and landing, front pair down first, no foot near
    the ground in flight, and the clip passes validate (slip, penetration, joint limits, g)."""
    flight, height = 0.44, 0.44
    plan = synth.leap_plan("leap", speed, flight, cycles=4, height=height, lift=0.08, tuck=0.16, pitch_off=-0.3,
                           pitch_land=0.3)
    clip = synth.synthesize([plan])[0]
    assert not violations(validate_clip(clip))
    period = 0.30 * 1.8 / speed + flight
    flights = plan.flights()
    np.testing.assert_allclose(flights[:, 1] - flights[:, 0], flight)
    np.testing.assert_allclose(np.diff(flights[:, 0]), period)
    z = clip.root_pos[:, 2]
    for a, b in flights[(flights[:, 0] >= 0) & (flights[:, 1] <= plan.duration)]:
        inside = (clip.times > a + 1e-6) & (clip.times < b - 1e-6)
        tau = clip.times[inside] - a
        np.testing.assert_allclose(z[inside], height + 0.5 * G * flight * tau - 0.5 * G * tau**2, atol=1e-9)
        assert (clip.foot_pos_world[inside, :, 2] - aliengo.FOOT_RADIUS > CONTACT_HEIGHT).all()
        _, quat = plan.base(np.array([a, b]))
        np.testing.assert_allclose(pitch_of(quat), [-0.3, 0.3], atol=1e-9)  # nose up at take-off, down at landing
    front, rear = plan.stances[0], plan.stances[2]
    assert (front[:, 0] < rear[:, 0]).all() and (front[:, 1] < rear[:, 1]).all()
    assert np.diff(clip.root_pos[:, 0]) == pytest.approx(speed * clip.frame_duration)


def test_synthesis_is_reproducible_and_seeded():
    a = synth.synthesize(synth.default_plans(3)[:2])
    b = synth.synthesize(synth.default_plans(3)[:2])
    c = synth.synthesize(synth.default_plans(4)[:2])
    np.testing.assert_array_equal(a[0].joint_q, b[0].joint_q)
    assert a[0].num_frames != c[0].num_frames or not np.allclose(a[0].joint_q, c[0].joint_q)


def test_cli_validate_synth_import_preview(tmp_path, monkeypatch, capsys, default_clips):
    monkeypatch.setenv("CONSJUMP_CACHE", str(tmp_path / "cache"))
    assert cli.main(["synth", "--out", str(tmp_path / "lib"), "--seed", "0"]) == 0
    assert cli.main(["validate", str(tmp_path / "lib")]) == 0
    out = capsys.readouterr().out
    assert "jump_2.2" in out and "FAIL" not in out
    bad = default_clips.clips[0]
    q = bad.joint_q.copy()
    q[3, 2] = aliengo.JOINT_UPPER[2] + 0.3
    type(bad)("bad", bad.frame_duration, bad.root_pos, bad.root_quat, q).save(tmp_path / "bad" / "bad.npz")
    assert cli.main(["validate", str(tmp_path / "bad")]) == 1
    assert "joint limits exceeded in 1 frames" in capsys.readouterr().out
    assert cli.main(["preview", str(tmp_path / "lib"), "--clip", "jump_1.8", "--out", str(tmp_path / "j.png")]) == 0
    import cv2

    img = cv2.imread(str(tmp_path / "j.png"))
    assert img is not None and img.shape[0] > 500
    assert cli.main(["list", str(tmp_path / "nothing_here")]) == 2
