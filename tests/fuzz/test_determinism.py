"""The fuzz generators depend on their seed only: the same id gives the same case."""

from __future__ import annotations

import random

from tests.fuzz.call_mutations import hostile_call
from tests.fuzz.config_mutations import config_case
from tests.fuzz.urdf_mutations import urdf_case
from tests.helpers import TWO_LINK_URDF, input_samples


def test_fuzz_cases_are_deterministic():
    """The generators depend on their seed only: the same id gives the same case."""
    assert config_case("config-5", "paper_contact") == config_case("config-5", "paper_contact")
    assert urdf_case("urdf-5", TWO_LINK_URDF.read_text()) == \
        urdf_case("urdf-5", TWO_LINK_URDF.read_text())
    a = hostile_call(random.Random("x"), 3, input_samples(4)[3])
    b = hostile_call(random.Random("x"), 3, input_samples(4)[3])
    assert a[1:] == b[1:]
