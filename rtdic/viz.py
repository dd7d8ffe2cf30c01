"""Replay of a run folder in meshcat: live on a meshcat server, or as one offline HTML file.

The robot is rebuilt from the run's ``summary.json`` (its URDF or example-robot-data name, the
locked joints) with its own visual geometry (meshes or URDF primitives), reduced like the
model. The scene holds the robot, the end-effector path ``x``, the reference path ``x_d`` (task
coordinates embedded in the world: the axes a task does not control take the end effector's
actual world coordinate) and the wall, which moves with the logged ``x_e``.

* :func:`write_html_replay` builds a meshcat animation (:data:`FPS` frames per second of log
  time) and writes meshcat's ``static_html``: one file, every asset embedded, that plays in a
  browser with no server.
* :func:`serve_replay` starts (or connects to) a meshcat server, prints its URL and plays the
  motion in real time.

Every meshcat server this module starts is stopped before the function returns.
"""

from __future__ import annotations

import contextlib
import io
import os
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pinocchio as pin

from rtdic.errors import RtdicError
from rtdic.results import RunFolder, load_run
from rtdic.robot import Robot

#: Frames per second of log time in animations and live replays.
FPS = 30.0
#: Most points drawn per path (longer logs are subsampled).
MAX_PATH_POINTS = 2000
#: Root of everything rtdic draws in the meshcat tree.
ROOT = "rtdic"
#: Wall slab thickness [m].
WALL_THICKNESS_M = 0.015
#: How long to wait for a meshcat server given by its ZMQ address to answer [s].
ZMQ_TIMEOUT_S = 5.0
#: Extent of a plane task's wall along the axis the task does not use [m].
PLANAR_WALL_HEIGHT_M = 0.05
#: Vertical field of view of meshcat's default camera [deg].
CAMERA_FOV_DEG = 75.0

_EE_COLOR = 0xD62728
_REFERENCE_COLOR = 0x2CA02C
_WALL_COLOR = 0x9E9E9E
_VISUALS = f"{ROOT}/robot/visuals"


