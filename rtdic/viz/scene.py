"""The meshcat scene of a replay: the robots' visual geometry, their meshes, paths and wall.

:func:`draw_scene` puts one or several :class:`~rtdic.viz.motion.Replay` (the controllers of a
run) in a meshcat scene: one robot per controller, overlaid at the same base and tinted with the
controller's colour (:mod:`rtdic.experiments.plots.style`, as in the figures; semi-transparent when
there are several), each under ``rtdic/robots/<controller>`` with its end-effector path, and its
own copy of the reference path, its target and the walls (under ``rtdic/reference/<controller>``
and ``rtdic/environment/<controller>``: the HTML page moves each controller's three groups side
by side; overlaid, only the :func:`primary` replay's copy is shown), then the camera.
:func:`show_frame` moves the scene to one frame and :func:`animation` makes a meshcat animation
of the whole motion at :data:`FPS`.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from rtdic.errors import RtdicError
from rtdic.experiments.plots.style import ControllerStyle, controller_styles, hex_to_rgb
from rtdic.viz.camera import set_camera

if TYPE_CHECKING:
    from rtdic.model.robot import Robot
    from rtdic.viz.motion import Replay

#: Frames per second of log time in animations and live replays.
FPS = 30.0
#: Most points drawn per path (longer logs are subsampled).
MAX_PATH_POINTS = 2000
#: Root of everything rtdic draws in the meshcat tree.
ROOT = "rtdic"

#: How much of the controller's colour tints a robot's own colours (0: none, 1: flat).
TINT = 0.65
#: Opacity of each robot when several are overlaid.
OVERLAY_OPACITY = 0.55
#: Colour of the reference path and its target (the figures' dotted black reference).
REFERENCE_COLOR = "#222222"
_WALL_COLOR = 0x9E9E9E


#: A mesh part drawn by cloning another one in the page: (source path, target path, colour,
#: opacity), meshcat paths.
Clone = tuple[str, str, int, float]


def robot_path(controller: str) -> str:
    """The meshcat path of one controller's robot and end-effector path."""
    return f"{ROOT}/robots/{controller}"


def visuals_path(controller: str) -> str:
    """The meshcat path below which one controller's robot visuals are."""
    return f"{robot_path(controller)}/visuals"


def environment_path(controller: str) -> str:
    """The meshcat path of one controller's copy of the walls and bodies."""
    return f"{ROOT}/environment/{controller}"


def reference_node(controller: str) -> str:
    """The meshcat path of one controller's copy of the reference path and target."""
    return f"{ROOT}/reference/{controller}"


def lane_paths(controller: str) -> tuple[str, str, str]:
    """The meshcat groups that move together with one controller's robot: robot, walls, x_d."""
    return robot_path(controller), environment_path(controller), reference_node(controller)


def primary(replays: Sequence[Replay]) -> Replay:
    """The replay whose environment is shown when the robots are overlaid: the longest one.

    A diverged run stops early; its walls would stop moving with it.
    """
    return max(replays, key=lambda r: len(r.times))


def replay_styles(replays: Sequence[Replay]) -> dict[str, ControllerStyle]:
    """The style of each replayed controller (as in the figures), by controller name."""
    return controller_styles({r.controller: r.controller_type for r in replays})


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


