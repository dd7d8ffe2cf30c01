"""Real-time plumbing: absolute-deadline waits, the OS's real-time settings, cycle statistics."""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import os
import select
import socket
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

#: The last stretch before a deadline spent spinning instead of sleeping [ns]
#: (``time.sleep`` overshoots ~30 µs median, ~70 µs p99 here).
SPIN_NS = 150_000


def sleep_until(deadline_ns: int, spin_ns: int = SPIN_NS) -> None:
    """Sleep until ``spin_ns`` before ``deadline_ns`` (``perf_counter_ns``), then spin."""
    left = deadline_ns - time.perf_counter_ns()
    if left > spin_ns:
        time.sleep((left - spin_ns) * 1e-9)
    while time.perf_counter_ns() < deadline_ns:
        pass


@dataclass
class RealtimeSetup:
    """What the loop asked of the OS and what it got (reported, never silently dropped).

    Attributes:
        granted: the settings applied (``sched_fifo``, ``affinity``, ``mlockall``,
            ``gc_frozen``).
        refused: each setting refused, with the OS's reason.
    """

    granted: dict[str, Any] = field(default_factory=dict)
    refused: dict[str, str] = field(default_factory=dict)
    _gc_was_enabled: bool = True
    _policy: tuple[int, Any] | None = None

    def as_dict(self) -> dict[str, Any]:
        """For ``summary.json``."""
        return {"granted": dict(self.granted), "refused": dict(self.refused)}


def enter_realtime(priority: int | None = 80, cpu: int | None = None,
                   lock_memory: bool = True) -> RealtimeSetup:
    """``SCHED_FIFO`` at ``priority``, pin to ``cpu``, ``mlockall``, freeze and disable ``gc``.

    ``priority`` ``None`` keeps the default scheduler; ``cpu`` ``None`` keeps the affinity.
    Undo with :func:`leave_realtime`.
    """
    setup = RealtimeSetup()
    if priority is not None:
        try:
            setup._policy = (os.sched_getscheduler(0), os.sched_getparam(0))
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
            setup.granted["sched_fifo"] = priority
        except (OSError, AttributeError) as e:
            setup._policy = None
            setup.refused["sched_fifo"] = str(getattr(e, "strerror", None) or e)
    if cpu is not None:
        try:
            os.sched_setaffinity(0, {cpu})
            setup.granted["affinity"] = [cpu]
        except (OSError, AttributeError, ValueError) as e:
            setup.refused["affinity"] = str(getattr(e, "strerror", None) or e)
    if lock_memory:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if libc.mlockall(1 | 2) == 0:  # MCL_CURRENT | MCL_FUTURE
            setup.granted["mlockall"] = True
        else:
            setup.refused["mlockall"] = os.strerror(ctypes.get_errno())
    setup._gc_was_enabled = gc.isenabled()
    gc.collect()
    gc.freeze()  # what exists now is never scanned again
    gc.disable()
    setup.granted["gc_frozen"] = True
    return setup


def leave_realtime(setup: RealtimeSetup) -> None:
    """Undo :func:`enter_realtime`."""
    if setup._policy is not None:
        try:
            os.sched_setscheduler(0, setup._policy[0], setup._policy[1])
        except OSError:
            pass
    if setup.granted.get("mlockall"):
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.munlockall()
    gc.unfreeze()
    if setup._gc_was_enabled:
        gc.enable()


def _proc_stat_ms(first: int, last: int) -> float | None:
    """The sum of columns ``first … last − 1`` of ``/proc/stat``'s ``cpu`` line [ms]."""
    try:
        with open("/proc/stat", "rb") as f:
            fields = f.readline().split()
        return sum(int(x) for x in fields[first:last]) * 1e3 / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def cpu_steal_ms() -> float | None:
    """CPU time the hypervisor has taken from this machine since boot [ms], all CPUs summed.

    The ``steal`` column of ``/proc/stat`` (kernel ticks): time a virtual CPU was ready to run
    but the host ran something else. No setting inside the guest (``SCHED_FIFO``, affinity)
    can prevent it, so a loop's misses during steal are the host's, not the loop's. ``None``
    where the kernel does not report it. Resolution: one tick (10 ms at ``USER_HZ`` = 100).
    """
    return _proc_stat_ms(8, 9)


def cpu_busy_ms() -> float | None:
    """CPU time spent running tasks on this machine since boot [ms], all CPUs summed.

    ``user + nice + system`` of ``/proc/stat`` (interrupts, idle and steal excluded); less the
    CPU time of known processes over an interval, it is what *other* processes took from them
    (a loaded machine). ``None`` where the kernel does not report it. Resolution: one tick.
    """
    return _proc_stat_ms(1, 4)


def cycle_statistics(cycle_ns: np.ndarray, miss: np.ndarray, period: float) -> dict[str, Any]:
    """Percentiles of the cycle's busy time [µs], misses and the longest run of misses."""
    n = int(cycle_ns.size)
    if n == 0:
        return {"cycles": 0}
    us = cycle_ns * 1e-3
    p50, p99, p999 = np.percentile(us, [50, 99, 99.9])
    longest, run = 0, 0
    for m in miss:  # once, after the loop
        run = run + 1 if m else 0
        longest = max(longest, run)
    return {"cycles": n, "period_us": period * 1e6, "p50_us": float(p50), "p99_us": float(p99),
            "p99_9_us": float(p999), "max_us": float(us.max()), "misses": int(miss.sum()),
            "miss_rate": float(miss.mean()), "longest_miss_run": int(longest)}


def receive(sock: socket.socket, buffer: bytearray, deadline_ns: int,
            spin_ns: int = 0) -> tuple[int, Any] | None:
    """One datagram into ``buffer`` before ``deadline_ns``: ``(nbytes, address)`` or ``None``.

    Waits in the kernel (``select``, microsecond timeouts; a socket timeout would be rounded
    up to whole milliseconds by ``poll``), and polls instead in the last ``spin_ns`` before
    the deadline. A datagram already queued is returned even when the deadline has passed.
    The socket must be non-blocking.
    """
    while True:
        left = deadline_ns - time.perf_counter_ns()
        if left > spin_ns:
            select.select((sock,), (), (), (left - spin_ns) * 1e-9)
        try:
            return sock.recvfrom_into(buffer)
        except (BlockingIOError, InterruptedError, ConnectionRefusedError):
            # ConnectionRefusedError: the ICMP answer to an earlier send, the peer is gone
            if deadline_ns - time.perf_counter_ns() <= 0:
                return None
