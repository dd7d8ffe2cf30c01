"""Tests of the HTML replay's layouts and camera presets (issue 24: replays that compare).

A UR5 (example-robot-data meshes) under three controllers of three colours holds its pose on a
plane wall for 0.2 s. The layouts and presets are checked as numbers (where the robots go, what
each preset sees) and in headless Chromium: side by side, each robot's links show its own
controller's tint; overlaid, nothing is drawn where the side-by-side robots would be.
"""

from pathlib import Path

import numpy as np
import pytest

import rtdic
from rtdic import viz
from rtdic.experiments.plots.style import hex_to_rgb
from tests.viz.helpers import CHROMIUM, HEIGHT, WIDTH, link_pixels, read_image, screenshot

UR5_WALL_YAML = """\
name: ur5-three
duration: 0.2
robot: {example: ur5, task: position}
initial: {q: [0.0, -1.2, 1.6, -1.9, -1.57, 0.0], v: zero}
plant: {dt: 0.001}
trajectory: {type: constant, value: [0, 0, -0.005], relative: true}
impedance: {M_m: 1, D_m: 40, K_m: 300}
environment: {type: plane_wall, normal: [0, 0, 1], stiffness: 2000,
              location: {type: constant, value: [0, 0, 0], relative: true}}
controllers:
  - {name: proposed, type: rtdic, period: 0.002, delay: 0.002, m_bar: auto,
     sta: {gamma01: 15, gamma02: 0.1, gamma11: 0.03, gamma12: 0.03}}
  - {name: tdic, type: tdic, period: 0.002, delay: 0.002, m_bar: auto}
  - {name: imp, type: impedance, period: 0.002}
"""


@pytest.fixture(scope="module")
def ur5_three(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[viz.Replay]]:
    """A run folder of a UR5 on a plane wall under three controllers, and its replays."""
    d = tmp_path_factory.mktemp("ur5_three")
    (d / "ur5.yaml").write_text(UR5_WALL_YAML)
    rtdic.load_experiment(d / "ur5.yaml").run().save(d / "run", figures=False)
    return d / "run", viz.load_replays(d / "run")


@pytest.fixture(scope="module")
def ur5_three_html(ur5_three) -> Path:
    """The three-controller UR5 run's HTML replay."""
    run, _ = ur5_three
    return viz.write_html_replay(run, run.parent / "replay.html")


def _scene_box(r: viz.Replay, offset: np.ndarray) -> np.ndarray:
    return viz.views._scene_points(r) + offset


# ----------------------------------------------------------------------------- numbers
def test_side_by_side_robots_do_not_overlap(ur5_three):
    """Side by side, the robots go along a horizontal axis, each box clear of the next."""
    _, replays = ur5_three
    views = viz.page_views(replays)
    axis = views.lane_axis
    assert abs(axis[2]) < 1e-12 and np.isclose(np.linalg.norm(axis), 1.0)
    np.testing.assert_array_equal(views.offsets["proposed"], 0.0)
    spans = [(_scene_box(r, views.offsets[r.controller]) @ axis) for r in replays]
    for a, b in zip(spans, spans[1:], strict=False):
        assert b.min() > a.max()  # the next robot's box starts after this one's ends
    for name, preset in views.views["side"].items():  # left to right on screen, all presets
        right = np.cross(preset.target - preset.position, [0.0, 0.0, 1.0])
        assert np.isclose(abs(right @ axis), np.linalg.norm(right)), name


def test_tool_view_sees_the_tool_and_the_contact_from_the_front(ur5_three):
    """The default preset frames every tool path from above the wall, beyond the tool."""
    _, replays = ur5_three
    views = viz.page_views(replays)
    for layout, presets in views.views.items():
        tool = presets["tool"]
        offsets = views.offsets if layout == "side" else {r.controller: 0 for r in replays}
        paths = np.vstack([np.vstack([r.ee_path, r.reference_path]) + offsets[r.controller]
                           for r in replays])
        uv = viz.screen_coordinates(paths, tool.position, WIDTH, HEIGHT, tool.target)
        assert np.all((uv > 0.05 * np.array([WIDTH, HEIGHT]))
                      & (uv < 0.95 * np.array([WIDTH, HEIGHT]))), layout
        look = tool.position - tool.target
        assert look[2] > 0.3 * np.linalg.norm(look)  # above the wall (its normal is +z)
        tip = replays[0].ee_path[0]  # beyond the tool, seen from the robot's base
        assert look[:2] @ tip[:2] > 0, layout
    # it fits the tool: the tool paths' box fills the overlaid view's width or height, unless
    # the camera is as near as it gets (here: a pose held, a path of a few millimetres)
    overlay = views.views["overlay"]["tool"]
    box = viz.views._corners(np.vstack([r.ee_path for r in replays]), viz.views.TOOL_MARGIN_M)
    uv = viz.screen_coordinates(box, overlay.position, WIDTH, HEIGHT, overlay.target)
    distance = np.linalg.norm(overlay.position - overlay.target)
    assert np.ptp(uv, axis=0).max() > 0.2 * WIDTH
    assert np.isclose(distance, viz.views.TOOL_MIN_DISTANCE_M) or \
        np.ptp(uv, axis=0).max() > 0.6 * WIDTH


