"""``controllers[].nullspace``: the posture term of a redundant task, read from a config.

``auto`` (the default) scales the gains per joint from the nominal model at ``initial.q``
(:meth:`~rtdic.controllers.base.NullSpaceGains.auto`); ``false`` turns the term off; a mapping
gives the gains, or the rule's parameters. :func:`free_joints` says which joints nothing
controls: the ones the task leaves free at ``q0`` when no null-space gain acts on them.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin

from rtdic.controllers.nullspace import NullSpaceGains
from rtdic.errors import ConfigError, RtdicError, shown
from rtdic.experiments.config.reader import Section
from rtdic.model.robot import Robot
from rtdic.sim.interval import nullspace_norm

#: A joint moves in the task's null space when ``(I − J⁺J)_ii`` exceeds this.
FREE_THRESHOLD = 1e-3


def read_nullspace(sec: Section, robot: Robot, q0: np.ndarray, period: float
                   ) -> NullSpaceGains | None:
    """The controller's null-space gains (``None`` for a task that uses every joint)."""
    spec = sec.raw("nullspace")
    where = f"{sec.path}.nullspace"
    if spec is False or spec in ("off", "none"):
        sec.resolved["nullspace"] = False
        return NullSpaceGains.off(robot)
    if spec != "auto" and not isinstance(spec, dict):
        raise ConfigError(where, f"must be auto, false or a mapping, got {shown(spec)}")
    if not robot.is_redundant:
        return None
    try:
        if spec == "auto":
            ns = NullSpaceGains.auto(robot, q0, period)
        else:
            nsec = sec.section("nullspace")
            posture = nsec.raw("posture")
            posture = None if posture == "initial" else nsec.vector("posture", robot.nq)
            stiffness = nsec.vector("stiffness", robot.nv) if nsec.has("stiffness") else None
            ns = NullSpaceGains.auto(robot, q0, period, nsec.number("bandwidth_hz"),
                                     nsec.number("damping_ratio"), nsec.number("max_sag"),
                                     stiffness, posture)
            if nsec.has("damping"):
                given = NullSpaceGains.create(robot, ns.stiffness,
                                              nsec.vector("damping", robot.nv), posture)
                ns = replace(given, source="given" if stiffness is not None else
                             "damping given, stiffness by the auto rule")
            elif stiffness is not None:
                ns = replace(ns, source="stiffness given, damping 2 zeta sqrt(K M_ii(q0))")
    except ConfigError:
        raise
    except RtdicError as e:
        raise ConfigError(where, str(e)) from e
    if ns.is_off:
        ns = replace(ns, source="off (zero gains)")
    return ns


def free_joints(robot: Robot, q0: np.ndarray, nullspace: NullSpaceGains | None
                ) -> list[tuple[str, float]]:
    """Joints that move in the task's null space at ``q0`` with no null-space gain on them.

    Returns:
        ``(joint name, (I − J⁺J)_ii)`` for each such joint (the share of its unit motion the
        task does not see, 1 for a joint the task ignores), largest first; empty when the task
        uses every joint or the null-space term acts on each free one.
    """
    if not robot.is_redundant:
        return []
    data = robot.model.createData()
    J6 = pin.computeFrameJacobian(robot.model, data, np.asarray(q0, float), robot.frame_id,
                                  pin.LOCAL_WORLD_ALIGNED)
    rows, unit = robot.task.rows, np.zeros(robot.nv)
    free = []
    for i, name in enumerate(robot.joint_names):
        unit[:] = 0.0
        unit[i] = 1.0
        share = nullspace_norm(J6, rows, unit) ** 2  # (I − J⁺J)_ii: N is a projector
        acts = nullspace is not None and (nullspace.stiffness[i] > 0 or nullspace.damping[i] > 0)
        if share > FREE_THRESHOLD and not acts:
            free.append((name, share))
    return sorted(free, key=lambda f: -f[1])


def nullspace_info(ns: NullSpaceGains | None) -> dict[str, object] | None:
    """What a run records of the null-space term (``None``: the task uses every joint)."""
    if ns is None:
        return None
    return {"source": ns.source, "stiffness": ns.stiffness.tolist(),
            "damping": ns.damping.tolist(),
            "posture": "initial" if ns.posture is None else ns.posture.tolist()}
