"""``initial.q`` as one angle per joint for arms with continuous joints (Kinova: nq 9, nv 6)."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

import rtdic

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def kinova_doc():
    """The UR5 wall study with the Kinova Jaco 2 (three continuous joints) in its place."""
    doc = yaml.safe_load((ROOT / "configs" / "ur5_wall.yaml").read_text())
    doc["robot"] = {"example": "kinova", "task": "pose"}
    doc["controllers"] = [{"name": "tdic", "type": "tdic", "period": 0.001, "m_bar": "auto"}]
    doc["environment"] = {"type": "none"}
    doc["plant"].pop("payload", None)
    doc["plant"].pop("mass_scale", None)
    return doc


def _load(tmp_path, doc):
    path = tmp_path / "kinova.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return rtdic.load_experiment(path)


def test_angles_per_joint_are_converted(tmp_path, kinova_doc):
    """Six angles give Pinocchio's nine-value configuration, cos/sin for continuous joints."""
    robot = rtdic.Robot.from_example("kinova", task="pose")
    assert (robot.nq, robot.nv) == (9, 6)
    angles = [0.1, 2.9, 1.3, -2.1, 1.4, 1.3]
    doc = copy.deepcopy(kinova_doc)
    doc["initial"] = {"q": angles, "v": "zero"}
    exp = _load(tmp_path, doc)
    expected = pin.integrate(robot.model, pin.neutral(robot.model), np.array(angles))
    np.testing.assert_allclose(exp.q0, expected, atol=1e-15)
    np.testing.assert_allclose(pin.difference(robot.model, pin.neutral(robot.model), exp.q0),
                               angles, atol=1e-12)


def test_wrong_length_names_both_accepted_lengths_and_the_joints(tmp_path, kinova_doc):
    """Seven values: the error names 6 (angles) and 9 (configuration) and the joints."""
    doc = copy.deepcopy(kinova_doc)
    doc["initial"] = {"q": [0.0] * 7, "v": "zero"}
    with pytest.raises(rtdic.ConfigError, match=r"^initial\.q: must have 6 entries \(one angle "
                       r"or position per joint: j2s6s200_joint_1, .*\) or 9 \(Pinocchio's "
                       r"configuration, cos and sin for each continuous joint\), got 7$"):
        _load(tmp_path, doc)
