"""Fuzzed controller calls: valid samples with one to three arguments replaced by junk.

Each edit says what the controller must do with it (:data:`~tests.fuzz.cases.REJECT`, ``ACCEPT``
or ``EITHER``); :func:`hostile_call` draws one call from a seeded ``random.Random``.
"""

from __future__ import annotations

import random
from collections.abc import Callable
from typing import Any

import numpy as np

import rtdic
from rtdic.errors import shown
from tests.fuzz.cases import ACCEPT, EITHER, INF, NAN, REJECT
from tests.helpers import PERIOD


# ----------------------------------------------------------------------------- controller API
def _at(a: np.ndarray, rng: random.Random, value: float) -> np.ndarray:
    b = np.array(a, dtype=float)
    b[rng.randrange(b.size)] = value
    return b


def strided(a: np.ndarray) -> np.ndarray:
    b = np.zeros(2 * a.size)
    b[::2] = a
    return b[::2]


def read_only(a: np.ndarray) -> np.ndarray:
    b = np.array(a, dtype=float)
    b.flags.writeable = False
    return b


ARRAY_EDITS: list[tuple[str, Callable[[np.ndarray, random.Random], object], str]] = [
    ("nan entry", lambda a, r: _at(a, r, NAN), REJECT),
    ("inf entry", lambda a, r: _at(a, r, r.choice((INF, -INF))), REJECT),
    ("1e300 entry", lambda a, r: _at(a, r, r.choice((1e300, -1e101))), REJECT),
    ("wrong length", lambda a, r: np.zeros(r.choice((0, 1, 3, 7))), REJECT),
    ("2-D", lambda a, r: r.choice((a[None], a[:, None], np.stack([a, a]))), REJECT),
    ("scalar", lambda a, r: r.choice((float(a[0]), np.float64(a[0]), np.array(a[0]), 1)), REJECT),
    ("None", lambda a, r: None, REJECT),
    ("string", lambda a, r: r.choice(("ab", ["1", "2"], b"\x00\x01", np.array(["1", "2"]))),
     REJECT),
    ("complex", lambda a, r: r.choice((a + 0j, a + 1j, [complex(x) for x in a])), REJECT),
    ("object", lambda a, r: r.choice((np.array(list(a), dtype=object), np.array([a[0], None]))),
     REJECT),
    ("bool", lambda a, r: r.choice((a > 0, [True, False])), REJECT),
    ("ragged", lambda a, r: [float(a[0]), [float(a[1])]], REJECT),
    ("mapping/set/range", lambda a, r: r.choice(({0: a[0], 1: a[1]}, {1.0, 2.0}, range(2))),
     REJECT),
    ("list with None/nan", lambda a, r: r.choice(([a[0], None], [NAN, a[1]])), REJECT),
    ("datetime", lambda a, r: np.array(["2001-01-01", "2001-01-02"], dtype="datetime64[D]"),
     REJECT),
    ("list", lambda a, r: r.choice((list(a), tuple(a), [np.float32(x) for x in a])), ACCEPT),
    ("float32/16", lambda a, r: a.astype(r.choice((np.float32, np.float16))), ACCEPT),
    ("int", lambda a, r: r.choice((np.round(a).astype(np.int64), np.round(a).astype(np.int32),
                                   [int(round(x)) for x in a])), ACCEPT),
    ("longdouble", lambda a, r: a.astype(np.longdouble), ACCEPT),
    # q[1] = 0 stretches the arm out: the impedance law's model is singular there
    ("tiny", lambda a, r: _at(a, r, r.choice((5e-324, -0.0))), EITHER),
    ("large", lambda a, r: _at(a, r, r.choice((1e50, -1e99, 1e100))), EITHER),
]
LAYOUT_EDITS: list[tuple[str, Callable[[np.ndarray, random.Random], object], str]] = [
    ("non-contiguous", lambda a, r: strided(a), ACCEPT),
    ("read-only", lambda a, r: read_only(a), ACCEPT),
]
"""Only on ``v``: each new array layout makes numba compile a specialization (warmed up once)."""


