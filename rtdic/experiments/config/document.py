"""YAML experiment files: parsing, bounds of the document, ``--set`` overrides, paths.

Each section is then read with :class:`~rtdic.experiments.config.reader.Section` against the schema
(:mod:`rtdic.experiments.config.schema`): an unknown key is an error naming the closest valid key, a
wrong type or vector length names the key path (``controllers[tdic].gamma1``). Paths resolve
relative to the config file. ``--set`` overrides (``controllers.proposed.period=0.001``) are
applied to the raw document before validation.

The result is a fully resolved document (every default made explicit), which is what a run
writes to ``summary.json``.
"""

from __future__ import annotations

import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from rtdic.errors import MAX_SHOWN, ConfigError, shown
from rtdic.experiments.config.reader import type_name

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
            raise ConfigError("--set", f"cannot parse value of {shown(path)}: {e}") from e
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
        raise ConfigError(where, f"cannot set a key inside a {type_name(node)}")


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
