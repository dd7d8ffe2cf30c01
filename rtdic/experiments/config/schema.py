"""The schema of experiment files: every key, its type, default, unit and allowed values.

This is the one description of the YAML format. The loader reads each section through a
:class:`~rtdic.experiments.config.reader.Section` built from a :class:`SectionSpec` here: an unknown
key is refused against this list, and every accessor takes its default, bounds and choices from
the :class:`Key` (a key the loader reads that is not declared here is a programming error). The
key reference (``docs/config.md``, ``rtdic keys``) is rendered from the same objects by
:mod:`rtdic.experiments.config.reference`; ``tests/experiments/test_schema.py`` checks the committed
page against it and that the loader reads every declared key, so the reference cannot drift.
"""

from __future__ import annotations

from rtdic.controllers.nullspace import AUTO_BANDWIDTH_HZ, AUTO_DAMPING_RATIO, AUTO_MAX_SAG_RAD
from rtdic.controllers.registry import CONTROLLER_TYPES
from rtdic.experiments.config.keys import (
    KIND_TEXT,
    REQUIRED,
    Computed,
    Key,
    Required,
    SectionSpec,
)
from rtdic.experiments.config.uncertainty_keys import UNCERTAINTY_SECTIONS
from rtdic.jit import BACKENDS
from rtdic.law.sta import DISCRETIZATIONS
from rtdic.law.tde import ESTIMATORS
from rtdic.model.urdf_edit import MASS_SCALE_RANGE
from rtdic.sim.plant import (
    ENGINES,
    FRICTION_VELOCITY_MIN,
    INTEGRATORS,
    JOINT_FRICTION,
    MAX_SEED,
)
from rtdic.sim.scene import FRICTION_MODELS, SENSORS, TOOL_SHAPES
from rtdic.sim.scene import SHAPES as SCENE_SHAPES

__all__ = ["KIND_TEXT", "REQUIRED", "SECTIONS", "Computed", "Key", "Required", "SectionSpec",
           "spec"]


def _path_keys(what: str, dim: str) -> tuple[Key, ...]:
    """The keys of a path ``x(t)``: a cosine per axis or a constant."""
    return (
        Key("type", ("string",), f"form of the {what}: a cosine per axis or a constant",
            "cosine", choices=("cosine", "constant")),
        Key("offset", ("vector",), "cosine: `offset + amplitude·cos(omega·t + phase)`", REQUIRED,
            "m", shape=dim),
        Key("amplitude", ("vector",), "cosine amplitude", 0.0, "m", shape=dim),
        Key("omega", ("vector",), "cosine angular frequency", 0.0, "rad/s", shape=dim),
        Key("phase", ("vector",), "cosine phase", 0.0, "rad", shape=dim),
        Key("value", ("vector",), "constant: the value (required for `type: constant`)",
            REQUIRED, "m", shape=dim),
        Key("relative", ("boolean",), "offsets/values are relative to the initial tool point",
            False),
    )


TYPES_ALL = tuple(CONTROLLER_TYPES)
"""Every controller type (a key that all accept)."""
_TDE = ("rtdic", "tdic")

