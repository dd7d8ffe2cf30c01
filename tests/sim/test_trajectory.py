"""Reference paths and the task trajectory refuse what is not a time or a rotation (issue 20)."""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest

import rtdic
from rtdic.controllers import (
    ModelBasedImpedanceController,
    Sampling,
    StaGains,
    TargetImpedance,
    TdeImpedanceController,
)
from rtdic.errors import ParameterError
from rtdic.sim.environment import NoContact, SpringWall
from rtdic.sim.trajectory import Constant, Cosine, TaskTrajectory
from rtdic.validation import ROTATION_TOLERANCE
from tests.helpers import CONFIGS

NOT_TIMES = ["0", None, object(), [0.0], np.array([1.0, 2.0]), True, np.nan, np.inf, 1e300]


@pytest.fixture(scope="module")
def paths():
    """A cosine and a constant path of two axes."""
    return [Cosine.create([0.1, 0.3], [-0.1, -0.1], 2.0, 2), Constant(np.array([0.1, 0.3]))]


@pytest.mark.parametrize("t", NOT_TIMES, ids=repr)
def test_sample_refuses_what_is_not_a_finite_real_time(paths, t):
    """sample("0"), sample(None), an array, a boolean or NaN raise ParameterError naming t."""
    for path in paths:
        with pytest.raises(ParameterError, match="^t must be"):
            path.sample(t)


def test_experiment_trajectory_sample_of_a_string_is_a_typed_error():
    """Issue 20 traceback 3: exp.trajectory.sample("0") is a ParameterError, not a ufunc error."""
    exp = rtdic.load_experiment(CONFIGS / "paper_contact.yaml")
    with pytest.raises(ParameterError, match=re.escape("t must be a real number [s], got str '0'")):
        exp.trajectory.sample("0")
    ref = exp.trajectory.sample(np.float32(0.5))  # NumPy scalars are times
    np.testing.assert_array_equal(ref.x, exp.trajectory.sample(0.5).x)


@pytest.mark.parametrize("ts", [None, "0, 1", [0.0, "1"], np.zeros((2, 2)), [0.0, np.nan]],
                         ids=repr)
def test_sample_many_refuses_what_is_not_a_vector_of_times(paths, ts):
    """sample_many and Disturbance.many take a 1-D array of finite real times only."""
    for path in paths:
        with pytest.raises(ParameterError, match="^ts "):
            path.sample_many(ts)


def test_environment_and_disturbance_refuse_bad_arguments():
    """force(t, x, xdot), location_at(t) and d_x(t) name the argument that is not a number."""
    wall = SpringWall(np.array([50.0, 50.0]), Constant(np.array([0.05, 0.3])))
    free = NoContact(2)
    exp = rtdic.load_experiment(CONFIGS / "paper_contact.yaml")
    dist = exp.plant.disturbance
    for env in (wall, free):
        with pytest.raises(ParameterError, match="^t must be"):
            env.force("0", np.zeros(2), np.zeros(2))
        with pytest.raises(ParameterError, match="^x must"):
            env.force(0.0, None, np.zeros(2))
        with pytest.raises(ParameterError, match="^xdot must"):
            env.force(0.0, np.zeros(2), "fast")
        with pytest.raises(ParameterError, match="^t must be"):
            env.location_at(None)
    with pytest.raises(ParameterError, match="^t must be"):
        dist(object())
    with pytest.raises(ParameterError, match="^ts "):
        dist.many("0")
    # lists and tuples are converted: K_e (x_e − x) = 50 · [−0.05, −0.1] N, to rounding
    np.testing.assert_allclose(wall.force(0.0, [0.1, 0.4], (0, 0)), [-2.5, -5.0], rtol=1e-15)


@pytest.mark.parametrize(("edit", "message"), [
    (lambda R: 1.001 * R, "is not a rotation matrix: max|R^T R - I| = 0.002"),
    (lambda R: R + 1e-6 * np.eye(3), "is not a rotation matrix"),
    (lambda R: -R, "is a reflection"),
    (lambda R: R[:2], "must have shape (3, 3)"),
    (lambda R: "identity", "must be an array of shape (3, 3)"),
], ids=["scaled", "sheared", "reflection", "2x3", "string"])
def test_reference_orientation_must_be_orthonormal(panda_robot, edit, message):
    """A pose trajectory's rotation satisfies max|RᵀR − I| ≤ 1e-9 and det R = +1, or is refused."""
    R = pin.rpy.rpyToMatrix(np.array([0.3, -0.2, 1.1]))
    path = Constant(np.array([0.4, 0.0, 0.5]))
    TaskTrajectory(panda_robot.task, path, R)  # double-precision rpy: orthonormal to ~1e-16
    with pytest.raises(rtdic.RtdicError, match=re.escape(message)):
        TaskTrajectory(panda_robot.task, path, edit(R))


def _controller(kind, robot, backend):
    imp = TargetImpedance.create(1.0, 35.0, 60.0, robot.task.dim)
    if kind == "impedance":
        return ModelBasedImpedanceController(robot, imp, Sampling.create(1e-3), backend=backend)
    sta = StaGains(15.0, 0.1, 0.03, 0.03) if kind == "rtdic" else None
    return TdeImpedanceController(robot, imp, Sampling.create(1e-3, 2e-3), 0.5, sta=sta,
                                  backend=backend)


@pytest.mark.parametrize("kind", ["rtdic", "tdic", "impedance"])
@pytest.mark.parametrize("backend", ["auto", "python"])
def test_controller_refuses_a_reference_rotation_that_is_not_one(panda_robot, kind, backend):
    """step() refuses a scaled rotation (fast path, in the law) and changes nothing."""
    ctrl = _controller(kind, panda_robot, backend)
    q, v = panda_robot.q_neutral.copy(), np.zeros(panda_robot.nv)
    ctrl.reset(q, v)
    pl = panda_robot.placement(q)
    ref = rtdic.Reference(panda_robot.task.coordinates(pl), np.zeros(6), np.zeros(6),
                          pl.rotation.copy())
    f = np.zeros(6)
    # 1 + 2e-9 on the diagonal of RᵀR: just beyond the tolerance
    scaled = ref._replace(rotation=pl.rotation * (1 + ROTATION_TOLERANCE))
    with pytest.raises(ParameterError, match="ref.rotation is not a rotation matrix"):
        ctrl.step(0.0, q, v, f, scaled)
    reflected = ref._replace(rotation=-pl.rotation)
    with pytest.raises(ParameterError, match="ref.rotation is a reflection"):
        ctrl.step(0.0, q, v, f, reflected)
    tau = ctrl.step(0.0, q, v, f, ref)
    fresh = _controller(kind, panda_robot, backend)
    fresh.reset(q, v)
    np.testing.assert_array_equal(tau, fresh.step(0.0, q, v, f, ref))
