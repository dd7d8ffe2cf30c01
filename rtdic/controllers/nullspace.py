"""The null-space posture term of a redundant task: its gains, given or scaled per joint.

A task with fewer coordinates than the robot has joints leaves joint motion in the null space
of its Jacobian; every controller then adds a posture torque projected into it
(:mod:`rtdic.law.command`). :meth:`NullSpaceGains.auto` scales the gains per joint from the
nominal model (what ``nullspace: auto``, the default, gives).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rtdic.errors import ParameterError
from rtdic.model.robot import Robot
from rtdic.validation import as_vector

#: ``nullspace: auto``: natural frequency of each joint's posture response [Hz].
AUTO_BANDWIDTH_HZ = 3.0
#: ``nullspace: auto``: damping ratio of each joint's posture response.
AUTO_DAMPING_RATIO = 1.0
#: ``nullspace: auto``: the most the nominal gravity torque may bend a joint [rad].
AUTO_MAX_SAG_RAD = 0.1
#: ``nullspace: auto``: the fastest posture response allowed, ``ω T`` (sampled at period ``T``).
AUTO_MAX_OMEGA_T = 0.1


@dataclass(frozen=True)
class NullSpaceGains:
    """Joint-space posture stiffness and damping projected into the task's null space.

    Attributes:
        stiffness: posture stiffness per joint [N·m/rad].
        damping: joint damping per joint [N·m·s/rad].
        posture: target posture ``(nq,)``; ``None`` holds the configuration given to ``reset``.
        source: how the gains were chosen (``given``, the :meth:`auto` rule, ``off``).
    """

    stiffness: np.ndarray
    damping: np.ndarray
    posture: np.ndarray | None = None
    source: str = "given"

    @classmethod
    def create(
        cls, robot: Robot, stiffness: object = 10.0, damping: object = 2.0,
        posture: object | None = None,
    ) -> NullSpaceGains:
        """Validated gains; scalars broadcast to every joint."""
        k = as_vector(stiffness, robot.nv, "nullspace.stiffness")
        d = as_vector(damping, robot.nv, "nullspace.damping")
        if np.any(k < 0) or np.any(d < 0):
            raise ParameterError("nullspace stiffness and damping must be >= 0")
        p = None if posture is None else as_vector(posture, robot.nq, "nullspace.posture")
        return cls(stiffness=k, damping=d, posture=p)

    @classmethod
    def off(cls, robot: Robot) -> NullSpaceGains:
        """No null-space term (zero gains): the task's null space is left uncontrolled."""
        zero = np.zeros(robot.nv)
        return cls(stiffness=zero, damping=zero.copy(), source="off")

    @classmethod
    def auto(
        cls, robot: Robot, q: np.ndarray, period: float,
        bandwidth_hz: float = AUTO_BANDWIDTH_HZ, damping_ratio: float = AUTO_DAMPING_RATIO,
        max_sag: float = AUTO_MAX_SAG_RAD, stiffness: object | None = None,
        posture: object | None = None,
    ) -> NullSpaceGains:
        """Gains scaled per joint from the nominal model at ``q`` (``nullspace: auto``).

        Each joint ``i`` gets the posture response of a mass ``M_ii(q)`` (the joint-space
        inertia's diagonal, armature included) at the natural frequency ``ω = 2π f``, stiffened
        so that the nominal gravity torque bends it by at most ``max_sag``, and no faster than
        the sampling allows (``ω_i T ≤`` :data:`AUTO_MAX_OMEGA_T`)::

            K_i = min(ω² M_ii + |g_i(q)| / max_sag, (0.1 / T)² M_ii),   D_i = 2 ζ √(K_i M_ii)

        Args:
            robot: the controller's model.
            q: the configuration the gains are scaled at (``initial.q``) ``(nq,)``.
            period: the control period ``T`` [s].
            bandwidth_hz: ``f`` [Hz].
            damping_ratio: ``ζ``.
            max_sag: the gravity rule's bend [rad | m]; ``inf`` drops the gravity rule.
            stiffness: given stiffness [N·m/rad] instead of the rule (damping still follows).
            posture: target posture ``(nq,)``; ``None`` holds the configuration of ``reset``.

        Raises:
            ParameterError: a non-positive ``bandwidth_hz``, ``damping_ratio``, ``max_sag`` or
                ``period``, a negative stiffness.
        """
        for name, value in (("bandwidth_hz", bandwidth_hz), ("damping_ratio", damping_ratio),
                            ("max_sag", max_sag), ("period", period)):
            if not value > 0:  # NaN fails too
                raise ParameterError(f"nullspace.{name} must be > 0, got {value!r}")
        q = np.asarray(q, float)
        robot.check_state(q)
        data = robot.model.createData()
        m_ii = np.diag(pin.crba(robot.model, data, q)).copy()
        cap = (AUTO_MAX_OMEGA_T / period) ** 2 * m_ii
        if stiffness is None:
            g = pin.computeGeneralizedGravity(robot.model, data, q)
            omega = 2.0 * math.pi * bandwidth_hz
            k = np.minimum(omega**2 * m_ii + np.abs(g) / max_sag, cap)
            rule = (f"auto: f = {bandwidth_hz:g} Hz, zeta = {damping_ratio:g}, gravity sag <= "
                    f"{max_sag:g} rad, omega T <= {AUTO_MAX_OMEGA_T:g}, from M(q0), g(q0)")
        else:
            k = as_vector(stiffness, robot.nv, "nullspace.stiffness")
            rule = "stiffness given, damping 2 zeta sqrt(K M_ii(q0))"
        if np.any(k < 0):
            raise ParameterError("nullspace stiffness must be >= 0")
        d = 2.0 * damping_ratio * np.sqrt(k * m_ii)
        p = None if posture is None else as_vector(posture, robot.nq, "nullspace.posture")
        return cls(stiffness=k, damping=d, posture=p, source=rule)

    @property
    def is_off(self) -> bool:
        """True when every gain is zero (nothing acts in the null space)."""
        return not (np.any(self.stiffness) or np.any(self.damping))
