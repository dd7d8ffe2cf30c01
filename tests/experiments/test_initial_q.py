"""``initial.q`` as one angle per joint for arms with continuous joints (Kinova: nq 9, nv 6)."""

from __future__ import annotations

import copy
import re

import numpy as np
import pinocchio as pin
import pytest
import yaml

import rtdic
from rtdic.cli import main
from rtdic.errors import ConfigError
from rtdic.experiments import load_experiment
from tests.helpers import CONFIGS


@pytest.fixture(scope="module")
def kinova_doc():
    """The UR5 wall study with the Kinova Jaco 2 (three continuous joints) in its place."""
    doc = yaml.safe_load((CONFIGS / "ur5_wall.yaml").read_text())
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


def test_initial_q_outside_the_joint_limits_is_an_error_or_a_note(capsys):
    """Issue 20 item 11: q0 = [42, 42] (limits ±6.2832) is refused; allowed, it is a note."""
    config = CONFIGS / "paper_contact.yaml"
    with pytest.raises(ConfigError, match=re.escape(
            "initial.q: initial.q[0] = 42 is outside [-6.2832, 6.2832], the limits of joint "
            "'joint1'; initial.q[1] = 42 is outside")):
        load_experiment(config, ["initial.q=[42, 42]"])
    exp = load_experiment(config, ["initial.q=[42, 1.0]", "initial.allow_outside_limits=true"])
    assert ("initial.q[0] = 42 is outside [-6.2832, 6.2832], the limits of joint 'joint1' "
            "(allowed by initial.allow_outside_limits)") in exp.notes
    load_experiment(config, ["initial.q=[6.2832, -6.2832]"])  # on the limits: inside
    assert main(["check", str(config), "--set", "initial.q=[42, 42]"]) == 2
    assert main(["check", str(config), "--set", "initial.q=[42, 42]",
                 "--allow-outside-limits"]) == 0
    assert "NOTE initial.q[1] = 42 is outside" in capsys.readouterr().out
