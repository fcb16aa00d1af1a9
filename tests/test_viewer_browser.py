"""The viewer in a real browser: headless Debian chromium driven by playwright-core (tests/viewer_browser.mjs;
installed by .ci/install_browser.sh). The page loads, the robot is on screen (screenshot difference against the
same view with the robots hidden), moving the slider in the page moves the robot in the server's scene state,
camera follow moves the client's camera, and the HTML export plays from file://."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import cv2
import numpy as np
import pytest

from consjump.viewer.app import Viewer, export_html
from test_rollout_format import shared_recording

REPO = Path(__file__).resolve().parents[1]
CHROMIUM = Path("/usr/bin/chromium")
PLAYWRIGHT_CORE = REPO / ".ci" / "node_modules" / "playwright-core"
DRIVER = Path(__file__).with_name("viewer_browser.mjs")

_missing = [what for what, ok in (("chromium (/usr/bin/chromium)", CHROMIUM.exists()),
                                  ("playwright-core (.ci/node_modules)", PLAYWRIGHT_CORE.is_dir()),
                                  ("node", shutil.which("node") is not None)) if not ok]
pytestmark = pytest.mark.skipif(bool(_missing), reason=f"browser tests need {', '.join(_missing)}; "
                                                       "run .ci/install_browser.sh")


class Browser:
    """One headless chromium for the module, commanded line by line."""

    def __init__(self, user_data_dir: Path):
        self.proc = subprocess.Popen(["node", str(DRIVER), str(PLAYWRIGHT_CORE), str(user_data_dir)],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        assert self._read()["ready"]

    def _read(self) -> dict:
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"browser driver exited (rc {self.proc.poll()})")
        return json.loads(line)

    def __call__(self, *words) -> dict:
        self.proc.stdin.write(" ".join(map(str, words)) + "\n")
        self.proc.stdin.flush()
        reply = self._read()
        assert reply["ok"], reply
        return reply

    def close(self) -> None:
        self("quit")
        try:
            self.proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()  # our own driver process, by its handle
            self.proc.wait()


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    b = Browser(tmp_path_factory.mktemp("chromium-profile"))
    yield b
    b.close()


@pytest.fixture(scope="module")
def viewer():
    rollout, path, _ = shared_recording()
    v = Viewer([path])
    yield v, rollout
    v.close()


def _shot(browser, path: Path) -> np.ndarray:
    browser("shot", path)
    img = cv2.imread(str(path))
    assert img is not None, path
    return img


def test_page_loads_and_shows_the_robot(browser, viewer, tmp_path):
    v, _ = viewer
    page = browser("goto", v.url)
    assert page["canvases"] >= 1 and not page["pageErrors"]
    with_robot = _shot(browser, tmp_path / "robot.png")
    assert with_robot.std() > 10  # not blank
    v.scene.set_visible_worlds(set())
    without = _shot(browser, tmp_path / "empty.png")
    v.scene.set_visible_worlds(set(range(len(v.scene.worlds))))
    changed = np.abs(with_robot.astype(int) - without.astype(int)).sum(axis=-1) > 40
    assert changed.sum() > 2000, f"only {changed.sum()} pixels differ with the robots hidden"


def test_slider_in_the_page_moves_the_robot_on_the_server(browser, viewer, tmp_path):
    v, rollout = viewer
    v.gui.slider.value = 0
    trunk = v.scene.worlds[1].bodies[0]
    start = trunk.position.copy()
    browser("key", "[role=slider]", "End")
    last = rollout.num_steps - 1
    browser("shot", tmp_path / "end.png")  # waits for the round trip
    assert v.gui.slider.value == last and v.scene.step == last
    np.testing.assert_allclose(trunk.position, rollout["body_q"][last, 1, 0, :3], atol=1e-6)
    assert np.linalg.norm(trunk.position - start) > 1e-3


def test_camera_follow_moves_the_client_camera(browser, viewer, tmp_path):
    v, _ = viewer
    v.gui.follow.value = True
    v.gui.slider.value = 4
    browser("shot", tmp_path / "follow.png")
    clients = list(v.server.get_clients().values())
    assert clients
    np.testing.assert_allclose(clients[0].camera.look_at, v.scene.base_position(0), atol=1e-3)
    v.gui.follow.value = False


def test_html_export_opens_from_file(browser, tmp_path):
    _, path, _ = shared_recording()
    out = export_html([path], tmp_path / "replay.html", stride=3)
    page = browser("goto", out.as_uri())
    assert page["canvases"] >= 1 and not page["pageErrors"]
    img = _shot(browser, tmp_path / "replay.png")
    assert img.std() > 10
