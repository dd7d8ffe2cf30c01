"""How fast rtdic is, beside the floor that Pinocchio sets and beside MuJoCo.

    python benchmarks/run.py [--quick] [--out benchmarks/results.json]

Measures, in one run (so that every ratio compares numbers taken minutes apart on one machine):

* the proposed law's step on the two-link arm, UR5 (pose) and Panda (pose), replaying states of
  a closed-loop run of ``configs/paper_contact_tuned.yaml``, ``ur5_wall.yaml`` and
  ``panda_wall.yaml``; beside it the *floor*, the Pinocchio call the step needs
  (``computeFrameJacobian``) timed back to back on the same states;
* ``cartesian_model`` on the same states, beside its Pinocchio calls back to back and the
  python backend (``cartesian_model(..., backend="python")``: the same source, uncompiled);
* one plant step (RK4, ``dt`` = 0.5 ms, no contact) of rtdic's compiled ABA
  (``rtdic.sim.advance``: the closed loop's stages and integrator without the loop), of MuJoCo
  (``mj_step``, RK4, the same URDF, constraints off since rtdic's plant has none) and the
  Pinocchio floor (4 × ``computeFrameJacobian`` + ``aba`` from Python), for 2, 6, 7 and 12
  joints, with the controller step on the same robots;
* the closed loop as a real-time factor: the paper's study (``configs/paper_contact.yaml``
  with a 1 kHz control rate) and the Panda study, each controller and the whole study; and
  the python backend (plant and controllers ``backend="python"``) on a short run;
* run time and peak memory (``tracemalloc``) against simulated duration, and the memory the
  controller holds before and after 10⁵ steps;
* what ``Controller.step`` adds to the law for every controller of the two-link and Panda
  studies: its input checks (``step`` minus ``_advance``) and sample bookkeeping.

Every time is the median of repeated runs after a warm-up; step times are per call
(median and 99th percentile). The machine is shared: the load average is recorded.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import platform
import statistics
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from study_throughput import print_throughput, study_throughput  # noqa: E402

import rtdic  # noqa: E402
from rtdic.controllers import (  # noqa: E402
    Sampling,
    StaGains,
    TargetImpedance,
    TdeImpedanceController,
)
from rtdic.experiments.experiment import load_experiment  # noqa: E402
from rtdic.model.cartesian import cartesian_model  # noqa: E402
from rtdic.sim.environment import Disturbance, NoContact  # noqa: E402
from rtdic.sim.loop import advance, simulate  # noqa: E402
from rtdic.sim.mujoco_engine import mujoco_urdf  # noqa: E402 - the plant engine's own URDF
from rtdic.sim.plant import Plant, PlantSettings  # noqa: E402

CONFIGS = ROOT / "configs"
AT_1KHZ = ["controllers.*.period=0.001", "controllers.proposed.delay=0.001",
           "controllers.tdic.delay=0.001"]
STEP_ROBOTS = {  # name: (config, what the controller sees)
    "two_link": (CONFIGS / "paper_contact_tuned.yaml", "2 joints, task [x, y]"),
    "ur5": (CONFIGS / "ur5_wall.yaml", "6 joints, pose"),
    "panda": (CONFIGS / "panda_wall.yaml", "7 joints, pose"),
}
DT = 0.0005
TARGETS = {
    "step_two_link_us": 10.0, "step_panda_us": 25.0, "rtf_paper": 100.0, "rtf_panda": 40.0,
    "plant_over_mujoco": 3.0, "input_checks_us": 1.0,
    # issue 22: the whole studies with the model-based law fused, the MuJoCo engine compiled
    "rtf_paper_issue22": 150.0, "rtf_panda_issue22": 60.0, "rtf_mujoco": 20.0,
}


# --------------------------------------------------------------------------------- timing
def per_call_us(fn, args_list, repeats: int, warmup: int = 200) -> dict[str, float]:
    """Median and 99th percentile [µs] of ``fn(*args)`` over ``repeats`` passes of the list."""
    for args in args_list[:warmup]:
        fn(*args)
    clock = time.perf_counter_ns
    samples, medians = [], []
    for _ in range(repeats):
        run = []
        for args in args_list:
            t0 = clock()
            fn(*args)
            run.append(clock() - t0)
        samples.extend(run)
        medians.append(statistics.median(run))
    a = np.array(samples) / 1e3
    return {"median_us": float(np.median(a)), "p99_us": float(np.percentile(a, 99)),
            "run_medians_us": [m / 1e3 for m in medians], "calls": len(samples)}


def median_of(fn, repeats: int) -> float:
    """Median wall time [s] of ``fn()`` over ``repeats`` runs (after one warm-up run)."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