def test_page_has_the_layout_and_view_controls(ur5_three_html: Path):
    """The page has a button per layout and preset, reads them from its URL and embeds them."""
    html = ur5_three_html.read_text()
    for layout in viz.LAYOUTS:
        assert f'data-layout="{layout}"' in html
    for preset in viz.PRESETS:
        assert f'data-view="{preset}"' in html
    assert "location.hash" in html and 'id="rtdic-solid"' in html
    assert '"layout": "side"' in html  # several controllers open side by side


# ----------------------------------------------------------------------------- browser
def _classes(image: np.ndarray, colours: list[str]) -> np.ndarray:
    """Index of the nearest colour (by chroma direction) of each pixel, -1 when unsaturated."""
    rgb = image.astype(float)
    chroma = rgb - rgb.mean(axis=2, keepdims=True)
    refs = np.array([hex_to_rgb(c) for c in colours])
    refs = refs - refs.mean(axis=1, keepdims=True)
    refs /= np.linalg.norm(refs, axis=1, keepdims=True)
    norm = np.linalg.norm(chroma, axis=2)
    out = np.argmax(chroma @ refs.T, axis=2)
    out[norm < 25] = -1
    return out


@pytest.mark.browser
@pytest.mark.skipif(CHROMIUM is None, reason="needs the chromium executable (headless browser)")
def test_browser_side_by_side_shows_each_controller_in_its_colour(
        ur5_three, ur5_three_html: Path, empty_scene_png):  # noqa: F811 - the fixture
    """Side by side, each robot's links show its controller's tint; overlaid, all are at one.

    Compared where each robot's links project (within 2 px): side by side, most of each
    robot's link pixels differ from the empty scene and take its own controller's colour
    (nearest by chroma), not the others'; overlaid (coincident translucent robots, whose
    mixed tint depends on the draw order, so not compared), the first robot's place is drawn
    and the other robots' side-by-side places, seen from that camera, are empty.
    """
    _, replays = ur5_three
    views = viz.page_views(replays)
    colours = [s.shade for s in viz.replay_styles(replays).values()]
    side = views.views["side"]["robot"]
    png = ur5_three_html.with_name("side.png")
    screenshot(ur5_three_html, png, fragment="layout=side&view=robot")
    shot, empty = read_image(png), empty_scene_png(side)
    drawn = np.abs(shot - empty).max(axis=2) > 20
    classes = _classes(shot, colours)
    for i, r in enumerate(replays):
        uv = link_pixels(r, -1, side, views.offsets[r.controller])
        own = classes[uv[:, 1], uv[:, 0]]
        share = [(own == j).mean() for j in range(len(replays))]
        print(f"{r.controller}: drawn {drawn[uv[:, 1], uv[:, 0]].mean():.0%}, colours "
              f"{', '.join(f'{s:.0%}' for s in share)}")
        assert drawn[uv[:, 1], uv[:, 0]].mean() > 0.6, r.controller
        assert share[i] > 0.4 and share[i] > 2 * max(s for j, s in enumerate(share) if j != i)

    overlaid = views.views["overlay"]["robot"]
    png = ur5_three_html.with_name("overlay.png")
    screenshot(ur5_three_html, png, fragment="layout=overlay&view=robot")
    drawn = np.abs(read_image(png) - empty_scene_png(overlaid)).max(axis=2) > 20
    first = link_pixels(replays[0], -1, overlaid)
    assert drawn[first[:, 1], first[:, 0]].mean() > 0.6
    for r in replays[1:]:
        uv = viz.screen_coordinates(_pixel_points(r) + views.offsets[r.controller],
                                    overlaid.position, WIDTH, HEIGHT, overlaid.target)
        uv = np.round(uv[np.all((uv >= 0) & (uv < [WIDTH, HEIGHT]), axis=1)]).astype(int)
        uv = np.minimum(uv, [WIDTH - 1, HEIGHT - 1])
        if len(uv):
            assert drawn[uv[:, 1], uv[:, 0]].mean() < 0.2, r.controller


def _pixel_points(r: viz.Replay) -> np.ndarray:
    """Joint origins of the robot's last pose (world) [m]."""
    import pinocchio as pin

    data = r.robot.model.createData()
    pin.forwardKinematics(r.robot.model, data, r.q[-1])
    return np.array([m.translation for m in data.oMi[1:]])
