"""The twin registry: every second implementation is listed and equals its reference."""

import ast
import importlib
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import rtdic
import rtdic.controllers  # noqa: F401 - creates the controllers' kernels
import rtdic.model.cartesian  # noqa: F401
import rtdic.sim.loop  # noqa: F401
from rtdic.jit import KERNELS, source_modules
from rtdic.law.rotation import log3
from rtdic.sim import dynamics, engine
from rtdic.sim.chain import CIRCLE, joint_difference, joint_layout
from rtdic.sim.dynamics import ChainHandle, ChainModel, pack_chain
from rtdic.twins import TWINS

PACKAGE = Path(rtdic.__file__).parent
RTOL = 1e-12


def _resolve(path):
    """The object at a dotted path (module attribute or class method)."""
    parts = path.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for p in parts[i:]:
            obj = getattr(obj, p)
        return obj
    raise ImportError(path)


def _close(a, b, scale=1.0):
    return np.linalg.norm(np.asarray(a) - np.asarray(b)) <= RTOL * max(scale, np.linalg.norm(b))


def _engines(robot):
    """The two engines of one robot: Pinocchio's and the chain ABA's (plain Python)."""
    frame = robot.model.frames[robot.frame_id]
    EW, EI = pack_chain(ChainModel.from_robot(robot), np.asarray(frame.placement.rotation))
    return engine.PinocchioEngine(robot.model, robot.frame_id), ChainHandle(EW, EI)


def random_q(robot, rng, scale=2 * np.pi, unnormalised=0.0):
    """A random configuration: angles in ``±scale`` (continuous joints: |θ| > π too).

    ``unnormalised``: each continuous joint's ``(cos, sin)`` scaled by ``1 ± unnormalised``
    (both engines read ``q`` as given, as Pinocchio does).
    """
    q = pin.integrate(robot.model, pin.neutral(robot.model), rng.uniform(-scale, scale, robot.nv))
    dofs = joint_layout(robot.model)
    for k in np.flatnonzero(dofs[0] == CIRCLE):
        q[dofs[1, k]:dofs[1, k] + 2] *= 1.0 + unnormalised * rng.uniform(-1.0, 1.0)
    return q


def _frame_pair(robot, rng):
    """Random state: frame kinematics, q̈ under a wrench, acceleration, Jacobian of both."""
    pe, ce = _engines(robot)
    q = random_q(robot, rng)
    v, tau, w = rng.normal(size=robot.nv), rng.normal(size=robot.nv) * 5, rng.normal(size=6)
    out = []
    for kin, fd, acc, jac in (
        (pe.kinematics, pe.forward_dynamics, pe.frame_acceleration, pe.frame_jacobian),
        (lambda *a: dynamics.chain_kinematics(ce, *a),
         lambda *a: dynamics.chain_forward_dynamics(ce, *a),
         lambda *a: dynamics.chain_frame_acceleration(ce, *a),
         lambda *a: dynamics.chain_frame_jacobian(ce, *a)),
    ):
        p, R, vel, qdd = np.zeros(3), np.zeros((3, 3)), np.zeros(6), np.zeros(robot.nv)
        a6, J6 = np.zeros(6), np.zeros((6, robot.nv))
        kin(q, v, p, R, vel)
        jac(J6)
        fd(tau, w, qdd)
        acc(qdd, a6)
        out.append({"p": p, "R": R, "vel": vel, "qdd": qdd, "acc": a6, "J6": J6})
    return out


@pytest.fixture(scope="module")
def bravo_robot():
    """The Reach Bravo 7 (6 joints, four of them continuous: nq = 9, nv = 6) on a pose task."""
    return rtdic.Robot.from_example("bravo7_no_ee", task="pose")


@pytest.fixture(scope="module", params=["two_link", "ur5", "panda", "bravo"])
def robot(request, two_link_robot, ur5_robot, panda_robot, bravo_robot):
    """Each test robot in turn (the Bravo: continuous joints, ``nq ≠ nv``)."""
    return {"two_link": two_link_robot, "ur5": ur5_robot, "panda": panda_robot,
            "bravo": bravo_robot}[request.param]


CASES = {
    "forward dynamics (ABA) with an end-effector wrench": ("qdd",),
    "frame kinematics (position, rotation, velocity)": ("p", "R", "vel"),
    "frame classical acceleration": ("acc",),
    "frame Jacobian": ("J6",),
}


