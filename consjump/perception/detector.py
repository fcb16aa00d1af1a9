"""RGB-D gate detector after the paper (sec. 2.4): the gate is a dark square frame, so its outer and inner
borders are two nested quadrilaterals in the image; their corners, lifted to 3D with a plane fitted to the
frame's depth, give the gate centre and side lengths in the world frame."""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from consjump.perception.camera import Camera

_NAN3 = np.full(3, np.nan)
_NAN43 = np.full((4, 3), np.nan)
_NAN42 = np.full((4, 2), np.nan)
_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 40, 1e-3)


@dataclass(frozen=True)
class GateEstimate:
    """One frame's result. When detected is False, reason says why and the geometry fields are NaN.

    center [m] is the mean of the 8 corners on the visible face, in the frame of camera's pose (the world);
    l_in / l_out [m] are mean inner / outer side lengths; normal points from the gate toward the camera;
    confidence in [0, 1] is the weakest of the checks listed in `checks`."""

    detected: bool
    reason: str = ""
    center: np.ndarray = field(default_factory=lambda: _NAN3.copy())
    l_in: float = float("nan")
    l_out: float = float("nan")
    confidence: float = 0.0
    normal: np.ndarray = field(default_factory=lambda: _NAN3.copy())
    corners_outer: np.ndarray = field(default_factory=lambda: _NAN43.copy())
    corners_inner: np.ndarray = field(default_factory=lambda: _NAN43.copy())
    corners_outer_px: np.ndarray = field(default_factory=lambda: _NAN42.copy())
    corners_inner_px: np.ndarray = field(default_factory=lambda: _NAN42.copy())
    checks: dict = field(default_factory=dict)

    def vector(self) -> np.ndarray:
        """[p_G (3), l_in, l_out]: what the gate observation and the low-pass filter consume."""
        return np.array([*self.center, self.l_in, self.l_out])

    def to_dict(self) -> dict:
        def arr(a):
            return None if not self.detected else np.asarray(a).tolist()

        return {
            "detected": self.detected,
            "reason": self.reason,
            "confidence": float(self.confidence),
            "center": arr(self.center),
            "l_in": float(self.l_in) if self.detected else None,
            "l_out": float(self.l_out) if self.detected else None,
            "normal": arr(self.normal),
            "corners_outer": arr(self.corners_outer),
            "corners_inner": arr(self.corners_inner),
            "corners_outer_px": arr(self.corners_outer_px),
            "corners_inner_px": arr(self.corners_inner_px),
            "checks": {k: float(v) for k, v in self.checks.items()},
        }


@dataclass(frozen=True)
class _Quad:
    """A four-vertex convex hull of one edge group, in ideal (undistorted) pixels."""

    corners: np.ndarray
    points: np.ndarray
    area: float


