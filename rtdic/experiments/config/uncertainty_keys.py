"""The ``uncertainty`` section of the schema: what a Monte Carlo study draws, and how.

Declared here, beside :mod:`rtdic.experiments.config.schema` (which adds these specs to its
``SECTIONS``; the classes are in :mod:`rtdic.experiments.config.keys`), and read by
:mod:`rtdic.experiments.experiment.uncertainty`.
"""

from __future__ import annotations

from rtdic.experiments.config.keys import Computed, Key, SectionSpec


def _uncertain(name: str, doc: str, unit: str, shape: str) -> Key:
    """A quantity of ``uncertainty``; ``shape``: its components (``1``, ``3``, ``joint``...)."""
    what = ("a number" if shape == "1" else f"{shape} numbers" if shape.isdigit()
            else f"a list, one per {shape}")
    return Key(name, ("section",), doc, None, unit, shape=shape,
               type_text=f"mapping: a distribution of {what}",
               section="uncertainty.distribution")


#: The plant and study quantities a Monte Carlo study may draw, in the order they are drawn.
UNCERTAIN = (
    _uncertain("mass_scale", "factor on every link's mass and inertia of the plant "
               "(`plant.mass_scale`)", "", "1"),
    _uncertain("payload_mass", "point mass on the plant (`plant.payload.mass`; negative "
               "draws read as 0)", "kg", "1"),
    _uncertain("payload_xyz", "its position in the link's frame (`plant.payload.xyz`)", "m",
               "3"),
    _uncertain("delay_periods", "TDE delay `h` of every TDE controller, in whole control "
               "periods, at least 1 (`uniform`: each whole number in `[low, high]` equally likely; "
               "`normal`: rounded)", "periods", "1"),
    _uncertain("force_noise_std", "measured-force noise (`plant.force_noise_std`; negative "
               "draws read as 0); each sample also draws `plant.seed`", "N", "1"),
    _uncertain("wall_stiffness_scale", "factor on the wall stiffness "
               "(`environment.stiffness`)", "", "1"),
    _uncertain("wall_offset", "shift of the wall's point (`environment.location`'s `offset` "
               "or `value`)", "m", "task position axis"),
    _uncertain("initial_offset", "offset of the initial configuration from `initial.q` "
               "(or its inverse kinematics), per joint velocity coordinate", "rad | m",
               "joint"),
)
_DRAW = "; one per component or a number for all"
UNCERTAINTY_SECTIONS: dict[str, SectionSpec] = {s.name: s for s in (
    SectionSpec("uncertainty", "The model, delay, noise, wall and initial-state uncertainty "
                "that `rtdic montecarlo CONFIG --samples N --seed S` draws from, one "
                "distribution per quantity (absent: not drawn). Sample `i` draws with the "
                "`i`-th child of NumPy's `SeedSequence(S)`, in the order below.", UNCERTAIN),
    SectionSpec("uncertainty.distribution", "One distribution: `uniform` on `[low, high]`, "
                "or `normal` (`mean`, `std`) truncated to `[low, high]` where given.", (
        Key("dist", ("string",), "the distribution", "uniform", choices=("uniform", "normal")),
        Key("low", ("vector",), "lower bound" + _DRAW,
            Computed("required for `uniform`; none for `normal`"), shape="component"),
        Key("high", ("vector",), "upper bound" + _DRAW,
            Computed("required for `uniform`; none for `normal`"), shape="component"),
        Key("mean", ("vector",), "`normal`: the mean" + _DRAW,
            Computed("required for `normal`"), shape="component"),
        Key("std", ("vector",), "`normal`: the standard deviation" + _DRAW,
            Computed("required for `normal`"), nonneg=True, shape="component"),
    )),
)}
