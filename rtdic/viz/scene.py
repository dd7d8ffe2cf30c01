"""The meshcat scene of a replay: the robot's visual geometry, its meshes, paths and wall.

:func:`draw_scene` puts a :class:`~rtdic.viz.motion.Replay` in a meshcat scene (the robot with
its own visuals, meshes sent as triangles, the end-effector and reference paths, the wall and
the camera); :func:`show_frame` moves it to one frame and :func:`animation` makes a meshcat
animation of the whole motion at :data:`FPS`.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from rtdic.errors import RtdicError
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


# --------------------------------------------------------------------------------- drawing
def _subsample(points: np.ndarray) -> np.ndarray:
    step = max(1, int(np.ceil(len(points) / MAX_PATH_POINTS)))
    return np.vstack([points[::step], points[-1:]])


def _scaled(replay: Replay, path: str, T: np.ndarray) -> np.ndarray:
    scale = replay.scales.get(path)
    return T if scale is None else T @ np.diag(np.append(scale, 1.0))


def draw_scene(vis: Any, replay: Replay) -> None:
    """Put the robot, the paths, the wall and the camera of ``replay`` in a meshcat scene.

    Args:
        vis: a ``meshcat.Visualizer``.
        replay: from :func:`~rtdic.viz.motion.load_replay`; objects are placed at its first
            frame.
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
    """Move every animated node of the scene to frame ``k``.

    Args:
        vis: a ``meshcat.Visualizer`` holding the scene drawn by :func:`draw_scene`.
        replay: the replay drawn.
        k: the frame index, ``0 <= k < len(replay.times)``.
    """
    for path, T in replay.poses.items():
        vis[path].set_transform(_scaled(replay, path, T[k]))


def animation(vis: Any, replay: Replay) -> Any:
    """A ``meshcat.animation.Animation`` of the replay, one keyframe per frame at :data:`FPS`.

    Keyframes hold position and orientation only; mesh scales set by :func:`draw_scene` stay.

    Args:
        vis: the ``meshcat.Visualizer`` the animation is for.
        replay: the replay to animate.

    Returns:
        The animation, for ``vis.set_animation``.
    """
    mc = _meshcat()
    anim = mc.Animation(default_framerate=FPS)
    for k, t in enumerate(replay.times):
        with anim.at_frame(vis, float(t) * FPS) as f:
            for path, T in replay.poses.items():
                f[path].set_transform(T[k])
    return anim
