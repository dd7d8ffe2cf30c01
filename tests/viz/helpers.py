"""What the viz tests share: headless-Chromium screenshots and where a robot's links project.

Every Chromium started here runs in its own process group in a fresh profile (its folder name
starts with :data:`PROFILE_PREFIX`) and is killed after its screenshot or its timeout. The
fixture ``empty_scene_png`` is in ``conftest.py``.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import signal
import subprocess
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from rtdic import viz

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
PROFILE_PREFIX = "rtdic-viz-test-"
WIDTH, HEIGHT = 800, 600
BROWSER_TIMEOUT_S = 45  # a good screenshot takes ~6 s; a hung one is killed and retried


def meshcat_server() -> object:
    """A meshcat Visualizer on a server subprocess started by the test."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=DeprecationWarning)
        import meshcat
    with contextlib.redirect_stdout(io.StringIO()):
        return meshcat.Visualizer()


def screenshot(html: Path, png: Path, attempts: int = 4, fragment: str = "") -> None:
    """Render ``html`` in headless Chromium and save a screenshot (its process group killed).

    Headless Chromium with a virtual-time budget occasionally hangs on a loaded machine; a hung
    attempt is killed after 45 s and retried (four attempts) in a fresh profile. ``fragment``:
    the URL's, e.g. ``layout=side`` (the page reads it).
    """
    for attempt in range(attempts):
        try:
            screenshot_once(html, png, fragment)
            return
        except pytest.fail.Exception:
            if attempt == attempts - 1:
                raise


def screenshot_once(html: Path, png: Path, fragment: str = "") -> None:
    """One headless-Chromium screenshot attempt."""
    png.unlink(missing_ok=True)
    url = html.resolve().as_uri() + (f"#{fragment}" if fragment else "")
    with tempfile.TemporaryDirectory(prefix=PROFILE_PREFIX) as profile:
        cmd = [
            CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--use-gl=swiftshader",
            "--enable-unsafe-swiftshader", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", "--no-first-run",
            f"--user-data-dir={profile}", f"--window-size={WIDTH},{HEIGHT}",
            "--virtual-time-budget=5000", f"--screenshot={png}", url,
        ]
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                start_new_session=True)
        timed_out = False
        try:
            _, err = proc.communicate(timeout=BROWSER_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            timed_out = True
        finally:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            if timed_out:
                _, err = proc.communicate()  # reaps it and closes the pipe
    if timed_out:
        pytest.fail(f"chromium took more than {BROWSER_TIMEOUT_S} s")
    if not png.is_file():
        pytest.fail(f"chromium wrote no screenshot: {err.decode(errors='replace')[-2000:]}")


def read_image(png: Path) -> np.ndarray:
    """The RGB pixels of a PNG file, as int16 (differences do not wrap)."""
    from PIL import Image

    with Image.open(png) as im:
        return np.asarray(im.convert("RGB"), dtype=np.int16)


def link_pixels(replay: viz.Replay, k: int, view: viz.View,
            offset: np.ndarray | None = None) -> np.ndarray:
    """Pixels ``(u, v)`` along the robot's links at frame ``k`` seen from ``view``, in the image.

    ``offset``: where the page moved the robot (side by side) [m].

    The links are the segments between successive joints and on to the end effector.
    """
    model = replay.robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, replay.q[k])
    frame = model.frames[replay.robot.frame_id]
    ends = [(data.oMi[model.parents[j]].translation, data.oMi[j].translation)
            for j in range(1, model.njoints)]
    ends.append((data.oMi[frame.parentJoint].translation,
                 data.oMf[replay.robot.frame_id].translation))
    s = np.linspace(0.0, 1.0, 40)[:, None]
    points = np.concatenate([a + s * (b - a) for a, b in ends])
    points = points + (0.0 if offset is None else offset)
    uv = np.round(viz.screen_coordinates(points, view.position, WIDTH, HEIGHT, view.target))
    keep = np.all((uv >= 2) & (uv < [WIDTH - 2, HEIGHT - 2]), axis=1)
    assert keep.mean() > 0.9, "the robot is out of the camera's view"
    return np.unique(uv[keep].astype(int), axis=0)
