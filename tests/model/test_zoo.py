"""Robot zoo: every fixed-base robot of example-robot-data, loaded and holding a pose.

The tables (what each robot gets, what cannot work and why) are :mod:`rtdic.model.zoo`, which
``rtdic robots`` prints. Every loader of ``example_robot_data.robots_loader.ROBOTS`` is
classified here. A fixed-base robot with a URDF either

* loads with a default end-effector frame (:data:`rtdic.model.robot.EXAMPLE_DEFAULTS`, or the last
  frame of a serial chain), gets a task chosen by the rank ``r`` of its end effector's 6-row
  Jacobian at the reference posture (``r = 6``: ``pose``; ``3 ≤ r < 6``: ``position``;
  ``r = 2``: the two world axes whose Jacobian rows are best conditioned), and holds its pose
  for 1 s under the proposed controller (:func:`hold_pose`), or
* fails with the typed error listed below.

Robots that cannot work, and why:

* ``allegro_right_hand``, ``allegro_left_hand``, ``alex_psyonic_hands`` — ``UrdfError``: link
  inertias violate the triangle inequality (not a physical rigid body).
* ``baxter``, ``alex_nub_hands``, ``alex_sake_hands``, ``tiago_pro``, ``tiago``, ``tiago_dual``,
  ``tiago_no_hand`` — ``FrameError`` asking for
  an end-effector frame: their trees branch (two arms, head, hands), so no default exists. With
  an explicit frame they load (``test_tree_robots_load_with_an_explicit_frame``).
* ``double_pendulum``, ``double_pendulum_continuous`` — ``SingularityError``: their only frames
  on the last joint sit on its axis (there is no tip frame), so the end-effector position does
  not depend on joint 2 and every 2-axis task Jacobian has rank 1.
  (``double_pendulum_simple`` has a tip, ``link3``, and works.)
* every robot whose loader attaches a free flyer (39: quadrupeds, humanoids, aerial robots,
  arms on a vehicle such as ``b1_z1``, ``anymal_kinova``, ``falcon_bravo7_*``,
  ``bluevolta_bravo7_*``; ``talos*`` except ``talos_arm``) — ``RtdicError``: floating base.
  ``so100``/``so101`` are the exception: desk arms whose URDF is fixed-base although their
  loader adds a free flyer (``ExampleDefaults.fixed_base``).

The hold (``hold_pose``): proposed law, ``M̄_x = ½ M_x(q0)`` (the rule of
``configs/ur5_wall.yaml``), ``K_p = 100 s⁻², K_d = 25 s⁻¹`` (``ω_n = 10 rad/s``, ``ζ = 1.25``),
Table I's super-twisting gains, period = delay = 2 ms, plant = the same robot, RK4 at 1 ms,
with the URDF's joint damping and friction (talos_arm, z1: ``d, F`` ≈ 1; panda: ``d`` = 0.003)
except xArm7's, too stiff at 1 ms (:data:`FRICTION_TOO_STIFF`).
Redundant robots get the default null-space posture term, ``nullspace: auto``
(:meth:`rtdic.controllers.NullSpaceGains.auto` at the reference posture: ``K_i = min((2π·3 Hz)²
M_ii + |g_i| / 0.1 rad, (0.1/T)² M_ii)``, ``D_i = 2 √(K_i M_ii)``), what a user gets without a
``nullspace`` block. Bounds: no divergence; final position error < 10 µm, final
orientation error < 0.2 mrad; largest position error over the second < 2 mm and orientation
error < 50 mrad (the start-up transient: ``N̂ = 0`` for the first delay); null-space drift
< 0.2 rad. Measured (README, "Robot zoo"): final errors ≤ 2.8 µm (SO-101) and ≤ 54 µrad
(xArm7: the 12 mrad start-up transient decaying with ``Γ2 = 5 s⁻¹``), transients ≤ 0.9 mm
(SO-101) and ≤ 12 mrad (xArm7), drift ≤ 0.09 rad (SO-100, whose jaw hangs off the chain).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from example_robot_data.robots_loader import ROBOTS

import rtdic
from rtdic.controllers import (
    Sampling,
    StaGains,
    TargetImpedance,
    TdeImpedanceController,
)
from rtdic.errors import FrameError, ParameterError, RtdicError
from rtdic.model.zoo import CANNOT_WORK, TREE_FRAMES, ZOO, floating
from rtdic.model.zoo import choose_task as zoo_task
from rtdic.sim.environment import Disturbance, NoContact
from rtdic.sim.loop import simulate
from rtdic.sim.plant import Plant, PlantSettings
from rtdic.sim.trajectory import Constant, TaskTrajectory

HOLD_S = 1.0
PERIOD_S = 0.002
PLANT_DT_S = 0.001
FINAL_POS_M, FINAL_ROT_RAD = 1e-5, 2e-4
MAX_POS_M, MAX_ROT_RAD = 2e-3, 0.05
MAX_DRIFT_RAD = 0.2
#: Arms whose URDF joint damping is too stiff for the explicit plant at PLANT_DT_S (the plant
#: refuses it, see rtdic.sim.plant.joint_friction): xArm7's d = 2 N·m·s/rad on a 1e-4 kg·m²
#: wrist gives dt·λ = 14.4 at 1 ms; held with plant.joint_friction: none.
FRICTION_TOO_STIFF = {"xarm7"}

FLOATING = sorted(n for n in ROBOTS if floating(n))
FIXED = sorted(n for n in ROBOTS if not floating(n))
WORKING = [n for n in FIXED if n not in CANNOT_WORK]
EXPECTED = ZOO


def choose_task(name: str) -> str | list[str]:
    """The task the rank of the end effector's Jacobian allows at the reference posture."""
    return zoo_task(rtdic.Robot.from_example(name, task=["x"]))


