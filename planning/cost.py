"""Action costs in the paper's units and robot time from a kinematic model of the UR5e.

Paper cost (unitless; distances in metres, angles in radians):
- pick-n-place: ``max(0.3 + 0.06 * d_xy, 0.3 + 0.06 * 0.6 * |dyaw|)``
- push: ``0.2 + 0.1 * L`` with ``L`` the translation length of the path (m).

Robot time (seconds) is not the paper's PyBullet wall-clock but a documented
model: the tool moves between rest points with trapezoidal speed profiles
(:func:`trapezoid_time`); each action starts and ends at home, as the
percept-plan-act loop does. The two transits (home -> above the pick, above the
place -> home) are joint-space moves timed on the slowest joint
(:mod:`planning.arm.transit`); the short approach, descend, lift, transfer, drag
and retreat segments are straight tool lines. Home is derived from the workspace
(:mod:`planning.cell_layout`) unless the model sets it. The phases are listed by
:meth:`RobotTimeModel.phases`; the simulator times its motions with the same
model, so planner, benchmark and simulation agree.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from planning.actions import Action, translation_length
from planning.arm.tool import DEFAULT_TOOL, Tool
from planning.arm.transit import home_joints, joint_spread, tool_down_joints, tool_rate
from planning.case import PICK_PLACE, Case, Workspace
from planning.cell_layout import default_home, default_home_yaw
from planning.geometry import segment_distance_to_origin, wrap_angle
from planning.seal import action_seal_point, cup_path

PICK_BASE_COST = 0.3
PICK_DISTANCE_COST = 0.06      # per metre
PICK_ROTATION_WEIGHT = 0.6     # metres-equivalent per radian in the pick cost
PUSH_BASE_COST = 0.2
PUSH_LENGTH_COST = 0.1         # per metre of path
#: Metadata key of a dataclass field that is not a key of its own configuration section
#: but copied from the section it names (``RobotTimeModel.tool``: the ``tool`` section).
FROM_SECTION = "from_section"
#: UR5e shoulder offset ``d4`` (m): the wrist point's distance from the pan axis' plane.
SHOULDER_OFFSET = 0.1333


def action_cost(action: Action) -> float:
    """Cost of ``action`` in the paper's units."""
    if action.kind == PICK_PLACE:
        d_xy = float(np.linalg.norm(action.to_pose[:2] - action.from_pose[:2]))
        d_yaw = abs(float(wrap_angle(action.to_pose[2] - action.from_pose[2])))
        return max(PICK_BASE_COST + PICK_DISTANCE_COST * d_xy,
                   PICK_BASE_COST + PICK_DISTANCE_COST * PICK_ROTATION_WEIGHT * d_yaw)
    return PUSH_BASE_COST + PUSH_LENGTH_COST * translation_length(action.path)


def pick_cost_estimate(from_poses: np.ndarray, to_poses: np.ndarray) -> np.ndarray:
    """Vectorised pick-n-place cost for pose pairs ``(k, 3)``; ``(k,)``."""
    d_xy = np.linalg.norm(to_poses[:, :2] - from_poses[:, :2], axis=1)
    d_yaw = np.abs(wrap_angle(to_poses[:, 2] - from_poses[:, 2]))
    return np.maximum(PICK_BASE_COST + PICK_DISTANCE_COST * d_xy,
                      PICK_BASE_COST + PICK_DISTANCE_COST * PICK_ROTATION_WEIGHT * d_yaw)


def push_cost_estimate(from_poses: np.ndarray, to_poses: np.ndarray) -> np.ndarray:
    """Push cost of the straight path (a lower bound on the real path's cost); ``(k,)``."""
    d_xy = np.linalg.norm(to_poses[:, :2] - from_poses[:, :2], axis=1)
    return PUSH_BASE_COST + PUSH_LENGTH_COST * d_xy


