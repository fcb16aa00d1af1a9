"""Simulated onboard RGB-D camera on Newton's ray tracer (`newton.sensors.SensorCamera`), with our intrinsics
and distortion, OpenCV pixel and axis conventions and planar depth, so its frames feed GateDetector exactly
like the numpy renderer's or a real D435i's."""

from __future__ import annotations

import numpy as np
import warp as wp

import newton
from newton.sensors import SensorCamera

from consjump.perception.camera import Camera, CameraIntrinsics
from consjump.perception.gate_geometry import GateGeometry
from consjump.perception.noise import SensorNoise

# Newton cameras look along -Z with +Y up; OpenCV's optical frame looks along +Z with +Y down.
_OPTICAL_TO_NEWTON = np.diag([1.0, -1.0, -1.0])
# A black frame over a light ground: what GateDetector's fixed dark threshold expects.
GATE_RGB = (12, 12, 14)
GROUND_RGB = (150, 140, 120)


def _albedo(rgb255) -> tuple[float, float, float]:
    """Newton takes shape colours as sRGB albedo in [0, 1]."""
    return tuple(float(v) / 255.0 for v in rgb255)


def build_gate_scene(
    gate: GateGeometry,
    *,
    ground: bool = True,
    gate_rgb=GATE_RGB,
    ground_rgb=GROUND_RGB,
    device=None,
) -> newton.Model:
    """A Newton model with a ground plane and the gate as four static boxes (top, bottom, left, right bars)."""
    if gate.thickness <= 0.0:
        raise ValueError(f"gate.thickness must be positive to build boxes, got {gate.thickness}")
    builder = newton.ModelBuilder()
    if ground:
        builder.add_ground_plane(color=_albedo(ground_rgb))
    cfg = newton.ModelBuilder.ShapeConfig(density=0.0)
    q = wp.quat_from_axis_angle(wp.vec3(0.0, 0.0, 1.0), float(gate.yaw))
    for (center, half), name in zip(gate.bars(), ("top", "bottom", "left", "right")):
        builder.add_shape_box(
            -1,
            xform=wp.transform(wp.vec3(*map(float, center)), q),
            hx=float(half[0]),
            hy=float(half[1]),
            hz=float(half[2]),
            cfg=cfg,
            color=_albedo(gate_rgb),
            label=f"gate_{name}",
        )
    return builder.finalize(device=device)


def paint_gate_scene(model: newton.Model, gate_shapes, ground_shapes) -> None:
    """Colour the given shapes of a simulation model as build_gate_scene does (the simulator's default palette
    has a dark ground, which the detector's dark threshold would merge with the frame)."""
    colors = model.shape_color.numpy()
    colors[np.asarray(gate_shapes, dtype=np.int64)] = _albedo(GATE_RGB)
    colors[np.asarray(ground_shapes, dtype=np.int64)] = _albedo(GROUND_RGB)
    model.shape_color.assign(colors)


def _pack_rgba(rgb255) -> int:
    r, g, b = (int(v) for v in rgb255)
    return r | (g << 8) | (b << 16) | (255 << 24)


class NewtonCamera:
    """Renders colour (H, W, 3) uint8 and planar depth (H, W) float32 [m] (0 = nothing hit) of a Newton model.

    Newton samples pixel px at continuous coordinate px + 0.5 while OpenCV puts pixel centres on integers,
    so the principal point is handed over as (cx + 0.5, cy + 0.5). samples > 1 supersamples each pixel
    (anti-aliased edges, which sub-pixel corner refinement needs at low resolution)."""

    def __init__(
        self, model: newton.Model, intrinsics: CameraIntrinsics, *, samples: int = 5, sky_rgb=(200, 215, 235)
    ):
        if not (isinstance(samples, int) and samples >= 1):
            raise ValueError(f"samples must be a positive integer, got {samples!r}")
        self.model = model
        self.intrinsics = intrinsics
        k1, k2, p1, p2, k3 = intrinsics.distortion
        w, h = intrinsics.width, intrinsics.height
        self._sensor = SensorCamera(
            model,
            default_clear_data=SensorCamera.ClearData(clear_color=_pack_rgba(sky_rgb), clear_depth=0.0),
            default_render_config=SensorCamera.RenderConfig(
                anti_aliasing=SensorCamera.AntiAliasing.SSAA if samples > 1 else SensorCamera.AntiAliasing.NONE
            ),
            load_textures=False,
        )
        self._sensor.create_default_light(enable_shadows=False)
        self._sensor.set_ambient_light((0.35, 0.35, 0.35))
        self._rays = SensorCamera.compute_camera_rays_pinhole_opencv(
            w, h, intrinsics.fx, intrinsics.fy, intrinsics.cx + 0.5, intrinsics.cy + 0.5,
            k1=k1, k2=k2, k3=k3, p1=p1, p2=p2, sample_count=samples, device=model.device,
        )
        self._views = 0
        self._state = model.state()

    def _images(self, views: int) -> tuple[wp.array, wp.array]:
        """Output buffers for `views` views, reallocated only when the count changes."""
        if views != self._views:
            w, h = self.intrinsics.width, self.intrinsics.height
            self._color = self._sensor.allocate_image_color(views, w, h)
            self._depth = self._sensor.allocate_image_depth_forward(views, w, h)
            self._views = views
        return self._color, self._depth

    def render(
        self,
        camera: Camera,
        state: newton.State | None = None,
        *,
        noise: SensorNoise | None = None,
        rng: np.random.Generator | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        return self.render_views([camera], state, noise=noise, rng=rng)[0]

    def render_views(
        self,
        cameras: list[Camera],
        state: newton.State | None = None,
        *,
        noise: SensorNoise | None = None,
        rng: np.random.Generator | None = None,
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """One (rgb, depth) per camera in one ray-tracing pass; camera i sees only world i of a multi-world model
        (plus the shared shapes such as the ground). With a state, the shape BVH is refitted to it first, so
        moved bodies and resized gate bars are seen where they are."""
        if not cameras:
            raise ValueError("render_views needs at least one camera")
        if any(c.intrinsics != self.intrinsics for c in cameras):
            raise ValueError("camera.intrinsics differ from the ones this NewtonCamera was built with")
        if state is not None:
            self.model.bvh_refit_shapes(state)
        transforms = wp.array(
            [wp.transform(wp.vec3(*map(float, c.position_w)),
                          wp.quat_from_matrix(wp.mat33(*(c.rotation_wc @ _OPTICAL_TO_NEWTON).ravel().tolist())))
             for c in cameras],
            dtype=wp.transformf,
            device=self.model.device,
        )
        color, depth = self._images(len(cameras))
        self._sensor.update(
            state if state is not None else self._state,
            transforms,
            self._rays,
            color_image=color,
            forward_depth_image=depth,
        )
        h, w = self.intrinsics.height, self.intrinsics.width
        rgb_all = color.numpy().view(np.uint8).reshape(len(cameras), h, w, 4)[..., :3]
        depth_all = depth.numpy().astype(np.float32)
        frames = []
        for rgb, d in zip(rgb_all, depth_all):
            rgb = np.ascontiguousarray(rgb)
            if noise is not None:
                rgb, d = noise.apply(rgb, d, rng if rng is not None else np.random.default_rng())
            frames.append((rgb, d))
        return frames

