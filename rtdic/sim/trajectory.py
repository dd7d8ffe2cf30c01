"""Reference trajectories ``x_d(t), ẋ_d(t), ẍ_d(t)`` in task coordinates.

A trajectory of position-like coordinates has ``sample(t) -> (x, ẋ, ẍ)``; a
:class:`TaskTrajectory` wraps one for a task space, adding a fixed orientation for ``"pose"``
tasks, and returns :class:`~rtdic.model.task_space.Reference` objects.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
import pinocchio as pin

from rtdic.errors import ParameterError
from rtdic.model.task_space import Reference, TaskSpace
from rtdic.validation import as_rotation, as_time, as_times, as_vector


class PathFunction(Protocol):
    """A smooth vector function of time with its first two derivatives."""

    @property
    def dim(self) -> int:
        """Number of axes."""
        ...

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Value, first and second time derivative at ``t`` [s]."""
        ...

    def sample_many(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`sample` at each time of ``ts``; arrays of shape ``(len(ts), dim)``."""
        ...


@dataclass(frozen=True)
class Cosine:
    """``offset + amplitude · cos(ω t + phase)`` per axis.

    Attributes:
        offset: constant part [m].
        amplitude: amplitude [m].
        omega: angular frequency [rad/s].
        phase: phase [rad].
    """

    offset: np.ndarray
    amplitude: np.ndarray
    omega: np.ndarray
    phase: np.ndarray

    @classmethod
    def create(
        cls, offset: object, amplitude: object, omega: object, dim: int, phase: object = 0.0
    ) -> Cosine:
        """Validated cosine path of ``dim`` axes; scalars broadcast."""
        return cls(
            offset=as_vector(offset, dim, "offset"),
            amplitude=as_vector(amplitude, dim, "amplitude"),
            omega=as_vector(omega, dim, "omega"),
            phase=as_vector(phase, dim, "phase"),
        )

    @property
    def dim(self) -> int:
        """Number of axes."""
        return int(self.offset.size)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Value [m], velocity [m/s] and acceleration [m/s²] at ``t`` [s].

        Raises:
            ParameterError: ``t`` not a finite real number.
        """
        return self._at(as_time(t))

    def _at(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        arg = self.omega * t + self.phase
        c, s = np.cos(arg), np.sin(arg)
        return (
            self.offset + self.amplitude * c,
            -self.amplitude * self.omega * s,
            -self.amplitude * self.omega**2 * c,
        )

    def sample_many(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`sample` at each time of ``ts``; arrays of shape ``(len(ts), dim)``."""
        return self._at(as_times(ts)[:, None])


@dataclass(frozen=True)
class Constant:
    """A constant point.

    Attributes:
        value: the point [m].
    """

    value: np.ndarray

    @property
    def dim(self) -> int:
        """Number of axes."""
        return int(self.value.size)

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The point, zero velocity, zero acceleration (``t`` [s] checked as for a cosine)."""
        as_time(t)
        z = np.zeros_like(self.value)
        return self.value.copy(), z, z.copy()

    def sample_many(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`sample` at each time of ``ts``; arrays of shape ``(len(ts), dim)``."""
        x = np.tile(self.value, (len(as_times(ts)), 1))
        return x, np.zeros_like(x), np.zeros_like(x)


class TaskTrajectory:
    """A reference for a task space: a position path and, for pose tasks, an orientation.

    Args:
        task: the task space.
        path: a :class:`PathFunction` over the task's position coordinates.
        rotation: fixed desired orientation (3×3) for ``"pose"`` tasks.
    """

    def __init__(self, task: TaskSpace, path: PathFunction, rotation: np.ndarray | None = None):
        if path.dim != task.n_position:
            raise ParameterError(
                f"trajectory has {path.dim} position axes, the task has {task.n_position}"
            )
        if task.orientation:
            if rotation is None:
                raise ParameterError("a 'pose' task needs a reference orientation")
            rotation = as_rotation(rotation, "reference orientation")
        self.task = task
        self.path = path
        self.rotation = rotation
        self._rot_log = pin.log3(rotation) if rotation is not None else None
        self._zeros3 = np.zeros(3)

    def sample(self, t: float) -> Reference:
        """The reference at ``t`` [s] (``ParameterError`` for a ``t`` not a finite real)."""
        x, xd, xdd = self.path.sample(as_time(t))
        if not self.task.orientation:
            return Reference(x, xd, xdd)
        z = self._zeros3
        return Reference(
            np.concatenate([x, self._rot_log]),
            np.concatenate([xd, z]),
            np.concatenate([xdd, z]),
            self.rotation,
        )

    def sample_many(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``x, ẋ, ẍ`` of :meth:`sample` at each time of ``ts``, each ``(len(ts), m)``."""
        x, xd, xdd = self.path.sample_many(ts)
        if not self.task.orientation:
            return x, xd, xdd
        z = np.zeros((x.shape[0], 3))
        rot_log = np.asarray(self._rot_log)
        return np.hstack([x, z + rot_log]), np.hstack([xd, z]), np.hstack([xdd, z])
