"""Minimal line charts drawn with OpenCV: the evaluation's PNG plots without adding matplotlib to the
dependencies."""

from __future__ import annotations

import math

import cv2
import numpy as np

_COLORS = [(31, 119, 180), (214, 39, 40), (44, 160, 44), (148, 103, 189), (255, 127, 14)]
_FONT = cv2.FONT_HERSHEY_SIMPLEX


def _ticks(lo: float, hi: float, n: int = 5) -> np.ndarray:
    if hi <= lo:
        hi = lo + 1.0
    raw = (hi - lo) / n
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw)
    return np.arange(math.floor(lo / step) * step, hi + 0.5 * step, step)


def line_chart(
    x, series: dict[str, np.ndarray], *, title: str, xlabel: str, ylabel: str, size=(640, 360), ylim=None
) -> np.ndarray:
    """RGB uint8 chart of one or more y series over x; NaN values leave gaps in the line."""
    w, h = size
    img = np.full((h, w, 3), 255, np.uint8)
    left, right, top, bottom = 70, 20, 36, 50
    x = np.asarray(x, dtype=np.float64)
    ys = [np.asarray(v, dtype=np.float64) for v in series.values()]
    finite = np.concatenate([y[np.isfinite(y)] for y in ys] + [np.zeros(0)])
    y_lo, y_hi = ylim if ylim is not None else (min(0.0, finite.min(initial=0.0)), finite.max(initial=1.0))
    xt, yt = _ticks(x.min(), x.max()), _ticks(y_lo, y_hi)
    x0, x1, y0, y1 = xt[0], xt[-1], yt[0], yt[-1]

    def px(xv, yv):
        u = left + (xv - x0) / (x1 - x0) * (w - left - right)
        v = h - bottom - (yv - y0) / (y1 - y0) * (h - top - bottom)
        return int(round(u)), int(round(v))

    for t in yt:
        cv2.line(img, px(x0, t), px(x1, t), (225, 225, 225), 1)
        cv2.putText(img, f"{t:g}", (5, px(x0, t)[1] + 4), _FONT, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    for t in xt:
        u, v = px(t, y0)
        cv2.line(img, (u, v), (u, v + 4), (0, 0, 0), 1)
        cv2.putText(img, f"{t:g}", (u - 10, v + 18), _FONT, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.rectangle(img, px(x0, y1), px(x1, y0), (0, 0, 0), 1)
    for i, (label, y) in enumerate(series.items()):
        color = _COLORS[i % len(_COLORS)]
        pts = [px(a, b) if np.isfinite(b) else None for a, b in zip(x, np.asarray(y, dtype=np.float64))]
        for p, q in zip(pts, pts[1:]):
            if p is not None and q is not None:
                cv2.line(img, p, q, color, 2, cv2.LINE_AA)
        for p in pts:
            if p is not None:
                cv2.circle(img, p, 3, color, -1, cv2.LINE_AA)
        cv2.putText(img, label, (left + 10 + 150 * i, top - 8), _FONT, 0.45, color, 1, cv2.LINE_AA)
    cv2.putText(img, title, (left, 16), _FONT, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, xlabel, (w // 2 - 40, h - 8), _FONT, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, ylabel, (5, h - 8), _FONT, 0.4, (80, 80, 80), 1, cv2.LINE_AA)
    return img
