"""One colour and one name per controller type, for the figures, the notebooks and the replays.

A controller is drawn in the colour of its type (:data:`TYPE_STYLES`, keyed by the ``type``
names of :data:`rtdic.controllers.registry.CONTROLLER_TYPES`) and named by its type's label
(``"proposed (TDE + STA)"``, ``"TDIC"``, ``"model-based impedance"``); a controller whose name is
not already in that label keeps it in front (``"tdic-no-nullspace (TDIC)"``). A second
controller of the same type keeps the colour and gets the next line style (figures) or a lighter
shade (replays), so that the two can still be told apart.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

#: Line styles of the first, second, ... controller of one type (matplotlib names).
LINESTYLES = ("-", "--", "-.", ":")


@dataclass(frozen=True)
class TypeStyle:
    """How every controller of one type is drawn.

    Attributes:
        label: the type's name in legends.
        color: its colour, ``#rrggbb``.
    """

    label: str
    color: str


#: Colour and legend name of each controller type (the notebooks' colours).
TYPE_STYLES: dict[str, TypeStyle] = {
    "rtdic": TypeStyle("proposed (TDE + STA)", "#d62728"),
    "tdic": TypeStyle("TDIC", "#1f77b4"),
    "impedance": TypeStyle("model-based impedance", "#2ca02c"),
}
#: Colours of controllers of a type not in :data:`TYPE_STYLES` (or of unknown type), in turn.
OTHER_COLORS = ("#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")


@dataclass(frozen=True)
class ControllerStyle:
    """How one controller of a run is drawn.

    Attributes:
        label: its legend entry.
        color: its type's colour, ``#rrggbb``.
        linestyle: matplotlib line style (the n-th controller of a type gets ``LINESTYLES[n]``).
        variant: how many controllers of the same type come before it in the run.
    """

    label: str
    color: str
    linestyle: str
    variant: int

    @property
    def rgb(self) -> tuple[float, float, float]:
        """The colour as three floats in ``[0, 1]``."""
        return hex_to_rgb(self.color)

    @property
    def shade(self) -> str:
        """The colour lightened towards white by 35 % per :attr:`variant` (for 3-D scenes)."""
        mix = min(0.35 * self.variant, 0.7)
        r, g, b = (c + (1.0 - c) * mix for c in self.rgb)
        return "#" + "".join(f"{round(255 * c):02x}" for c in (r, g, b))


def hex_to_rgb(color: str) -> tuple[float, float, float]:
    """``#rrggbb`` as three floats in ``[0, 1]``."""
    h = color.lstrip("#")
    return int(h[0:2], 16) / 255.0, int(h[2:4], 16) / 255.0, int(h[4:6], 16) / 255.0


def controller_label(name: str, kind: str | None) -> str:
    """The legend entry of controller ``name`` of type ``kind`` (``None``: unknown type).

    The type's label alone when ``name`` is one of its words or the type itself (``proposed``,
    ``tdic``, ``impedance``); otherwise ``"name (label)"``; just ``name`` for an unknown type.
    """
    style = TYPE_STYLES.get(kind or "")
    if style is None:
        return name
    words = {w.lower() for w in re.findall(r"[\w-]+", style.label)}
    if name.lower() in words or name.lower() == kind:
        return style.label
    return f"{name} ({style.label})"


def controller_styles(types: Mapping[str, str | None]) -> dict[str, ControllerStyle]:
    """The style of every controller of a run, in the order given.

    Args:
        types: the ``type`` of each controller by name (``None`` when unknown, e.g. a log
            built by hand).

    Returns:
        One :class:`ControllerStyle` per controller.
    """
    seen: dict[str, int] = {}
    others = 0
    out = {}
    for name, kind in types.items():
        known = TYPE_STYLES.get(kind or "")
        if known is None:
            color, variant = OTHER_COLORS[others % len(OTHER_COLORS)], 0
            others += 1
        else:
            variant = seen.get(str(kind), 0)
            seen[str(kind)] = variant + 1
            color = known.color
        out[name] = ControllerStyle(controller_label(name, kind), color,
                                    LINESTYLES[variant % len(LINESTYLES)], variant)
    return out
