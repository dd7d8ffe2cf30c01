"""Tests of rtdic.viz: meshcat replays of run folders, live and as one offline HTML file.

Run folders are made here, short (0.2 s): the paper's two-link arm against its moving spring
wall and a UR5 (example-robot-data meshes) holding a pose. The browser tests open the HTML
replay in headless Chromium and compare its screenshot with the one of an empty meshcat scene
seen from the same camera. Every meshcat server and browser started here is stopped.
"""

import base64
import contextlib
import json
import os
import re
import socket
import subprocess
import tempfile
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

import rtdic
from rtdic import viz
from rtdic.cli import main
from rtdic.errors import RtdicError
from tests.helpers import CONFIGS, PAPER_CONTACT
from tests.viz.helpers import (
    CHROMIUM,
    HEIGHT,
    PROFILE_PREFIX,
    WIDTH,
    link_pixels,
    meshcat_server,
    read_image,
    screenshot,
)

SHORT = ["duration=0.2", "metrics.steady_from=0.1"]
UR5_YAML = """\
name: ur5-hold
duration: 0.2
robot: {example: ur5, task: pose}
initial: {q: [0.0, -1.2, 1.6, -1.9, -1.57, 0.0], v: zero}
plant: {dt: 0.001}
trajectory: {type: constant, value: [0, 0, 0], relative: true}
impedance: {M_m: 1, D_m: 40, K_m: 300}
environment: {type: none}
controllers: [{name: imp, type: impedance, period: 0.002}]
"""
_COMMAND = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)')


# ----------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def two_link_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short run folder of the paper's two-link arm against its moving spring wall."""
    out = tmp_path_factory.mktemp("two_link") / "run"
    rtdic.load_experiment(PAPER_CONTACT, SHORT).run().save(out, figures=False)
    return out


@pytest.fixture(scope="module")
def ur5_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A short run folder of a UR5 (example-robot-data meshes) holding a pose."""
    d = tmp_path_factory.mktemp("ur5")
    (d / "ur5.yaml").write_text(UR5_YAML)
    rtdic.load_experiment(d / "ur5.yaml").run().save(d / "run", figures=False)
    return d / "run"


@pytest.fixture(scope="module")
def two_link_replay(two_link_run: Path) -> viz.Replay:
    """The two-link run prepared for drawing."""
    return viz.load_replay(two_link_run)


@pytest.fixture(scope="module")
def ur5_replay(ur5_run: Path) -> viz.Replay:
    """The UR5 run prepared for drawing."""
    return viz.load_replay(ur5_run)


@pytest.fixture(scope="module")
def two_link_html(two_link_run: Path) -> Path:
    """The two-link run's offline HTML replay."""
    return viz.write_html_replay(two_link_run, two_link_run.parent / "replay.html")


@pytest.fixture(scope="module")
def two_link_browser_html(two_link_run: Path) -> Path:
    """The two-link run's HTML replay of its first controller alone (the browser test's)."""
    return viz.write_html_replay(two_link_run, two_link_run.parent / "one.html", "proposed")


@pytest.fixture(scope="module")
def ur5_browser_html(ur5_html: Path) -> Path:
    """The UR5 run's HTML replay (one controller)."""
    return ur5_html


@pytest.fixture(scope="module")
def ur5_html(ur5_run: Path) -> Path:
    """The UR5 run's offline HTML replay."""
    return viz.write_html_replay(ur5_run, ur5_run.parent / "replay.html")


def _commands(html: str) -> list[dict]:
    """The meshcat commands embedded in a static HTML file, decoded."""
    import umsgpack

    return [umsgpack.unpackb(base64.b64decode(b)) for b in _COMMAND.findall(html)]


def _processes() -> list[tuple[int, int, str, str]]:
    """``(pid, ppid, state, command line)`` of every process, from ``ps``."""
    out = subprocess.run(["ps", "-eo", "pid=,ppid=,stat=,args="], capture_output=True,
                         text=True, check=True).stdout
    rows = []
    for line in out.splitlines():
        pid, ppid, stat, *args = line.split(None, 3)
        rows.append((int(pid), int(ppid), stat, args[0] if args else ""))
    return rows


def _alive(word: str, descendants_only: bool = True) -> list[int]:
    """Live (not zombie) processes whose command line contains ``word`` (ours, by default)."""
    rows = _processes()
    ours = {os.getpid()}
    for _ in range(len(rows)):
        grown = ours | {pid for pid, ppid, _, _ in rows if ppid in ours}
        if grown == ours:
            break
        ours = grown
    return [pid for pid, _, stat, cmd in rows
            if word in cmd and not stat.startswith("Z") and pid != os.getpid()
            and (pid in ours or not descendants_only)]


