"""The controller API checks its inputs at the boundary, the same way for all three controllers.

A rejected call raises a typed error naming the argument and changes nothing: the torques of a
controller that saw bad calls between its samples are bit-identical to those of one that did not.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import rtdic
from rtdic.controllers import (
    Sampling,
    StaGains,
    TargetImpedance,
    TdeImpedanceController,
)
from rtdic.errors import DimensionError, NumericalError, ParameterError, TaskSpaceError
from tests.helpers import KINDS, PERIOD, input_samples, make_controller


def clean_run(ctrl, inputs):
    ctrl.reset(inputs[0][1], inputs[0][2])
    return np.array([ctrl.step(*x) for x in inputs])


def _bad(name, value):
    """Replace one argument of a sample ``(t, q, v, f_e, ref)``."""
    def edit(t, q, v, f, ref):
        args = {"t": t, "q": q, "v": v, "f_e": f, "ref": ref}
        if name.startswith("ref."):
            args["ref"] = ref._replace(**{name[4:]: value(getattr(ref, name[4:]))})
        else:
            args[name] = value(args[name])
        return args["t"], args["q"], args["v"], args["f_e"], args["ref"]
    return edit


def _nan_at(i):
    def f(a):
        a = np.array(a, dtype=float)
        a.flat[i] = np.nan
        return a
    return f


BAD_CALLS = [
    # (id, edit, error, message fragment)
    ("q-nan", _bad("q", _nan_at(1)), ParameterError,
     "q contains NaN or infinite values (q[1] = nan)"),
    ("v-inf", _bad("v", lambda a: a * np.inf), ParameterError, "v contains NaN or infinite"),
    ("f_e-nan", _bad("f_e", _nan_at(0)), ParameterError,
     "f_e contains NaN or infinite values (f_e[0]"),
    ("ref.x-nan", _bad("ref.x", _nan_at(0)), ParameterError, "ref.x contains NaN"),
    ("ref.xdot-inf", _bad("ref.xdot", lambda a: a + np.inf), ParameterError, "ref.xdot contains"),
    ("ref.xddot-nan", _bad("ref.xddot", _nan_at(1)), ParameterError, "ref.xddot contains NaN"),
    ("v-huge", _bad("v", lambda a: a + 1e300), ParameterError,
     "v contains values beyond ±1e+100 (v[0] = 1e+300)"),
    ("t-nan", _bad("t", lambda t: float("nan")), ParameterError, "t must be finite"),
    ("t-string", _bad("t", lambda t: "0"), ParameterError, "t must be a real number [s], got str"),
    ("t-none", _bad("t", lambda t: None), ParameterError, "t must be a real number"),
    ("t-off-grid", _bad("t", lambda t: t + 0.3 * PERIOD), ParameterError, "step called at t ="),
    ("t-repeated", _bad("t", lambda t: t - PERIOD), ParameterError, "expected"),
    ("q-none", _bad("q", lambda a: None), ParameterError, "q must be an array of shape (2,)"),
    ("q-scalar", _bad("q", lambda a: 0.5), ParameterError, "q must be an array of shape (2,)"),
    ("q-complex", _bad("q", lambda a: a + 0j), ParameterError,
     "q must hold real numbers, got dtype complex128"),
    ("v-object", _bad("v", lambda a: np.array([1.0, None])), ParameterError,
     "v must hold real numbers, got dtype object"),
    ("f_e-strings", _bad("f_e", lambda a: ["1", "2"]), ParameterError,
     "f_e must hold real numbers"),
    ("f_e-bool", _bad("f_e", lambda a: np.array([True, False])), ParameterError,
     "f_e must hold real numbers"),
    ("v-ragged", _bad("v", lambda a: [1.0, [2.0]]), ParameterError,
     "v must be a list of 2 real numbers"),
    ("q-short", _bad("q", lambda a: a[:1]), DimensionError, "q"),
    ("f_e-2d", _bad("f_e", lambda a: a[None]), DimensionError, "f_e"),
    ("ref.x-long", _bad("ref.x", lambda a: np.zeros(3)), DimensionError, "ref.x"),
    ("ref-none", _bad("ref", lambda r: None), ParameterError, "ref must be a rtdic Reference"),
    ("ref-tuple", _bad("ref", tuple), ParameterError, "ref must be a rtdic Reference"),
]


GRID_ERRORS = ("step called at t =", "expected")


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(("edit", "error", "fragment"), [b[1:] for b in BAD_CALLS],
                         ids=[b[0] for b in BAD_CALLS])
def test_bad_input_raises_and_changes_nothing(two_link_robot, kind, edit, error, fragment):
    """Each bad call raises its typed error; the next valid samples are as if it never happened."""
    inputs = input_samples()
    expected = clean_run(make_controller(kind, two_link_robot), inputs)
    ctrl = make_controller(kind, two_link_robot)
    ctrl.reset(inputs[0][1], inputs[0][2])
    got = []
    for k, x in enumerate(inputs):
        # the first sample defines t0: the grid errors exist from the second one
        if k == 5 or (k == 0 and fragment not in GRID_ERRORS):
            with pytest.raises(error, match=re.escape(fragment)):
                ctrl.step(*edit(*x))
        got.append(ctrl.step(*x))
    np.testing.assert_array_equal(np.array(got), expected)


@pytest.mark.parametrize("kind", KINDS)
def test_lists_tuples_and_integers_are_converted(two_link_robot, kind):
    """Lists, tuples, integer and float32 arrays give the torques of float64 arrays."""
    inputs = input_samples(4)
    expected = clean_run(make_controller(kind, two_link_robot), inputs)
    ctrl = make_controller(kind, two_link_robot)
    ctrl.reset(list(inputs[0][1]), tuple(inputs[0][2]))
    got = []
    for k, (t, q, v, f, ref) in enumerate(inputs):
        ref = rtdic.Reference(list(ref.x), tuple(ref.xdot), ref.xddot.astype(np.longdouble))
        got.append(ctrl.step(np.float64(t) if k % 2 else t, list(q), tuple(v), list(f), ref))
    np.testing.assert_allclose(np.array(got), expected, rtol=1e-12, atol=1e-12)
    ctrl.reset(inputs[0][1], inputs[0][2])
    assert np.all(np.isfinite(ctrl.step(0, inputs[0][1], inputs[0][2], [0, 0], inputs[0][4])))


@pytest.mark.parametrize("kind", KINDS)
def test_python_backend_checks_the_same_way(two_link_robot, kind):
    """The uncompiled law refuses non-finite input identically and keeps its state."""
    inputs = input_samples(6)
    expected = clean_run(make_controller(kind, two_link_robot, "python"), inputs)
    ctrl = make_controller(kind, two_link_robot, "python")
    ctrl.reset(inputs[0][1], inputs[0][2])
    got = []
    for k, x in enumerate(inputs):
        if k == 3:
            with pytest.raises(ParameterError, match=re.escape("f_e contains NaN")):
                ctrl.step(*_bad("f_e", _nan_at(0))(*x))
            with pytest.raises(ParameterError, match="beyond"):
                ctrl.step(*_bad("v", lambda a: a + 1e300)(*x))
        got.append(ctrl.step(*x))
    np.testing.assert_array_equal(np.array(got), expected)


@pytest.mark.parametrize("kind", KINDS)
def test_pose_reference_rotation_is_checked(panda_robot, kind):
    """A pose task needs a finite 3x3 rotation; a bad one is named and changes nothing."""
    ctrl = make_controller(kind, panda_robot)
    q, v = panda_robot.q_neutral.copy(), np.zeros(panda_robot.nv)
    ctrl.reset(q, v)
    pl = panda_robot.placement(q)
    x = panda_robot.task.coordinates(pl)
    ref = rtdic.Reference(x, np.zeros(6), np.zeros(6), pl.rotation.copy())
    f = np.zeros(6)
    with pytest.raises(TaskSpaceError, match="needs a reference with a rotation"):
        ctrl.step(0.0, q, v, f, ref._replace(rotation=None))
    bad = pl.rotation.copy()
    bad[2, 2] = np.nan
    with pytest.raises(ParameterError, match=re.escape("ref.rotation contains NaN")):
        ctrl.step(0.0, q, v, f, ref._replace(rotation=bad))
    with pytest.raises(DimensionError, match="ref.rotation"):
        ctrl.step(0.0, q, v, f, ref._replace(rotation=np.eye(2)))
    tau = ctrl.step(0.0, q, v, f, ref)
    fresh = make_controller(kind, panda_robot)
    fresh.reset(q, v)
    np.testing.assert_array_equal(tau, fresh.step(0.0, q, v, f, ref))


def test_reset_and_model_queries_refuse_complex_and_nan(two_link_robot):
    """reset, kinematics and cartesian_model neither drop imaginary parts nor return NaN."""
    robot = two_link_robot
    q = np.array([0.3, 0.9])
    with pytest.raises(ParameterError, match="q must hold real numbers, got dtype complex128"):
        robot.cartesian_model(q + 1j, np.zeros(2))
    with pytest.raises(ParameterError, match=re.escape("q contains NaN or infinite values (q[0]")):
        robot.kinematics(np.array([np.nan, 0.9]), np.zeros(2))
    with pytest.raises(ParameterError, match="v contains NaN"):
        robot.kinematics(q, np.array([0.0, np.inf]))
    assert np.all(np.isfinite(robot.kinematics(q, np.zeros(2)).x))
    ctrl = make_controller("rtdic", robot)
    with pytest.raises(ParameterError, match="q must hold real numbers"):
        ctrl.reset(q.astype(complex), np.zeros(2))
    with pytest.raises(ParameterError, match="v contains NaN"):
        ctrl.reset(q, np.array([np.nan, 0.0]))



@pytest.mark.parametrize("backend", ["auto", "python"])
def test_overflow_of_finite_inputs_restores_the_state(two_link_robot, backend):
    """Bounded inputs that overflow (absurd M̄_x) raise NumericalError; the state is kept."""
    robot = two_link_robot
    imp = TargetImpedance.create(1.0, 35.0, 60.0, 2)

    def ctrl():
        return TdeImpedanceController(robot, imp, Sampling.create(PERIOD, 2 * PERIOD), 1e250,
                                      sta=StaGains(15.0, 0.1, 0.03, 0.03), backend=backend)

    inputs = input_samples(8)
    expected = clean_run(ctrl(), inputs)
    c = ctrl()
    c.reset(inputs[0][1], inputs[0][2])
    got = []
    for k, x in enumerate(inputs):
        if k in (0, 4):
            with pytest.raises(NumericalError, match="overflow for finite inputs"):
                c.step(*_bad("v", lambda a: a + 1e90)(*x))
        got.append(c.step(*x))
    np.testing.assert_array_equal(np.array(got), expected)
