"""The cell's arm poses, shared by every backend: home and the observe pose.

Both follow the workspace (:mod:`planning.cell_layout` states the rule): home is the
robot-time model's home for the case's workspace, the tool pointing down at the home yaw;
the observe pose centres the camera ``observe_height`` above the workspace, looking
straight down at the same yaw. Poses are ``(4, 4)`` cup-tip poses, base frame, m.
"""
from __future__ import annotations

import numpy as np

from planning.arm.kinematics import tool_down_pose
from planning.case import Workspace
from planning.cell_layout import OBSERVE_CAMERA_HEIGHT, workspace_centre
from planning.cost import RobotTimeModel


def home_pose(model: RobotTimeModel, workspace: Workspace) -> np.ndarray:
    """The cup-tip pose at home for ``workspace``."""
    return tool_down_pose(*model.home_for(workspace), model.home_yaw_for(workspace))


def observe_pose(workspace: Workspace, model: RobotTimeModel, T_flange_tool: np.ndarray,
                 T_flange_camera: np.ndarray,
                 observe_height: float = OBSERVE_CAMERA_HEIGHT) -> np.ndarray:
    """The cup-tip pose that puts the camera ``observe_height`` (m) above the table over the
    centre of ``workspace``, looking down at the home yaw, for the given mount."""
    T_tool_camera = np.linalg.inv(T_flange_tool) @ T_flange_camera
    T = tool_down_pose(0.0, 0.0, 0.0, model.home_yaw_for(workspace))
    cx, cy = workspace_centre(workspace)
    target = np.array([cx, cy, model.table_z + observe_height])
    T[:3, 3] = target - T[:3, :3] @ T_tool_camera[:3, 3]
    return T


def observe_height_of(config) -> float:
    """The observe height (m) of the app configuration's ``cell`` section, or the default."""
    cell = getattr(config, "cell", None)
    height = getattr(cell, "observe_height", None)
    return OBSERVE_CAMERA_HEIGHT if height is None else float(height)
