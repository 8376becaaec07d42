"""Eye-in-hand calibration in the simulated cell: a textured ChArUco board on the table,
the arm driven through the planned views, frames rendered by the wrist camera."""
from __future__ import annotations

import numpy as np

from calibration.charuco import CharucoTarget
from calibration.hand_eye import pose_error
from calibration.poses import board_on_table
from calibration.procedure import run_calibration
from planning.arm.mounts import T_flange_camera, T_flange_tool
from planning.case import Case, Workspace
from robot.interface import CalibrationMotions
from robot.sim.backend import SimRobot

#: Allowed error of the solved mount against the simulator's true one (mm, degrees); the
#: renderer's corner positions are biased by about half a pixel (~0.6 mm at 0.5 m).
MOUNT_TOL = (3.0, 0.5)
#: Views of the 12 planned that must enter the solve.
MIN_USED_VIEWS = 9
#: Error of the nominal mount the views are planned with (m): a realistic CAD offset.
NOMINAL_OFFSET = (0.01, -0.005, 0.004)


def test_calibration_recovers_the_simulated_mount():
    case = Case("calibration", Workspace(-0.36, 0.42, -0.76, -0.24), (), np.zeros((0, 3)),
                np.zeros((0, 3)))
    target = CharucoTarget()
    centre = np.array([0.03, -0.5, 0.0])
    with SimRobot(case) as robot:
        assert isinstance(robot, CalibrationMotions)
        texture = target.texture()
        robot.add_textured_quad(texture.image, texture.px_per_m, texture.origin_px,
                                board_on_table(target.size_m, centre[:2], table_z=0.001))
        nominal = T_flange_camera().copy()
        nominal[:3, 3] += NOMINAL_OFFSET
        run = run_calibration(robot, target, centre, 12, np.random.default_rng(0), nominal,
                              T_flange_tool())
    result = run.result
    # 3 of the 12 views are lost: two where the arm's own wrist and forearm hide the board
    # from the camera (UR's link meshes are that wide), one with too few corners
    assert len(result.used) >= MIN_USED_VIEWS
    assert all(reason == "target not found" or "corners" in reason
               for _, reason in result.rejected)
    mm, deg = pose_error(result.T_flange_camera, T_flange_camera())
    assert mm < MOUNT_TOL[0] and deg < MOUNT_TOL[1], (mm, deg)
    # better than the nominal mount it started from
    assert mm < pose_error(nominal, T_flange_camera())[0]
    assert result.spread_mm < 2 * MOUNT_TOL[0]