# ----------------------------------------------------------------------- controller steps
def replay_inputs(exp, name: str, duration: float) -> list[tuple]:
    """Inputs ``(t, q, v, F_e, ref)`` a controller saw in a closed-loop run (as copies)."""
    log = simulate(exp.plant, exp.controllers[name], exp.trajectory, exp.impedance, duration,
                   exp.q0, exp.v0)
    a = log.arrays
    t = a["t"]
    x, xd, xdd = exp.trajectory.sample_many(t)
    rot = exp.trajectory.rotation
    return [(float(t[k]), a["q"][k].copy(), a["v"][k].copy(), a["F_e_measured"][k].copy(),
             rtdic.Reference(x[k].copy(), xd[k].copy(), xdd[k].copy(), rot))
            for k in range(len(t))]


def controller_steps(repeats: int, duration: float) -> dict:
    """Step, floor and Cartesian-model times on replayed states of each robot's study."""
    out = {}
    for robot_name, (config, what) in STEP_ROBOTS.items():
        exp = load_experiment(config)
        ctrl = exp.controllers["proposed"]
        inputs = replay_inputs(exp, "proposed", duration)
        robot = ctrl.robot

        def step(t, q, v, f, ref, ctrl=ctrl):
            ctrl.step(t, q, v, f, ref)

        def run_steps(ctrl=ctrl, inputs=inputs):
            ctrl.reset(inputs[0][1], inputs[0][2])
            return [(t - inputs[0][0], q, v, f, ref) for t, q, v, f, ref in inputs]

        per_call_us(step, run_steps(), 1, warmup=0)  # a warm-up pass (loads the kernels)
        samples = []
        for _ in range(repeats):
            args = run_steps()
            samples.append(per_call_us(step, args, 1, warmup=0))
        step_times = _merge(samples)
        model, data, fid = robot.model, robot.data, robot.frame_id
        qs = [(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED) for _, q, _, _, _ in inputs]
        floor = per_call_us(pin.computeFrameJacobian, qs, repeats)
        qv = [(robot, q, v) for _, q, v, _, _ in inputs]
        cm = per_call_us(cartesian_model, qv, repeats)
        # "before (NumPy)": the same law function run uncompiled (backend="python")
        qv_py = [(robot, q, v, "python") for _, q, v, _, _ in inputs[:300]]
        cm_ref = per_call_us(cartesian_model, qv_py, 1)
        cm_floor = per_call_us(_cartesian_pinocchio_calls, qv, repeats)
        out[robot_name] = {
            "robot": what, "config": config.name, "states": len(inputs),
            "step": step_times, "step_floor": floor,
            "step_over_floor": step_times["median_us"] / floor["median_us"],
            "cartesian_model": cm, "cartesian_floor": cm_floor,
            "cartesian_reference_numpy": cm_ref,
            "cartesian_over_floor": cm["median_us"] / cm_floor["median_us"],
        }
    return out


