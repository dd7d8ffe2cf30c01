"""Tests of rtdic.sim.environment: spring and plane walls, free motion, disturbances."""

import re

import numpy as np
import pytest

from rtdic.errors import ParameterError, RtdicError
from rtdic.model.task_space import TaskSpace
from rtdic.sim.contact import NO_CONTACT, PLANE_WALL, SPRING_WALL
from rtdic.sim.environment import (
    Disturbance,
    NoContact,
    PlaneWall,
    SpringWall,
    environment_params,
)
from rtdic.sim.plant import Plant, PlantSettings
from rtdic.sim.trajectory import Constant, Cosine

K_E = np.array([50.0, 80.0])
X_E = np.array([0.25, 0.35])


def wall(**kwargs):
    """A two-axis spring wall at ``X_E`` with stiffness ``K_E``."""
    kwargs.setdefault("stiffness", K_E)
    kwargs.setdefault("location", Constant(X_E.copy()))
    return SpringWall(**kwargs)


def plane(**kwargs):
    """A plane through (0, 0, 0.2) with outward normal +z and K_e = 100 N/m."""
    kwargs.setdefault("normal", np.array([0.0, 0.0, 2.0]))
    kwargs.setdefault("location", Constant(np.array([0.0, 0.0, 0.2])))
    kwargs.setdefault("stiffness", 100.0)
    return PlaneWall(**kwargs)


# ----------------------------------------------------------------------------- spring wall
def test_unilateral_wall_pushes_back_only_when_penetrated():
    """A unilateral wall filling x > x_e gives K_e(x_e − x) < 0 inside and exactly 0 outside."""
    w = wall()
    inside = X_E + np.array([0.01, 0.02])
    np.testing.assert_allclose(w.force(0.0, inside, np.zeros(2)), K_E * (X_E - inside))
    assert np.all(w.force(0.0, inside, np.zeros(2)) < 0)
    outside = X_E - np.array([0.01, 0.02])
    np.testing.assert_array_equal(w.force(0.0, outside, np.zeros(2)), np.zeros(2))


def test_unilateral_wall_acts_per_axis():
    """Penetration on one axis gives force on that axis only."""
    x = X_E + np.array([0.01, -0.03])
    np.testing.assert_allclose(wall().force(0.0, x, np.zeros(2)), [-0.01 * K_E[0], 0.0])


def test_unilateral_wall_with_negative_direction_fills_the_other_side():
    """With direction −1 the wall fills x < x_e and pushes towards +x there."""
    w = wall(direction=np.array([-1.0, -1.0]))
    inside = X_E - np.array([0.01, 0.02])
    np.testing.assert_allclose(w.force(0.0, inside, np.zeros(2)), K_E * (X_E - inside))
    assert np.all(w.force(0.0, inside, np.zeros(2)) > 0)
    np.testing.assert_array_equal(w.force(0.0, X_E + 0.01, np.zeros(2)), np.zeros(2))


def test_unilateral_damped_wall_never_pulls():
    """Leaving the wall fast (damping exceeding the spring) gives zero force, never a pull."""
    w = wall(damping=np.array([10.0, 10.0]))
    x = X_E + 0.001
    leaving = np.array([-1.0, -1.0])  # [m/s], out of the wall: the bare law would pull
    bare = K_E * (X_E - x) - 10.0 * leaving
    assert np.all(bare > 0)
    np.testing.assert_array_equal(w.force(0.0, x, leaving), np.zeros(2))


def test_unilateral_damped_wall_adds_damping_while_pushing():
    """Entering the wall, the force is K_e(x_e − x) − D_e(ẋ − ẋ_e)."""
    w = wall(damping=np.array([10.0, 20.0]))
    x, xdot = X_E + 0.01, np.array([0.1, 0.2])
    np.testing.assert_allclose(w.force(0.0, x, xdot), K_E * (X_E - x) - [1.0, 4.0])


def test_bilateral_wall_is_the_bare_formula_everywhere():
    """A bilateral wall gives K_e(x_e − x) on both sides of x_e, pulling outside."""
    w = wall(unilateral=False)
    for x in (X_E + 0.02, X_E - np.array([0.03, 0.01])):
        np.testing.assert_allclose(w.force(0.0, x, np.zeros(2)), K_E * (X_E - x))
    assert np.all(w.force(0.0, X_E - 0.01, np.zeros(2)) > 0)


