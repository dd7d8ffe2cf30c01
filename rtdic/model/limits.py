"""Joint position limits of a robot (the URDF's ``<limit lower upper>``), checked on a posture."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from rtdic.model.robot import Robot


class LimitViolation(NamedTuple):
    """One configuration value outside its joint's limits.

    Attributes:
        joint: the joint's name.
        q_index: the configuration index (``q[q_index]``).
        value: the value given [rad | m].
        lower, upper: the joint's limits [rad | m].
    """

    joint: str
    q_index: int
    value: float
    lower: float
    upper: float

    def describe(self, key: str = "q") -> str:
        """``q[0] = 42 is outside [-6.283, 6.283], the limits of joint 'joint1'``."""
        return (f"{key}[{self.q_index}] = {self.value:.6g} is outside [{self.lower:.6g}, "
                f"{self.upper:.6g}], the limits of joint '{self.joint}'")


def limit_violations(robot: Robot, q: np.ndarray) -> list[LimitViolation]:
    """The entries of ``q`` outside the limits of single-coordinate joints (revolute, prismatic).

    Continuous joints (``cos θ, sin θ`` in Pinocchio) and joints without finite limits are not
    checked.
    """
    model = robot.model
    lower, upper = np.asarray(model.lowerPositionLimit), np.asarray(model.upperPositionLimit)
    out = []
    for j in range(1, model.njoints):
        i, nq = model.idx_qs[j], model.nqs[j]
        if nq != 1 or model.nvs[j] != 1 or not (np.isfinite(lower[i]) and np.isfinite(upper[i])):
            continue
        if not lower[i] <= q[i] <= upper[i]:
            out.append(LimitViolation(model.names[j], int(i), float(q[i]), float(lower[i]),
                                      float(upper[i])))
    return out
