"""Geometric contact: real bodies in the robot's world and a tool shape (``environment: scene``).

A :class:`Scene` is an environment whose contact is not a force law of rtdic but the contact
of a physics engine between a tool shape at the end-effector frame and rigid bodies (a box, a
table top, a plane) placed in the world. Only an engine with geometric contact simulates it
(``plant.engine: mujoco``, :mod:`rtdic.sim.mujoco_engine`); the closed loop reads the contact
wrench on the tool from the engine (:func:`rtdic.sim.engine.contact_wrench`) as the true and
the measured ``F_e``.

Contact parameters are MuJoCo's: ``solref = (timeconst, dampratio)`` [s, -] and ``solimp``
(the constraint's impedance), the friction coefficient ``μ`` (``0``: frictionless, MuJoCo's
``condim 1``; else ``condim 3``, an elliptic cone). The surface's stiffness in N/m is not a
parameter of MuJoCo's soft contact (it scales with the effective mass at the contact): runs
report the one they measured (force over penetration).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from rtdic.errors import ParameterError, shown
from rtdic.sim.contact import SCENE, ContactParams
from rtdic.validation import as_vector

SHAPES = ("box", "plane")
"""Body shapes of a scene: ``box`` (half extents ``size``) and ``plane`` (infinite, normal +z of
its pose; ``size`` only draws it)."""

TOOL_SHAPES = ("sphere", "capsule")
"""Tool shapes at the end-effector frame: ``sphere`` (``radius``) and ``capsule`` (``radius``,
``length`` along the frame's z axis, centred on the frame)."""


@dataclass(frozen=True)
class SceneBody:
    """One fixed body of a scene.

    Attributes:
        name: the body's name (unique in the scene).
        shape: ``"box"`` or ``"plane"`` (:data:`SHAPES`).
        size: half extents ``(3,)`` [m] (a plane: its drawn half extents, z ignored).
        position: the body's centre in the world [m] ``(3,)``.
        rotation: its orientation in the world ``(3, 3)``.
    """

    name: str
    shape: str
    size: np.ndarray
    position: np.ndarray
    rotation: np.ndarray

    def __post_init__(self) -> None:
        if self.shape not in SHAPES:
            raise ParameterError(f"scene body {shown(self.name)}: unknown shape "
                                 f"{shown(self.shape)}; use {SHAPES}")
        size = as_vector(self.size, 3, f"scene body {shown(self.name)} size")
        if np.any(size[:2] <= 0) or (self.shape == "box" and size[2] <= 0):
            raise ParameterError(f"scene body {shown(self.name)}: size must be > 0 m, got {size}")
        R = np.asarray(self.rotation, float)
        if R.shape != (3, 3) or not np.allclose(R @ R.T, np.eye(3), atol=1e-9):
            raise ParameterError(f"scene body {shown(self.name)}: rotation must be a 3x3 rotation")
        object.__setattr__(self, "size", size)
        object.__setattr__(self, "position", as_vector(self.position, 3, "position"))
        object.__setattr__(self, "rotation", R.copy())


#: How a scene's friction is simulated (:attr:`Scene.friction_model`).
FRICTION_MODELS = ("coulomb", "mujoco")

#: What the controller's force measurement reads in a scene (:class:`Sensor`).
SENSORS = ("contact", "wrist")


@dataclass(frozen=True)
class Sensor:
    """The scene's force measurement: the contact wrench, or a wrist force-torque sensor.

    Attributes:
        type: ``"contact"`` (the contact wrench on the tool, as if measured at the tool) or
            ``"wrist"`` (the wrench between the link ``frame`` and its parent, as a force-torque
            sensor there reads it: the tool's weight and inertia included).
        frame: the sensor's URDF link, fixed to the end-effector frame's joint; ``""``: the
            link that carries the end-effector frame (for the Panda's TCP: ``panda_hand``).
        compensation: remove the tool's weight (``tool_mass`` at ``tool_com``) from the
            reading.
        tool_mass: the mass below the sensor [kg] (compensation).
        tool_com: its centre of mass in the sensor frame [m] (compensation).
    """

    type: str = "contact"
    frame: str = ""
    compensation: bool = False
    tool_mass: float = 0.0
    tool_com: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        if self.type not in SENSORS:
            raise ParameterError(f"unknown sensor type {shown(self.type)}; use {SENSORS}")
        if not (np.isfinite(self.tool_mass) and self.tool_mass >= 0):
            raise ParameterError(f"sensor tool_mass must be >= 0 kg, got {self.tool_mass}")
        object.__setattr__(self, "tool_com", as_vector(self.tool_com, 3, "tool_com"))


@dataclass(frozen=True)
class Tool:
    """The tool's collision shape, centred on the end-effector frame.

    Attributes:
        shape: ``"sphere"`` or ``"capsule"`` (:data:`TOOL_SHAPES`).
        radius: [m].
        length: capsule: the length of its axis (the frame's z) [m].
    """

    shape: str = "sphere"
    radius: float = 0.01
    length: float = 0.0

    def __post_init__(self) -> None:
        if self.shape not in TOOL_SHAPES:
            raise ParameterError(f"unknown tool shape {shown(self.shape)}; use {TOOL_SHAPES}")
        if not self.radius > 0 or self.length < 0 or (self.shape == "capsule" and
                                                      not self.length > 0):
            raise ParameterError(f"tool radius must be > 0 m (capsule: length > 0 m), got "
                                 f"radius {self.radius}, length {self.length}")


@dataclass
class Scene:
    """An environment of rigid bodies, simulated by an engine's geometric contact.

    Attributes:
        dim: number of task position axes.
        bodies: the fixed bodies.
        tool: the tool's collision shape.
        friction: Coulomb friction coefficient ``μ`` (≥ 0; 0: frictionless).
        solref: MuJoCo's ``(timeconst [s], dampratio)`` of the contact.
        solimp: MuJoCo's ``(d0, dwidth, width [m], midpoint, power)``.
        friction_model: ``"coulomb"`` (default: MuJoCo's contact frictionless, rtdic's
            Coulomb law ``F_t = −μ F_n tanh(|v_t|/v_s) v̂_t`` at the centre of pressure, with
            the normal force of the engine's last forward pass) or ``"mujoco"`` (MuJoCo's own
            soft friction cone, whose normal force rises above the normal constraint's when
            sliding faster than ``≈ μ g · timeconst / 2``, and makes the contact hop:
            README, "Real contact").
        friction_velocity: ``v_s`` of the Coulomb law [m/s] (below it the friction is viscous,
            slope ``μ F_n / v_s``: a tool pushed below ``μ F_n`` creeps).
        sensor: what the controller's measured force reads (:class:`Sensor`).
    """

    dim: int
    bodies: tuple[SceneBody, ...]
    tool: Tool = field(default_factory=Tool)
    friction: float = 0.0
    solref: np.ndarray = field(default_factory=lambda: np.array([0.02, 1.0]))
    solimp: np.ndarray = field(default_factory=lambda: np.array([0.9, 0.95, 0.001, 0.5, 2.0]))
    friction_model: str = "coulomb"
    friction_velocity: float = 0.01
    sensor: Sensor = field(default_factory=Sensor)
    #: A scene has no wall path (the loop's ``x_e`` log stays zero).
    location: ClassVar[None] = None

    def __post_init__(self) -> None:
        if not self.bodies:
            raise ParameterError("a scene needs at least one body")
        names = [b.name for b in self.bodies]
        if len(set(names)) != len(names):
            raise ParameterError(f"scene body names must be unique, got {names}")
        if not (np.isfinite(self.friction) and self.friction >= 0):
            raise ParameterError(f"scene friction must be >= 0, got {self.friction}")
        if self.friction_model not in FRICTION_MODELS:
            raise ParameterError(f"unknown scene friction_model {shown(self.friction_model)}; use "
                                 f"{FRICTION_MODELS}")
        if not (np.isfinite(self.friction_velocity) and self.friction_velocity > 0):
            raise ParameterError(f"scene friction_velocity must be > 0 m/s, got "
                                 f"{self.friction_velocity}")
        self.solref = as_vector(self.solref, 2, "solref")
        self.solimp = as_vector(self.solimp, 5, "solimp")
        if not (self.solref[0] > 0 and self.solref[1] > 0):
            raise ParameterError(f"solref (timeconst, dampratio) must be > 0, got {self.solref}")
        d0, d1, width = self.solimp[:3]
        if not (0 < d0 < 1 and 0 < d1 < 1 and width > 0):
            raise ParameterError(f"solimp needs 0 < d0, dwidth < 1 and width > 0, got "
                                 f"{self.solimp}")
        z = np.zeros(self.dim)
        self.params = ContactParams(SCENE, np.arange(self.dim), False, z, z, z, False, True,
                                    np.zeros(3), 0.0, 0.0)

    def force(self, t: float, x: np.ndarray, xdot: np.ndarray) -> np.ndarray:
        """No force law here: the engine computes the contact (zeros)."""
        return np.zeros(self.dim)

    def force_from(self, x: np.ndarray, xdot: np.ndarray, xe: np.ndarray | None,
                   xe_dot: np.ndarray | None) -> np.ndarray:
        """No force law here: the engine computes the contact (zeros)."""
        return np.zeros(self.dim)

    def location_at(self, t: float) -> None:
        """No wall path."""
        return None