def hold_pose(robot: rtdic.Robot, duration: float = HOLD_S, discretization: str = "explicit"):
    """Hold the pose of ``robot.q_neutral`` under the proposed law; returns the run log."""
    q0 = robot.q_neutral.copy()
    m, npos = robot.task.dim, robot.task.n_position
    cm = robot.cartesian_model(q0, np.zeros(robot.nv))
    omega, zeta = 10.0, 1.25
    impedance = TargetImpedance.create(1.0, 2.0 * zeta * omega, omega**2, m)
    ctrl = TdeImpedanceController(
        robot, impedance, Sampling.create(PERIOD_S, PERIOD_S), 0.5 * cm.M_x,
        sta=StaGains(15.0, 0.1, 0.03, 0.03, discretization=discretization),
        name="proposed",  # a redundant task gets nullspace: auto (NullSpaceGains.auto)
    )
    friction = "none" if robot.name in FRICTION_TOO_STIFF else "urdf"
    plant = Plant(robot, PlantSettings(dt=PLANT_DT_S, joint_friction=friction), NoContact(npos),
                  Disturbance("none", m))
    start = robot.placement(q0)
    reference = TaskTrajectory(
        robot.task, Constant(start.translation[list(robot.task.axes)].copy()),
        start.rotation if robot.task.orientation else None,
    )
    return simulate(plant, ctrl, reference, impedance, duration, q0, np.zeros(robot.nv))


def _spec(task: str | list[str]) -> str | list[str]:
    return task if isinstance(task, str) else list(task)


def test_every_loader_is_classified():
    """Each fixed-base loader either holds a pose here or is listed as unable to, with why."""
    assert sorted(WORKING) == sorted(EXPECTED), "a new example robot: classify it in this module"
    assert set(CANNOT_WORK) <= set(FIXED)


@pytest.mark.parametrize("name", FLOATING)
def test_floating_base_robots_are_refused(name):
    """A loader that attaches a free flyer is refused with a floating-base RtdicError."""
    with pytest.raises(RtdicError, match=f"^example robot '{name}' has a floating base"):
        rtdic.Robot.from_example(name)