def _meshcat() -> SimpleNamespace:
    """Import meshcat (and pinocchio's meshcat visualizer) without its zmq deprecation noise."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r".*zmq\.eventloop", category=DeprecationWarning)
        warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"(zmq|meshcat)")
        try:
            import meshcat
            import meshcat.animation
            import meshcat.geometry
            import meshcat.visualizer
            from pinocchio.visualize import MeshcatVisualizer
        except ImportError as e:  # pragma: no cover - a dependency of the package
            raise RtdicError(f"meshcat is needed for replays: {e}") from e
    return SimpleNamespace(
        Visualizer=meshcat.Visualizer, ViewerWindow=meshcat.visualizer.ViewerWindow,
        geometry=meshcat.geometry,
        Animation=meshcat.animation.Animation,
        PinocchioVisualizer=MeshcatVisualizer,
    )


@dataclass(frozen=True)
class Replay:
    """A run prepared for drawing: robot, visuals and the motion sampled at :data:`FPS`.

    Attributes:
        controller: the controller whose log is replayed.
        robot: the controllers' robot model, rebuilt from the summary.
        visual_model: the robot's visual geometry, reduced like ``robot.model``.
        times: frame times from the start of the log [s], shape ``(K,)``.
        q: joint positions at the frames, shape ``(K, nq)``.
        poses: world pose (4×4, no scaling) of every animated scene node per frame,
            shape ``(K, 4, 4)``, by meshcat path below the visualizer's root.
        scales: mesh scale of the robot's visual nodes (applied once, kept by the animation).
        ee_path: end-effector positions in the world [m], shape ``(N, 3)``.
        reference_path: the reference ``x_d`` embedded in the world [m], shape ``(N, 3)``.
        walls: box size [m] (3,) of each wall node, by meshcat path.
        camera_position: where the camera is (world) [m]; it looks at the world origin.
    """

    controller: str
    robot: Robot
    visual_model: pin.GeometryModel
    times: np.ndarray
    q: np.ndarray
    poses: dict[str, np.ndarray]
    scales: dict[str, np.ndarray]
    ee_path: np.ndarray
    reference_path: np.ndarray
    walls: dict[str, np.ndarray]
    camera_position: np.ndarray


# --------------------------------------------------------------------------------- building
def robot_from_summary(summary: dict[str, Any]) -> Robot:
    """Rebuild the controllers' robot model described by a run's ``summary.json``.

    Raises:
        RtdicError: when the summary has no robot section or its URDF cannot be loaded.
    """
    info = summary.get("robot")
    if not isinstance(info, dict) or "ee_frame" not in info or "task" not in info:
        raise RtdicError("summary.json has no robot section (written by an older rtdic?)")
    locked = list(info.get("locked_joints") or [])
    if info.get("example"):
        return Robot.from_example(
            info["example"], info["ee_frame"], info["task"], info.get("gravity"),
            lock_joints=locked,
        )
    if not info.get("urdf"):
        raise RtdicError("summary.json names neither a URDF file nor an example robot")
    q_ref = info.get("q_reference")
    return Robot.from_urdf(
        info["urdf"], info["ee_frame"], info["task"], info.get("gravity"),
        info.get("package_dirs") or None, lock_joints=locked,
        q_neutral=None if q_ref is None else np.asarray(q_ref, float),
    )


def visual_model(robot: Robot) -> pin.GeometryModel:
    """The visual geometry of ``robot``'s URDF, reduced like its model when joints are locked.

    Raises:
        RtdicError: when the robot has no URDF source or Pinocchio cannot load its visuals
            (a missing mesh file, an unresolved ``package://`` path).
    """
    src = robot.source
    if src is None:
        raise RtdicError(f"{robot.name}: no URDF source, cannot load its visual geometry")
    try:
        full = pin.buildModelFromXML(src.urdf_xml)
        geom = pin.buildGeomFromUrdfString(
            full, src.urdf_xml, pin.GeometryType.VISUAL, package_dirs=list(src.package_dirs)
        )
    except (ValueError, RuntimeError) as e:
        raise RtdicError(
            f"{src.path}: cannot load the visual geometry (package_dirs {src.package_dirs}): {e}"
        ) from e
    if src.locked_joints:
        ids = [full.getJointId(name) for name in src.locked_joints]
        q_ref = pin.neutral(full) if src.q_reference is None else src.q_reference
        reduced, geom = pin.buildReducedModel(full, geom, ids, q_ref)
        if list(reduced.names) != list(robot.model.names):
            raise RtdicError(f"{robot.name}: the reduced visual model does not match the robot")
    return geom


def _frame_indices(t: np.ndarray) -> np.ndarray:
    """First log row at or after each ``t[0] + k / FPS`` (every row when the log is sparser)."""
    grid = np.arange(t[0], t[-1] + 0.5 / FPS, 1.0 / FPS)
    idx = np.clip(np.searchsorted(t, grid), 0, len(t) - 1)
    return np.unique(idx)


def _subsample(points: np.ndarray) -> np.ndarray:
    step = max(1, int(np.ceil(len(points) / MAX_PATH_POINTS)))
    return np.vstack([points[::step], points[-1:]])


def _box_pose(center: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = center
    return T


def _walls(
    env: dict[str, Any], x_e: np.ndarray, axes: list[int], ee_path: np.ndarray, size_m: float
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Box sizes and per-frame poses of the wall slabs (``x_e`` sampled at the frames)."""
    kind = env.get("type", "none")
    sizes: dict[str, np.ndarray] = {}
    poses: dict[str, np.ndarray] = {}
    center = 0.5 * (ee_path.min(axis=0) + ee_path.max(axis=0))
    th = WALL_THICKNESS_M
    if kind == "spring_wall":
        stiffness = np.broadcast_to(np.asarray(env.get("stiffness", 1.0), float), (len(axes),))
        direction = np.broadcast_to(np.asarray(env.get("direction", 1.0), float), (len(axes),))
        for i, axis in enumerate(axes):
            if stiffness[i] <= 0.0:
                continue
            name = f"{ROOT}/environment/wall_{'xyz'[axis]}"
            size = np.full(3, size_m)
            if len(axes) == 2:
                # a plane task: a strip seen edge-on from the camera, not a sheet over the arm
                size[[a for a in range(3) if a not in axes]] = min(size_m, PLANAR_WALL_HEIGHT_M)
            size[axis] = th
            # the wall fills direction·(x − x_e) > 0: its face is at x_e
            centers = np.tile(center, (len(x_e), 1))
            centers[:, axis] = x_e[:, i] + 0.5 * th * direction[i]
            sizes[name] = size
            poses[name] = np.stack([_box_pose(c, np.eye(3)) for c in centers])
    elif kind == "plane_wall":
        n = np.asarray(env["normal"], float)
        n = n / np.linalg.norm(n)
        rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), n).matrix()
        name = f"{ROOT}/environment/plane"
        sizes[name] = np.array([size_m, size_m, th])
        # the material is behind the outward normal
        poses[name] = np.stack([_box_pose(p - 0.5 * th * n, rotation) for p in x_e])
    return sizes, poses


