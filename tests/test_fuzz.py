"""Seeded fuzzing of configs, URDFs, the controller API and run folders.

Every case ends in a typed :class:`~rtdic.errors.RtdicError` with a bounded message, within its
time budget, or in a valid result (finite arrays): never another exception, a hang or a silent
NaN. The cases are generated from their own seeds (the test id: ``config-17`` draws from
``random.Random("config-17")``), so a failure reproduces by running that one id, and the files a
case wrote stay in pytest's temporary folder.
"""

from __future__ import annotations

import codecs
import copy
import datetime
import json
import random
import re
import shutil
import signal
import time
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

import rtdic
from rtdic.errors import RtdicError, shown
from rtdic.experiments import Experiment, load_experiment, load_run
from rtdic.experiments.config.schema import SECTIONS
from rtdic.model.examples import EXAMPLE_DEFAULTS
from tests.conftest import CONFIGS, TWO_LINK_URDF
from tests.controllers.test_inputs import KINDS, PERIOD, make, samples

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


# ----------------------------------------------------------------------------- config documents
BASES = ("paper_contact", "paper_free", "panda_wall", "ur5_wall")
BASE_TEXT = {name: (CONFIGS / f"{name}.yaml").read_text() for name in BASES}

_SECTION_KEYS = {
    "trajectory": ("type", "offset", "amplitude", "omega", "phase", "value", "relative",
                   "orientation"),
    "environment": ("type", "stiffness", "damping", "unilateral", "direction", "location",
                    "normal"),
    "location": ("type", "offset", "amplitude", "omega", "phase", "value", "relative"),
    "disturbance": ("type", "amplitude", "omega", "phase"),
    "controller": ("name", "type", "period", "delay", "m_bar", "gamma1", "gamma2", "estimator",
                   "sta", "nullspace", "backend"),
}
ROBOT_KEYS, PLANT_KEYS = SECTIONS["robot"].names(), SECTIONS["plant"].names()
KNOWN_PATHS: list[tuple[Any, ...]] = [
    ("name",), ("description",), ("duration",), ("metrics", "steady_from"),
    *(("robot", k) for k in ROBOT_KEYS), ("initial", "q"), ("initial", "v"),
    *(("plant", k) for k in PLANT_KEYS),
    *(("plant", "payload", k) for k in ("mass", "link", "xyz")),
    *(("trajectory", k) for k in _SECTION_KEYS["trajectory"]), ("trajectory", "orientation", "rpy"),
    *(("environment", k) for k in _SECTION_KEYS["environment"]),
    *(("environment", "location", k) for k in _SECTION_KEYS["location"]),
    *(("disturbance", k) for k in _SECTION_KEYS["disturbance"]),
    *(("impedance", k) for k in ("M_m", "D_m", "K_m")),
    *(("controllers", "*", k) for k in _SECTION_KEYS["controller"]),
    *(("controllers", "*", "estimator", k) for k in ("type", "cutoff_hz")),
    *(("controllers", "*", "sta", k) for k in ("gamma01", "gamma02", "gamma11", "gamma12",
                                               "epsilon")),
    *(("controllers", "*", "nullspace", k) for k in ("stiffness", "damping", "posture")),
]
"""Every key the schema knows (``*``: a random controller), present in the bases or not."""


def base_doc(base: str) -> dict[str, Any]:
    """The parsed base config, without shared (aliased) nodes."""
    return json.loads(json.dumps(yaml.safe_load(BASE_TEXT[base])))


def dump(doc: object) -> str:
    """YAML text of a document (NaN as ``.nan``, big integers as digits)."""
    return yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=4096)


