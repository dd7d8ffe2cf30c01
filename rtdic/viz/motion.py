"""A run folder prepared for drawing: the robot rebuilt and its motion sampled at the frame rate.

The robot is rebuilt from the run's ``summary.json`` (its URDF or example-robot-data name, the
locked joints) with its own visual geometry, reduced like the model. :func:`load_replay` samples
the log at :data:`~rtdic.viz.scene.FPS` and computes the world pose of every animated node: the
robot's visuals, the reference target and the wall, which moves with the logged ``x_e``. The
reference path ``x_d`` is embedded in the world: the axes a task does not control take the end
effector's actual world coordinate. Each controller has its own copy of the reference and the
walls (below :func:`~rtdic.viz.scene.environment_path` and
:func:`~rtdic.viz.scene.reference_node`), moved by its own log, so that the page can place each
controller's robot and environment side by side.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from rtdic.errors import RtdicError, shown
from rtdic.experiments.output.results import RunFolder, load_run
from rtdic.model.robot import Robot
from rtdic.viz.camera import _camera
from rtdic.viz.scene import FPS, environment_path, reference_node, visual_model, visuals_path

#: Wall slab thickness [m].
WALL_THICKNESS_M = 0.015
#: Extent of a plane task's wall along the axis the task does not use [m].
PLANAR_WALL_HEIGHT_M = 0.05


@dataclass(frozen=True)
class Replay:
    """A run prepared for drawing: robot, visuals and the motion sampled at :data:`FPS`.

    Attributes:
        controller: the controller whose log is replayed.
        controller_type: its ``type`` (:mod:`rtdic.experiments.plots.style` colours it), ``None``
            when the summary does not say.
        robot: the controllers' robot model, rebuilt from the summary.
        visual_model: the robot's visual geometry, reduced like ``robot.model``.
        times: frame times from the start of the log [s], shape ``(K,)``.
        q: joint positions at the frames, shape ``(K, nq)``.
        poses: world pose (4×4, no scaling) of every animated scene node per frame,
            shape ``(K, 4, 4)``, by meshcat path below the visualizer's root: the robot's
            visuals below ``rtdic/robots/<controller>/visuals``, its copy of the reference
            target and of the walls below ``rtdic/reference/<controller>`` and
            ``rtdic/environment/<controller>``.
        scales: mesh scale of the robot's visual nodes (applied once, kept by the animation).
        ee_path: end-effector positions in the world [m], shape ``(N, 3)``.
        reference_path: the reference ``x_d`` embedded in the world [m], shape ``(N, 3)``.
        walls: box size [m] (3,) of each wall node, by meshcat path.
        camera_position: where the camera is (world) [m]; it looks at the world origin.
        body_box: the corners ``[min, max]`` of the box that holds every joint and visual
            origin over the motion (world) [m], shape ``(2, 3)``.
    """

    controller: str
    controller_type: str | None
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
    body_box: np.ndarray


def robot_from_summary(summary: dict[str, Any]) -> Robot:
    """Rebuild the controllers' robot model described by a run's ``summary.json``.

    Args:
        summary: the parsed ``summary.json`` of a run folder.

    Returns:
        The robot, with the same task, end-effector frame and locked joints.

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


def _frame_indices(t: np.ndarray) -> np.ndarray:
    """First log row at or after each ``t[0] + k / FPS`` (every row when the log is sparser)."""
    grid = np.arange(t[0], t[-1] + 0.5 / FPS, 1.0 / FPS)
    idx = np.clip(np.searchsorted(t, grid), 0, len(t) - 1)
    return np.unique(idx)