# ----------------------------------------------------------------------------- replay data
def test_replay_frames_sample_the_log_at_fps(two_link_run: Path, two_link_replay: viz.Replay):
    """Frames are log rows 1/FPS apart, and each visual sits where forward kinematics puts it."""
    r = two_link_replay
    log = rtdic.load_run(two_link_run).logs["proposed"]
    assert r.controller == "proposed"
    assert r.times[0] == 0.0
    np.testing.assert_allclose(np.diff(r.times), 1.0 / viz.FPS, atol=0.005)
    rows = np.searchsorted(log["t"], r.times + log["t"][0] - 1e-12)
    np.testing.assert_array_equal(r.q, log["q"][rows])
    model = r.robot.model
    data, gdata = model.createData(), r.visual_model.createData()
    pin.forwardKinematics(model, data, r.q[-1])
    pin.updateGeometryPlacements(model, data, r.visual_model, gdata)
    for obj, placement in zip(r.visual_model.geometryObjects, gdata.oMg, strict=True):
        np.testing.assert_allclose(r.poses[f"rtdic/robots/proposed/visuals/{obj.name}"][-1],
                                   placement.homogeneous, atol=1e-12)


def test_paths_embed_task_coordinates_in_the_world(two_link_run: Path, two_link_replay):
    """The paths fill the task axes (x, y) with x and x_d; z is the actual z (0 in the plane)."""
    r = two_link_replay
    log = rtdic.load_run(two_link_run).logs["proposed"]
    np.testing.assert_allclose(r.ee_path[:, :2], log["x"], atol=1e-12)
    np.testing.assert_allclose(r.reference_path[:, :2], log["x_d"], atol=1e-12)
    np.testing.assert_allclose(r.reference_path[:, 2], r.ee_path[:, 2], atol=1e-12)
    np.testing.assert_allclose(r.ee_path[:, 2], 0.0, atol=1e-12)


def test_spring_wall_faces_follow_x_e(two_link_run: Path, two_link_replay: viz.Replay):
    """Each axis' wall slab moves with x_e: its face (the side towards the arm) is at x_e."""
    r = two_link_replay
    log = rtdic.load_run(two_link_run).logs["proposed"]
    rows = np.searchsorted(log["t"], r.times + log["t"][0] - 1e-12)
    th = viz.WALL_THICKNESS_M
    assert sorted(r.walls) == ["rtdic/environment/proposed/wall_x",
                               "rtdic/environment/proposed/wall_y"]
    for i, axis in enumerate("xy"):
        path = f"rtdic/environment/proposed/wall_{axis}"
        assert r.walls[path][i] == th
        # direction +1: the wall fills x > x_e, so the slab's near face is at x_e
        face = r.poses[path][:, i, 3] - 0.5 * th
        np.testing.assert_allclose(face, log["x_e"][rows, i], atol=1e-12)


def test_camera_frames_the_robot(two_link_replay: viz.Replay, ur5_replay: viz.Replay):
    """Every visual origin over the motion projects inside the 800x600 view."""
    for r in (two_link_replay, ur5_replay):
        origins = np.concatenate([T[:, :3, 3] for T in r.poses.values()])
        uv = viz.screen_coordinates(origins, r.camera_position, WIDTH, HEIGHT)
        assert np.all((uv >= 0) & (uv <= [WIDTH, HEIGHT])), r.robot.name


def test_screen_coordinates_of_the_view_axis():
    """The origin projects to the image centre; a point up the world z axis, above it."""
    cam = np.array([1.0, -1.0, 0.5])
    uv = viz.screen_coordinates(np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.1]]), cam, 800, 600)
    np.testing.assert_allclose(uv[0], [400.0, 300.0], atol=1e-9)
    assert uv[1, 1] < 300.0 and abs(uv[1, 0] - 400.0) < 1e-9


