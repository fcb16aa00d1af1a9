"""Streaming 3rd-order Butterworth low-pass (SPEC: smooths [p_G, l_G] before it enters o_H), in plain numpy
so that the runtime needs no scipy. Coefficients and the start-up state follow scipy.signal.butter /
lfilter_zi, so a stream of update() calls equals lfilter over the whole batch."""

from __future__ import annotations

import math

import numpy as np

from consjump.perception.detector import GateEstimate


def butter_lowpass(order: int, cutoff_hz: float, sample_rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Digital Butterworth (b, a) by the bilinear transform with a pre-warped cutoff."""
    if not (isinstance(order, int) and order >= 1):
        raise ValueError(f"order must be a positive integer, got {order!r}")
    if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0.0):
        raise ValueError(f"sample_rate_hz must be positive, got {sample_rate_hz}")
    if not (math.isfinite(cutoff_hz) and 0.0 < cutoff_hz < 0.5 * sample_rate_hz):
        raise ValueError(f"cutoff_hz must be in (0, {0.5 * sample_rate_hz}) (Nyquist), got {cutoff_hz}")
    k = np.arange(1, order + 1)
    analog_poles = np.exp(1j * np.pi * (2 * k + order - 1) / (2 * order))
    fs2 = 2.0 * sample_rate_hz
    warped = fs2 * math.tan(math.pi * cutoff_hz / sample_rate_hz)
    poles = warped * analog_poles
    z_poles = (fs2 + poles) / (fs2 - poles)
    gain = np.real(warped**order / np.prod(fs2 - poles))
    b = gain * np.real(np.poly(-np.ones(order)))
    a = np.real(np.poly(z_poles))
    return b, a


def steady_state(b: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Filter state per unit input at rest (scipy.signal.lfilter_zi): a first sample then causes no transient."""
    n = len(a) - 1
    companion = np.zeros((n, n))
    companion[0] = -a[1:] / a[0]
    companion[1:, :-1] = np.eye(n - 1)
    return np.linalg.solve(np.eye(n) - companion.T, b[1:] - a[1:] * b[0])


class LowPassFilter:
    """Vector low-pass that keeps its state between calls (direct form II transposed, like lfilter).

    The first sample initialises the state to rest at that value, so the output starts where the signal
    is instead of ramping up from zero."""

    def __init__(self, cutoff_hz: float, sample_rate_hz: float, dim: int, order: int = 3):
        if not (isinstance(dim, int) and dim >= 1):
            raise ValueError(f"dim must be a positive integer, got {dim!r}")
        self.b, self.a = butter_lowpass(order, cutoff_hz, sample_rate_hz)
        self.dim = dim
        self._zi_unit = steady_state(self.b, self.a)
        self._state: np.ndarray | None = None

    @property
    def initialized(self) -> bool:
        return self._state is not None

    def reset(self) -> None:
        self._state = None

    def step(self, x) -> np.ndarray:
        """Filter one sample (dim,) and return the output (dim,)."""
        x = np.asarray(x, dtype=np.float64).reshape(-1)
        if x.shape != (self.dim,) or not np.all(np.isfinite(x)):
            raise ValueError(f"filter input must be {self.dim} finite numbers, got {x.tolist()}")
        if self._state is None:
            self._state = np.outer(self._zi_unit, x)
        z = self._state
        y = self.b[0] * x + z[0]
        z[:-1] = z[1:] + np.outer(self.b[1:-1], x) - np.outer(self.a[1:-1], y)
        z[-1] = self.b[-1] * x - self.a[-1] * y
        return y

    def run(self, xs) -> np.ndarray:
        """Filter a batch (T, dim) continuing from the current state; same as T calls of step()."""
        xs = np.asarray(xs, dtype=np.float64).reshape(-1, self.dim)
        return np.array([self.step(x) for x in xs]).reshape(-1, self.dim)


class GateFilter:
    """Low-pass over [p_G (3), l_in, l_out] fed by detector estimates at camera rate. A missed detection holds
    the last output (the gate does not vanish because one frame failed)."""

    def __init__(self, cutoff_hz: float = 3.0, sample_rate_hz: float = 30.0):
        self._lp = LowPassFilter(cutoff_hz, sample_rate_hz, dim=5)
        self._last: np.ndarray | None = None

    @property
    def value(self) -> np.ndarray | None:
        """The latest filtered [p_G, l_in, l_out], or None before the first detection."""
        return None if self._last is None else self._last.copy()

    def reset(self) -> None:
        self._lp.reset()
        self._last = None

    def update(self, estimate: GateEstimate) -> np.ndarray | None:
        if not isinstance(estimate, GateEstimate):
            raise TypeError(f"estimate must be a GateEstimate, got {type(estimate).__name__}")
        if estimate.detected:
            self._last = self._lp.step(estimate.vector())
        return self.value
