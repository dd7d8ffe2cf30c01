"""YAML experiment files: strict reading into plain, validated sections.

Every section is read with :class:`Section`, which knows the keys it accepts; an unknown key is
an error naming the closest valid key, a wrong type or vector length names the key path
(``controllers[1].gamma1``). Paths resolve relative to the config file. ``--set`` overrides
(``controllers.proposed.period=0.001``) are applied to the raw document before validation.

The result is a fully resolved document (:attr:`ExperimentConfig.resolved`: every default made
explicit), which is what a run writes to ``summary.json``.
"""

from __future__ import annotations

import difflib
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from rtdic.errors import MAX_SHOWN, ConfigError, shown

_MISSING = object()


#: Bounds of a document: nesting depth and anchors/aliases (an alias bomb expands them).
MAX_DEPTH = 64
MAX_ALIASES = 64


class _Loader(yaml.SafeLoader):
    """A strict SafeLoader: YAML 1.2 numbers, unique keys, bounded depth and aliases.

    ``5e-4`` reads as a float and ``1:30`` as a string (YAML 1.1 reads a string and 90); a key
    given twice, nesting deeper than :data:`MAX_DEPTH` or more than :data:`MAX_ALIASES` aliases
    are errors.
    """

    def __init__(self, stream: str):
        super().__init__(stream)
        self._depth = 0
        self._aliases = 0

    def compose_node(self, parent: Any, index: Any) -> Any:  # noqa: D102
        if self.check_event(yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise yaml.YAMLError(f"more than {MAX_ALIASES} aliases (an alias bomb?)")
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise yaml.YAMLError(f"nested deeper than {MAX_DEPTH} levels")
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:  # noqa: D102
        if not isinstance(node, yaml.MappingNode):  # "!!map [1]"
            raise yaml.YAMLError(f"a !!map tag on a {node.id} (line {node.start_mark.line + 1})")
        seen: set[object] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if isinstance(key, str | int | float | bool) and key in seen:
                mark = key_node.start_mark
                raise yaml.YAMLError(f"key {shown(key)} given twice (line {mark.line + 1})")
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


# YAML 1.2 core numbers: drop YAML 1.1's int and float resolvers (sexagesimal, 0b, _ ...)
_Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers
            if tag not in ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:int", re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$"),
    list("-+0123456789"),
)
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def load_yaml(text: str) -> Any:
    """Parse YAML text with :class:`_Loader`.

    Raises:
        yaml.YAMLError: for malformed YAML, and for a value PyYAML cannot construct (a tag
            that does not fit its value, ``!!float abc``, ``!!bool maybe``; an integer of more
            than 4300 digits), whose errors would otherwise escape as ``ValueError`` & co.
    """
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError:
        raise
    except (ValueError, TypeError, KeyError, AttributeError, OverflowError,
            RecursionError) as e:
        raise yaml.YAMLError(f"a value cannot be read: {shown(str(e))}") from None


def _type_name(value: object) -> str:
    return "null" if value is None else type(value).__name__


