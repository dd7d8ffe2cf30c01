"""Driving a robot: the driver protocol, the real-time loop, the wire format, a simulated robot.

* :mod:`~rtdic.robot_io.driver` — what an adapter implements (:class:`Driver`, :class:`RobotState`);
* :mod:`~rtdic.robot_io.drive` — the real-time loop (:func:`drive`);
* :mod:`~rtdic.robot_io.wire` — the UDP wire format; :mod:`~rtdic.robot_io.udp` — its driver;
* :mod:`~rtdic.robot_io.sim_robot`, :mod:`~rtdic.robot_io.serve` — the config's plant served
  over the wire in its own process (``rtdic robot``);
* :mod:`~rtdic.robot_io.record` — a drive's recording as an ordinary run log.

The safety layer itself is :mod:`rtdic.controllers.safety` (``rtdic run`` uses it too).
"""

from rtdic.robot_io.drive import DriveOptions, DriveRecord, drive
from rtdic.robot_io.driver import Driver, RobotState, check_joints
from rtdic.robot_io.udp import UdpDriver

__all__ = ["DriveOptions", "DriveRecord", "Driver", "RobotState", "UdpDriver", "check_joints",
           "drive"]