@pytest.mark.parametrize("twin", [t for t in TWINS if t.name in CASES], ids=lambda t: t.name)
def test_plant_twins_agree_on_random_states(twin, robot):
    """Each plant twin equals Pinocchio on 20 random states and wrenches."""
    rng = np.random.default_rng(7)
    for _ in range(20):
        ref, impl = _frame_pair(robot, rng)
        for key in CASES[twin.name]:
            assert _close(impl[key], ref[key]), (twin.name, key, impl[key], ref[key])


def test_integration_twin_agrees(robot):
    """``chain_integrate`` equals ``pin.integrate`` (continuous joints: rotated, renormalised)."""
    rng = np.random.default_rng(3)
    pe, ce = _engines(robot)
    for _ in range(20):
        q, dq = random_q(robot, rng, unnormalised=1e-6), rng.normal(size=robot.nv) * 3.0
        a, b = np.zeros(robot.nq), np.zeros(robot.nq)
        pe.integrate(q, dq, a)
        dynamics.chain_integrate(ce, q, dq, b)
        assert _close(b, a)
        dynamics.chain_integrate(ce, q, dq, q)  # in place, as the loop's integrator calls it
        assert _close(q, a)


def test_continuous_joints_are_read_as_given(robot):
    """A continuous joint's ``(c, s)`` enters the placement unnormalised, as in Pinocchio."""
    rng = np.random.default_rng(17)
    pe, ce = _engines(robot)
    for _ in range(10):
        q, v = random_q(robot, rng, unnormalised=1e-3), np.zeros(robot.nv)
        (p, R), (p1, R1) = (np.zeros(3), np.zeros((3, 3))), (np.zeros(3), np.zeros((3, 3)))
        pe.kinematics(q, v, p, R, np.zeros(6))
        dynamics.chain_kinematics(ce, q, v, p1, R1, np.zeros(6))
        assert _close(p1, p) and _close(R1, R)


def test_difference_twin_agrees(robot):
    """``joint_difference`` (and the chain's) equals ``pin.difference``: every SO(2) branch.

    Relative angles near 0 (the ``asin`` branch), anywhere, and near ±π (``acos``, and the
    clamps where round-off gives ``|cos| > 1``), from configurations with |θ| > π.
    """
    rng = np.random.default_rng(5)
    _, ce = _engines(robot)
    dofs = joint_layout(robot.model)
    for step in (1e-9, 1e-3, 0.05, 1.0, np.pi - 1e-3, np.pi - 1e-9, np.pi):
        for _ in range(10):
            q0 = random_q(robot, rng)
            q1 = pin.integrate(robot.model, q0, rng.choice([-1.0, 1.0], robot.nv) * step)
            ref, a, b = pin.difference(robot.model, q0, q1), np.zeros(robot.nv), np.zeros(robot.nv)
            joint_difference(dofs, q0, q1, a)
            dynamics.chain_difference(ce, q0, q1, b)
            assert _close(a, ref, scale=0.0) and np.array_equal(a, b), (step, a, ref)


def test_neither_pinocchio_nor_the_chain_has_its_own_integrator(robot):
    """``advance`` refuses on Pinocchio and gives NaN on the chain ABA (the plant refuses both)."""
    pe, ce = _engines(robot)
    q, v = np.zeros(robot.nq), np.zeros(robot.nv)
    with pytest.raises(rtdic.RtdicError, match="no integrator of its own"):
        pe.advance(q, v)
    dynamics.chain_advance(ce, q, v)
    assert np.isnan(q).all()


def test_nominal_model_terms_twin_agrees(robot):
    """``chain_model_terms``: M, M⁻¹, C q̇ + g and J̇ q̇ equal Pinocchio's on 20 random states."""
    model, data = robot.model, robot.model.createData()
    _, ce = _engines(robot)
    rng = np.random.default_rng(13)
    nv = robot.nv
    for _ in range(20):
        q, v = random_q(robot, rng), rng.normal(size=nv)
        M, Minv, nle, jdv = np.zeros((nv, nv)), np.zeros((nv, nv)), np.zeros(nv), np.zeros(6)
        dynamics.chain_kinematics(ce, q, v, np.zeros(3), np.zeros((3, 3)), np.zeros(6))
        assert dynamics.chain_model_terms(ce, M, Minv, nle, jdv)
        M_ref = pin.crba(model, data, q)
        Minv_ref = pin.computeMinverse(model, data, q)
        nle_ref = pin.nonLinearEffects(model, data, q, v)
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        pin.updateFramePlacement(model, data, robot.frame_id)
        jdv_ref = pin.getFrameJacobianTimeVariation(model, data, robot.frame_id,
                                                    pin.LOCAL_WORLD_ALIGNED) @ v
        assert _close(np.triu(M), np.triu(M_ref))
        assert _close(np.triu(Minv), np.triu(Minv_ref))
        assert _close(nle, nle_ref) and _close(jdv, jdv_ref)