def trapezoid_time(distance: float, speed: float, accel: float) -> float:
    """Seconds to travel ``distance`` from rest to rest at most ``speed`` with ``accel``.

    Triangular profile when the distance is too short to reach ``speed``.
    """
    distance = abs(float(distance))
    if distance <= 0.0:
        return 0.0
    if distance >= speed * speed / accel:
        return distance / speed + speed / accel
    return 2.0 * math.sqrt(distance / accel)


def cumulative_yaw(path: np.ndarray) -> np.ndarray:
    """Unwrapped yaw ``(k,)`` along a pose path ``(k, 3)``: each step takes the shorter arc."""
    steps = wrap_angle(np.diff(path[:, 2]))
    return path[0, 2] + np.concatenate([[0.0], np.cumsum(steps)])


def action_tool_yaws(path: np.ndarray, home_yaw: float) -> np.ndarray:
    """Tool yaws ``(k,)`` (rad, unwrapped) along an action's pose path ``(k, 3)``.

    The cup is round, so the grasp yaw is free: it is chosen so that the wrist's
    excursion over the action is centred on ``home_yaw``; the tool then turns with the
    object.
    """
    yaws = cumulative_yaw(np.asarray(path, dtype=float))
    turned = yaws - yaws[0]
    grasp_yaw = home_yaw - 0.5 * (turned.max() + turned.min())
    return grasp_yaw + turned


def tool_yaws_of(action: Action, home_yaw: float) -> np.ndarray:
    """Tool yaws ``(k,)`` (rad, unwrapped) along ``action``'s path: from its recorded
    ``wrist_yaw`` at the seal when it has one (the tool then turns with the object), else
    :func:`action_tool_yaws`'s default."""
    if action.wrist_yaw is None:
        return action_tool_yaws(action.path, home_yaw)
    yaws = cumulative_yaw(np.asarray(action.path, dtype=float))
    return action.wrist_yaw + (yaws - yaws[0])


