"""The cell's fixed arm poses, shared by every backend: home and the observe pose.

Home is the robot-time model's ``home`` (every action starts and ends there) with the
tool pointing down at yaw ``HOME_TOOL_YAW``; at that yaw the wrist camera's image x axis
is the base x axis. The observe pose centres the camera ``OBSERVE_CAMERA_HEIGHT`` above
the workspace, looking straight down. Poses are ``(4, 4)`` cup-tip poses, base frame, m.
"""
from __future__ import annotations

import numpy as np

from planning.case import Workspace
from planning.cost import RobotTimeModel
from robot.sim.kinematics import tool_down_pose

#: Tool yaw (rad) at home and at the observe pose.
HOME_TOOL_YAW = np.pi
#: Height (m) of the camera's optical centre above the table at the observe pose.
OBSERVE_CAMERA_HEIGHT = 0.58


def home_pose(model: RobotTimeModel) -> np.ndarray:
    """The cup-tip pose at home."""
    return tool_down_pose(*model.home, HOME_TOOL_YAW)


def observe_pose(workspace: Workspace, table_z: float, T_flange_tool: np.ndarray,
                 T_flange_camera: np.ndarray) -> np.ndarray:
    """The cup-tip pose that puts the camera ``OBSERVE_CAMERA_HEIGHT`` above the centre of
    ``workspace``, looking down (image x along base x), for the given mount."""
    T_tool_camera = np.linalg.inv(T_flange_tool) @ T_flange_camera
    T = tool_down_pose(0.0, 0.0, 0.0, HOME_TOOL_YAW)
    target = np.array([(workspace.x_min + workspace.x_max) / 2,
                       (workspace.y_min + workspace.y_max) / 2, table_z + OBSERVE_CAMERA_HEIGHT])
    T[:3, 3] = target - T[:3, :3] @ T_tool_camera[:3, 3]
    return T