def test_bilateral_damping_uses_the_velocity_relative_to_the_moving_wall():
    """For a moving wall the damping acts on ẋ − ẋ_e, with ẋ_e from the location path."""
    loc = Cosine.create([0.05, 0.3], [-0.1, -0.1], 2.0, 2)
    w = SpringWall(stiffness=K_E, location=loc, damping=np.array([3.0, 4.0]), unilateral=False)
    t, x, xdot = 0.4, np.array([0.1, 0.3]), np.array([0.2, -0.1])
    xe, xe_dot, _ = loc.sample(t)
    expected = K_E * (xe - x) - np.array([3.0, 4.0]) * (xdot - xe_dot)
    np.testing.assert_allclose(w.force(t, x, xdot), expected)
    np.testing.assert_allclose(w.force_from(x, xdot, xe, xe_dot), expected)
    np.testing.assert_allclose(w.location_at(t), xe)


def test_spring_wall_rejects_negative_stiffness():
    """A negative K_e is refused with its key."""
    with pytest.raises(ParameterError, match=r"^environment\.stiffness must be >= 0$"):
        wall(stiffness=np.array([-1.0, 1.0]))


def test_spring_wall_rejects_a_direction_other_than_plus_minus_one():
    """The direction must be ±1 per axis."""
    with pytest.raises(
        ParameterError,
        match=re.escape("environment.direction must be +1 or -1 per axis, got [0.5 1. ]"),
    ):
        wall(direction=np.array([0.5, 1.0]))


# ----------------------------------------------------------------------------- plane wall
def test_plane_wall_pushes_along_the_normal_only_when_behind():
    """Behind the plane the force is K_e·depth along n, whatever the tangential offset."""
    w = plane()
    np.testing.assert_allclose(w.normal, [0.0, 0.0, 1.0])
    behind = np.array([0.3, -0.2, 0.19])
    np.testing.assert_allclose(w.force(0.0, behind, np.zeros(3)), [0.0, 0.0, 1.0], atol=1e-12)
    in_front = np.array([0.3, -0.2, 0.21])
    np.testing.assert_array_equal(w.force(0.0, in_front, np.zeros(3)), np.zeros(3))


def test_plane_wall_force_is_parallel_to_an_oblique_normal():
    """For an oblique normal the force is (K_e n·(p_e − p)) n, with no tangential part."""
    n = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
    w = plane(normal=np.array([1.0, 1.0, 0.0]), location=Constant(np.zeros(3)))
    p = np.array([-0.01, -0.03, 0.5])
    f = w.force(0.0, p, np.zeros(3))
    np.testing.assert_allclose(f, 100.0 * (n @ -p) * n)
    np.testing.assert_allclose(np.cross(f, n), np.zeros(3), atol=1e-15)


def test_plane_wall_damping_never_pulls():
    """Leaving the plane fast, the unilateral plane force is zero, not a pull."""
    w = plane(damping=50.0)
    p = np.array([0.0, 0.0, 0.199])
    np.testing.assert_array_equal(w.force(0.0, p, np.array([0.0, 0.0, 1.0])), np.zeros(3))
    np.testing.assert_allclose(w.force(0.0, p, np.array([0.0, 0.0, -0.01])), [0, 0, 0.6])


def test_bilateral_plane_wall_pulls_in_front():
    """A bilateral plane applies K_e·depth along n on both sides."""
    w = plane(unilateral=False)
    np.testing.assert_allclose(w.force(0.0, np.array([0, 0, 0.25]), np.zeros(3)), [0, 0, -5.0])


def test_plane_wall_validation():
    """A zero normal and a non-3-D location are refused."""
    with pytest.raises(ParameterError, match=r"^environment\.normal must be non-zero$"):
        plane(normal=np.zeros(3))
    with pytest.raises(ParameterError, match=r"^a plane wall needs a 3-D location$"):
        plane(location=Constant(np.zeros(2)))


def test_no_contact_is_zero_and_has_no_wall():
    """Free motion gives zero force and no wall location."""
    env = NoContact(2)
    f = env.force(0.3, np.ones(2), np.ones(2))
    np.testing.assert_array_equal(f, np.zeros(2))
    f[0] = 1.0  # the returned array is a copy
    np.testing.assert_array_equal(env.force_from(np.ones(2), np.ones(2), None, None), np.zeros(2))
    assert env.location is None and env.location_at(0.3) is None


