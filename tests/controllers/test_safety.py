"""The safety layer: saturation, rate limit, state limits, trips and the safe stop."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from rtdic.controllers import Controller
from rtdic.controllers.safety import SafeController, SafetyLimits
from rtdic.errors import ParameterError, StopRun
from rtdic.experiments import load_experiment
from rtdic.model.task_space import Reference
from rtdic.sim.loop import simulate

T = 0.001


class _Constant(Controller):
    """A law that asks for a fixed torque (or raises)."""

    def __init__(self, robot, tau, fail=False):
        super().__init__(robot, T)
        self.tau, self.fail = np.asarray(tau, float), fail

    @property
    def signals(self):  # noqa: D102
        return {}

    def reset(self, q, v):  # noqa: D102
        pass

    def step(self, t, q, v, f_e, ref):  # noqa: D102
        if self.fail:
            raise ArithmeticError("boom")
        return self.tau.copy()


def _ref(robot):
    m = robot.task.dim
    return Reference(np.zeros(m), np.zeros(m), np.zeros(m))


def _safe(robot, tau, **limits):
    return SafeController(_Constant(robot, tau), SafetyLimits.create(robot, **limits))


def test_limits_from_the_urdf(two_link_robot):
    """URDF effort and velocity by default; position limits narrowed by the margin."""
    lim = SafetyLimits.create(two_link_robot, position_margin=0.1)
    assert lim.effort.tolist() == [1000.0, 1000.0] and lim.velocity.tolist() == [100.0, 100.0]
    np.testing.assert_allclose(lim.q_upper, 6.2832 - 0.1)
    np.testing.assert_allclose(lim.q_lower, -6.2832 + 0.1)


def test_bad_limits_are_refused(two_link_robot):
    """Non-positive rates, an unknown stop, a margin that leaves no range: ParameterError."""
    with pytest.raises(ParameterError, match="torque_rate must be > 0"):
        SafetyLimits.create(two_link_robot, torque_rate=0.0)
    with pytest.raises(ParameterError, match="safety.stop must be one of"):
        SafetyLimits.create(two_link_robot, stop="brake")
    with pytest.raises(ParameterError, match="leaves no range"):
        SafetyLimits.create(two_link_robot, position_margin=7.0)


def test_saturation_and_rate_limit(two_link_robot):
    """|τ| ≤ effort; |Δτ| ≤ rate·T from g(q0) on; the counts say how often."""
    robot = two_link_robot
    q, v = np.array([0.3, 1.2]), np.zeros(2)
    ctrl = _safe(robot, [500.0, -3.0], effort=[20.0, 20.0], torque_rate=1000.0)
    ctrl.reset(q, v)
    g = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)
    prev, taus = g, []
    for k in range(40):
        tau = ctrl.step(k * T, q, v, np.zeros(2), _ref(robot))
        assert np.all(np.abs(tau - prev) <= 1000.0 * T * (1 + 1e-12))
        assert np.all(np.abs(tau) <= 20.0)
        prev = tau
        taus.append(tau)
    np.testing.assert_allclose(taus[-1], [20.0, -3.0])  # saturated, then reached
    rep = ctrl.report()
    assert rep["rate_limited_samples"] > 0 and rep["saturated_samples"] == 40
    assert rep["max_torque_rate"] <= 1000.0 * (1 + 1e-12) and rep["tripped"] is None


@pytest.mark.parametrize("stop", ["hold", "zero"])
def test_velocity_trip_commands_the_stop_then_ends_the_run(two_link_robot, stop):
    """A joint too fast: trip naming it; hold = g(q) − D v (or zero), then StopRun."""
    robot = two_link_robot
    ctrl = _safe(robot, [1.0, 1.0], velocity=[1.0, 1.0], stop=stop, hold_damping=2.0,
                 stop_duration=0.01, torque_rate=1e9)
    q, v = np.array([0.3, 1.2]), np.array([0.0, 3.0])
    ctrl.reset(q, np.zeros(2))
    tau = ctrl.step(0.0, q, v, np.zeros(2), _ref(robot))
    trip = ctrl.trip_record
    assert trip is not None and trip.reason == "joint velocity limit (joint2)"
    assert trip.values == {"joint": 1, "v": 3.0, "limit": 1.0}
    g = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), q)
    np.testing.assert_allclose(tau, g - 2.0 * v if stop == "hold" else 0.0)
    for k in range(1, 10):
        ctrl.step(k * T, q, v, np.zeros(2), _ref(robot))
    with pytest.raises(StopRun, match=f"safety stop \\({stop}\\) after joint velocity limit"):
        ctrl.step(10 * T, q, v, np.zeros(2), _ref(robot))


def test_failing_law_and_nan_command_trip(two_link_robot):
    """A law that raises, or returns NaN: a trip, never a NaN torque."""
    robot = two_link_robot
    q, v = np.array([0.3, 1.2]), np.zeros(2)
    bad = SafeController(_Constant(robot, [0.0, 0.0], fail=True), SafetyLimits.create(robot))
    bad.reset(q, v)
    assert np.all(np.isfinite(bad.step(0.0, q, v, np.zeros(2), _ref(robot))))
    assert bad.trip_record.reason == "controller failed: boom"
    nan = _safe(robot, [np.nan, 0.0])
    nan.reset(q, v)
    assert np.all(np.isfinite(nan.step(0.0, q, v, np.zeros(2), _ref(robot))))
    assert nan.trip_record.reason == "non-finite command"


def test_rtdic_run_with_safety_reports_what_the_limits_did():
    """safety.enabled in a config: the run is per sample and its log says what the layer did."""
    exp = load_experiment("configs/paper_contact_tuned.yaml",
                          ["duration=0.3", "metrics.steady_from=0.1", "safety.enabled=true",
                           "safety.torque_rate=50"])
    ctrl = exp.controllers["tdic"]
    assert isinstance(ctrl, SafeController)
    log = simulate(exp.plant, ctrl, exp.trajectory, exp.impedance, exp.duration, exp.q0, exp.v0)
    assert log.info["loop"] == "per sample (controller.step)"
    rep = log.info["safety"]
    assert rep["rate_limited_samples"] > 0 and rep["max_torque_rate"] <= 50 * (1 + 1e-9)
    assert np.abs(np.diff(log.arrays["tau"], axis=0)).max() <= 50 * T * (1 + 1e-9)
    assert any("safety layer enabled" in n for n in exp.notes)