def _box_pose(center: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = center
    return T


def _walls(
    env: dict[str, Any], x_e: np.ndarray, axes: list[int], ee_path: np.ndarray, size_m: float,
    root: str = environment_path(""),
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Box sizes and per-frame poses of the wall slabs (``x_e`` sampled at the frames).

    The slabs' meshcat paths are below ``root``.
    """
    root = root.rstrip("/")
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
            name = f"{root}/wall_{'xyz'[axis]}"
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
        name = f"{root}/plane"
        sizes[name] = np.array([size_m, size_m, th])
        # the material is behind the outward normal
        poses[name] = np.stack([_box_pose(p - 0.5 * th * n, rotation) for p in x_e])
    elif kind == "scene":  # fixed bodies, placed relative to the initial tool point
        for i, body in enumerate(env.get("bodies") or []):
            name = f"{root}/{body.get('name', f'body{i}')}"
            half = np.broadcast_to(np.asarray(body.get("size", 0.1), float), (3,))
            pos = np.broadcast_to(np.asarray(body.get("position", 0.0), float), (3,))
            pos = pos + (ee_path[0] if body.get("relative", True) else 0.0)
            rotation = pin.rpy.rpyToMatrix(
                np.broadcast_to(np.asarray(body.get("rpy", 0.0), float), (3,)).copy())
            if body.get("shape", "box") == "plane":  # a thin slab below the plane's +z face
                sizes[name] = np.array([2 * half[0], 2 * half[1], th])
                pos = pos - 0.5 * th * rotation[:, 2]
            else:
                sizes[name] = 2.0 * half
            poses[name] = np.tile(_box_pose(pos, rotation), (len(x_e), 1, 1))
    return sizes, poses


def load_replay(run_dir: str | os.PathLike[str], controller: str | None = None) -> Replay:
    """Read a run folder and prepare the replay of one controller (default: the first).

    Args:
        run_dir: the run folder.
        controller: which controller (default: the first of the run).

    Returns:
        The replay, its arrays read-only.

    Raises:
        RtdicError: for a missing or incomplete run folder, an unknown controller or a log
            with no finite sample.
    """
    return _load(run_dir, None if controller is None else [controller], first_only=True)[0]


def load_replays(run_dir: str | os.PathLike[str],
                 controllers: Sequence[str] | None = None) -> list[Replay]:
    """Read a run folder and prepare the replay of several controllers (default: all).

    The robot and its visuals are loaded once and shared by the replays.

    Args:
        run_dir: the run folder.
        controllers: which controllers, in this order (default: every one of the run).

    Returns:
        One replay per controller, its arrays read-only.

    Raises:
        RtdicError: as :func:`load_replay`.
    """
    return _load(run_dir, controllers, first_only=False)


def _load(run_dir: str | os.PathLike[str], controllers: Sequence[str] | None,
          first_only: bool) -> list[Replay]:
    """The replays of ``controllers`` (default: all, or the first when ``first_only``)."""
    run: RunFolder = load_run(run_dir)
    if not run.logs:
        raise RtdicError(f"{run.path}: the run folder has no controller logs")
    names = list(controllers) if controllers else list(run.logs)[: 1 if first_only else None]
    for name in names:
        if name not in run.logs:
            raise RtdicError(f"unknown controller {shown(name)}; the run has {list(run.logs)}")
    robot = robot_from_summary(run.summary)
    geom = visual_model(robot)
    return [_replay(run, name, robot, geom) for name in names]


def _replay(run: RunFolder, name: str, robot: Robot, geom: pin.GeometryModel) -> Replay:
    """The replay of controller ``name`` of ``run``."""
    log = run.logs[name]
    ok = np.all(np.isfinite(log["q"]), axis=1)
    if not ok.any():
        raise RtdicError(f"{run.path / name}: the log has no finite joint positions")
    t, q = log["t"][ok], log["q"][ok]
    if q.shape[1] != robot.nq:
        raise RtdicError(f"{run.path / name}: logged q has {q.shape[1]} joints, the robot "
                         f"{robot.nq}")
    info = run.summary["controllers"].get(name, {}).get("controller", {})
    kind = info.get("type") if isinstance(info, dict) else None
    visuals = visuals_path(name)
    axes = list(robot.task.axes)
    npos = len(axes)

    ee = np.array([robot.placement(qk).translation for qk in q])
    reference = ee.copy()
    reference[:, axes] = log["x_d"][ok][:, :npos]

    frames = _frame_indices(t)
    model, data = robot.model, robot.model.createData()
    gdata = geom.createData()
    poses: dict[str, np.ndarray] = {f"{visuals}/{g.name}": np.empty((len(frames), 4, 4))
                                    for g in geom.geometryObjects}
    bodies: list[np.ndarray] = []  # joint and visual origins over the motion, to frame the camera
    for k, row in enumerate(frames):
        pin.forwardKinematics(model, data, q[row])
        pin.updateGeometryPlacements(model, data, geom, gdata)
        for g, placement in zip(geom.geometryObjects, gdata.oMg, strict=True):
            poses[f"{visuals}/{g.name}"][k] = placement.homogeneous
        bodies.extend(m.translation.copy() for m in [*data.oMi, *gdata.oMg])
    target = np.tile(np.eye(4), (len(frames), 1, 1))
    target[:, :3, 3] = reference[frames]
    poses[f"{reference_node(name)}/target"] = target

    extent = np.vstack([ee, reference, np.array(bodies)])
    span = float(np.max(extent.max(axis=0) - extent.min(axis=0)))
    env = run.summary.get("config", {}).get("environment") or {"type": "none"}
    x_e = log.get("x_e")
    walls: dict[str, np.ndarray] = {}
    if env.get("type", "none") != "none" and x_e is not None:
        walls, wall_poses = _walls(env, x_e[ok][frames], axes, ee, max(0.4, 0.8 * span),
                                   environment_path(name))
        poses.update(wall_poses)
    return Replay(
        controller=name, controller_type=kind if isinstance(kind, str) else None, robot=robot,
        visual_model=geom, times=_frozen(t[frames] - t[0]),
        q=_frozen(q[frames]), poses={k: _frozen(v) for k, v in poses.items()},
        scales={f"{visuals}/{g.name}": _frozen(np.array(g.meshScale, float))
                for g in geom.geometryObjects},
        ee_path=_frozen(ee), reference_path=_frozen(reference),
        walls={k: _frozen(v) for k, v in walls.items()},
        camera_position=_frozen(_camera(extent, axes)),
        body_box=_frozen(np.array([np.min(bodies, axis=0), np.max(bodies, axis=0)])),
    )


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a