def input_boundary(repeats: int, duration: float) -> dict:
    """What :meth:`Controller.step` adds to the law: its input checks, then sample bookkeeping.

    Per controller of the two-link and Panda studies, on replayed valid states, the best of
    ``3 × repeats`` passes [µs per call] of: ``step`` (checks, then ``_advance``); ``_advance``
    (the law via ``_compute``, the status check, the sample count); ``_compute`` (the Pinocchio
    call and the law). ``checks_us = step − _advance`` is the validation cost.
    """
    out = {}
    for robot_name in ("two_link", "panda"):
        exp = load_experiment(STEP_ROBOTS[robot_name][0])
        for name, ctrl in exp.controllers.items():
            inputs = replay_inputs(exp, name, duration)
            rotation = exp.trajectory.rotation
            R_d = np.eye(3) if rotation is None else rotation
            nv, t0 = ctrl.robot.nv, inputs[0][0]

            def steps(ctrl=ctrl, inputs=inputs, t0=t0):
                ctrl.reset(inputs[0][1], inputs[0][2])
                step = ctrl.step
                start = time.perf_counter()
                for t, q, v, f, ref in inputs:
                    step(t - t0, q, v, f, ref)
                return (time.perf_counter() - start) / len(inputs) * 1e6

            def advances(ctrl=ctrl, inputs=inputs, t0=t0):
                ctrl.reset(inputs[0][1], inputs[0][2])
                advance_ = ctrl._advance
                start = time.perf_counter()
                for t, q, v, f, ref in inputs:
                    advance_(t - t0, q, v, f, ref.x, ref.xdot, ref.xddot, ref.rotation)
                return (time.perf_counter() - start) / len(inputs) * 1e6

            def computes(ctrl=ctrl, inputs=inputs, R_d=R_d, nv=nv):
                ctrl.reset(inputs[0][1], inputs[0][2])
                compute = ctrl._compute
                start = time.perf_counter()
                for _, q, v, f, ref in inputs:
                    compute(q, v, f, ref.x, ref.xdot, ref.xddot, R_d, np.empty(nv))
                return (time.perf_counter() - start) / len(inputs) * 1e6

            steps(), advances(), computes()  # warm-up (loads the kernels)
            s, a, c = (min(fn() for _ in range(3 * repeats)) for fn in (steps, advances, computes))
            out[f"{robot_name}/{name}"] = {"step_us": s, "advance_us": a, "compute_us": c,
                                           "checks_us": s - a, "bookkeeping_us": a - c}
    return out


def _merge(results: list[dict]) -> dict:
    """Pool per-call samples of several passes (medians of the pooled calls)."""
    meds = [r["median_us"] for r in results]
    return {"median_us": statistics.median(meds),
            "p99_us": statistics.median(r["p99_us"] for r in results),
            "run_medians_us": meds, "calls": sum(r["calls"] for r in results)}


def _cartesian_pinocchio_calls(robot, q, v) -> None:
    """The Pinocchio calls of :func:`rtdic.cartesian_model`, back to back."""
    model, data, fid = robot.model, robot.data, robot.frame_id
    pin.crba(model, data, q)
    pin.computeJointJacobiansTimeVariation(model, data, q, v)
    pin.updateFramePlacement(model, data, fid)
    pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
    pin.computeCoriolisMatrix(model, data, q, v)
    pin.computeGeneralizedGravity(model, data, q)
    pin.computeMinverse(model, data, q)


# ----------------------------------------------------------------------- plant vs MuJoCo
def chain_urdf(n: int) -> str:
    """A planar chain of ``n`` revolute-z joints (links 0.1 m, 0.2 kg rods) with a tip frame."""
    parts = ['<?xml version="1.0"?>', f'<robot name="chain{n}">', '<link name="base"/>']
    parent = "base"
    for i in range(1, n + 1):
        origin = "0 0 0" if i == 1 else "0.1 0 0"
        parts += [
            f'<joint name="j{i}" type="revolute"><parent link="{parent}"/>'
            f'<child link="l{i}"/><origin xyz="{origin}" rpy="0 0 0"/><axis xyz="0 0 1"/>'
            '<limit lower="-6.28" upper="6.28" effort="100" velocity="50"/></joint>',
            f'<link name="l{i}"><inertial><origin xyz="0.05 0 0" rpy="0 0 0"/>'
            '<mass value="0.2"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1.7e-4" iyz="0" '
            'izz="1.7e-4"/></inertial></link>',
        ]
        parent = f"l{i}"
    parts += [f'<joint name="tip_joint" type="fixed"><parent link="{parent}"/>'
              '<child link="tip"/><origin xyz="0.1 0 0" rpy="0 0 0"/></joint>',
              '<link name="tip"/>', "</robot>"]
    return "\n".join(parts)


def load_mujoco(robot: rtdic.Robot):
    """MuJoCo model of ``robot`` from its URDF, RK4 at ``DT``, gravity as Pinocchio's."""
    import mujoco

    xml, notes = mujoco_urdf(robot)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{robot.name}.urdf"
        path.write_text(xml)
        m = mujoco.MjModel.from_xml_path(str(path))
    m.opt.timestep = DT
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    m.opt.gravity[:] = robot.model.gravity.linear
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    m.dof_damping[:] = 0.0  # compared with rtdic's plant under joint_friction: none
    m.dof_frictionloss[:] = 0.0
    m.dof_armature[:] = robot.model.armature
    names = [m.joint(i).name for i in range(m.njnt)]
    if names != list(robot.model.names)[1:]:
        raise RuntimeError(f"joint order differs: MuJoCo {names}, Pinocchio "
                           f"{list(robot.model.names)[1:]}")
    notes.append("constraints off (rtdic's plant has none), joint damping/friction zeroed")
    return m, notes


