"""Defaults for example-robot-data robots: frames, locked joints, postures, the chain's end.

What rtdic assumes for a robot of example-robot-data when the caller does not say, and how it
finds the files of a loader without building its meshes.
"""

from __future__ import annotations

import contextlib
import io
import os
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from rtdic.errors import FrameError


class ExampleDefaults(NamedTuple):
    """What rtdic assumes for one example-robot-data robot when the caller does not say.

    Attributes:
        ee_frame: end-effector frame; ``None`` lets :func:`default_ee_frame` pick the last
            frame of a serial chain.
        lock_joints: joints locked at the reference posture (grippers, fingers).
        posture: reference posture of the full model (before locking, ``nq`` values) used
            instead of the SRDF's, where the SRDF has none or a singular one [rad | m].
        fixed_base: the URDF is a fixed-base arm although the loader attaches a free flyer.
    """

    ee_frame: str | None
    lock_joints: tuple[str, ...] = ()
    posture: tuple[float, ...] | None = None
    fixed_base: bool = False


# The UR arms' SRDF posture is all zeros (stretched out, wrist singular); this one is the elbow-up
# posture with the tool pointing down used by configs/ur5_wall.yaml (cond(J) = 8.2).
_UR_POSTURE = (0.0, -1.2, 1.6, -1.97, -1.57, 0.0)
_PANDA = ExampleDefaults("panda_hand_tcp", ("panda_finger_joint1", "panda_finger_joint2"))

#: Defaults for example-robot-data robots whose end-effector frame, locked joints or
#: reference posture cannot be guessed from the model (grippers, tool frames, singular SRDF
#: postures); ``rtdic robots`` (:mod:`rtdic.model.zoo`, checked by ``tests/model/test_zoo.py``)
#: lists every loader and what it gives.
EXAMPLE_DEFAULTS: dict[str, ExampleDefaults] = {
    "panda": _PANDA,
    "panda_collision": _PANDA._replace(  # its loader's posture is all zeros: Panda's q_neutral
        posture=(0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5708, 0.785398, 0.0, 0.0)
    ),
    "ur3": ExampleDefaults("tool0", posture=_UR_POSTURE),
    "ur5": ExampleDefaults("tool0", posture=_UR_POSTURE),
    "ur10": ExampleDefaults("tool0", posture=_UR_POSTURE),
    "ur3_limited": ExampleDefaults("tool0", posture=_UR_POSTURE),
    "ur5_limited": ExampleDefaults("tool0", posture=_UR_POSTURE),
    "ur10_limited": ExampleDefaults("tool0", posture=_UR_POSTURE),
    "ur3_gripper": ExampleDefaults("tool0", posture=_UR_POSTURE),
    "ur5_gripper": ExampleDefaults("tool0", posture=_UR_POSTURE),
    "kinova": ExampleDefaults("j2s6s200_end_effector"),
    # its SRDF posture folds the arm over its base axis (the tool 5 cm from it): a point 5 cm
    # away is reached by inverse kinematics only at a singular configuration
    "z1": ExampleDefaults("gripperStator", ("jointGripper",),
                          posture=(0.0, 1.5, -1.5, 0.0, 0.0, 0.0, 0.0)),  # the gripper last
    # grippers whose fingers are <mimic> joints: locked, since rtdic does not model the coupling
    "baxter": ExampleDefaults(None, tuple(
        f"{side}_gripper_{finger}_finger_joint" for side in "lr" for finger in "lr"
    )),
    "tiago_pro": ExampleDefaults(None, tuple(
        f"gripper_{side}_{finger}_joint" for side in ("left", "right") for finger in (
            "finger", "inner_finger_left", "fingertip_left", "inner_finger_right",
            "outer_finger_right", "fingertip_right",
        )
    )),
    "bravo7_gripper": ExampleDefaults(
        "grasping_poing", ("bravo_finger1_joint", "bravo_finger2_joint")  # sic, upstream name
    ),
    # the SRDF postures of these arms are stretched out (singular): elbows bent instead
    "talos_arm": ExampleDefaults("gripper_left_base_link", ("gripper_left_joint",),
                                 posture=(0.4, 0.2, -0.3, -1.2, 0.0, 0.2, 0.0)),
    "xarm7": ExampleDefaults("link_eef", posture=(0.0, -0.4, 0.0, 0.9, 0.0, 1.3, 0.0)),
    "finger_edu": ExampleDefaults(None, posture=(0.0, 0.7, -1.4)),
    "asr_twodof": ExampleDefaults(None, posture=(0.5, 1.2)),
    "double_pendulum_simple": ExampleDefaults(None, posture=(0.4, 0.8)),
    # SO-100: Pinocchio cannot lock its jaw joint, which shares the name "gripper" with a link;
    # the jaw stays a joint outside the end effector's chain (held by the null-space term)
    "so100": ExampleDefaults("gripper", posture=(0.0, 0.8, -0.8, -0.6, 0.0, 0.0),
                             fixed_base=True),
    "so101": ExampleDefaults("gripper_frame_link", ("gripper",),
                             posture=(0.0, -0.8, 0.8, 0.6, 0.0, 0.0), fixed_base=True),
}


