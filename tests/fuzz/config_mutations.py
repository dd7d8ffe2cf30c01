"""Fuzzed config files: mutations of the parsed document, of its YAML text and overrides.

:func:`config_case` gives the bytes of one case from its id alone (seeded); :func:`run_candidate`
a mildly mutated two-link document that should still run.
"""

from __future__ import annotations

import copy
import json
import random
import re
from typing import Any

import yaml

from rtdic.errors import shown
from rtdic.experiments.config.schema import SECTIONS
from tests.fuzz.cases import hostile, near_miss, plausible
from tests.helpers import CONFIGS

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
