"""Fixtures of the fuzz suite shared by its modules (the plain names are in ``cases.py``)."""

from __future__ import annotations

import numpy as np
import pytest

from rtdic.experiments import load_experiment
from tests.fuzz.cases import SHORT
from tests.helpers import CONFIGS


@pytest.fixture(scope="package")
def warm_kernels(two_link_robot):
    """Compile (or load from the cache) the kernels the cases call, outside their budgets.

    After an install or an edit of a law, the first call of each kernel compiles it for tens of
    seconds; the budgets are for the calls themselves.
    """
    two_link_robot.cartesian_model(np.array([0.3, 0.9]), np.zeros(2))
    for base in ("paper_contact", "paper_free"):
        load_experiment(CONFIGS / f"{base}.yaml", SHORT).run()
