"""A simulated robot in its own process: the config's plant behind the wire format.

The plant runs :func:`rtdic.sim.loop.simulate` — the same engine, perturbations, environment,
contact and force noise as ``rtdic run`` — with a :class:`RobotLink` as its controller: each
sample the link sends the measured state (``STATE``) and returns the torque that came back
(``COMMAND``). Two clocks:

* ``lockstep``: the plant advances one cycle per command (hardware-in-the-loop stepping); a
  drive against it reproduces ``rtdic run`` bit for bit.
* ``realtime``: cycle ``k``'s state leaves at ``t0 + k·T`` on the robot's own clock (sleep,
  then spin); the command for it must arrive within ``window`` (a fraction of ``T``; the rest
  is the plant's integration). The cycle applies the latest command the robot has: when the
  one for ``k`` is not there in time, the cycle is *missed* (counted) and the previous
  command is held, as on a robot whose controller is late.

Only the client that hand-shook with the robot's token is served; every other datagram is
dropped and counted (and the first few of each kind logged on stderr).
"""

from __future__ import annotations

import os
import secrets
import signal
import socket
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rtdic.controllers.base import Controller
from rtdic.errors import RobotIOError, StopRun
from rtdic.model.task_space import Reference
from rtdic.robot_io.timing import receive, sleep_until
from rtdic.robot_io.wire import (
    CLOCKS,
    COMMAND,
    END,
    END_COUNTERS,
    HELLO,
    STATE,
    WELCOME,
    Inbox,
    Message,
    joint_text,
)

#: Fault injections for tests: ``KIND@T`` (from the sample at ``T`` seconds on, once).
FAULTS = ("nan", "stale", "reorder", "garbage", "die")


@dataclass
class RobotOptions:
    """How the simulated robot serves.

    Attributes:
        clock: ``lockstep`` or ``realtime``.
        period: the robot's cycle [s] (the controllers' period).
        window: the fraction of ``period`` a command may take to arrive (``realtime``).
        wait: how long to wait for a client's HELLO [s].
        lockstep_timeout: ``lockstep``: how long to wait for a command [s].
        lost_after: ``realtime``: no command for this long ends the session [s].
        faults: ``(kind, t)`` injections (tests).
    """

    clock: str = "lockstep"
    period: float = 0.001
    window: float = 0.8
    wait: float = 120.0
    lockstep_timeout: float = 10.0
    lost_after: float = 0.5
    faults: list[tuple[str, float]] = field(default_factory=list)


