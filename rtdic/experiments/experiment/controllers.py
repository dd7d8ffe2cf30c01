"""``controllers[]``: one controller of an experiment file, built with what it resolved."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from rtdic.controllers import (
    Controller,
    GfteGains,
    ModelBasedImpedanceController,
    Sampling,
    StaGains,
    TargetImpedance,
    TdeImpedanceController,
)
from rtdic.errors import RtdicError, shown
from rtdic.experiments.config.document import ConfigError
from rtdic.experiments.config.reader import Section
from rtdic.experiments.experiment.nullspace import nullspace_info, read_nullspace
from rtdic.experiments.output.runfolder import SAFE_NAME, check_name
from rtdic.law.tde import ESTIMATORS
from rtdic.model.robot import Robot
from rtdic.validation import as_spd_matrix


def read_controller(
    raw: object, i: int, robot: Robot, impedance: TargetImpedance, plant_dt: float,
    lag_of: Callable[[np.ndarray, float], tuple[float, str]] | None = None,
    inertia_at_q0: Callable[[], np.ndarray] | None = None, q0: np.ndarray | None = None,
) -> tuple[Controller, dict[str, Any], Section]:
    """Controller ``i`` of ``controllers[]``, what a run records of it, and its section.

    The section holds what it resolved (gains, ``m_bar``, ``sta``, ``nullspace``).
    """
    where = f"controllers[{i}]"
    if not isinstance(raw, dict):
        raise ConfigError(where, "must be a mapping with at least 'name' and 'type'")
    name_given = raw.get("name")
    if isinstance(name_given, str) and SAFE_NAME.fullmatch(name_given):
        where = f"controllers[{name_given}]"  # errors name the controller, as --set does
    kind = Section({"type": raw.get("type")}, where, "controllers[]").string("type")
    sec = Section(raw, where, "controllers[]", controller_type=kind)
    sec.string("type")
    name = check_name(f"{where}.name", sec.string("name", kind))
    period = sec.number("period")
    if plant_dt > period * (1 + 1e-9):
        raise ConfigError(
            f"{where}.period",
            f"the plant step plant.dt = {plant_dt} s is larger than the control period "
            f"{period} s; the plant must step at least once per control sample",
        )
    n_sub = round(period / plant_dt)
    if abs(n_sub * plant_dt - period) > 1e-9 * period:
        raise ConfigError(
            f"{where}.period",
            f"{period} s is not a whole multiple of plant.dt = {plant_dt} s (torque is held "
            "over whole plant steps)",
        )
    m = robot.task.dim
    ns = read_nullspace(sec, robot, robot.q_neutral if q0 is None else q0, period)
    backend = sec.string("backend")
    info: dict[str, Any] = {"type": kind, "period": period, "nullspace": nullspace_info(ns)}
    try:
        if kind == "impedance":
            sampling = Sampling.create(period, period)
            ctrl: Controller = ModelBasedImpedanceController(
                robot, impedance, sampling, nullspace=ns, name=name,
                backend=backend,  # type: ignore[arg-type]
            )
            info["model"] = "nominal robot model (M_x, c_x, g_x from Pinocchio)"
            return ctrl, info, sec
        delay = sec.number("delay", period)
        try:
            sampling = Sampling.create(period, delay)
        except RtdicError as e:
            raise ConfigError(f"{where}.delay", str(e)) from e
        has_g1, has_g2 = sec.has("gamma1"), sec.has("gamma2")
        if has_g1 != has_g2:
            raise ConfigError(where, "give both gamma1 and gamma2, or neither (then they are "
                                     "factored from the impedance)")
        if has_g1:
            gains = GfteGains.create(sec.vector("gamma1", m), sec.vector("gamma2", m), m)
        else:
            try:
                gains = GfteGains.from_impedance(impedance)
            except RtdicError as e:
                raise ConfigError(f"{where}.gamma1", str(e)) from e
            sec.resolved["gamma1"] = gains.gamma1.tolist()
            sec.resolved["gamma2"] = gains.gamma2.tolist()
        m_bar, m_bar_source = _m_bar(sec, m, inertia_at_q0)
        est = sec.raw("estimator")
        if isinstance(est, str):
            est_kind, cutoff = est, None
            if est_kind not in ESTIMATORS:
                raise ConfigError(f"{where}.estimator", f"{shown(est)} is not one of {ESTIMATORS}")
        else:
            esec = sec.section("estimator")
            est_kind = esec.string("type")
            cutoff = esec.number("cutoff_hz") if esec.has("cutoff_hz") else None
        sta = None
        if kind == "rtdic":
            ssec = sec.section("sta")
            mode = ssec.string("gains")
            disc = ssec.string("discretization")
            if mode == "auto":
                given = [k for k in ("gamma01", "gamma02", "gamma11", "gamma12") if ssec.has(k)]
                if given:
                    raise ConfigError(f"{where}.sta.{given[0]}",
                                      "sta.gains: auto chooses the gammas; remove them")
                if lag_of is None:
                    raise ConfigError(f"{where}.sta.gains", "auto needs the experiment's path")
                tau, why = lag_of(as_spd_matrix(m_bar, m, "m_bar"), sampling.delay)
                if not np.isfinite(tau):
                    raise ConfigError(f"{where}.sta.gains", why)
                sta = StaGains.for_lag(tau, disc)
                for k in ("gamma01", "gamma02", "gamma11", "gamma12"):
                    ssec.resolved[k] = getattr(sta, k)
                ssec.resolved["lag_time_constant_s"] = tau
            else:
                sta = StaGains(
                    ssec.number("gamma01"), ssec.number("gamma02"), ssec.number("gamma11"),
                    ssec.number("gamma12"), ssec.number("epsilon"), disc,
                )
        ctrl = TdeImpedanceController(
            robot, impedance, sampling, m_bar, gains, sta, estimator=est_kind,
            cutoff_hz=cutoff, nullspace=ns, name=name,
            backend=backend,  # type: ignore[arg-type]
        )
    except ConfigError:
        raise
    except RtdicError as e:
        raise ConfigError(where, str(e)) from e
    implied = gains.implied_impedance(impedance.M_m)
    info.update({
        "delay": sampling.delay, "delay_steps": sampling.delay_steps,
        "gamma1": gains.gamma1.tolist(), "gamma2": gains.gamma2.tolist(),
        "gains_source": "factored from impedance" if gains.factored else "explicit",
        "K_p": gains.K_p.tolist(), "K_d": gains.K_d.tolist(),
        "implied_K_m": implied.K_m.tolist(), "implied_D_m": implied.D_m.tolist(),
        "gain_mismatch": gains.mismatch(impedance),
        "m_bar": np.asarray(ctrl.m_bar).tolist(), "m_bar_source": m_bar_source,
        "estimator": est_kind, "estimator_cutoff_hz": cutoff,
        "sta": None if sta is None else {
            "discretization": sta.discretization, "gamma01": sta.gamma01,
            "gamma02": sta.gamma02, "gamma11": sta.gamma11, "gamma12": sta.gamma12,
            "source": "auto (for the TDE's lag)" if mode == "auto" else "explicit",
        },
        "integrators": {
            "e_f": "exact ZOH (F_e held over the period)",
            "int_alpha": "trapezoidal",
            "y": None if sta is None else (
                "forward Euler (explicit)" if sta.discretization == "explicit" else
                "backward Euler with the set-valued sign, closed form (implicit)"),
        },
        "startup": "N_hat = 0 until F_u(t-h) and the estimator's samples exist",
    })
    return ctrl, info, sec


def _m_bar(sec: Section, m: int, inertia_at_q0: Callable[[], np.ndarray] | None
           ) -> tuple[object, str]:
    """``M̄_x``: a diagonal, a matrix, ``auto`` (½ M_x(q0)) or ``{fraction: F}`` (F·M_x(q0)).

    ``M_x(q0)`` is the controller's nominal model's full Cartesian inertia at the initial
    configuration; the resolved matrix replaces the spec in the resolved config.
    """
    spec = sec.raw("m_bar")
    if spec != "auto" and not isinstance(spec, dict):
        return sec.matrix_or_vector("m_bar", m), "given"
    fraction = 0.5
    if isinstance(spec, dict):
        fraction = sec.section("m_bar").number("fraction")
        if not fraction < 2.0:
            raise ConfigError(f"{sec.path}.m_bar.fraction",
                              f"must be < 2 (M_bar < 2 M_x is the TDE condition), got {fraction:g}")
    if inertia_at_q0 is None:
        raise ConfigError(f"{sec.path}.m_bar", "auto needs the experiment's initial state")
    M = fraction * inertia_at_q0()
    sec.resolved["m_bar"] = M.tolist()
    given = "auto" if spec == "auto" else f"{{fraction: {fraction:g}}}"
    return M, f"{fraction:g} M_x(q0) of the nominal model (m_bar: {given})"
