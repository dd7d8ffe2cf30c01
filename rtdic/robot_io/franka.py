"""The Franka adapter: an FR3 (or a Panda) in torque control through ``pylibfranka``.

``pylibfranka`` is Franka Robotics' own Python binding of libfranka (``pip install
"rtdic[franka]"``). The adapter opens a torque-control session (libfranka's external
controller, ``Robot.start_torque_control``) and exchanges one state and one command per robot
cycle (1 ms) with ``readOnce`` / ``writeOnce``; nothing else (no motion generator, no libfranka
filter: ``writeOnce`` sends the command as given).

**What is sent.** The FR3 compensates gravity itself: the torque it takes is the torque *without*
gravity. rtdic's laws compute torques with gravity, so :meth:`FrankaDriver.write` sends
``tau - g(q)``, ``g`` the generalized gravity of the *nominal* model (the
:class:`~rtdic.model.robot.Robot` given to the adapter) at the ``q`` of the state being answered.
The robot adds its own ``g_robot(q)``; the two differ by the nominal model's error, which a TDE
law absorbs as any other model error. The measured joint torque ``tau_J`` is passed through as
``tau_measured`` (on the FR3 it is the torque sensors' reading, gravity included; franka-sim
reports the command there instead).

**What is not.** The measured wrench is NaN unless ``wrench_from_robot`` is set: libfranka's
``O_F_ext_hat_K`` is an estimate in the robot's stiffness frame K, which must first be set to the
model's end-effector frame (``Robot.set_K``/``set_EE``, Desk) for it to mean what rtdic's
``wrench`` means; the simulator used for the tests reports zeros there, so its sign and frame
are not checked by any test.

**Deadlines.** libfranka's ``readOnce`` takes no deadline: it blocks until the robot's next
state (one per millisecond) or its own UDP timeout, and the robot expects one command per state.
So :meth:`FrankaDriver.read` always returns the next state, late or not (``arrival_ns`` shows
when it came); the robot's clock paces the loop, as in libfranka's own control loop. A libfranka
error (a reflex, a lost connection, ``communication_constraints_violation``) ends the session:
it is kept in ``ended`` and :meth:`FrankaDriver.report`, every later :meth:`FrankaDriver.read`
returns False, and ``rtdic drive`` stops with libfranka's reason. On the robot, its reflexes stop
the arm themselves.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np
import pinocchio as pin

from rtdic.errors import RobotIOError
from rtdic.model.robot import Robot
from rtdic.robot_io.driver import RobotState

#: The FCI's cycle [s]: one state and one command per millisecond.
FRANKA_PERIOD = 0.001

#: The arm's joints, base to flange; a model's joint names must end with these, in order.
FRANKA_JOINT_SUFFIXES = tuple(f"joint{i}" for i in range(1, 8))


def _import_pylibfranka() -> Any:
    try:
        import pylibfranka
    except ImportError as e:
        raise RobotIOError('the Franka driver needs pylibfranka: pip install "rtdic[franka]" '
                           '(or pip install "pylibfranka>=0.21,<0.22")') from e
    return pylibfranka


class FrankaDriver:
    """A :class:`~rtdic.robot_io.driver.Driver` for a Franka FR3 in torque control at 1 kHz.

    Args:
        address: the robot's (its control box's) IP address or host name; for ``franka-sim``
            the address its server listens on, e.g. ``127.0.0.1``.
        robot: the nominal model whose gravity :meth:`write` subtracts (7 joints named
            ``...joint1`` to ``...joint7`` in order, e.g. ``fr3_joint1`` or ``panda_joint1``).
        realtime_kernel: libfranka's ``RealtimeConfig.kEnforce`` (refuse to run without a
            real-time kernel) when True; ``kIgnore`` when False, the default, because
            ``rtdic drive`` sets and reports the loop's scheduling itself.
        wrench_from_robot: fill ``state.wrench`` with libfranka's ``O_F_ext_hat_K`` (see the
            module docstring for when that is right); NaN otherwise.
        collision_thresholds: ``(torque [N·m], force [N, N·m])`` upper thresholds of the
            robot's collision reflex, set for all joints / axes at :meth:`open` (lower
            thresholds alike); ``None`` keeps the robot's configuration.

    Raises:
        RobotIOError: the model's joints are not a Franka arm's.
    """

    lockstep = False

    def __init__(self, address: str, robot: Robot, *, realtime_kernel: bool = False,
                 wrench_from_robot: bool = False,
                 collision_thresholds: tuple[float, float] | None = None):
        names = list(robot.joint_names)
        if robot.nq != 7 or robot.nv != 7 or any(
                not n.endswith(s) for n, s in zip(names, FRANKA_JOINT_SUFFIXES, strict=False)):
            raise RobotIOError(
                f"a Franka arm has 7 joints named ...joint1 to ...joint7 from base to flange; "
                f"the model {robot.name!r} has {names}")
        self.address = address
        self.joint_names: tuple[str, ...] = tuple(names)
        self.period = FRANKA_PERIOD
        #: the command answering a state must reach the robot within its cycle [s]
        self.window = FRANKA_PERIOD
        self.realtime_kernel = realtime_kernel
        self.wrench_from_robot = wrench_from_robot
        #: without the robot's estimate, ``rtdic drive`` gives the law F_e = 0
        self.has_wrench = wrench_from_robot
        self.collision_thresholds = collision_thresholds
        #: what :meth:`write` subtracts from the law's torque (the module docstring)
        self.gravity_subtracted = True
        self._model = robot.model
        self._data = robot.model.createData()
        self._gravity = np.zeros(7)  # g(q) of the last state read [N·m]
        self._command = np.zeros(7)  # tau - g(q) [N·m]
        self._seq = -1  # the last state read
        self._pf: Any = None
        self._robot: Any = None
        self._control: Any = None
        self._torques: Any = None
        self._last: Any = None  # the last libfranka state (its counters for report())
        self.error: str | None = None
        #: ``(code, text, counters)`` once libfranka ended the session (what ``rtdic drive``
        #: reports as the robot's reason), else None
        self.ended: tuple[int, str, dict[str, int]] | None = None
        self.counts = {"states": 0, "dropped_stale": 0, "commands": 0,
                       "commands_for_older_state": 0, "late_states": 0}

    # ------------------------------------------------------------------ session
    def open(self, timeout: float) -> None:
        """Connect, start torque control and read the first state within ``timeout`` seconds.

        libfranka's own connection timeouts are longer than most callers want, so the
        connection runs in a helper thread that is waited for at most ``timeout`` seconds.

        Raises:
            RobotIOError: pylibfranka is missing, the robot refused the session (its message),
                or it did not answer within ``timeout``.
        """
        pf = _import_pylibfranka()
        result: dict[str, Any] = {}

        def connect() -> None:
            try:
                config = (pf.RealtimeConfig.kEnforce if self.realtime_kernel
                          else pf.RealtimeConfig.kIgnore)
                robot = pf.Robot(self.address, config)
                if self.collision_thresholds is not None:
                    tau, force = self.collision_thresholds
                    robot.set_collision_behavior([tau] * 7, [tau] * 7, [force] * 6, [force] * 6)
                result["robot"] = robot
                result["control"] = robot.start_torque_control()
            except RuntimeError as e:  # every pylibfranka exception is a RuntimeError
                result["error"] = f"{type(e).__name__}: {e}"

        thread = threading.Thread(target=connect, name="franka-connect", daemon=True)
        thread.start()
        thread.join(timeout)
        if thread.is_alive():
            raise RobotIOError(f"the Franka at {self.address} did not start a torque-control "
                               f"session within {timeout:g} s (not reachable, or FCI off)")
        if "error" in result:
            raise RobotIOError(f"the Franka at {self.address} refused torque control: "
                               f"{result['error']}")
        self._pf, self._robot, self._control = pf, result["robot"], result["control"]
        self._torques = pf.Torques([0.0] * 7)
        self.error, self.ended = None, None

    def close(self) -> None:
        """End the motion (a final zero command marked finished) and disconnect (idempotent).

        After it the robot's own controller holds the arm (franka-sim: its idle hold).
        """
        control, self._control = self._control, None
        if control is not None and self.error is None:
            try:
                done = self._pf.Torques([0.0] * 7)
                done.motion_finished = True
                control.writeOnce(done)
            except RuntimeError as e:
                self.error = f"{type(e).__name__}: {e} (while finishing the motion)"
        del control
        self._robot = None

    # ------------------------------------------------------------------ cycle
    def read(self, state: RobotState, deadline_ns: int) -> bool:
        """The robot's next state (newer than ``state.seq``); False once the session has ended.

        ``state.seq`` is the robot's cycle counter (libfranka's ``time`` in ms), ``stamp`` the
        same in [s]. Unlike :meth:`Driver.read`'s contract, ``deadline_ns`` does not bound the
        wait: libfranka's ``readOnce`` takes no timeout, and skipping a state would skip the
        command the robot expects for it. A state that comes after ``deadline_ns`` is returned
        all the same (counted in ``late_states``; the loop sees its ``arrival_ns``).
        """
        control = self._control
        if control is None or self.error is not None:
            return False
        for _ in range(3):  # a repeated state is skipped; the robot does not send any
            try:
                s, _ = control.readOnce()
            except RuntimeError as e:  # a reflex, a lost connection: the session is over
                self._fail(e)
                return False
            arrival = time.perf_counter_ns()
            seq = round(s.time.to_sec() * 1e3)
            if seq <= state.seq:
                self.counts["dropped_stale"] += 1
                continue
            state.arrival_ns, state.seq, state.stamp = arrival, seq, seq * FRANKA_PERIOD
            state.q[:] = s.q
            state.v[:] = s.dq
            state.tau_measured[:] = s.tau_J
            if self.wrench_from_robot:
                state.wrench[:] = s.O_F_ext_hat_K
            self._gravity[:] = pin.computeGeneralizedGravity(self._model, self._data, state.q)
            self._seq, self._last = seq, s
            self.counts["states"] += 1
            if arrival > deadline_ns:
                self.counts["late_states"] += 1
            return True
        return False

    def write(self, tau: np.ndarray, seq: int) -> None:
        """Send ``tau - g(q)`` [N·m]: ``tau`` the law's torque (gravity included).

        libfranka stamps the command with the last state it read; a ``seq`` older than that
        is counted (``commands_for_older_state``) and the command still sent.
        """
        if self._control is None or self.error is not None:
            return
        if seq != self._seq:
            self.counts["commands_for_older_state"] += 1
        np.subtract(tau, self._gravity, out=self._command)
        self._torques.tau_J = self._command
        try:
            self._control.writeOnce(self._torques)
        except RuntimeError as e:
            self._fail(e)
            return
        self.counts["commands"] += 1

    def _fail(self, e: RuntimeError) -> None:
        self.error = f"{type(e).__name__}: {e}"
        self.ended = (1, f"libfranka: {self.error}", {})

    def report(self) -> dict[str, Any]:
        """The adapter's counts, libfranka's error if any, the robot's command success rate.

        The success rate is libfranka's: the share of the robot's last 100 cycles that
        received a command in time.
        """
        out: dict[str, Any] = {"client": dict(self.counts), "gravity_subtracted": True}
        if self.error is not None:
            out["error"] = self.error
        if self._last is not None:
            out["robot"] = {"control_command_success_rate":
                            float(self._last.control_command_success_rate)}
        return out
