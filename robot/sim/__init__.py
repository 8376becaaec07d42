"""PyBullet mirror of the cell: UR5e + suction cup, table, case objects, wrist RGB-D camera.

Entry point: :class:`robot.sim.backend.SimRobot` (registered as ``--robot sim``).

Modules, one job each:
- :mod:`planning.arm.kinematics` - UR5e standard-DH FK and analytic IK (pure numpy).
- :mod:`robot.sim.ur5e_urdf` - our own URDF of the arm and the suction cup (``TOOL_LENGTH``).
- :mod:`robot.sim.arm` - the arm body in a physics client, driven kinematically.
- :mod:`robot.sim.convex` - convex decomposition of case polygons.
- :mod:`robot.sim.scene` - table, workspace outline, extruded objects, pose read/write.
- :mod:`robot.sim.suction` - the vacuum as a fixed constraint.
- :mod:`planning.arm.tool_motion` - timed straight-line tool paths (trapezoid progress).
- :mod:`planning.arm.phases` - pick-n-place / push phase plans timed by the robot-time model.
- :mod:`robot.sim.camera` - the wrist D455-like RGB-D camera (TinyRenderer).
- :mod:`robot.sim.backend` - ``SimRobot``: the Robot interface over all of the above.
Only ``backend``, ``arm``, ``scene``, ``suction`` and ``camera`` touch PyBullet, always
through a client object the backend owns.
"""