def example_files(loader_cls: type) -> tuple[str, str, np.ndarray]:
    """URDF path, model folder and SRDF reference posture of an example-robot-data loader.

    Reads the loader's class attributes instead of instantiating it: the loader also builds
    the visual and collision geometry from every mesh, which takes seconds for some arms
    (SO-101: ~9 s) and is not needed here. Loaders that override ``__init__`` are instantiated.
    """
    from example_robot_data.robots_loader import RobotLoader, getModelPath, readParamsFromSrdf

    if "__init__" in vars(loader_cls) or not issubclass(loader_cls, RobotLoader):
        with contextlib.redirect_stdout(io.StringIO()):
            loader = loader_cls()
        q0 = getattr(loader.robot, "q0", pin.neutral(loader.robot.model))
        return loader.df_path, loader.model_path, np.asarray(q0, float)
    lc: Any = loader_cls  # loader classes carry their paths as class attributes
    subpath = os.path.join(lc.path, lc.urdf_subpath, lc.urdf_filename)
    model_path = lc.model_path or getModelPath(subpath)
    df_path = os.path.join(model_path, subpath)
    root = pin.JointModelFreeFlyer() if lc.free_flyer else None
    model = (pin.buildModelFromUrdf(df_path) if root is None
             else pin.buildModelFromUrdf(df_path, root))
    q0 = pin.neutral(model)
    if lc.srdf_filename:
        srdf = os.path.join(model_path, lc.path, lc.srdf_subpath,
                            lc.srdf_filename)
        with contextlib.redirect_stdout(io.StringIO()):
            q0 = readParamsFromSrdf(model, srdf, False, lc.has_rotor_parameters,
                                    lc.ref_posture)
    return df_path, model_path, np.asarray(q0, float)


def default_ee_frame(model: pin.Model) -> str:
    """A sensible end-effector frame for a serial chain: the last frame on the last joint.

    Raises:
        FrameError: when the model is not a single chain, asking the user to pick a frame.
    """
    parents = list(model.parents)[1:]
    is_chain = all(p == i for i, p in enumerate(parents))
    if not is_chain or model.njoints < 2:
        shape = "has no joints" if model.njoints < 2 else "branches (a tree, not a serial chain)"
        raise FrameError(
            "", [f.name for f in model.frames],
            reason=f"no end-effector frame given and {model.name or 'the model'} {shape}, so "
            "none can be chosen; pass ee_frame (YAML: robot.ee_frame) naming one of its frames",
        )
    last = model.njoints - 1
    candidates = [f.name for f in model.frames if f.parentJoint == last]
    return candidates[-1]
