"""Contact models and disturbances.

Contact acts on the task's *position* coordinates: a model returns the force ``F_pos`` [N] on
the end effector along those axes, given the position and velocity there. The plant applies
``τ_ext = J_posᵀ F_pos − Jᵀ d_x`` (the issue's ``τ_ext = Jᵀ(F_e − d_x)`` with ``F_e`` the task
force, which has zero moment components).

* :class:`SpringWall` — the paper's wall ``F_e = K_e(x_e − x)`` per axis, with a moving
  location ``x_e(t)``, optional damping, unilateral (the default: the wall fills
  ``direction·(x − x_e) > 0`` and only pushes there, never pulls) or bilateral (the bare
  formula, active everywhere).
* :class:`PlaneWall` — a plane through ``p_e(t)`` with outward unit normal ``n`` (needs the three
  world axes): ``F = n · K_e max(0, δ) (+ damping)``, ``δ = n·(p_e − p)``.
* :class:`NoContact` — free motion.
* :class:`~rtdic.sim.scene.Scene` — real bodies and a tool shape, simulated by the engine's
  geometric contact (``plant.engine: mujoco``).

The force laws themselves are :mod:`rtdic.sim.contact` (one source with the compiled plant):
each class holds its parameters as a :class:`~rtdic.sim.contact.ContactParams` and evaluates
:func:`~rtdic.sim.contact.wall_force`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rtdic.errors import ParameterError, RtdicError, shown
from rtdic.model.task_space import TaskSpace
from rtdic.sim.contact import NO_CONTACT, PLANE_WALL, SPRING_WALL, ContactParams, wall_force
from rtdic.sim.scene import Scene
from rtdic.sim.trajectory import PathFunction
from rtdic.validation import as_real_array, as_time, as_times, as_vector, check_finite


class NoContact:
    """Free motion: ``F_e = 0``."""

    def __init__(self, dim: int):
        self.dim = dim
        self._zero = np.zeros(dim)
        z = np.zeros(dim)
        self.params = ContactParams(NO_CONTACT, np.arange(dim), False, z, z, z, False, False,
                                    np.zeros(3), 0.0, 0.0)

    location = None

    def force(self, t: float, x: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        """Zero force [N] (the arguments are checked as for a wall)."""
        as_time(t)
        _state(x, xdot, self.dim)
        return self._zero.copy()

    def force_from(
        self, x: np.ndarray, xdot: np.ndarray, xe: np.ndarray | None, xe_dot: np.ndarray | None
    ) -> np.ndarray:
        """Zero force [N]."""
        _state(x, xdot, self.dim)
        return self._zero.copy()

    def location_at(self, t: float) -> np.ndarray | None:
        """No wall."""
        as_time(t)
        return None


class _Wall:
    """What both walls share: their force law is :func:`~rtdic.sim.contact.wall_force`."""

    params: ContactParams
    location: PathFunction
    dim: int

    def force(self, t: float, x: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        """Contact force along the position axes [N] at time ``t``."""
        xe, xe_dot, _ = self.location.sample(t)
        return self.force_from(x, xdot, xe, xe_dot)

    def force_from(
        self, x: np.ndarray, xdot: np.ndarray, xe: np.ndarray, xe_dot: np.ndarray
    ) -> np.ndarray:
        """Contact force [N] for the wall (a point of the plane) at ``xe``, moving at ``xe_dot``."""
        x, xdot = _state(x, xdot, self.dim)
        xe, xe_dot = _state(xe, xe_dot, self.dim, "xe", "xe_dot")
        out = np.empty(self.dim)
        wall_force(self.params, x, xdot, xe, xe_dot, out)
        return out

    def location_at(self, t: float) -> np.ndarray:
        """The wall's location (a point of the plane) at ``t`` [m]."""
        return self.location.sample(t)[0]


@dataclass
class SpringWall(_Wall):
    """Axis-wise spring wall ``F_e = K_e(x_e − x) − D_e ẋ_rel`` (eq. 55's environment).

    Attributes:
        stiffness: ``K_e`` per position axis [N/m].
        location: the wall location ``x_e(t)`` (a path over the position axes).
        damping: ``D_e`` per axis [N·s/m] on the relative velocity ``ẋ − ẋ_e``.
        unilateral: push only where the wall is penetrated (per axis).
        direction: per axis, +1 if the wall fills ``x > x_e``, −1 if ``x < x_e``.
    """

    stiffness: np.ndarray
    location: PathFunction
    damping: np.ndarray = field(default_factory=lambda: np.zeros(0))
    unilateral: bool = True
    direction: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        n = self.location.dim
        self.stiffness = as_vector(self.stiffness, n, "environment.stiffness")
        if np.any(self.stiffness < 0):
            raise ParameterError("environment.stiffness must be >= 0")
        self.damping = as_vector(_or(self.damping, 0.0), n, "damping")
        if np.any(self.damping < 0):
            raise ParameterError("environment.damping must be >= 0")
        d = as_vector(_or(self.direction, 1.0), n, "direction")
        if not np.all(np.abs(d) == 1.0):
            raise ParameterError(f"environment.direction must be +1 or -1 per axis, got {d}")
        self.direction = d
        self.dim = n
        self.params = ContactParams(SPRING_WALL, np.arange(n), False, self.stiffness,
                                    self.damping, d, bool(np.any(self.damping > 0)),
                                    bool(self.unilateral), np.zeros(3), 0.0, 0.0)


