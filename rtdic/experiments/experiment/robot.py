"""``robot``: the controller's model of the arm, from a URDF or an example robot."""

from __future__ import annotations

from pathlib import Path

from rtdic.errors import FrameError, RtdicError, TaskSpaceError
from rtdic.experiments.config.document import ConfigError, resolve_path
from rtdic.experiments.config.reader import Section
from rtdic.model.robot import Robot


def read_robot(sec: Section, base: Path) -> Robot:
    """The ``robot`` section: a URDF (paths relative to ``base``) or an example robot."""
    has_urdf, has_example = sec.has("urdf"), sec.has("example")
    if has_urdf == has_example:
        raise ConfigError(sec.path, "give exactly one of 'urdf' (a file) or 'example' (a name)")
    task = sec.raw("task")  # "pose" by default, as Robot.from_example
    gravity = sec.vector("gravity", 3) if sec.has("gravity") else None
    cond_limit = sec.number("cond_limit")
    lock = sec.raw("lock_joints", None)  # None: the example's default
    if lock is not None and not (isinstance(lock, list) and all(isinstance(j, str) for j in lock)):
        raise ConfigError(f"{sec.path}.lock_joints", "must be a list of joint names")
    try:
        if has_urdf:
            path = resolve_path(sec.string("urdf"), base, f"{sec.path}.urdf")
            sec.resolved["urdf"] = str(path)
            dirs = sec.raw("package_dirs")
            package_dirs = None
            if dirs is not None:
                if not isinstance(dirs, list):
                    raise ConfigError(f"{sec.path}.package_dirs", "must be a list of folders")
                package_dirs = [
                    str(resolve_path(d, base, f"{sec.path}.package_dirs[{i}]", folder=True))
                    for i, d in enumerate(dirs)
                ]
            return Robot.from_urdf(
                path, sec.string("ee_frame"), task, gravity=gravity, package_dirs=package_dirs,
                lock_joints=lock or (), cond_limit=cond_limit,
            )
        if sec.has("package_dirs"):
            raise ConfigError(
                f"{sec.path}.package_dirs",
                "applies to 'urdf' robots only; an example robot's meshes resolve from "
                "example-robot-data's own folder",
            )
        ee = sec.raw("ee_frame", None)
        if ee is not None and not isinstance(ee, str):
            raise ConfigError(f"{sec.path}.ee_frame", "must be a frame name")
        return Robot.from_example(
            sec.string("example"), ee, task, gravity=gravity, lock_joints=lock,
            cond_limit=cond_limit,
        )
    except ConfigError:
        raise
    except FrameError as e:
        raise ConfigError(f"{sec.path}.ee_frame", str(e)) from e
    except TaskSpaceError as e:
        raise ConfigError(f"{sec.path}.task", str(e)) from e
    except RtdicError as e:
        raise ConfigError(sec.path, str(e)) from e
