"""Fuzzed config documents load, or are a typed error, quickly; those that load run finite.

The mutations are in ``config_mutations.py``; the classification of an outcome in ``cases.py``.
"""

from __future__ import annotations

import json
import re
import shutil

import numpy as np
import pytest

from rtdic.errors import shown
from rtdic.experiments import Experiment, load_experiment, load_run
from tests.fuzz.cases import (
    CONFIG_BUDGET,
    HOSTILE,
    N_CONFIG_RUNS,
    N_CONFIGS,
    RUN_BUDGET,
    RUN_FOLDER_BUDGET,
    assert_finite,
    outcome,
)
from tests.fuzz.config_mutations import (
    BASE_TEXT,
    RAW_TOKENS,
    config_base,
    config_case,
    dump,
    run_candidate,
)
from tests.helpers import TWO_LINK_URDF


@pytest.fixture(scope="module")
def config_dir(tmp_path_factory, warm_kernels):
    """A folder with the repository's layout, so that the configs' relative paths resolve."""
    root = tmp_path_factory.mktemp("fuzz-configs")
    (root / "configs").mkdir()
    (root / "robots" / "two_link").mkdir(parents=True)
    shutil.copy(TWO_LINK_URDF, root / "robots" / "two_link" / "two_link.urdf")
    return root / "configs"


def check_experiment(exp: object, case: str) -> None:
    """A loaded experiment is complete and finite, and ``rtdic check``'s TDE check works."""
    assert isinstance(exp, Experiment), f"{case}: load_experiment returned {type(exp)}"
    assert exp.controllers, case
    assert_finite(case, duration=exp.duration, q0=exp.q0, v0=exp.v0, steady_from=exp.steady_from)
    tde, _ = outcome(lambda: exp.tde_check(n_samples=4), CONFIG_BUDGET, f"{case} tde_check")
    for name, rep in (tde or {}).items():
        assert_finite(f"{case} tde_check {name}", max_omega=rep["max_omega"],
                      max_rho=rep["max_rho"], eigen=rep["M_x_eigenvalue_range"])


@pytest.mark.parametrize("i", range(N_CONFIGS), ids=[f"config-{i}" for i in range(N_CONFIGS)])
def test_fuzzed_config_loads_or_is_a_typed_error(config_dir, i):
    """A mutated config (keys, values, types, raw text) loads, or raises an RtdicError quickly."""
    case, base = f"config-{i}", config_base(i)
    data, steps, overrides = config_case(case, base)
    path = config_dir / f"{case}.yaml"
    path.write_bytes(data)
    what = f"{case} ({base}: {'; '.join(steps)}; overrides {overrides})"
    exp, _ = outcome(lambda: load_experiment(path, overrides), CONFIG_BUDGET, what)
    if exp is not None:
        check_experiment(exp, what)


NUMBER_KEYS = ("duration", "dt", "omega", "period", "delay", "stiffness")


@pytest.mark.parametrize("j", range(len(RAW_TOKENS) + len(HOSTILE)),
                         ids=[f"config-token-{j}" for j in range(len(RAW_TOKENS) + len(HOSTILE))])
def test_hostile_scalar_in_a_number_key_is_a_typed_error(config_dir, j):
    """Every raw token and every hostile value, in turn, as the value of a number key."""
    key = NUMBER_KEYS[j % len(NUMBER_KEYS)]
    if j < len(RAW_TOKENS):
        value = RAW_TOKENS[j]
    else:  # a hostile value as YAML dumps it
        value = dump({key: HOSTILE[j - len(RAW_TOKENS)]}).split(":", 1)[1].strip()
    text, n = re.subn(rf"^(\s*(?:- )?{key}:)[ \t]+[^#\n]*", lambda m: f"{m.group(1)} {value} ",
                      BASE_TEXT["paper_contact"], count=1, flags=re.M)
    assert n == 1, key
    case = f"config-token-{j} ({key}: {shown(value)})"
    path = config_dir / f"config-token-{j}.yaml"
    path.write_text(text)
    exp, _ = outcome(lambda: load_experiment(path), CONFIG_BUDGET, case)
    if exp is not None:
        check_experiment(exp, case)


@pytest.mark.parametrize("i", range(N_CONFIG_RUNS),
                         ids=[f"config-run-{i}" for i in range(N_CONFIG_RUNS)])
def test_fuzzed_config_runs_finite_or_diverged(config_dir, tmp_path, i):
    """A mutated config that loads runs 0.05 s: finite logs, or a log that says it diverged."""
    for attempt in range(60):  # the first candidate of this seed that loads
        case = f"config-run-{i}-{attempt}"
        doc, steps = run_candidate(case)
        path = config_dir / f"{case}.yaml"
        path.write_text(dump(doc))
        what = f"{case} ({'; '.join(steps)})"
        exp, _ = outcome(lambda p=path: load_experiment(p), CONFIG_BUDGET, what)
        if exp is not None and exp.duration / exp.plant.settings.dt <= 2000:
            break
    else:
        pytest.fail(f"config-run-{i}: no candidate loads")
    check_experiment(exp, what)
    res, _ = outcome(exp.run, RUN_BUDGET, f"{what} run")
    if res is None:
        return
    for name, log in res.logs.items():
        if log.diverged:
            assert log.reason, f"{what}: {name} diverged without a reason"
            continue
        for key, a in log.arrays.items():
            if np.asarray(a).dtype.kind == "f":
                assert np.all(np.isfinite(a)), f"{what}: {name} logged non-finite {key}"
    json.dumps(res.summary(), allow_nan=False)
    out, _ = outcome(lambda: res.save(tmp_path / "run", figures=False), RUN_BUDGET, what)
    back, _ = outcome(lambda: load_run(out), RUN_FOLDER_BUDGET, f"{what} load_run")
    assert back is not None and set(back.logs) == set(res.logs), what