def plant_vs_mujoco(robot: rtdic.Robot, repeats: int, steps: int) -> dict:
    """One RK4 plant step of rtdic, of MuJoCo and of the Pinocchio floor [µs]."""
    import mujoco

    rng = np.random.default_rng(0)
    q0 = robot.q_neutral + rng.uniform(-0.1, 0.1, robot.nv)
    v0 = rng.uniform(-0.2, 0.2, robot.nv)
    tau = pin.computeGeneralizedGravity(robot.model, robot.data, q0)
    # the plant alone: the closed loop's stages and integrator, compiled (rtdic.sim.advance)
    task = robot.task
    plant = Plant(robot, PlantSettings(dt=DT, integrator="rk4", backend="compiled",
                                       joint_friction="none"),  # as MuJoCo's, zeroed below
                  NoContact(task.dim), Disturbance("none", task.dim))
    advance(plant, q0, v0, tau, 10)  # compile or load the kernel

    def rtdic_steps():
        advance(plant, q0, v0, tau, steps)

    rt = median_of(rtdic_steps, repeats) / steps * 1e6
    mj, notes = load_mujoco(robot)
    dd = mujoco.MjData(mj)

    def mujoco_steps():
        dd.qpos[:], dd.qvel[:], dd.qfrc_applied[:] = q0, v0, tau
        mujoco.mj_step(mj, dd, nstep=steps)

    mu = median_of(mujoco_steps, repeats) / steps * 1e6
    # the same robot: MuJoCo's and Pinocchio's forward dynamics at a random state
    dd.qpos[:], dd.qvel[:], dd.qfrc_applied[:] = q0, v0, tau + 1.0
    mujoco.mj_forward(mj, dd)
    qdd = pin.aba(robot.model, robot.data, q0, v0, tau + 1.0)
    qdd_diff = float(np.abs(dd.qacc - qdd).max() / max(1.0, np.abs(qdd).max()))
    model, data, fid = robot.model, robot.data, robot.frame_id

    def pinocchio_step():
        for _ in range(4):
            pin.computeFrameJacobian(model, data, q0, fid, pin.LOCAL_WORLD_ALIGNED)
            pin.aba(model, data, q0, v0, tau)

    n_floor = max(200, steps // 20)
    floor = median_of(lambda: [pinocchio_step() for _ in range(n_floor)], repeats) / n_floor * 1e6
    return {"joints": robot.nv, "rtdic_us": rt, "mujoco_us": mu, "pinocchio_floor_us": floor,
            "rtdic_over_mujoco": rt / mu, "qdd_rel_diff": qdd_diff, "mujoco_notes": notes}


def joint_scaling(repeats: int, steps: int, n_states: int) -> list[dict]:
    """Controller step and plant step against the number of joints (2, 6, 7, 12)."""
    with tempfile.TemporaryDirectory() as tmp:
        chain = Path(tmp) / "chain12.urdf"
        chain.write_text(chain_urdf(12))
        robots = [
            ("two_link", rtdic.Robot.from_urdf(ROOT / "robots/two_link/two_link.urdf", "tip",
                                               ["x", "y"], gravity=[0, -9.8, 0])),
            ("ur5", rtdic.Robot.from_example("ur5", task="pose")),
            ("panda", rtdic.Robot.from_example("panda", task="pose")),
            ("chain12", rtdic.Robot.from_urdf(chain, "tip", ["x", "y"], gravity=[0, -9.8, 0])),
        ]
        rows = []
        for name, robot in robots:
            row = {"robot": name, "task": list(robot.task.names)}
            row.update(plant_vs_mujoco(robot, repeats, steps))
            row["controller_step"] = synthetic_step(robot, repeats, n_states)
            rows.append(row)
    return rows


def synthetic_step(robot: rtdic.Robot, repeats: int, n_states: int) -> dict:
    """The proposed law's step on random states near the reference posture (same for all)."""
    m = robot.task.dim
    ctrl = TdeImpedanceController(robot, TargetImpedance.create(1.0, 35.0, 60.0, m),
                                  Sampling.create(1e-3), m_bar=0.1,
                                  sta=StaGains(15.0, 0.1, 0.03, 0.03))
    rng = np.random.default_rng(1)
    q0 = robot.q_neutral
    placement = robot.placement(q0)
    x = placement.translation[list(robot.task.axes)]
    if robot.task.orientation:
        x = np.concatenate([x, pin.log3(placement.rotation)])
    ref = rtdic.Reference(x, np.zeros(m), np.zeros(m),
                          placement.rotation.copy() if robot.task.orientation else None)
    states = [(q0 + rng.uniform(-0.05, 0.05, robot.nv), rng.uniform(-0.2, 0.2, robot.nv))
              for _ in range(n_states)]
    samples = []
    for _ in range(repeats + 1):  # the first pass is the warm-up
        ctrl.reset(q0, np.zeros(robot.nv))
        args = [(k * 1e-3, q, v, np.zeros(m), ref) for k, (q, v) in enumerate(states)]
        samples.append(per_call_us(ctrl.step, args, 1, warmup=0))
    return _merge(samples[1:])


# ------------------------------------------------------------------------- closed loop
def closed_loop(config: Path, overrides: list[str], repeats: int,
                duration: float | None = None) -> dict:
    """Wall time and real-time factor of each controller and of the whole study."""
    exp = load_experiment(config, overrides)
    T = exp.duration if duration is None else duration
    out = {"config": config.name, "overrides": overrides, "duration_s": T, "controllers": {}}
    total = 0.0
    for name, ctrl in exp.controllers.items():
        def run(ctrl=ctrl):
            log = simulate(exp.plant, ctrl, exp.trajectory, exp.impedance, T, exp.q0, exp.v0)
            run.log = log

        simulate(exp.plant, ctrl, exp.trajectory, exp.impedance, 0.05, exp.q0, exp.v0)
        wall = median_of(run, repeats)
        total += wall
        samples = len(run.log.arrays["t"])
        out["controllers"][name] = {"wall_s": wall, "rtf": T / wall,
                                    "us_per_sample": wall / samples * 1e6,
                                    "diverged": run.log.diverged,
                                    "loop": run.log.info.get("loop", "")}
    out["study_wall_s"] = total
    out["study_rtf"] = len(exp.controllers) * T / total
    return out


def engine_loops(repeats: int, duration: float) -> dict:
    """The closed loop on each plant engine, compiled (issue 22), and the python loop for scale.

    ``pinocchio``: the chain ABA; ``mujoco``: MuJoCo's passes called from the compiled loop,
    with rtdic's RK4 (every stage here) or MuJoCo's own integrators (one forward pass per plant
    step, MuJoCo integrates). The table study has MuJoCo's geometric contact (friction 0.5),
    which the Pinocchio engine cannot simulate.
    """
    short = [f"duration={duration}", f"metrics.steady_from={duration / 2}"]
    out: dict = {}
    for key, config, extra in (("paper_1khz", "paper_contact.yaml", AT_1KHZ),
                               ("panda_wall", "panda_wall.yaml", [])):
        out[key] = {
            "pinocchio": closed_loop(CONFIGS / config, [*extra, *short], repeats),
            "mujoco": closed_loop(CONFIGS / config, [*extra, *short, "plant.engine=mujoco"],
                                  repeats),
            "mujoco_implicitfast": closed_loop(CONFIGS / config, [
                *extra, *short, "plant.engine=mujoco", "plant.integrator=mujoco_implicitfast"],
                repeats),
            "mujoco, python loop": closed_loop(CONFIGS / config, [
                *extra, *short, "plant.engine=mujoco", "plant.backend=python"], 1),
        }
    table = CONFIGS / "panda_table.yaml"
    out["panda_table"] = {
        "mujoco": closed_loop(table, short, repeats),
        **{f"mujoco_{i}": closed_loop(table, [*short, f"plant.integrator=mujoco_{i}"], repeats)
           for i in ("rk4", "implicitfast", "euler")},
        "mujoco, python loop": closed_loop(table, [*short, "plant.backend=python"], 1),
    }
    return out


def print_engine_loops(loops: dict) -> None:
    """The table of :func:`engine_loops`."""
    print("\n| closed loop | plant | proposed | tdic | impedance | whole study |")
    print("|---|---|---|---|---|---|")
    for key, engines in loops.items():
        for engine, loop in engines.items():
            c = loop["controllers"]
            print(f"| {key} ({loop['duration_s']:g} s) | {engine} | "
                  + " | ".join(f"{c[n]['rtf']:.1f}×" for n in ("proposed", "tdic", "impedance"))
                  + f" | **{loop['study_rtf']:.1f}×** |")


def reference_path(config: Path, overrides: list[str], duration: float) -> dict:
    """The python backend (NumPy steps, Python plant on Pinocchio), a short run, for context."""
    exp = load_experiment(config, [*overrides, "plant.backend=python",
                                   "controllers.*.backend=python"])
    plant = exp.plant
    assert plant.backend.used == "python", plant.backend
    out = {}
    for name, ctrl in exp.controllers.items():
        assert ctrl.backend.used == "python", (name, ctrl.backend)
        log = simulate(plant, ctrl, exp.trajectory, exp.impedance, duration, exp.q0, exp.v0)
        out[name] = {"wall_s": log.wall_time, "rtf": duration / log.wall_time}
    return out


def duration_scaling(durations: list[float], steps_growth: int) -> dict:
    """Run time and peak memory against simulated duration; the controller's memory."""
    exp = load_experiment(CONFIGS / "paper_contact.yaml", AT_1KHZ)
    ctrl = exp.controllers["proposed"]
    rows = []
    for T in durations:
        log = simulate(exp.plant, ctrl, exp.trajectory, exp.impedance, T, exp.q0, exp.v0)
        wall = log.wall_time
        log_bytes = sum(a.nbytes for a in log.arrays.values())
        del log
        tracemalloc.start()
        simulate(exp.plant, ctrl, exp.trajectory, exp.impedance, T, exp.q0, exp.v0)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        samples = int(round(T / ctrl.period)) + 1
        rows.append({"duration_s": T, "wall_s": wall, "rtf": T / wall, "peak_mb": peak / 1e6,
                     "log_mb": log_bytes / 1e6, "peak_bytes_per_sample": peak / samples})
    # memory held by the controller: no history grows with the number of steps
    inputs = replay_inputs(exp, "proposed", 1.0)
    ctrl.reset(inputs[0][1], inputs[0][2])
    tracemalloc.start()
    k = 0
    before = None
    for n in (1000, steps_growth):
        while k < n:
            _, q, v, f, ref = inputs[k % len(inputs)]
            ctrl.step(k * ctrl.period, q, v, f, ref)
            k += 1
        current, _ = tracemalloc.get_traced_memory()
        before = current if before is None else before
        after = current
    tracemalloc.stop()
    # linear in run length: the memory added by the longest run over the next one is the log
    a, b = rows[-2], rows[-1]
    samples = [int(round(r["duration_s"] / ctrl.period)) + 1 for r in (a, b)]
    marginal = (b["peak_mb"] - a["peak_mb"]) * 1e6 / (samples[1] - samples[0])
    log_per_sample = b["log_mb"] * 1e6 / samples[1]
    return {"runs": rows, "controller_bytes_growth": after - before,
            "controller_steps": [1000, steps_growth], "marginal_bytes_per_sample": marginal,
            "log_bytes_per_sample": log_per_sample, "marginal_over_log": marginal / log_per_sample}


# ------------------------------------------------------------------------------ report
def machine() -> dict:
    """What the numbers were measured on."""
    cpu = ""
    with contextlib.suppress(OSError):
        cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").open()
                    if line.startswith("model name")), "")
    import numba

    versions = {"python": platform.python_version(), "numpy": np.__version__,
                "numba": numba.__version__, "pinocchio": pin.__version__}
    with contextlib.suppress(ImportError):
        import mujoco

        versions["mujoco"] = mujoco.__version__
    return {"cpu": cpu, "cores": os.cpu_count(), "load_average": list(os.getloadavg()),
            "platform": platform.platform(), "versions": versions}


