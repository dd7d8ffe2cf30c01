"""Junk between valid controller calls is refused (typed) or converted; it changes nothing.

The edits of a call are in ``call_mutations.py``.
"""

from __future__ import annotations

import random

import numpy as np
import pytest

from rtdic.errors import shown
from tests.fuzz.call_mutations import RESET_EDITS, as_clean, hostile_call, read_only, strided
from tests.fuzz.cases import ACCEPT, CALL_BUDGET, N_CALL_CASES, REJECT, assert_finite, outcome
from tests.helpers import KINDS, input_samples, make_controller


@pytest.fixture(scope="module")
def warm_layouts(two_link_robot):
    """Compile the kernels' specializations for the array layouts the cases use, once."""
    inputs = input_samples(6)
    for kind in KINDS:
        for layout in (strided, read_only):
            ctrl = make_controller(kind, two_link_robot)
            ctrl.reset(inputs[0][1], inputs[0][2])
            for t, q, v, f, ref in inputs:
                ctrl.step(t, q, layout(v), f, ref)
    return two_link_robot


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("i", range(N_CALL_CASES), ids=[f"call-{i}" for i in range(N_CALL_CASES)])
def test_fuzzed_controller_calls_are_refused_or_valid(warm_layouts, kind, i):
    """Junk between valid samples is refused (typed) or converted; it changes nothing else.

    The torques of every accepted call are finite, and bit-identical to those of a clean
    controller fed the same accepted calls as float64 arrays.
    """
    robot, case = warm_layouts, f"{kind}-call-{i}"
    rng = random.Random(case)
    inputs = input_samples(rng.randint(3, 12))
    ctrl = make_controller(kind, robot)
    ctrl.reset(inputs[0][1], inputs[0][2])
    accepted: list[tuple[tuple, np.ndarray]] = []

    def call(args):
        return outcome(lambda: ctrl.step(*args), CALL_BUDGET, f"{case} t={shown(args[0])}")

    for k, sample in enumerate(inputs):
        done = False
        for _ in range(rng.choice((0, 1, 1, 2, 3))):
            args, verdict, what = hostile_call(rng, k, sample)
            tau, err = call(args)
            where = f"{case} sample {k}: {what}"
            assert not (verdict == REJECT and err is None), f"{where}: accepted"
            assert not (verdict == ACCEPT and err is not None), f"{where}: refused: {err}"
            if err is None:
                assert isinstance(tau, np.ndarray) and tau.shape == (2,), where
                assert_finite(where, tau=tau)
                accepted.append((as_clean(args), tau))
                done = True
                break
        if rng.random() < 0.1:
            name, edit, _ = rng.choice(RESET_EDITS)
            bad = edit(np.asarray(sample[1]), rng)
            # reset(q, v) checks v when given: None is "not given" (check_state), not junk
            args = (bad, sample[2]) if bad is None or rng.random() < 0.5 else (sample[1], bad)
            _, err = outcome(lambda a=args: ctrl.reset(*a), CALL_BUDGET, case)
            assert err is not None, f"{case} sample {k}: reset with {name} accepted"
        if not done:
            tau, err = call(sample)
            assert err is None, f"{case} sample {k}: a valid call refused after junk: {err}"
            assert_finite(f"{case} sample {k}", tau=tau)
            accepted.append((sample, tau))
    clean = make_controller(kind, robot)
    clean.reset(inputs[0][1], inputs[0][2])
    for n, (args, tau) in enumerate(accepted):
        np.testing.assert_array_equal(tau, clean.step(*args), err_msg=f"{case} sample {n}")