def screen_coordinates(
    points: np.ndarray, camera_position: np.ndarray, width: int = 800, height: int = 600
) -> np.ndarray:
    """Pixel coordinates ``(u, v)`` of world points in meshcat's default camera view.

    The camera sits at ``camera_position``, looks at the world origin with the world ``z``
    axis up, and has a vertical field of view of :data:`CAMERA_FOV_DEG`.

    Args:
        points: world points [m], shape ``(N, 3)``.
        camera_position: camera position [m].
        width: image width [px].
        height: image height [px].

    Returns:
        ``(N, 2)`` pixel coordinates (``u`` right, ``v`` down, from the top-left corner).
    """
    right, up, forward = _camera_axes(camera_position)
    d = np.atleast_2d(points) - camera_position
    depth = d @ forward
    f = 1.0 / np.tan(np.radians(0.5 * CAMERA_FOV_DEG))
    ndc_x = f * (d @ right) / (depth * width / height)
    ndc_y = f * (d @ up) / depth
    return np.column_stack([(1.0 + ndc_x) * 0.5 * width, (1.0 - ndc_y) * 0.5 * height])


def _camera_axes(camera_position: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    forward = -camera_position / np.linalg.norm(camera_position)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    return right, np.cross(right, forward), forward


def _camera(points: np.ndarray, axes: list[int]) -> np.ndarray:
    """A camera position [m] whose 4:3 view holds ``points`` within 80 % of each half-width.

    meshcat 0.3's orbit camera always looks at the world origin (the robot's base). A plane
    task is seen from its normal, tilted a little so that its second axis points up the screen.
    """
    missing = [a for a in range(3) if a not in axes]
    if len(missing) == 1 and len(axes) == 2:
        view = np.zeros(3)
        view[missing[0]] = 1.0
        view[axes[1]] = -0.25
    else:
        view = np.array([1.0, -0.9, 0.7])
    view /= np.linalg.norm(view)
    right, up, _ = _camera_axes(view)
    tan_h = 0.8 * np.tan(np.radians(0.5 * CAMERA_FOV_DEG))
    # depth along the view of each point must exceed its lateral offsets over tan(half fov)
    need = points @ view + np.maximum(np.abs(points @ right) / (tan_h * 4 / 3),
                                      np.abs(points @ up) / tan_h)
    return max(float(need.max()), 0.5) * view


def load_replay(run_dir: str | os.PathLike[str], controller: str | None = None) -> Replay:
    """Read a run folder and prepare the replay of one controller (default: the first).

    Raises:
        RtdicError: for a missing or incomplete run folder, an unknown controller or a log
            with no finite sample.
    """
    run: RunFolder = load_run(run_dir)
    if not run.logs:
        raise RtdicError(f"{run.path}: the run folder has no controller logs")
    name = controller or next(iter(run.logs))
    if name not in run.logs:
        raise RtdicError(f"unknown controller {name!r}; the run has {list(run.logs)}")
    log = run.logs[name]
    ok = np.all(np.isfinite(log["q"]), axis=1)
    if not ok.any():
        raise RtdicError(f"{run.path / name}: the log has no finite joint positions")
    t, q = log["t"][ok], log["q"][ok]
    robot = robot_from_summary(run.summary)
    if q.shape[1] != robot.nq:
        raise RtdicError(f"{run.path / name}: logged q has {q.shape[1]} joints, the robot "
                         f"{robot.nq}")
    geom = visual_model(robot)
    axes = list(robot.task.axes)
    npos = len(axes)

    ee = np.array([robot.placement(qk).translation for qk in q])
    reference = ee.copy()
    reference[:, axes] = log["x_d"][ok][:, :npos]

    frames = _frame_indices(t)
    model, data = robot.model, robot.model.createData()
    gdata = geom.createData()
    poses: dict[str, np.ndarray] = {f"{_VISUALS}/{g.name}": np.empty((len(frames), 4, 4))
                                    for g in geom.geometryObjects}
    bodies: list[np.ndarray] = []  # joint and visual origins over the motion, to frame the camera
    for k, row in enumerate(frames):
        pin.forwardKinematics(model, data, q[row])
        pin.updateGeometryPlacements(model, data, geom, gdata)
        for g, placement in zip(geom.geometryObjects, gdata.oMg, strict=True):
            poses[f"{_VISUALS}/{g.name}"][k] = placement.homogeneous
        bodies.extend(m.translation.copy() for m in [*data.oMi, *gdata.oMg])
    target = np.tile(np.eye(4), (len(frames), 1, 1))
    target[:, :3, 3] = reference[frames]
    poses[f"{ROOT}/reference/target"] = target

    extent = np.vstack([ee, reference, np.array(bodies)])
    span = float(np.max(extent.max(axis=0) - extent.min(axis=0)))
    env = run.summary.get("config", {}).get("environment") or {"type": "none"}
    x_e = log.get("x_e")
    walls: dict[str, np.ndarray] = {}
    if env.get("type", "none") != "none" and x_e is not None:
        walls, wall_poses = _walls(env, x_e[ok][frames], axes, ee, max(0.4, 0.8 * span))
        poses.update(wall_poses)
    return Replay(
        controller=name, robot=robot, visual_model=geom, times=_frozen(t[frames] - t[0]),
        q=_frozen(q[frames]), poses={k: _frozen(v) for k, v in poses.items()},
        scales={f"{_VISUALS}/{g.name}": _frozen(np.array(g.meshScale, float))
                for g in geom.geometryObjects},
        ee_path=_frozen(ee), reference_path=_frozen(reference),
        walls={k: _frozen(v) for k, v in walls.items()},
        camera_position=_frozen(_camera(extent, axes)),
    )


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


# --------------------------------------------------------------------------------- drawing
def _scaled(replay: Replay, path: str, T: np.ndarray) -> np.ndarray:
    scale = replay.scales.get(path)
    return T if scale is None else T @ np.diag(np.append(scale, 1.0))


def set_camera(vis: Any, position: np.ndarray) -> None:
    """Place meshcat's default camera at ``position`` [m] (world); it looks at the origin."""
    vis["/Cameras/default"].set_transform(np.eye(4))
    dx, dy, dz = np.asarray(position, float)
    # the camera node is rotated +90° about x (three.js is y-up): world (x, y, z) = (x, -z, y)
    vis["/Cameras/default/rotated/<object>"].set_property("position", [dx, dz, -dy])


def _material(mc: SimpleNamespace, rgba: Any) -> Any:
    rgba = np.asarray(rgba, float)
    color = int(np.dot(np.round(np.clip(rgba[:3], 0, 1) * 255), [65536, 256, 1]))
    if rgba[3] < 1.0:
        return mc.geometry.MeshPhongMaterial(color=color, transparent=True, opacity=rgba[3])
    return mc.geometry.MeshPhongMaterial(color=color)


def _mesh_parts(obj: pin.GeometryObject) -> list[tuple[np.ndarray, np.ndarray, Any]] | None:
    """Triangles of a visual's mesh file in its frame, one part per colour, read by trimesh.

    meshcat's own Collada loader drops parts of some files (example-robot-data's UR meshes),
    so meshes are sent as triangles. ``None`` when trimesh cannot read the file (Collada
    needs ``pycollada``); the caller then falls back to meshcat's loaders.
    """
    try:
        import trimesh
    except ImportError:  # pragma: no cover - trimesh comes with yourdfpy
        return None
    try:
        scene: Any = trimesh.load(obj.meshPath, force="scene", process=False)
    except Exception:  # trimesh raises anything from its format plugins: fall back
        return None
    groups: dict[tuple[float, ...], list[tuple[np.ndarray, np.ndarray]]] = {}
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        mesh = scene.geometry[name]
        if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
            continue
        rgba = np.asarray(obj.meshColor, float)
        visual = mesh.visual
        if not obj.overrideMaterial and visual is not None and visual.defined:
            material = getattr(visual, "material", None)
            main = getattr(material, "main_color", None) if material is not None else None
            main = getattr(visual, "main_color", None) if main is None else main
            if main is not None:
                rgba = np.asarray(main, float) / 255.0
        key = tuple(np.round(rgba, 3))
        groups.setdefault(key, []).append(
            (trimesh.transform_points(mesh.vertices, transform), np.asarray(mesh.faces))
        )
    parts = []
    for key, meshes in groups.items():
        offsets = np.cumsum([0] + [len(v) for v, _ in meshes[:-1]])
        parts.append((np.vstack([v for v, _ in meshes]),
                      np.vstack([f + o for (_, f), o in zip(meshes, offsets, strict=True)]),
                      key))
    return parts or None


def _draw_visual(vis: Any, mc: SimpleNamespace, loader: Any, obj: pin.GeometryObject) -> bool:
    """Draw one visual geometry at its node; ``False`` when it cannot be drawn."""
    node = vis[f"{_VISUALS}/{obj.name}"]
    if obj.meshPath and Path(obj.meshPath).is_file():
        parts = _mesh_parts(obj)
        if parts is not None:
            for i, (vertices, faces, rgba) in enumerate(parts):
                node[f"part_{i}"].set_object(
                    mc.geometry.TriangularMeshGeometry(vertices, faces), _material(mc, rgba)
                )
            return True
        shape = loader.loadMeshFromFile(obj)
    else:
        shape = loader.loadPrimitive(obj)
    if shape is None:
        return False
    if type(shape).__name__ == "DaeMeshGeometry":  # pinocchio's Collada object
        shape.path = node.path
        if obj.overrideMaterial:
            shape.material = _material(mc, obj.meshColor)
        node.window.send(shape)
    else:
        node.set_object(shape, _material(mc, obj.meshColor))
    return True


def draw_scene(vis: Any, replay: Replay) -> None:
    """Put the robot, the paths, the wall and the camera of ``replay`` in a meshcat scene.

    Args:
        vis: a ``meshcat.Visualizer``.
        replay: from :func:`load_replay`; objects are placed at its first frame.
    """
    mc = _meshcat()
    g = mc.geometry
    vis[ROOT].delete()
    loader = mc.PinocchioVisualizer(replay.robot.model, None, replay.visual_model)
    failed = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for obj in replay.visual_model.geometryObjects:
            if not _draw_visual(vis, mc, loader, obj):
                failed.append(obj.name)
    if failed:
        notes = "; ".join(str(w.message).splitlines()[0] for w in caught)
        warnings.warn(f"{replay.robot.name}: visuals not drawn: {failed} ({notes})",
                      UserWarning, stacklevel=2)
    for name, xyz, color in (("ee", replay.ee_path, _EE_COLOR),
                             ("reference", replay.reference_path, _REFERENCE_COLOR)):
        points = _subsample(xyz).T.astype(np.float32)
        vis[f"{ROOT}/{name}/path"].set_object(
            g.Line(g.PointsGeometry(points), g.LineBasicMaterial(color=color, linewidth=2))
        )
    radius = 0.01 * max(1.0, float(np.linalg.norm(replay.camera_position)))
    vis[f"{ROOT}/reference/target"].set_object(
        g.Sphere(radius), g.MeshLambertMaterial(color=_REFERENCE_COLOR)
    )
    for path, size in replay.walls.items():
        vis[path].set_object(
            g.Box(size.tolist()),
            g.MeshLambertMaterial(color=_WALL_COLOR, opacity=0.45, transparent=True),
        )
    show_frame(vis, replay, 0)
    set_camera(vis, replay.camera_position)


def show_frame(vis: Any, replay: Replay, k: int) -> None:
    """Move every animated node of the scene to frame ``k``."""
    for path, T in replay.poses.items():
        vis[path].set_transform(_scaled(replay, path, T[k]))


def animation(vis: Any, replay: Replay) -> Any:
    """A ``meshcat.animation.Animation`` of the replay, one keyframe per frame at :data:`FPS`.

    Keyframes hold position and orientation only; mesh scales set by :func:`draw_scene` stay.
    """
    mc = _meshcat()
    anim = mc.Animation(default_framerate=FPS)
    for k, t in enumerate(replay.times):
        with anim.at_frame(vis, float(t) * FPS) as f:
            for path, T in replay.poses.items():
                f[path].set_transform(T[k])
    return anim


# --------------------------------------------------------------------------------- servers
def _start_server() -> Any:
    """A ``meshcat.Visualizer`` on a new server subprocess (meshcat's banner suppressed)."""
    mc = _meshcat()
    with contextlib.redirect_stdout(io.StringIO()):
        try:
            return mc.Visualizer()
        except RuntimeError as e:
            raise RtdicError(f"cannot start a meshcat server: {e}") from e


def _connect(zmq_url: str) -> Any:
    """A ``meshcat.Visualizer`` on the running server at ``zmq_url``.

    Raises:
        RtdicError: when nothing answers there within :data:`ZMQ_TIMEOUT_S` (meshcat itself
            would wait forever).
    """
    import zmq

    mc = _meshcat()
    probe: Any = zmq.Context.instance().socket(zmq.REQ)
    probe.setsockopt(zmq.LINGER, 0)
    probe.setsockopt(zmq.RCVTIMEO, int(1000 * ZMQ_TIMEOUT_S))
    try:
        probe.connect(zmq_url)
        probe.send(b"url")
        web_url = probe.recv().decode("utf-8")
    except zmq.ZMQError as e:
        raise RtdicError(f"no meshcat server answers at {zmq_url}: {e}") from e
    finally:
        probe.close()
    # meshcat's ViewerWindow(zmq_url) opens a socket it never closes (and prints a banner):
    # build the window on one fresh socket instead
    window = mc.ViewerWindow.__new__(mc.ViewerWindow)
    window.server_proc, window.zmq_url, window.web_url = None, zmq_url, web_url
    window.connect_zmq()
    return mc.Visualizer(window=window)


def _wait_for_browser(vis: Any) -> None:
    """Block until a browser shows the viewer (meshcat's ``wait``), then reconnect.

    The server answers ``wait`` outside its ZMQ event stream, after which it can miss the next
    request (the replay then hangs on its first frame); a fresh connection wakes it up.
    """
    vis.wait()
    vis.window.zmq_socket.close(linger=0)
    vis.window.connect_zmq()


def close_visualizer(vis: Any) -> None:
    """Close the visualizer's socket and stop its server if this process started it."""
    window = vis.window
    with contextlib.suppress(Exception):
        window.zmq_socket.close(linger=0)
    proc = getattr(window, "server_proc", None)
    if proc is not None:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()
        window.server_proc = None


# --------------------------------------------------------------------------------- commands
def write_html_replay(
    run_dir: str | os.PathLike[str], html_path: str | os.PathLike[str],
    controller: str | None = None, *, loop: bool = False,
) -> Path:
    """Write one self-contained HTML file that replays a run in a browser, offline.

    A meshcat server runs only while the scene is built (meshcat's ``static_html`` comes from
    it) and is stopped before returning.

    Args:
        run_dir: the run folder.
        html_path: the file to write (parent folders are created).
        controller: which controller (default: the first of the run).
        loop: repeat the animation forever; by default it plays once and holds the last
            frame (meshcat's Animations menu plays it again).

    Returns:
        The path written.

    Raises:
        RtdicError: for a missing run folder, an unknown controller or robot files that
            cannot be loaded.
    """
    replay = load_replay(run_dir, controller)
    vis = _start_server()
    try:
        draw_scene(vis, replay)
        vis.set_animation(animation(vis, replay), play=True,
                          repetitions=float("inf") if loop else 1)
        html = vis.static_html()
    finally:
        close_visualizer(vis)
    out = Path(html_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(html, encoding="utf-8")
    return out


def serve_replay(
    run_dir: str | os.PathLike[str], controller: str | None = None,
    zmq_url: str | None = None, loops: int = 1, *, wait_for_browser: bool | None = None,
) -> None:
    """Show a run in a meshcat viewer and play it in real time.

    Prints the viewer's URL first. The scene also holds the animation (paused), so a browser
    that connects to a persistent server later can replay it from meshcat's Animations menu.

    Args:
        run_dir: the run folder.
        controller: which controller (default: the first of the run).
        zmq_url: a running meshcat server (``meshcat-server``) to draw in; ``None`` starts a
            server for the duration of the call.
        loops: how many times to play the motion.
        wait_for_browser: play only once a browser shows the viewer (it blocks until then);
            ``None`` waits when this call starts the server, whose URL nobody has opened yet.

    Raises:
        RtdicError: as :func:`write_html_replay`, or when no server answers at ``zmq_url``.
    """
    if loops < 0:
        raise RtdicError(f"loops must be >= 0, got {loops}")
    replay = load_replay(run_dir, controller)
    vis = _start_server() if zmq_url is None else _connect(zmq_url)
    try:
        print(f"meshcat viewer: {vis.url()}", flush=True)
        draw_scene(vis, replay)
        vis.set_animation(animation(vis, replay), play=False)
        if wait_for_browser or (wait_for_browser is None and zmq_url is None):
            print("open it in a browser: the replay starts when one connects (Ctrl-C stops)",
                  flush=True)
            _wait_for_browser(vis)
        for _ in range(loops):
            start = time.perf_counter()
            for k, t in enumerate(replay.times):
                time.sleep(max(0.0, start + float(t) - time.perf_counter()))
                show_frame(vis, replay, k)
    finally:
        close_visualizer(vis)