def node_paths(node: object, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """The path (keys and indices) of every node below ``node``."""
    out: list[tuple[Any, ...]] = []
    items = node.items() if isinstance(node, dict) else (
        enumerate(node) if isinstance(node, list) else ())
    for key, child in items:
        out.append((*prefix, key))
        out.extend(node_paths(child, (*prefix, key)))
    return out


def get(doc: Any, path: tuple[Any, ...]) -> Any:
    for key in path:
        doc = doc[key]
    return doc


def set_path(doc: dict[str, Any], path: tuple[Any, ...], value: object, rng: random.Random) -> str:
    """Set ``path`` (creating mappings on the way; ``*`` a random list item) to ``value``."""
    node: Any = doc
    done: list[str] = []
    for i, key in enumerate(path):
        last = i == len(path) - 1
        if key == "*":
            if not isinstance(node, list) or not node:
                return "skip: no controller list"
            key = rng.randrange(len(node))
        elif not isinstance(node, dict):
            return f"skip: {'.'.join(done)} is not a mapping"
        done.append(str(key))
        if last:
            node[key] = value
        else:
            if not isinstance(node[key] if isinstance(node, list) else node.get(key),
                              dict | list):
                node[key] = {} if path[i + 1] != "*" else [{}]
            node = node[key]
    return f"set {'.'.join(done)} = {shown(value)}"


def _parent(doc: dict[str, Any], path: tuple[Any, ...]) -> Any:
    return get(doc, path[:-1])


def m_delete(doc: dict[str, Any], rng: random.Random) -> str:
    path = rng.choice(node_paths(doc))
    parent = _parent(doc, path)
    del parent[path[-1]]
    return f"delete {path}"


def m_hostile(doc: dict[str, Any], rng: random.Random) -> str:
    path = rng.choice(node_paths(doc))
    value = hostile(rng)
    _parent(doc, path)[path[-1]] = value
    return f"set {path} = {shown(value)}"


def m_known(doc: dict[str, Any], rng: random.Random) -> str:
    value = hostile(rng) if rng.random() < 0.5 else plausible(rng)
    return set_path(doc, rng.choice(KNOWN_PATHS), value, rng)


def m_rename(doc: dict[str, Any], rng: random.Random) -> str:
    paths = [p for p in node_paths(doc) if isinstance(p[-1], str)]
    path = rng.choice(paths)
    parent = _parent(doc, path)
    new = near_miss(path[-1], rng)
    items = [(new if k == path[-1] else k, v) for k, v in parent.items()]
    if new in parent and new != path[-1]:
        return f"skip: {new!r} exists"
    parent.clear()
    parent.update(items)
    return f"rename {path} to {new!r}"


def m_duplicate_controller(doc: dict[str, Any], rng: random.Random) -> str:
    ctrls = doc.get("controllers")
    if not isinstance(ctrls, list) or not ctrls:
        return "skip: no controller list"
    c = copy.deepcopy(rng.choice(ctrls))
    renamed = rng.random() < 0.5 and isinstance(c, dict)
    if renamed:
        c["name"] = f"{c.get('name', 'c')}-copy"
    ctrls.insert(rng.randint(0, len(ctrls)), c)
    return f"duplicate a controller (renamed: {renamed})"


def m_swap(doc: dict[str, Any], rng: random.Random) -> str:
    paths = node_paths(doc)
    for _ in range(20):
        a, b = rng.choice(paths), rng.choice(paths)
        if a[: len(b)] != b and b[: len(a)] != a:
            pa, pb = _parent(doc, a), _parent(doc, b)
            pa[a[-1]], pb[b[-1]] = pb[b[-1]], pa[a[-1]]
            return f"swap {a} and {b}"
    return "skip: no swap"


def m_swap_sections(doc: dict[str, Any], rng: random.Random) -> str:
    keys = list(doc)
    a, b = rng.sample(keys, 2)
    doc[a], doc[b] = doc[b], doc[a]
    return f"swap sections {a} and {b}"


def m_unknown_key(doc: dict[str, Any], rng: random.Random) -> str:
    dicts = [()] + [p for p in node_paths(doc) if isinstance(get(doc, p), dict)]
    path = rng.choice(dicts)
    key = near_miss(rng.choice(KNOWN_PATHS)[-1], rng)
    get(doc, path)[key] = plausible(rng)
    return f"add {path}.{key}"


def m_scale(doc: dict[str, Any], rng: random.Random, protected: tuple[str, ...] = ()) -> str:
    paths = [p for p in node_paths(doc)
             if isinstance(get(doc, p), int | float) and not isinstance(get(doc, p), bool)
             and not any(str(k) in protected for k in p)]
    if not paths:
        return "skip: no number"
    path = rng.choice(paths)
    old = get(doc, path)
    r = rng.random()
    new = -old if r < 0.2 else (0 if r < 0.3 else old * 10 ** rng.uniform(-4, 4))
    _parent(doc, path)[path[-1]] = new
    return f"scale {path}: {old!r} -> {new!r}"


DOC_MUTATIONS = (m_delete, m_hostile, m_hostile, m_known, m_known, m_known, m_rename,
                 m_duplicate_controller, m_swap, m_swap_sections, m_unknown_key, m_scale)

RAW_TOKENS = (
    "1:30", "0x10", "0o17", "0b101", "1_000", "1e309", "-.inf", ".NaN", "~", "null", "yes", "on",
    "2001-12-14", "2001-12-14T21:59:43.10-05:00", "!!binary AAAA", "!!binary @@", "!!set {a, b}",
    "!!omap [a: 1]", "!!pairs [a: 1]", "!!python/object/apply:os.system [echo]", "!!float 1",
    "!!float abc", "!!int 1.5", "!!int 0x", "!!timestamp x", "!!bool maybe", "!!null x",
    "!!map [1]", "!!seq {a: 1}", "!!str", "*nope", "&x 1", "{a: 1", "[1, 2", "'open", '"\\x"',
    "|\n  text", ">-", "? a", "@x", "`x", "%TAG", "1" * 5000, "1" + "0" * 400, "1e-400",
    "-" + "9" * 4300, "[" * 100, "{" * 100 + "}" * 100, "&a [*a]", "!<tag:yaml.org,2002:int> z",
    "!local 1", "<<: {}", "\u00e9", "'\\u0000'", '"\\0"', "0.0005 # comment", "[]", "{}",
)
"""Unquoted YAML that replaces a value in the text: tags, YAML 1.1 numbers, open brackets, ..."""

_VALUE_LINE = re.compile(rb"^(\s*(?:- )?[A-Za-z_]\w*:[ \t]+)([^#\n]*)", re.M)


def t_truncate(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    n = rng.randrange(len(data))
    return data[:n], f"truncate at byte {n}"


def t_bytes(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    n = rng.randrange(len(data))
    junk = rng.randbytes(rng.randint(1, 8))
    return data[:n] + junk + data[n:], f"insert {junk!r} at byte {n}"


def t_chars(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    n = rng.randrange(len(data))
    chars = ":-[]{}&*!|>'\"%@`#,?\t\n \\\u00e9"
    junk = "".join(rng.choice(chars) for _ in range(rng.randint(1, 4)))
    return data[:n] + junk.encode() + data[n:], f"insert {junk!r} at byte {n}"


def _lines(data: bytes) -> list[bytes]:
    return data.split(b"\n")


def t_tab(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    lines = _lines(data)
    i = rng.randrange(len(lines))
    lines[i] = b"\t" + lines[i] if rng.random() < 0.5 else lines[i].replace(b" ", b"\t", 1)
    return b"\n".join(lines), f"tab in line {i + 1}"


def t_dup_line(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    lines = _lines(data)
    i = rng.randrange(len(lines))
    lines.insert(i, lines[i])
    return b"\n".join(lines), f"duplicate line {i + 1}"


def t_indent(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    lines = _lines(data)
    i = rng.randrange(len(lines))
    n = rng.randint(1, 4)
    lines[i] = b" " * n + lines[i] if rng.random() < 0.5 else lines[i][n:]
    return b"\n".join(lines), f"indent line {i + 1} by {n}"


def t_drop_line(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    lines = _lines(data)
    i = rng.randrange(len(lines))
    del lines[i]
    return b"\n".join(lines), f"delete line {i + 1}"


def t_token(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    matches = list(_VALUE_LINE.finditer(data))
    if not matches:
        return t_chars(data, rng)
    m = rng.choice(matches)
    token = rng.choice(RAW_TOKENS)
    # a space after the token: a comment that follows stays a comment
    return data[: m.start(2)] + token.encode() + b" " + data[m.end(2):], \
        f"value of {m.group(1).strip()!r} -> {shown(token)}"


def t_encoding(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    text = data.decode("utf-8", "replace") + "# caf\u00e9\n"
    enc = rng.choice(("latin-1", "utf-16", "utf-32", "cp500", "utf-8-sig", "utf-16-be"))
    return text.encode(enc), f"encode as {enc}"


def t_documents(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    extra = rng.choice((b"---\nname: two\n", b"...\n", b"--- !!map\n", b"%YAML 1.1\n---\n"))
    return (extra + data if rng.random() < 0.5 else data + b"\n" + extra), f"add {extra!r}"


TEXT_MUTATIONS = (t_truncate, t_bytes, t_chars, t_tab, t_dup_line, t_indent, t_drop_line,
                  t_token, t_token, t_token, t_encoding, t_documents)

OVERRIDES = (
    "duration=1:30", "controllers.9.period=1", "controllers.*.period=[", "a..b=1", "=1",
    "robot.urdf.x=1", "controllers.nope.delay=0", "controllers.-1.sta=.nan", "name", "x" * 300,
    "controllers.*.m_bar=" + "[" * 100, "plant.payload.mass=1e309", "initial.q.0=1",
    "controllers.0.name=../x", "duration=" + "9" * 5000,
)


def config_case(case: str, base: str) -> tuple[bytes, list[str], list[str]]:
    """The fuzzed file of ``case``: bytes, what was done, overrides."""
    rng = random.Random(case)
    steps: list[str] = []
    mode = rng.random()
    if mode < 0.65:  # mutate the document, then (sometimes) its dumped text
        doc = base_doc(base)
        for _ in range(rng.choice((1, 1, 2, 3))):
            steps.append(rng.choice(DOC_MUTATIONS)(doc, rng))
        data = dump(doc).encode()
    else:  # mutate the original text (comments, anchors and aliases included)
        data = BASE_TEXT[base].encode()
    if mode >= 0.45:
        for _ in range(rng.choice((1, 1, 2))):
            data, step = rng.choice(TEXT_MUTATIONS)(data, rng)
            steps.append(step)
    overrides = [rng.choice(OVERRIDES)] if rng.random() < 0.1 else []
    return data, steps, overrides


def config_base(i: int) -> str:
    """Mostly the two-link configs; 1 in 10 cases each for the Panda and the UR5."""
    return {3: "panda_wall", 7: "ur5_wall"}.get(i % 10, BASES[i % 2])


SHORT = ["duration=0.05", "metrics.steady_from=0.0"]


@pytest.fixture(scope="module")
def warm_kernels(two_link_robot):
    """Compile (or load from the cache) the kernels the cases call, outside their budgets.

    After an install or an edit of a law, the first call of each kernel compiles it for tens of
    seconds; the budgets are for the calls themselves.
    """
    two_link_robot.cartesian_model(np.array([0.3, 0.9]), np.zeros(2))
    for base in ("paper_contact", "paper_free"):
        load_experiment(CONFIGS / f"{base}.yaml", SHORT).run()


@pytest.fixture(scope="module")
def config_dir(tmp_path_factory, warm_kernels):
    """A folder with the repository's layout, so that the configs' relative paths resolve."""
    root = tmp_path_factory.mktemp("fuzz-configs")
    (root / "configs").mkdir()
    (root / "robots" / "two_link").mkdir(parents=True)
    shutil.copy(TWO_LINK_URDF, root / "robots" / "two_link" / "two_link.urdf")
    return root / "configs"


def check_experiment(exp: object, case: str) -> None:
    """A loaded experiment is complete and finite, and ``rtdic check``'s TDE check works."""
    assert isinstance(exp, Experiment), f"{case}: load_experiment returned {type(exp)}"
    assert exp.controllers, case
    assert_finite(case, duration=exp.duration, q0=exp.q0, v0=exp.v0, steady_from=exp.steady_from)
    tde, _ = outcome(lambda: exp.tde_check(n_samples=4), CONFIG_BUDGET, f"{case} tde_check")
    for name, rep in (tde or {}).items():
        assert_finite(f"{case} tde_check {name}", max_omega=rep["max_omega"],
                      max_rho=rep["max_rho"], eigen=rep["M_x_eigenvalue_range"])


@pytest.mark.parametrize("i", range(N_CONFIGS), ids=[f"config-{i}" for i in range(N_CONFIGS)])
def test_fuzzed_config_loads_or_is_a_typed_error(config_dir, i):
    """A mutated config (keys, values, types, raw text) loads, or raises an RtdicError quickly."""
    case, base = f"config-{i}", config_base(i)
    data, steps, overrides = config_case(case, base)
    path = config_dir / f"{case}.yaml"
    path.write_bytes(data)
    what = f"{case} ({base}: {'; '.join(steps)}; overrides {overrides})"
    exp, _ = outcome(lambda: load_experiment(path, overrides), CONFIG_BUDGET, what)
    if exp is not None:
        check_experiment(exp, what)


NUMBER_KEYS = ("duration", "dt", "omega", "period", "delay", "stiffness")


@pytest.mark.parametrize("j", range(len(RAW_TOKENS) + len(HOSTILE)),
                         ids=[f"config-token-{j}" for j in range(len(RAW_TOKENS) + len(HOSTILE))])
def test_hostile_scalar_in_a_number_key_is_a_typed_error(config_dir, j):
    """Every raw token and every hostile value, in turn, as the value of a number key."""
    key = NUMBER_KEYS[j % len(NUMBER_KEYS)]
    if j < len(RAW_TOKENS):
        value = RAW_TOKENS[j]
    else:  # a hostile value as YAML dumps it
        value = dump({key: HOSTILE[j - len(RAW_TOKENS)]}).split(":", 1)[1].strip()
    text, n = re.subn(rf"^(\s*(?:- )?{key}:)[ \t]+[^#\n]*", lambda m: f"{m.group(1)} {value} ",
                      BASE_TEXT["paper_contact"], count=1, flags=re.M)
    assert n == 1, key
    case = f"config-token-{j} ({key}: {shown(value)})"
    path = config_dir / f"config-token-{j}.yaml"
    path.write_text(text)
    exp, _ = outcome(lambda: load_experiment(path), CONFIG_BUDGET, case)
    if exp is not None:
        check_experiment(exp, case)


RUN_PROTECTED = ("duration", "dt", "period", "delay", "metrics", "name", "controllers")


def run_candidate(case: str) -> tuple[dict[str, Any], list[str]]:
    """A two-link config with one or two mild mutations, shortened to 0.05 s."""
    rng = random.Random(case)
    doc = base_doc(BASES[rng.randrange(2)])
    steps = []
    for _ in range(rng.choice((1, 2))):
        r = rng.random()
        if r < 0.5:
            steps.append(m_scale(doc, rng, RUN_PROTECTED))
        else:
            path = rng.choice([p for p in KNOWN_PATHS if not set(map(str, p)) & {
                "duration", "dt", "period", "delay", "metrics", "name", "backend"}])
            value = plausible(rng) if r < 0.85 else hostile(rng)
            steps.append(set_path(doc, path, value, rng))
    doc["duration"] = 0.05
    doc.pop("metrics", None)
    return doc, steps


@pytest.mark.parametrize("i", range(N_CONFIG_RUNS),
                         ids=[f"config-run-{i}" for i in range(N_CONFIG_RUNS)])
def test_fuzzed_config_runs_finite_or_diverged(config_dir, tmp_path, i):
    """A mutated config that loads runs 0.05 s: finite logs, or a log that says it diverged."""
    for attempt in range(60):  # the first candidate of this seed that loads
        case = f"config-run-{i}-{attempt}"
        doc, steps = run_candidate(case)
        path = config_dir / f"{case}.yaml"
        path.write_text(dump(doc))
        what = f"{case} ({'; '.join(steps)})"
        exp, _ = outcome(lambda p=path: load_experiment(p), CONFIG_BUDGET, what)
        if exp is not None and exp.duration / exp.plant.settings.dt <= 2000:
            break
    else:
        pytest.fail(f"config-run-{i}: no candidate loads")
    check_experiment(exp, what)
    res, _ = outcome(exp.run, RUN_BUDGET, f"{what} run")
    if res is None:
        return
    for name, log in res.logs.items():
        if log.diverged:
            assert log.reason, f"{what}: {name} diverged without a reason"
            continue
        for key, a in log.arrays.items():
            if np.asarray(a).dtype.kind == "f":
                assert np.all(np.isfinite(a)), f"{what}: {name} logged non-finite {key}"
    json.dumps(res.summary(), allow_nan=False)
    out, _ = outcome(lambda: res.save(tmp_path / "run", figures=False), RUN_BUDGET, what)
    back, _ = outcome(lambda: load_run(out), RUN_FOLDER_BUDGET, f"{what} load_run")
    assert back is not None and set(back.logs) == set(res.logs), what


# ----------------------------------------------------------------------------- URDFs
UR5_POSTURE = np.array(EXAMPLE_DEFAULTS["ur5"].posture)

ATTR_VALUES = (
    "nan", "inf", "-inf", "1e309", "-1", "0", "", "1 2", "a", "0 0 1e-300", "1e-300 0 0",
    "x" * 5000, "1 2 3 4", "0 0 0", "1e300 1e300 1e300", "-0", "0x10", "1,2,3", " 1  2   3 ",
    "+1e+3 2 3", "\t", "\u00e9", "nan nan nan", "1e-320 0 0", "1e200", "-1e200 0 0", "  ",
    "0 0 1", "1 0 0", "joint1", "link1", "tip", "base_link", "revolute", "fixed",
)
JOINT_TYPES = ("floating", "planar", "fixed", "prismatic", "continuous", "revolute", "",
               "REVOLUTE", "revolute ", "spherical", "ball", "x" * 300)


def _parents(root: ET.Element) -> dict[ET.Element, ET.Element]:
    return {c: p for p in root.iter() for c in p}


def _named(root: ET.Element, tag: str) -> list[ET.Element]:
    return [e for e in root if e.tag == tag]


def _names(root: ET.Element, tag: str) -> list[str]:
    return [e.get("name", "") for e in _named(root, tag)]


def x_delete_element(root: ET.Element, rng: random.Random) -> str:
    parents = _parents(root)
    el = rng.choice(list(parents))
    parents[el].remove(el)
    return f"delete <{el.tag} {el.attrib}>"


def _attributes(root: ET.Element) -> list[tuple[ET.Element, str]]:
    return [(e, k) for e in root.iter() for k in e.attrib]


def x_delete_attribute(root: ET.Element, rng: random.Random) -> str:
    el, key = rng.choice(_attributes(root))
    del el.attrib[key]
    return f"delete {key} of <{el.tag}>"


def x_attribute(root: ET.Element, rng: random.Random) -> str:
    el, key = rng.choice(_attributes(root))
    el.set(key, rng.choice(ATTR_VALUES))
    return f"<{el.tag}> {key}={shown(el.get(key))}"


def x_joint_type(root: ET.Element, rng: random.Random) -> str:
    joint = rng.choice(_named(root, "joint"))
    joint.set("type", rng.choice(JOINT_TYPES))
    return f"joint {joint.get('name')} type={shown(joint.get('type'))}"


def x_mimic(root: ET.Element, rng: random.Random) -> str:
    joint = rng.choice(_named(root, "joint"))
    attrs = {"joint": rng.choice([*_names(root, "joint"), "nope", ""])}
    for key in ("multiplier", "offset"):
        if rng.random() < 0.6:
            attrs[key] = rng.choice(("1", "-1", "0", "nan", "1e300", "a"))
    ET.SubElement(joint, "mimic", attrs)
    return f"mimic in {joint.get('name')}: {attrs}"


def x_duplicate(root: ET.Element, rng: random.Random) -> str:
    el = rng.choice(_named(root, "link") + _named(root, "joint"))
    root.insert(rng.randint(0, len(root)), copy.deepcopy(el))
    return f"duplicate <{el.tag} {el.get('name')}>"


def _link_elements(parent: str, child: str, name: str, kind: str) -> ET.Element:
    joint = ET.Element("joint", {"name": name, "type": kind})
    ET.SubElement(joint, "parent", {"link": parent})
    ET.SubElement(joint, "child", {"link": child})
    ET.SubElement(joint, "origin", {"xyz": "0.1 0 0", "rpy": "0 0 0"})
    ET.SubElement(joint, "axis", {"xyz": "0 0 1"})
    ET.SubElement(joint, "limit", {"lower": "-1", "upper": "1", "effort": "1", "velocity": "1"})
    return joint


def x_cycle(root: ET.Element, rng: random.Random) -> str:
    links = _names(root, "link")
    joints = _named(root, "joint")
    r = rng.random()
    if r < 0.4:  # a second parent for a link: a loop
        a, b = rng.choice(links), rng.choice(links)
        root.append(_link_elements(a, b, "loop", rng.choice(("revolute", "fixed"))))
        return f"joint loop {a} -> {b}"
    joint = rng.choice(joints)
    tag = "parent" if r < 0.7 else "child"
    ref = joint.find(tag)
    if ref is None:
        return "skip: no parent/child"
    ref.set("link", rng.choice(links))
    return f"{joint.get('name')} {tag} -> {ref.get('link')}"


def x_rename_link(root: ET.Element, rng: random.Random) -> str:
    link = rng.choice(_named(root, "link"))
    old = link.get("name", "")
    link.set("name", near_miss(old, rng))
    return f"rename link {old} -> {link.get('name')}"


def x_chain(root: ET.Element, rng: random.Random) -> str:
    n = rng.choice((5, 60, 400, 1001, 5000))
    kind = rng.choice(("fixed", "revolute", "continuous", "prismatic"))
    parent = rng.choice(_names(root, "link"))
    for k in range(n):
        child = f"extra{k}"
        root.append(ET.Element("link", {"name": child}))
        inertial = ET.SubElement(root[-1], "inertial")
        ET.SubElement(inertial, "mass", {"value": "0.1"})
        ET.SubElement(inertial, "inertia", {"ixx": "1e-3", "iyy": "1e-3", "izz": "1e-3",
                                            "ixy": "0", "ixz": "0", "iyz": "0"})
        root.append(_link_elements(parent, child, f"extra_joint{k}", kind))
        parent = child
    return f"chain of {n} {kind} joints"


def x_foreign(root: ET.Element, rng: random.Random) -> str:
    target = rng.choice(list(root.iter()))
    tag = rng.choice(("robot", "link", "joint", "inertial", "gazebo", "transmission", "xacro:if",
                      "{urn:x}link", "mass", "origin"))
    ET.SubElement(target, tag, {"name": rng.choice(("", "tip", "joint1", "n"))})
    return f"add <{tag}> inside <{target.tag}>"


def x_root(root: ET.Element, rng: random.Random) -> str:
    r = rng.random()
    if r < 0.3:
        root.tag = rng.choice(("robt", "{urn:x}robot", "ROBOT", "sdf"))
        return f"root tag {root.tag}"
    if r < 0.6:
        for child in list(root):
            root.remove(child)
        return "empty robot"
    inertia = [e for e in root.iter() if e.tag == "inertia"]
    if not inertia:
        return "skip: no inertia"
    el = rng.choice(inertia)
    el.attrib.update(ixx="1", iyy="1", izz="3", ixy="0", ixz="0", iyz="0")
    return "inertia violating the triangle inequality"


XML_MUTATIONS = (x_delete_element, x_delete_attribute, x_attribute, x_attribute, x_joint_type,
                 x_joint_type, x_mimic, x_duplicate, x_cycle, x_rename_link, x_chain, x_foreign,
                 x_root)

ENTITIES = (
    '<!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]>',
    '<!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">'
    '<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;"><!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;">'
    '<!ENTITY e "&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;"><!ENTITY f "&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;">]>',
    '<!DOCTYPE robot [<!ENTITY n "tip">]>',
    '<!DOCTYPE robot SYSTEM "http://127.0.0.1:9/robot.dtd">',
)


def b_truncate(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    return t_truncate(data, rng)


def b_insert(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    if rng.random() < 0.5:
        return t_bytes(data, rng)
    n = rng.randrange(len(data))
    junk = rng.choice((b"\x00", b"<", b"&", b"&nope;", b"]]>", b"<![CDATA[", b"<?pi x?>",
                       b"<!--", b"\xef\xbb\xbf", b"\xff\xfe", b"&#0;", b"&#x110000;"))
    return data[:n] + junk + data[n:], f"insert {junk!r} at byte {n}"


def b_encoding(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    text = data.decode("utf-8", "replace").replace("<robot", "<!-- caf\u00e9 --><robot", 1)
    declared = rng.choice(("latin-1", "utf-16", "utf-8", "ascii", "cp500", "utf-32", "bogus-enc",
                           "UTF-16LE", "x" * 100, "utf-7"))
    actual = rng.choice(("utf-8", "latin-1", "utf-16", "utf-32", "cp500", declared))
    prolog = f'<?xml version="1.0" encoding="{declared}"?>\n' if rng.random() < 0.8 else ""
    try:
        out = (prolog + text).encode(actual)
    except (LookupError, UnicodeError):
        out = (prolog + text).encode("utf-8")
        actual = "utf-8"
    if rng.random() < 0.2:
        out = codecs.BOM_UTF8 + out
    return out, f"declared {shown(declared)}, written as {actual}"


def b_doctype(data: bytes, rng: random.Random) -> tuple[bytes, str]:
    decl = rng.choice(ENTITIES)
    text = data.decode("utf-8", "replace")
    use = rng.choice(("&x;", "&f;", "&n;", ""))
    text = text.replace('name="two_link"', f'name="{use}"').replace('name="ur5"', f'name="{use}"')
    return (decl + "\n" + text).encode(), f"doctype {shown(decl)} using {use!r}"


BYTE_MUTATIONS = (b_truncate, b_insert, b_insert, b_encoding, b_encoding, b_doctype)


def urdf_case(case: str, text: str) -> tuple[bytes, list[str]]:
    """The fuzzed URDF bytes of ``case`` and what was done."""
    rng = random.Random(case)
    steps = []
    mode = rng.random()
    if mode < 0.8:
        root = ET.fromstring(text)
        for _ in range(rng.choice((1, 1, 2, 3))):
            steps.append(rng.choice(XML_MUTATIONS)(root, rng))
        data = ET.tostring(root, encoding="unicode").encode()
    else:
        data = text.encode()
    if mode >= 0.6:
        for _ in range(rng.choice((1, 1, 2))):
            data, step = rng.choice(BYTE_MUTATIONS)(data, rng)
            steps.append(step)
    return data, steps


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


# ----------------------------------------------------------------------------- controller API
REJECT, ACCEPT, EITHER = "reject", "accept", "either"


def _at(a: np.ndarray, rng: random.Random, value: float) -> np.ndarray:
    b = np.array(a, dtype=float)
    b[rng.randrange(b.size)] = value
    return b


def _strided(a: np.ndarray) -> np.ndarray:
    b = np.zeros(2 * a.size)
    b[::2] = a
    return b[::2]


def _read_only(a: np.ndarray) -> np.ndarray:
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
    ("non-contiguous", lambda a, r: _strided(a), ACCEPT),
    ("read-only", lambda a, r: _read_only(a), ACCEPT),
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


@pytest.fixture(scope="module")
def warm_layouts(two_link_robot):
    """Compile the kernels' specializations for the array layouts the cases use, once."""
    inputs = samples(6)
    for kind in KINDS:
        for layout in (_strided, _read_only):
            ctrl = make(kind, two_link_robot)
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
    inputs = samples(rng.randint(3, 12))
    ctrl = make(kind, robot)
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
    clean = make(kind, robot)
    clean.reset(inputs[0][1], inputs[0][2])
    for n, (args, tau) in enumerate(accepted):
        np.testing.assert_array_equal(tau, clean.step(*args), err_msg=f"{case} sample {n}")


# ----------------------------------------------------------------------------- run folders
@pytest.fixture(scope="module")
def saved_run(tmp_path_factory):
    """A real 0.05 s run of the paper's contact study, saved without figures."""
    exp = load_experiment(CONFIGS / "paper_contact.yaml", SHORT)
    return exp.run().save(tmp_path_factory.mktemp("fuzz-run") / "run", figures=False)


def _npz(folder: Path) -> Path:
    return next(folder.glob("*/log.npz"))


def _write_npy(folder: Path, header: bytes) -> None:
    """A log.npz whose one member is an .npy file with the given header."""
    with zipfile.ZipFile(_npz(folder), "w") as z:
        z.writestr("t.npy", header + b"\0" * 64)


def _npy_header(descr: str, shape: str) -> bytes:
    text = f"{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}".encode()
    text += b" " * (63 - (len(text) + 10) % 64) + b"\n"
    return b"\x93NUMPY\x01\x00" + len(text).to_bytes(2, "little") + text


def _corrupt_bytes(rng: random.Random, folder: Path) -> str:
    f = _npz(folder)
    data = bytearray(f.read_bytes())
    for _ in range(rng.randint(1, 8)):
        data[rng.randrange(len(data))] = rng.randrange(256)
    f.write_bytes(bytes(data))
    return "flip bytes of a log.npz"


def _truncate(rng: random.Random, folder: Path) -> str:
    f = _npz(folder)
    data = f.read_bytes()
    n = rng.randrange(len(data))
    f.write_bytes(data[:n])
    return f"truncate a log.npz at {n} of {len(data)} bytes"


def _summary(text: str | bytes) -> Callable[[random.Random, Path], str]:
    def edit(rng: random.Random, folder: Path) -> str:
        f = folder / "summary.json"
        f.write_bytes(text if isinstance(text, bytes) else text.encode())
        return f"summary.json = {shown(text)}"
    return edit


def _controllers(value: object) -> Callable[[random.Random, Path], str]:
    def edit(rng: random.Random, folder: Path) -> str:
        f = folder / "summary.json"
        doc = json.loads(f.read_text())
        doc["controllers"] = value
        f.write_text(json.dumps(doc))
        return f"summary controllers = {shown(value)}"
    return edit


def _fs(action: Callable[[Path], object], what: str) -> Callable[[random.Random, Path], str]:
    def edit(rng: random.Random, folder: Path) -> str:
        action(folder)
        return what
    return edit


def _replace_by_dir(p: Path) -> None:
    if p.is_dir():
        shutil.rmtree(p)
    else:
        p.unlink()
    p.mkdir()


RUN_FOLDER_EDITS: list[tuple[str, Callable[[random.Random, Path], str], str]] = [
    *((f"truncate-npz-{n}", _truncate, REJECT) for n in range(4)),
    *((f"flip-npz-{n}", _corrupt_bytes, EITHER) for n in range(4)),
    ("delete-npz", _fs(lambda d: _npz(d).unlink(), "delete a log.npz"), REJECT),
    ("npz-is-dir", _fs(lambda d: _replace_by_dir(_npz(d)), "log.npz a folder"), REJECT),
    ("npz-empty", _fs(lambda d: _npz(d).write_bytes(b""), "empty log.npz"), REJECT),
    ("npz-junk-member", _fs(lambda d: _write_npy(d, b"junk"), "npz member junk"), REJECT),
    ("npz-huge-shape", _fs(lambda d: _write_npy(d, _npy_header("<f8", "(10**15,)")),
                           "npz member of shape 1e15"), REJECT),
    ("npz-object", _fs(lambda d: _write_npy(d, _npy_header("|O", "(3,)")),
                       "npz member of object dtype"), REJECT),
    ("npz-bad-descr", _fs(lambda d: _write_npy(d, _npy_header("<q9", "(3,)")),
                          "npz member of an unknown dtype"), REJECT),
    ("npz-bad-header", _fs(lambda d: _write_npy(d, b"\x93NUMPY\x01\x00\x10\x00{'descr': <f8}\n"),
                           "npz member header not a dict"), REJECT),
    ("remove-controller", _fs(lambda d: shutil.rmtree(_npz(d).parent), "remove a controller"),
     REJECT),
    ("controller-is-file", _fs(lambda d: (shutil.rmtree(p := _npz(d).parent), p.write_text("x")),
                               "a controller folder is a file"), REJECT),
    ("summary-missing", _fs(lambda d: (d / "summary.json").unlink(), "delete summary.json"),
     REJECT),
    ("summary-is-dir", _fs(lambda d: _replace_by_dir(d / "summary.json"), "summary.json a folder"),
     REJECT),
    ("summary-loop", _fs(lambda d: ((d / "summary.json").unlink(),
                                    (d / "summary.json").symlink_to(d / "summary.json")),
                         "summary.json a symlink loop"), REJECT),
    ("summary-empty", _summary(""), REJECT),
    ("summary-brace", _summary("{"), REJECT),
    ("summary-not-utf8", _summary(b"\xff\xfe{\x00}"), REJECT),
    ("summary-random", lambda r, d: _summary(r.randbytes(64))(r, d), REJECT),
    ("summary-list", _summary("[1, 2]"), EITHER),
    ("summary-null", _summary("null"), EITHER),
    ("summary-number", _summary("1e999"), EITHER),
    ("summary-string", _summary('"run"'), EITHER),
    ("summary-deep", _summary("[" * 100_000 + "]" * 100_000), EITHER),
    ("summary-nan", _summary('{"controllers": {}, "x": NaN}'), EITHER),
    ("controllers-number", _controllers(5), EITHER),
    ("controllers-list", _controllers(["proposed", 1, None]), EITHER),
    ("controllers-null", _controllers(None), EITHER),
    ("controllers-traversal", _controllers({"../../../../etc": {}}), REJECT),
    ("controllers-empty-name", _controllers({"": {}}), REJECT),
    ("controllers-nul", _controllers({"a\x00b": {}}), REJECT),
    ("controllers-long", _controllers({"x" * 5000: {}}), REJECT),
    ("extra-files", _fs(lambda d: ((d / "notes.txt").write_text("x"), (d / "extra").mkdir()),
                        "extra files"), ACCEPT),
    ("summary-extra-key", _fs(lambda d: (d / "summary.json").write_text(json.dumps(
        {**json.loads((d / "summary.json").read_text()), "zz": [1]})), "an extra summary key"),
     ACCEPT),
]


@pytest.mark.parametrize(("edit", "verdict"), [e[1:] for e in RUN_FOLDER_EDITS],
                         ids=[f"run-folder-{e[0]}" for e in RUN_FOLDER_EDITS])
def test_damaged_run_folder_is_a_typed_error(saved_run, tmp_path, request, edit, verdict):
    """load_run on a damaged run folder raises an RtdicError (or reads a harmless change)."""
    case = request.node.callspec.id
    folder = tmp_path / "run"
    shutil.copytree(saved_run, folder)
    what = f"{case} ({edit(random.Random(case), folder)})"
    run, err = outcome(lambda: load_run(folder), RUN_FOLDER_BUDGET, what)
    assert not (verdict == REJECT and err is None), f"{what}: read without an error"
    assert not (verdict == ACCEPT and err is not None), f"{what}: refused: {err}"
    if run is not None:
        for name, arrays in run.logs.items():
            for key, a in arrays.items():
                if a.dtype.kind == "f":
                    assert np.all(np.isfinite(a)), f"{what}: {name}/{key} is not finite"


def test_fuzz_cases_are_deterministic():
    """The generators depend on their seed only: the same id gives the same case."""
    assert config_case("config-5", "paper_contact") == config_case("config-5", "paper_contact")
    assert urdf_case("urdf-5", TWO_LINK_URDF.read_text()) == \
        urdf_case("urdf-5", TWO_LINK_URDF.read_text())
    a = hostile_call(random.Random("x"), 3, samples(4)[3])
    b = hostile_call(random.Random("x"), 3, samples(4)[3])
    assert a[1:] == b[1:]
