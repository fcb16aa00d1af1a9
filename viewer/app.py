"""`consjump view`: serve rollouts in a local viser viewer, or write a self-contained HTML replay.

The server binds 127.0.0.1 by default and hides viser's share button (share links relay the scene through an
outside server). The HTML export records the scene through viser's scene serializer (one frame per control
step) and embeds it into viser's single-file client, so it plays from file:// without a server; viser does not
serialise GUI panels, so the replay has the 3D scene and its own timeline but no plots.
"""

from __future__ import annotations

import argparse
import socket
import time
from pathlib import Path

import viser

from consjump.atomic import write_bytes
from consjump.rollout import load_rollout
from consjump.viewer.gui import CAMERA_OFFSET, ViewerGui
from consjump.viewer.scene import RolloutScene


def free_port(host: str = "127.0.0.1") -> int:
    with socket.socket() as s:
        s.bind((host, 0))
        return s.getsockname()[1]


class Viewer:
    """A viser server showing rollouts; `gui=False` builds only the 3D scene (for the HTML export)."""

    def __init__(self, paths: list[str | Path], host: str = "127.0.0.1", port: int | None = None,
                 spacing: float = 3.0, gui: bool = True):
        rollouts = [load_rollout(p) for p in paths]
        stems = [Path(p).name.removesuffix(".npz").removesuffix(".rollout") for p in paths]
        labels = [s if stems.count(s) == 1 else f"{s}#{stems[:i].count(s) + 1}" for i, s in enumerate(stems)]
        self.server = viser.ViserServer(host=host, port=port or free_port(host), verbose=False)
        self.server.gui.configure_theme(show_share_button=False)
        self.server.scene.set_up_direction("+z")
        try:
            self.scene = RolloutScene(self.server, rollouts, labels, spacing=spacing)
        except BaseException:
            self.server.stop()  # rollouts that cannot be shown together: no server left holding the port
            raise
        target = self.scene.base_position(0)
        self.server.initial_camera.look_at = target
        self.server.initial_camera.position = target + CAMERA_OFFSET
        self.gui = ViewerGui(self.server, self.scene) if gui else None

    @property
    def url(self) -> str:
        return f"http://{self.server.get_host()}:{self.server.get_port()}"

    def close(self) -> None:
        if self.gui is not None:
            self.gui.close()
        self.server.stop()


def export_html(paths: list[str | Path], out: str | Path, spacing: float = 3.0, stride: int = 1) -> Path:
    """Write a standalone HTML replay of the rollouts (one recorded frame every `stride` control steps)."""
    if stride <= 0:
        raise ValueError(f"--stride must be positive, got {stride}")
    viewer = Viewer(paths, spacing=spacing, gui=False)
    try:
        scene = viewer.scene
        serializer = viewer.server.get_scene_serializer()
        for k in range(stride, scene.num_steps, stride):
            serializer.insert_sleep(stride * scene.control_dt)
            scene.set_step(k)
        html = serializer.as_html()
    finally:
        viewer.close()
    out = Path(out)
    write_bytes(out, html.encode("utf-8"))
    return out


def run_view(args: argparse.Namespace) -> int:
    if args.html:
        out = export_html(args.rollouts, args.html, spacing=args.spacing, stride=args.stride)
        print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB); open it in a browser, no server needed")
        return 0
    viewer = Viewer(args.rollouts, host=args.host, port=args.port, spacing=args.spacing)
    print(f"consjump view: {viewer.url} ({len(viewer.scene.worlds)} worlds, {viewer.scene.num_steps} steps); "
          f"Ctrl-C to stop")
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        viewer.close()
    return 0

