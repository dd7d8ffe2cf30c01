"""Reading one mapping of an experiment file against its schema section.

A :class:`Section` accepts exactly the keys of its
:class:`~rtdic.experiments.config.schema.SectionSpec` (an unknown key names the closest valid
one) and reads each with the schema's type, default, bounds and choices, recording the value used in
:attr:`Section.resolved` (what ``summary.json`` shows as the resolved config).
"""

from __future__ import annotations

import copy
import difflib
import math
from collections.abc import Mapping
from typing import Any

from rtdic.errors import ConfigError, shown
from rtdic.experiments.config import schema
from rtdic.experiments.config.schema import SectionSpec

_MISSING = object()


def type_name(value: object) -> str:
    """The YAML-ish name of a value's type, for messages (``null`` for None)."""
    return "null" if value is None else type(value).__name__


class SchemaError(RuntimeError):
    """The loader read a key in a way the schema does not declare (a bug)."""


class Section:
    """Reader of one mapping of the document; every key must be consumed or is an error.

    The keys, their defaults, bounds and choices come from the section's
    :class:`~rtdic.experiments.config.schema.SectionSpec`; an accessor may pass a default only for a
    key whose schema default is :class:`~rtdic.experiments.config.schema.Computed` (known at build
    time only).

    Args:
        data: the mapping (``None`` reads as empty).
        path: dotted path of the mapping, for messages.
        spec: the section's spec, or its name in :data:`~rtdic.experiments.config.schema.SECTIONS`.
        controller_type: for a controller section, the type whose keys are accepted.
    """

    def __init__(self, data: object, path: str, spec: SectionSpec | str,
                 controller_type: str | None = None):
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            raise ConfigError(path, f"must be a mapping, got {type_name(data)} {shown(data)}")
        self.spec = schema.spec(spec) if isinstance(spec, str) else spec
        self.data = dict(data)
        self.path = path
        self.allowed = self.spec.names(controller_type)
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

    def _declared(self, key: str, kind: str) -> schema.Key:
        k = self.spec.by_name.get(key)
        if k is None or kind not in k.kinds:
            raise SchemaError(f"the loader reads {self._key(key)!r} as {kind}, which the "
                              f"schema section {self.spec.name!r} does not declare")
        return k

    def has(self, key: str) -> bool:
        """Whether ``key`` is present with a value (``key: null`` counts as absent)."""
        if key not in self.spec.by_name:
            raise SchemaError(f"{self._key(key)!r} is not in schema section {self.spec.name!r}")
        return self.data.get(key) is not None

    def raw(self, key: str, default: object = _MISSING, *, kind: str = "raw") -> Any:
        """The value as written (no check); records it in :attr:`resolved`.

        An absent key or ``key: null`` takes the schema's default (``default`` where the schema
        computes it at build time; an error when there is none).
        """
        k = self._declared(key, kind)
        if default is not _MISSING and not isinstance(k.default, schema.Computed):
            raise SchemaError(f"{self._key(key)!r}: the schema gives the default "
                              f"({k.default!r}); the loader must not pass one")
        if default is _MISSING and not isinstance(k.default, schema.Required | schema.Computed):
            default = copy.deepcopy(k.default)
        if self.data.get(key) is None:
            if default is _MISSING:
                raise ConfigError(self._key(key), "is required")
            value = default
        else:
            value = self.data[key]
        self.resolved[key] = value
        return value

    def number(self, key: str, default: object = _MISSING) -> float:
        """A real number (YAML ints accepted, booleans and strings refused)."""
        value = self.raw(key, default, kind="number")
        k = self.spec.by_name[key]
        if value is None:
            return value  # type: ignore[return-value]  # an optional key left absent
        x = check_number(value, self._key(key), positive=k.positive, nonneg=k.nonneg)
        if (k.minimum is not None and x < k.minimum) or (k.maximum is not None and x > k.maximum):
            raise ConfigError(self._key(key), f"must be from {k.minimum:g} to {k.maximum:g}, "
                                              f"got {x:g}")
        return x

    def integer(self, key: str, default: object = _MISSING) -> int:
        """An integer, within the schema's ``[minimum, maximum]``."""
        value = self.raw(key, default, kind="integer")
        k = self.spec.by_name[key]
        minimum, maximum = k.minimum, k.maximum
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(self._key(key), f"must be an integer, got {type_name(value)}")
        if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
            low = "" if minimum is None else f"from {minimum} "
            high = "" if maximum is None else f"to {maximum}"
            raise ConfigError(self._key(key), f"must be an integer {low}{high}, got {shown(value)}")
        return value

    def boolean(self, key: str, default: object = _MISSING) -> bool:
        """``true`` or ``false``."""
        value = self.raw(key, default, kind="boolean")
        if not isinstance(value, bool):
            raise ConfigError(self._key(key), f"must be true or false, got {shown(value)}")
        return value

    def string(self, key: str, default: object = _MISSING) -> str:
        """A string, one of the schema's choices where it lists them."""
        value = self.raw(key, default, kind="string")
        choices = self.spec.by_name[key].choices
        if not isinstance(value, str):
            raise ConfigError(self._key(key), f"must be a string, got {type_name(value)}")
        if choices and value not in choices:
            near = difflib.get_close_matches(value, choices, n=1, cutoff=0.5)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise ConfigError(
                self._key(key), f"{shown(value)} is not one of {', '.join(choices)}{hint}"
            )
        return value

    def vector(self, key: str, n: int, default: object = _MISSING) -> list[float]:
        """``n`` numbers, one per axis or joint as the schema says (a scalar broadcasts)."""
        value = self.raw(key, default, kind="vector")
        k = self.spec.by_name[key]
        per = "joint" if k.shape in ("joint", "configuration value") else "axis"
        out = check_vector(value, n, self._key(key), positive=k.positive, nonneg=k.nonneg,
                           per=per)
        self.resolved[key] = out
        return out

    def matrix_or_vector(self, key: str, n: int) -> object:
        """A diagonal (scalar or ``n`` numbers, each > 0) or an ``n×n`` nested list."""
        value = self.raw(key, kind="matrix")
        where = self._key(key)
        if isinstance(value, list) and value and all(isinstance(r, list) for r in value):
            if len(value) != n:
                raise ConfigError(where, f"must be {n}×{n}, got {len(value)} rows")
            return [check_vector(r, n, f"{where}[{i}]") for i, r in enumerate(value)]
        out = check_vector(value, n, where, positive=True)
        self.resolved[key] = out
        return out

    def section(self, key: str, default: object = _MISSING) -> Section:
        """A nested mapping, read with the key's own section spec."""
        value = self.raw(key, default, kind="section")
        sub = Section(value, self._key(key), self.spec.by_name[key].section)
        self.resolved[key] = sub.resolved
        return sub


def check_number(
    value: object, key: str, *, positive: bool = False, nonneg: bool = False
) -> float:
    """Validate one real number for ``key``."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(key, f"must be a number, got {type_name(value)} {shown(value)}")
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
                               f"{type_name(value)} {shown(value)}")
    if len(value) != n:
        raise ConfigError(key, f"must have {n} entries (one per {per}), got {len(value)}")
    return [
        check_number(v, f"{key}[{i}]", positive=positive, nonneg=nonneg)
        for i, v in enumerate(value)
    ]


