"""A 1-DoF robot: Pinocchio returns its 6×1 Jacobians as vectors; every layer takes them."""

from __future__ import annotations

import numpy as np
import yaml

import rtdic

SLIDER = """<robot name="slider">
  <link name="base"/>
  <link name="cart"><inertial><mass value="5.48"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="j" type="prismatic"><parent link="base"/><child link="cart"/>
    <axis xyz="1 0 0"/><limit effort="1000" velocity="100" lower="-10" upper="10"/></joint>
</robot>
"""


def test_slider_kinematics_model_and_closed_loop(tmp_path):
    """Kinematics, the Cartesian model and all three controllers run on a 1-DoF slider."""
    (tmp_path / "slider.urdf").write_text(SLIDER)
    robot = rtdic.Robot.from_urdf(tmp_path / "slider.urdf", "cart", ["x"], gravity=[0, 0, 0])
    kin = robot.kinematics(np.zeros(1), np.array([0.3]))
    assert kin.J.shape == (1, 1) and kin.xdot == np.array([0.3])
    cm = robot.cartesian_model(np.zeros(1), np.array([0.3]))
    np.testing.assert_allclose(cm.M_x, [[5.48]], rtol=1e-12)
    doc = {
        "name": "slider", "duration": 1.0,
        "robot": {"urdf": "slider.urdf", "ee_frame": "cart", "task": ["x"],
                  "gravity": [0, 0, 0]},
        "plant": {"dt": 0.0005},
        "trajectory": {"type": "cosine", "offset": [0.1], "amplitude": [-0.1], "omega": 2.0},
        "disturbance": {"type": "sine", "amplitude": [0.5], "omega": 1.0},
        "impedance": {"M_m": [1], "D_m": [35], "K_m": [60]},
        "metrics": {"steady_from": 0.5},
        "controllers": [
            {"name": "proposed", "type": "rtdic", "period": 0.001, "m_bar": [1.0],
             "sta": {"gains": "auto", "discretization": "implicit"}},
            {"name": "tdic", "type": "tdic", "period": 0.001, "m_bar": [1.0]},
            {"name": "impedance", "type": "impedance", "period": 0.001},
        ],
    }
    (tmp_path / "slider.yaml").write_text(yaml.safe_dump(doc))
    for backend in ("auto", "python"):
        sets = [f"controllers.*.backend={backend}", f"plant.backend={backend}"]
        exp = rtdic.load_experiment(tmp_path / "slider.yaml", sets)
        res = exp.run()
        for name, log in res.logs.items():
            assert not log.diverged, (name, log.reason)
            assert np.all(np.isfinite(log.arrays["tau"]))
            assert np.abs(log.arrays["e"][-1]).max() < 0.05