class RobotLink(Controller):
    """The robot's end of the wire, as the simulation's controller (see the module)."""

    type_name = "robot-link"

    def __init__(self, robot: Any, sock: socket.socket, peer: Any, session: int,
                 options: RobotOptions, log: Any):
        super().__init__(robot, options.period, name="robot")
        self.sock, self.peer, self.session, self.options = sock, peer, session, options
        self._say = log
        nq, nv = robot.nq, robot.nv
        self._state = Message.create(STATE, nq, nv)
        self._state.fields["session"][0] = session
        self._inbox = Inbox(nq, nv)
        self._cmd = self._inbox.views[COMMAND].fields["tau"]
        self._rows = np.asarray(robot.task.rows)
        self._held = np.zeros(nv)  # the latest command received
        self._held_seq = -1
        self.counts = dict.fromkeys(END_COUNTERS, 0)
        self.overruns = 0  # realtime: the robot itself reached a cycle after it was due
        self._period_ns = round(options.period * 1e9)
        self._window_ns = round(options.window * options.period * 1e9)
        # the command is waited for in the kernel: a robot that spun here at its higher
        # priority would starve a client on the same CPU
        self._spin_ns = 0
        self._t0_ns = 0
        self._last_cmd_ns = 0
        self._faults = sorted(options.faults, key=lambda f: f[1])
        self._logged: dict[str, int] = {}
        self._stale = -1  # the "stale" fault: the cycle whose sequence number repeats
        self._n = 0
        self.allocate(0)

    def allocate(self, n: int) -> None:
        """Preallocate the per-cycle timing of ``n`` cycles [µs].

        The state's lateness against the robot's clock, and when each cycle's command came
        after its state.
        """
        self._n = n
        self.send_late_us = np.zeros(n)
        self.command_us = np.full(n, np.nan)
        self._sent_ns = np.zeros(n, dtype=np.int64)

    @property
    def signals(self) -> dict[str, np.ndarray]:  # type: ignore[override]
        """No internal signals."""
        return {}

    def reset(self, q: np.ndarray, v: np.ndarray) -> None:  # noqa: D102
        self._k = -1

    def step(self, t: float, q: np.ndarray, v: np.ndarray, f_e: np.ndarray,
             ref: Reference) -> np.ndarray:
        """Send the state of sample ``k`` and return the command the robot then has."""
        k = self._k = self._k + 1
        realtime = self.options.clock == "realtime"
        now = time.perf_counter_ns()
        if realtime:
            if k == 0:
                self._t0_ns = self._last_cmd_ns = now + 2_000_000  # 2 ms to settle
            due = self._t0_ns + k * self._period_ns
            if now > due:
                self.overruns += 1
            else:
                sleep_until(due)
        else:
            due = now
        f = self._state.fields
        f["seq"][0], f["stamp"][0] = k, t
        f["q"][:], f["v"][:] = q, v
        f["wrench"][:] = 0.0
        f["wrench"][self._rows] = f_e
        f["tau_measured"][:] = self._held
        self._faulty_send(t, k)
        if k < self._n:
            self.send_late_us[k] = (time.perf_counter_ns() - due) * 1e-3 if realtime else 0.0
        deadline = due + (self._window_ns if realtime
                          else round(self.options.lockstep_timeout * 1e9))
        if not self._await(k, deadline):
            if not realtime:
                raise StopRun(f"no command within {self.options.lockstep_timeout:g} s "
                              "(lockstep): the client is gone")
            self.counts["missed"] += 1
            if time.perf_counter_ns() - self._last_cmd_ns > self.options.lost_after * 1e9:
                raise StopRun(f"no command for {self.options.lost_after:g} s: the client is "
                              "gone")
        self.counts["cycles"] += 1
        return self._held.copy()

    def _await(self, k: int, deadline_ns: int) -> bool:
        """Receive until the command for ``k`` arrived (True) or ``deadline_ns`` (False)."""
        sock, inbox = self.sock, self._inbox
        spin = self._spin_ns
        while (got := receive(sock, inbox.buffer, deadline_ns, spin)) is not None:
            n, addr = got
            if addr[:2] != self.peer[:2]:
                self._drop("dropped_source", f"a datagram from {addr[0]}:{addr[1]}")
                continue
            kind = inbox.check(n, self.session)
            if kind < 0 or kind not in (COMMAND, END):
                name = {-2: "dropped_version", -3: "dropped_session"}.get(kind, "dropped_garbage")
                self._drop(name, f"{name.removeprefix('dropped_')} datagram ({n} bytes)")
                continue
            if kind == END:
                raise StopRun("the client ended the session")
            seq = int(inbox.seq[0])
            if seq > k:
                self._drop("dropped_garbage", f"a command for cycle {seq} during cycle {k}")
                continue
            if seq <= self._held_seq:  # a second answer to a state already answered
                self.counts["late"] += 1
                continue
            if not np.all(np.isfinite(self._cmd)):
                self._drop("dropped_garbage", f"a non-finite command for cycle {seq}")
                continue
            self._held[:], self._held_seq = self._cmd, seq
            self._last_cmd_ns = time.perf_counter_ns()
            if seq < self._n:
                self.command_us[seq] = (self._last_cmd_ns - self._sent_ns[seq]) * 1e-3
            if seq == k:
                return True
            self.counts["late"] += 1
        return False

    def _drop(self, counter: str, what: str) -> None:
        self.counts[counter] += 1
        shown = self._logged.get(counter, 0)
        if shown < 3:
            self._logged[counter] = shown + 1
            self._say(f"dropped {what}" + (" (further ones counted only)" if shown == 2 else ""))

    def _faulty_send(self, t: float, k: int) -> None:
        """Send the state, with the injected fault due at ``t`` (tests)."""
        buf = self._state.buffer
        if k < self._n:
            self._sent_ns[k] = time.perf_counter_ns()
        while self._faults and t >= self._faults[0][1] - 1e-12:
            kind, _ = self._faults.pop(0)
            f = self._state.fields
            if kind == "die":
                os.kill(os.getpid(), signal.SIGKILL)
            elif kind == "nan":
                f["q"][0] = np.nan
            elif kind == "garbage":
                self.sock.sendto(secrets.token_bytes(len(buf)), self.peer)
                self.sock.sendto(b"RTDC" + secrets.token_bytes(7), self.peer)
            elif kind == "reorder" and k >= 1:
                f["seq"][0] = k - 1  # an old state arrives again, then the real one
                self.sock.sendto(buf, self.peer)
                f["seq"][0] = k
            elif kind == "stale":
                self._stale = k
        if self._stale >= 0:
            self._state.fields["seq"][0] = self._stale  # the sequence stops advancing
        self.sock.sendto(buf, self.peer)