def time_edits(k: int) -> list[tuple[str, Callable[[float, random.Random], object], str]]:
    """Edits of ``t`` at sample ``k`` (the first sample defines the grid: any finite t is on it)."""
    edits = [
        ("t nan/inf", lambda t, r: r.choice((NAN, INF, -INF)), REJECT),
        ("t string/None", lambda t, r: r.choice((str(t), None, b"0", "nan")), REJECT),
        ("t container", lambda t, r: r.choice(([t], (t,), np.array([t]), np.array(t))), REJECT),
        ("t complex/bool", lambda t, r: r.choice((complex(t), True, False)), REJECT),
        ("t np.float64", lambda t, r: np.float64(t), ACCEPT),
        ("t float32", lambda t, r: np.float32(t), EITHER),
    ]
    if k == 0:
        edits.append(("t int 0", lambda t, r: r.choice((0, np.int64(0), np.uint8(0))), ACCEPT))
    else:
        edits += [
            ("t off grid", lambda t, r: t + r.choice((0.3, -0.3, 0.5, 1.0, -1.0, 2.0)) * PERIOD,
             REJECT),
            ("t int", lambda t, r: int(t), REJECT),
            ("t within tolerance", lambda t, r: t + r.choice((1e-13, -1e-13)), ACCEPT),
        ]
    return edits


REF_EDITS: list[tuple[str, Callable[[rtdic.Reference, random.Random], object], str]] = [
    ("ref None/tuple/list", lambda ref, r: r.choice((None, tuple(ref), list(ref), dict(
        ref._asdict()), ref.x)), REJECT),
    ("ref short", lambda ref, r: rtdic.Reference(ref.x, ref.xdot, None), REJECT),
    ("ref foreign tuple", lambda ref, r: type("Reference", (tuple,), {})(ref), REJECT),
    ("ref rotation junk", lambda ref, r: ref._replace(rotation=r.choice(("junk", np.eye(2), 1))),
     EITHER),
]

FIELDS = ("q", "v", "f_e", "ref.x", "ref.xdot", "ref.xddot")


def hostile_call(rng: random.Random, k: int, sample: tuple) -> tuple[tuple, str, str]:
    """A call ``(t, q, v, f_e, ref)`` with one to three arguments replaced; verdict; description."""
    t, q, v, f, ref = sample
    args: dict[str, Any] = {"t": t, "q": q, "v": v, "f_e": f, "ref.x": ref.x,
                            "ref.xdot": ref.xdot, "ref.xddot": ref.xddot}
    verdicts, whats = [], []
    targets = rng.sample(("t", *FIELDS, "ref"), rng.choice((1, 1, 1, 2, 3)))
    whole_ref: object = args  # a sentinel: no whole-ref edit
    for target in sorted(targets, key=lambda s: s == "ref"):  # whole-ref edits last
        if target == "t":
            name, edit, verdict = rng.choice(time_edits(k))
            args["t"] = edit(t, rng)
        elif target == "ref":
            name, edit, verdict = rng.choice(REF_EDITS)
            whole_ref = edit(rtdic.Reference(args["ref.x"], args["ref.xdot"], args["ref.xddot"]),
                             rng)
        else:
            pool = ARRAY_EDITS + (LAYOUT_EDITS if target == "v" else [])
            name, edit, verdict = rng.choice(pool)
            args[target] = edit(np.asarray(args[target]), rng)
        verdicts.append(verdict)
        whats.append(f"{target}: {name} {shown(args.get(target, whole_ref))}")
    ref_out = whole_ref if whole_ref is not args else rtdic.Reference(
        args["ref.x"], args["ref.xdot"], args["ref.xddot"])
    verdict = REJECT if REJECT in verdicts else (EITHER if EITHER in verdicts else ACCEPT)
    return (args["t"], args["q"], args["v"], args["f_e"], ref_out), verdict, "; ".join(whats)


def as_clean(call: tuple) -> tuple:
    """An accepted call as a clean controller receives it: float64 arrays, a float t."""
    t, q, v, f, ref = call
    return (float(t), *(np.array(a, dtype=float) for a in (q, v, f)),
            rtdic.Reference(*(np.array(a, dtype=float) for a in ref[:3])))


RESET_EDITS = [e for e in ARRAY_EDITS if e[0] in (
    "nan entry", "inf entry", "wrong length", "2-D", "None", "string", "complex", "object")]
