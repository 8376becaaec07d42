"""Can the arm serve this case? Tool-down reach of the UR5e with the cup, checked before motion.

With the cup pointing straight down on a straight tool (the TCP on the flange's z axis,
not tilted), the wrist centre sits a fixed distance above the cup tip, so whether a
tool-down pose has an inverse-kinematics solution depends only on the tip's distance ``r``
from the base's z axis and its height ``z``, not on the azimuth or the yaw (the last wrist
joint turns +-2 pi). Per height the reachable set is an annulus. A configured TCP off the
flange axis or tilted (``tool.tcp_xyz_m`` x/y, ``tool.tcp_rpy_deg`` roll/pitch) puts the
flange beside the tip, on a side that turns with the yaw: a radius then counts as reachable
only if it is at each of ``REACH_YAW_SAMPLES`` yaws around the turn, so the annulus holds
for any yaw the planners choose (to within the samples' spacing). For a
case the heights that matter run from the lowest grasp up to the highest tool height of an
action (a carried object's transfer height above the tallest object), so the case's
**reach annulus** ``(r_min, r_max)`` is

- ``r_max``: the smallest IK boundary radius over those heights (found by bisection on
  the analytic IK, :func:`ik_radius_limit`) less ``REACH_EDGE_MARGIN`` (the elbow is
  singular at full stretch);
- ``r_min``: ``REACH_MIN_RADIUS``, clear of the singular cylinder around the base axis
  (where a UR arm's shoulder pan would have to spin) and of the base itself.

:func:`check_case_reach` refuses a case (``BadInputError``: exit 2, one line naming the
object and the pose) whose start or goal pose lies outside the annulus, or whose home or
observe pose has no IK solution for the mount; :func:`with_reach` hands the annulus to the
planners (``Workspace.reach``), which then sample target poses only inside it. A
transfer's straight line between two reachable points stays inside the outer circle; the
inner one is checked by :func:`check_plan_reach` on the plan's waypoints. Units: metres,
radians, base frame.
"""
from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import numpy as np

from planning.arm.kinematics import ik, ik_all, tool_down_pose
from planning.arm.phases import SEAL_GAP
from planning.case import Case
from planning.cost import RobotTimeModel
from planning.errors import BadInputError
from planning.geometry import segment_distance_to_origin
from robot.errors import NoIKSolutionError, OutOfReachError

#: Smallest distance (m) of the cup tip from the base axis the planners may use.
REACH_MIN_RADIUS = 0.20
#: Distance (m) kept inside the IK boundary at full stretch.
REACH_EDGE_MARGIN = 0.02
#: Bisection resolution (m) of :func:`ik_radius_limit`.
RADIUS_RESOLUTION = 1e-4
#: Slack (m) of the plan check's inner radius: the planners check a drag at samples a few
#: millimetres apart, and a straight segment between two samples outside the cylinder
#: dips towards the axis by micrometres.
PATH_RADIUS_TOL = 1e-3
#: Heights sampled (count) between the lowest and highest tool height of a case.
HEIGHT_SAMPLES = 5


#: Yaws (count, evenly around the turn) at which a radius must be reachable for a TCP off
#: the flange axis or tilted (a straight tool's reach does not depend on the yaw).
REACH_YAW_SAMPLES = 8
#: A TCP whose offset from the flange axis (m) and tilt (rad) are both below this is a
#: straight tool (one yaw checked).
STRAIGHT_TOOL_TOL = 1e-9


def _mount_key(mount) -> tuple:
    """A hashable ``T_flange_tool`` (16 rounded floats) from ``mount``: a tool length (m,
    straight along flange z) or a ``(4, 4)`` cup-tip pose in the flange frame."""
    if np.ndim(mount) == 0:
        T = np.eye(4)
        T[2, 3] = float(mount)
    else:
        T = np.asarray(mount, dtype=float).reshape(4, 4)
    return tuple(round(float(v), 12) for v in T.ravel())


def _is_straight(T_flange_tool: np.ndarray) -> bool:
    offset = float(np.hypot(T_flange_tool[0, 3], T_flange_tool[1, 3]))
    tilt = float(np.arccos(np.clip(T_flange_tool[2, 2], -1.0, 1.0)))
    return offset < STRAIGHT_TOOL_TOL and tilt < STRAIGHT_TOOL_TOL


def _tool_down_reachable(r: float, z: float, key: tuple) -> bool:
    T_flange_tool = np.array(key).reshape(4, 4)
    yaws = [np.pi] if _is_straight(T_flange_tool) else \
        np.pi + np.linspace(0.0, 2.0 * np.pi, REACH_YAW_SAMPLES, endpoint=False)
    to_flange = np.linalg.inv(T_flange_tool)
    for yaw in yaws:
        try:
            if not ik_all(tool_down_pose(0.0, -r, z, float(yaw)) @ to_flange):
                return False
        except OutOfReachError:
            return False
    return True


def ik_radius_limit(z: float, mount) -> float:
    """Largest distance (m) from the base axis at which the cup tip at height ``z`` (m,
    base frame), pointing down, has an IK solution for ``mount``: a tool length (m,
    straight along flange z) or the ``(4, 4)`` cup-tip pose in the flange frame (the
    configured TCP; reachable at every sampled yaw when it is off axis or tilted); 0 when
    none."""
    return _radius_limit(float(z), _mount_key(mount))


@lru_cache(maxsize=256)
def _radius_limit(z: float, key: tuple) -> float:
    lo, hi = 0.0, 1.5
    if not _tool_down_reachable(0.3, z, key):
        # the outer boundary is below 0.3 m (very high or very low tool): search from the axis
        probe = np.linspace(0.14, 0.3, 17)
        ok = [r for r in probe if _tool_down_reachable(float(r), z, key)]
        if not ok:
            return 0.0
        lo = max(ok)
    else:
        lo = 0.3
    while hi - lo > RADIUS_RESOLUTION:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _tool_down_reachable(mid, z, key) else (lo, mid)
    return lo