@dataclass
class GateDetector:
    """Dark-frame detector. dark_threshold is a fixed grey level (Otsu picks a wrong split when the gate is a
    few pixels in a bright scene); min_confidence rejects occluded or implausible frames."""

    dark_threshold: int = 70
    close_kernel: int = 5
    min_edge_pixels: int = 40
    min_side_px: float = 12.0
    border_margin_px: int = 2
    edge_tolerance_px: float = 2.0
    min_confidence: float = 0.7
    max_plane_points: int = 4000

    def __post_init__(self):
        if not 0 < self.dark_threshold < 255:
            raise ValueError(f"dark_threshold must be in (0, 255), got {self.dark_threshold}")
        if self.close_kernel < 1:
            raise ValueError(f"close_kernel must be >= 1, got {self.close_kernel}")
        if not 0.0 <= self.min_confidence <= 1.0:
            raise ValueError(f"min_confidence must be in [0, 1], got {self.min_confidence}")

    def detect(self, rgb: np.ndarray, depth: np.ndarray, camera: Camera) -> GateEstimate:
        """Estimate the gate in one RGB-D frame; depth is float metres or uint16 millimetres, 0 = no return."""
        gray, depth_m = _validated(rgb, depth, camera)
        dark = ((gray < self.dark_threshold) * np.uint8(255)).astype(np.uint8)
        kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (self.close_kernel, self.close_kernel))
        dark = cv2.morphologyEx(dark, cv2.MORPH_CLOSE, kernel)
        edges = cv2.Canny(dark, 50, 150)

        quads, cut = self._edge_quads(edges, camera)
        best, why = None, None  # why: the last candidate pair's rejection
        for outer, inner in _nested_pairs(quads):
            result = self._measure(outer, inner, gray, dark, depth_m, camera)
            if isinstance(result, str):
                why = result
            elif best is None or result.confidence > best.confidence:
                best = result
        if best is None:
            if why is None:
                why = "gate cut by the image border (partly visible)" if cut else "no dark square frame in view"
            return GateEstimate(False, why)
        if best.confidence < self.min_confidence:
            weakest = min(best.checks, key=best.checks.get)
            return GateEstimate(False, f"low confidence {best.confidence:.2f} (weakest check: {weakest})",
                                confidence=best.confidence, checks=best.checks)
        return best

    def _edge_quads(self, edges: np.ndarray, camera: Camera) -> tuple[list[_Quad], bool]:
        """Group edge pixels into connected curves, undistort them and keep the ones whose convex hull reduces
        to four vertices (Douglas-Peucker). Curves touching the border are dropped: their hull would close
        over the missing part and report a wrong size. Returns the quads and whether any curve was cut."""
        h, w = edges.shape
        n, labels, stats, _ = cv2.connectedComponentsWithStats(edges, connectivity=8)
        keep = [
            i for i in range(1, n)
            if stats[i, cv2.CC_STAT_AREA] >= self.min_edge_pixels
            and max(stats[i, cv2.CC_STAT_WIDTH], stats[i, cv2.CC_STAT_HEIGHT]) >= self.min_side_px
        ]
        quads, cut = [], False
        if not keep:
            return quads, cut
        rows, cols = np.nonzero(labels)
        lab = labels[rows, cols]
        order = np.argsort(lab, kind="stable")
        rows, cols, lab = rows[order], cols[order], lab[order]
        starts = np.searchsorted(lab, keep)
        ends = np.searchsorted(lab, keep, side="right")
        m = self.border_margin_px
        for s, e in zip(starts, ends):
            r, c = rows[s:e], cols[s:e]
            if r.min() < m or c.min() < m or r.max() >= h - m or c.max() >= w - m:
                cut = True
                continue
            pts = camera.intrinsics.undistort_pixels(np.column_stack([c, r]).astype(np.float64))
            quad = _four_vertex_hull(pts)
            if quad is not None and min(_side_lengths(quad)) >= self.min_side_px:
                quads.append(_Quad(quad, pts, float(cv2.contourArea(quad.astype(np.float32)))))
        return quads, cut

    def _measure(self, outer: _Quad, inner: _Quad, gray, dark, depth_m, camera: Camera) -> GateEstimate | str:
        """3D estimate for one outer/inner pair, or the reason it is rejected."""
        intr = camera.intrinsics
        bar_px = _min_distance(inner.corners, outer.corners)
        win = int(np.clip(0.25 * bar_px, 2, 6))
        raw = {}
        for name, quad in (("outer", outer), ("inner", inner)):
            approx = intr.distort_pixels(quad.corners).astype(np.float32).reshape(-1, 1, 2)
            refined = cv2.cornerSubPix(gray, approx.copy(), (win, win), (-1, -1), _SUBPIX_CRITERIA).reshape(-1, 2)
            moved = np.linalg.norm(refined - approx.reshape(-1, 2), axis=1) > win
            refined[moved] = approx.reshape(-1, 2)[moved]
            raw[name] = refined.astype(np.float64)

        region = np.zeros(dark.shape, np.uint8)
        cv2.fillPoly(region, [np.rint(raw["outer"]).astype(np.int32)], 255)
        hole = np.zeros_like(region)
        cv2.fillPoly(hole, [np.rint(raw["inner"]).astype(np.int32)], 255)
        erode = cv2.getStructuringElement(cv2.MORPH_RECT, (2 * win + 1, 2 * win + 1))
        frame = cv2.erode(cv2.subtract(region, hole), erode) > 0
        hole_in = cv2.erode(hole, erode) > 0
        if frame.sum() < 20:
            return "frame too thin in the image"
        checks = {
            "outer_edge_fit": _edge_fit(outer, self.edge_tolerance_px),
            "inner_edge_fit": _edge_fit(inner, self.edge_tolerance_px),
            "frame_dark": float(np.mean(dark[frame] > 0)),
            "hole_clear": 1.0 - float(np.mean(dark[hole_in] > 0)) if hole_in.any() else 1.0,
        }

        plane = _fit_plane(frame, depth_m, camera, self.max_plane_points)
        if isinstance(plane, str):
            return plane
        coeffs, inlier_ratio = plane
        checks["depth_inliers"] = inlier_ratio
        corners = np.vstack([raw["outer"], raw["inner"]])
        xy = intr.pixels_to_normalized(corners)
        with np.errstate(divide="ignore"):
            z = 1.0 / (np.column_stack([xy, np.ones(len(xy))]) @ coeffs)
        if not np.all(np.isfinite(z) & (z > 0.0)):
            return "depth plane does not pass in front of the camera at the corners"
        world = camera.back_project(corners, z)
        l_out_sides, l_in_sides = _side_lengths(world[:4]), _side_lengths(world[4:])
        sides = np.concatenate([l_out_sides, l_in_sides])
        checks["square"] = float(min(l_out_sides.min() / l_out_sides.max(), l_in_sides.min() / l_in_sides.max()))
        bars = _bar_widths(world[:4], world[4:])
        checks["equal_bars"] = float(bars.min() / bars.max())
        if not sides.min() > 0.0:
            return "degenerate corners"
        n_cam = coeffs / np.linalg.norm(coeffs)
        return GateEstimate(
            True,
            center=world.mean(axis=0),
            l_in=float(l_in_sides.mean()),
            l_out=float(l_out_sides.mean()),
            confidence=float(min(checks.values())),
            normal=-(camera.rotation_wc @ n_cam),
            corners_outer=world[:4],
            corners_inner=world[4:],
            corners_outer_px=raw["outer"],
            corners_inner_px=raw["inner"],
            checks=checks,
        )


