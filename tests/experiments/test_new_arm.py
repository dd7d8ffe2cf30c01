"""A new arm in one try: the key reference's minimal experiment on arms no shipped config uses.

Written from ``docs/config.md`` alone: its minimal experiment (:data:`MINIMAL_EXAMPLE`, a UR10
against a plane wall with ``m_bar: auto``, ``sta.gains: auto`` and the impedance from a
bandwidth) and, by ``--set`` overrides of the keys that page lists, the same study on a Kinova
Jaco 2, a Unitree Z1 and a UR3 given by URDF path with ``package_dirs``. Each passes
``rtdic check`` (exit 0) and the proposed law tracks the ideal impedance response with the robot
zoo's bounds (``tests/model/test_zoo.py``): no divergence; final position error < 10 µm and
orientation error < 0.2 mrad; largest over the run < 2 mm and 50 mrad. The shipped configs use
the two-link arm, the UR5 and the Panda only. An xArm7 given by path is refused in one message
that says why (its URDF joint damping is too stiff for RK4 at 0.5 ms) and what to change.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from example_robot_data.robots_loader import getModelPath

from rtdic.cli import main
from rtdic.experiments.config.reference import MINIMAL_EXAMPLE, render_reference
from rtdic.experiments.experiment import load_experiment
from tests.helpers import CONFIGS

FINAL_POS_M, FINAL_ROT_RAD = 10e-6, 0.2e-3
MAX_POS_M, MAX_ROT_RAD = 2e-3, 50e-3
DURATION_S = 2.0

_UR3 = "ur_description/urdf/ur3_robot.urdf"
UR3 = Path(getModelPath(_UR3)) / _UR3  # the installed example-robot-data's file
SHARE = UR3.parents[3]  # where its package:// mesh paths resolve
XARM7 = SHARE / "robots" / "xarm_description" / "urdf" / "xarm7.urdf"

#: The arm and the overrides of the minimal experiment that bring it in.
ARMS = {
    "ur10": [],
    "kinova": ["robot.example=kinova", "initial.q=auto"],
    "z1": ["robot.example=z1", "initial.q=auto"],
    "ur3_urdf": [f"robot={{urdf: {UR3}, ee_frame: tool0, package_dirs: [{SHARE}]}}"],
}


@pytest.fixture(scope="module")
def minimal_file(tmp_path_factory):
    """The reference's minimal experiment, written to a file as a user would copy it."""
    path = tmp_path_factory.mktemp("new_arm") / "arm.yaml"
    path.write_text(MINIMAL_EXAMPLE, encoding="utf-8")
    return path


def test_minimal_example_is_the_one_the_reference_shows():
    """``docs/config.md`` shows exactly the file this test runs; no shipped config uses its arms."""
    assert MINIMAL_EXAMPLE.rstrip("\n") in render_reference()
    shipped = " ".join(p.read_text() for p in CONFIGS.glob("*.yaml"))
    for arm in ("ur10", "kinova", "z1", "ur3", "xarm"):
        assert arm not in shipped
    assert yaml.safe_load(MINIMAL_EXAMPLE)["controllers"][0]["m_bar"] == "auto"


@pytest.mark.parametrize("arm", list(ARMS))
def test_new_arm_passes_check_and_tracks(arm, minimal_file, capsys):
    """``rtdic check`` passes and the proposed law tracks the ideal impedance (zoo bounds)."""
    overrides = [*ARMS[arm], f"duration={DURATION_S}"]
    argv = ["check", str(minimal_file)]
    for o in overrides:
        argv += ["--set", o]
    assert main(argv) == 0, capsys.readouterr().err
    assert "the TDE converges" in capsys.readouterr().out
    exp = load_experiment(minimal_file, overrides)
    log = exp.run(["proposed"]).logs["proposed"]
    assert not log.diverged, log.reason
    a = log.arrays
    dev = a["e"] - a["e_ideal"]  # x − x_ideal, rotations as log3 (no 2π wrap)
    pos, rot = np.linalg.norm(dev[:, :3], axis=1), np.linalg.norm(dev[:, 3:], axis=1)
    assert pos[-1] < FINAL_POS_M and rot[-1] < FINAL_ROT_RAD, (pos[-1], rot[-1])
    assert pos.max() < MAX_POS_M and rot.max() < MAX_ROT_RAD, (pos.max(), rot.max())
    assert np.mean(a["F_e"][-100:, 2]) > 1.0  # it presses the wall


def test_stiff_urdf_damping_is_refused_with_the_step_that_would_work(minimal_file, capsys):
    """xArm7's URDF damping is not silently dropped: ``check`` names it and the fix."""
    argv = ["check", str(minimal_file), "--set",
            f"robot={{urdf: {XARM7}, ee_frame: link_eef, package_dirs: [{SHARE}]}}",
            "--set", "initial.q=[0.0, -0.4, 0.0, 0.9, 0.0, 1.3, 0.0]"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "plant.joint_friction: " in err and "joint friction is too stiff" in err
    assert "Use plant.dt <= " in err and "plant.joint_friction: none" in err