def targets(res: dict) -> list[dict]:
    """The issue's targets against what was measured."""
    step, loops = res["controller_step"], res["closed_loop"]
    rows = [
        ("controller step median, two-link [µs]", step["two_link"]["step"]["median_us"],
         "<=", TARGETS["step_two_link_us"]),
        ("controller step median, Panda [µs]", step["panda"]["step"]["median_us"], "<=",
         TARGETS["step_panda_us"]),
        ("real-time factor, paper study at 1 kHz", loops["paper_1khz"]["study_rtf"], ">=",
         TARGETS["rtf_paper"]),
        ("real-time factor, Panda study", loops["panda"]["study_rtf"], ">=",
         TARGETS["rtf_panda"]),
    ]
    rows += [
        ("real-time factor, paper study at 1 kHz (issue 22)", loops["paper_1khz"]["study_rtf"],
         ">=", TARGETS["rtf_paper_issue22"]),
        ("real-time factor, Panda study (issue 22)", loops["panda"]["study_rtf"], ">=",
         TARGETS["rtf_panda_issue22"]),
    ]
    for key, plant in (("paper_1khz", "mujoco"), ("paper_1khz", "mujoco_implicitfast"),
                       ("panda_table", "mujoco"), ("panda_table", "mujoco_implicitfast")):
        if res.get("engine_loops"):
            rows.append((f"real-time factor, {key} on {plant}",
                         res["engine_loops"][key][plant]["study_rtf"], ">=", TARGETS["rtf_mujoco"]))
    for row in res["joint_scaling"]:
        rows.append((f"plant step / MuJoCo step, {row['robot']}",
                     row["rtdic_over_mujoco"],
                     "<=", TARGETS["plant_over_mujoco"]))
    for key, row in res["input_boundary"].items():
        rows.append((f"step input checks, {key} [µs]", row["checks_us"], "<=",
                     TARGETS["input_checks_us"]))
    rows.append(("marginal peak memory per sample / log bytes per sample (longest two runs)",
                 res["duration_scaling"]["marginal_over_log"], "<=", 1.05))
    for key in ("local_pool", "dask_local_cluster"):
        if res.get("study_throughput"):
            rows.append((f"study overhead per point / its run time, {key}",
                         res["study_throughput"][key]["overhead_fraction"], "<=", 0.10))
    rows.append(("controller memory growth over the steps [bytes]",
                 res["duration_scaling"]["controller_bytes_growth"], "<=", 0))
    out = []
    for name, value, op, limit in rows:
        met = value <= limit if op == "<=" else value >= limit
        out.append({"target": name, "measured": value, "limit": f"{op} {limit}", "met": met})
    return out


