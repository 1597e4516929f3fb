"""The viewer in a real browser: headless Chromium loads the page Meshcat serves.

Needs ``meshcat`` (extra ``viewer``, also in ``test``) and a Chromium from the
system's packages (``apt-get install chromium``; ``.ci/run`` installs it when
it can). Without a browser the browser tests are skipped, and the reason is
printed in pytest's summary (``-ra``).
"""

from __future__ import annotations

import io
import os
import re
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from _browser import HeadlessChromium, find_chromium

from taskqp.scenario import load_scenario, run_scenario
from taskqp.scenario.recording import save_recording
from taskqp.viewer import show

pytest.importorskip("meshcat", reason="meshcat (extra 'viewer') is not installed")

#: The scene as the page holds it, once the animation has arrived (null before).
SCENE_STATE = """(() => {
  if (typeof viewer === 'undefined' || viewer.animator.actions.length === 0) return null;
  const names = [];
  const root = viewer.scene_tree.find(['meshcat', 'taskqp', 'visuals']);
  for (const name of Object.keys(root.children)) names.push(name);
  const targets = [];
  viewer.scene_tree.find(['meshcat', 'targets']).object.traverse(o => targets.push(o.name));
  return {
    links: names,
    targets: targets,
    actions: viewer.animator.actions.length,
    duration: viewer.animator.duration,
    playing: viewer.animator.playing,
    repetitions: viewer.animator.actions.map(a => a.repetitions === Infinity),
    slider: viewer.animator.time_scrubber !== null,
  };
})()"""


@pytest.fixture(scope="module")
def chromium() -> str:
    path, reason = find_chromium()
    if path is None:
        print(f"browser tests skipped: {reason}", file=sys.stderr)
        pytest.skip(reason)
    return path


def _pixels(png: bytes) -> np.ndarray:
    from matplotlib import image

    return np.asarray(image.imread(io.BytesIO(png), format="png"))[..., :3]


@pytest.fixture(scope="module")
def arm_recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    result = run_scenario(load_scenario(), "nullspace", steps=120)
    return save_recording(result, tmp_path_factory.mktemp("viewer") / "arm.npz")


def test_the_page_draws_the_robot_and_its_targets(chromium, arm_recording, tmp_path):
    scene = show(arm_recording, sticks=True)
    with HeadlessChromium(chromium, scene.url, size=(900, 650)) as browser:
        state = browser.wait_for(SCENE_STATE, timeout=60)
        # the scene tree holds every geometry of the robot, and the tip's target triad
        assert sorted(state["links"]) == sorted(n.rsplit("/", 1)[-1] for n in scene.robot_nodes)
        assert "tip" in state["targets"]
        # one looping clip per animated node, as long as the run, with its controls
        assert state["actions"] == len(scene.robot_nodes) + len(scene.target_nodes)
        assert state["duration"] == pytest.approx(scene.duration, rel=1e-6)
        assert state["playing"] and all(state["repetitions"]) and state["slider"]
        browser.evaluate("viewer.animator.pause(); true")
        assert browser.evaluate("viewer.animator.playing") is False
        browser.evaluate("viewer.animator.seek(0.5); viewer.set_dirty(); true")
        time.sleep(0.5)
        shown = browser.screenshot(tmp_path / "robot.png")
        # the same paused frame with the robot hidden: what differs is the robot, drawn
        browser.evaluate(
            "viewer.scene_tree.find(['meshcat', 'taskqp']).set_property('visible', false);"
            "viewer.set_dirty(); true"
        )
        time.sleep(0.5)
        hidden = browser.screenshot(tmp_path / "hidden.png")
    a, b = _pixels(shown), _pixels(hidden)
    changed = np.any(np.abs(a - b) > 0.05, axis=-1)
    # a 2 m arm seen from the default camera covers hundreds of pixels, not the page
    assert 300 < changed.sum() < 0.3 * changed.size, changed.sum()
    _, cols = np.nonzero(changed)
    assert cols.max() - cols.min() > 50  # an arm's length, not a speck


def test_view_command_stays_up_until_ctrl_c(arm_recording):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "taskqp", "view", str(arm_recording), "--sticks"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )
    try:
        url = None
        deadline = time.monotonic() + 60
        while url is None and time.monotonic() < deadline:
            line = proc.stdout.readline()
            found = re.search(r"serving the replay at (http://\S+/static/)", line)
            url = found.group(1) if found else None
            assert line or proc.poll() is None, "taskqp view exited early"
        assert url is not None, "the viewer printed no address"
        # the replay lasts 1.2 s: well after it, the process and its server are still up
        time.sleep(4.0)
        assert proc.poll() is None
        with urllib.request.urlopen(url, timeout=10) as page:
            assert page.status == 200 and b"meshcat" in page.read().lower()
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
        assert proc.returncode == 0, out
        assert "viewer stopped" in out
        # the server went with it
        time.sleep(0.5)
        with pytest.raises((urllib.error.URLError, ConnectionError)):
            urllib.request.urlopen(url, timeout=5)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
