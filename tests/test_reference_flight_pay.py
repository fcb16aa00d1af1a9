"""benchmarks/reference_flight_pay.py: the flight term a clip would earn, against a clip whose answer is known."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from consjump import kinematics
from consjump.motions.clip import MotionClip
from consjump.scenes import aliengo

_SPEC = importlib.util.spec_from_file_location(
    "reference_flight_pay", Path(__file__).resolve().parents[1] / "benchmarks" / "reference_flight_pay.py")
reference_flight_pay = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(reference_flight_pay)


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
