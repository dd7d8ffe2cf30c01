"""Task spaces: which Cartesian coordinates of the end-effector frame are controlled.

A task space selects rows of the frame Jacobian expressed ``LOCAL_WORLD_ALIGNED`` (origin at the
frame, axes of the world): the linear rows are the time derivative of the frame position in the
world, the angular rows the angular velocity in the world. For ``"pose"`` tasks the orientation
error is ``log3(R_d Rᵀ)`` (a rotation vector in the world frame), whose time derivative is
``ω_d − ω`` to first order, so ``e`` and ``ė`` stay consistent with the Jacobian rows.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from rtdic.errors import TaskSpaceError, shown

AXIS_NAMES = ("x", "y", "z")
ORIENTATION_NAMES = ("rx", "ry", "rz")

TaskSpec = str | Sequence[str]


class Reference(NamedTuple):
    """A desired task-space state at one instant.

    Attributes:
        x: desired task coordinates, shape ``(m,)``; for ``"pose"`` tasks the last three are
            ``log3(R_d)`` (for logging only: the error uses ``rotation``).
        xdot: desired task velocity ``[m/s | rad/s]``, shape ``(m,)``.
        xddot: desired task acceleration ``[m/s² | rad/s²]``, shape ``(m,)``.
        rotation: desired orientation ``R_d`` (3×3) for ``"pose"`` tasks, else ``None``.
    """

    x: np.ndarray
    xdot: np.ndarray
    xddot: np.ndarray
    rotation: np.ndarray | None = None


@dataclass(frozen=True)
class TaskSpace:
    """The controlled coordinates of a frame.

    Attributes:
        axes: indices (0, 1, 2 for x, y, z) of the controlled world position components.
        orientation: whether the three orientation components are controlled too.
    """

    axes: tuple[int, ...]
    orientation: bool = False

    @classmethod
    def from_spec(cls, spec: TaskSpec | TaskSpace) -> TaskSpace:
        """Build a task space from ``"position"``, ``"pose"`` or a list of axis names.

        Args:
            spec: ``"position"`` (x, y, z), ``"pose"`` (x, y, z and orientation) or a list of
                distinct world-axis names such as ``["x", "y"]``.

        Raises:
            TaskSpaceError: for anything else, naming the valid choices.
        """
        if isinstance(spec, TaskSpace):
            return spec
        if isinstance(spec, str):
            if spec == "position":
                return cls(axes=(0, 1, 2))
            if spec == "pose":
                return cls(axes=(0, 1, 2), orientation=True)
            raise TaskSpaceError(
                f"unknown task {shown(spec)}: use 'position', 'pose' or a list of axes from "
                f"{list(AXIS_NAMES)}"
            )
        if not isinstance(spec, list | tuple):
            raise TaskSpaceError(
                f"task must be 'position', 'pose' or a list of axes from {list(AXIS_NAMES)}, "
                f"got {type(spec).__name__} {shown(spec)}"
            )
        names = list(spec)
        if not names:
            raise TaskSpaceError("task axis list is empty: give at least one of x, y, z")
        axes = []
        for name in names:
            if not isinstance(name, str) or name not in AXIS_NAMES:
                raise TaskSpaceError(
                    f"unknown task axis {shown(name)}: valid axes are {list(AXIS_NAMES)} "
                    f"(or use task 'position' / 'pose')"
                )
            axes.append(AXIS_NAMES.index(name))
        if len(set(axes)) != len(axes):
            raise TaskSpaceError(f"task axes repeat: {names}")
        return cls(axes=tuple(axes))

    @property
    def dim(self) -> int:
        """Number of task coordinates ``m``."""
        return len(self.axes) + (3 if self.orientation else 0)

    @property
    def n_position(self) -> int:
        """Number of position coordinates among the task coordinates."""
        return len(self.axes)

    @property
    def names(self) -> tuple[str, ...]:
        """Names of the task coordinates, e.g. ``("x", "y")``."""
        pos = tuple(AXIS_NAMES[i] for i in self.axes)
        return pos + (ORIENTATION_NAMES if self.orientation else ())

    @property
    def rows(self) -> np.ndarray:
        """Rows of a 6-row ``LOCAL_WORLD_ALIGNED`` Jacobian that this task keeps."""
        extra = (3, 4, 5) if self.orientation else ()
        return np.array(self.axes + extra, dtype=int)

    def spec(self) -> str | list[str]:
        """The specification this task space was built from (for configs and logs)."""
        if self.orientation:
            return "pose"
        if self.axes == (0, 1, 2):
            return "position"
        return [AXIS_NAMES[i] for i in self.axes]

    def coordinates(self, placement: pin.SE3) -> np.ndarray:
        """Task coordinates of a frame placement: position components, then ``log3(R)``."""
        p = placement.translation[list(self.axes)]
        if self.orientation:
            return np.concatenate([p, pin.log3(placement.rotation)])
        return np.array(p)

    def error(self, ref: Reference, placement: pin.SE3) -> np.ndarray:
        """Task error ``e = x_d − x``; orientation part ``log3(R_d Rᵀ)`` (world frame)."""
        e = ref.x[: self.n_position] - placement.translation[list(self.axes)]
        if not self.orientation:
            return np.asarray(e)
        if ref.rotation is None:
            raise TaskSpaceError("a 'pose' task needs a reference with a rotation")
        e_rot = pin.log3(ref.rotation @ placement.rotation.T)
        return np.concatenate([e, e_rot])

    def force_from_world(self, force_world: np.ndarray) -> np.ndarray:
        """Task coordinates of a pure force (no moment) applied at the frame origin [N]."""
        f = np.zeros(self.dim)
        f[: self.n_position] = force_world[list(self.axes)]
        return f
