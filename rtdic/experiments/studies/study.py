"""A study: many points of one experiment file, run anywhere, resumable, one table at the end.

A point is the file with its ``--set`` overrides (and, for a Monte Carlo sample, an offset of
the initial state). Its key is a hash of the file's bytes, its overrides and that offset, so a
changed file or study never reuses a stale point. The study folder::

    OUT/study.json          what was run: the command's parameters and every point
    OUT/points/KEY.json     one finished point: its metrics per controller, or its error
    OUT/runs/KEY/           its run folder (``--keep-runs``; figures off), written by the worker
    OUT/table.parquet|csv   one row per point and controller (``rtdic.experiments.studies.table``)

Each ``points/KEY.json`` is written through a temporary file and a rename as the point
finishes, so a killed study loses at most the points in flight; rerunning the same command
skips the points already there. A point that raises or diverges is recorded with its reason
and the study goes on.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from rtdic.errors import RtdicError, shown
from rtdic.experiments.experiment import load_experiment
from rtdic.experiments.output import phase
from rtdic.experiments.output.runfolder import replace_file
from rtdic.experiments.output.summary import to_json
from rtdic.experiments.studies.executors import SerialExecutor
from rtdic.experiments.studies.inputs import InputFiles

#: The per-controller metrics a study keeps (vectors per task axis, or per joint for tau).
METRICS = ("rms_eta", "max_abs_eta", "rms_e", "rms_x_minus_ideal", "mean_F_e", "max_abs_tau")


@dataclass(frozen=True)
class Point:
    """One point of a study.

    Attributes:
        index: its place in the study (the table's order).
        labels: what identifies it in the table: swept values or drawn quantities, by column.
        overrides: every ``--set`` override of the point (the study's and its own).
        q0_offset: an offset of the initial state per velocity coordinate, or ``None``.
    """

    index: int
    labels: dict[str, Any]
    overrides: tuple[str, ...]
    q0_offset: tuple[float, ...] | None = None

    def key(self, config_digest: str, inputs: dict[str, str] | None = None) -> str:
        """A hash of the file, the overrides, the offset and every input file's contents.

        Args:
            config_digest: SHA-256 of the experiment file.
            inputs: ``{path: sha256}`` of the files the point reads
                (:class:`~rtdic.experiments.studies.inputs.InputFiles`): an edited URDF is a new
                key.
        """
        doc: dict[str, Any] = {"config": config_digest, "overrides": list(self.overrides),
                               "q0_offset": self.q0_offset}
        if inputs:
            doc["inputs"] = sorted(inputs.values())
        text = json.dumps(doc, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Study:
    """What a study runs.

    Attributes:
        kind: ``sweep`` or ``montecarlo``.
        config: the experiment file.
        points: the points, in table order.
        parameters: the command's parameters (axes, samples, seed, ...), for ``study.json``.
        controllers: the controllers' names; task_axes: the task coordinates' names;
        n_joints: velocity coordinates (all from the nominal experiment).
        controller_types: each controller's ``type``, in the order of ``controllers`` (for
            the figures' colours and names, :mod:`rtdic.experiments.plots.style`).
    """

    kind: str
    config: Path
    points: tuple[Point, ...]
    parameters: dict[str, Any]
    controllers: tuple[str, ...]
    task_axes: tuple[str, ...]
    n_position: int
    n_joints: int
    controller_types: tuple[str, ...] = ()
    digest: str = field(init=False)
    #: ``{path: sha256}`` of each point's input files (the file, its URDF), in point order.
    inputs: tuple[dict[str, str], ...] = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "digest", hashlib.sha256(self.config.read_bytes()).hexdigest())
        files = InputFiles(self.config)
        object.__setattr__(self, "inputs", tuple(files(p.overrides) for p in self.points))

    def keys(self) -> list[str]:
        """Each point's key, in order."""
        return [p.key(self.digest, i) for p, i in zip(self.points, self.inputs, strict=True)]


@dataclass(frozen=True)
class Outcome:
    """What a study did.

    Attributes:
        results: every point's result, in point order.
        computed: points computed by this call; skipped: points found finished on disk.
        failed: points (of all) that errored; diverged: points where a controller diverged.
        wall_s: this call's wall time [s].
        changed: one line per input file whose contents changed since the study folder's
            last run, with the number of points recomputed for it.
    """

    results: list[dict[str, Any]]
    computed: int
    skipped: int
    failed: int
    diverged: int
    wall_s: float
    changed: tuple[str, ...] = ()


def run_point(task: dict[str, Any]) -> dict[str, Any]:
    """Build and run one point; its metrics per controller, or the error that stopped it.

    ``task``: ``config``, ``overrides``, ``q0_offset``, ``key`` and ``run_dir`` (a folder for
    the run folder, or ``None``). Never raises for a point that fails: the error is recorded.
    """
    started = time.perf_counter()
    out: dict[str, Any] = {"key": task["key"], "status": "ok", "reason": ""}
    try:
        exp = load_experiment(task["config"], task["overrides"])
        exp.notes[:] = [n for n in exp.notes if not n.startswith("uncertainty (")]
        if task["q0_offset"] is not None:
            offset = np.asarray(task["q0_offset"], float)
            exp.q0 = pin.integrate(exp.plant.robot.model, exp.q0, offset)
            exp.notes.append(f"initial state offset by {offset.tolist()} (a Monte Carlo draw)")
        built = time.perf_counter()
        results = exp.run()
        ran = time.perf_counter()
        summary = results.summary()
        if task["run_dir"] is not None:
            results.save(Path(task["run_dir"]), figures=False)
        out["controllers"] = {
            name: {**{k: c[k] for k in METRICS}, "diverged": c["diverged"],
                   "reason": c["reason"] or ""}
            for name, c in summary["controllers"].items()}
        if any(c["diverged"] for c in out["controllers"].values()):
            out["status"] = "diverged"
            out["reason"] = "; ".join(f"{n}: {c['reason']}" for n, c in
                                      out["controllers"].items() if c["diverged"])
        out["timing"] = {"build_s": built - started, "simulate_s": ran - built,
                         "simulated_s": sum(float(c["t_end"] or 0.0) for c in
                                            summary["controllers"].values())}
    except Exception as e:  # a failing point is a result, never the end of the study
        out.update(status="error", reason=f"{type(e).__name__}: {e}",
                   traceback=traceback.format_exc(limit=-3))
    out.setdefault("timing", {})["wall_s"] = time.perf_counter() - started
    return to_json(out)


def lost_point(task: dict[str, Any], error: BaseException) -> dict[str, Any]:
    """The result of a point whose worker was lost (``KilledWorker``, a dead scheduler).

    Marked ``lost``: it is in the table as an error, and a rerun computes it again (the
    point did not fail; its worker did).
    """
    return {"key": task["key"], "status": "error", "reason": f"{type(error).__name__}: "
            f"{shown(str(error))} (the worker running it was lost)", "timing": {}, "lost": True}


def read_point(path: Path) -> dict[str, Any] | None:
    """A finished point's result, or ``None`` if absent or unreadable (then it is rerun)."""
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get("key") == path.stem else None


def done_point(path: Path) -> dict[str, Any] | None:
    """:func:`read_point`, but ``None`` for a point whose worker was lost (rerun it)."""
    doc = read_point(path)
    return None if doc is None or doc.get("lost") else doc


def run_study(
    study: Study,
    out: str | os.PathLike[str],
    executor: SerialExecutor | None = None,
    keep_runs: bool = False,
    progress: Callable[[int, int, int], None] | None = None,
    task_fn: Callable[[dict[str, Any]], dict[str, Any]] = run_point,
) -> Outcome:
    """Run the study's missing points into the study folder ``out``.

    Args:
        study: the points.
        out: the study folder (created; an earlier folder of the same study is resumed).
        executor: where to run them (default: in this process).
        keep_runs: also write each point's run folder under ``out/runs``.
        progress: called as ``progress(done, failed, total)`` after each point.
        task_fn: the point function (tests substitute one).

    Raises:
        RtdicError: when ``out`` is a file or a folder of something else.
        KeyboardInterrupt: passed on, after the executor is closed (finished points stay).
    """
    started = time.perf_counter()
    folder = _prepare(Path(out))
    executor = executor or SerialExecutor()
    keys = study.keys()
    points_dir = folder / "points"
    changed = changed_inputs(folder, study, keys)
    _write_json(folder / "study.json", {
        "kind": study.kind, "config": str(study.config), "config_sha256": study.digest,
        "parameters": study.parameters, "controllers": list(study.controllers),
        "task_axes": list(study.task_axes), "n_position": study.n_position,
        "n_joints": study.n_joints,
        "controller_types": dict(zip(study.controllers, study.controller_types, strict=False)),
        "points": [{"index": p.index, "key": k, "labels": p.labels,
                    "overrides": list(p.overrides), "q0_offset": p.q0_offset, "inputs": i}
                   for p, k, i in zip(study.points, keys, study.inputs, strict=True)]})
    found: dict[str, dict[str, Any]] = {}
    for k in dict.fromkeys(keys):
        doc = done_point(points_dir / f"{k}.json")
        if doc is not None and (not keep_runs or (folder / "runs" / k / "summary.json").is_file()):
            found[k] = doc
    todo = [{"config": str(study.config), "overrides": list(p.overrides),
             "q0_offset": p.q0_offset, "key": k,
             "run_dir": str(folder / "runs" / k) if keep_runs else None}
            for p, k in zip(study.points, keys, strict=True) if k not in found]
    todo = list({t["key"]: t for t in todo}.values())  # equal points run once
    skipped = len(keys) - len(todo)
    failed = sum(1 for d in found.values() if d["status"] == "error")
    total = len(found) + len(todo)
    if progress is not None:
        progress(len(found), failed, total)
    computed = 0
    try:
        for result in executor.run(task_fn, todo, lost_point):
            _write_json(points_dir / f"{result['key']}.json", result)
            phase.enter("study")  # a point is on disk (signal tests hold the study here)
            found[result["key"]] = result
            computed += 1
            failed += result["status"] == "error"
            if progress is not None:
                progress(len(found), failed, total)
    finally:
        executor.close()
    results = [found[k] for k in keys]
    return Outcome(results, computed, skipped, sum(r["status"] == "error" for r in results),
                   sum(r["status"] == "diverged" for r in results),
                   time.perf_counter() - started, changed)


def changed_inputs(folder: Path, study: Study, keys: Sequence[str]) -> tuple[str, ...]:
    """What changed since the folder's last run: ``"PATH changed: N point(s) recomputed"``.

    Compares each point with the point at the same index in the folder's ``study.json``
    (same overrides and offset) whose key differs.
    """
    try:
        old = json.loads((folder / "study.json").read_text())["points"]
    except (OSError, ValueError, KeyError, TypeError):
        return ()
    count: dict[str, int] = {}
    for p, k, inputs, before in zip(study.points, keys, study.inputs, old, strict=False):
        if not isinstance(before, dict) or before.get("key") == k or \
                before.get("overrides") != list(p.overrides):
            continue
        was = before.get("inputs") or {}
        for path, digest in inputs.items():
            if was.get(path, digest) != digest:
                count[path] = count.get(path, 0) + 1
    return tuple(f"{path} changed since the last run: {n} point(s) recomputed"
                 for path, n in count.items())


def load_study(out: str | os.PathLike[str]) -> tuple[dict[str, Any], list[dict[str, Any] | None]]:
    """``study.json`` of a study folder and each point's result (``None``: not finished)."""
    folder = Path(out)
    try:
        meta = json.loads((folder / "study.json").read_text())
    except (OSError, ValueError) as e:
        raise RtdicError(f"{folder} is not a study folder (no readable study.json): "
                         f"{shown(str(e))}") from None
    return meta, [read_point(folder / "points" / f"{p['key']}.json") for p in meta["points"]]


def _prepare(folder: Path) -> Path:
    folder = folder.expanduser().resolve()
    if folder.exists() and not folder.is_dir():
        raise RtdicError(f"study folder {folder} exists and is not a folder")
    if folder.is_dir() and any(folder.iterdir()) and not (folder / "study.json").is_file():
        raise RtdicError(f"{folder} is a folder of other files, not a study folder: choose a "
                         "new or empty folder")
    try:
        (folder / "points").mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise RtdicError(f"study folder {folder} cannot be created: {e.strerror or e}") from e
    return folder


def _write_json(path: Path, doc: object) -> None:
    replace_file(path, lambda f: f.write_text(json.dumps(doc, indent=1) + "\n"))


def nominal_facts(config: Path, overrides: Sequence[str]) -> dict[str, Any]:
    """Controllers, task axes and joints of the nominal experiment (validated here)."""
    exp = load_experiment(config, overrides)
    return {"controllers": tuple(exp.controllers), "task_axes": tuple(exp.robot.task.names),
            "n_position": exp.robot.task.n_position, "n_joints": exp.robot.nv,
            "controller_types": tuple(exp.controller_info[n]["type"] for n in exp.controllers),
            "experiment": exp}
