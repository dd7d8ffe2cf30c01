"""What ``rtdic check`` and ``rtdic run`` print: the resolved set-up and the run's results.

Every number is labelled and carries its unit; fallbacks (a plant or a loop that cannot run
compiled) are said with their reason and what they cost; joints that nothing controls are
warned about before the run.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from rtdic.controllers.safety import SafeController
from rtdic.experiments.experiment.nullspace import free_joints
from rtdic.sim.fusion import fusable

if TYPE_CHECKING:
    from rtdic.experiments.experiment import Experiment

#: What a per-sample Python loop costs against the fused compiled one, as measured on a
#: 2-core AMD EPYC VM: configs/ur5_wall.yaml, 3.3-3.6 s against 0.09-0.17 s per controller;
#: the paper's contact study, 3.1-3.3 s against 0.08-0.13 s.
PYTHON_LOOP_COST = "20-40x slower than the fused compiled loop"


def fmt(values: Sequence[float | None]) -> str:
    """``[0.001, 2.5, -]`` (4 significant digits; ``-`` for a missing value)."""
    return "[" + ", ".join("-" if v is None else f"{v:.4g}" for v in values) + "]"


def fmt_units(values: Sequence[float | None], n_position: int, position: str,
              rotation: str) -> str:
    """Per-axis values with units: ``[0.001, 0.002] m, [3e-05] rad`` (positions first)."""
    parts = [(values[:n_position], position), (values[n_position:], rotation)]
    return ", ".join(f"{fmt(v)} {u}" for v, u in parts if len(v))


def _m_bar(info: dict[str, Any]) -> str:
    """``M̄_x`` as what it is: a diagonal, or a full matrix's eigenvalues and diagonal."""
    m = np.asarray(info["m_bar"], float)
    source = info.get("m_bar_source", "given")
    said = "" if source == "given" else f" = {source}"
    if m.ndim == 1:
        return f"M_bar = diag {fmt(m.tolist())}{said}"
    if np.count_nonzero(m - np.diag(np.diag(m))) == 0:
        return f"M_bar = diag {fmt(np.diag(m).tolist())}{said}"
    eig = np.linalg.eigvalsh(0.5 * (m + m.T))
    return (f"M_bar: full {m.shape[0]}x{m.shape[1]} matrix{said}; eigenvalues "
            f"{fmt(eig.tolist())}, diagonal {fmt(np.diag(m).tolist())}")


def _nullspace(info: dict[str, Any]) -> str:
    ns = info.get("nullspace")
    if ns is None:
        return "null space: none (the task uses every joint)"
    if ns["source"].startswith("off"):
        return f"null space: {ns['source']}: the joints' motion the task leaves free is " \
               "uncontrolled"
    posture = ns["posture"] if ns["posture"] == "initial" else fmt(ns["posture"])
    return (f"null space ({ns['source']}): stiffness {fmt(ns['stiffness'])} N·m/rad, "
            f"damping {fmt(ns['damping'])} N·m·s/rad, posture {posture}")


def _q0(exp: Experiment) -> str:
    robot = exp.robot
    if robot.nq == robot.nv:
        return f"q0 = {fmt(exp.q0.tolist())} rad | m (joints {', '.join(robot.joint_names)})"
    angles = pin.difference(robot.model, pin.neutral(robot.model), exp.q0)
    return (f"q0 = {fmt(angles.tolist())} rad | m, one per joint ({', '.join(robot.joint_names)}"
            f"; Pinocchio's configuration {fmt(exp.q0.tolist())}, cos and sin per continuous "
            "joint)")


def _execution(exp: Experiment, name: str) -> str:
    """How the controller's closed loop runs, and what a fallback costs."""
    ctrl = exp.controllers[name]
    if fusable(exp.plant, ctrl):
        return "runs in the fused compiled loop"
    plant, law = exp.plant.backend, ctrl.backend
    why = []
    if plant.used != "compiled":
        why.append(f"the plant is python ({plant.reason})")
    if law.used != "compiled":
        why.append(f"the law is python ({law.reason})")
    chosen = plant.reason == "requested" or law.reason == "requested"
    if not why and isinstance(ctrl, SafeController):
        why.append("the safety layer checks every sample (safety.enabled: true)")
        chosen = True
    if not why:
        why.append(f"{type(ctrl).__name__} is not one of rtdic's fused laws")
    fallback = "" if chosen else "FALLBACK: "
    said = " ".join(why)
    cost = "" if "slower" in said else f", {PYTHON_LOOP_COST}"
    return f"{fallback}python loop per sample{cost}: {'; '.join(why)}"


