"""Monte Carlo studies: ``N`` samples of an experiment file's ``uncertainty`` section.

``rtdic montecarlo CONFIG --samples N --seed S`` draws sample ``i`` with the ``i``-th child of
``numpy.random.SeedSequence(S)`` (:mod:`rtdic.experiments.experiment.uncertainty`) and runs the
samples as a study (:mod:`rtdic.experiments.studies.study`): the same command gives the same
table, on any executor; a larger ``N`` with the same ``S`` keeps the first samples (and their
results).
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rtdic.errors import ConfigError
from rtdic.experiments.studies.study import Point, Study, nominal_facts


def montecarlo_study(config: str | os.PathLike[str], samples: int, seed: int,
                     base_overrides: Sequence[str] = ()) -> Study:
    """The study of ``samples`` draws of the file's ``uncertainty``, seeded ``seed``.

    Raises:
        ConfigError: when the file has no ``uncertainty`` or the counts are wrong.
    """
    if samples < 1:
        raise ConfigError("--samples", f"must be >= 1, got {samples}")
    if seed < 0:
        raise ConfigError("--seed", f"must be >= 0, got {seed}")
    facts = nominal_facts(Path(config), base_overrides)
    exp = facts["experiment"]
    if not exp.uncertainty:
        raise ConfigError("uncertainty", "the experiment has no uncertainty section to draw "
                                         "from (see rtdic keys uncertainty)")
    points = []
    for i in range(samples):
        s = exp.uncertainty.draw(exp, i, seed)
        points.append(Point(i, s.values, (*base_overrides, *s.overrides), s.q0_offset))
    return Study(
        kind="montecarlo", config=Path(config).resolve(), points=tuple(points),
        parameters={"samples": samples, "seed": seed, "overrides": list(base_overrides),
                    "uncertainty": exp.uncertainty.describe()},
        controllers=facts["controllers"], task_axes=facts["task_axes"],
        n_position=facts["n_position"], n_joints=facts["n_joints"],
        controller_types=facts["controller_types"])


def wilson_interval(failures: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a proportion ``failures / n`` (95 % for the default ``z``)."""
    if n <= 0:
        return (0.0, 1.0)
    p = failures / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # at p = 0 or 1 one bound equals p analytically; rounding must not put p outside
    return (min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half)))


@dataclass(frozen=True)
class ControllerStats:
    """One controller over the samples.

    Attributes:
        n: samples with a result; failures: those that diverged or errored.
        rate, low, high: the failure rate and its 95 % Wilson interval.
        median, p90: of ``‖rms(x − x_ideal)‖`` and ``‖rms η‖`` over the samples that did not
            fail (NaN if none), by metric name.
    """

    n: int
    failures: int
    rate: float
    low: float
    high: float
    median: dict[str, float]
    p90: dict[str, float]


def norm_of(row: dict[str, Any], prefix: str) -> float:
    """The Euclidean norm of a metric's per-axis columns (NaN when any is empty)."""
    vals = [v for k, v in row.items() if k.startswith(prefix + ".")]
    if not vals or any(v is None for v in vals):
        return float("nan")
    return float(np.sqrt(np.sum(np.square(vals))))


def controller_stats(rows: Sequence[dict[str, Any]], controller: str) -> ControllerStats:
    """The failure rate (with its interval) and metric quantiles of one controller."""
    mine = [r for r in rows if r["controller"] == controller]
    fails = sum(r["status"] != "ok" for r in mine)
    low, high = wilson_interval(fails, len(mine))
    med, p90 = {}, {}
    for m in ("rms_x_minus_ideal", "rms_eta"):
        vals = [norm_of(r, m) for r in mine if r["status"] == "ok"]
        vals = [v for v in vals if np.isfinite(v)]
        med[m] = float(np.median(vals)) if vals else float("nan")
        p90[m] = float(np.quantile(vals, 0.9)) if vals else float("nan")
    return ControllerStats(len(mine), fails, fails / len(mine) if mine else float("nan"),
                           low, high, med, p90)