def print_tables(res: dict) -> None:
    """The results as Markdown tables."""
    mach = res["machine"]
    print(f"\nmachine: {mach['cpu']} ({mach['cores']} cores), load average at start "
          f"{mach['load_average']}, at end {res['load_average_end']}; "
          f"{'--quick' if res['quick'] else 'full'} run\n")
    print("| robot | proposed step median / p99 [µs] | Pinocchio floor [µs] | step/floor "
          "| cartesian_model median / p99 [µs] | its Pinocchio calls [µs] | python backend [µs] |")
    print("|---|---|---|---|---|---|---|")
    for name, r in res["controller_step"].items():
        print(f"| {name} ({r['robot']}) | {r['step']['median_us']:.1f} / {r['step']['p99_us']:.1f}"
              f" | {r['step_floor']['median_us']:.1f} | {r['step_over_floor']:.1f}"
              f" | {r['cartesian_model']['median_us']:.1f} / {r['cartesian_model']['p99_us']:.1f}"
              f" | {r['cartesian_floor']['median_us']:.1f}"
              f" | {r['cartesian_reference_numpy']['median_us']:.0f} |")
    print("\n| study/controller | step [µs] | input checks [µs] | bookkeeping [µs] "
          "| law and Pinocchio (`_compute`) [µs] |")
    print("|---|---|---|---|---|")
    for key, r in res["input_boundary"].items():
        print(f"| {key} | {r['step_us']:.2f} | {r['checks_us']:.2f} | {r['bookkeeping_us']:.2f}"
              f" | {r['compute_us']:.2f} |")
    print("\n| robot | joints | plant RK4 step, rtdic [µs] "
          "| MuJoCo mj_step RK4 [µs] | rtdic/MuJoCo "
          "| Pinocchio floor, 4×(J + aba) [µs] | proposed step median [µs] | q̈ rtdic vs MuJoCo |")
    print("|---|---|---|---|---|---|---|---|")
    for r in res["joint_scaling"]:
        print(f"| {r['robot']} | {r['joints']} | {r['rtdic_us']:.2f} | {r['mujoco_us']:.2f} | "
              f"{r['rtdic_over_mujoco']:.2f} | {r['pinocchio_floor_us']:.1f} | "
              f"{r['controller_step']['median_us']:.1f} | {r['qdd_rel_diff']:.0e} |")
    print("\n| closed loop | controller | wall [s] | real-time factor | µs per sample |")
    print("|---|---|---|---|---|")
    for key, loop in res["closed_loop"].items():
        for name, c in loop["controllers"].items():
            print(f"| {key} ({loop['duration_s']:g} s) | {name} | {c['wall_s']:.3f} | "
                  f"{c['rtf']:.0f}× | {c['us_per_sample']:.1f} |")
        print(f"| {key} | **whole study** | {loop['study_wall_s']:.3f} | "
              f"**{loop['study_rtf']:.0f}×** | |")
    if res.get("reference_path"):
        ref = res["reference_path"]
        print("\npython backend (plant and controllers backend=\"python\"), paper study at "
              f"1 kHz, short run of {ref['duration_s']:g} s (not the full 10 s study): "
              + ", ".join(
                  f"{n} {c['rtf']:.1f}×" for n, c in ref["controllers"].items()))
    print("\n| simulated duration [s] | wall [s] | real-time factor | peak memory [MB] "
          "| log [MB] | peak bytes per sample |")
    print("|---|---|---|---|---|---|")
    for r in res["duration_scaling"]["runs"]:
        print(f"| {r['duration_s']:g} | {r['wall_s']:.2f} | {r['rtf']:.0f}× | {r['peak_mb']:.1f}"
              f" | {r['log_mb']:.1f} | {r['peak_bytes_per_sample']:.0f} |")
    growth = res["duration_scaling"]
    print(f"\nmemory added per sample between the two longest runs: "
          f"{growth['marginal_bytes_per_sample']:.0f} bytes (the log: "
          f"{growth['log_bytes_per_sample']:.0f} bytes per sample); controller memory growth "
          f"from step {growth['controller_steps'][0]} to {growth['controller_steps'][1]}: "
          f"{growth['controller_bytes_growth']} bytes")
    if res.get("engine_loops"):
        print_engine_loops(res["engine_loops"])
    if res.get("study_throughput"):
        print_throughput(res["study_throughput"])
    print("\n| target | measured | limit | met |")
    print("|---|---|---|---|")
    for t in res["targets"]:
        print(f"| {t['target']} | {t['measured']:.3g} | {t['limit']} | "
              f"{'yes' if t['met'] else '**no**'} |")