#: Every section of an experiment file, by spec name.
SECTIONS: dict[str, SectionSpec] = {s.name: s for s in (
    SectionSpec("", "The top level of an experiment file.", (
        Key("name", ("string",), "the experiment's name (letters, digits, `-`, `_`, `.`); "
            "names the run folder", Computed("the file name without `.yaml`")),
        Key("description", ("string",), "free text, copied into `summary.json`", ""),
        Key("duration", ("number",), "simulated time", REQUIRED, "s", positive=True),
        Key("robot", ("section",), "the robot (see `robot`)", REQUIRED, section="robot"),
        Key("initial", ("section",), "the initial state (see `initial`)", {},
            section="initial"),
        Key("plant", ("section",), "the simulated robot (see `plant`)", {}, section="plant"),
        Key("trajectory", ("section",), "the desired task path `x_d(t)` (see `trajectory`)",
            REQUIRED, section="trajectory"),
        Key("environment", ("section",), "contact (see `environment`)", {"type": "none"},
            section="environment"),
        Key("disturbance", ("section",), "an additive task-space force `d_x(t)` on the plant "
            "(see `disturbance`)", {"type": "none"}, section="disturbance"),
        Key("impedance", ("section",), "the target impedance, eq. (8) (see `impedance`)",
            REQUIRED, section="impedance"),
        Key("metrics", ("section",), "the metrics window (see `metrics`)", {},
            section="metrics"),
        Key("controllers", ("raw",), "the controllers run on the same plant, each a mapping "
            "(see `controllers[]`)", REQUIRED, type_text="list of mappings"),
        Key("uncertainty", ("section",), "distributions that `rtdic montecarlo` samples (see "
            "`uncertainty`); `rtdic run` ignores them and says so", {},
            section="uncertainty"),
        Key("safety", ("section",), "the safety layer between the controllers and the robot "
            "(see `safety`)", {}, section="safety"),
    )),
    SectionSpec("safety", "The safety layer (`rtdic.controllers.safety`): limits on what each "
                "controller commands and on the state it acts on, a watchdog, and the safe "
                "stop any trip commands. Always on in `rtdic drive`; in `rtdic run` only with "
                "`enabled: true` (a run then runs per sample, to show what the limits do).", (
        Key("enabled", ("boolean",), "run the layer in `rtdic run` (`rtdic drive` always "
            "runs it, whatever this says)", False),
        Key("effort", ("raw", "vector"), "joint torque saturation: `urdf` (the URDF's "
            "`<limit effort>`; 0 there means none) or numbers", "urdf", "N·m | N",
            positive=True, shape="joint", type_text="`urdf` or numbers, one per joint"),
        Key("torque_rate", ("vector",), "largest `|Δτ|/T` commanded (franka's `kDeltaTauMax` "
            "is 1 N·m per ms)", 1000.0, "N·m/s | N/s", positive=True, shape="joint"),
        Key("position_margin", ("vector",), "a joint closer than this to a URDF position "
            "limit trips", 0.05, "rad | m", nonneg=True, shape="joint"),
        Key("velocity", ("raw", "vector"), "joint speed limit: `urdf` (`<limit velocity>`; 0 "
            "there means none) or numbers", "urdf", "rad/s | m/s", positive=True,
            shape="joint", type_text="`urdf` or numbers, one per joint"),
        Key("stale_periods", ("integer",), "`rtdic drive`: a state whose sequence number has "
            "not advanced for this many periods trips the watchdog", 3, minimum=1,
            maximum=10000),
        Key("max_misses", ("integer",), "`rtdic drive`: this many consecutive deadline "
            "misses trip the watchdog", 3, minimum=1, maximum=10000),
        Key("stop", ("string",), "the safe stop: `hold` (`τ = g(q) − D q̇`, gravity of the "
            "nominal model) or `zero` (zero torque, for robots whose brakes engage)", "hold",
            choices=("hold", "zero")),
        Key("hold_damping", ("vector",), "`D` of the `hold` stop", 5.0, "N·m·s/rad | N·s/m",
            nonneg=True, shape="joint"),
        Key("stop_duration", ("number",), "how long the safe stop is commanded before the "
            "run ends", 0.5, "s", nonneg=True),
    )),
    SectionSpec("robot", "The robot: a URDF file or an example-robot-data model, its "
                "end-effector frame and task space. The controllers' nominal model.", (
        Key("urdf", ("string",), "a URDF file, relative to the config file; give exactly one "
            "of `urdf` and `example`", REQUIRED, type_text="path"),
        Key("example", ("string",), "an example-robot-data model name (`rtdic robots` lists "
            "them); give exactly one of `urdf` and `example`", REQUIRED),
        Key("ee_frame", ("string", "raw"), "the end-effector frame",
            Computed("required for `urdf`; the example's tool frame")),
        Key("task", ("raw",), "the task space: `pose` (6), `position` (3) or a list of "
            "axes from x, y, z", "pose", type_text="string or list"),
        Key("gravity", ("vector",), "gravity in the world frame", Computed("`[0, 0, -9.81]`"),
            "m/s²", shape="3"),
        Key("package_dirs", ("raw",), "folders that `package://` mesh paths resolve in "
            "(`urdf` robots only)", None, type_text="list of folders"),
        Key("lock_joints", ("raw",), "joints held at their neutral value (removed from the "
            "model)", Computed("none; the example's grippers for examples"),
            type_text="list of joint names"),
        Key("cond_limit", ("number",), "largest condition number of `J M⁻¹ Jᵀ` accepted "
            "before a singularity is reported", 1e8, positive=True),
    )),
    SectionSpec("initial", "The initial state of the plant.", (
        Key("q", ("raw", "vector"), "`auto` (inverse kinematics onto `x_d(0)` from the "
            "robot's reference posture: an example's SRDF posture, a URDF's neutral "
            "configuration; with `relative: true` paths and walls the offsets are from the "
            "tool point at that reference posture, so `q0` is the reference posture moved by "
            "the path's offset at t = 0), one angle or position per joint, or Pinocchio's "
            "configuration (cos, sin per continuous joint)", "auto", "rad | m",
            type_text="`auto` or list", shape="joint"),
        Key("v", ("raw", "vector"), "`auto` (the joint velocity of `ẋ_d(0)`), `zero`, or one "
            "value per joint", "auto", "rad/s | m/s", type_text="`auto`, `zero` or list",
            shape="joint"),
        Key("allow_outside_limits", ("boolean",), "run from a `q` outside the URDF's joint "
            "limits (a note instead of an error; the command-line flag "
            "`--allow-outside-limits` sets it)", False),
    )),
    SectionSpec("trajectory", "The desired task path `x_d(t)` (positions) and, for `pose` "
                "tasks, a constant desired orientation.", (
        *_path_keys("path", "task position axis"),
        Key("orientation", ("raw", "section"), "`pose` tasks: `initial` (the tool's orientation at "
            "`initial.q`) or a mapping (see `trajectory.orientation`)", "initial",
            type_text="`initial` or mapping", section="trajectory.orientation"),
    )),
    SectionSpec("trajectory.orientation", "A constant desired orientation.", (
        Key("rpy", ("vector",), "roll, pitch, yaw (Pinocchio's `rpyToMatrix`)", REQUIRED, "rad",
            shape="3"),
    )),
    SectionSpec("environment", "Contact, computed from the tool point. `spring_wall`: a "
                "spring per task position axis, `F = K_e (x_e − x)` beyond the wall; "
                "`plane_wall`: a plane of any normal (tasks with x, y and z).", (
        Key("type", ("string",), "the contact model (`scene`: real bodies and a tool shape, "
            "MuJoCo's geometric contact; needs `plant.engine: mujoco`)", "none",
            choices=("none", "spring_wall", "plane_wall", "scene")),
        Key("stiffness", ("vector", "number"), "wall stiffness `K_e` (per axis for "
            "`spring_wall`, one number for `plane_wall`)", REQUIRED, "N/m", nonneg=True,
            shape="task position axis"),
        Key("damping", ("vector", "number"), "wall damping (per axis for `spring_wall`, one "
            "number for `plane_wall`)", 0.0, "N·s/m", nonneg=True, shape="task position axis"),
        Key("unilateral", ("boolean",), "the wall only pushes (no force off contact)", True),
        Key("direction", ("vector",), "`spring_wall`: the side the wall fills, +1 or -1 per "
            "axis", 1.0, shape="task position axis"),
        Key("location", ("section",), "the wall's point `x_e(t)`, a path (see "
            "`environment.location`)", REQUIRED, section="environment.location"),
        Key("normal", ("vector",), "`plane_wall`: the plane's normal, pointing out of the "
            "wall", REQUIRED, shape="3"),
        Key("bodies", ("raw",), "`scene`: the fixed bodies, a list of mappings (see "
            "`environment.bodies[]`)", REQUIRED, type_text="list of mappings",
            section="environment.bodies[]"),
        Key("tool", ("section",), "`scene`: the tool's collision shape at the end-effector "
            "frame (see `environment.tool`)", {}, section="environment.tool"),
        Key("friction", ("number",), "`scene`: Coulomb friction coefficient `μ` of the "
            "contact (0: frictionless)", 0.0, nonneg=True),
        Key("solref", ("vector",), "`scene`: MuJoCo's contact `solref` (time constant [s], "
            "damping ratio)", [0.02, 1.0], positive=True, shape="2"),
        Key("solimp", ("vector",), "`scene`: MuJoCo's contact `solimp` (d0, dwidth, width "
            "[m], midpoint, power)", [0.9, 0.95, 0.001, 0.5, 2.0], positive=True, shape="5"),
        Key("friction_model", ("string",), "`scene`: `coulomb` (MuJoCo's contact "
            "frictionless, rtdic's Coulomb law `F_t = −μ F_n tanh(|v_t|/v_s)` at the centre of "
            "pressure) or `mujoco` (MuJoCo's friction cone, which lifts a sliding tool: README, "
            "'Real contact')", "coulomb", choices=FRICTION_MODELS),
        Key("friction_velocity", ("number",), "`scene`, `coulomb`: `v_s` of the Coulomb law "
            "(below it the friction is viscous, slope `μ F_n / v_s`)", 0.01, "m/s",
            positive=True),
        Key("sensor", ("section",), "`scene`: what the measured force reads (see "
            "`environment.sensor`)", {}, section="environment.sensor"),
    )),
    SectionSpec("environment.sensor", "A `scene`'s force measurement: the contact wrench, or "
                "a wrist force-torque sensor.", (
        Key("type", ("string",), "`contact` (the contact wrench on the tool) or `wrist` (the "
            "wrench between the link `frame` and its parent, the tool's weight and inertia "
            "included)", "contact", choices=SENSORS),
        Key("frame", ("string",), "`wrist`: the sensor's URDF link, fixed to the end-effector "
            "frame's joint", Computed("the link carrying the end-effector frame")),
        Key("compensation", ("boolean",), "`wrist`: remove the tool's weight (`tool_mass` at "
            "`tool_com`) from the reading", False),
        Key("tool_mass", ("number",), "`wrist`: the mass below the sensor", 0.0, "kg",
            nonneg=True),
        Key("tool_com", ("vector",), "`wrist`: its centre of mass in the sensor frame", 0.0,
            "m", shape="3"),
    )),
    SectionSpec("environment.bodies[]", "One fixed body of a `scene`.", (
        Key("name", ("string",), "the body's name", Computed("`body<i>`")),
        Key("shape", ("string",), "`box` (half extents `size`) or `plane` (infinite, normal "
            "+z of its pose; `size` only draws it)", "box", choices=SCENE_SHAPES),
        Key("size", ("vector",), "half extents", REQUIRED, "m", nonneg=True, shape="3"),
        Key("position", ("vector",), "the body's centre", REQUIRED, "m", shape="3"),
        Key("rpy", ("vector",), "its orientation: roll, pitch, yaw", 0.0, "rad", shape="3"),
        Key("relative", ("boolean",), "`position` is relative to the initial tool point", True),
    )),
    SectionSpec("environment.tool", "The tool's collision shape, centred on the end-effector "
                "frame (`scene`).", (
        Key("shape", ("string",), "`sphere` or `capsule` (axis along the frame's z)", "sphere",
            choices=TOOL_SHAPES),
        Key("radius", ("number",), "its radius", 0.01, "m", positive=True),
        Key("length", ("number",), "`capsule`: the length of its axis", 0.0, "m", nonneg=True),
    )),
    SectionSpec("environment.location", "The wall's point `x_e(t)`: the same form as the "
                "trajectory's path (3 axes for `plane_wall`).",
                _path_keys("wall location", "task position axis")),
    SectionSpec("plant", "The simulated robot: integrator, noise, divergence limits and its "
                "model's perturbation from the controllers' nominal one.", (
        Key("dt", ("number",), "integrator step; each control period is a whole number of "
            "steps", 0.0005, "s", positive=True),
        Key("integrator", ("string",), "rtdic's own (`rk4`, `semi_implicit_euler`, "
            "`euler`: every stage evaluated by the loop) or, with `engine: mujoco`, MuJoCo's "
            "(`mujoco_rk4`, `mujoco_implicitfast`, `mujoco_euler`: one forward pass per plant "
            "step, MuJoCo integrates; walls, disturbance and joint friction held over each step)",
            "rk4", choices=INTEGRATORS),
        Key("force_noise_std", ("number",), "standard deviation of the measured-force noise "
            "per axis", 0.0, "N", nonneg=True),
        Key("seed", ("integer",), "seed of the noise generator", 0, minimum=0, maximum=MAX_SEED),
        Key("mass_scale", ("number",), "every link's mass and inertia of the plant scaled by "
            "this (model uncertainty)", 1.0, positive=True, minimum=MASS_SCALE_RANGE[0],
            maximum=MASS_SCALE_RANGE[1]),
        Key("payload", ("section",), "a point mass added to the plant (see `plant.payload`)",
            {}, section="plant.payload"),
        Key("max_velocity", ("number",), "a joint speed beyond which the run is declared "
            "diverged", 1e3, "rad/s | m/s", positive=True),
        Key("max_torque", ("number",), "a joint torque beyond which the run is declared "
            "diverged", 1e6, "N·m | N", positive=True),
        Key("backend", ("string",), "`auto` (compiled chain ABA where it applies, else "
            "Pinocchio), `compiled` or `python`", "auto", choices=BACKENDS),
        Key("engine", ("string",), "`pinocchio` (rtdic's plant) or `mujoco` (the optional "
            "extra `rtdic[mujoco]`: MuJoCo's dynamics and geometric contact; compiled, the "
            "loop calls MuJoCo's C functions directly)", "pinocchio", choices=ENGINES),
        Key("joint_friction", ("string",), "`urdf`: the plant applies the URDF's joint "
            "`<dynamics damping friction>` (`τ_f = −d q̇ − F tanh(q̇/v_s)`); `none`: ignored "
            "(the controllers' nominal model never includes it)", "urdf",
            choices=JOINT_FRICTION),
        Key("friction_velocity", ("raw", "number"), "`v_s` of the Coulomb term: `auto` (the "
            f"smallest ≥ {FRICTION_VELOCITY_MIN:g} that the integrator keeps stable) or a number",
            "auto", "rad/s | m/s", positive=True, type_text="`auto` or number"),
    )),
    SectionSpec("plant.payload", "A point mass on one link of the plant only (the controllers "
                "do not know it).", (
        Key("mass", ("number",), "the payload's mass", 0.0, "kg", nonneg=True),
        Key("link", ("string",), "the link that carries it",
            Computed("the end-effector frame's link")),
        Key("xyz", ("vector",), "its position in the link's frame", 0.0, "m", shape="3"),
    )),
    SectionSpec("disturbance", "An additive task-space force on the plant.", (
        Key("type", ("string",), "`none`, `sine` (`amplitude·sin(omega·t + phase)`) or "
            "`constant` (`amplitude`)", "none", choices=("none", "sine", "constant")),
        Key("amplitude", ("vector",), "amplitude per task axis", 0.0, "N | N·m",
            shape="task axis"),
        Key("omega", ("vector",), "`sine`: angular frequency", 0.0, "rad/s", shape="task axis"),
        Key("phase", ("vector",), "`sine`: phase", 0.0, "rad", shape="task axis"),
    )),
    SectionSpec("impedance", "The target impedance `M_m ë + D_m ė + K_m e = −F_e`, eq. (8): "
                "give `D_m` and `K_m`, or `bandwidth_hz` (and `damping_ratio`), which computes "
                "them.", (
        Key("M_m", ("vector",), "target inertia", REQUIRED, "kg | kg·m²", positive=True,
            shape="task axis"),
        Key("D_m", ("vector",), "target damping", Computed("`2 ζ √(K_m M_m)` from "
            "`bandwidth_hz`; else required"), "N·s/m | N·m·s/rad", positive=True,
            shape="task axis"),
        Key("K_m", ("vector",), "target stiffness", Computed("`M_m (2π f)²` from "
            "`bandwidth_hz`; else required"), "N/m | N·m/rad", positive=True,
            shape="task axis"),
        Key("bandwidth_hz", ("vector",), "natural frequency `f` of each axis' target "
            "response, instead of `K_m` and `D_m`", None, "Hz", positive=True,
            shape="task axis"),
        Key("damping_ratio", ("vector",), "damping ratio `ζ` with `bandwidth_hz` (1: "
            "critically damped)", 1.0, positive=True, shape="task axis"),
    )),
    SectionSpec("metrics", "Where the summary metrics are taken.", (
        Key("steady_from", ("number",), "start of the metrics window", Computed("`duration`/2"),
            "s", nonneg=True),
    )),
    SectionSpec("controllers[]", "One controller. `type` chooses the law: " + "; ".join(
        f"`{t.name}`: {t.description}" for t in CONTROLLER_TYPES.values()) + ".", (
        Key("name", ("string",), "its name in logs, figures and `--set` paths",
            Computed("the type"), types=TYPES_ALL),
        Key("type", ("string",), "the controller type", REQUIRED, choices=TYPES_ALL,
            types=TYPES_ALL),
        Key("period", ("number",), "control period `T`", 0.001, "s", positive=True,
            types=TYPES_ALL),
        Key("nullspace", ("raw", "section"), "posture control in the task's null space, for "
            "a task with fewer coordinates than the robot has joints: `auto` (gains scaled "
            "per joint from the nominal `M(q0)`, see `controllers[].nullspace`), `false` (no "
            "null-space term: the joints' motion the task leaves free is uncontrolled) or a "
            "mapping", "auto", type_text="`auto`, `false` or mapping",
            section="controllers[].nullspace", types=TYPES_ALL),
        Key("backend", ("string",), "`auto`, `compiled` or `python` (the law's backend)",
            "auto", choices=BACKENDS, types=TYPES_ALL),
        Key("delay", ("number",), "TDE delay `h`, a whole number of periods", Computed(
            "the period"), "s", positive=True, types=_TDE),
        Key("m_bar", ("raw", "matrix", "section"), "`M̄_x` of eq. (9): a diagonal, an m×m "
            "matrix, `auto` (½ `M_x(q0)` of the nominal model) or `{fraction: F}`", REQUIRED,
            "kg | kg·m²", type_text="`auto`, mapping, number, list or matrix",
            section="controllers[].m_bar", types=_TDE),
        Key("gamma1", ("vector",), "`Γ1` of the GFTE, eq. (14) (give with `gamma2`)",
            Computed("factored from the impedance"), "1/s", positive=True, shape="task axis",
            types=_TDE),
        Key("gamma2", ("vector",), "`Γ2` of the GFTE, eq. (14) (give with `gamma1`)",
            Computed("factored from the impedance"), "1/s²", positive=True, shape="task axis",
            types=_TDE),
        Key("estimator", ("raw", "section"), "the TDE's acceleration estimate: a name or a "
            "mapping (see `controllers[].estimator`)", "velocity_difference",
            type_text="string or mapping", choices=ESTIMATORS,
            section="controllers[].estimator", types=_TDE),
        Key("sta", ("section",), "the super-twisting robust term, eq. (21–22) (see "
            "`controllers[].sta`)", REQUIRED, section="controllers[].sta", types=("rtdic",)),
    )),
    SectionSpec("controllers[].nullspace", "Joint posture stiffness and damping projected "
                "into the task's null space. Without `stiffness`, each joint `i` gets `K_i = "
                "min((2π f)² M_ii + |g_i| / max_sag, (0.1/T)² M_ii)` from the nominal model's "
                "joint inertia diagonal `M_ii` and gravity torque `g_i` at `initial.q` (`T` the "
                "period); without `damping`, `D_i = 2 ζ √(K_i M_ii)`. `rtdic check` prints the "
                "gains.", (
        Key("stiffness", ("vector",), "posture stiffness", Computed("the rule above"),
            "N·m/rad", nonneg=True, shape="joint"),
        Key("damping", ("vector",), "posture damping", Computed("`2 ζ √(K_i M_ii)`"),
            "N·m·s/rad", nonneg=True, shape="joint"),
        Key("bandwidth_hz", ("number",), "natural frequency `f` of each joint's posture "
            "response (without `stiffness`)", AUTO_BANDWIDTH_HZ, "Hz", positive=True),
        Key("damping_ratio", ("number",), "damping ratio `ζ` (without `damping`)",
            AUTO_DAMPING_RATIO, positive=True),
        Key("max_sag", ("number",), "the most the gravity torque may bend a joint (without "
            "`stiffness`)", AUTO_MAX_SAG_RAD, "rad", positive=True),
        Key("posture", ("raw", "vector"), "`initial` (`initial.q`) or a configuration",
            "initial", "rad", type_text="`initial` or list", shape="configuration value"),
    )),
    SectionSpec("controllers[].m_bar", "`M̄_x` as a fraction of the nominal Cartesian inertia "
                "at `q0`.", (
        Key("fraction", ("number",), "`M̄_x = F·M_x(q0)`; `F < 2` (the TDE condition)",
            REQUIRED, positive=True),
    )),
    SectionSpec("controllers[].estimator", "The TDE's acceleration estimate, with an optional "
                "low-pass filter.", (
        Key("type", ("string",), "the estimate", "velocity_difference", choices=ESTIMATORS),
        Key("cutoff_hz", ("number",), "first-order low-pass cutoff of the estimate", None,
            "Hz", positive=True),
    )),
    SectionSpec("controllers[].sta", "Gains `λ1 = γ01 + γ11‖s‖`, `λ2 = γ02 + γ12‖s‖` of "
                "eq. (22) and how the term is sampled.", (
        Key("gains", ("string",), "`explicit` (the four gammas below) or `auto` (chosen for "
            "the TDE's lag, printed by `rtdic check`)", "explicit", choices=("explicit", "auto")),
        Key("discretization", ("string",), "`explicit` (forward Euler, the paper as written) "
            "or `implicit` (backward Euler, chattering-free)", "explicit",
            choices=DISCRETIZATIONS),
        Key("gamma01", ("number",), "constant part of `λ1`", REQUIRED, "m/s² per √(m/s)",
            nonneg=True),
        Key("gamma02", ("number",), "constant part of `λ2`", REQUIRED, "m/s³ per (m/s)",
            nonneg=True),
        Key("gamma11", ("number",), "state-dependent part of `λ1`", REQUIRED, nonneg=True),
        Key("gamma12", ("number",), "state-dependent part of `λ2`", REQUIRED, nonneg=True),
        Key("epsilon", ("number",), "radius of the linear zone of `s/‖s‖` (explicit only)",
            1e-9, "m/s", positive=True),
    )),
)}


SECTIONS.update(UNCERTAINTY_SECTIONS)  # the Monte Carlo distributions, in their own module


def spec(name: str) -> SectionSpec:
    """The section spec called ``name`` (a ``KeyError`` is a programming error)."""
    return SECTIONS[name]