@dataclass(frozen=True)
class RobotTimeModel:
    """Kinematic timing of the UR5e with a suction cup (all fields documented with units).

    Attributes:
        home: tool position ``(x, y, z)`` (m, base frame) where every action starts and
            ends; ``None`` (the default): ``HOME_HEIGHT`` above the workspace centre
            (:func:`planning.cell_layout.default_home`). The configuration's
            ``cell.home`` sets it.
        home_yaw: tool yaw at home (rad); ``None``: the workspace's rule
            (:func:`planning.cell_layout.default_home_yaw`).
        joint_speed: joint speed (rad/s) of the slowest joint in a joint-space transit
            (URScript ``movej``'s default 1.05).
        joint_accel: joint acceleration (rad/s^2) of a transit (``movej``'s 1.4).
        max_joint_rate: the fastest the shoulder pan and the last wrist joint may turn
            (rad/s) on a straight tool line (transfer, drag): lines near the base that
            turn the tool are slowed to it (:meth:`line_joint_floor`); below the UR5e's
            pi rad/s and the safety envelope's ``max_joint_speed``.
        max_transit_tool_speed: the fastest the cup tip may move (m/s) during a
            joint-space transit under any rest-to-rest profile: a transit that swings
            the tool far from the base is slowed to it (below the envelope's
            ``max_tool_speed``).
        tool_speed: straight tool-line speed (m/s) of approach, descend, lift, transfer,
            place and retreat.
        tool_accel: straight tool-line acceleration (m/s^2).
        push_speed: tool speed while dragging an object on the table (m/s).
        push_accel: tool acceleration while dragging (m/s^2).
        wrist_speed: tool yaw rate (rad/s).
        wrist_accel: tool yaw acceleration (rad/s^2).
        approach_height: height (m) above the table of the pre-grasp point.
        lift_clearance: clearance (m) between the carried object's bottom and the tallest
            object's top while transferring.
        suction_on_s: time (s) to build vacuum after contact.
        suction_off_s: time (s) to release.
        table_z: height (m) of the table surface in the base frame.
        tool: the suction tool whose cup tip (TCP, its full pose in the flange frame) the
            transits' joints are solved for and whose speed they bound
            (:mod:`planning.arm.transit`); not a ``robot_time`` key: the application
            copies the configuration's ``tool`` section here (``FROM_SECTION``), so
            planner, simulator, loopback and arm time the same tool.
    """

    home: tuple[float, float, float] | None = None
    home_yaw: float | None = None
    joint_speed: float = 1.05
    joint_accel: float = 1.4
    max_joint_rate: float = 3.0
    max_transit_tool_speed: float = 0.95
    tool_speed: float = 0.5
    tool_accel: float = 1.0
    push_speed: float = 0.1
    push_accel: float = 0.5
    wrist_speed: float = 1.5
    wrist_accel: float = 3.0
    approach_height: float = 0.13
    lift_clearance: float = 0.05
    suction_on_s: float = 0.3
    suction_off_s: float = 0.2
    table_z: float = 0.0
    tool: Tool = field(default=DEFAULT_TOOL, metadata={FROM_SECTION: "tool"})

    def for_tool(self, tool: Tool | None) -> RobotTimeModel:
        """This model timing ``tool`` (``None``: its own ``tool``): a backend given the
        configured tool times the cup tip it moves."""
        return self if tool is None or tool == self.tool else replace(self, tool=tool)

    def _free(self, distance: float) -> float:
        return trapezoid_time(distance, self.tool_speed, self.tool_accel)

    def _rot(self, angle: float) -> float:
        return trapezoid_time(angle, self.wrist_speed, self.wrist_accel)

    def line_joint_floor(self, a, b, turn: float) -> float:
        """Shortest duration (s) of a straight tool line from ``a`` to ``b`` (xy, m, base
        frame) turning the tool by ``turn`` rad, so that neither the shoulder pan nor the
        last wrist joint exceeds ``max_joint_rate`` on any rest-to-rest profile (peak
        progress rate ``2 / t``).

        With the cup pointing down both joints turn about vertical axes and the tool yaw is
        their difference up to a constant, so ``|dq6/ds| <= |dq1/ds| + |turn|``; the pan
        follows the wrist point's azimuth plus the shoulder offset's angle
        ``acos(d4 / r)``, bounded at the segment's closest approach to the base axis
        ``r_min``: ``|dq1/ds| <= |a x (b - a)| / r_min^2 + |b - a| d4 / (r_min
        sqrt(r_min^2 - d4^2))``. Zero for a vertical line without a turn."""
        p0 = np.asarray(a, dtype=float)[:2]
        d = np.asarray(b, dtype=float)[:2] - p0
        length = float(np.hypot(*d))
        if length < 1e-9 and turn < 1e-9:
            return 0.0
        r_min = max(segment_distance_to_origin(a, b), SHOULDER_OFFSET * 1.05)
        pan = (abs(float(p0[0] * d[1] - p0[1] * d[0])) / r_min ** 2
               + length * SHOULDER_OFFSET / (r_min * np.sqrt(r_min ** 2 - SHOULDER_OFFSET ** 2)))
        return 2.0 * (pan + abs(float(turn))) / self.max_joint_rate

    def home_for(self, workspace: Workspace) -> np.ndarray:
        """``(3,)`` home tool position (m, base frame) for ``workspace``."""
        home = self.home if self.home is not None else default_home(workspace, self.table_z)
        return np.asarray(home, dtype=float)

    def home_yaw_for(self, workspace: Workspace) -> float:
        """Home tool yaw (rad) for ``workspace``."""
        return float(self.home_yaw if self.home_yaw is not None else default_home_yaw(workspace))

    def home_joints_for(self, workspace: Workspace) -> np.ndarray:
        """``(6,)`` joints (rad) at home for ``workspace`` (the model's ``tool``)."""
        return home_joints(workspace, self.home_for(workspace), self.home_yaw_for(workspace),
                           self.tool)

    def joint_time(self, spread: float) -> float:
        """Seconds of a joint-space move whose largest joint change is ``spread`` rad."""
        return trapezoid_time(spread, self.joint_speed, self.joint_accel)

    def transit_time(self, workspace: Workspace, xyz, yaw: float) -> float:
        """Seconds of the joint-space transit between home and the tool-down pose
        (``xyz`` m, ``yaw`` rad, unwrapped from the home yaw as the phase plans are); the
        same either way."""
        q_home = self.home_joints_for(workspace)
        q = tool_down_joints(xyz, yaw, q_home, self.tool, seed_yaw=self.home_yaw_for(workspace))
        # the floor keeps the tool under max_transit_tool_speed on any rest-to-rest profile
        floor = 2.0 * tool_rate(q_home, q, self.tool) / self.max_transit_tool_speed
        return max(self.joint_time(joint_spread(q_home, q)), floor)

    def phases(self, action: Action, case: Case) -> list[tuple[str, float]]:
        """The action's phases ``(name, seconds)`` in execution order. The tool moves
        with the cup's axis at the action's seal point (:func:`planning.seal.cup_path`)."""
        obj = case.objects[action.obj]
        # the cup seals at the grasp height (an object's top; a bowl's inside bottom)
        top = self.table_z + obj.grasp_height
        above = self.table_z + self.approach_height
        path = cup_path(action.path, action_seal_point(action, case))
        start = np.array([*path[0, :2], above])
        end = np.array([*path[-1, :2], above])
        tool_yaws = tool_yaws_of(action, self.home_yaw_for(case.workspace))
        out = [("approach", self.transit_time(case.workspace, start, float(tool_yaws[0]))),
               ("descend", self._free(above - top)),
               ("suction_on", self.suction_on_s)]
        if action.kind == PICK_PLACE:
            # the carried object hangs grasp_height below the cup; its bottom clears the
            # tallest object by lift_clearance
            tallest = max(o.height for o in case.objects)
            transfer_z = max(above, self.table_z + tallest + obj.grasp_height
                             + self.lift_clearance)
            d_xy = float(np.linalg.norm(path[-1, :2] - path[0, :2]))
            d_yaw = abs(float(wrap_angle(path[-1, 2] - path[0, 2])))
            out += [("lift", self._free(transfer_z - top)),
                    ("transfer", max(self._free(d_xy), self._rot(d_yaw),
                                     self.line_joint_floor(path[0], path[-1], d_yaw))),
                    ("place", self._free(transfer_z - top)),
                    ("release", self.suction_off_s)]
        else:
            drag = 0.0
            for a, b in zip(path[:-1], path[1:]):
                d = float(np.linalg.norm(b[:2] - a[:2]))
                r = abs(float(wrap_angle(b[2] - a[2])))
                drag += max(trapezoid_time(d, self.push_speed, self.push_accel), self._rot(r),
                            self.line_joint_floor(a, b, r))
            out += [("drag", drag), ("release", self.suction_off_s)]
        out += [("retreat", self._free(above - top)),
                ("return", self.transit_time(case.workspace, end, float(tool_yaws[-1])))]
        return out

    def action_time(self, action: Action, case: Case) -> float:
        """Total robot time (s) of ``action``."""
        return float(sum(t for _, t in self.phases(action, case)))


@dataclass(frozen=True)
class CostSummary:
    """Totals of a plan: action count, paper cost, robot seconds."""

    actions: int
    cost: float
    robot_time_s: float
    per_action_cost: list[float] = field(default_factory=list)
    per_action_time: list[float] = field(default_factory=list)


def summarise(actions: list[Action], case: Case, model: RobotTimeModel) -> CostSummary:
    """Cost and robot time of a list of actions."""
    costs = [action_cost(a) for a in actions]
    times = [model.action_time(a, case) for a in actions]
    return CostSummary(len(actions), float(sum(costs)), float(sum(times)), costs, times)

