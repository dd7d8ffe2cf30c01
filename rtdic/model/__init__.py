"""Robot description and kinematics: Pinocchio lives here (no numba).

* :mod:`~rtdic.model.robot` — :class:`Robot`: a fixed-base model, an end-effector frame, a task;
* :mod:`~rtdic.model.examples` — example-robot-data defaults (frames, locked joints, postures);
* :mod:`~rtdic.model.task_space` — task spaces and references;
* :mod:`~rtdic.model.cartesian` — the Cartesian model ``M_x, C_x, g_x`` (eq. 5–7);
* :mod:`~rtdic.model.urdf_check`, :mod:`~rtdic.model.urdf_edit` — URDF validation and edits;
* :mod:`~rtdic.model.ik` — inverse kinematics of the initial state.
"""

from rtdic.model.cartesian import CartesianModel, cartesian_model
from rtdic.model.robot import Robot, TaskKinematics
from rtdic.model.task_space import Reference, TaskSpace

__all__ = ["CartesianModel", "Reference", "Robot", "TaskKinematics", "TaskSpace",
           "cartesian_model"]
