"""Plain names the test modules share: the repository's paths, the two-link experiment, inputs.

Fixtures live in ``conftest.py`` (pytest finds them by name); everything else a second test
module needs lives here, imported as ``from tests.helpers import CONFIGS``. No test module
imports another test module: a helper used by two of them moves here (or into its package's
``helpers.py``: ``tests/robot_io/helpers.py``, ``tests/viz/helpers.py``, ``tests/fuzz/``).
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np

import rtdic
from rtdic.controllers import (
    ModelBasedImpedanceController,
    Sampling,
    StaGains,
    TargetImpedance,
    TdeImpedanceController,
)

# ----------------------------------------------------------------------------- paths
ROOT = Path(__file__).resolve().parents[1]
"""The repository (the folder of ``pyproject.toml``)."""
CONFIGS = ROOT / "configs"
ROBOTS = ROOT / "robots"
TWO_LINK_URDF = ROBOTS / "two_link" / "two_link.urdf"
"""The paper's two-link arm (eq. 52-54): ee frame ``tip``, task ``[x, y]``, gravity along -y."""
WELDED_ROOT_URDF = ROBOTS / "welded_root" / "welded_root.urdf"
"""A 3-DoF iiwa whose root link is welded to the world (joint friction and damping set)."""
PAPER_CONTACT = CONFIGS / "paper_contact.yaml"
PAPER_FREE = CONFIGS / "paper_free.yaml"
PAPER_TUNED = CONFIGS / "paper_contact_tuned.yaml"
"""The paper's tuned contact study (1 ms period, 0.5 ms plant step)."""


# ----------------------------------------------------------------------------- experiment documents
STA = {"gamma01": 15, "gamma02": 0.1, "gamma11": 0.03, "gamma12": 0.03}
"""The paper's STA gains (Table 1) as a config's ``sta`` section."""

_TWO_LINK_EXPERIMENT: dict[str, Any] = {
    "name": "cfg",
    "duration": 1.0,
    "robot": {"urdf": str(TWO_LINK_URDF), "ee_frame": "tip", "task": ["x", "y"],
              "gravity": [0, -9.8, 0]},
    "plant": {"dt": 0.001},
    "trajectory": {"type": "constant", "value": [0.3, 0.4]},
    "environment": {"type": "spring_wall", "stiffness": 50,
                    "location": {"type": "constant", "value": [0.25, 0.35]}},
    "impedance": {"M_m": 1, "D_m": 35, "K_m": 60},
    "controllers": [
        {"name": "proposed", "type": "rtdic", "period": 0.001, "delay": 0.001, "m_bar": 0.5,
         "sta": STA},
        {"name": "tdic", "type": "tdic", "period": 0.001, "m_bar": 0.5},
        {"name": "impedance", "type": "impedance", "period": 0.001},
    ],
}


def two_link_experiment(**sections: Any) -> dict[str, Any]:
    """A fresh (deep-copied) two-link experiment document, ``sections`` replacing top-level keys.

    The two-link arm (absolute URDF path, so the file may be written anywhere) holds
    ``(0.3, 0.4)`` m against a spring wall at ``(0.25, 0.35)`` m for 1 s, plant step 1 ms, under
    the three controllers ``proposed`` (rtdic with the paper's STA gains), ``tdic`` and
    ``impedance`` (1 ms period). A test that needs another document edits the copy it gets.
    """
    doc = copy.deepcopy(_TWO_LINK_EXPERIMENT)
    doc.update(copy.deepcopy(sections))
    return doc


# ----------------------------------------------------------------------------- controller inputs
CENTER, RADIUS, OMEGA = np.array([0.6, 0.5]), 0.05, 2.0
"""The reference circle of :func:`circle`: centre [m], radius [m], angular rate [rad/s]."""


def circle(t: float) -> rtdic.Reference:
    """Reference: a circle of 5 cm radius at 2 rad/s about (0.6, 0.5) m."""
    c, s = np.cos(OMEGA * t), np.sin(OMEGA * t)
    return rtdic.Reference(
        CENTER + RADIUS * np.array([c, s]),
        RADIUS * OMEGA * np.array([-s, c]),
        -RADIUS * OMEGA**2 * np.array([c, s]),
    )


def contact_force(t: float) -> np.ndarray:
    """A smooth measured interaction force [N] (task coordinates)."""
    return np.array([2.0 * np.sin(3.0 * t), 1.5 * np.cos(2.0 * t)])


Q0, AMP, FREQ = np.array([0.4, 1.2]), np.array([0.3, 0.25]), np.array([2.0, 3.0])
"""The known smooth joint trajectory ``q(t) = Q0 + AMP sin(FREQ t)`` of :func:`joint_trajectory`."""


def joint_trajectory(t):
    """``q, v, a`` of the two-link arm along ``Q0 + AMP sin(FREQ t)`` (``t`` a scalar or array)."""
    t = np.asarray(t, float)[..., None]
    phase = FREQ * t
    return Q0 + AMP * np.sin(phase), AMP * FREQ * np.cos(phase), -AMP * FREQ**2 * np.sin(phase)


KINDS = ("rtdic", "tdic", "impedance")
"""The three controller kinds :func:`make_controller` builds."""
PERIOD = 1e-3
"""Their sampling period [s] (the TDE controllers' delay: two periods)."""


def make_controller(kind: str, robot: rtdic.Robot, backend: str = "auto"):
    """A controller of ``kind`` (:data:`KINDS`) for ``robot``: the paper's gains, 1 ms period."""
    m = robot.task.dim
    imp = TargetImpedance.create(1.0, 35.0, 60.0, m)
    if kind == "impedance":
        return ModelBasedImpedanceController(robot, imp, Sampling.create(PERIOD), backend=backend)
    sta = StaGains(15.0, 0.1, 0.03, 0.03) if kind == "rtdic" else None
    return TdeImpedanceController(robot, imp, Sampling.create(PERIOD, 2 * PERIOD), 0.5, sta=sta,
                                  estimator="position_difference", backend=backend)


def input_samples(n: int = 12) -> list[tuple]:
    """``n`` valid controller calls ``(t, q, v, f_e, ref)`` of the two-link arm, one per period.

    ``q, v`` along :func:`joint_trajectory`, ``f_e`` :func:`contact_force`, ``ref``
    :func:`circle`.
    """
    t = np.arange(n) * PERIOD
    q, v, _ = joint_trajectory(t)
    return [(float(t[k]), q[k].copy(), v[k].copy(), contact_force(t[k]), circle(t[k]))
            for k in range(n)]
