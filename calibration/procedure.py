"""A calibration run on a robot: move the camera through the planned views of the board,
capture, detect, solve (:func:`run_calibration`).

The views are planned around where the board is believed to lie (its centre is enough:
the solve itself needs no board pose) with the nominal mount, so the arm poses are
``T_base_camera @ inv(T_flange_camera_nominal) @ T_flange_tool``. A view the arm cannot
reach, or whose motion the safety envelope refuses (nothing is sent then), is skipped
with its reason; the others go to :func:`calibration.hand_eye.solve_hand_eye` with the
flange pose the robot reports for the frame (not the commanded one): each frame is taken
by the backend's ``capture_still`` once the arm is at rest (on a UR5e: the reported
joint speeds below a threshold), with the flange pose from the joints reported then,
through the forward kinematics that stamps every run's frames.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from calibration.charuco import CharucoTarget, detect_target
from calibration.hand_eye import MIN_VIEWS, CalibrationError, HandEyeResult, solve_hand_eye
from calibration.poses import camera_poses
from planning.errors import BadInputError
from robot.errors import EnvelopeViolation, NoIKSolutionError

#: The format tag of the files ``remp-app calibrate`` writes.
CALIBRATION_FORMAT = "remp-calibration/1"
#: Tolerance of the orthonormality test of a loaded rotation (the file rounds to 1e-9).
RIGID_TOL = 1e-6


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
    Raises :class:`~calibration.hand_eye.CalibrationError` with too few usable views;
    a robot fault (other than a refused view) propagates.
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
        except EnvelopeViolation as exc:
            unreachable.append((k, f"outside the safety envelope: {exc.what}"))
            continue
        frame, T_base_flange = robot.capture_still()
        flanges.append(T_base_flange)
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


def load_mount(path) -> np.ndarray:
    """``T_flange_camera`` ``(4, 4)`` from a ``remp-calibration/1`` file written by
    ``remp-app calibrate``; raises :class:`~planning.errors.BadInputError` naming the file
    and the field when it is not one, or its matrix is not a rigid transform."""

    source = str(path)
    try:
        doc = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise BadInputError(f"cannot read file ({exc.strerror})", source=source) from None
    except UnicodeDecodeError as exc:
        raise BadInputError(f"not UTF-8 text (byte {exc.start})", source=source) from None
    except yaml.YAMLError:
        raise BadInputError("not valid YAML", source=source) from None
    if not isinstance(doc, dict) or doc.get("format") != CALIBRATION_FORMAT:
        raise BadInputError(f"not a {CALIBRATION_FORMAT} file", source=source, field="format")
    raw = doc.get("T_flange_camera")
    numbers = isinstance(raw, list) and all(
        isinstance(row, list) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                      for v in row) for row in raw)
    try:
        if not numbers:  # numpy would also take "1" and true as numbers
            raise TypeError
        T = np.array(raw, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise BadInputError("expected a 4 x 4 matrix of numbers", source=source,
                            field="T_flange_camera") from None
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise BadInputError(f"expected a 4 x 4 matrix, got shape {T.shape}", source=source,
                            field="T_flange_camera")
    R = T[:3, :3]
    if not (np.allclose(R.T @ R, np.eye(3), atol=RIGID_TOL) and np.isclose(np.linalg.det(R), 1.0,
                                                                            atol=RIGID_TOL)
            and np.allclose(T[3], [0, 0, 0, 1])):
        raise BadInputError("not a rigid transform (rotation part not orthonormal, or last row "
                            "not 0 0 0 1)", source=source, field="T_flange_camera")
    return T