# ----------------------------------------------------------------------------- loop params
def test_environment_params_put_a_spring_wall_on_the_task_axes():
    """A two-axis wall on an x-z task acts on world axes 0 and 2, with its own parameters."""
    w = wall(damping=np.array([1.0, 0.0]), unilateral=False, direction=np.array([1.0, -1.0]))
    c = environment_params(w, TaskSpace.from_spec(["x", "z"]))
    assert (c.kind, c.orientation, c.damped, c.unilateral) == (SPRING_WALL, False, True, False)
    np.testing.assert_array_equal(c.axes, [0, 2])
    np.testing.assert_array_equal(c.stiffness, K_E)
    np.testing.assert_array_equal(c.damping, [1.0, 0.0])
    np.testing.assert_array_equal(c.direction, [1.0, -1.0])


def test_environment_params_of_a_plane_on_a_pose_task_and_of_free_motion():
    """A plane keeps its unit normal and gains; free motion is sized to the task's axes."""
    pose = TaskSpace.from_spec("pose")
    c = environment_params(plane(damping=3.0), pose)
    assert (c.kind, c.orientation, c.unilateral) == (PLANE_WALL, True, True)
    assert (c.plane_stiffness, c.plane_damping) == (100.0, 3.0)
    np.testing.assert_array_equal(c.normal, [0.0, 0.0, 1.0])
    free = environment_params(NoContact(2), pose)
    assert free.kind == NO_CONTACT and free.axes.tolist() == [0, 1, 2] and free.orientation


def test_environment_over_other_axes_than_the_task_is_refused():
    """A wall over two axes cannot act on a task with three position axes."""
    with pytest.raises(RtdicError,
                       match="^a SpringWall over 2 axes on a task with 3 position axes$"):
        environment_params(wall(), TaskSpace.from_spec("position"))


class Sticky:
    """A custom environment without ``.params``: the closed loop has no law for it."""

    dim = 2
    location = None

    def force_from(self, x, xdot, xe, xe_dot):
        """A pull towards the origin."""
        return -np.asarray(x, float)


def test_custom_environment_is_refused_with_a_clear_error(two_link_robot):
    """An environment class that is not NoContact, SpringWall or PlaneWall is a typed error."""
    with pytest.raises(RtdicError, match="environment Sticky is not one the plant simulates"):
        Plant(two_link_robot, PlantSettings(backend="python"), Sticky(), Disturbance("none", 2))


def test_environment_subclass_is_refused(two_link_robot):
    """A subclass of a built-in wall is refused: its force_from override would be ignored."""

    class Softer(NoContact):
        def force_from(self, x, xdot, xe, xe_dot):
            return np.ones(2)

    with pytest.raises(RtdicError, match="environment Softer is not one the plant simulates"):
        Plant(two_link_robot, PlantSettings(backend="python"), Softer(2), Disturbance("none", 2))


# ----------------------------------------------------------------------------- disturbance
def test_sine_disturbance_is_a_sin_omega_t_plus_phase():
    """``sine`` gives A sin(ω t + φ) per axis."""
    d = Disturbance("sine", 2, [0.5, 0.2], [1.0, 3.0], [0.0, 0.5])
    t = 0.7
    np.testing.assert_allclose(d(t), [0.5 * np.sin(0.7), 0.2 * np.sin(2.1 + 0.5)])


def test_constant_and_none_disturbances():
    """``constant`` returns the amplitude (a copy), ``none`` returns zeros."""
    c = Disturbance("constant", 2, [0.5, -0.2])
    v = c(3.0)
    np.testing.assert_array_equal(v, [0.5, -0.2])
    v[0] = 9.0
    np.testing.assert_array_equal(c(3.0), [0.5, -0.2])
    np.testing.assert_array_equal(Disturbance("none", 3)(1.0), np.zeros(3))


@pytest.mark.parametrize("kind", ["sine", "constant", "none"])
def test_disturbance_many_matches_call(kind):
    """``many(ts)`` has shape (len(ts), dim) and row i equals ``d(ts[i])``."""
    d = Disturbance(kind, 2, [0.5, 0.2], [1.0, 3.0], [0.0, 0.5])
    ts = np.linspace(0.0, 2.0, 7)
    rows = d.many(ts)
    assert rows.shape == (7, 2)
    np.testing.assert_allclose(rows, np.array([d(t) for t in ts]), rtol=0, atol=1e-15)


def test_disturbance_rejects_unknown_kind_and_wrong_length():
    """An unknown kind and an amplitude of the wrong length are refused."""
    with pytest.raises(
        ParameterError, match=r"^unknown disturbance 'square': use sine, constant or none$"
    ):
        Disturbance("square", 2)
    with pytest.raises(ValueError, match=re.escape("disturbance.amplitude must have shape (2,)")):
        Disturbance("sine", 2, [1.0, 2.0, 3.0])
