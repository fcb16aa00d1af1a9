"""Viewer controls: timeline (slider, play/pause, speed, step, loop), world selector, trajectory toggle, camera
follow, and uPlot charts of the selected world over a window centred on the current time.

The timeline slider is the single source of truth: playback, step buttons and tests set `slider.value`, whose
on_update moves the scene, the camera and the plots.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import viser
import viser.uplot as uplot

from consjump.viewer.scene import FOOT_TRAJ_COLORS, RolloutScene

SHOW_ALL = "show all"
SPEEDS = ("0.25x", "0.5x", "1x", "2x", "4x")
PLOT_WINDOW_S = 2.5  # half width of the plot window around the current time
CAMERA_OFFSET = np.array([-1.6, -2.2, 1.2])


def _css(rgb) -> str:
    return "#%02x%02x%02x" % tuple(rgb)


class Plots:
    """Commanded vs actual v_x and w_z, thigh torques, calf angles and a gait diagram of the selected world."""

    def __init__(self, gui: viser.GuiApi, scene: RolloutScene):
        self.scene = scene
        legs = scene.worlds[0].rollout.meta["leg_names"]
        joints = scene.worlds[0].rollout.meta["joint_names"]
        self.thigh = [joints.index(f"{leg}_thigh_joint") for leg in legs]
        self.calf = [joints.index(f"{leg}_calf_joint") for leg in legs]
        colors = [_css(c) for c in FOOT_TRAJ_COLORS]
        cmd_act = (uplot.Series(label="commanded", stroke="#888888", dash=(6.0, 4.0), width=2.0),
                   uplot.Series(label="actual", stroke="#1f77b4", width=2.0))
        per_leg = tuple(uplot.Series(label=leg, stroke=c, width=1.5) for leg, c in zip(legs, colors))
        self.specs = {
            "v_x": ("v_x (m/s)", cmd_act),
            "w_z": ("w_z (rad/s)", cmd_act),
            "thigh": ("thigh torque (N m)", per_leg),
            "calf": ("calf angle (rad)", per_leg),
            "gait": ("stance (raised = on the ground)", tuple(
                uplot.Series(label=leg, stroke=c, width=3.0) for leg, c in zip(legs, colors))),
        }
        self.handles = {}
        with gui.add_folder("Plots (centre = now)"):
            for key, (title, series) in self.specs.items():
                data = self._data(0, 0, key)
                self.handles[key] = gui.add_uplot(
                    data, (uplot.Series(label="t (s)"), *series), title=title, aspect=2.0,
                    scales={"x": uplot.Scale(time=False, auto=False, range=self._xrange(0))},
                    legend=uplot.Legend(show=True))

    def _xrange(self, step: int) -> tuple[float, float]:
        t = step * self.scene.control_dt
        return (t - PLOT_WINDOW_S, t + PLOT_WINDOW_S)

    def _data(self, index: int, step: int, key: str) -> tuple[np.ndarray, ...]:
        wv = self.scene.worlds[index]
        r, w = wv.rollout, wv.world
        half = int(round(PLOT_WINDOW_S / r.control_dt))
        k = min(step, r.num_steps - 1)
        sl = slice(max(0, k - half), min(r.num_steps, k + half + 1))
        t = r["time"][sl]
        if key == "v_x":
            cols = (r["command"][sl, w, 0], r["base_lin_vel"][sl, w, 0])
        elif key == "w_z":
            cols = (r["command"][sl, w, 2], r["base_ang_vel"][sl, w, 2])
        elif key == "thigh":
            cols = tuple(r["torques"][sl, w, j] for j in self.thigh)
        elif key == "calf":
            cols = tuple(r["joint_q"][sl, w, 7 + j] for j in self.calf)
        else:
            cols = tuple(3 - f + 0.7 * r["foot_contact"][sl, w, f] for f in range(4))
        return (t.astype(np.float64), *(np.nan_to_num(c).astype(np.float64) for c in cols))

    def update(self, index: int, step: int) -> None:
        for key, handle in self.handles.items():
            handle.data = self._data(index, step, key)
            handle.scales = {"x": uplot.Scale(time=False, auto=False, range=self._xrange(step))}


class ViewerGui:
    """All controls of the live viewer, wired to a RolloutScene."""

    def __init__(self, server: viser.ViserServer, scene: RolloutScene):
        self.server, self.scene = server, scene
        gui = server.gui
        self._lock = threading.Lock()
        last = scene.num_steps - 1
        with gui.add_folder("Timeline"):
            self.time_text = gui.add_markdown(self._time_label(0))
            self.slider = gui.add_slider("step", min=0, max=max(last, 1), step=1, initial_value=0)
            self.playing = gui.add_checkbox("play", initial_value=False)
            self.speed = gui.add_dropdown("speed", SPEEDS, initial_value="1x")
            self.loop = gui.add_checkbox("loop", initial_value=True)
            self.prev_button = gui.add_button("step back")
            self.next_button = gui.add_button("step forward")
        with gui.add_folder("View"):
            self.world = gui.add_dropdown("world", (SHOW_ALL, *(wv.label for wv in scene.worlds)),
                                          initial_value=SHOW_ALL)
            self.trajectories = gui.add_checkbox("trajectories", initial_value=True)
            self.follow = gui.add_checkbox("camera follow", initial_value=False)
        self.plots = Plots(gui, scene)
        self.slider.on_update(lambda _: self._on_step())
        self.prev_button.on_click(lambda _: self._nudge(-1))
        self.next_button.on_click(lambda _: self._nudge(+1))
        self.world.on_update(lambda _: self._on_world())
        self.trajectories.on_update(lambda _: scene.set_trajectories_visible(self.trajectories.value))
        self.follow.on_update(lambda _: self._follow_camera())
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._playback, name="consjump-viewer-playback", daemon=True)
        self._thread.start()

    def _time_label(self, step: int) -> str:
        return f"t = {step * self.scene.control_dt:.2f} s  (step {step} / {self.scene.num_steps - 1})"

    @property
    def selected(self) -> int:
        """Index into scene.worlds of the world the plots and the camera follow (the first when showing all)."""
        labels = [wv.label for wv in self.scene.worlds]
        return labels.index(self.world.value) if self.world.value in labels else 0

    def _on_step(self) -> None:
        with self._lock:
            step = int(self.slider.value)
            self.scene.set_step(step)
            self.time_text.content = self._time_label(step)
            self.plots.update(self.selected, step)
            self._follow_camera()

    def _nudge(self, delta: int) -> None:
        self.playing.value = False
        self.slider.value = int(np.clip(self.slider.value + delta, 0, self.scene.num_steps - 1))

    def _on_world(self) -> None:
        shown = set(range(len(self.scene.worlds))) if self.world.value == SHOW_ALL else {self.selected}
        self.scene.set_visible_worlds(shown)
        self.plots.update(self.selected, self.scene.step)
        self._follow_camera()

    def _follow_camera(self) -> None:
        if not self.follow.value:
            return
        target = self.scene.base_position(self.selected)
        for client in self.server.get_clients().values():
            # a position change translates look_at along with it, keeping the view direction
            client.camera.position = client.camera.position + (target - client.camera.look_at)

    def _playback(self) -> None:
        """Advance the slider at the control rate times the speed while `play` is on."""
        while not self._stop.is_set():
            speed = float(self.speed.value.rstrip("x"))
            time.sleep(self.scene.control_dt / speed)
            if not self.playing.value:
                continue
            nxt = int(self.slider.value) + 1
            if nxt >= self.scene.num_steps:
                if not self.loop.value:
                    self.playing.value = False
                    continue
                nxt = 0
            self.slider.value = nxt

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