class Section:
    """Reader of one mapping of the document; every key must be consumed or is an error.

    Args:
        data: the mapping (``None`` reads as empty).
        path: dotted path of the mapping, for messages.
        allowed: every key this section accepts (for "did you mean").
    """

    def __init__(self, data: object, path: str, allowed: Sequence[str]):
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            raise ConfigError(path, f"must be a mapping, got {_type_name(data)} {shown(data)}")
        self.data = dict(data)
        self.path = path
        self.allowed = tuple(allowed)
        self.resolved: dict[str, Any] = {}
        for key in self.data:
            if not isinstance(key, str) or key not in self.allowed:
                near = difflib.get_close_matches(str(key), self.allowed, n=1, cutoff=0.5)
                hint = f"; did you mean {near[0]!r}?" if near else ""
                raise ConfigError(
                    self._key(str(key)),
                    f"unknown key{hint} (valid keys: {', '.join(self.allowed)})",
                )

    def _key(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def has(self, key: str) -> bool:
        """Whether ``key`` is present with a value (``key: null`` counts as absent)."""
        return self.data.get(key) is not None

    def raw(self, key: str, default: object = _MISSING) -> Any:
        """The value as written (no check); records it in :attr:`resolved`.

        An absent key or ``key: null`` takes ``default`` (an error when there is none).
        """
        if self.data.get(key) is None:
            if default is _MISSING:
                raise ConfigError(self._key(key), "is required")
            value = default
        else:
            value = self.data[key]
        self.resolved[key] = value
        return value

    def number(
        self, key: str, default: object = _MISSING, *, positive: bool = False,
        nonneg: bool = False,
    ) -> float:
        """A real number (YAML ints accepted, booleans and strings refused)."""
        value = self.raw(key, default)
        return check_number(value, self._key(key), positive=positive, nonneg=nonneg)

    def integer(
        self, key: str, default: object = _MISSING, *, minimum: int | None = None,
        maximum: int | None = None,
    ) -> int:
        """An integer, optionally within ``[minimum, maximum]``."""
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(self._key(key), f"must be an integer, got {_type_name(value)}")
        if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
            low = "" if minimum is None else f"from {minimum} "
            high = "" if maximum is None else f"to {maximum}"
            raise ConfigError(self._key(key), f"must be an integer {low}{high}, got {shown(value)}")
        return value

    def boolean(self, key: str, default: object = _MISSING) -> bool:
        """``true`` or ``false``."""
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise ConfigError(self._key(key), f"must be true or false, got {shown(value)}")
        return value

    def string(self, key: str, default: object = _MISSING, choices: Sequence[str] = ()) -> str:
        """A string, optionally one of ``choices``."""
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise ConfigError(self._key(key), f"must be a string, got {_type_name(value)}")
        if choices and value not in choices:
            near = difflib.get_close_matches(value, choices, n=1, cutoff=0.5)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise ConfigError(
                self._key(key), f"{shown(value)} is not one of {', '.join(choices)}{hint}"
            )
        return value

    def vector(
        self, key: str, n: int, default: object = _MISSING, *, positive: bool = False,
        nonneg: bool = False, per: str = "axis",
    ) -> list[float]:
        """A list of ``n`` numbers (one ``per`` axis or joint); a scalar broadcasts."""
        value = self.raw(key, default)
        out = check_vector(value, n, self._key(key), positive=positive, nonneg=nonneg, per=per)
        self.resolved[key] = out
        return out

    def matrix_or_vector(self, key: str, n: int, default: object = _MISSING) -> object:
        """A diagonal (scalar or ``n`` numbers) or an ``n×n`` nested list."""
        value = self.raw(key, default)
        if isinstance(value, list) and value and all(isinstance(r, list) for r in value):
            if len(value) != n:
                raise ConfigError(self._key(key), f"must be {n}×{n}, got {len(value)} rows")
            rows = [check_vector(r, n, f"{self._key(key)}[{i}]") for i, r in enumerate(value)]
            return rows
        return self.vector(key, n, positive=True)

    def section(self, key: str, allowed: Sequence[str], default: object = _MISSING) -> Section:
        """A nested mapping."""
        value = self.raw(key, default)
        sub = Section(value, self._key(key), allowed)
        self.resolved[key] = sub.resolved
        return sub


def check_number(
    value: object, key: str, *, positive: bool = False, nonneg: bool = False
) -> float:
    """Validate one real number for ``key``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(key, f"must be a number, got {_type_name(value)} {shown(value)}")
    try:
        value = float(value)
    except OverflowError:
        raise ConfigError(key, f"is out of range for a number: {shown(value)}") from None
    if not math.isfinite(value):
        raise ConfigError(key, f"must be finite, got {value}")
    if positive and value <= 0:
        raise ConfigError(key, f"must be > 0, got {value:g}")
    if nonneg and value < 0:
        raise ConfigError(key, f"must be >= 0, got {value:g}")
    return value


def check_vector(
    value: object, n: int, key: str, *, positive: bool = False, nonneg: bool = False,
    per: str = "axis",
) -> list[float]:
    """Validate a list of ``n`` numbers (a scalar broadcasts) for ``key``."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return [check_number(value, key, positive=positive, nonneg=nonneg)] * n
    if not isinstance(value, list | tuple):
        raise ConfigError(key, f"must be a number or a list of {n} numbers, got "
                               f"{_type_name(value)} {shown(value)}")
    if len(value) != n:
        raise ConfigError(key, f"must have {n} entries (one per {per}), got {len(value)}")
    return [
        check_number(v, f"{key}[{i}]", positive=positive, nonneg=nonneg)
        for i, v in enumerate(value)
    ]


def resolve_path(value: object, base: Path, key: str, *, folder: bool = False) -> Path:
    """A path relative to the config file's folder; must exist (as a folder if ``folder``)."""
    if not isinstance(value, str) or not value or "\0" in value:
        raise ConfigError(key, f"must be a path (a non-empty string), got {shown(value)}")
    p = Path(os.path.expanduser(value))
    if not p.is_absolute():
        p = (base / p).resolve()
    text = str(p) if len(str(p)) <= 4 * MAX_SHOWN else shown(str(p))
    try:
        exists, is_dir = p.exists(), p.is_dir()
    except OSError as e:  # a name too long for the file system
        raise ConfigError(key, f"not a usable path ({e.strerror}): {text}") from None
    if not exists:
        raise ConfigError(key, f"{'folder' if folder else 'file'} not found: {text}")
    if folder and not is_dir:
        raise ConfigError(key, f"is not a folder: {text}")
    return p


def apply_overrides(doc: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Apply ``key.path=value`` overrides (value parsed as YAML) to a raw document.

    List items are addressed by index (``controllers.0.period``), for lists of named mappings
    by name (``controllers.proposed.period``), or all at once with ``*``.

    Raises:
        ConfigError: for a malformed override or a path that does not exist.
    """
    for item in overrides:
        if "=" not in item:
            raise ConfigError("--set", f"expected key.path=value, got {shown(item)}")
        path, text = item.split("=", 1)
        try:
            value = load_yaml(text)
        except yaml.YAMLError as e:
            raise ConfigError("--set", f"cannot parse value of {path!r}: {e}") from e
        parts = [p for p in path.strip().split(".") if p]
        if not parts:
            raise ConfigError("--set", f"empty key in {shown(item)}")
        _set_path(doc, parts, value, 0)
    return doc


def _set_path(node: Any, parts: list[str], value: Any, i: int) -> None:
    """Set ``parts[i:]`` below ``node``; ``*`` addresses every item of a list."""
    part, last = parts[i], i == len(parts) - 1
    where = ".".join(parts[: i + 1])
    if isinstance(node, list):
        idxs = range(len(node)) if part == "*" else [_list_index(node, part, where)]
        for idx in idxs:
            if last:
                node[idx] = value
            else:
                _set_path(node[idx], parts, value, i + 1)
    elif isinstance(node, dict):
        if last:
            node[part] = value
            return
        if part not in node or node[part] is None:
            node[part] = {}
        _set_path(node[part], parts, value, i + 1)
    else:
        raise ConfigError(where, f"cannot set a key inside a {_type_name(node)}")


def _list_index(node: list[Any], part: str, where: str) -> int:
    if part.lstrip("-").isdigit():
        idx = int(part)
        if not -len(node) <= idx < len(node):
            raise ConfigError(where, f"index {idx} out of range (list of {len(node)})")
        return idx
    for i, item in enumerate(node):
        if isinstance(item, dict) and item.get("name") == part:
            return i
    names = [it.get("name") for it in node if isinstance(it, dict)]
    raise ConfigError(where, f"no item named {shown(part)}; items are {names}")


@dataclass(frozen=True)
class ExperimentFile:
    """A raw experiment document and where it came from.

    Attributes:
        doc: the parsed YAML (after overrides).
        path: the file.
        base: the folder relative paths resolve against.
    """

    doc: dict[str, Any]
    path: Path
    base: Path


def read_experiment_file(
    path: str | os.PathLike[str], overrides: Sequence[str] = ()
) -> ExperimentFile:
    """Parse a YAML experiment and apply overrides.

    Raises:
        ConfigError: for a missing file, invalid YAML (with its line) or a non-mapping document.
    """
    p = Path(path)
    if not p.is_file():
        raise ConfigError("", f"experiment file not found: {p}")
    try:
        text = p.read_bytes().decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError("", f"{p}: not UTF-8 text (byte {e.start}): save it as UTF-8") from e
    except OSError as e:
        raise ConfigError("", f"{p}: cannot be read: {e.strerror or e}") from e
    try:
        doc = load_yaml(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        problem = getattr(e, "problem", None) or str(e)
        raise ConfigError("", f"{p}: invalid YAML{where}: {problem[:200]}") from e
    except RecursionError as e:  # a safety net below the depth bound
        raise ConfigError("", f"{p}: invalid YAML: nested too deeply") from e
    if not isinstance(doc, dict):
        raise ConfigError("", f"{p}: the document must be a mapping of sections")
    doc = apply_overrides(doc, overrides)
    return ExperimentFile(doc=doc, path=p.resolve(), base=p.resolve().parent)
