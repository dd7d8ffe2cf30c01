"""The keys an experiment file accepts, per section (unknown keys are errors)."""

TOP_KEYS = (
    "name", "description", "duration", "robot", "initial", "plant", "trajectory", "environment",
    "disturbance", "impedance", "metrics", "controllers",
)
ROBOT_KEYS = (
    "urdf", "example", "ee_frame", "task", "gravity", "package_dirs", "lock_joints", "cond_limit",
)
PLANT_KEYS = (
    "dt", "integrator", "force_noise_std", "seed", "mass_scale", "payload", "max_velocity",
    "max_torque", "backend", "joint_friction", "friction_velocity",
)