# --------------------------------------------------------------------------------- geometry
def visual_model(robot: Robot) -> pin.GeometryModel:
    """The visual geometry of ``robot``'s URDF, reduced like its model when joints are locked.

    Args:
        robot: a robot built from a URDF (``robot.source`` set).

    Returns:
        Pinocchio's visual geometry model, its joints those of ``robot.model``.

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


def _material(mc: SimpleNamespace, rgba: Any, tint: tuple[float, float, float] | None = None,
              opacity: float = 1.0) -> Any:
    """A Phong material of colour ``rgba``, mixed by :data:`TINT` towards ``tint``."""
    rgba = np.array(rgba, float)
    if tint is not None:
        rgba[:3] = (1.0 - TINT) * rgba[:3] + TINT * np.asarray(tint)
    rgba[3] = min(rgba[3], opacity)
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


def _draw_visual(vis: Any, mc: SimpleNamespace, loader: Any, obj: pin.GeometryObject,
                 path: str, tint: tuple[float, float, float], opacity: float,
                 share: tuple[str, list[Clone]] | None = None) -> bool:
    """Draw one visual geometry at its node below ``path``; ``False`` when it cannot be drawn.

    ``share = (source path, clones)``: a mesh's triangles are not sent again; each part is
    recorded as a :data:`Clone` of the same part below the source path (the page clones it).
    """
    node = vis[f"{path}/{obj.name}"]
    if obj.meshPath and Path(obj.meshPath).is_file():
        parts = _mesh_parts(obj)
        if parts is not None:
            for i, (vertices, faces, rgba) in enumerate(parts):
                material = _material(mc, rgba, tint, opacity)
                if share is not None:
                    source = vis[f"{share[0]}/{obj.name}/part_{i}"].path.lower()
                    share[1].append((source, node[f"part_{i}"].path.lower(),
                                     int(material.color), float(opacity)))
                    continue
                node[f"part_{i}"].set_object(
                    mc.geometry.TriangularMeshGeometry(vertices, faces), material)
            return True
        shape = loader.loadMeshFromFile(obj)
    else:
        shape = loader.loadPrimitive(obj)
    if shape is None:
        return False
    if type(shape).__name__ == "DaeMeshGeometry":  # pinocchio's Collada object
        shape.path = node.path
        shape.material = _material(mc, obj.meshColor, tint, opacity)
        node.window.send(shape)
    else:
        node.set_object(shape, _material(mc, obj.meshColor, tint, opacity))
    return True


# --------------------------------------------------------------------------------- drawing
def _subsample(points: np.ndarray) -> np.ndarray:
    step = max(1, int(np.ceil(len(points) / MAX_PATH_POINTS)))
    return np.vstack([points[::step], points[-1:]])


def _scaled(replay: Replay, path: str, T: np.ndarray) -> np.ndarray:
    scale = replay.scales.get(path)
    return T if scale is None else T @ np.diag(np.append(scale, 1.0))


def _replays(replays: Replay | Sequence[Replay]) -> list[Replay]:
    return [replays] if not isinstance(replays, Sequence) else list(replays)


def _nodes(replays: Sequence[Replay]) -> list[tuple[str, Replay]]:
    """Every animated node and the replay that moves it (its robot, its walls and target)."""
    return [(path, r) for r in replays for path in r.poses]


def draw_scene(vis: Any, replays: Replay | Sequence[Replay], share_meshes: bool = False,
               page: bool = False) -> list[Clone]:
    """Put the robots, the paths, the wall and the camera of the replays in a meshcat scene.

    Args:
        vis: a ``meshcat.Visualizer``.
        replays: from :func:`~rtdic.viz.motion.load_replays` (or one replay), of the same
            run; objects are placed at their first frame.
        share_meshes: send each mesh's triangles once, with the first robot; the others'
            mesh parts are returned as :data:`Clone` s for the page to make (the offline
            replay, :mod:`rtdic.viz.html`, whose script does it).
        page: for the HTML page, whose script places the camera and shows each environment
            copy or not (by layout); otherwise the camera is placed here and only the
            :func:`primary` replay's environment copy is shown.

    Returns:
        The clones to make (none unless ``share_meshes``).
    """
    mc = _meshcat()
    g = mc.geometry
    runs = _replays(replays)
    styles = replay_styles(runs)
    vis[ROOT].delete()
    opacity = 1.0 if len(runs) == 1 else OVERLAY_OPACITY
    first = runs[0]
    loader = mc.PinocchioVisualizer(first.robot.model, None, first.visual_model)
    clones: list[Clone] = []
    for r in runs:
        style = styles[r.controller]
        tint = hex_to_rgb(style.shade)
        share = (visuals_path(first.controller), clones) if share_meshes and r is not first \
            and r.visual_model is first.visual_model else None
        failed = []
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for obj in r.visual_model.geometryObjects:
                if not _draw_visual(vis, mc, loader, obj, visuals_path(r.controller), tint,
                                    opacity, share):
                    failed.append(obj.name)
        if failed:
            notes = "; ".join(str(w.message).splitlines()[0] for w in caught)
            warnings.warn(f"{r.robot.name}: visuals not drawn: {failed} ({notes})",
                          UserWarning, stacklevel=2)
        _line(vis, g, f"{robot_path(r.controller)}/ee/path", r.ee_path, style.shade)
        _draw_environment(vis, g, r)
        if not page and r is not primary(runs):
            for path in lane_paths(r.controller)[1:]:
                vis[path].set_property("visible", False)
    show_frame(vis, runs, 0)
    if not page:
        set_camera(vis, _camera_position(runs))
    return clones


def _draw_environment(vis: Any, g: Any, r: Replay) -> None:
    """One replay's copy of the reference path, its target and the walls."""
    _line(vis, g, f"{reference_node(r.controller)}/path", r.reference_path, REFERENCE_COLOR)
    radius = 0.01 * max(1.0, float(np.linalg.norm(r.camera_position)))
    vis[f"{reference_node(r.controller)}/target"].set_object(
        g.Sphere(radius), g.MeshLambertMaterial(color=_hex(REFERENCE_COLOR))
    )
    for path, size in r.walls.items():
        vis[path].set_object(
            g.Box(size.tolist()),
            g.MeshLambertMaterial(color=_WALL_COLOR, opacity=0.45, transparent=True),
        )


