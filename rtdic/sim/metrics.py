"""Metrics of a run: the impedance error and how far the robot is from the ideal impedance.

All window metrics are taken over ``t >= steady_from`` (the config's ``metrics.steady_from``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rtdic.sim.loop import RunLog


def _rms(a: np.ndarray) -> list[float | None]:
    """Per-column RMS; ``None`` per column for an empty window (a run that stopped early)."""
    return np.sqrt(np.mean(a**2, axis=0)).tolist() if a.shape[0] else [None] * a.shape[1]


def _max_abs(a: np.ndarray) -> list[float | None]:
    """Per-column max |·|; ``None`` per column for an empty window."""
    return np.max(np.abs(a), axis=0).tolist() if a.shape[0] else [None] * a.shape[1]


def settling_time(t: np.ndarray, signal: np.ndarray, bound: float) -> float | None:
    """First time after which ``|signal|`` stays below ``bound`` on every axis (None: never)."""
    if t.size == 0:
        return None
    above = np.any(np.abs(signal) > bound, axis=1)
    if not above.any():
        return float(t[0])
    last = int(np.flatnonzero(above)[-1])
    return float(t[last + 1]) if last + 1 < t.size else None


def summarize(log: RunLog, steady_from: float, n_position: int) -> dict[str, Any]:
    """The ``summary.json`` entry of one controller (contract keys first).

    Args:
        log: the run.
        steady_from: start of the metrics window [s].
        n_position: number of position coordinates (the rest are orientation).
    """
    a = log.arrays
    t = a["t"]
    w = t >= steady_from
    out: dict[str, Any] = {
        "rms_eta": _rms(a["eta"][w]),
        "rms_e": _rms(a["e"][w]),
        "max_abs_e": _max_abs(a["e"][w]),
        "mean_F_e": (np.mean(a["F_e"][w], axis=0).tolist() if w.any()
                     else [None] * a["F_e"].shape[1]),
        "max_abs_tau": _max_abs(a["tau"][w]),
        "diverged": bool(log.diverged),
    }
    dev = a["e"] - a["e_ideal"]
    out.update({
        "reason": log.reason,
        "interrupted": bool(log.info.get("interrupted", False)),
        "samples": int(t.size),
        "t_end": float(t[-1]) if t.size else 0.0,
        "window_samples": int(w.sum()),
        "rms_x_minus_ideal": _rms(dev[w]),
        "max_norm_x_minus_ideal_position": (
            float(np.max(np.linalg.norm(dev[w][:, :n_position], axis=1))) if w.any() else None
        ),
        "max_abs_eta": _max_abs(a["eta"][w]),
        "final_e": a["e"][-1].tolist() if t.size else [],
        "final_F_e": a["F_e"][-1].tolist() if t.size else [],
        "max_abs_tau_whole_run": _max_abs(a["tau"]),
        "rms_tau_rate": (
            _rms(np.diff(a["tau"][w], axis=0) / np.diff(t[w])[:, None]) if w.sum() > 1 else []
        ),
        "eta_settling_time_1": settling_time(t, a["eta"], 1.0),
        "wall_time_s": log.wall_time,
    })
    if "nullspace_drift" in a:
        drift = a["nullspace_drift"]
        out["max_nullspace_drift"] = float(np.max(drift)) if drift.size else 0.0
        out["final_nullspace_drift"] = float(drift[-1]) if drift.size else 0.0
    out.update(log.info)
    return out