def handshake(sock: socket.socket, token: str, robot: Any, options: RobotOptions,
              samples: int, log: Any) -> tuple[Any, int, dict[str, int]]:
    """Wait for a HELLO with ``token``; answer WELCOME. ``(peer, session, drop counts)``."""
    inbox = Inbox(0, 0)
    drops = {"dropped_token": 0, "dropped_garbage": 0, "dropped_version": 0}
    end = time.perf_counter_ns() + round(options.wait * 1e9)
    while (got := receive(sock, inbox.buffer, end)) is not None:
        n, addr = got
        kind = inbox.check(n, None)
        if kind != HELLO:
            name = "dropped_version" if kind == Inbox.BAD_VERSION else "dropped_garbage"
            drops[name] += 1
            log(f"dropped a datagram from {addr[0]}:{addr[1]} before the handshake ({name})")
            continue
        given = bytes(inbox.views[HELLO].fields["token"][0])
        if not secrets.compare_digest(given, token.encode()):
            drops["dropped_token"] += 1
            log(f"dropped HELLO from {addr[0]}:{addr[1]}: wrong token")
            continue
        session = secrets.randbits(63) | 1
        welcome = Message.create(WELCOME, 0, 0)
        f = welcome.fields
        f["session"][0], f["nq"][0], f["nv"][0] = session, robot.nq, robot.nv
        f["clock"][0], f["has_wrench"][0] = CLOCKS.index(options.clock), 1
        f["period"][0] = options.period
        f["window"][0] = (options.window * options.period if options.clock == "realtime"
                          else options.lockstep_timeout)
        f["samples"][0], f["joints"][0] = samples, joint_text(robot.joint_names)
        for _ in range(3):  # UDP: the client retries HELLO anyway
            sock.sendto(welcome.buffer, addr)
        return addr, session, drops
    raise RobotIOError(f"no client hand-shook within {options.wait:g} s")


def send_end(sock: socket.socket, peer: Any, session: int, code: int, text: str,
             counts: dict[str, int]) -> None:
    """Tell the client the session ended (three times: UDP)."""
    msg = Message.create(END, 0, 0)
    f = msg.fields
    f["session"][0], f["code"][0] = session, code
    f["counters"][:] = [counts.get(k, 0) for k in END_COUNTERS]
    f["text"][0] = text.encode()[:255]
    for _ in range(3):
        try:
            sock.sendto(msg.buffer, peer)
        except OSError:
            break


def say(text: str) -> None:
    """A line on stderr from the robot process."""
    print(f"rtdic robot: {text}", file=sys.stderr, flush=True)