def _camera_position(replays: Sequence[Replay]) -> np.ndarray:
    """The farthest of the replays' camera positions (they look along the same direction)."""
    return max((r.camera_position for r in replays), key=lambda c: float(np.linalg.norm(c)))


def _hex(color: str) -> int:
    return int(color.lstrip("#"), 16)


def _line(vis: Any, g: Any, path: str, xyz: np.ndarray, color: str) -> None:
    points = _subsample(xyz).T.astype(np.float32)
    vis[path].set_object(
        g.Line(g.PointsGeometry(points), g.LineBasicMaterial(color=_hex(color), linewidth=2))
    )


def show_frame(vis: Any, replays: Replay | Sequence[Replay], k: int) -> None:
    """Move every animated node of the scene to frame ``k`` (a shorter replay's last frame).

    Args:
        vis: a ``meshcat.Visualizer`` holding the scene drawn by :func:`draw_scene`.
        replays: the replays drawn (or one).
        k: the frame index, ``0 <= k`` (frames past a replay's end show its last one).
    """
    for path, r in _nodes(_replays(replays)):
        T = r.poses[path]
        vis[path].set_transform(_scaled(r, path, T[min(k, len(T) - 1)]))


def animation(vis: Any, replays: Replay | Sequence[Replay]) -> Any:
    """A ``meshcat.animation.Animation`` of the replays, one keyframe per frame at :data:`FPS`.

    Keyframes hold position and orientation only; mesh scales set by :func:`draw_scene` stay.

    Args:
        vis: the ``meshcat.Visualizer`` the animation is for.
        replays: the replays to animate (or one).

    Returns:
        The animation, for ``vis.set_animation``.
    """
    mc = _meshcat()
    anim = mc.Animation(default_framerate=FPS)
    runs = _replays(replays)
    nodes = _nodes(runs)
    for r in runs:  # each at its own frame times
        own = [path for path, owner in nodes if owner is r]
        for k, t in enumerate(r.times):
            with anim.at_frame(vis, float(t) * FPS) as f:
                for path in own:
                    f[path].set_transform(r.poses[path][k])
    return anim
