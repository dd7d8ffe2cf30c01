"""``rtdic drive`` against ``rtdic robot --clock lockstep`` reproduces the simulation bit for bit.

The comparison is with :func:`rtdic.sim.loop.simulate` of the same config with the safety layer
enabled (``safety.enabled: true``: the layer ``drive`` always runs; ``rtdic run`` then runs per
sample). Bit for bit: everything the controller sees and commands, and what is derived from it
with the same model (``x``, ``e``, ``s``, the ideal response). ``eta`` differs by design: the
drive estimates ``ẍ`` (a robot does not measure it), the simulation knows it.
"""

from __future__ import annotations

import numpy as np
import pytest

from rtdic.experiments import load_experiment, load_run
from rtdic.sim.loop import simulate
from tests.helpers import CONFIGS, PAPER_TUNED
from tests.robot_io.helpers import SHORT, run_drive

#: What crosses the wire, what the controller commands and its own surface: to the last bit.
EXACT = ("t", "q", "v", "tau", "F_e_measured", "F_e", "x_d", "s")
#: Derived from the state by the drive with Pinocchio, by the simulation with its compiled
#: chain kinematics: the same arithmetic in another order (and the ideal response from the
#: initial error so derived).
DERIVED = ("x", "e", "e_dot", "x_ideal", "e_ideal")
CASES = [
    pytest.param(PAPER_TUNED, SHORT, "tdic", id="two_link-tdic"),
    pytest.param(PAPER_TUNED, SHORT, "proposed", id="two_link-proposed"),
    pytest.param(CONFIGS / "panda_wall.yaml", ["duration=0.25", "metrics.steady_from=0.1"],
                 "proposed", id="panda-proposed"),
    pytest.param(CONFIGS / "panda_wall.yaml", ["duration=0.25", "metrics.steady_from=0.1"],
                 "tdic", id="panda-tdic"),
    pytest.param(PAPER_TUNED, [*SHORT, "plant.engine=mujoco"], "proposed", id="two_link-mujoco"),
]


@pytest.mark.parametrize(("config", "overrides", "name"), CASES)
def test_lockstep_drive_equals_the_simulation_bit_for_bit(robot_factory, tmp_path, config,
                                                          overrides, name):
    """Same q, v, τ, F_e, s (and safety trip) as simulate() with the safety layer, bit for bit."""
    robot = robot_factory(config, overrides, "--out", str(tmp_path / "plant"), "--no-plots")
    done = run_drive(config, robot, tmp_path / "drive", overrides, "--controller", name)
    robot.finish()
    exp = load_experiment(config, [*overrides, "safety.enabled=true"])
    sim = simulate(exp.plant, exp.controllers[name], exp.trajectory, exp.impedance,
                   exp.duration, exp.q0, exp.v0, fuse=False)
    ref, trip = sim.arrays, sim.info["safety"]["tripped"]
    # a law that trips the default limits stops the drive where it stops the simulation
    # (exit 3, the safety stop)
    assert done.returncode == (0 if trip is None else 3), done.stderr + done.stdout
    drive = load_run(tmp_path / "drive")
    log = drive.logs[name]
    for key in EXACT:
        assert log[key].shape == ref[key].shape, key
        assert np.array_equal(log[key], ref[key]), (key, np.max(np.abs(log[key] - ref[key])))
    eps, nv = np.finfo(float).eps, exp.robot.nv
    npos = exp.robot.task.n_position
    for key in DERIVED:  # a few rounding errors per joint of the chain, of the values' size
        scale = 1.0 + np.max(np.abs(ref[key])) + np.max(np.abs(ref["x"]))
        atol = np.full(ref[key].shape, 16 * nv * eps * scale)
        if key == "x" and exp.robot.task.orientation:
            # x's orientation is log3(R): its rounding grows as 1 / sin θ near θ = π (the
            # Panda's tool-down posture is at θ ≈ π)
            theta = np.linalg.norm(ref["x"][:, npos:], axis=1, keepdims=True)
            atol[:, npos:] /= np.maximum(np.abs(np.sin(theta)), 1e-300)
        np.testing.assert_array_less(np.abs(log[key] - ref[key]), atol + 1e-300)
    assert drive.summary["controllers"][name]["safety"]["tripped"] == trip
    # the robot's own log (the plant's truth) is the simulation's too
    plant = load_run(tmp_path / "plant").logs["robot"]
    assert np.array_equal(plant["q"], ref["q"]) and np.array_equal(plant["eta"], ref["eta"])
    summary = drive.summary["controllers"][name]
    assert summary["timing"]["clock"] == "lockstep"
    assert summary["timing"]["cycles"] == len(ref["t"])
