"""Fuzzed URDFs (two-link arm and UR5) load, or are a typed error; a loaded model is finite.

The mutations are in ``urdf_mutations.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import rtdic
from rtdic.model.examples import EXAMPLE_DEFAULTS
from tests.fuzz.cases import N_URDFS, URDF_BUDGET, assert_finite, outcome
from tests.fuzz.urdf_mutations import urdf_case
from tests.helpers import TWO_LINK_URDF

UR5_POSTURE = np.array(EXAMPLE_DEFAULTS["ur5"].posture)


@pytest.fixture(scope="module")
def ur5_files(warm_kernels):
    """The UR5 URDF of example-robot-data: path and model folder (found as rtdic finds them)."""
    from example_robot_data.robots_loader import ROBOTS

    from rtdic.model.examples import example_files

    path, model_path, _ = example_files(ROBOTS["ur5"])
    return Path(path), model_path


def load_fuzzed_robot(path: Path, ur5: bool, model_path: str | None) -> rtdic.Robot:
    if ur5:
        return rtdic.Robot.from_urdf(path, "tool0", "pose", package_dirs=[model_path],
                                     q_neutral=UR5_POSTURE)
    return rtdic.Robot.from_urdf(path, "tip", ["x", "y"], gravity=[0, -9.8, 0])


@pytest.mark.parametrize("i", range(N_URDFS), ids=[f"urdf-{i}" for i in range(N_URDFS)])
def test_fuzzed_urdf_loads_or_is_a_typed_error(ur5_files, tmp_path, i):
    """A mutated URDF (tree, attributes, joints, encoding, bytes) loads or raises an RtdicError."""
    case, ur5 = f"urdf-{i}", i % 6 == 5
    source = ur5_files[0] if ur5 else TWO_LINK_URDF
    data, steps = urdf_case(case, source.read_text())
    path = tmp_path / f"{case}.urdf"
    path.write_bytes(data)
    what = f"{case} ({'ur5' if ur5 else 'two_link'}: {'; '.join(steps)})"
    robot, _ = outcome(lambda: load_fuzzed_robot(path, ur5, ur5_files[1]), URDF_BUDGET, what)
    if robot is None:
        return
    assert isinstance(robot, rtdic.Robot), what
    assert_finite(what, q_neutral=robot.q_neutral)
    postures = [robot.q_neutral]
    if not ur5 and robot.nq == 2:  # the two-link arm's q_neutral (zeros) is stretched out
        postures.append(np.array([0.3, 0.9]))
    for q in postures:
        model, _ = outcome(lambda q=q: robot.cartesian_model(q, np.zeros(robot.nv)),
                           URDF_BUDGET, f"{what} cartesian_model at {q}")
        if model is not None:
            assert_finite(what, **{k: getattr(model, k) for k in (
                "x", "xdot", "J", "Jdot", "M_x", "C_x", "g_x", "c_x", "J_bar", "M", "C", "g",
                "condition")})
