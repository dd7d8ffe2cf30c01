"""The safety layer: limits between a law and a robot, and the safe stop.

:class:`SafeController` wraps any :class:`~rtdic.controllers.base.Controller`. Per sample::

    state check (finite, joint position limits − margin, joint speed limits)
      -> inner.step (an exception of the law is a trip too)
      -> command check (finite) -> torque saturation -> torque-rate limit -> τ

A failed check (or :meth:`SafeController.trip`, which the real-time loop calls for a stale
state or consecutive deadline misses) *trips* the layer: from that sample on the command is
the safe stop — ``hold`` (``τ = g(q) − D q̇``, gravity from the controller's nominal model,
damping ``D``) or ``zero`` — through the same saturation and rate limit, for
``stop_duration`` seconds; then :meth:`SafeController.step` raises
:class:`~rtdic.errors.StopRun`, which ends a simulation or a drive with the trip's record.
The same object runs in ``rtdic run`` (when ``safety.enabled``) and ``rtdic drive``.

The rate limit starts from ``g(q0)`` of the nominal model (the torque that holds the robot
where :meth:`SafeController.reset` found it), not from zero. Whenever a limit changes the law's
torque, the law is told the torque applied (:meth:`Controller.applied_torque`): TDE's delay
line (eq. 18) then holds what the robot really got, so a limited law does not wind up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from rtdic.controllers.base import Controller
from rtdic.errors import ParameterError, RtdicError, StopRun
from rtdic.model.robot import Robot
from rtdic.model.task_space import Reference
from rtdic.validation import as_vector

#: The safe stops.
STOPS = ("hold", "zero")


@dataclass(frozen=True)
class SafetyLimits:
    """Validated limits of the safety layer (config section ``safety``).

    Attributes:
        effort: joint torque saturation per joint [N·m | N] (``inf``: none).
        torque_rate: largest ``|Δτ|/T`` per joint [N·m/s | N/s].
        q_lower: lowest joint position accepted, limit + margin [rad | m] (``-inf``: none).
        q_upper: highest joint position accepted, limit − margin [rad | m] (``inf``: none).
        velocity: largest joint speed accepted [rad/s | m/s] (``inf``: none).
        stale_periods: a state whose sequence has not advanced for this many periods trips
            the watchdog (real-time loop only).
        max_misses: this many consecutive deadline misses trip the watchdog (real-time loop).
        stop: ``hold`` or ``zero``.
        hold_damping: ``D`` of the ``hold`` stop per joint [N·m·s/rad | N·s/m].
        stop_duration: how long the safe stop is commanded before the run ends [s].
        enabled: whether the layer runs (``rtdic run``: off unless the config enables it).
    """

    effort: np.ndarray
    torque_rate: np.ndarray
    q_lower: np.ndarray
    q_upper: np.ndarray
    velocity: np.ndarray
    stale_periods: int = 3
    max_misses: int = 3
    stop: str = "hold"
    hold_damping: np.ndarray | None = None
    stop_duration: float = 0.5
    enabled: bool = True

    @classmethod
    def create(
        cls, robot: Robot, *, effort: object = "urdf", torque_rate: object = 1000.0,
        position_margin: object = 0.05, velocity: object = "urdf", stale_periods: int = 3,
        max_misses: int = 3, stop: str = "hold", hold_damping: object = 5.0,
        stop_duration: float = 0.5, enabled: bool = True,
    ) -> SafetyLimits:
        """Limits for ``robot``; ``"urdf"`` takes the URDF's ``<limit effort velocity>``.

        A URDF limit of 0 (the URDF's "not given") or a continuous joint's missing position
        limits mean no limit on that joint.
        """
        model, nv = robot.model, robot.nv
        if stop not in STOPS:
            raise ParameterError(f"safety.stop must be one of {STOPS}, got {stop!r}")
        eff = _urdf_or(effort, model.effortLimit, nv, "safety.effort")
        vel = _urdf_or(velocity, model.velocityLimit, nv, "safety.velocity")
        rate = as_vector(torque_rate, nv, "safety.torque_rate")
        margin = as_vector(position_margin, nv, "safety.position_margin")
        damping = as_vector(hold_damping, nv, "safety.hold_damping")
        for name, a in (("torque_rate", rate), ("effort", eff), ("velocity", vel)):
            if np.any(~(a > 0)):
                raise ParameterError(f"safety.{name} must be > 0 on every joint, got {a.tolist()}")
        if np.any(margin < 0) or np.any(damping < 0):
            raise ParameterError("safety.position_margin and safety.hold_damping must be >= 0")
        if not (isinstance(stale_periods, int) and stale_periods >= 1
                and isinstance(max_misses, int) and max_misses >= 1):
            raise ParameterError("safety.stale_periods and safety.max_misses must be integers "
                                 ">= 1")
        if not (math.isfinite(stop_duration) and stop_duration >= 0):
            raise ParameterError(f"safety.stop_duration must be >= 0 [s], got {stop_duration}")
        lower, upper = np.full(nv, -np.inf), np.full(nv, np.inf)
        if robot.nq == robot.nv:  # 1-DoF joints: q and v share their index
            lo, hi = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
            limited = np.isfinite(lo) & np.isfinite(hi) & (hi > lo) & (np.abs(hi) < 1e10)
            lower[limited], upper[limited] = lo[limited] + margin[limited], hi[limited] - margin[
                limited]
            if np.any(lower > upper):
                bad = [robot.joint_names[i] for i in np.flatnonzero(lower > upper)]
                raise ParameterError(f"safety.position_margin leaves no range on {bad}")
        return cls(eff, rate, lower, upper, vel, stale_periods, max_misses, stop, damping,
                   float(stop_duration), bool(enabled))

    def as_dict(self) -> dict[str, Any]:
        """The limits for ``summary.json`` (``inf`` as ``None``)."""
        def arr(a: np.ndarray | None) -> list[float | None] | None:
            return None if a is None else [float(x) if math.isfinite(x) else None for x in a]

        return {"enabled": self.enabled, "effort": arr(self.effort),
                "torque_rate": arr(self.torque_rate), "q_lower": arr(self.q_lower),
                "q_upper": arr(self.q_upper), "velocity": arr(self.velocity),
                "stale_periods": self.stale_periods, "max_misses": self.max_misses,
                "stop": self.stop, "hold_damping": arr(self.hold_damping),
                "stop_duration": self.stop_duration}


def _urdf_or(value: object, urdf: np.ndarray, n: int, name: str) -> np.ndarray:
    if isinstance(value, str):
        if value != "urdf":
            raise ParameterError(f"{name} must be 'urdf' or numbers, got {value!r}")
        out = np.asarray(urdf, float).copy()
        out[~(out > 0)] = np.inf  # 0: the URDF gave none
        return out
    return as_vector(value, n, name)


@dataclass
class Trip:
    """Why and when the safety layer tripped, and the values that tripped it."""

    reason: str
    t: float
    values: dict[str, Any]

    def as_dict(self) -> dict[str, Any]:
        """For ``summary.json``."""
        return {"reason": self.reason, "t": self.t, "values": self.values}


class SafeController(Controller):
    """A controller behind the safety layer (see the module's docstring).

    Args:
        inner: the controller whose torques are checked and limited.
        limits: the limits.
    """

    type_name = "safe"

    def __init__(self, inner: Controller, limits: SafetyLimits):
        super().__init__(inner.robot, inner.period, inner.nullspace, inner.name)
        self.inner, self.limits = inner, limits
        nv = inner.robot.nv
        self._data = inner.robot.model.createData()
        self._tau = np.zeros(nv)
        self._prev = np.zeros(nv)
        self._dtau = np.zeros(nv)
        self._max_step = limits.torque_rate * inner.period  # [N·m] per sample
        self.trip_record: Trip | None = None
        self._counts = {"saturated_samples": 0, "rate_limited_samples": 0}
        self._max_rate = 0.0  # largest |Δτ|/T commanded [N·m/s]
        self._t = math.nan

    @property
    def signals(self):  # noqa: ANN201
        """The inner controller's signals."""
        return self.inner.signals

    @property
    def backend(self):  # noqa: ANN201
        """The inner controller's backend."""
        return self.inner.backend

    @property
    def law_torque(self) -> np.ndarray:
        """The last step's torque before the limits (the law's, or the safe stop's) [N·m]."""
        return self._tau

    @property
    def tripped(self) -> bool:
        """Whether the safe stop is being commanded."""
        return self.trip_record is not None

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:
        """Reset the inner controller; the rate limit starts from ``g(q)``."""
        self.inner.reset(q, v)
        self.trip_record = None
        self._counts = {"saturated_samples": 0, "rate_limited_samples": 0}
        self._max_rate = 0.0
        self._prev[:] = pin.computeGeneralizedGravity(self.robot.model, self._data,
                                                      np.asarray(q, float))

    def trip(self, t: float, reason: str, **values: Any) -> None:
        """Trip the layer now (the first trip is kept; later ones are ignored)."""
        if self.trip_record is None:
            self.trip_record = Trip(reason, float(t), {k: _plain(v) for k, v in values.items()})

    def step(self, t: float, q: np.ndarray, v: np.ndarray, f_e: np.ndarray,
             ref: Reference) -> np.ndarray:
        """``τ`` of the inner law, checked and limited, or of the safe stop.

        Raises:
            StopRun: the safe stop has been commanded for ``stop_duration``.
        """
        lim, tau = self.limits, self._tau
        if self.trip_record is None:
            self._check_state(t, q, v)
        if self.trip_record is None:
            try:
                tau[:] = self.inner.step(t, q, v, f_e, ref)
            except (RtdicError, ArithmeticError, np.linalg.LinAlgError) as err:
                self.trip(t, f"controller failed: {err}")
            else:
                if not np.all(np.isfinite(tau)):
                    self.trip(t, "non-finite command", tau=tau)
        if self.trip_record is not None:
            if t - self.trip_record.t >= lim.stop_duration - 1e-9 * self.period:
                raise StopRun(f"safety stop ({lim.stop}) after {self.trip_record.reason} at "
                              f"t = {self.trip_record.t:.4f} s", self.report())
            self._stop_torque(q, v, tau)
        np.clip(tau, -lim.effort, lim.effort, out=self._dtau)
        if not np.array_equal(self._dtau, tau):
            self._counts["saturated_samples"] += 1
        np.subtract(self._dtau, self._prev, out=self._dtau)
        if np.any(np.abs(self._dtau) > self._max_step):
            self._counts["rate_limited_samples"] += 1
            np.clip(self._dtau, -self._max_step, self._max_step, out=self._dtau)
        rate = float(np.max(np.abs(self._dtau))) / self.period
        self._max_rate = max(self._max_rate, rate)
        np.add(self._prev, self._dtau, out=self._prev)
        if self.trip_record is None and not np.array_equal(self._prev, tau):
            self.inner.applied_torque(q, self._prev)  # the law learns what it really applied
        self._t = t
        return self._prev.copy()

    def _check_state(self, t: float, q: np.ndarray, v: np.ndarray) -> None:
        lim = self.limits
        q, v = np.asarray(q, float), np.asarray(v, float)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            self.trip(t, "non-finite state", q=q, v=v)
        elif q.shape == lim.q_lower.shape and (np.any(q < lim.q_lower) or np.any(q > lim.q_upper)):
            j = int(np.argmax(np.maximum(lim.q_lower - q, q - lim.q_upper)))
            self.trip(t, f"joint position limit ({self.robot.joint_names[j]})", joint=j,
                      q=float(q[j]), lower=float(lim.q_lower[j]), upper=float(lim.q_upper[j]))
        elif np.any(np.abs(v) > lim.velocity):
            j = int(np.argmax(np.abs(v) - lim.velocity))
            self.trip(t, f"joint velocity limit ({self.robot.joint_names[j]})", joint=j,
                      v=float(v[j]), limit=float(lim.velocity[j]))

    def _stop_torque(self, q: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
        lim = self.limits
        if lim.stop == "zero" or not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            out[:] = 0.0  # no trustworthy state: a hold would act on garbage
            return
        out[:] = pin.computeGeneralizedGravity(self.robot.model, self._data, q)
        out -= lim.hold_damping * v

    def run_info(self) -> dict[str, object]:
        """``{"safety": report}`` for the run log."""
        return {"safety": self.report()}

    def report(self) -> dict[str, Any]:
        """What the layer did: limits, counts, the largest rate, the trip (``summary.json``)."""
        return {"limits": self.limits.as_dict(), **self._counts,
                "max_torque_rate": self._max_rate,
                "tripped": None if self.trip_record is None else self.trip_record.as_dict()}


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value
