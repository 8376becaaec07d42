"""The tool stack against the objects: the cup, the flange and the camera housing, and the
wrist yaw that keeps them clear of every object.

The stack (:class:`ToolStack`) is three convex parts fixed to the flange (DH frame 6):

- the cup: a cylinder of the cup's radius along the cup's axis (the TCP's z axis) from
  the flange plane to the tip (:class:`planning.arm.tool.Tool`);
- the flange: the wrist's last link, a cylinder of ``FLANGE_RADIUS`` on the flange's axis
  reaching ``FLANGE_DEPTH`` back from the flange plane (:mod:`planning.arm.mounts`);
- the camera housing: a ``CAMERA_HOUSING`` box behind the lens at the camera mount (the
  nominal :func:`planning.arm.mounts.T_flange_camera`, or a calibrated mount).

Each part is kept as its corners in the TCP frame. For a downward tool pose (the tip at
``(x, y, z)``, tool yaw ``yaw``: :func:`planning.arm.kinematics.tool_down_pose`) a part is
a vertical prism: its footprint (the convex hull of its corners' ``x, y``) and the height
of its lowest corner. It hits an object when that prism overlaps the object's prism (its
footprint at its pose, from the table to its ``height``), each grown by
``clearance_m``. This is exact for the housing's box seen from above and conservative
for the cylinders (their hull of 16 points per circle).

Where the stack is checked for an action (:func:`action_clearance`), with the tool yaws
the action's ``wrist_yaw`` gives (:func:`planning.cost.tool_yaws_of`; the wrist turns
with a held object):

- the descent, the seal and the lift above the start pose, and the place, the release
  and the retreat above the goal pose: the tip moves on a vertical line there, so the
  stack is lowest, and its footprint the same, at the seal (the tip
  ``planning.arm.phases.SEAL_GAP`` above the grasp surface): checked there;
- the transfer, at the transfer height (the held object's bottom ``lift_clearance``
  above the tallest object) at both of its ends;
- the drag: at the tip's height of the seal, along the path, every ``DRAG_STEP_M`` of
  the object's travel and ``DRAG_STEP_YAW`` of its turn (the held object's origin moves
  straight, the cup at the seal point around it, as :func:`planning.arm.phases.plan_action`
  drives it);
- the held object itself (its own rim, say a bowl's) against the housing and the flange
  at the seal; it turns with the tool, so that holds for the whole action.

The flange and the housing are checked; the cup is modelled (its footprint is reported)
but not checked against the neighbours here: it seals inside the held object's flat top
with at least ``suction.seal_margin_m`` plus the seal tolerance to the outline
(:mod:`planning.seal`), so the footprint checks of the placements and the swept drags,
which keep the held object off every other one, keep it clear too (checking it with this
module's clearance would refuse tight goals whose objects touch).

Not checked here: the approach and return transits (joint-space moves from and to home,
above ``approach_height``), and the arm's links above the wrist. Heights are metres
above the table; positions metres in the case (base) frame; yaws radians.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import MultiPoint

from planning.actions import Action
from planning.arm.mounts import (CAMERA_HOUSING, CUP_RADIUS, FLANGE_DEPTH, FLANGE_RADIUS,
                                 T_flange_camera)
from planning.arm.tool import DEFAULT_TOOL, Tool
from planning.case import PICK_PLACE, Case
from planning.cost import RobotTimeModel, tool_yaws_of
from planning.geometry import wrap_angle
from planning.seal import action_seal_point

#: Clearance (m) the stack keeps from every object, sideways and above: the worst
#: perception error of an object's pose seen end to end (2.9 mm, ``SEAL_TOLERANCE_M``'s
#: numbers in :mod:`planning.seal`) with 2 mm spare.
STACK_CLEARANCE_M = 0.005
#: Candidate wrist yaws: every ``YAW_STEP`` rad from the default, nearest first, up to a
#: half turn either way.
YAW_STEP = np.radians(15.0)
#: A drag is checked every this much (m) of the object's travel ...
DRAG_STEP_M = 0.005
#: ... and every this much (rad) of its turn.
DRAG_STEP_YAW = np.radians(3.0)
#: Height (m) of the tip above the grasp surface at the seal
#: (``planning.arm.phases.SEAL_GAP``; phases imports this module's users, not the reverse).
SEAL_GAP = 0.002
#: Points per circle of a cylinder's hull.
CIRCLE_POINTS = 16

CUP, FLANGE, CAMERA = "cup", "flange", "camera"
#: How a hit is reported: the part's name in messages.
PART_NAMES = {CUP: "the cup", FLANGE: "the flange", CAMERA: "the arm's camera"}


def _circle(radius: float, z: float) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * np.pi, CIRCLE_POINTS, endpoint=False)
    # the polygon circumscribes the circle, so its hull covers the cylinder
    r = radius / np.cos(np.pi / CIRCLE_POINTS)
    return np.column_stack([r * np.cos(a), r * np.sin(a), np.full(CIRCLE_POINTS, z)])


def _to(T: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ T[:3, :3].T + T[:3, 3]


@dataclass(frozen=True)
class _Part:
    name: str
    hull: np.ndarray        # (m, 2) footprint corners in the TCP frame's x, y (m)
    below_tip: float        # how far (m) its lowest corner lies below the tip (<0: above)


@dataclass(frozen=True, eq=False)
class ToolStack:
    """The cup, the flange and the camera housing of the configured cell.

    Attributes:
        tool: the configured tool (the cup tip's pose on the flange).
        cup_radius: the cup's radius (m).
        camera_mount: ``(4, 4)`` the camera (OpenCV frame) in the flange frame: nominal
            :func:`~planning.arm.mounts.T_flange_camera` when ``None``, or a calibrated one.
        clearance_m: the clearance kept from every object (m, ``STACK_CLEARANCE_M``).
    """

    tool: Tool = DEFAULT_TOOL
    cup_radius: float = CUP_RADIUS
    camera_mount: np.ndarray | None = None
    clearance_m: float = STACK_CLEARANCE_M
    parts: tuple = field(init=False, repr=False)

    def __post_init__(self):
        T_ft = self.tool.T_flange_tcp()
        T_tf = np.linalg.inv(T_ft)
        mount = T_flange_camera() if self.camera_mount is None \
            else np.asarray(self.camera_mount, dtype=float).reshape(4, 4)
        axis = T_ft[:3, 2]
        length = float(T_ft[2, 3] / axis[2])          # tip to the flange plane
        cup = _to(T_tf, np.vstack([_to(T_ft, _circle(self.cup_radius, 0.0)),
                                   _to(T_ft, _circle(self.cup_radius, -length))]))
        flange = _to(T_tf, np.vstack([_circle(FLANGE_RADIUS, 0.0),
                                      _circle(FLANGE_RADIUS, -FLANGE_DEPTH)]))
        hx, hy, hd = CAMERA_HOUSING[0] / 2.0, CAMERA_HOUSING[1] / 2.0, CAMERA_HOUSING[2]
        box = np.array([[sx * hx, sy * hy, z] for sx in (-1, 1) for sy in (-1, 1)
                        for z in (0.0, -hd)])                # behind the lens: camera -z
        camera = _to(T_tf @ mount, box)
        parts = []
        for name, pts in ((CUP, cup), (FLANGE, flange), (CAMERA, camera)):
            hull = np.asarray(MultiPoint(pts[:, :2]).convex_hull.exterior.coords)[:-1]
            parts.append(_Part(name, hull, float(pts[:, 2].max())))
        object.__setattr__(self, "parts", tuple(parts))

    def lowest_above_tip(self, include_cup: bool = False) -> float:
        """How high (m) above the tip the lowest corner of the flange and the housing (and
        the cup when ``include_cup``) lies: an object lower than the tip's height plus this
        less ``clearance_m`` cannot be hit."""
        return min(-p.below_tip for p in self.parts if include_cup or p.name != CUP)

    def footprints(self, x: float, y: float, yaw: float) -> list[tuple[str, object, float]]:
        """``[(part, footprint, below_tip)]``: each part's footprint (a shapely polygon,
        m, base frame) for the downward tool tip at ``(x, y)`` with tool yaw ``yaw``
        (``R = Rz(yaw) Rx(pi)``: a TCP-frame point ``(u, v)`` lies at
        ``(x + c u + s v, y + s u - c v)``) and how far its lowest corner is below the tip."""
        c, s = np.cos(yaw), np.sin(yaw)
        out = []
        for p in self.parts:
            u, v = p.hull[:, 0], p.hull[:, 1]
            out.append((p.name, shapely.polygons(np.column_stack([x + c * u + s * v,
                                                                  y + s * u - c * v])),
                        p.below_tip))
        return out


DEFAULT_STACK = ToolStack()


@dataclass(frozen=True)
class Obstacle:
    """An object's prism: ``footprint`` (shapely, base frame) from the table to
    ``height`` (m)."""

    name: str
    footprint: object
    height: float


def hit_at(stack: ToolStack, x: float, y: float, tip_z: float, yaw: float,
           obstacles: list[Obstacle], parts=(FLANGE, CAMERA)) -> tuple[str, str] | None:
    """``(part, object name)`` of the first of ``parts`` that hits one of ``obstacles``
    with the tool tip at ``(x, y)``, ``tip_z`` m above the table, tool yaw ``yaw``; or
    ``None``. The default parts are the flange and the housing (see the module's note on
    the cup)."""
    if not obstacles:
        return None
    g = stack.clearance_m
    for name, poly, below in stack.footprints(x, y, yaw):
        if name not in parts:
            continue
        bottom = tip_z - below
        for ob in obstacles:
            if ob.height + g > bottom and shapely.dwithin(poly, ob.footprint, g):
                return name, ob.name
    return None


@dataclass(frozen=True)
class Clearance:
    """What :func:`action_clearance` found: ``hit`` ``None`` when the stack clears every
    object, else ``(part, object name, phase)``."""

    hit: tuple[str, str, str] | None

    @property
    def ok(self) -> bool:
        return self.hit is None

    def describe(self) -> str:
        if self.hit is None:
            return "clear"
        part, name, phase = self.hit
        return f"{PART_NAMES[part]} would hit {name!r} ({phase})"


def _obstacles(case: Case, state: np.ndarray, skip: int, above: float) -> list[Obstacle]:
    """The objects other than ``skip`` taller than ``above`` (m) less the clearance."""
    return [Obstacle(o.name, o.footprint(state[j]), float(o.height))
            for j, o in enumerate(case.objects)
            if j != skip and o.height > above]


def _drag_samples(path: np.ndarray, yaws: np.ndarray):
    """Object poses ``(x, y, yaw)`` and tool yaws along a push path ``(k, 3)`` (object
    origins straight, yaw along the shorter arc), every ``DRAG_STEP_M`` / ``DRAG_STEP_YAW``."""
    for k in range(1, len(path)):
        a, b = path[k - 1], path[k]
        d = float(np.hypot(*(b[:2] - a[:2])))
        turn = float(wrap_angle(b[2] - a[2]))
        n = max(1, int(np.ceil(max(d / DRAG_STEP_M, abs(turn) / DRAG_STEP_YAW))))
        for i in range(1, n + 1):
            u = i / n
            yield (a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1]), a[2] + u * turn,
                   yaws[k - 1] + u * (yaws[k] - yaws[k - 1]))


def action_clearance(action: Action, case: Case, state: np.ndarray,
                     stack: ToolStack = DEFAULT_STACK,
                     model: RobotTimeModel | None = None) -> Clearance:
    """Whether the tool stack clears every object through ``action`` from ``state``
    ``(n, 3)`` (the others stay where ``state`` has them), with the tool yaws of the
    action's ``wrist_yaw`` (:func:`planning.cost.tool_yaws_of`; ``model``'s home yaw for
    an action without one, and its approach height and lift clearance; default model)."""
    model = model if model is not None else RobotTimeModel()
    obj = case.objects[action.obj]
    g = stack.clearance_m
    tip = obj.grasp_height + SEAL_GAP                    # above the table at the seal
    low = tip + stack.lowest_above_tip() - g
    others = _obstacles(case, state, action.obj, low)
    own = obj.height > low
    if not others and not own and action.kind == PICK_PLACE:
        return Clearance(None)                           # nothing tall enough: fast path
    yaws = tool_yaws_of(action, model.home_yaw_for(case.workspace))
    seal = np.asarray(action_seal_point(action, case), dtype=float)

    def cup_at(pose):
        c, s = np.cos(pose[2]), np.sin(pose[2])
        return (pose[0] + c * seal[0] - s * seal[1], pose[1] + s * seal[0] + c * seal[1])

    path = action.path
    if own:
        mine = [Obstacle(obj.name, obj.footprint(path[0]), float(obj.height))]
        x, y = cup_at(path[0])
        hit = hit_at(stack, x, y, tip, float(yaws[0]), mine)
        if hit:
            return Clearance((*hit, "its own rim at the seal"))
    x, y = cup_at(path[0])
    hit = hit_at(stack, x, y, tip, float(yaws[0]), others)
    if hit:
        return Clearance((*hit, "descent, seal and lift"))
    if action.kind == PICK_PLACE:
        tallest = max(o.height for o in case.objects)
        transfer = max(model.approach_height, tallest + obj.grasp_height
                       + model.lift_clearance) + SEAL_GAP
        tall = _obstacles(case, state, action.obj, transfer + stack.lowest_above_tip() - g)
        for pose, yaw in ((path[0], yaws[0]), (path[-1], yaws[-1])):
            hit = hit_at(stack, *cup_at(pose), transfer, float(yaw), tall)
            if hit:
                return Clearance((*hit, "transfer"))
        hit = hit_at(stack, *cup_at(path[-1]), tip, float(yaws[-1]), others)
        if hit:
            return Clearance((*hit, "place, release and retreat"))
        return Clearance(None)
    # a drag: the held object's own footprint moves with the tool (not an obstacle)
    if not others:
        return Clearance(None)
    for px, py, pyaw, tyaw in _drag_samples(path, yaws):
        x, y = cup_at((px, py, pyaw))
        hit = hit_at(stack, x, y, tip, float(tyaw), others)
        if hit:
            return Clearance((*hit, "drag"))
    return Clearance(None)


def candidate_offsets(step: float = YAW_STEP) -> np.ndarray:
    """Wrist-yaw offsets (rad) from the default, nearest first: 0, +step, -step, ...,
    up to a half turn (which is tried once)."""
    n = int(round(np.pi / step))
    out = [0.0]
    for k in range(1, n + 1):
        out.append(k * step)
        if k < n:
            out.append(-k * step)
    return np.array(out)


@dataclass(frozen=True)
class WristChoice:
    """What :func:`choose_wrist_yaw` found: ``yaw`` (rad, the tool's at the seal) of the
    first candidate that clears, or ``None`` with ``default`` (the default's clearance:
    what the default yaw would hit)."""

    yaw: float | None
    default: Clearance

    @property
    def ok(self) -> bool:
        return self.yaw is not None


def choose_wrist_yaw(action: Action, case: Case, state: np.ndarray,
                     stack: ToolStack = DEFAULT_STACK,
                     model: RobotTimeModel | None = None) -> WristChoice:
    """The wrist yaw at the seal of ``action`` (from ``state`` ``(n, 3)``) whose stack
    clears every object through the whole action (:func:`action_clearance`): the
    action's own ``wrist_yaw`` or the default (:func:`planning.cost.action_tool_yaws`)
    when it clears, else the nearest candidate of :func:`candidate_offsets` that does."""
    model = model if model is not None else RobotTimeModel()
    first = action_clearance(action, case, state, stack, model)
    base = float(tool_yaws_of(action, model.home_yaw_for(case.workspace))[0])
    if first.ok:
        return WristChoice(base, first)
    for off in candidate_offsets()[1:]:
        trial = Action(action.kind, action.obj, action.path, action.seal_point, base + off)
        if action_clearance(trial, case, state, stack, model).ok:
            return WristChoice(base + float(off), first)
    return WristChoice(None, first)


def with_wrist_yaw(action: Action, case: Case, state: np.ndarray,
                   stack: ToolStack = DEFAULT_STACK,
                   model: RobotTimeModel | None = None) -> Action | None:
    """``action`` with the wrist yaw :func:`choose_wrist_yaw` picks recorded, or ``None``
    when no wrist yaw clears (the action is not planned)."""
    choice = choose_wrist_yaw(action, case, state, stack, model)
    if not choice.ok:
        return None
    return Action(action.kind, action.obj, action.path, action.seal_point, choice.yaw)
