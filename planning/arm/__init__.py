"""The UR5e model every layer shares (pure numpy; no simulator, no sockets).

- :mod:`planning.arm.kinematics` - standard-DH forward kinematics and the analytic inverse;
- :mod:`planning.arm.kinematics_batch` - the same for many configurations at once, Jacobians,
  joint paths followed along a tool path;
- :mod:`planning.arm.mounts` - the nominal tool (cup tip) and wrist-camera mounts on the flange;
- :mod:`planning.arm.transit` - joint-space transits between tool-down poses and their timing;
- :mod:`planning.arm.tool_motion` - timed straight-line tool paths (trapezoidal progress);
- :mod:`planning.arm.phases` - the timed phases of a pick-n-place or a push;
- :mod:`planning.arm.errors` - the faults of a commanded motion (no IK solution, joint limits).

The cost model, the simulator, the URScript driver, the safety envelope, the loopback
controller and calibration all import it; it imports nothing above ``planning``.
"""
