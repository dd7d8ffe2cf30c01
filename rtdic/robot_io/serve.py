"""``rtdic robot``: serve a plant over the wire for one session (see :mod:`.sim_robot`)."""

from __future__ import annotations

import math
import secrets
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rtdic.controllers.base import Controller
from rtdic.controllers.gains import TargetImpedance
from rtdic.errors import RobotIOError, StopRun
from rtdic.robot_io.sim_robot import (
    RobotLink,
    RobotOptions,
    handshake,
    send_end,
)
from rtdic.robot_io.wire import CLOCKS, END_FINISHED, END_STOPPED, bind_udp, is_loopback
from rtdic.sim.loop import RunLog, simulate
from rtdic.sim.plant import Plant
from rtdic.sim.trajectory import TaskTrajectory


@dataclass
class Served:
    """The outcome of a session: the plant's own log (the truth) and the robot's counts."""

    log: RunLog
    counts: dict[str, int]
    overruns: int
    peer: str


class _Silent(Controller):
    """Zero torque: the controller of the warm-up run."""

    @property
    def signals(self) -> dict[str, np.ndarray]:  # type: ignore[override]
        """No signals."""
        return {}

    def step(self, t: float, q: np.ndarray, v: np.ndarray, f_e: np.ndarray,
             ref: object) -> np.ndarray:
        """Zero torque."""
        return np.zeros(self.robot.nv)


def new_token(token_file: str | Path | None = None) -> str:
    """A per-run token (32 hex digits), written to ``token_file`` (mode 0600) if given."""
    token = secrets.token_hex(16)
    if token_file is not None:
        path = Path(token_file)
        path.write_text(token + "\n")
        path.chmod(0o600)
    return token


def open_socket(host: str, port: int, allow_remote: bool,
                say: Callable[[str], None]) -> Any:
    """The robot's UDP socket; a non-loopback ``host`` only with ``allow_remote`` (warned)."""
    if not is_loopback(host):
        if not allow_remote:
            raise RobotIOError(f"{host} is not the loopback: the simulated robot binds there "
                               "only with --allow-remote")
        say(f"WARNING: serving on {host}, reachable from other machines; only the client "
            "with the token is served")
    return bind_udp(host, port)


def warm_up(plant: Plant, trajectory: TaskTrajectory, impedance: TargetImpedance, T: float,
            q0: np.ndarray, v0: np.ndarray) -> None:
    """Two cycles with a silent controller: the plant's kernels compiled or loaded.

    Loading takes 0.1-1 s in a new process, a first compilation (a cold cache, e.g. the MuJoCo
    engine's kernels) tens of seconds: done before the robot says it is ready and before a
    client waits on its clock. Repeating it in the same process costs milliseconds.
    """
    simulate(plant, _Silent(plant.robot, T), trajectory, impedance, T, q0, v0, fuse=False)


def serve(
    plant: Plant, trajectory: TaskTrajectory, impedance: TargetImpedance, duration: float,
    q0: np.ndarray, v0: np.ndarray, sock: Any, token: str, options: RobotOptions,
    say: Callable[[str], None],
) -> Served:
    """Wait for a client, then run the plant with it for ``duration`` seconds.

    Raises:
        RobotIOError: no client hand-shook within ``options.wait``; a bad option.
    """
    if options.clock not in CLOCKS:
        raise RobotIOError(f"clock must be one of {CLOCKS}, got {options.clock!r}")
    T, dt = options.period, plant.settings.dt
    if not (math.isfinite(T) and T > 0 and 0 < options.window < 1):
        raise RobotIOError("the robot's period must be > 0 and its window in (0, 1)")
    samples = int(math.floor(duration / T + 1e-9)) + 1
    warm_up(plant, trajectory, impedance, T, q0, v0)
    peer, session, drops = handshake(sock, token, plant.robot, options, samples, say)
    say(f"session with {peer[0]}:{peer[1]} ({options.clock}, period {T * 1e3:g} ms, "
        f"{samples} cycles, plant step {dt * 1e3:g} ms)")
    link = RobotLink(plant.robot, sock, peer, session, options, say)
    link.allocate(samples)
    for k, n in drops.items():
        link.counts[k] += n
    # realtime: the reference, wall and ideal response of the whole run computed before the
    # first cycle (a chunk computed mid-run would hold a cycle up); lockstep keeps the chunks
    # of rtdic run, which a bit-for-bit comparison needs
    chunk = samples if options.clock == "realtime" else None
    code, text = END_FINISHED, "finished"
    try:
        log = simulate(plant, link, trajectory, impedance, duration, q0, v0, fuse=False,
                       chunk=chunk)
    except KeyboardInterrupt:
        send_end(sock, peer, session, END_STOPPED, "the robot was stopped", link.counts)
        raise
    if log.info.get("stopped") or log.diverged:
        code, text = END_STOPPED, log.reason
    send_end(sock, peer, session, code, text, link.counts)
    kept = len(log.arrays["t"])
    log.arrays["robot_send_late_us"] = link.send_late_us[:kept]
    log.arrays["robot_command_us"] = link.command_us[:kept]
    log.info["robot"] = {"clock": options.clock, "period": T, "window": options.window,
                         **link.counts, "overruns": link.overruns}
    return Served(log, dict(link.counts), link.overruns, f"{peer[0]}:{peer[1]}")


__all__ = ["RobotOptions", "Served", "StopRun", "new_token", "open_socket", "serve"]
