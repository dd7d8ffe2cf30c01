"""Fuzzing every public function's arguments with the wrong kinds of value (issue 20).

For each public function or method that takes an array, each array argument in turn is
replaced by ``None``, strings and arbitrary objects (and ragged or non-numeric lists); each
scale (a factor, a stiffness, a gain, a mass) by 1e300. Every call must end in a typed
:class:`~rtdic.errors.RtdicError` with a message under 2000 characters, or in a finite result:
never a NumPy, Pinocchio, Boost or numba exception. The cases extend the seeded ones of the
other modules of this package (configs, URDFs, controller calls, run folders).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import rtdic
from rtdic.controllers import (
    GfteGains,
    ModelBasedImpedanceController,
    NullSpaceGains,
    Sampling,
    TargetImpedance,
    TdeImpedanceController,
)
from rtdic.errors import RtdicError, shown
from rtdic.model.ik import solve_ik, task_velocity_to_joint
from rtdic.model.urdf_edit import perturb_urdf
from rtdic.sim.environment import Disturbance, NoContact, PlaneWall, SpringWall
from rtdic.sim.trajectory import Constant, Cosine, TaskTrajectory
from rtdic.validation import as_real_array, as_spd_matrix, as_vector
from tests.fuzz.cases import MAX_MESSAGE
from tests.helpers import CONFIGS, TWO_LINK_URDF

NOT_ARRAYS = [None, "0", "abc", "", object(), {"a": 1}, [None, None], ["1", "2"], [[1.0], 2.0],
              b"\x00", 1 + 2j, [1 + 2j, 0], np.array(["a", "b"]), np.array([None, None])]
"""What an array argument must refuse (none of these is an array of real numbers)."""

HUGE = 1e300
"""A scale no physical quantity has: a typed error or a finite result, never inf or NaN."""


def outcome(call: Callable[[], Any], case: str) -> Any:
    """What ``call()`` returned (checked finite where numeric), or None after an RtdicError."""
    try:
        value = call()
    except RtdicError as e:
        assert len(str(e)) < MAX_MESSAGE, f"{case}: message of {len(str(e))} characters"
        return None
    except Exception as e:
        raise AssertionError(f"{case}: raw {type(e).__module__}.{type(e).__name__}: "
                             f"{shown(str(e))}") from e
    for name in ("x", "xdot", "xddot", "J", "M_x", "tau"):
        a = getattr(value, name, None)
        if isinstance(a, np.ndarray):
            assert np.all(np.isfinite(a)), f"{case}: {name} not finite"
    if isinstance(value, np.ndarray) and value.dtype.kind == "f":
        assert np.all(np.isfinite(value)), f"{case}: result not finite"
    return value


@pytest.fixture(scope="module")
def world():
    """A two-link robot, a Panda, their references, a plant-free set of objects to call."""
    two = rtdic.Robot.from_urdf(TWO_LINK_URDF, "tip", ["x", "y"], gravity=[0, -9.8, 0])
    panda = rtdic.Robot.from_example("panda", task="pose")
    exp = rtdic.load_experiment(CONFIGS / "paper_contact.yaml",
                                ["duration=0.02", "metrics.steady_from=0"])
    return {"two": two, "panda": panda, "exp": exp}


def _calls(w: dict[str, Any]) -> dict[str, tuple[Callable[..., Any], dict[str, Any], tuple]]:
    """Each call by name: (function, valid keyword arguments, the array arguments)."""
    two, panda, exp = w["two"], w["panda"], w["exp"]
    q, v = np.array([0.3, 1.2]), np.array([0.1, -0.2])
    qp = panda.q_neutral.copy()
    ref2 = exp.trajectory.sample(0.0)
    imp = TargetImpedance.create(1.0, 35.0, 60.0, 2)
    wall = SpringWall(np.array([50.0, 50.0]), Constant(np.array([0.05, 0.3])))
    ctrl = exp.controllers["proposed"]
    return {
        "Robot.check_state": (two.check_state, {"q": q, "v": v}, ("q", "v")),
        "Robot.placement": (two.placement, {"q": q}, ("q",)),
        "Robot.kinematics": (two.kinematics, {"q": q, "v": v}, ("q", "v")),
        "Robot.cartesian_model": (two.cartesian_model, {"q": q, "v": v}, ("q", "v")),
        "cartesian_model": (lambda q, v: rtdic.cartesian_model(panda, q, v),
                            {"q": qp, "v": np.zeros(7)}, ("q", "v")),
        "Robot.from_urdf": (lambda gravity: rtdic.Robot.from_urdf(
            TWO_LINK_URDF, "tip", ["x", "y"], gravity=gravity), {"gravity": [0, -9.8, 0]},
            ("gravity",)),
        "solve_ik": (lambda q_start: solve_ik(two, ref2, q_start), {"q_start": q},
                     ("q_start",)),
        "task_velocity_to_joint": (lambda q, xdot: task_velocity_to_joint(two, q, xdot),
                                   {"q": q, "xdot": np.zeros(2)}, ("q", "xdot")),
        "TaskTrajectory.sample_many": (exp.trajectory.sample_many, {"ts": np.zeros(3)},
                                       ("ts",)),
        "TaskTrajectory": (lambda rotation: TaskTrajectory(panda.task, Constant(
            np.zeros(3)), rotation), {"rotation": np.eye(3)}, ("rotation",)),
        "Cosine.create": (lambda offset, amplitude, omega, phase: Cosine.create(
            offset, amplitude, omega, 2, phase),
            {"offset": [0.1, 0.3], "amplitude": 0.1, "omega": 2.0, "phase": 0.0},
            ("offset", "amplitude", "omega", "phase")),
        "SpringWall": (lambda stiffness, damping, direction: SpringWall(
            stiffness, Constant(np.zeros(2)), damping, True, direction),
            {"stiffness": np.array([50.0, 50.0]), "damping": np.zeros(2),
             "direction": np.ones(2)}, ("stiffness", "damping", "direction")),
        "PlaneWall": (lambda normal: PlaneWall(normal, Constant(np.zeros(3)), 50.0),
                      {"normal": [0, 0, 1.0]}, ("normal",)),
        "SpringWall.force": (wall.force, {"t": 0.0, "x": np.zeros(2), "xdot": np.zeros(2)},
                             ("x", "xdot")),
        "SpringWall.force_from": (wall.force_from, {"x": np.zeros(2), "xdot": np.zeros(2),
                                  "xe": np.zeros(2), "xe_dot": np.zeros(2)},
                                  ("x", "xdot", "xe", "xe_dot")),
        "NoContact.force": (NoContact(2).force, {"t": 0.0, "x": np.zeros(2),
                            "xdot": np.zeros(2)}, ("x", "xdot")),
        "Disturbance": (lambda amplitude, omega, phase: Disturbance(
            "sine", 2, amplitude, omega, phase), {"amplitude": 0.5, "omega": 1.0,
            "phase": 0.0}, ("amplitude", "omega", "phase")),
        "Disturbance.many": (exp.plant.disturbance.many, {"ts": np.zeros(3)}, ("ts",)),
        "TargetImpedance.create": (lambda M_m, D_m, K_m: TargetImpedance.create(
            M_m, D_m, K_m, 2), {"M_m": 1.0, "D_m": 35.0, "K_m": 60.0}, ("M_m", "D_m", "K_m")),
        "GfteGains.create": (lambda gamma1, gamma2: GfteGains.create(gamma1, gamma2, 2),
                             {"gamma1": 10.0, "gamma2": 10.0}, ("gamma1", "gamma2")),
        "NullSpaceGains.create": (lambda stiffness, damping, posture: NullSpaceGains.create(
            panda, stiffness, damping, posture), {"stiffness": 10.0, "damping": 2.0,
            "posture": qp}, ("stiffness", "damping", "posture")),
        "TdeImpedanceController": (lambda m_bar: TdeImpedanceController(
            two, imp, Sampling.create(1e-3, 2e-3), m_bar), {"m_bar": 0.5}, ("m_bar",)),
        "Controller.reset": (ctrl.reset, {"q": exp.q0, "v": exp.v0}, ("q", "v")),
        "ModelBasedImpedanceController.reset": (
            ModelBasedImpedanceController(two, imp, Sampling.create(1e-3)).reset,
            {"q": q, "v": v}, ("q", "v")),
        "perturb_urdf": (lambda payload_xyz: perturb_urdf(
            TWO_LINK_URDF, payload_kg=0.1, payload_link="tip", payload_xyz=payload_xyz),
            {"payload_xyz": [0, 0, 0.0]}, ("payload_xyz",)),
        "as_vector": (lambda value: as_vector(value, 2, "value"), {"value": [1.0, 2.0]},
                      ("value",)),
        "as_spd_matrix": (lambda value: as_spd_matrix(value, 2, "value"),
                          {"value": np.eye(2)}, ("value",)),
        "as_real_array": (lambda value: as_real_array(value, (2,), "value"),
                          {"value": [1.0, 2.0]}, ("value",)),
    }


NONE_IS_DEFAULT = {("Robot.from_urdf", "gravity"), ("solve_ik", "q_start"),
                   ("NullSpaceGains.create", "posture"), ("TaskTrajectory", "rotation")}
"""Optional arguments whose documented default is ``None``."""

CALL_NAMES = [
    "Robot.check_state", "Robot.placement", "Robot.kinematics", "Robot.cartesian_model",
    "cartesian_model", "Robot.from_urdf", "solve_ik", "task_velocity_to_joint",
    "TaskTrajectory.sample_many", "TaskTrajectory", "Cosine.create", "SpringWall", "PlaneWall",
    "SpringWall.force", "SpringWall.force_from", "NoContact.force", "Disturbance",
    "Disturbance.many", "TargetImpedance.create", "GfteGains.create", "NullSpaceGains.create",
    "TdeImpedanceController", "Controller.reset", "ModelBasedImpedanceController.reset",
    "perturb_urdf", "as_vector", "as_spd_matrix", "as_real_array",
]


@pytest.mark.parametrize("name", CALL_NAMES)
def test_every_array_argument_refuses_what_is_not_an_array(world, name):
    """None, strings, objects and non-numeric lists in any array argument: a typed error."""
    fn, valid, arrays = _calls(world)[name]
    outcome(lambda: fn(**valid), f"{name} (valid)")  # the baseline call is fine
    for arg in arrays:
        for bad in NOT_ARRAYS:
            if bad is None and (name, arg) in NONE_IS_DEFAULT:
                continue
            case = f"{name}({arg}={shown(bad)})"
            kwargs = {**valid, arg: bad}
            assert outcome(lambda kw=kwargs: fn(**kw), case) is None, f"{case}: accepted"


SCALES = {
    "TargetImpedance.create": ("M_m", "D_m", "K_m"), "GfteGains.create": ("gamma1", "gamma2"),
    "NullSpaceGains.create": ("stiffness", "damping"), "TdeImpedanceController": ("m_bar",),
    "SpringWall": ("stiffness", "damping"), "Cosine.create": ("amplitude", "omega"),
    "Disturbance": ("amplitude", "omega"),
}


@pytest.mark.parametrize("name", list(SCALES))
def test_every_scale_of_1e300_is_refused_or_finite(world, name):
    """A gain, stiffness, mass or amplitude of 1e300: a typed error or a finite object."""
    fn, valid, _ = _calls(world)[name]
    for arg in SCALES[name]:
        kwargs = {**valid, arg: HUGE}
        obj = outcome(lambda kw=kwargs: fn(**kw), f"{name}({arg}=1e300)")
        for field in ("K_m", "D_m", "M_m", "gamma1", "gamma2", "K_p", "K_d", "stiffness"):
            value = getattr(obj, field, None)
            if isinstance(value, np.ndarray):
                assert np.all(np.isfinite(value)), f"{name}({arg}=1e300): {field} not finite"


CONFIG_SCALES = [
    ("paper_contact", k) for k in (
        "plant.mass_scale", "environment.stiffness", "environment.damping", "impedance.M_m",
        "controllers.proposed.m_bar", "controllers.proposed.gamma1",
        "controllers.tdic.gamma2", "controllers.proposed.sta.gamma01", "disturbance.amplitude",
        "plant.force_noise_std")
] + [
    ("paper_contact_robustness", k) for k in (  # gains factored from the impedance
        "impedance.M_m", "impedance.D_m", "impedance.K_m", "plant.payload.mass",
        "uncertainty.mass_scale.high", "uncertainty.wall_stiffness_scale.high")
] + [("panda_table", "plant.mass_scale"), ("panda_wall", "controllers.proposed.m_bar")]


@pytest.mark.parametrize(("config", "key"), CONFIG_SCALES, ids=[f"{c}:{k}" for c, k in
                                                                CONFIG_SCALES])
def test_every_config_scale_of_1e300_is_refused_or_finite(config, key):
    """--set KEY=1e300: a typed error, or an experiment whose gains and checks are finite."""
    path = CONFIGS / f"{config}.yaml"
    exp = outcome(lambda: rtdic.load_experiment(path, [f"{key}=1e300"]), f"{key}=1e300")
    if exp is None:
        return
    outcome(exp.tde_check, f"{key}=1e300: tde_check")
    for name, info in exp.controller_info.items():
        for field in ("gamma1", "gamma2", "implied_K_m", "implied_D_m"):
            if info.get(field) is not None:
                assert np.all(np.isfinite(info[field])), f"{key}=1e300: {name}.{field}"
