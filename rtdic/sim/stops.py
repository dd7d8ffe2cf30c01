"""Why a closed-loop run stops, in words that name the joint, the value and the limit."""

from __future__ import annotations

import numpy as np

from rtdic.errors import DimensionError
from rtdic.sim.interval import BAD_TORQUE, FAST_JOINT, NAN_STATE
from rtdic.sim.plant import Plant

#: Why a run stops, by return code of the interval (the time is that of the state).
STOP_REASONS = {
    BAD_TORQUE: "torque is NaN or exceeds the limit",
    NAN_STATE: "state became NaN",
    FAST_JOINT: "joint speed exceeds the limit",
}


def stop_reason(plant: Plant, code: int, k_done: int, tau: np.ndarray, V: np.ndarray,
                 T: float) -> str:
    """Why the run stopped after sample ``k_done``: the time, the rule and the culprit."""
    if code == BAD_TORQUE:  # sample k_done + 1's torque, before it was logged
        return (f"t = {(k_done + 1) * T:.4f} s: {STOP_REASONS[BAD_TORQUE]}"
                + culprit(plant, tau, plant.settings.max_torque, "tau", ("N·m", "N")))
    reason = f"t = {(k_done + 1) * T:.4f} s: {STOP_REASONS[code]}"
    if code == FAST_JOINT and k_done + 1 < V.shape[0]:
        reason += culprit(plant, V[k_done + 1], plant.settings.max_velocity, "v",
                           ("rad/s", "m/s"))
    return reason


def torque_array(tau: object, nv: int) -> np.ndarray:
    """A controller's torque as a float ``(nv,)`` array, or :class:`DimensionError`."""
    arr = np.ascontiguousarray(tau, dtype=float)
    if arr.shape != (nv,):
        raise DimensionError("tau", (nv,), arr.shape)
    return arr


def culprit(plant: Plant, values: np.ndarray, limit: float, what: str,
             units: tuple[str, str]) -> str:
    """``" (joint NAME: what = X unit, limit L unit)"`` for the first entry beyond ``limit``.

    ``units`` are those of revolute and of prismatic joints.
    """
    bad = np.flatnonzero(~(np.abs(values) <= limit))
    if bad.size == 0:
        return ""
    j = int(bad[0])
    model = plant.robot.model
    joint = next((i for i in range(1, model.njoints)
                  if model.idx_vs[i] <= j < model.idx_vs[i] + model.nvs[i]), None)
    if joint is None:
        return f" (velocity index {j}: {what} = {values[j]:.4g}, limit {limit:g})"
    unit = units[1] if model.joints[joint].shortname().startswith("JointModelP") else units[0]
    return (f" (joint {model.names[joint]!r}: {what} = {values[j]:.4g} {unit}, "
            f"limit {limit:g} {unit})")