def test_example_robot_with_locked_joints_has_reduced_visuals():
    """Panda's finger visuals, locked, ride on joint 7 where the full model puts them."""
    robot = rtdic.Robot.from_example("panda", task="position")
    geom = viz.visual_model(robot)
    assert robot.nq == 7
    parents = {g.name: robot.model.names[g.parentJoint] for g in geom.geometryObjects}
    fingers = [n for n in parents if "finger" in n]
    assert fingers and all(parents[n] == "panda_joint7" for n in fingers)
    src = robot.source
    full = pin.buildModelFromXML(src.urdf_xml)
    full_geom = pin.buildGeomFromUrdfString(full, src.urdf_xml, pin.GeometryType.VISUAL,
                                            package_dirs=src.package_dirs)
    q = np.random.default_rng(0).uniform(-1.0, 1.0, robot.nq)
    q_full = src.q_reference.copy()
    for i, name in enumerate(robot.model.names[1:]):
        q_full[full.idx_qs[full.getJointId(name)]] = q[i]
    placements = []
    for model, g, qq in ((robot.model, geom, q), (full, full_geom, q_full)):
        data, gdata = model.createData(), g.createData()
        pin.forwardKinematics(model, data, qq)
        pin.updateGeometryPlacements(model, data, g, gdata)
        placements.append({o.name: m.homogeneous for o, m in zip(g.geometryObjects, gdata.oMg,
                                                                 strict=True)})
    assert placements[0].keys() == placements[1].keys()
    for name, T in placements[0].items():
        np.testing.assert_allclose(T, placements[1][name], atol=1e-12, err_msg=name)


# ----------------------------------------------------------------------------- errors
def test_missing_run_folder_raises(tmp_path: Path):
    """A folder without summary.json is refused with RtdicError, no server started."""
    with pytest.raises(RtdicError, match=r"is not a run folder \(no summary.json\)"):
        viz.write_html_replay(tmp_path / "nothing", tmp_path / "out.html")
    assert not (tmp_path / "out.html").exists()


def test_unknown_controller_raises(two_link_run: Path, tmp_path: Path):
    """An unknown controller name lists the controllers the run has."""
    with pytest.raises(RtdicError, match=r"unknown controller 'nope'; the run has "
                                         r"\['proposed', 'tdic', 'impedance'\]"):
        viz.write_html_replay(two_link_run, tmp_path / "out.html", controller="nope")


def test_unreachable_server_raises(two_link_run: Path, monkeypatch: pytest.MonkeyPatch):
    """A --zmq-url where no meshcat server answers fails fast instead of hanging."""
    monkeypatch.setattr(viz.server, "ZMQ_TIMEOUT_S", 0.3)
    with pytest.raises(RtdicError, match="no meshcat server answers at tcp://127.0.0.1:1"):
        viz.serve_replay(two_link_run, zmq_url="tcp://127.0.0.1:1")


# ----------------------------------------------------------------------------- HTML replay
def test_html_replay_is_self_contained(two_link_html: Path):
    """The file loads no script or stylesheet from the network and embeds meshcat's viewer."""
    html = two_link_html.read_text()
    assert not re.search(r"<script[^>]*\bsrc\s*=", html, re.IGNORECASE)
    assert not re.search(r"<link[^>]*\bhref\s*=\s*[\"']?https?:", html, re.IGNORECASE)
    assert "new MeshCat.Viewer(" in html


def test_html_replay_embeds_the_animation(two_link_html: Path, two_link_run: Path,
                                          two_link_replay: viz.Replay):
    """One animation, played once, a track per moving node, keyframes at FPS, last = last pose."""
    r = two_link_replay
    commands = _commands(two_link_html.read_text())
    [anim] = [c for c in commands if c["type"] == "set_animation"]
    assert anim["options"] == {"play": True, "repetitions": 1}
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    replays = viz.load_replays(two_link_run)
    assert set(clips) == {f"/meshcat/{p}" for q in replays for p in q.poses}
    node = "rtdic/robots/proposed/visuals/link2_0"
    clip = clips[f"/meshcat/{node}"]
    assert clip["fps"] == viz.FPS
    [position] = [t for t in clip["tracks"] if t["name"] == ".position"]
    times = np.array([k["time"] for k in position["keys"]])
    np.testing.assert_allclose(times, r.times * viz.FPS, atol=1e-9)
    np.testing.assert_allclose(position["keys"][-1]["value"], r.poses[node][-1, :3, 3])
    drawn = {c["path"] for c in commands if c["type"] == "set_object"}
    for q in replays:  # each controller's robot path, and its copy of the walls and x_d
        for p in (*[f"/meshcat/{w}" for w in q.walls], f"/meshcat/rtdic/reference/"
                  f"{q.controller}/path", f"/meshcat/rtdic/robots/{q.controller}/ee/path"):
            assert p in drawn


