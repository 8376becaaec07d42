"""The rearrangement case: workspace, objects, start and goal arrangements.

A :class:`Case` is immutable. Object polygons are stored counter-clockwise in
the object frame (metres); ``start`` and ``goal`` are ``(n, 3)`` arrays of SE(2)
poses in the case frame (metres, radians), in object order.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from planning.geometry import footprint, footprints_batch, wrap_angle

PICK_PLACE = "pick_place"
PUSH = "push"
PRIMITIVES = (PICK_PLACE, PUSH)

#: Workspace of the paper's cases (m): x in [-0.36, 0.42], y in [-0.76, -0.24].
PAPER_WORKSPACE = (-0.36, 0.42, -0.76, -0.24)

#: Solid model types of an object (``model.type``; docs/object-models.md): ``prism`` is
#: the polygon extruded to the height (the default), the others are built over the polygon.
PRISM, CYLINDER, BOX, BOWL = "prism", "cylinder", "box", "bowl"
MODEL_TYPES = (PRISM, CYLINDER, BOX, BOWL)
#: Optional keys of each model type and their defaults: ``base_ratio`` (unitless, base
#: radius / rim radius), ``wall`` and ``bottom`` (m, thicknesses).
MODEL_DEFAULTS: dict[str, dict[str, float]] = {
    PRISM: {}, CYLINDER: {}, BOX: {},
    BOWL: {"base_ratio": 0.6, "wall": 0.006, "bottom": 0.008},
}


@dataclass(frozen=True)
class ObjectModel:
    """Which solid the simulator builds over an object's footprint polygon.

    Attributes:
        type: one of ``MODEL_TYPES``.
        params: the keys given in the case (``MODEL_DEFAULTS[type]`` names them), as a
            tuple of ``(key, value)`` pairs sorted by key; a mapping is accepted and
            converted. Lengths in metres.
    """

    type: str = PRISM
    params: tuple[tuple[str, float], ...] = ()

    def __post_init__(self):
        items = self.params.items() if isinstance(self.params, dict) else self.params
        object.__setattr__(self, "params", tuple(sorted((str(k), float(v)) for k, v in items)))

    def value(self, key: str) -> float:
        """The value of ``key``: as given, else its default; ``KeyError`` for a key the
        type does not take."""
        given = dict(self.params)
        if key in given:
            return given[key]
        return MODEL_DEFAULTS[self.type][key]

    def to_dict(self) -> dict[str, Any]:
        """The ``model`` mapping of a case file (only the keys given)."""
        return {"type": self.type, **{k: v for k, v in self.params}}


@dataclass(frozen=True)
class Tolerance:
    """Goal tolerance: ``position`` metres per axis, ``angle_deg`` degrees of yaw."""

    position: float = 0.015
    angle_deg: float = 10.0

    @property
    def angle(self) -> float:
        """The yaw tolerance in radians."""
        return float(np.deg2rad(self.angle_deg))


@dataclass(frozen=True)
class Workspace:
    """Axis-aligned rectangle on the table (metres, case frame).

    ``reach``, when set, is the annulus ``(r_min, r_max)`` (m) of object positions the arm
    can serve, as distances from the base axis (:func:`robot.reach.case_reach`); the
    planners sample target poses only inside it. It is not part of the case file.
    """

    x_min: float
    x_max: float
    y_min: float
    y_max: float
    reach: tuple[float, float] | None = None

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` in metres."""
        return (self.x_min, self.x_max, self.y_min, self.y_max)

    @property
    def width(self) -> float:
        return self.x_max - self.x_min

    @property
    def depth(self) -> float:
        return self.y_max - self.y_min


#: Footprints memoised per object by :meth:`ObjectSpec.footprint` before the memo is
#: cleared.
FOOTPRINT_CACHE_SIZE = 8192

#: Colours (RGB 0..1) of objects whose case gives none, cycled by object index: the
#: simulator paints them and the pictures draw them the same.
DEFAULT_COLORS = ((0.85, 0.33, 0.31), (0.30, 0.60, 0.85), (0.40, 0.75, 0.40),
                  (0.95, 0.75, 0.25), (0.65, 0.45, 0.80), (0.95, 0.55, 0.20))


