"""The driver for a robot that speaks rtdic's wire format (:mod:`rtdic.robot_io.wire`) over UDP.

``rtdic robot`` serves one; a C++ or ROS 2 bridge to real hardware can implement the same
format (``docs/wire.md``) and be driven by this class unchanged.
"""

from __future__ import annotations

import socket
import time
from typing import Any

import numpy as np

from rtdic.errors import RobotIOError
from rtdic.robot_io.driver import RobotState
from rtdic.robot_io.timing import receive
from rtdic.robot_io.wire import (
    COMMAND,
    END,
    END_COUNTERS,
    END_STOPPED,
    HELLO,
    STATE,
    WELCOME,
    Inbox,
    Message,
    bind_udp,
    is_loopback,
)


class UdpDriver:
    """A :class:`~rtdic.robot_io.driver.Driver` over rtdic's UDP wire format.

    Args:
        host: the robot's address (the loopback unless ``allow_remote``).
        port: the robot's UDP port.
        token: the robot's per-run token (``rtdic robot`` prints it and writes ``--token-file``).
        allow_remote: allow a non-loopback robot address.
        spin_us: in the last ``spin_us`` before a read's deadline, :meth:`read` polls the
            socket instead of blocking on it [µs]; default: one robot cycle (the real-time
            loop calls :meth:`read` just before a state is due, with the watchdog's deadline
            half a cycle after it).
    """

    def __init__(self, host: str, port: int, token: str, *, allow_remote: bool = False,
                 spin_us: float | None = None):
        if not allow_remote and not is_loopback(host):
            raise RobotIOError(f"robot address {host} is not the loopback; pass --allow-remote "
                               "to drive a robot on another interface")
        if len(token) != 32 or not all(c in "0123456789abcdef" for c in token):
            raise RobotIOError("the robot token must be 32 lower-case hex digits (rtdic robot "
                               "prints it)")
        self.host, self.port, self.token = host, port, token
        self._spin_us = spin_us
        self.spin_ns = 0
        self.joint_names: tuple[str, ...] = ()
        self.period, self.window, self.lockstep, self.samples = 0.0, 0.0, True, -1
        self.has_wrench = False
        self.session = 0
        self.ended: tuple[int, str, dict[str, int]] | None = None
        self.counts = {"dropped_garbage": 0, "dropped_version": 0, "dropped_session": 0,
                       "dropped_source": 0, "dropped_stale": 0}
        self._sock: socket.socket | None = None
        self._peer: tuple[Any, ...] = ()

    def open(self, timeout: float) -> None:
        """Send HELLO until WELCOME arrives (every 0.2 s), at most ``timeout`` seconds."""
        info = socket.getaddrinfo(self.host, self.port, type=socket.SOCK_DGRAM)[0]
        self._peer = info[4]
        local = "::1" if info[0] == socket.AF_INET6 else "127.0.0.1"
        self._sock = bind_udp(local if is_loopback(self.host) else "", 0)
        hello = Message.create(HELLO, 0, 0)
        hello.fields["token"][0] = self.token.encode()
        inbox = Inbox(0, 0)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self._sock.sendto(hello.buffer, self._peer)
            stop = min(end, time.monotonic() + 0.2)
            stop_ns = time.perf_counter_ns() + round((stop - time.monotonic()) * 1e9)
            while (got := receive(self._sock, inbox.buffer, stop_ns)) is not None:
                n, addr = got
                if addr[:2] == self._peer[:2] and inbox.check(n, None) == WELCOME:
                    self._welcome(inbox.views[WELCOME].fields)
                    return
        self.close()
        raise RobotIOError(
            f"robot at {self.host}:{self.port} did not answer the handshake within {timeout:g} s "
            "(not running, busy with another client, or a wrong token)")

    def _welcome(self, f: dict[str, np.ndarray]) -> None:
        self.session = int(f["session"][0])
        nq, nv = int(f["nq"][0]), int(f["nv"][0])
        self.period, self.window = float(f["period"][0]), float(f["window"][0])
        self.lockstep, self.has_wrench = int(f["clock"][0]) == 1, bool(f["has_wrench"][0])
        self.samples = int(f["samples"][0])
        self.joint_names = tuple(bytes(f["joints"][0]).decode().split(","))
        self.nq, self.nv = nq, nv
        self.spin_ns = round(self.period * 1e9 if self._spin_us is None else self._spin_us * 1e3)
        self._inbox = Inbox(nq, nv)
        self._state = self._inbox.views[STATE].fields
        self._end = self._inbox.views[END].fields
        self._cmd = Message.create(COMMAND, nq, nv)
        self._cmd.fields["session"][0] = self.session
        self._tau = self._cmd.fields["tau"]
        self._cseq = self._cmd.fields["seq"]

    def read(self, state: RobotState, deadline_ns: int) -> bool:
        """The next state (newer than ``state.seq``) before ``deadline_ns``, polled when due."""
        sock, inbox, counts = self._sock, self._inbox, self.counts
        if sock is None or self.ended is not None:
            return False
        drops = (None, "dropped_garbage", "dropped_version", "dropped_session")
        fresh = False
        while True:
            got = receive(sock, inbox.buffer, 0 if fresh else deadline_ns,
                          0 if self.lockstep else self.spin_ns)
            if got is None:
                return fresh
            n, addr = got
            if addr[:2] != self._peer[:2]:
                counts["dropped_source"] += 1
                continue
            kind = inbox.check(n, self.session)
            if kind < 0:
                counts[drops[-kind]] += 1  # type: ignore[index]
                continue
            if kind == END:
                self._ended()
                return fresh
            if kind != STATE:  # a repeated WELCOME (sent thrice), or a client's kind
                if kind != WELCOME:
                    counts["dropped_garbage"] += 1
                continue
            seq = int(inbox.seq[0])
            if seq <= state.seq:
                counts["dropped_stale"] += 1  # out of order or repeated
                continue
            s = self._state
            state.arrival_ns = time.perf_counter_ns()
            state.seq, state.stamp = seq, float(s["stamp"][0])
            np.copyto(state.q, s["q"])
            np.copyto(state.v, s["v"])
            np.copyto(state.wrench, s["wrench"])
            np.copyto(state.tau_measured, s["tau_measured"])
            if self.lockstep:
                return True
            fresh = True  # then only what is already queued: behind the robot, the newest wins

    def _ended(self) -> None:
        f = self._end
        text = bytes(f["text"][0]).rstrip(b"\0").decode(errors="replace")
        self.ended = (int(f["code"][0]), text,
                      {k: int(c) for k, c in zip(END_COUNTERS, f["counters"], strict=True)})

    def write(self, tau: np.ndarray, seq: int) -> None:
        """Send ``tau`` [N·m] answering state ``seq``."""
        if self._sock is None:
            return
        np.copyto(self._tau, tau)
        self._cseq[0] = seq
        try:
            self._sock.sendto(self._cmd.buffer, self._peer)
        except OSError:  # the robot is gone: the watchdog sees its silence
            pass

    def wait_end(self, timeout: float) -> None:
        """Wait up to ``timeout`` seconds for the robot's END (its counters)."""
        state = RobotState(self.nq, self.nv)
        state.seq = 2**62  # every STATE is stale now
        end = time.perf_counter_ns() + int(timeout * 1e9)
        while self.ended is None and time.perf_counter_ns() < end:
            self.read(state, end)

    def close(self) -> None:
        """Send END (stopped) and close the socket."""
        if self._sock is None:
            return
        if self.session:
            msg = Message.create(END, 0, 0)
            msg.fields["session"][0], msg.fields["code"][0] = self.session, END_STOPPED
            msg.fields["text"][0] = b"client closed the session"
            for _ in range(3):
                try:
                    self._sock.sendto(msg.buffer, self._peer)
                except OSError:
                    break
        self._sock.close()
        self._sock = None

    def report(self) -> dict[str, Any]:
        """The client's drop counts and the robot's END (code, text, counters), if received."""
        out: dict[str, Any] = {"client": dict(self.counts)}
        if self.ended is not None:
            out["robot"] = {"code": self.ended[0], "text": self.ended[1], **self.ended[2]}
        return out