def tool_heights(case: Case, model: RobotTimeModel) -> tuple[float, float]:
    """Lowest and highest cup-tip heights (m, base frame) of any action on ``case``:
    the lowest grasp (seal) and the highest of the approach height and the transfer
    heights (a carried object clearing the tallest one)."""
    table = model.table_z
    if not case.objects:
        return float(table + SEAL_GAP), float(table + model.approach_height)
    tallest = max(o.height for o in case.objects)
    low = table + min(o.grasp_height for o in case.objects) + SEAL_GAP
    high = table + model.approach_height
    for o in case.objects:
        if o.can_pick:
            high = max(high, table + tallest + o.grasp_height + model.lift_clearance + SEAL_GAP)
    return float(low), float(high)


def case_reach(case: Case, model: RobotTimeModel, mount) -> tuple[float, float]:
    """The case's reach annulus ``(r_min, r_max)`` (m from the base axis) for ``mount``
    (a tool length in m, or the ``(4, 4)`` cup tip in the flange frame:
    :func:`ik_radius_limit`)."""
    low, high = tool_heights(case, model)
    heights = np.linspace(low, high, HEIGHT_SAMPLES)
    r_max = min(ik_radius_limit(round(float(z), 4), mount) for z in heights)
    return (REACH_MIN_RADIUS, float(r_max - REACH_EDGE_MARGIN))


def with_reach(case: Case, reach: tuple[float, float]) -> Case:
    """``case`` with its workspace's ``reach`` set (the planners sample inside it)."""
    return replace(case, workspace=replace(case.workspace, reach=tuple(reach)))


def _pose_text(pose) -> str:
    return f"({pose[0]:.3f}, {pose[1]:.3f}) m"


def check_case_reach(case: Case, model: RobotTimeModel, T_flange_tool: np.ndarray,
                     observe: np.ndarray | None = None, source: str | None = None) -> Case:
    """Refuse a case the arm cannot serve; return it with ``Workspace.reach`` set.

    Args:
        case: the case (start, goal, objects, workspace).
        model: the robot-time model (table height, approach and lift heights, home).
        T_flange_tool: ``(4, 4)`` the cup tip in the flange frame (m).
        observe: ``(4, 4)`` the cup-tip pose of the observe pose for this mount, or
            ``None`` to skip that check.
        source: the file named in errors (default: the case's name).

    Raises:
        BadInputError: one line naming the object and the pose (start or goal), or the
            workspace field for home and the observe pose.
    """
    source = source or case.name
    r_min, r_max = case_reach(case, model, T_flange_tool)
    low, high = tool_heights(case, model)
    for label, poses in (("start", case.start), ("goal", case.goal)):
        for obj, pose in zip(case.objects, poses):
            r = float(np.hypot(pose[0], pose[1]))
            if r > r_max:
                raise BadInputError(
                    f"{label} pose {_pose_text(pose)} is out of the arm's reach: {r:.3f} m from "
                    f"the base axis, the UR5e with the cup reaches {r_max:.3f} m tool-down at "
                    f"heights {low:.2f}-{high:.2f} m", source=source, obj=obj.name, field=label)
            if r < r_min:
                raise BadInputError(
                    f"{label} pose {_pose_text(pose)} is {r:.3f} m from the base axis, inside "
                    f"the arm's singular cylinder (at least {r_min:.2f} m)", source=source,
                    obj=obj.name, field=label)
    try:
        seed = model.home_joints_for(case.workspace)
    except (OutOfReachError, NoIKSolutionError):
        home = model.home_for(case.workspace)
        raise BadInputError(f"home {np.round(home, 3).tolist()} m has no tool-down joint "
                            "solution: set cell.home inside the arm's reach", source=source,
                            field="workspace") from None
    if observe is not None:
        try:
            ik(observe, seed, T_flange_tool=T_flange_tool, keep_branch=True)
        except (OutOfReachError, NoIKSolutionError):
            raise BadInputError(
                f"the observe pose (cup tip at {np.round(observe[:3, 3], 3).tolist()} m, camera "
                "above the workspace centre) is out of the arm's reach: lower "
                "cell.observe_height or move the workspace", source=source,
                field="workspace") from None
    return with_reach(case, (r_min, r_max))


def check_plan_reach(case: Case, actions, reach: tuple[float, float],
                     source: str | None = None) -> None:
    """Refuse a plan whose tool would leave the reach annulus: a waypoint beyond the outer
    circle, or a segment (a drag, a transfer) through the singular cylinder around the
    base axis. Raises :class:`BadInputError` naming the action and the object."""
    for k, action in enumerate(actions):
        path = np.asarray(action.path, dtype=float)[:, :2]
        name = case.objects[action.obj].name
        r = np.hypot(path[:, 0], path[:, 1])
        for i in np.flatnonzero(r > reach[1])[:1]:
            raise BadInputError(
                f"action {k} passes {_pose_text(path[i])}, {r[i]:.3f} m from the base axis, "
                f"beyond the arm's reach {reach[1]:.3f} m", source=source or case.name,
                obj=name, field="path")
        for i in range(len(path) - 1):
            closest = segment_distance_to_origin(path[i], path[i + 1])
            if closest < reach[0] - PATH_RADIUS_TOL:
                raise BadInputError(
                    f"action {k} passes {closest:.3f} m from the base axis between "
                    f"{_pose_text(path[i])} and {_pose_text(path[i + 1])}, inside the singular "
                    f"cylinder (at least {reach[0]:.2f} m)", source=source or case.name,
                    obj=name, field="path")
