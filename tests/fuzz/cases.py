"""What every fuzz case shares: its outcome's classification, budgets, hostile values.

Every case ends in a typed :class:`~rtdic.errors.RtdicError` with a bounded message, within its
time budget, or in a valid result (finite arrays): never another exception, a hang or a silent
NaN (:func:`outcome`). The cases are generated from their own seeds (the test id: ``config-17``
draws from ``random.Random("config-17")``), so a failure reproduces by running that one id, and
the files a case wrote stay in pytest's temporary folder.
"""

from __future__ import annotations

import copy
import datetime
import random
import signal
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from rtdic.errors import RtdicError, shown

MAX_MESSAGE = 2000
"""Longest error message a case accepts [characters]."""

CONFIG_BUDGET = 10.0
URDF_BUDGET = 5.0
CALL_BUDGET = 1.0
RUN_BUDGET = 20.0
RUN_FOLDER_BUDGET = 5.0
"""Seconds one call may take: loading a config, a URDF, one controller call, a run, load_run."""

N_CONFIGS, N_CONFIG_RUNS, N_URDFS, N_CALL_CASES = 150, 6, 120, 100

NAN, INF = float("nan"), float("inf")

REJECT, ACCEPT, EITHER = "reject", "accept", "either"
"""What a case expects of a call: an RtdicError, a valid result, or either."""

SHORT = ["duration=0.05", "metrics.steady_from=0.0"]
"""Overrides that shorten a study to 0.05 s (the warm-up runs and the saved run)."""


# ----------------------------------------------------------------------------- classification
class Hang(BaseException):
    """Raised by the alarm of :func:`outcome` in a call that does not return."""


def outcome(call: Callable[[], Any], budget: float, case: str) -> tuple[Any, RtdicError | None]:
    """``(value, None)`` or ``(None, error)``: what ``call()`` returned or the RtdicError it raised.

    Fails the case for any other exception (chained, with its traceback), for a call longer than
    ``budget`` seconds (an alarm stops one that hangs, at three times the budget) and for an
    error message of :data:`MAX_MESSAGE` characters or more.
    """
    def alarm(signum, frame):
        raise Hang

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, 3 * budget)
    start = time.perf_counter()
    value, error = None, None
    try:
        value = call()
    except RtdicError as e:
        error = e
    except Hang:
        pytest.fail(f"{case}: no answer within {3 * budget:g} s (a hang)")
    except Exception as e:
        raise AssertionError(
            f"{case}: raw {type(e).__module__}.{type(e).__name__} instead of an RtdicError: "
            f"{shown(str(e))}"
        ) from e
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    elapsed = time.perf_counter() - start
    assert elapsed < budget, f"{case}: took {elapsed:.2f} s (budget {budget:g} s)"
    if error is not None:
        assert len(str(error)) < MAX_MESSAGE, f"{case}: message of {len(str(error))} characters"
    return value, error


def assert_finite(case: str, **arrays: object) -> None:
    """Every array (or number) given is finite."""
    for name, a in arrays.items():
        assert np.all(np.isfinite(np.asarray(a, dtype=float))), f"{case}: {name} is not finite"


# ----------------------------------------------------------------------------- values
HOSTILE = [
    None, True, False, -1, 0, 1e300, -1e300, NAN, INF, -INF, 2**70, -(2**63), 10**400, 5e-324,
    -0.0, "", "x" * 5000, "../../etc", "/dev/null", "/", "~", "\u00e9", "\u202e\x00", "1+2j",
    "1:30", "0x10", "1e309", "nan", ".inf", "true", "null", "auto", "initial", [], [[]], {},
    {"a": 1}, [None], [[1.0, 2.0], [3.0]], [[[[[1]]]]], datetime.date(2001, 12, 14),
    b"\x00\xff",
]
"""Values set into a config (YAML-dumped: ``nan`` is written ``.nan``, 10**400 as its digits)."""

WORDS = (
    "auto", "zero", "initial", "tip", "link1", "link2", "base_link", "universe", "joint1",
    "joint2", "tip_joint", "tool0", "panda_hand", "wrist_3_link", "pose", "position", "x", "z",
    "rk4", "euler", "semi_implicit_euler", "python", "compiled", "cosine", "constant", "none",
    "spring_wall", "plane_wall", "sine", "rtdic", "tdic", "impedance", "velocity_difference",
    "position_difference", "ur5", "panda",
)
"""Strings a config uses somewhere: valid in one place, wrong in most others."""


def hostile(rng: random.Random) -> Any:
    """A hostile value: from :data:`HOSTILE`, a random list, or deep nesting."""
    r = rng.random()
    if r < 0.15:
        return [rng.choice(HOSTILE[:14] + [rng.uniform(-2, 2)]) for _ in range(rng.randint(0, 9))]
    if r < 0.2:
        deep: Any = [1.0]
        for _ in range(rng.randint(2, 70)):
            deep = [deep]
        return deep
    if r < 0.22:
        return [rng.random() for _ in range(10_000)]
    return copy.deepcopy(rng.choice(HOSTILE))


def plausible(rng: random.Random) -> Any:
    """A well-typed value of any magnitude: numbers, vectors, words, booleans, small sections."""
    r = rng.random()
    scale = rng.choice((0.0, 1e-12, 1e-3, 0.05, 0.5, 1.0, 2.0, 10.0, 1e3, 1e8, 1e99, 1e200))
    scale *= rng.choice((1, 1, -1))
    if r < 0.3:
        return scale
    if r < 0.55:
        return [scale * rng.random() for _ in range(rng.choice((1, 2, 2, 3, 6, 7)))]
    if r < 0.65:
        return rng.randint(-3, 10)
    if r < 0.8:
        return rng.choice(WORDS)
    if r < 0.9:
        return rng.choice((True, False))
    return {"type": rng.choice(("cosine", "constant", "none", "sine", "velocity_difference"))}


def near_miss(key: object, rng: random.Random) -> str:
    """A misspelling of ``key``."""
    k = str(key)
    edits = (
        lambda s: s[:-1], lambda s: s + "s", lambda s: s.upper(), lambda s: s.replace("_", ""),
        lambda s: s[1:] + s[:1], lambda s: " " + s, lambda s: s.capitalize(),
        lambda s: s + "_", lambda s: s.replace("a", "\u0430"),  # Cyrillic a
    )
    out = rng.choice(edits)(k)
    return out if out != k else k + "x"