def check_lines(exp: Experiment, tde: dict[str, Any]) -> list[str]:
    """The set-up as resolved, one line each (``rtdic check``, and before ``rtdic run``)."""
    settings = exp.plant.settings
    lines = [
        f"experiment {exp.name!r}: {exp.source}",
        f"  robot: {exp.robot!r}; plant: {exp.plant.robot!r}",
        f"  duration {exp.duration} s, plant dt {settings.dt} s ({settings.integrator}), "
        f"metrics from t = {exp.steady_from} s",
        f"  plant backend: {exp.plant.backend.used} ({exp.plant.backend.reason})",
        f"  plant {exp.plant.friction.describe()}",
        f"  {_q0(exp)}",
    ]
    for name, info in exp.controller_info.items():
        head = f"  controller {name} ({info['type']}): period {info['period']} s"
        if info["type"] == "impedance":
            lines.append(head)
        else:
            lines.append(
                f"{head}, delay {info['delay']:g} s ({info['delay_steps']} periods), "
                f"gamma1 {fmt(info['gamma1'])} 1/s, gamma2 {fmt(info['gamma2'])} 1/s² "
                f"({info['gains_source']})")
            lines.append(f"      {_m_bar(info)}")
            lines.append(f"      implied K_m = {fmt(info['implied_K_m'])}, "
                         f"D_m = {fmt(info['implied_D_m'])}; estimator {info['estimator']}")
            if info.get("sta"):
                sta = info["sta"]
                lines.append(
                    f"      super-twisting ({sta['discretization']}, gains {sta['source']}): "
                    f"gamma01 {sta['gamma01']:.4g}, gamma02 {sta['gamma02']:.4g}, "
                    f"gamma11 {sta['gamma11']:.4g}, gamma12 {sta['gamma12']:.4g}")
            if name in tde:
                lines.append(f"      {tde[name]['describe']}")
        lines.append(f"      {_nullspace(info)}")
        lines.append(f"      {_execution(exp, name)}")
        free = free_joints(exp.robot, exp.q0, exp.controllers[name].nullspace)
        if free:
            joints = ", ".join(f"{j} ({share:.0%} free)" for j, share in free)
            lines.append(f"      WARNING nothing controls joint motion the task leaves free at "
                         f"q0: {joints}; remove 'nullspace: false' or give these joints "
                         "null-space gains")
    if exp.uncertainty:
        lines.append("  uncertainty (drawn by rtdic montecarlo; a run uses the nominal values):")
        lines += [f"      {line}" for line in exp.uncertainty.describe()]
    lines += [f"  NOTE {note}" for note in exp.notes if not note.startswith("uncertainty (")]
    return lines


def result_lines(summary: dict[str, Any]) -> list[str]:
    """The run's results per controller, labelled, with units (after ``rtdic run``)."""
    axes, npos = summary["task_axes"], summary["n_position"]
    lines = [f"  metrics over t >= {summary['steady_from']} s, per task axis {axes}:"]
    for name, c in summary["controllers"].items():
        ctype = c.get("controller", {}).get("type", "")
        loop = c.get("loop", "")
        lines.append(f"  {name} ({ctype}): {c['t_end']:g} s simulated in {c['wall_time_s']:.2f} s "
                     f"wall time, {loop}"
                     + (f"  DIVERGED: {c['reason']}" if c["diverged"] else ""))
        force = f"      mean contact force F_e {fmt_units(c['mean_F_e'], npos, 'N', 'N·m')}"
        if "mean_F_e_predicted" in c:
            force += (f"; the target impedance predicts {fmt(c['mean_F_e_predicted'])} N "
                      "(the wall on the ideal response)")
        lines.append(force)
        lines.append("      tracking error e = x_d - x: rms "
                     f"{fmt_units(c['rms_e'], npos, 'm', 'rad')}, max |e| "
                     f"{fmt_units(c['max_abs_e'], npos, 'm', 'rad')}")
        lines.append("      deviation from the ideal impedance response: rms(x - x_ideal) "
                     f"{fmt_units(c['rms_x_minus_ideal'], npos, 'm', 'rad')}")
        lines.append("      impedance error eta (eq. 11): rms "
                     f"{fmt_units(c['rms_eta'], npos, 'm/s²', 'rad/s²')}")
    return lines
