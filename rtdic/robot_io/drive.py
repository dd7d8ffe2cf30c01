"""The real-time loop: one controller against a :class:`~rtdic.robot_io.driver.Driver`.

Cycle ``k``::

    wait for state k (sleep, then poll: due at the anchored time a_0 + k·T, watchdog at +T/2)
      -> safety check -> controller.step(k·T, q, v, F_e, ref_k) -> limits -> driver.write
      -> record read / compute / write times and the deadline slack (arrival + window − write)

The schedule is anchored on the robot's states (the robot's clock paces the loop, as
libfranka's does) and re-anchored by a quarter of each state's lateness. The controller runs on
its own grid ``k·T`` whatever the robot's stamps say; a cycle without a new state (stale) runs
it on the last state. Everything the loop writes is preallocated before the first cycle; the
OS's real-time settings (:func:`~rtdic.robot_io.timing.enter_realtime`) are asked for then, and
what was refused is reported. Any trip of the safety layer (including the watchdog's: a state
stale for ``stale_periods`` cycles, ``max_misses`` consecutive misses, Ctrl-C) commands the
safe stop until it completes.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rtdic.controllers.safety import SafeController
from rtdic.errors import RobotIOError, StopRun
from rtdic.model.task_space import Reference
from rtdic.robot_io.driver import Driver, RobotState, check_joints
from rtdic.robot_io.timing import (
    RealtimeSetup,
    cpu_steal_ms,
    cycle_statistics,
    enter_realtime,
    leave_realtime,
    sleep_until,
)
from rtdic.sim.chunks import reference_rows
from rtdic.sim.loop import CHUNK
from rtdic.sim.trajectory import TaskTrajectory

#: Arrays the loop records per cycle (``n`` joints, ``m`` task axes), besides the state.
TIMING_FIELDS = {
    "stamp": "the robot's time stamp of the state used [s] (N,)",
    "seq": "the robot's cycle number of the state used (N,)",
    "fresh": "1 when the cycle had a new state, 0 when it reused the last (N,)",
    "read_us": "time waiting for and reading the state, from the cycle's start [µs] (N,)",
    "compute_us": "safety check, controller step and limits [µs] (N,)",
    "write_us": "writing the command [µs] (N,)",
    "slack_us": "state arrival + window − command written; < 0 is a miss [µs] (N,)",
    "tau_law": "the controller's torque before the safety layer (N, nv)",
}


@dataclass
class DriveOptions:
    """How the loop runs.

    Attributes:
        connect_timeout: seconds for the handshake and the first state.
        priority: ``SCHED_FIFO`` priority (``None``: the default scheduler).
        cpu: the CPU to pin the loop to (``None``: leave the affinity).
        lockstep_timeout: ``lockstep``: seconds without a state before the watchdog trips.
    """

    connect_timeout: float = 10.0
    priority: int | None = 80
    cpu: int | None = None
    lockstep_timeout: float = 5.0


@dataclass
class DriveRecord:
    """What a drive recorded: per-cycle arrays (truncated), how it ended, the timing."""

    arrays: dict[str, np.ndarray]
    reason: str
    stopped: bool
    interrupted: bool
    timing: dict[str, Any]
    setup: RealtimeSetup
    driver: dict[str, Any] = field(default_factory=dict)
    wall_time: float = 0.0


def drive(driver: Driver, controller: SafeController, trajectory: TaskTrajectory,
          duration: float, options: DriveOptions | None = None, say: Any = None,
          warm_q: np.ndarray | None = None) -> DriveRecord:
    """Run ``controller`` on the robot behind ``driver`` for ``duration`` seconds.

    ``warm_q``: a configuration (the config's initial one) at which the controller is stepped
    once before connecting, so that loading its compiled kernels does not delay the first
    cycles; the controller is reset afterwards.

    Raises:
        RobotIOError: the handshake or the first state did not come; the robot's joints or
            cycle do not match the controller's.
    """
    opt = options or DriveOptions()
    try:
        rec = _loop(driver, controller, trajectory, duration, opt, say or (lambda s: None),
                    warm_q)
        wait_end = getattr(driver, "wait_end", None)
        if wait_end is not None and getattr(driver, "ended", None) is None:
            wait_end(1.0)  # the robot's END brings its own counts
        rec.driver = driver.report()
        return rec
    finally:
        driver.close()


def _warm_up(ctrl: SafeController, q: np.ndarray, ref: Reference) -> None:
    """One step at ``q`` at rest, then a reset: the law's kernels are loaded, its state clean."""
    v, f = np.zeros(ctrl.robot.nv), np.zeros(ctrl.robot.task.dim)
    ctrl.reset(q, v)
    try:
        ctrl.step(0.0, q, v, f, ref)
    except StopRun:
        pass
    ctrl.reset(q, v)


def _loop(driver: Driver, ctrl: SafeController, trajectory: TaskTrajectory, duration: float,
          opt: DriveOptions, say: Any, warm_q: np.ndarray | None) -> DriveRecord:
    robot, T = ctrl.robot, ctrl.period
    nq, nv, m = robot.nq, robot.nv, robot.task.dim
    n = int(math.floor(duration / T + 1e-9)) + 1
    X, XD, XDD = reference_rows(trajectory, T, n, CHUNK)
    refs = [Reference(X[k], XD[k], XDD[k], trajectory.rotation) for k in range(n)]
    A = {"t": np.arange(n) * T, "q": np.full((n, nq), np.nan), "v": np.full((n, nv), np.nan),
         "tau": np.full((n, nv), np.nan), "F_e_measured": np.full((n, m), np.nan),
         "s": np.full((n, m), np.nan), "stamp": np.full(n, np.nan),
         "seq": np.full(n, -1, dtype=np.int64), "fresh": np.zeros(n, dtype=np.int8),
         "read_us": np.zeros(n), "compute_us": np.zeros(n), "write_us": np.zeros(n),
         "slack_us": np.zeros(n), "tau_law": np.full((n, nv), np.nan)}
    if warm_q is not None:  # load the law's compiled kernels (0.1-1 s) before the robot waits
        _warm_up(ctrl, warm_q, refs[0])
    setup = enter_realtime(opt.priority, opt.cpu)  # before the robot's clock starts
    try:
        return _cycles(driver, ctrl, opt, say, n, refs, A, setup)
    finally:
        leave_realtime(setup)


def _cycles(driver: Driver, ctrl: SafeController, opt: DriveOptions, say: Any, n: int,
            refs: list[Reference], A: dict[str, np.ndarray], setup: RealtimeSetup,
            ) -> DriveRecord:
    """The session: hand-shake, first state, the cycles, the record."""
    robot, T = ctrl.robot, ctrl.period
    nq, nv, m = robot.nq, robot.nv, robot.task.dim
    Q, V, TAU, FM, S, TL = A["q"], A["v"], A["tau"], A["F_e_measured"], A["s"], A["tau_law"]
    STAMP, SEQ, FRESH = A["stamp"], A["seq"], A["fresh"]
    RD, CP, WR, SL = A["read_us"], A["compute_us"], A["write_us"], A["slack_us"]
    state, f_e = RobotState(nq, nv), np.zeros(m)
    rows = np.asarray(robot.task.rows)
    lim = ctrl.limits
    driver.open(opt.connect_timeout)
    check_joints(driver.joint_names, robot)
    if abs(driver.period - T) > 1e-9 * T:
        raise RobotIOError(f"the robot's cycle is {driver.period * 1e3:g} ms, the "
                           f"controller's period {T * 1e3:g} ms: they must be equal")
    if getattr(driver, "samples", -1) > 0:
        n = min(n, int(driver.samples))  # type: ignore[attr-defined]
    T_ns, window_ns = round(T * 1e9), round(driver.window * 1e9)
    lockstep = driver.lockstep
    # a robot without a wrench sensor: the law gets F_e = 0 (said in the summary)
    has_wrench = bool(getattr(driver, "has_wrench", True))
    if not driver.read(state, time.perf_counter_ns() + round(opt.connect_timeout * 1e9)):
        raise RobotIOError(f"no state from the robot within {opt.connect_timeout:g} s of the "
                           "handshake")
    ctrl.reset(state.q.copy(), state.v.copy())
    signals = ctrl.signals
    s_view = signals.get("s") if hasattr(signals, "get") else None
    miss = np.zeros(n, dtype=bool)
    anchor = state.arrival_ns
    stale = misses = 0
    k_done, reason, stopped, interrupted = -1, "", False, False
    start = time.perf_counter()
    steal0 = cpu_steal_ms()
    mode = "lockstep" if lockstep else "realtime"
    k = 0
    try:
        while k < n:
            try:
                if k == 1:  # inside the loop: from this line on a Ctrl-C is a safe stop
                    say(f"driving {ctrl.name} for {n} cycles ({mode}, period {T * 1e3:g} ms)")
                t0 = time.perf_counter_ns()
                fresh = k == 0
                if k > 0:
                    if lockstep:
                        # a robot that fell silent is not waited for again during the stop
                        wait = T if stale else opt.lockstep_timeout
                        fresh = driver.read(state, t0 + round(wait * 1e9))
                    else:
                        due = anchor + k * T_ns
                        sleep_until(due - 150_000, 0)
                        fresh = driver.read(state, due + T_ns // 2)
                        if fresh:  # follow the robot's clock; jump after a long hiccup
                            late_ns = state.arrival_ns - due
                            anchor += late_ns if abs(late_ns) > T_ns // 2 else late_ns // 4
                t1 = time.perf_counter_ns()
                if fresh:
                    stale = 0
                else:
                    stale += 1
                    ended = getattr(driver, "ended", None)
                    if ended is not None:
                        reason = f"the robot ended the session: {ended[1]}"
                        break
                    if lockstep or stale >= lim.stale_periods:
                        ctrl.trip(k * T, f"stale state: no new state for {stale} cycle(s)",
                                  last_seq=state.seq)
                if has_wrench:
                    np.take(state.wrench, rows, out=f_e)
                tau = ctrl.step(k * T, state.q, state.v, f_e, refs[k])
                t2 = time.perf_counter_ns()
                driver.write(tau, state.seq)
                t3 = time.perf_counter_ns()
                slack = state.arrival_ns + window_ns - t3
                late = not lockstep and (slack < 0 or not fresh)
                misses = misses + 1 if late else 0
                if misses >= lim.max_misses:
                    ctrl.trip(k * T, f"{misses} consecutive deadline misses", slack_us=slack * 1e-3)
                Q[k], V[k], TAU[k], FM[k], TL[k] = state.q, state.v, tau, f_e, ctrl.law_torque
                if s_view is not None:
                    S[k] = s_view
                STAMP[k], SEQ[k], FRESH[k], miss[k] = state.stamp, state.seq, fresh, late
                RD[k], CP[k], WR[k], SL[k] = (t1 - t0) * 1e-3, (t2 - t1) * 1e-3, (
                    t3 - t2) * 1e-3, slack * 1e-3
                k_done = k
                k += 1
            except KeyboardInterrupt:
                if interrupted:  # a second Ctrl-C: no more stop
                    raise
                interrupted = True
                ctrl.trip(k * T, "interrupted (Ctrl-C or SIGTERM)")
                say("interrupted: commanding the safe stop (Ctrl-C again to abandon it)")
    except StopRun as stop:
        stopped, reason = True, f"t = {k * T:.4f} s: {stop}"
    except KeyboardInterrupt:
        reason = f"abandoned at t = {k * T:.4f} s (second Ctrl-C)"
    wall = time.perf_counter() - start
    steal1 = cpu_steal_ms()
    if ctrl.tripped and not reason:
        reason = f"safety stop after {ctrl.trip_record.reason}"  # type: ignore[union-attr]
    kept = k_done + 1
    arrays = {key: a[:kept] for key, a in A.items()}
    busy = (A["compute_us"][:kept] + A["write_us"][:kept]) * 1e3
    timing = cycle_statistics(busy.astype(np.int64), miss[:kept], T)
    timing.update(_extra_timing(arrays, kept, T, lockstep))
    timing["wrench"] = "measured" if has_wrench else "not measured: F_e = 0 given to the law"
    # the host's share: misses while the hypervisor ran something else are not the loop's
    timing["steal_ms"] = None if steal0 is None or steal1 is None else steal1 - steal0
    return DriveRecord(arrays, reason, stopped, interrupted, timing, setup, {}, wall)


def _extra_timing(a: dict[str, np.ndarray], kept: int, T: float,
                  lockstep: bool) -> dict[str, Any]:
    """Stale cycles, the controller's share of the period, slack percentiles."""
    if kept == 0:
        return {}
    compute = a["compute_us"]
    return {"clock": "lockstep" if lockstep else "realtime",
            "stale_cycles": int(kept - a["fresh"].sum()),
            "compute_p50_us": float(np.percentile(compute, 50)),
            "compute_p99_us": float(np.percentile(compute, 99)),
            "controller_share_p50": float(np.percentile(compute, 50) * 1e-6 / T),
            "slack_p1_us": float(np.percentile(a["slack_us"], 1)),
            "slack_min_us": float(a["slack_us"].min())}
