"""A calibration run on a robot: move the camera through the planned views of the board,
capture, detect, solve (:func:`run_calibration`).

The views are planned around where the board is believed to lie (its centre is enough:
the solve itself needs no board pose) with the nominal mount, so the arm poses are
``T_base_camera @ inv(T_flange_camera_nominal) @ T_flange_tool``. A view the arm cannot
reach is skipped with its reason; the others go to :func:`calibration.hand_eye.solve_hand_eye`
with the flange pose the robot reports after the move (not the commanded one).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from calibration.charuco import CharucoTarget, detect_target
from calibration.hand_eye import MIN_VIEWS, CalibrationError, HandEyeResult, solve_hand_eye
from calibration.poses import camera_poses
from robot.errors import NoIKSolutionError


@dataclass
class CalibrationRun:
    """The outcome of :func:`run_calibration`.

    Attributes:
        result: the solve over the reached views (its ``used`` / ``rejected`` indices
            refer to ``reached``).
        reached: indices of the planned views the arm reached.
        unreachable: ``[(planned index, reason)]``.
        planned: the planned camera poses ``(4, 4)``.
    """

    result: HandEyeResult
    reached: list[int]
    unreachable: list[tuple[int, str]] = field(default_factory=list)
    planned: list[np.ndarray] = field(default_factory=list)


def run_calibration(robot, target: CharucoTarget, board_centre: np.ndarray, views: int,
                    rng: np.random.Generator, T_flange_camera_nominal: np.ndarray,
                    T_flange_tool: np.ndarray, progress=None) -> CalibrationRun:
    """Drive ``robot`` (a :class:`~robot.interface.CalibrationMotions`) through ``views``
    planned camera poses around ``board_centre`` ``(3,)`` (base frame, m) and solve.

    ``progress(k, views)`` is called after each view when given.
    Raises :class:`~calibration.hand_eye.CalibrationError` with too few usable views.
    """
    planned = camera_poses(np.asarray(board_centre, dtype=float), rng, views)
    to_tool = np.linalg.inv(T_flange_camera_nominal) @ T_flange_tool
    flanges, seen, reached, unreachable = [], [], [], []
    for k, T_camera in enumerate(planned):
        try:
            robot.reach(T_camera @ to_tool)
        except NoIKSolutionError as exc:
            unreachable.append((k, f"unreachable: {exc.reason}"))
            continue
        frame = robot.capture_here()
        flanges.append(robot.flange_pose())
        seen.append(detect_target(frame.color, frame.intrinsics, target))
        reached.append(k)
        if progress is not None:
            progress(k + 1, views)
    if len(reached) < MIN_VIEWS:
        first = f" (view {unreachable[0][0]}: {unreachable[0][1]})" if unreachable else ""
        raise CalibrationError(f"only {len(reached)} of {views} planned views are reachable, "
                               f"at least {MIN_VIEWS} needed{first}")
    result = solve_hand_eye(flanges, seen)
    return CalibrationRun(result, reached, unreachable, planned)
