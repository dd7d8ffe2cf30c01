"""The types of the schema: a :class:`Key`, a :class:`SectionSpec`, and default markers.

:mod:`rtdic.experiments.config.schema` declares every section of experiment files with them
(re-exporting them); :mod:`rtdic.experiments.config.uncertainty_keys` the ``uncertainty`` sections.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from rtdic.sim.plant import MAX_SEED


class Required:
    """Marker default: the key must be given (where it applies)."""

    def __repr__(self) -> str:
        return "required"


@dataclass(frozen=True)
class Computed:
    """A default computed at build time, described in words (e.g. "the control period")."""

    text: str


REQUIRED = Required()

#: How each accessor of :class:`~rtdic.experiments.config.reader.Section` is described.
KIND_TEXT = {
    "number": "number",
    "integer": "integer",
    "boolean": "true / false",
    "string": "string",
    "vector": "number or list",
    "matrix": "number, list or matrix",
    "section": "mapping",
    "raw": "",
}


@dataclass(frozen=True)
class Key:
    """One key of a section.

    Attributes:
        name: the key as written in YAML.
        kinds: the accessors that may read it (``number``, ``vector``, ``section``, ``raw``…).
        doc: what it means (one or two sentences).
        default: a value, :data:`REQUIRED`, or :class:`Computed`.
        unit: SI unit, ``""`` for none.
        choices: the allowed strings, for a string key.
        positive: the value must be ``> 0``; ``nonneg``: ``>= 0``.
        minimum, maximum: bounds of an integer, or of a number (inclusive).
        shape: for lists, what one entry is per (``"task axis"``, ``"joint"``, ``"3"``).
        type_text: the type as the reference prints it, where the kinds do not say it.
        section: the nested section's spec name, for a mapping.
        types: the controller types that accept it (controller keys only).
    """

    name: str
    kinds: tuple[str, ...]
    doc: str
    default: object = REQUIRED
    unit: str = ""
    choices: tuple[str, ...] = ()
    positive: bool = False
    nonneg: bool = False
    minimum: float | None = None
    maximum: float | None = None
    shape: str = ""
    type_text: str = ""
    section: str = ""
    types: tuple[str, ...] = ()

    def type_description(self) -> str:
        """The type column of the reference."""
        if self.type_text:
            return self.type_text
        text = " or ".join(KIND_TEXT[k] for k in self.kinds if KIND_TEXT[k])
        if self.shape:
            text += f", one per {self.shape}" if self.shape[0].isalpha() else f" of {self.shape}"
        return text

    def allowed_description(self) -> str:
        """The allowed-values column of the reference."""
        if self.choices:
            return " \\| ".join(f"`{c}`" for c in self.choices)
        if self.minimum is not None or self.maximum is not None:
            low = "" if self.minimum is None else f"{self.minimum:g}"
            high = "2⁶³ − 1" if self.maximum == MAX_SEED else (
                "" if self.maximum is None else f"{self.maximum:g}")
            return f"{low} … {high}"
        if self.positive:
            return "> 0"
        if self.nonneg:
            return "≥ 0"
        return ""

    def default_description(self) -> str:
        """The default column of the reference."""
        d = self.default
        if d is REQUIRED:
            return "required"
        if isinstance(d, Computed):
            return d.text
        if isinstance(d, bool):
            return "`true`" if d else "`false`"
        if d is None:
            return "none"
        if isinstance(d, dict) and not d:
            return "`{}`"
        if isinstance(d, dict):
            return "`{" + ", ".join(f"{k}: {v}" for k, v in d.items()) + "}`"
        if isinstance(d, float):
            return f"`{d:g}`"
        return f"`{d}`" if d != "" else '`""`'


@dataclass(frozen=True)
class SectionSpec:
    """The keys of one mapping of the document.

    Attributes:
        name: the spec's name (its path with list items as ``[]``: ``controllers[].sta``).
        doc: what the section describes.
        keys: its keys, in the reference's order.
    """

    name: str
    doc: str
    keys: tuple[Key, ...]
    by_name: dict[str, Key] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "by_name", {k.name: k for k in self.keys})
        if len(self.by_name) != len(self.keys):
            raise ValueError(f"schema section {self.name!r} repeats a key")

    def names(self, controller_type: str | None = None) -> tuple[str, ...]:
        """The key names, for one controller type where the keys depend on it."""
        return tuple(k.name for k in self.keys
                     if controller_type is None or not k.types or controller_type in k.types)
