"""Refuse, before any motion, a case the arm cannot serve (``--robot`` decides the cell).

:func:`checked_case` runs :func:`robot.reach.check_case_reach` with the cup mount and the
observe pose of the chosen cell (the simulator's nominal camera mount, or the UR5e cells'
hand-eye calibration when the configuration names one) and returns the case with its
reach annulus set, so the planners sample buffers only where the arm reaches, and with
every object's seal point chosen for the configured cup (:func:`with_seal_points`: an
object whose flat top leaves the cup too little margin is refused).
``plan``, ``validate``, ``run`` and ``record`` call it; a refusal is a
:class:`~planning.errors.BadInputError` (exit 2) naming the object and the pose.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from calibration.procedure import load_mount
from planning.arm.mounts import CUP_RADIUS, T_flange_camera
from planning.arm.tool import DEFAULT_TOOL, PERCEPTION_SPARE_M, Tool
from planning.arm.tool_stack import ToolStack
from planning.case import Case
from planning.errors import BadInputError
from planning.seal import choose_seal_point
from robot.cell_poses import observe_height_of, observe_pose
from robot.reach import check_case_reach
from robot.suction_model import SuctionModel, primitives_from_mass

#: Backends that are the real cell (their camera mount may come from a calibration file).
REAL_CELLS = ("ur5e",)
#: Backends that drive the UR5e driver (the real cell and its loopback stand-in): their
#: first motion is confirmed, ``--power-on`` applies.
UR_CELLS = ("ur5e", "ur5e-loopback")


def check_real_cell(robot: str, config, given: frozenset[str]) -> None:
    """The real cell is told, not defaulted: on ``ur5e`` (:data:`REAL_CELLS`) the
    configuration must give the controller's address (``ur5e.host``, or ``--host``) and
    the table area (``cell.workspace`` among the file's keys ``given``,
    :func:`app.config.given_keys`); else a :class:`BadInputError` naming the key, before
    any socket is opened."""
    if robot not in REAL_CELLS:
        return
    if not config.ur5e.host:
        raise BadInputError("no controller address: set ur5e.host in the configuration "
                            "(--config) or pass --host", source=f"--robot {robot}",
                            field="ur5e.host")
    if "cell.workspace" not in given:
        raise BadInputError("the real cell needs its table area: set cell.workspace "
                            "[x_min, x_max, y_min, y_max] (m, base frame) in the "
                            "configuration (--config)", source=f"--robot {robot}",
                            field="cell.workspace")


def camera_mount(robot: str, config) -> np.ndarray:
    """``(4, 4)`` camera-in-flange transform of the cell ``robot`` names (m): on the UR5e
    cells (:data:`UR_CELLS`, the real arm and its loopback stand-in) the hand-eye
    calibration of ``ur5e.calibration`` when set, else (and in the simulator) the nominal
    mount."""
    calibration = getattr(getattr(config, "ur5e", None), "calibration", None)
    if robot in UR_CELLS and calibration:
        return load_mount(calibration)
    return T_flange_camera()


def tool_stack_of(robot: str, config) -> ToolStack:
    """The tool stack the cell ``robot`` names carries (:mod:`planning.arm.tool_stack`):
    the configured tool and cup (``tool``, ``suction.cup_diameter_m``) and its camera
    mount (:func:`camera_mount`: the calibrated one on the UR5e cells when set)."""
    suction = getattr(config, "suction", None)
    diameter = getattr(suction, "cup_diameter_m", None) or 2 * CUP_RADIUS
    return ToolStack(tool=tool_of(config), cup_radius=float(diameter) / 2.0,
                     camera_mount=camera_mount(robot, config))


def tool_of(config) -> Tool:
    """The configured suction tool (``tool`` section; the nominal one without)."""
    return getattr(config, "tool", None) or DEFAULT_TOOL


def perception_clearance_of(config) -> float:
    """The least distance (m) perception keeps an object frame's origin (its suction
    point) from the outline: the configured cup's reach (``suction.cup_diameter_m`` / 2 +
    ``suction.seal_margin_m``) plus ``PERCEPTION_SPARE_M``
    (:func:`perception.case_builder.build_case`'s ``suction_clearance_m``)."""
    model = getattr(config, "suction", None) or SuctionModel()
    return model.clearance(PERCEPTION_SPARE_M)


def checked_case(case: Case, robot: str, config, source: str | None = None) -> Case:
    """``case`` with ``Workspace.reach`` set, or :class:`BadInputError` (exit 2) when a
    start or goal pose, home or the observe pose is out of the arm's reach."""
    T_tool = tool_of(config).T_flange_tcp()
    case = primitives_by_mass(case, config, source)
    case = with_seal_points(case, config, source)
    observe = observe_pose(case.workspace, config.robot_time, T_tool, camera_mount(robot, config),
                           observe_height_of(config))
    return check_case_reach(case, config.robot_time, T_tool, observe, source)


def with_seal_points(case: Case, config, source: str | None = None) -> Case:
    """``case`` with every object's seal point chosen for the configured cup
    (:func:`planning.seal.choose_seal_point`: with ``suction.seal_tolerance_m`` of margin,
    nearest the footprint's centroid), or a :class:`BadInputError` naming the first object
    whose flat top has too little margin anywhere (a pick and a drag need the same seal:
    it can be neither; refused here, never attempted and retried)."""
    model = getattr(config, "suction", None) or SuctionModel()
    check = model.seal_check()
    objects = []
    for spec in case.objects:
        choice = choose_seal_point(spec, check)
        if not choice.ok:
            x, y = (1000 * v for v in choice.point)
            raise BadInputError(
                f"the {check.cup_diameter_m * 1000:.0f} mm cup has at most "
                f"{choice.margin_m * 1000:.1f} mm of margin on its flat top (at ({x:+.1f}, "
                f"{y:+.1f}) mm, object frame; the seal needs {check.tolerance_m * 1000:.1f} mm, "
                f"suction.seal_tolerance_m): it can be neither picked nor pushed",
                source=source or case.name, obj=spec.name, field="polygon")
        point = (float(choice.point[0]), float(choice.point[1]))
        objects.append(dataclasses.replace(spec, seal_point=point))
    return dataclasses.replace(case, objects=tuple(objects))


def primitives_by_mass(case: Case, config, source: str | None = None) -> Case:
    """``case`` with ``pick_place`` taken from every object whose ``mass`` the configured
    suction cup cannot lift (:func:`robot.suction_model.primitives_from_mass`); objects
    without a mass keep their primitives. An object left with none is a
    :class:`BadInputError` naming it and its ``mass``."""
    model = getattr(config, "suction", None) or SuctionModel()
    accel = config.robot_time.tool_accel
    objects = []
    for spec in case.objects:
        primitives = primitives_from_mass(spec, model, accel)
        if not primitives:
            raise BadInputError(
                f"{spec.mass:g} kg is more than the suction cup lifts "
                f"({model.holding_force_n:.1f} N) and the object may not be pushed",
                source=source or case.name, obj=spec.name, field="mass")
        objects.append(spec if primitives == spec.primitives
                       else dataclasses.replace(spec, primitives=primitives))
    if all(a is b for a, b in zip(objects, case.objects)):
        return case
    return dataclasses.replace(case, objects=tuple(objects))