def test_html_replay_draws_meshes_as_triangles(ur5_html: Path, ur5_replay: viz.Replay):
    """Each UR5 visual (a Collada mesh) is sent as coloured triangle meshes, not as a DAE."""
    commands = _commands(ur5_html.read_text())
    objects = [c for c in commands if c["type"] == "set_object"]
    for obj in ur5_replay.visual_model.geometryObjects:
        parts = [c for c in objects if c["path"].startswith(f"/meshcat/rtdic/robots/imp/visuals/"
                                                             f"{obj.name}/part_")]
        assert parts, obj.name
        for c in parts:
            assert c["object"]["geometries"][0]["type"] == "BufferGeometry"


def test_cli_run_html_writes_replay(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    """`rtdic run CONFIG --html` writes replay.html in the run folder and names it."""
    out = tmp_path / "run"
    args = ["run", str(PAPER_CONTACT), "--out", str(out), "--no-plots", "--quiet", "--html",
            "--controller", "proposed"] + [a for s in SHORT for a in ("--set", s)]
    assert main(args) == 0
    assert f"replay: {out / 'replay.html'}" in capsys.readouterr().out
    assert any(c["type"] == "set_animation" for c in _commands((out / "replay.html").read_text()))


def test_cli_view_html(two_link_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    """`rtdic view RUN_DIR --html FILE --controller NAME` replays that controller."""
    out = tmp_path / "view.html"
    assert main(["view", str(two_link_run), "--html", str(out), "--controller", "tdic"]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    assert out.stat().st_size > 100_000


# ----------------------------------------------------------------------------- live replay
def test_serve_replay_plays_in_real_time(two_link_run: Path, capsys: pytest.CaptureFixture[str]):
    """It prints the viewer URL, plays each loop in the log's duration and stops its server."""
    start = time.perf_counter()
    viz.serve_replay(two_link_run, loops=2, wait_for_browser=False, hold=False)
    elapsed = time.perf_counter() - start
    out = capsys.readouterr().out
    assert re.fullmatch(r"meshcat viewer: http://127\.0\.0\.1:\d+/static/\n", out)
    duration = viz.load_replay(two_link_run).times[-1]
    assert elapsed >= 2 * duration
    assert not _alive("meshcat.servers.zmqserver")


def _drain(sock: socket.socket) -> None:
    """Read and discard everything ``sock`` receives until it closes."""
    with contextlib.suppress(OSError):
        while sock.recv(65536):
            pass


def test_serve_replay_waits_for_a_browser(two_link_run: Path, capsys: pytest.CaptureFixture[str]):
    """On its own server it plays only once a viewer connects (a bare websocket here)."""
    done = threading.Event()
    worker = threading.Thread(
        target=lambda: (viz.serve_replay(two_link_run, loops=1, hold=False), done.set()),
        daemon=True)
    worker.start()
    try:
        out = ""
        for _ in range(200):
            out += capsys.readouterr().out
            if "replay starts when one connects" in out:
                break
            time.sleep(0.05)
        port = int(re.search(r"http://127\.0\.0\.1:(\d+)/static/", out).group(1))
        time.sleep(0.5)
        assert not done.is_set()
        with socket.create_connection(("127.0.0.1", port), timeout=5) as ws:
            ws.sendall(b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
                       b"Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                       b"Sec-WebSocket-Version: 13\r\n\r\n")
            assert ws.recv(12) == b"HTTP/1.1 101"
            # like a browser, read the scene and the frames the server sends
            threading.Thread(target=_drain, args=(ws,), daemon=True).start()
            assert done.wait(timeout=20)
    finally:
        worker.join(timeout=30)
    assert not worker.is_alive()
    assert not _alive("meshcat.servers.zmqserver")


def test_serve_replay_draws_in_a_running_server(two_link_run: Path, capsys):
    """With zmq_url the scene goes to that server, which is left running."""
    vis = meshcat_server()
    try:
        viz.serve_replay(two_link_run, zmq_url=vis.window.zmq_url, loops=0, hold=False)
        assert capsys.readouterr().out == f"meshcat viewer: {vis.url()}\n"
        assert vis.window.server_proc.poll() is None
        paths = {c["path"] for c in _commands(vis.static_html()) if c["type"] == "set_object"}
        assert "/meshcat/rtdic/robots/proposed/visuals/link1_0" in paths
    finally:
        viz.close_visualizer(vis)


# ----------------------------------------------------------------------------- browser
@pytest.mark.browser
@pytest.mark.skipif(CHROMIUM is None, reason="needs the chromium executable (headless browser)")
@pytest.mark.parametrize(("robot", "moves"), [("two_link", True), ("ur5", False)])
def test_browser_draws_the_robot(robot: str, moves: bool, request: pytest.FixtureRequest,
                                 empty_scene_png):
    """Headless Chromium draws the robot in its final pose where its links project."""
    # compared with an empty scene from the same camera (the page's "whole robot" preset):
    # along the links nearly every pixel differs; where the two-link arm started (it moves in
    # 0.2 s) almost none does, so the animation played to its end
    html: Path = request.getfixturevalue(f"{robot}_browser_html")
    replay: viz.Replay = request.getfixturevalue(f"{robot}_replay")
    view = viz.page_views([replay]).views["overlay"]["robot"]
    png = html.with_suffix(".png")
    screenshot(html, png, fragment="view=robot")
    shot, empty = read_image(png), empty_scene_png(view)
    assert shot.shape == empty.shape == (HEIGHT, WIDTH, 3)
    # the empty scene is meshcat's viewer, not a blank or error page: a sky-to-navy gradient
    assert empty[20, :, 2].mean() - empty[-20, :, 2].mean() > 50
    changed = np.abs(shot - empty).max(axis=2) > 20
    # where the robot is: its links, as segments between successive joints and to the end
    # effector, projected; a pixel counts when the screenshot differs within 2 px of it
    near = np.zeros_like(changed)
    for du in range(-2, 3):
        for dv in range(-2, 3):
            near[2:-2, 2:-2] |= changed[2 + dv:HEIGHT - 2 + dv, 2 + du:WIDTH - 2 + du]
    last = link_pixels(replay, -1, view)
    first = link_pixels(replay, 0, view)
    # pixels of the first pose farther than 10 px from the last one: where the arm was
    gone = first[np.min(np.linalg.norm(first[:, None] - last[None], axis=2), axis=1) > 10]
    on_robot = near[last[:, 1], last[:, 0]].mean()
    on_start = near[gone[:, 1], gone[:, 0]].mean() if len(gone) else 0.0
    overall = changed.mean()
    print(f"{robot}: changed {on_robot:.1%} of the final pose's pixels, {on_start:.1%} of the "
          f"initial pose's ({len(gone)} px), {overall:.1%} of the image")
    assert on_robot > 0.9
    assert overall > 0.01
    assert (len(gone) > 20) == moves
    if moves:
        assert on_start < 0.3


# ----------------------------------------------------------------------------- every controller
def test_html_replay_shows_every_controller_with_legend_and_clock(two_link_html: Path):
    """The page has a robot, a legend entry (with a toggle) per controller and the clock."""
    html = two_link_html.read_text()
    assert f'id="{viz.html.CLOCK_ID}"' in html and "viewer.animator" in html
    drawn = {c["path"] for c in _commands(html) if c["type"] == "set_object"}
    for name, label in (("proposed", "proposed (TDE + STA)"), ("tdic", "TDIC"),
                        ("impedance", "model-based impedance")):
        assert f'data-path="/meshcat/rtdic/robots/{name}"' in html
        assert f"{label}</label>" in html
        assert f"/meshcat/rtdic/robots/{name}/visuals/link1_0" in drawn


def test_replay_colours_are_the_figures_colours(two_link_html: Path, two_link_run: Path):
    """Each controller's end-effector path has its type's colour, as in the figures."""
    from rtdic.experiments.plots.common import prepare
    from rtdic.sim.loop import RunLog

    replays = viz.load_replays(two_link_run)
    types = {r.controller: r.controller_type for r in replays}
    assert types == {"proposed": "rtdic", "tdic": "tdic", "impedance": "impedance"}
    runs = prepare({n: RunLog(n, {}) for n in types}, types)
    commands = {c["path"]: c for c in _commands(two_link_html.read_text())
                if c["type"] == "set_object"}
    for run, name in zip(runs, types, strict=True):
        material = commands[f"/meshcat/rtdic/robots/{name}/ee/path"]["object"]["materials"][0]
        assert material["color"] == int(run.style.color.lstrip("#"), 16)


def test_live_viewer_plays_until_ctrl_c(two_link_run: Path, monkeypatch: pytest.MonkeyPatch,
                                        capsys: pytest.CaptureFixture[str]):
    """By default the live replay loops until Ctrl-C, then returns and stops its server."""
    sleeps: list[float] = []

    def sleep(seconds: float) -> None:
        sleeps.append(seconds)
        if len(sleeps) > 3 * len(viz.load_replay(two_link_run).times):
            raise KeyboardInterrupt

    monkeypatch.setattr(viz.server, "time", SimpleNamespace(sleep=sleep,
                                                            perf_counter=time.perf_counter))
    viz.serve_replay(two_link_run, wait_for_browser=False)
    assert viz.server.LOOP_PAUSE_S in sleeps  # it played more than once
    assert capsys.readouterr().out.endswith("replay stopped\n")
    assert not _alive("meshcat.servers.zmqserver")


def test_live_viewer_holds_after_its_loops(two_link_run: Path, monkeypatch: pytest.MonkeyPatch,
                                           capsys: pytest.CaptureFixture[str]):
    """With loops=1 it plays once, then holds the viewer up until Ctrl-C."""
    holds = []

    def sleep(seconds: float) -> None:
        if seconds == viz.server.HOLD_POLL_S:
            holds.append(seconds)
            if len(holds) == 3:
                raise KeyboardInterrupt

    monkeypatch.setattr(viz.server, "time", SimpleNamespace(sleep=sleep,
                                                            perf_counter=time.perf_counter))
    viz.serve_replay(two_link_run, loops=1, wait_for_browser=False)
    out = capsys.readouterr().out
    assert "the viewer stays up until Ctrl-C" in out and out.endswith("replay stopped\n")
    assert len(holds) == 3


def test_no_server_or_browser_left_running():
    """No meshcat server or Chromium started by these tests is still alive (run last)."""
    assert not _alive("meshcat.servers.zmqserver")
    assert not _alive("chromium")
    assert not _alive(f"--user-data-dir={tempfile.gettempdir()}/{PROFILE_PREFIX}",
                      descendants_only=False)


@pytest.fixture(scope="module")
def panda_table_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The 4-controller Panda table study (MuJoCo contact), 1 s."""
    out = tmp_path_factory.mktemp("panda_table") / "run"
    exp = rtdic.load_experiment(CONFIGS / "panda_table.yaml", ["duration=1.0",
                                                                         "metrics.steady_from=0.5"])
    exp.run().save(out, figures=False)
    return out


def test_replay_embeds_each_mesh_once(panda_table_run: Path):
    """Four Panda robots: the meshes' triangles are in the page once (≤ 12 MB, was 34.6 MB).

    The other robots' parts are clones the page makes, each in its robot's colour.
    """
    html = viz.write_html_replay(panda_table_run, panda_table_run.parent / "shared.html")
    text = html.read_text()
    assert html.stat().st_size <= 12e6
    parts = [c["path"] for c in _commands(text) if c["type"] == "set_object"
             and "/part_" in c["path"]]
    assert parts and all(p.startswith("/meshcat/rtdic/robots/proposed/") for p in parts)
    clones = json.loads(re.search(r"var clones = (\[.*?\]), made", text).group(1))
    assert len(clones) == 3 * len(parts)
    assert {c[0] for c in clones} == set(parts)
    for part in parts:  # each part's three copies in three robots' colours
        assert len({c[2] for c in clones if c[0] == part}) == 3, part


@pytest.mark.browser
@pytest.mark.skipif(CHROMIUM is None, reason="needs the chromium executable (headless browser)")
def test_browser_draws_shared_meshes_as_the_copies_would(panda_table_run: Path,
                                                         empty_scene_png):
    """Headless Chromium: the page with shared meshes draws where the one with four copies does.

    Compared as the pixels that differ from an empty scene: where the overlaid translucent
    robots coincide, which one's tint shows depends on the order three.js draws them in
    (measured: 0.2–3.5 % of the pixels, more on a loaded machine), not on the geometry.
    """
    shared = viz.write_html_replay(panda_table_run, panda_table_run.parent / "s.html")
    copies = viz.write_html_replay(panda_table_run, panda_table_run.parent / "c.html",
                                   share_meshes=False)
    shots = []
    for page in (shared, copies):
        png = page.with_suffix(".png")
        screenshot(page, png)
        shots.append(read_image(png))
    replays = viz.load_replays(panda_table_run)
    empty = empty_scene_png(viz.page_views(replays).views["side"]["tool"])  # the default
    drawn = [np.abs(shot - empty).max(axis=2) > 20 for shot in shots]
    differ = drawn[0] != drawn[1]
    print(f"drawn: {drawn[0].mean():.1%} / {drawn[1].mean():.1%} of the image, where they "
          f"differ: {differ.mean():.3%}")
    assert drawn[1].mean() > 0.05 and differ.mean() < 0.02  # measured 0.9 %, loaded or not
