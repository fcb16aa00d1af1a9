"""Butterworth low-pass: coefficients and streaming output against scipy (reference only), step response,
and the gate filter holding its output over missed detections."""

import numpy as np
import pytest
import scipy.signal

from consjump.perception import GateEstimate, GateFilter, LowPassFilter, butter_lowpass


@pytest.mark.parametrize(("fc", "fs"), [(3.0, 30.0), (1.0, 90.0), (12.0, 30.0)])
def test_coefficients_match_scipy(fc, fs):
    b, a = butter_lowpass(3, fc, fs)
    b_ref, a_ref = scipy.signal.butter(3, fc, fs=fs)
    np.testing.assert_allclose(b, b_ref, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(a, a_ref, rtol=1e-10, atol=1e-14)


def test_streaming_equals_batch_and_lfilter():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(300, 5)).cumsum(axis=0)
    stream = LowPassFilter(3.0, 30.0, dim=5)
    y_stream = np.array([stream.step(v) for v in x])
    batch = LowPassFilter(3.0, 30.0, dim=5)
    y_batch = np.vstack([batch.run(x[:120]), batch.run(x[120:])])  # state carried across calls
    b, a = scipy.signal.butter(3, 3.0, fs=30.0)
    zi = scipy.signal.lfilter_zi(b, a)
    y_ref = np.column_stack([scipy.signal.lfilter(b, a, x[:, i], zi=zi * x[0, i])[0] for i in range(5)])
    np.testing.assert_allclose(y_stream, y_ref, atol=1e-10)
    np.testing.assert_allclose(y_batch, y_stream, atol=1e-12)


def test_step_response():
    f = LowPassFilter(3.0, 30.0, dim=1)
    y = np.array([f.step([0.0])[0] for _ in range(5)] + [f.step([1.0])[0] for _ in range(60)])
    assert np.all(y[:5] == 0.0)  # starts at rest at the first sample, no transient
    step = y[5:]
    assert step[0] < 0.1  # low-pass: no jump
    assert 1.05 < step.max() < 1.12  # 3rd-order Butterworth overshoots ~8 %
    assert abs(step[-1] - 1.0) < 1e-3
    rise = np.argmax(step >= 0.9)
    assert 2 <= rise <= 6  # ~0.1 s at fc = 3 Hz, 30 Hz


def test_gate_filter_holds_over_missed_detections():
    f = GateFilter(cutoff_hz=3.0, sample_rate_hz=30.0)
    assert f.update(GateEstimate(False, "no gate")) is None
    hit = GateEstimate(True, center=np.array([3.0, 0.1, 0.6]), l_in=0.65, l_out=0.85, confidence=1.0)
    np.testing.assert_allclose(f.update(hit), [3.0, 0.1, 0.6, 0.65, 0.85])
    held = f.update(GateEstimate(False, "occluded"))
    np.testing.assert_allclose(held, [3.0, 0.1, 0.6, 0.65, 0.85])
    with pytest.raises(TypeError, match="GateEstimate"):
        f.update(np.zeros(5))


def test_filter_argument_errors():
    with pytest.raises(ValueError, match="Nyquist"):
        LowPassFilter(20.0, 30.0, dim=1)
    with pytest.raises(ValueError, match="2 finite numbers"):
        LowPassFilter(3.0, 30.0, dim=2).step([1.0, np.nan])