def main(argv: list[str] | None = None) -> int:
    """Run every benchmark, print the tables and write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="fewer repeats; durations 2/6/60 s instead of 10/60/600 s")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results.json"))
    args = parser.parse_args(argv)
    quick = args.quick
    repeats = 3 if quick else 7
    res: dict = {"quick": quick, "machine": machine()}
    started = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):  # example-robot-data prints on loading
        rtdic.Robot.from_example("panda")
    print("controller steps ...", flush=True)
    res["controller_step"] = controller_steps(repeats, 1.0 if quick else 2.0)
    print("input boundary ...", flush=True)
    res["input_boundary"] = input_boundary(repeats, 1.0 if quick else 2.0)
    print("plant steps vs MuJoCo, joint scaling ...", flush=True)
    res["joint_scaling"] = joint_scaling(repeats, 2000 if quick else 20000,
                                         500 if quick else 2000)
    print("closed loop ...", flush=True)
    res["closed_loop"] = {
        "paper_1khz": closed_loop(CONFIGS / "paper_contact.yaml", AT_1KHZ, repeats),
        "panda": closed_loop(CONFIGS / "panda_wall.yaml", [], repeats),
    }
    print("closed loop on the MuJoCo engine ...", flush=True)
    res["engine_loops"] = engine_loops(1 if quick else 3, 1.0 if quick else 2.0)
    ref_T = 0.5 if quick else 1.0
    res["reference_path"] = {"duration_s": ref_T, "controllers": reference_path(
        CONFIGS / "paper_contact.yaml", AT_1KHZ, ref_T)}
    print("duration scaling ...", flush=True)
    durations = [2.0, 6.0, 60.0] if quick else [10.0, 60.0, 600.0]
    res["duration_scaling"] = duration_scaling(durations, 20000 if quick else 100000)
    print("study throughput (12-point grid, pool vs dask) ...", flush=True)
    res["study_throughput"] = study_throughput(quick)
    res["load_average_end"] = list(os.getloadavg())
    res["benchmark_wall_s"] = time.perf_counter() - started
    res["targets"] = targets(res)
    print_tables(res)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1, default=float))
    print(f"\nwrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