def _validated(rgb, depth, camera) -> tuple[np.ndarray, np.ndarray]:
    """Grey image and float64 depth [m], or a ValueError / TypeError naming the bad input."""
    if not isinstance(camera, Camera):
        raise TypeError(f"camera must be a consjump.perception.Camera, got {type(camera).__name__}")
    h, w = camera.intrinsics.height, camera.intrinsics.width
    for name, a in (("rgb", rgb), ("depth", depth)):
        if not isinstance(a, np.ndarray):
            raise TypeError(f"{name} must be a numpy array, got {type(a).__name__}")
        if a.size == 0:
            raise ValueError(f"{name} is empty (shape {a.shape})")
    if rgb.ndim != 3 or rgb.shape[:2] != (h, w) or rgb.shape[2] not in (3, 4):
        raise ValueError(f"rgb has shape {rgb.shape}, expected ({h}, {w}, 3) for the camera intrinsics")
    if rgb.dtype != np.uint8:
        raise ValueError(f"rgb must be uint8, got {rgb.dtype}")
    if depth.ndim != 2 or depth.shape != (h, w):
        raise ValueError(f"depth has shape {depth.shape}, expected ({h}, {w}) for the camera intrinsics")
    if depth.dtype == np.uint16:
        depth_m = depth.astype(np.float64) * 1e-3
    elif np.issubdtype(depth.dtype, np.floating):
        depth_m = depth.astype(np.float64)
        bad = int(np.count_nonzero(~np.isfinite(depth_m)))
        if bad:
            raise ValueError(f"depth has {bad} NaN/inf values; mark missing depth with 0")
        if depth_m.min() < 0.0:
            raise ValueError(f"depth has negative values (min {depth_m.min():.3f} m)")
    else:
        raise ValueError(f"depth must be float metres or uint16 millimetres, got {depth.dtype}")
    return cv2.cvtColor(np.ascontiguousarray(rgb[..., :3]), cv2.COLOR_RGB2GRAY), depth_m


