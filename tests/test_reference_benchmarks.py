"""benchmarks/reference_flight_pay.py, reference_jumps_only.py and jump_limit.py, on inputs whose answers are known."""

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
jump_limit = _benchmark("jump_limit")


def hop_clip(speed: float, lift: float, n: int = 40, dt: float = 0.02) -> MotionClip:
    """Level base in the nominal pose at `speed` m/s; feet on the ground for the first half of the frames, all four
    `lift` m up for the second half."""
    stand = aliengo.FOOT_RADIUS - kinematics.foot_positions_base(aliengo.NOMINAL_Q[None])[0, :, 2].mean()
    t = np.arange(n) * dt
    z = np.where(np.arange(n) < n // 2, stand, stand + lift)
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    return MotionClip("hop", dt, np.stack([speed * t, 0 * t, z], -1), quat, np.tile(aliengo.NOMINAL_Q, (n, 1)))


@pytest.mark.parametrize("speed, ramp_share", [(2.4, 1.0), (1.6, 0.5), (1.0, 0.0)])
def test_flight_pay_is_ramp_times_airborne_foot_and_base_heights(speed, ramp_share):
    clip = hop_clip(speed, lift=0.1)
    flight_z = clip.root_pos[-1, 2]
    for floor, above in [(0.0, flight_z), (flight_z - 0.04, 0.04), (flight_z + 0.01, 0.0)]:
        v_x, airborne, feet, base = reference_flight_pay.flight_pay(clip, 2.4, (1.2, 2.0), floor)
        assert v_x == pytest.approx(speed)
        assert airborne == pytest.approx(0.5)
        # half the frames airborne, four feet 0.1 m up each, weight 2.4, ramp (v - 1.2) / 0.8 clipped to [0, 1]
        assert feet == pytest.approx(2.4 * ramp_share * 0.5 * 4 * 0.1, abs=1e-9)
        # the base term at unit weight: the airborne half of the frames, the base `above` m over the floor
        assert base == pytest.approx(ramp_share * 0.5 * above, abs=1e-9)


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


def flight_log(flights: list[tuple[int, int]], steps: int, reset_at: int | None = None):
    """One world's airborne, feet-down, base x / z and alive columns: airborne on [take-off, touchdown) of each
    flight, feet down elsewhere, the base at 1 m/s and 0.30 m on the ground, 0.30 m + 0.01 m per airborne step into
    the flight; alive until reset_at."""
    air = np.zeros((steps, 1), bool)
    z = np.full((steps, 1), 0.30)
    for t0, t1 in flights:
        air[t0:t1] = True
        z[t0:t1, 0] += 0.01 * np.arange(1, t1 - t0 + 1)
    alive = np.ones((steps, 1), bool)
    if reset_at is not None:
        alive[reset_at:] = False
    x = (np.arange(steps) * 0.02)[:, None]
    return air, ~air, x, z, alive


def test_the_longest_landed_flight_is_found_and_one_ending_in_a_reset_is_not():
    steps = 100
    air, feet, x, z, alive = flight_log([(12, 17), (30, 38), (60, 80)], steps, reset_at=90)
    duration, rise, speed, settled, series = jump_limit.landed_flights(air, feet, x, z, alive, 0.02, start=10)
    # the 20-step flight ends 10 steps before the reset, inside LANDED_STEPS (15): the 8-step one is the best
    assert series[0] == [(30, 38)] and settled[0] == 38 + jump_limit.LANDED_STEPS
    assert duration[0] == pytest.approx(8 * 0.02) and rise[0] == pytest.approx(0.08) and speed[0] == pytest.approx(1.0)


def test_a_series_of_leaps_keeps_the_longest_shortest_flight_with_short_stances():
    steps = 120
    #           5 steps   8 steps  stance 4  10 steps  stance 20  12 steps
    flights = [(12, 17), (30, 38), (42, 52), (72, 84)]
    air, feet, x, z, alive = flight_log(flights, steps)
    two = jump_limit.landed_flights(air, feet, x, z, alive, 0.02, 10, leaps=2, max_stance_steps=5)
    assert two[4][0] == [(30, 38), (42, 52)] and two[0][0] == pytest.approx(8 * 0.02)
    assert two[1][0] == pytest.approx(0.08)  # the smaller of the two rises
    # a longer stance allowed: (42, 52) then (72, 84) has the longer shortest flight
    loose = jump_limit.landed_flights(air, feet, x, z, alive, 0.02, 10, leaps=2, max_stance_steps=20)
    assert loose[4][0] == [(42, 52), (72, 84)] and loose[0][0] == pytest.approx(10 * 0.02)
    three = jump_limit.landed_flights(air, feet, x, z, alive, 0.02, 10, leaps=3, max_stance_steps=5)
    assert three[4][0] == [] and three[0][0] == 0 and three[3][0] == -1


def test_a_schedule_of_three_leaps_plays_its_knots_three_times_then_holds_the_last():
    knots = 3
    params = np.arange((knots + 1) * jump_limit.TARGETS, dtype=np.float64).reshape(1, knots + 1, -1)
    actions = jump_limit.schedule_actions(params, cycles=3)
    per_knot = [jump_limit.STEPS_PER_KNOT] * knots * 3 + [jump_limit.HOLD_STEPS]
    assert actions.shape == (sum(per_knot), 1, aliengo.NUM_JOINTS)
    knot_of_step = np.repeat(list(range(knots)) * 3 + [knots], per_knot)
    fl_thigh, rr_calf = 1, aliengo.NUM_JOINTS - 1  # joints leg by leg (FL, FR, RL, RR), each hip, thigh, calf
    assert np.array_equal(actions[:, 0, fl_thigh], params[0, knot_of_step, 0])  # front thigh
    assert np.array_equal(actions[:, 0, rr_calf], params[0, knot_of_step, 3])  # rear calf
    assert np.array_equal(actions[:, 0, 0], np.zeros(len(knot_of_step)))  # hips at nominal
    one_cycle_steps = knots * jump_limit.STEPS_PER_KNOT + jump_limit.HOLD_STEPS
    assert np.array_equal(jump_limit.schedule_actions(params), actions[-one_cycle_steps:])  # its last cycle + hold