def test_contact_wrench_twin_agrees(robot):
    """Neither Pinocchio nor the chain ABA has geometric contact: both report a zero wrench."""
    pe, ce = _engines(robot)
    a, b, c, d = np.ones(6), np.ones(6), np.ones(6), np.ones(6)
    pe.contact_wrench(a)
    dynamics.chain_contact_wrench(ce, b)
    pe.measured_wrench(a, c)
    dynamics.chain_measured_wrench(ce, b, d)
    assert not a.any() and not b.any() and not c.any() and not d.any()


def test_log3_twin_agrees_with_pinocchio_everywhere():
    """``law.rotation.log3`` equals ``pin.log3`` at random, near-zero and near-pi angles."""
    rng = np.random.default_rng(11)
    out = np.zeros(3)
    for scale in (1e-9, 1e-4, 1.0, np.pi - 1e-3, np.pi - 1e-7, np.pi):
        for _ in range(20):
            axis = rng.normal(size=3)
            R = pin.exp3(scale * axis / np.linalg.norm(axis))
            log3(R, out)
            assert _close(out, pin.log3(R)), (scale, out, pin.log3(R))


def test_every_twin_resolves_and_is_tested():
    """Every registry entry names two importable objects and has a test above."""
    tested = set(CASES) | {"configuration integration", "log3",
                           "configuration difference (q1 ⊖ q0)",
                           "engine contact wrench",
                           "the nominal model's M⁻¹, C q̇ + g and J̇ q̇ (model-based law)"}
    from tests.sim import test_mujoco_engine  # its random-state comparison with Pinocchio

    assert callable(test_mujoco_engine.test_engine_matches_pinocchio_on_random_states)
    tested.add("the plant engine on MuJoCo (kinematics, Jacobian, q̈ under a wrench, frame "
               "acceleration)")
    assert callable(test_mujoco_engine.test_compiled_engine_is_the_twin_of_the_python_engine)
    assert callable(test_mujoco_engine.test_native_integrators_step_as_mj_step)
    tested |= {t.name for t in TWINS if t.name.startswith("the MuJoCo engine compiled: ")}
    tested.add("the engine's own integrator (none for Pinocchio and the chain ABA)")
    tested.add("the engine's force measurement (none for Pinocchio and the chain ABA)")
    for twin in TWINS:
        _resolve(twin.reference), _resolve(twin.implementation)
        assert twin.name in tested, f"twin {twin.name!r} has no equality test"


def test_every_compiled_interface_function_has_a_twin():
    """A function the kernels compile as something else is a twin, listed in the registry."""
    listed = {t.implementation for t in TWINS}
    for module_name in source_modules():
        compiled_as = getattr(importlib.import_module(module_name), "COMPILED", {})
        for name, target in compiled_as.items():
            if name == "open_engine":  # opens the packed buffers: no algorithm
                continue
            for path in target.values() if isinstance(target, dict) else [target]:
                assert path in listed, f"{module_name}.{name} compiles as {path}, not a twin"


def test_a_borrowed_view_is_the_array_itself():
    """``borrowed`` returns the array itself in plain Python (no twin: the law uses it as is).

    Compiled, see ``test_borrowed_views_compiled_equal_plain_python`` (tests/jit).
    """
    from rtdic.views import borrowed

    a = np.arange(3.0)
    assert borrowed(a) is a


def test_every_kernel_is_compiled_from_a_source_module():
    """Every compiled entry point is a function of a kernel source module (one source)."""
    assert KERNELS, "no kernels were created"
    for k in KERNELS:
        assert k.py_func.__module__ in source_modules(), k.name


def test_numba_is_imported_only_by_rtdic_jit():
    """No module outside ``rtdic/jit`` imports numba (the law and sim are plain Python)."""
    offenders = []
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE)
        if rel.parts[0] == "jit":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            if any(n == "numba" or n.startswith("numba.") for n in names):
                offenders.append(str(rel))
    assert not offenders, offenders
