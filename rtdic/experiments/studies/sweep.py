"""Grid sweeps: one experiment file, the Cartesian product of ``--vary`` value lists.

``rtdic sweep CONFIG --vary KEYS=V1,V2,... [--vary ...]`` runs every combination (``KEYS`` may
be several comma-separated key paths that take the same value, e.g.
``controllers.*.period,controllers.proposed.delay``) as a study
(:mod:`rtdic.experiments.studies.study`): resumable, on a local pool or a Dask cluster, one table.
"""

from __future__ import annotations

import itertools
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rtdic.errors import ConfigError, shown
from rtdic.experiments.config.document import apply_overrides, load_yaml, read_experiment_file
from rtdic.experiments.studies.study import Point, Study, nominal_facts


@dataclass(frozen=True)
class Axis:
    """One swept quantity.

    Attributes:
        keys: key paths that all take the value.
        values: the values (parsed as YAML).
        label: its column name: the keys' distinct last parts joined by ``/``
            (``period/delay`` for a period and the delays that follow it).
    """

    keys: tuple[str, ...]
    values: tuple[Any, ...]
    label: str


def parse_vary(spec: str) -> Axis:
    """Parse ``"k1,k2=v1,v2,v3"`` into an :class:`Axis`.

    Values are YAML scalars; lists need ``;`` separators: ``"m_bar=[0.01,0.01];[0.1,0.1]"``.
    """
    if "=" not in spec:
        raise ConfigError("--vary", f"expected KEYS=V1,V2,..., got {shown(spec)}")
    keys, values = spec.split("=", 1)
    sep = ";" if ";" in values or values.strip().startswith("[") else ","
    vals = tuple(load_yaml(v) for v in values.split(sep) if v.strip())
    if not vals:
        raise ConfigError("--vary", f"no values in {shown(spec)}")
    ks = tuple(k.strip() for k in keys.split(",") if k.strip())
    if not ks:
        raise ConfigError("--vary", f"no keys in {shown(spec)}")
    label = "/".join(dict.fromkeys(k.split(".")[-1] for k in ks))
    return Axis(ks, vals, label)


def grid_study(config: str | os.PathLike[str], axes: Sequence[Axis],
               base_overrides: Sequence[str] = ()) -> Study:
    """The study of every point of the grid (axis values vary fastest for the last axis).

    Raises:
        ConfigError: for a base experiment that does not load, an override path that does not
            exist, or two axes with the same label.
    """
    labels = [a.label for a in axes]
    if len(set(labels)) != len(labels):
        raise ConfigError("--vary", f"two axes have the same label: {labels}")
    facts = nominal_facts(Path(config), base_overrides)
    doc = read_experiment_file(config, base_overrides).doc
    points = []
    for i, values in enumerate(itertools.product(*[a.values for a in axes])):
        over = list(base_overrides)
        for axis, v in zip(axes, values, strict=True):
            over += [f"{k}={json.dumps(v)}" for k in axis.keys]
        apply_overrides(json.loads(json.dumps(doc)), over[len(base_overrides):])  # paths exist
        points.append(Point(i, dict(zip(labels, values, strict=True)), tuple(over)))
    return Study(
        kind="sweep", config=Path(config).resolve(), points=tuple(points),
        parameters={"axes": [{"keys": list(a.keys), "values": list(a.values), "label": a.label}
                             for a in axes], "overrides": list(base_overrides)},
        controllers=facts["controllers"], task_axes=facts["task_axes"],
        n_position=facts["n_position"], n_joints=facts["n_joints"],
        controller_types=facts["controller_types"])