@dataclass
class PlaneWall(_Wall):
    """A flat wall: plane through ``p_e(t)`` with outward unit normal ``n`` (3-D tasks).

    Attributes:
        normal: outward normal (normalised on construction).
        location: a point of the plane over time (3-D path) [m].
        stiffness: normal stiffness ``K_e`` [N/m].
        damping: normal damping [N·s/m] (acts only while in contact).
        unilateral: push only when penetrated (bilateral: the bare spring law everywhere).
    """

    normal: np.ndarray
    location: PathFunction
    stiffness: float
    damping: float = 0.0
    unilateral: bool = True

    def __post_init__(self) -> None:
        n = as_vector(self.normal, 3, "environment.normal")
        norm = float(np.linalg.norm(n))
        if norm == 0.0:
            raise ParameterError("environment.normal must be non-zero")
        self.normal = n / norm
        if self.location.dim != 3:
            raise ParameterError("a plane wall needs a 3-D location")
        if self.stiffness < 0 or self.damping < 0:
            raise ParameterError("environment stiffness and damping must be >= 0")
        self.dim = 3
        z = np.zeros(3)
        self.params = ContactParams(PLANE_WALL, np.arange(3), False, z, z, z, False,
                                    bool(self.unilateral), self.normal, float(self.stiffness),
                                    float(self.damping))


Environment = NoContact | SpringWall | PlaneWall | Scene


def environment_params(env: Environment, task: TaskSpace) -> ContactParams:
    """The contact model of ``env`` on the task's position axes, for the closed loop.

    Raises:
        ParameterError: for an environment class other than the three built-in ones (a
            subclass too: the loop evaluates the built-in force law, not an override).
        RtdicError: for an environment whose size differs from the task's position axes.
    """
    if type(env) not in (NoContact, SpringWall, PlaneWall, Scene):
        # a subclass may override force_from, which the loop's one-source contact law ignores
        raise ParameterError(
            f"environment {type(env).__name__} is not one the plant simulates: use NoContact, "
            "SpringWall, PlaneWall (their force laws are rtdic.sim.contact) or Scene (the "
            "engine's geometric contact)"
        )
    p = task.n_position
    if env.dim != p and not isinstance(env, NoContact):
        raise RtdicError(
            f"a {type(env).__name__} over {env.dim} axes on a task with {p} position axes"
        )
    if isinstance(env, NoContact):
        env = NoContact(p)
    return env.params._replace(axes=np.array(task.axes, dtype=np.int64),
                               orientation=bool(task.orientation))


class Disturbance:
    """A task-space disturbance ``d_x(t)`` [N | N·m]: ``sine``, ``constant`` or ``none``.

    Args:
        kind: ``"sine"`` (``A sin(ω t + φ)``), ``"constant"`` or ``"none"``.
        dim: number of task coordinates.
        amplitude: ``A`` per axis (or the constant value).
        omega: ``ω`` [rad/s].
        phase: ``φ`` [rad].
    """

    def __init__(
        self, kind: str, dim: int, amplitude: object = 0.0, omega: object = 0.0,
        phase: object = 0.0,
    ):
        if kind not in ("sine", "constant", "none"):
            raise ParameterError(f"unknown disturbance {shown(kind)}: use sine, constant or none")
        self.kind = kind
        self.dim = dim
        self.amplitude = as_vector(amplitude, dim, "disturbance.amplitude")
        self.omega = as_vector(omega, dim, "disturbance.omega")
        self.phase = as_vector(phase, dim, "disturbance.phase")

    def many(self, ts: np.ndarray) -> np.ndarray:
        """``d_x`` at each time of ``ts``, shape ``(len(ts), dim)``."""
        ts = as_times(ts)[:, None]
        if self.kind == "sine":
            return self.amplitude * np.sin(self.omega * ts + self.phase)
        if self.kind == "constant":
            return np.tile(self.amplitude, (ts.shape[0], 1))
        return np.zeros((ts.shape[0], self.dim))

    def __call__(self, t: float) -> np.ndarray:
        """``d_x(t)`` [N] at ``t`` [s] (``ParameterError`` for a ``t`` not a finite real)."""
        t = as_time(t)
        if self.kind == "sine":
            return self.amplitude * np.sin(self.omega * t + self.phase)
        if self.kind == "constant":
            return self.amplitude.copy()
        return np.zeros(self.dim)


def _state(x: object, xdot: object, dim: int, xname: str = "x", vname: str = "xdot"
           ) -> tuple[np.ndarray, np.ndarray]:
    """``x`` [m] and ``xdot`` [m/s] as finite float vectors of ``dim`` position axes."""
    x, xdot = as_real_array(x, (dim,), xname), as_real_array(xdot, (dim,), vname)
    check_finite(x, xname)
    check_finite(xdot, vname)
    return x, xdot


def _or(value: object, default: float) -> object:
    """``value``, or ``default`` for an empty array (the dataclass's "not given")."""
    return default if isinstance(value, np.ndarray) and value.size == 0 else value