@dataclass(frozen=True, eq=False)
class ObjectSpec:
    """One object: its footprint polygon, primitives and appearance.

    Attributes:
        name: unique name, ``[A-Za-z0-9_.-]+``.
        primitives: allowed primitives, a non-empty subset of ``("pick_place", "push")``.
        polygon: ``(m, 2)`` float array, counter-clockwise, object frame, metres.
        height: metres above the table.
        symmetry: order of rotational symmetry used by the goal test (1 = none).
        color: RGB in 0..1, or ``None``.
        model: the solid the simulator builds over the polygon (:class:`ObjectModel`);
            ``None`` is the prism (the polygon extruded to ``height``). Planners plan
            with the polygon alone.
        mass: kilograms, when the case gives it (an extension of ``remp-case/1``); then
            whether the suction cup can lift it decides pick-n-place
            (:mod:`robot.suction_model`), and the simulator's body weighs that much.
        seal_point: ``(x, y)`` (m, object frame) where the cup seals, for a pick and a
            drag alike, when the program has chosen it for the configured cup
            (:mod:`planning.seal`, ``app.cell_check``); not part of the case file.
            ``None``: :func:`planning.seal.default_seal_point` (the default cup's).
    """

    name: str
    primitives: tuple[str, ...]
    polygon: np.ndarray
    height: float = 0.05
    symmetry: int = 1
    color: tuple[float, float, float] | None = None
    model: ObjectModel | None = None
    mass: float | None = None
    seal_point: tuple[float, float] | None = None

    @property
    def model_type(self) -> str:
        """``model.type``, ``"prism"`` when the object has no model."""
        return PRISM if self.model is None else self.model.type

    @property
    def grasp_height(self) -> float:
        """Height (m above the table) of the surface the suction cup seals on (the flat
        top, :func:`planning.seal.seal_region`): ``height`` for prisms, cylinders and
        boxes, the inside of the bottom (``model.bottom``) for a bowl."""
        if self.model is not None and self.model.type == BOWL:
            return float(self.model.value("bottom"))
        return self.height

    def display_color(self, index: int) -> tuple[float, float, float]:
        """The object's colour, or the default one for object number ``index``."""
        if self.color is not None:
            return tuple(self.color)
        return DEFAULT_COLORS[index % len(DEFAULT_COLORS)]

    @property
    def can_pick(self) -> bool:
        return PICK_PLACE in self.primitives

    @property
    def can_push(self) -> bool:
        return PUSH in self.primitives

    @property
    def push_only(self) -> bool:
        """True when the object may only be pushed (too heavy to lift)."""
        return self.can_push and not self.can_pick

    @cached_property
    def radius(self) -> float:
        """Largest distance (m) of a vertex from the object-frame origin."""
        return float(np.max(np.linalg.norm(self.polygon, axis=1)))

    def footprint(self, pose):
        """The shapely footprint at ``pose`` ``[x, y, yaw]`` (m, m, rad; case frame).

        Memoised per object on the exact pose (the searches ask for the same few poses
        many times; shapely geometries are immutable, so sharing them is safe)."""
        key = np.asarray(pose, dtype=float)[:3].tobytes()
        cache = self._footprint_cache
        poly = cache.get(key)
        if poly is None:
            if len(cache) >= FOOTPRINT_CACHE_SIZE:
                cache.clear()
            poly = cache[key] = footprint(self.polygon, pose)
        return poly

    @cached_property
    def _footprint_cache(self) -> dict:
        return {}

    def __getstate__(self) -> dict:
        """Pickled without the footprint memo (workers rebuild their own)."""
        state = dict(self.__dict__)
        state.pop("_footprint_cache", None)
        return state

    def footprints(self, poses):
        """Footprints at many poses ``(k, 3)``."""
        return footprints_batch(self.polygon, poses)


@dataclass(frozen=True, eq=False)
class Case:
    """A rearrangement task. ``start``/``goal``: ``(n, 3)`` poses in object order."""

    name: str
    workspace: Workspace
    objects: tuple[ObjectSpec, ...]
    start: np.ndarray
    goal: np.ndarray
    tolerance: Tolerance = Tolerance()
    frame: str = "robot_base"
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of objects."""
        return len(self.objects)

    @cached_property
    def names(self) -> tuple[str, ...]:
        return tuple(o.name for o in self.objects)

    def index(self, name: str) -> int:
        """The index of the object called ``name``; raises ``KeyError``."""
        return self.names.index(name)

    def footprints(self, state: np.ndarray) -> list:
        """True footprints of every object at ``state`` ``(n, 3)``."""
        return [o.footprint(p) for o, p in zip(self.objects, state)]

    def at_goal(self, state: np.ndarray) -> np.ndarray:
        """Per-object goal test on ``state`` ``(n, 3)``: an ``(n,)`` bool array.

        Position within ``tolerance.position`` per axis; yaw difference wrapped and
        reduced modulo ``2 pi / symmetry`` within ``tolerance.angle``.
        """
        return at_goal_mask(state, self.goal, self.symmetries, self.tolerance)

    def is_solved(self, state: np.ndarray) -> bool:
        return bool(np.all(self.at_goal(state)))

    @cached_property
    def symmetries(self) -> np.ndarray:
        return np.array([o.symmetry for o in self.objects], dtype=int)


def yaw_error(yaw, goal_yaw, symmetry):
    """Smallest yaw difference (rad) to the goal, modulo ``2 pi / symmetry``; arrays broadcast."""
    period = 2.0 * np.pi / np.asarray(symmetry, dtype=float)
    d = np.mod(np.asarray(yaw) - np.asarray(goal_yaw) + period / 2.0, period) - period / 2.0
    return np.abs(d)


def at_goal_mask(state: np.ndarray, goal: np.ndarray, symmetries: np.ndarray,
                 tolerance: Tolerance) -> np.ndarray:
    """Per-object goal test (see :meth:`Case.at_goal`); ``(n,)`` bool array."""
    state = np.asarray(state, dtype=float)
    goal = np.asarray(goal, dtype=float)
    # Small slack so that a pose written with the tolerance itself passes after round-off.
    eps = 1e-9
    pos_ok = np.all(np.abs(state[:, :2] - goal[:, :2]) <= tolerance.position + eps, axis=1)
    yaw_ok = yaw_error(state[:, 2], goal[:, 2], symmetries) <= tolerance.angle + eps
    return pos_ok & yaw_ok


def normalise_state(state: np.ndarray) -> np.ndarray:
    """A float copy of ``state`` with yaw wrapped to (-pi, pi]."""
    out = np.array(state, dtype=float).reshape(-1, 3)
    out[:, 2] = wrap_angle(out[:, 2])
    return out