def _four_vertex_hull(points: np.ndarray) -> np.ndarray | None:
    """Convex hull simplified by Douglas-Peucker to exactly four vertices, or None (not a quadrilateral)."""
    hull = cv2.convexHull(points.astype(np.float32))
    perimeter = cv2.arcLength(hull, True)
    for eps in (0.01, 0.02, 0.04, 0.06):
        approx = cv2.approxPolyDP(hull, eps * perimeter, True)
        if len(approx) == 4:
            return approx.reshape(4, 2).astype(np.float64)
        if len(approx) < 4:
            return None
    return None


def _side_lengths(poly: np.ndarray) -> np.ndarray:
    return np.linalg.norm(poly - np.roll(poly, -1, axis=0), axis=1)


def _bar_widths(outer: np.ndarray, inner: np.ndarray) -> np.ndarray:
    """Width of each bar: outer side midpoint to the nearest inner side midpoint. An occluder that eats into
    one bar makes the bars unequal while the frame can still look like two nested squares."""
    mid_out = 0.5 * (outer + np.roll(outer, -1, axis=0))
    mid_in = 0.5 * (inner + np.roll(inner, -1, axis=0))
    return np.min(np.linalg.norm(mid_out[:, None] - mid_in[None], axis=2), axis=1)


def _point_segment_distance(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Distance from each point (N, 2) to the closed polygon's boundary (M, 2)."""
    a, b = poly, np.roll(poly, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("nmk,mk->nm", points[:, None] - a, ab) / np.sum(ab * ab, axis=1), 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.min(np.linalg.norm(points[:, None] - closest, axis=2), axis=1)


def _edge_fit(quad: _Quad, tolerance: float) -> float:
    """Share of the group's edge pixels on the quadrilateral: low when an occluder bends the border."""
    return float(np.mean(_point_segment_distance(quad.points, quad.corners) <= tolerance))


def _min_distance(inner: np.ndarray, outer: np.ndarray) -> float:
    return float(_point_segment_distance(inner, outer).min())


def _nested_pairs(quads: list[_Quad]):
    """(outer, inner) candidates: inner lies inside outer and covers a plausible share of it."""
    for outer in quads:
        contour = outer.corners.astype(np.float32).reshape(-1, 1, 2)
        for inner in quads:
            if inner is outer or not 0.05 < inner.area / outer.area < 0.95:
                continue
            if all(cv2.pointPolygonTest(contour, tuple(map(float, p)), False) > 0 for p in inner.corners):
                yield outer, inner


def _fit_plane(frame: np.ndarray, depth_m: np.ndarray, camera: Camera, max_points: int):
    """Fit 1/z = a x + b y + c (a plane in camera coordinates, x y normalised) to the frame's valid depth with
    two rounds of outlier rejection. Returns ((a, b, c), inlier share) or the reason it cannot."""
    rows, cols = np.nonzero(frame & (depth_m > 0.0))
    total = int(frame.sum())
    if len(rows) < 30:
        return f"no valid depth on the frame ({len(rows)} of {total} pixels)"
    step = max(1, len(rows) // max_points)
    rows, cols = rows[::step], cols[::step]
    z = depth_m[rows, cols]
    xy = camera.intrinsics.pixels_to_normalized(np.column_stack([cols, rows]).astype(np.float64))
    a = np.column_stack([xy, np.ones(len(xy))])
    inliers = np.ones(len(z), dtype=bool)
    for _ in range(3):
        coeffs, *_ = np.linalg.lstsq(a[inliers] * z[inliers, None], np.ones(int(inliers.sum())), rcond=None)
        with np.errstate(divide="ignore"):
            residual = np.abs(z - 1.0 / (a @ coeffs))
        mad = np.median(residual[inliers])
        inliers = residual <= max(4.0 * 1.4826 * mad, 0.005 * np.median(z))
        if inliers.sum() < 10:
            return "depth on the frame is not planar"
    return coeffs, float(inliers.mean())
