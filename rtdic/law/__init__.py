"""The paper's equations as functions over arrays: one source for every backend.

Each module holds one group of equations, written in the subset of Python and NumPy that numba
compiles; :mod:`rtdic.jit` compiles them, and the ``"python"`` backend runs the very same
functions uncompiled. Nothing here imports numba or any layer above (only
:mod:`rtdic.errors` and :mod:`rtdic.validation` are allowed).

* :mod:`~rtdic.law.rotation` — ``log3``, task coordinates and errors (pose tasks);
* :mod:`~rtdic.law.gfte` — GFTE, surface and ``a`` (eq. 12–15, 20);
* :mod:`~rtdic.law.tde` — delayed acceleration and the TDE ``N̂`` (eq. 16–18);
* :mod:`~rtdic.law.sta` — super-twisting (eq. 21–22);
* :mod:`~rtdic.law.command` — ``F_u``, ``τ`` and the null-space term (eq. 19, 23);
* :mod:`~rtdic.law.proposed` — the whole step of the proposed law and TDIC;
* :mod:`~rtdic.law.model_based` — the model-based impedance baseline;
* :mod:`~rtdic.law.cartesian` — ``M_x, C_x, g_x`` (eq. 5–7);
* :mod:`~rtdic.law.impedance` — target impedance and ``η`` (eq. 10–11);
* :mod:`~rtdic.law.condition` — ``Ω`` and ``ρ`` (eq. 30);
* :mod:`~rtdic.law.guard` — finite-input and finite-result checks of a step.
"""

from rtdic.law import (
    cartesian,
    command,
    condition,
    gfte,
    guard,
    impedance,
    model_based,
    proposed,
    rotation,
    sta,
    tde,
)

__all__ = ["cartesian", "command", "condition", "gfte", "guard", "impedance", "model_based",
           "proposed", "rotation", "sta", "tde"]
