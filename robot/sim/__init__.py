"""PyBullet mirror of the cell: UR5e + suction cup, table, case objects, wrist RGB-D camera.

Entry point: :class:`robot.sim.backend.SimRobot` (registered as ``--robot sim``). The arm's
model (kinematics, mounts, the timed phases of an action, transits) is
:mod:`planning.arm`, shared with the UR driver; this package keeps what needs PyBullet.

Modules, one job each:
- :mod:`robot.sim.ur5e_urdf` - UR's URDF of the arm plus our tool links (cup, camera housing).
- :mod:`robot.sim.arm` - the arm body in a physics client, under velocity-limited joint control.
- :mod:`robot.sim.convex` - convex decomposition of case polygons.
- :mod:`robot.sim.object_models` - collision and visual shapes of the case's objects.
- :mod:`robot.sim.scene` - table, workspace outline, extruded objects, pose read/write.
- :mod:`robot.sim.suction` - the vacuum as a fixed constraint.
- :mod:`robot.sim.camera` - the wrist D455-like RGB-D camera (TinyRenderer).
- :mod:`robot.sim.depth_camera_noise` - the D455 noise model of its frames.
- :mod:`robot.sim.textured_quad` - a flat picture lying in the cell (e.g. a printed board).
- :mod:`robot.sim.backend` - ``SimRobot``: the Robot interface over all of the above.
- :mod:`robot.sim.measure` - a command-line measurement of the simulator on cases.
PyBullet is reached through a client object the backend owns, never a global.
"""