@pytest.mark.parametrize("name", sorted(CANNOT_WORK))
def test_robots_that_cannot_work_fail_with_their_typed_error(name):
    """Physically invalid URDFs, trees without a frame and tipless pendulums fail clearly."""
    error, fragment = CANNOT_WORK[name]
    with pytest.raises(error, match=fragment) as info:
        robot = rtdic.Robot.from_example(name, task=choose_task(name))
        robot.cartesian_model(robot.q_neutral, np.zeros(robot.nv))
    if error is FrameError:
        assert "pass ee_frame (YAML: robot.ee_frame)" in str(info.value)
        assert info.value.available and info.value.frame == ""


@pytest.mark.parametrize("name", sorted(TREE_FRAMES))
def test_tree_robots_load_with_an_explicit_frame(name):
    """Given an end-effector frame, a branched robot loads and has a regular Cartesian model."""
    robot = rtdic.Robot.from_example(name, ee_frame=TREE_FRAMES[name], task="pose")
    cm = robot.cartesian_model(robot.q_neutral, np.zeros(robot.nv))
    assert robot.is_redundant and np.all(np.linalg.eigvalsh(cm.M_x) > 0)


@pytest.mark.parametrize("discretization", ["explicit", "implicit"])
@pytest.mark.parametrize("name", WORKING)
def test_robot_holds_its_pose_for_one_second(name, discretization):
    """Default frame, task by Jacobian rank, and a 1 s hold: bounded error, no divergence.

    The same bounds for the explicit and the implicit super-twisting realisations.
    """
    dof, task, frame = EXPECTED[name]
    assert choose_task(name) == task
    robot = rtdic.Robot.from_example(name, task=_spec(task))
    assert (robot.nv, robot.ee_frame) == (dof, frame)
    log = hold_pose(robot, discretization=discretization)
    assert not log.diverged, log.reason
    plant = log.info["backend"]["plant"]  # the chain ABA: revolute, continuous, prismatic joints
    assert plant["used"] == "compiled", plant  # (kinova, bravo7_*: continuous joints, nq > nv)
    assert log.info["loop"] == "fused chunks (rtdic.sim.fused.tde_chunk)"
    e, npos = log.arrays["e"], robot.task.n_position
    assert log.arrays["t"][-1] == pytest.approx(HOLD_S)
    assert np.linalg.norm(e[-1, :npos]) < FINAL_POS_M
    assert np.max(np.linalg.norm(e[:, :npos], axis=1)) < MAX_POS_M
    if robot.task.orientation:
        assert np.linalg.norm(e[-1, npos:]) < FINAL_ROT_RAD
        assert np.max(np.linalg.norm(e[:, npos:], axis=1)) < MAX_ROT_RAD
    if robot.is_redundant:
        assert np.max(log.arrays["nullspace_drift"]) < MAX_DRIFT_RAD
    else:
        assert "nullspace_drift" not in log.arrays


def test_a_joint_pinocchio_cannot_lock_raises_a_typed_error():
    """SO-100's jaw joint shares its name with a link: locking it is refused, not a crash."""
    with pytest.raises(RtdicError, match=r"Pinocchio cannot lock joints \['gripper'\]"):
        rtdic.Robot.from_example("so100", lock_joints=["gripper"], task="position")


def test_a_name_shared_by_a_link_and_a_joint_selects_the_link():
    """Z1's ``gripperStator`` names a fixed joint and a link: the link frame is the end effector."""
    robot = rtdic.Robot.from_example("z1", task="pose")
    frame = robot.model.frames[robot.frame_id]
    assert (frame.name, frame.type) == ("gripperStator", pin.FrameType.BODY)


def test_xarm7_friction_is_refused_at_the_zoo_step():
    """xArm7's URDF damping at 1 ms is refused with its stiffness and the step that would do."""
    robot = rtdic.Robot.from_example("xarm7", task="pose")
    with pytest.raises(ParameterError, match=r"dt\*lambda_max.* = 14\.4 .* Use plant\.dt <= "
                       r"9\.6e-05 s, or plant\.joint_friction: none"):
        Plant(robot, PlantSettings(dt=PLANT_DT_S), NoContact(3), Disturbance("none", 6))
