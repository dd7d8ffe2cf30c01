"""The TDE condition of the paper over a set of states (eq. 30): ``Ω`` and ``ρ``.

The numbers at one state are :func:`rtdic.law.condition.tde_condition_numbers` (see there for
what ``ρ`` adds to the paper's ``Ω``). For a pose task, whose coordinates mix metres and
radians, ``Ω`` can exceed 1 while ``ρ`` is well below it (``configs/panda_wall.yaml``:
Ω = 1.36, ρ = 0.6).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from rtdic.law.condition import tde_condition_numbers, tde_lag_constant
from rtdic.model.robot import Robot
from rtdic.validation import as_spd_matrix


@dataclass(frozen=True)
class TdeConditionReport:
    """``Ω`` over a set of states.

    Attributes:
        omega: ``Ω`` at each state (spectral norm).
        max_omega: the largest ``Ω``.
        argmax: index of the state where it occurs.
        q_worst: that configuration.
        satisfied: ``max_omega < 1``.
        M_x_eigen_range: smallest and largest eigenvalue of ``M_x`` over the states.
        rho: spectral radius of ``I − M_x⁻¹ M̄_x`` at each state (``≤ omega``).
        max_rho: the largest ``ρ``.
    """

    omega: np.ndarray
    max_omega: float
    argmax: int
    q_worst: np.ndarray
    satisfied: bool
    M_x_eigen_range: tuple[float, float]
    rho: np.ndarray | None = None
    max_rho: float = float("nan")

    def lag(self, delay: float) -> float:
        """Slowest time constant of the TDE's lag along the states [s] (``−h / ln max ρ``)."""
        return tde_lag_constant(self.max_rho, delay)

    @property
    def converges(self) -> bool:
        """Whether the TDE error contracts everywhere on the states (``max ρ < 1``)."""
        return bool(self.max_rho < 1.0)

    def describe(self) -> str:
        """One sentence for a report: ``ρ`` first (what decides), then the paper's ``Ω``."""
        lo, hi = self.M_x_eigen_range
        rho = (f"TDE error contraction per delay max rho = {self.max_rho:.4g} over "
               f"{self.omega.size} states: " + (
                   "the TDE converges" if self.converges else
                   "the TDE CANNOT CONVERGE (rho >= 1: lower m_bar below 2 M_x)"))
        verdict = "satisfied" if self.satisfied else "VIOLATED"
        return (
            f"{rho}; the paper's condition ||M_x^-1 M_bar - I|| < 1 {verdict}: max Omega = "
            f"{self.max_omega:.4g} (Omega >= rho; for pose tasks it mixes metres and radians and "
            f"can exceed 1 while rho < 1) (M_x eigenvalues in [{lo:.4g}, {hi:.4g}])"
        )


def tde_condition(robot: Robot, m_bar: object, qs: Iterable[np.ndarray]) -> TdeConditionReport:
    """Evaluate ``Ω = ‖M_x(q)⁻¹ M̄_x − I‖₂`` and ``ρ`` at each configuration of ``qs`` (eq. 30).

    Runs on the ``"python"`` backend (nothing is compiled: ``rtdic check`` stays instant).

    Args:
        robot: the robot whose true Cartesian inertia matters (the plant's, when known).
        m_bar: ``M̄_x`` as a diagonal or a matrix.
        qs: configurations (velocity does not enter ``M_x``).
    """
    mb = as_spd_matrix(m_bar, robot.task.dim, "m_bar")
    omegas, rhos, eig_lo, eig_hi, q_list = [], [], np.inf, -np.inf, []
    zero_v = np.zeros(robot.nv)
    for q in qs:
        cm = robot.cartesian_model(np.asarray(q, float), zero_v, backend="python")
        w = np.linalg.eigvalsh(cm.M_x)
        eig_lo, eig_hi = min(eig_lo, w[0]), max(eig_hi, w[-1])
        omega, rho = tde_condition_numbers(cm.M_x, mb)
        omegas.append(omega)
        rhos.append(rho)
        q_list.append(np.asarray(q, float))
    om = np.asarray(omegas)
    i = int(np.argmax(om))
    rho_arr = np.asarray(rhos)
    return TdeConditionReport(
        omega=om, max_omega=float(om[i]), argmax=i, q_worst=q_list[i],
        satisfied=bool(om[i] < 1.0), M_x_eigen_range=(float(eig_lo), float(eig_hi)),
        rho=rho_arr, max_rho=float(rho_arr.max()),
    )
