"""The driver protocol: the four things an adapter implements so that rtdic can drive a robot.

Units (SI, as the URDF): joint positions [rad] (prismatic [m]), velocities [rad/s] ([m/s]),
torques [N·m] ([N]), the wrench [N, N·m], time stamps [s]. Torques written are the law's,
**gravity included**: an adapter for a robot that compensates gravity itself (the Franka FR3
does) subtracts what the robot adds, and says so in its docstring.

A driver fills a preallocated :class:`RobotState` in place (no allocation per cycle)::

    driver.open(timeout)                     # connect, handshake; joint_names, period known
    while ...:
        fresh = driver.read(state, deadline_ns)   # the next state, or False at the deadline
        driver.write(tau, state.seq)              # the command answering that state
    driver.close()
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from rtdic.errors import RobotIOError
from rtdic.model.robot import Robot


class RobotState:
    """One state of the robot, written in place by :meth:`Driver.read`.

    Attributes:
        stamp: the robot's time of the state [s].
        seq: the robot's cycle number (increasing; -1 before the first state).
        q: joint positions ``(nq,)`` [rad | m].
        v: joint velocities ``(nv,)`` [rad/s | m/s].
        wrench: measured external wrench on the end effector ``(6,)``, world axes, at the
            frame's origin, force [N] then moment [N·m]; NaN when the robot measures none.
        tau_measured: joint torques ``(nv,)`` [N·m | N]; NaN when unknown.
        arrival_ns: ``time.perf_counter_ns()`` when the state was received.
    """

    __slots__ = ("arrival_ns", "q", "seq", "stamp", "tau_measured", "v", "wrench")

    def __init__(self, nq: int, nv: int):
        self.stamp, self.seq, self.arrival_ns = float("nan"), -1, 0
        self.q, self.v = np.zeros(nq), np.zeros(nv)
        self.wrench, self.tau_measured = np.full(6, np.nan), np.full(nv, np.nan)


@runtime_checkable
class Driver(Protocol):
    """What ``rtdic drive`` needs of a robot.

    Attributes:
        joint_names: the robot's joints in the order of its ``q`` (checked against the URDF).
        period: the robot's cycle [s]; the controller's period must equal it.
        lockstep: whether the robot advances one cycle per command (no real-time deadline).
        window: a command must reach the robot within this time after the state's arrival [s].
    """

    @property
    def joint_names(self) -> Sequence[str]:
        """The robot's joints in the order of its ``q``."""

    period: float
    lockstep: bool
    window: float

    def open(self, timeout: float) -> None:
        """Connect and hand-shake within ``timeout`` seconds; raise :class:`RobotIOError`."""

    def close(self) -> None:
        """End the session (idempotent)."""

    def read(self, state: RobotState, deadline_ns: int) -> bool:
        """Wait for a state newer than ``state.seq`` until ``deadline_ns``; fill ``state``.

        Returns:
            True when a new state was written; False at the deadline (``state`` unchanged).
        """

    def write(self, tau: np.ndarray, seq: int) -> None:
        """Send joint torques ``tau`` ``(nv,)`` [N·m] answering the state of cycle ``seq``."""

    def report(self) -> dict[str, Any]:
        """Counters for the run's summary (dropped packets, the robot's own counts)."""


def check_joints(driver_joints: Sequence[str], robot: Robot) -> None:
    """The driver's joints must be the URDF model's, in the same order.

    Raises:
        RobotIOError: naming the joints missing on either side, or the first out of order.
    """
    ours, theirs = list(robot.joint_names), list(driver_joints)
    if ours == theirs:
        return
    missing, extra = [j for j in ours if j not in theirs], [j for j in theirs if j not in ours]
    if missing or extra:
        raise RobotIOError(
            f"the robot's joints do not match the model's: the model has {missing or 'all'} "
            f"that the robot lacks, the robot has {extra or 'none'} that the model lacks "
            f"(model: {ours}; robot: {theirs})")
    i = next(i for i, (a, b) in enumerate(zip(ours, theirs, strict=True)) if a != b)
    raise RobotIOError(
        f"the robot's joints are the model's in another order: position {i} is {theirs[i]!r} "
        f"on the robot and {ours[i]!r} in the model (model: {ours}; robot: {theirs}); the "
        "adapter must reorder them")
