"""A drive's recording as an ordinary run log (the fields of :data:`rtdic.sim.loop.LOG_FIELDS`).

What a robot gives is the state, the measured wrench and what was commanded; the rest of the
log is derived after the loop, from the controller's nominal model and the config:

* ``x``, ``e``, ``e_dot`` (and ``nullspace_drift``): the model's kinematics of the measured
  ``q, v``, against the reference the controller was given;
* ``xddot``: **estimated**, the central difference of ``ẋ`` (a robot does not measure it),
  and ``eta`` (eq. 11) from it;
* ``F_e`` = ``F_e_measured``: the measured wrench in task coordinates (the true force is
  unknown on a robot);
* ``x_ideal``, ``e_ideal``, ``x_e``, ``d_x``: the ideal impedance response, the wall and the
  disturbance **of the config** (its model of the world; on the simulated robot, the truth).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from rtdic.controllers.gains import TargetImpedance
from rtdic.controllers.safety import SafeController
from rtdic.law.impedance import impedance_error
from rtdic.model.task_space import Reference
from rtdic.robot_io.drive import DriveRecord
from rtdic.sim.chunks import reference_rows
from rtdic.sim.loop import CHUNK, RunLog, ideal_response
from rtdic.sim.plant import Plant
from rtdic.sim.trajectory import TaskTrajectory


def drive_log(rec: DriveRecord, ctrl: SafeController, plant: Plant, trajectory: TaskTrajectory,
              impedance: TargetImpedance) -> RunLog:
    """The run log of a drive (see the module's docstring for what is derived and how)."""
    robot, T = ctrl.robot, ctrl.period
    a = dict(rec.arrays)
    n, m, p = a["t"].shape[0], robot.task.dim, robot.task.n_position
    X_d, XD_d, XDD_d = reference_rows(trajectory, T, max(n, 1), CHUNK)
    X_d, XD_d, XDD_d = X_d[:n], XD_d[:n], XDD_d[:n]
    x, xdot, e = np.zeros((n, m)), np.zeros((n, m)), np.zeros((n, m))
    drift = np.zeros(n)
    q0 = a["q"][0] if n else None
    finite = np.isfinite(a["q"]).all(axis=1) & np.isfinite(a["v"]).all(axis=1)
    for k in range(n):
        if not finite[k]:  # a state the safety layer refused: nothing to derive from it
            x[k] = xdot[k] = e[k] = drift[k] = np.nan
            continue
        kin = robot.kinematics(a["q"][k], a["v"][k])
        x[k], xdot[k] = kin.x, kin.xdot
        e[k] = robot.task.error(Reference(X_d[k], XD_d[k], XDD_d[k], trajectory.rotation),
                                kin.placement)
        if robot.is_redundant and q0 is not None:
            dq = pin.difference(robot.model, q0, a["q"][k])
            drift[k] = np.linalg.norm(dq - np.linalg.pinv(kin.J) @ (kin.J @ dq))
    e_dot = XD_d - xdot
    xddot = np.gradient(xdot, T, axis=0) if n > 1 else np.zeros((n, m))
    eta = np.zeros((n, m))
    fm = a["F_e_measured"]
    for k in range(n):
        impedance_error(XDD_d[k], xddot[k], e_dot[k], e[k], fm[k], impedance.K_p,
                        impedance.K_d, 1.0 / impedance.M_m, eta[k])
    if n:
        e_ideal, x_ideal = ideal_response(plant, trajectory, impedance, T, n, e[0], e_dot[0])
    else:
        e_ideal = x_ideal = np.zeros((0, m))
    loc = plant.environment.location
    x_e = loc.sample_many(a["t"])[0] if loc is not None and n else np.zeros((n, p))
    arrays = {"t": a["t"], "q": a["q"], "v": a["v"], "tau": a["tau"], "x": x, "x_d": X_d,
              "x_ideal": x_ideal, "e": e, "e_dot": e_dot, "e_ideal": e_ideal, "xddot": xddot,
              "eta": eta, "F_e": fm, "F_e_measured": fm, "d_x": plant.disturbance.many(a["t"]),
              "x_e": x_e, "s": _surface(a["s"], eta, T)}
    if robot.is_redundant:
        arrays["nullspace_drift"] = drift
    for key in ("stamp", "seq", "fresh", "read_us", "compute_us", "write_us", "slack_us",
                "tau_law"):
        arrays[key] = a[key]
    info: dict[str, Any] = {
        "backend": {"controller": ctrl.backend.as_dict()},
        "loop": f"rtdic drive ({rec.timing.get('clock', '?')})",
        "timing": rec.timing, "realtime": rec.setup.as_dict(), "driver": rec.driver,
        "derived": "x, e, e_dot from the nominal model's kinematics of the measured state; "
                   "xddot estimated (central difference of xdot), eta from it; F_e is the "
                   "measured wrench; x_ideal, x_e, d_x from the config's model of the world",
        **ctrl.run_info(),
    }
    if rec.stopped:
        info["stopped"] = True
    if rec.interrupted:
        info["interrupted"] = True
    return RunLog(ctrl.name, arrays, False, rec.reason, rec.wall_time, info)


def _surface(s: np.ndarray, eta: np.ndarray, T: float) -> np.ndarray:
    """The controller's surface; ``∫η dt`` (trapezoid) where it has none, as ``simulate``."""
    if s.size and np.all(np.isfinite(s)):
        return s
    out = np.zeros_like(eta)
    if eta.shape[0] > 1:
        out[1:] = np.cumsum(0.5 * T * (eta[1:] + eta[:-1]), axis=0)
    return out
