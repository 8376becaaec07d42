"""PyBullet mirror of the cell: UR5e + suction cup, table, case objects, wrist RGB-D camera.

Entry point: :class:`robot.sim.backend.SimRobot` (registered as ``--robot sim``). The
pure-numpy kinematics (:mod:`robot.sim.kinematics`) import no PyBullet.
"""
