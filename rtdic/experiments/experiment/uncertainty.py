"""The ``uncertainty`` section: distributions over the plant, delay, noise, wall and initial state.

:func:`read_uncertainty` reads the section against its schema
(:mod:`rtdic.experiments.config.uncertainty_keys`) when an experiment is loaded, so that a typo
fails at ``rtdic check``; a single run ignores it (its summary notes so). :meth:`Uncertainty.draw`
gives one Monte Carlo sample: the values drawn and the ``--set`` overrides (plus an
initial-state offset) that realise them on the nominal experiment. Sample ``i`` of a study
with seed ``S`` draws with the ``i``-th child of ``numpy.random.SeedSequence(S)``, so a study
is reproducible from its command and one sample from its index.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from rtdic.errors import ConfigError
from rtdic.experiments.config.reader import Section
from rtdic.experiments.config.uncertainty_keys import UNCERTAIN
from rtdic.sim.plant import MAX_SEED

if TYPE_CHECKING:
    from rtdic.experiments.experiment import Experiment

#: Tries of rejection sampling for a truncated normal before the draw is clipped.
_TRIES = 1000


@dataclass(frozen=True)
class Distribution:
    """One distribution of a vector of ``n`` components.

    Attributes:
        dist: ``uniform`` or ``normal``.
        low, high: bounds per component (``-inf``/``inf`` where a normal has none).
        mean, std: of a normal (NaN for a uniform).
    """

    dist: str
    low: tuple[float, ...]
    high: tuple[float, ...]
    mean: tuple[float, ...]
    std: tuple[float, ...]

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """One draw, a vector of ``n`` components."""
        low, high = np.asarray(self.low), np.asarray(self.high)
        if self.dist == "uniform":
            return rng.uniform(low, high)
        mean, std = np.asarray(self.mean), np.asarray(self.std)
        out = mean + std * rng.standard_normal(len(mean))
        for _ in range(_TRIES):
            bad = (out < low) | (out > high)
            if not bad.any():
                break
            out = np.where(bad, mean + std * rng.standard_normal(len(mean)), out)
        return np.clip(out, low, high)

    def describe(self) -> str:
        """``uniform [a, b]`` or ``normal(mean, std) in [a, b]``, component-wise."""
        def f(v: tuple[float, ...]) -> str:
            return f"{v[0]:g}" if len(set(v)) == 1 else "[" + ", ".join(f"{x:g}" for x in v) + "]"
        bounds = f"[{f(self.low)}, {f(self.high)}]"
        if self.dist == "uniform":
            return f"uniform on {bounds}"
        text = f"normal(mean {f(self.mean)}, std {f(self.std)})"
        return text if np.all(np.isinf(self.low + self.high)) else f"{text} truncated to {bounds}"


@dataclass(frozen=True)
class Sample:
    """One Monte Carlo sample.

    Attributes:
        index: its index in the study.
        values: the quantities drawn, by name (lists for vectors, an int for the delay).
        overrides: the ``--set`` overrides that realise them (every one explicit).
        q0_offset: the initial-state offset per velocity coordinate, or ``None``.
    """

    index: int
    values: dict[str, Any]
    overrides: tuple[str, ...]
    q0_offset: tuple[float, ...] | None


@dataclass(frozen=True)
class Uncertainty:
    """The distributions of an experiment, by quantity name (in the schema's order)."""

    distributions: dict[str, Distribution]

    def __bool__(self) -> bool:
        return bool(self.distributions)

    def describe(self) -> list[str]:
        """One line per quantity: ``name: distribution``."""
        return [f"{n}: {d.describe()}" for n, d in self.distributions.items()]

    def draw(self, exp: Experiment, index: int, seed: int) -> Sample:
        """Sample ``index`` of a study seeded ``seed``, realised on the nominal ``exp``."""
        child = np.random.SeedSequence(seed).spawn(index + 1)[index]
        rng = np.random.default_rng(child)
        plant_seed = int(rng.integers(0, MAX_SEED))
        values: dict[str, Any] = {"plant_seed": plant_seed}
        over = [f"plant.seed={plant_seed}"]
        q0_offset = None
        cfg = exp.resolved
        for name, d in self.distributions.items():
            if name == "delay_periods":
                if d.dist == "uniform":  # every whole number of periods in [low, high] alike
                    k = int(rng.integers(np.ceil(d.low[0]), np.floor(d.high[0]) + 1))
                else:
                    k = int(np.rint(d.draw(rng)[0]))
                k = max(1, k)
                values[name] = k
                for c in cfg["controllers"]:
                    if c.get("type") in ("rtdic", "tdic"):
                        over.append(f"controllers.{c['name']}.delay={_num(k * c['period'])}")
                continue
            x = d.draw(rng)
            if name in ("payload_mass", "force_noise_std"):
                x = np.maximum(x, 0.0)
            values[name] = x.tolist() if len(x) > 1 else float(x[0])
            if name == "mass_scale":
                over.append(f"plant.mass_scale={_num(x[0])}")
            elif name == "payload_mass":
                over.append(f"plant.payload.mass={_num(x[0])}")
            elif name == "payload_xyz":
                over.append(f"plant.payload.xyz={_num(x)}")
            elif name == "force_noise_std":
                over.append(f"plant.force_noise_std={_num(x[0])}")
            elif name == "wall_stiffness_scale":
                over.append(f"environment.stiffness="
                            f"{_num(np.asarray(cfg['environment']['stiffness']) * x[0])}")
            elif name == "wall_offset":
                loc = cfg["environment"]["location"]
                key = "value" if loc["type"] == "constant" else "offset"
                over.append(f"environment.location.{key}={_num(np.asarray(loc[key]) + x)}")
            elif name == "initial_offset":
                q0_offset = tuple(float(v) for v in x)
        return Sample(index, values, tuple(over), q0_offset)


def _num(x: object) -> str:
    """A number or vector as YAML text that reads back to the same float64 values."""
    value = np.asarray(x, float)
    return json.dumps(value.tolist() if value.ndim else float(value))


def read_uncertainty(sec: Section, exp_dims: dict[str, int],
                     environment_type: str) -> Uncertainty:
    """Read the ``uncertainty`` section (every distribution checked against its schema).

    Args:
        sec: the section.
        exp_dims: components of the vector quantities: ``task position axis``, ``joint``.
        environment_type: the experiment's ``environment.type`` (wall quantities need a wall).
    """
    out: dict[str, Distribution] = {}
    for key in UNCERTAIN:
        if not sec.has(key.name):
            continue
        if key.name.startswith("wall_") and environment_type == "none":
            raise ConfigError(f"{sec.path}.{key.name}", "the experiment has no wall "
                                                       "(environment.type: none)")
        n = int(key.shape) if key.shape.isdigit() else exp_dims[key.shape]
        out[key.name] = _distribution(sec.section(key.name), n)
    return Uncertainty(out)


def _distribution(sec: Section, n: int) -> Distribution:
    dist = sec.string("dist")
    inf = [float("inf")] * n
    nan = (float("nan"),) * n
    if dist == "uniform":
        low, high = sec.vector("low", n), sec.vector("high", n)
        mean, std = nan, nan
        for k in ("mean", "std"):
            if sec.has(k):
                raise ConfigError(f"{sec.path}.{k}", "applies to dist: normal only")
    else:
        mean, std = tuple(sec.vector("mean", n)), tuple(sec.vector("std", n))
        low = sec.vector("low", n) if sec.has("low") else [-v for v in inf]
        high = sec.vector("high", n) if sec.has("high") else inf
        if any(not lo <= m <= hi for lo, m, hi in zip(low, mean, high, strict=True)):
            raise ConfigError(f"{sec.path}.mean", "must lie within [low, high]")
    if any(lo > hi for lo, hi in zip(low, high, strict=True)):
        raise ConfigError(f"{sec.path}.low", f"must be <= high, got low {low}, high {high}")
    return Distribution(dist, tuple(low), tuple(high), tuple(mean), tuple(std))
