"""benchmarks/reference_flight_pay.py and reference_jumps_only.py, on a clip whose answers are known."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from consjump import kinematics
from consjump.motions.clip import MotionClip
from consjump.motions.validate import flight_phases
from consjump.scenes import aliengo


def _benchmark(name: str):
    """A benchmarks/ script as a module (the folder is not a package)."""
    path = Path(__file__).resolve().parents[1] / "benchmarks" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


reference_flight_pay = _benchmark("reference_flight_pay")
reference_jumps_only = _benchmark("reference_jumps_only")


def hop_clip(speed: float, lift: float, n: int = 40, dt: float = 0.02) -> MotionClip:
    """Level base in the nominal pose at `speed` m/s; feet on the ground for the first half of the frames, all four
    `lift` m up for the second half."""
    stand = aliengo.FOOT_RADIUS - kinematics.foot_positions_base(aliengo.NOMINAL_Q[None])[0, :, 2].mean()
    t = np.arange(n) * dt
    z = np.where(np.arange(n) < n // 2, stand, stand + lift)
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    return MotionClip("hop", dt, np.stack([speed * t, 0 * t, z], -1), quat, np.tile(aliengo.NOMINAL_Q, (n, 1)))


@pytest.mark.parametrize("speed, ramp_share", [(2.4, 1.0), (1.6, 0.5), (1.0, 0.0)])
def test_flight_pay_is_weight_times_ramp_times_airborne_foot_heights(speed, ramp_share):
    v_x, airborne, pay = reference_flight_pay.flight_pay(hop_clip(speed, lift=0.1), 2.4, (1.2, 2.0))
    assert v_x == pytest.approx(speed)
    assert airborne == pytest.approx(0.5)
    # half the frames airborne, four feet 0.1 m up each, weight 2.4, ramp (v - 1.2) / 0.8 clipped to [0, 1]
    assert pay == pytest.approx(2.4 * ramp_share * 0.5 * 4 * 0.1, abs=1e-9)


def test_a_jump_is_cut_to_its_flight_and_the_margin_either_side():
    clip = hop_clip(2.0, lift=0.1)  # frames 20 .. 39 airborne
    frames = reference_jumps_only.jump_window(clip, margin=0.1)  # 5 frames of 0.02 s; the clip ends in flight
    assert (frames.start, frames.stop) == (15, 40)
    short = reference_jumps_only.cut(clip, frames)
    assert short.num_frames == 25 and np.array_equal(short.root_pos, clip.root_pos[15:40])
    assert short.meta["cut_frames"] == [15, 40] and short.name == clip.name
    with pytest.raises(ValueError, match="hop: no frame with every foot off the ground"):
        reference_jumps_only.jump_window(hop_clip(2.0, lift=0.0), margin=0.1)


def test_a_bound_becomes_a_running_jump_at_its_speed():
    bound = hop_clip(2.0, lift=0.0)
    bound.meta["speed"] = 2.0
    leap = reference_jumps_only.leap(bound, flight=0.4)
    assert leap.name == "leap_2.0" and "jump" in leap.tags
    assert (leap.root_pos[-1, 0] - leap.root_pos[0, 0]) / leap.duration == pytest.approx(2.0, rel=1e-6)
    durations, _ = flight_phases(leap)
    assert durations.max() == pytest.approx(0.4, abs=leap.frame_duration)
