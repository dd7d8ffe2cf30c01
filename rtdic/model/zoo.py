"""The robot zoo: every example-robot-data loader, what rtdic makes of it, and what holds.

One source for ``rtdic robots`` and ``tests/model/test_zoo.py``: :data:`ZOO` says, for each
fixed-base loader with a URDF, the DOF, task and end-effector frame rtdic gives it and that it
holds its pose for 1 s under the proposed law (checked by the test on every run of the suite),
and :data:`CANNOT_WORK` the typed error of those that cannot work. :func:`describe` loads a
robot and reports what it is (joints, DOF, default frame, whether a pose task is possible).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from rtdic.errors import FrameError, RtdicError, SingularityError, UrdfError
from rtdic.model.examples import EXAMPLE_DEFAULTS, ExampleDefaults
from rtdic.model.robot import Robot

#: What each working robot gets and holds: (DOF after locking, task, end-effector frame).
ZOO: dict[str, tuple[int, str | list[str], str]] = {
    "ur3": (6, "pose", "tool0"),
    "ur3_gripper": (6, "pose", "tool0"),
    "ur3_limited": (6, "pose", "tool0"),
    "ur5": (6, "pose", "tool0"),
    "ur5_gripper": (6, "pose", "tool0"),
    "ur5_limited": (6, "pose", "tool0"),
    "ur10": (6, "pose", "tool0"),
    "ur10_limited": (6, "pose", "tool0"),
    "panda": (7, "pose", "panda_hand_tcp"),
    "panda_collision": (7, "pose", "panda_hand_tcp"),
    "kinova": (6, "pose", "j2s6s200_end_effector"),
    "xarm7": (7, "pose", "link_eef"),
    "z1": (6, "pose", "gripperStator"),
    "bravo7_gripper": (6, "pose", "grasping_poing"),
    "bravo7_no_ee": (6, "pose", "end_effector_ball"),
    "talos_arm": (6, "pose", "gripper_left_base_link"),
    "so100": (6, "position", "gripper"),
    "so101": (5, "position", "gripper_frame_link"),
    "finger_edu": (3, "position", "finger_tip_link"),
    "asr_twodof": (2, ["x", "y"], "Tip"),
    "double_pendulum_simple": (2, ["y", "z"], "link3"),
}

#: Robots that cannot work: the error and a fragment of its message.
CANNOT_WORK: dict[str, tuple[type[Exception], str]] = {
    "allegro_right_hand": (UrdfError, "triangle inequality"),
    "allegro_left_hand": (UrdfError, "triangle inequality"),
    "alex_psyonic_hands": (UrdfError, "triangle inequality"),
    "baxter": (FrameError, "no end-effector frame given"),
    "alex_nub_hands": (FrameError, "no end-effector frame given"),
    "alex_sake_hands": (FrameError, "no end-effector frame given"),
    "tiago_pro": (FrameError, "no end-effector frame given"),
    "tiago": (FrameError, "no end-effector frame given"),
    "tiago_dual": (FrameError, "no end-effector frame given"),
    "tiago_no_hand": (FrameError, "no end-effector frame given"),
    "double_pendulum": (SingularityError, "task Jacobian is singular"),
    "double_pendulum_continuous": (SingularityError, "task Jacobian is singular"),
}

#: Why a robot of :data:`CANNOT_WORK` fails, by its error (what ``rtdic robots`` says).
WHY: dict[type[Exception], str] = {
    UrdfError: "link inertias violate the triangle inequality (no rigid body has them)",
    FrameError: "a branched tree: give robot.ee_frame (one of its frames)",
    SingularityError: "no frame beyond the last joint's axis, so no 2-axis task has full rank",
}

#: An end-effector frame for each tree robot (any frame of the arm's chain would do).
TREE_FRAMES = {"baxter": "left_gripper", "alex_nub_hands": "LeftGripperYawLink"}


def _defaults(name: str) -> ExampleDefaults:
    return EXAMPLE_DEFAULTS.get(name, ExampleDefaults(None))


def floating(name: str) -> bool:
    """Whether the loader attaches a free flyer that rtdic cannot drop (a floating base)."""
    from example_robot_data.robots_loader import ROBOTS

    return bool(getattr(ROBOTS[name], "free_flyer", False)) and not _defaults(name).fixed_base


def _rank(rows: np.ndarray) -> int:
    s = np.linalg.svd(rows, compute_uv=False)
    return int(np.sum(s > 1e-6 * max(s[0], 1e-12)))


def choose_task(robot: Robot) -> str | list[str]:
    """The task the rank of the end effector's Jacobian allows at the reference posture.

    Rank 6: ``pose``; a full-rank position block: ``position``; else the two world axes whose
    Jacobian rows are best conditioned.
    """
    J = pin.computeFrameJacobian(robot.model, robot.model.createData(), robot.q_neutral,
                                 robot.frame_id, pin.LOCAL_WORLD_ALIGNED)
    if _rank(J) == 6:
        return "pose"
    if _rank(J[:3]) == 3:
        return "position"
    pairs = [(i, j) for i in range(3) for j in range(i + 1, 3)]
    best = max(pairs, key=lambda p: np.linalg.svd(J[list(p)], compute_uv=False)[-1])
    return ["xyz"[i] for i in best]


class ZooEntry(NamedTuple):
    """One example robot as ``rtdic robots`` lists it.

    Attributes:
        name: the loader's name (``robot.example``).
        dof: joints after locking (``None`` when it does not load).
        joints: the joints' kinds, e.g. ``"4 revolute, 2 continuous"``.
        ee_frame: the default end-effector frame.
        task: the task its Jacobian's rank allows at the reference posture.
        status: ``holds`` (the zoo test's 1 s hold), or why it cannot work.
    """

    name: str
    dof: int | None
    joints: str
    ee_frame: str
    task: str
    status: str


_KINDS = {"RX": "revolute", "RY": "revolute", "RZ": "revolute",
          "RevoluteUnaligned": "revolute", "PX": "prismatic", "PY": "prismatic",
          "PZ": "prismatic", "PrismaticUnaligned": "prismatic", "RUBX": "continuous",
          "RUBY": "continuous", "RUBZ": "continuous",
          "RevoluteUnboundedUnaligned": "continuous"}


def joint_kinds(model: pin.Model) -> str:
    """``"5 revolute, 2 continuous"``: the model's joints by kind."""
    kinds: dict[str, int] = {}
    for j in model.joints[1:]:
        kind = _KINDS.get(j.shortname().removeprefix("JointModel"), j.shortname())
        kinds[kind] = kinds.get(kind, 0) + 1
    return ", ".join(f"{n} {k}" for k, n in kinds.items())


def describe(name: str) -> ZooEntry:
    """Load example robot ``name`` as rtdic does and say what it is and whether it holds."""
    if floating(name):
        return ZooEntry(name, None, "-", "-", "-", "floating base (rtdic is fixed-base)")
    try:
        robot = Robot.from_example(name, task=["x"])
        task = choose_task(robot)
    except RtdicError as e:
        why = WHY.get(type(e), str(e).split(";")[0])
        return ZooEntry(name, None, "-", "-", "-", f"{type(e).__name__}: {why}")
    status = "holds its pose (tests/model/test_zoo.py)" if name in ZOO else "not in the zoo test"
    if name in CANNOT_WORK:
        error = CANNOT_WORK[name][0]
        status = f"{error.__name__}: {WHY[error]}"
    spec = task if isinstance(task, str) else "[" + ", ".join(task) + "]"
    return ZooEntry(name, robot.nv, joint_kinds(robot.model), robot.ee_frame, spec, status)


def list_robots(names: list[str] | None = None) -> list[ZooEntry]:
    """Every example robot (or ``names``), the ones that load first, each described."""
    from example_robot_data.robots_loader import ROBOTS

    chosen = sorted(ROBOTS) if names is None else names
    return sorted((describe(n) for n in chosen), key=lambda e: (e.dof is None, e.name))


def zoo_table(entries: list[ZooEntry]) -> list[str]:
    """The lines ``rtdic robots`` prints: a table of the robots, the floating ones in one line."""
    rows = [e for e in entries if not e.status.startswith("floating")]
    head = ("robot", "DOF", "joints", "default ee frame", "task", "status")
    cells = [head] + [(e.name, "-" if e.dof is None else str(e.dof), e.joints, e.ee_frame,
                       e.task, e.status) for e in rows]
    widths = [max(len(c[i]) for c in cells) for i in range(len(head) - 1)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row[:-1], widths, strict=True)) + "  " + row[-1]
             for row in cells]
    floating_names = [e.name for e in entries if e.status.startswith("floating")]
    if floating_names:
        lines.append(f"floating base (rtdic is fixed-base), {len(floating_names)}: "
                     + ", ".join(floating_names))
    lines.append("task: what the end effector's Jacobian rank allows at the reference posture "
                 "(pose needs rank 6); use one as robot.example")
    return lines
