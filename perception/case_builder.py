"""A case from two frames: the start arrangement and the goal arrangement, as the paper's
real cell takes its task (``remp-app cases from-frames``, ``remp-app run --goal-frame``).

1. Both frames are perceived without a case (:func:`perception.pipeline.perceive`): in the
   robot base frame over the workspace, or in the table frame when the frames have no
   camera pose (then the camera must not have moved between them).
2. Each start footprint becomes an object (:mod:`perception.shape_model`): polygon in its
   own frame (origin at the centroid), height, colour, symmetry; objects are named
   ``obj0``, ``obj1``, ... by decreasing footprint area.
3. Start and goal objects are paired (:mod:`perception.correspondence`); look-alikes by
   least travel.
4. Each object's goal pose: its start polygon registered to its goal mask
   (:func:`perception.pose_fit.fit_pose`: a yaw search over one symmetry period, then a
   fine fit), the yaw taken closest to the start yaw among the rotations the camera
   cannot tell apart.
5. Push-only: the objects named in ``push_only`` and those larger than
   ``push_only_above``; the others are pick-n-place.
6. The case is checked by the case loader (``case-format.md``); touching objects whose
   built outlines overlap are shrunk by up to ``max_separation`` first, and an outline
   that leaves the workspace by no more than ``EDGE_CLIP_M`` (the outline noise) at its
   start or goal is cut at the workspace's edge (:func:`_clipped_to_workspace`).

Every rejection is a :class:`~perception.errors.CaseBuildError` (bad input, exit 2) naming
the frame and the object.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import Polygon

from perception.config import CaseBuildingConfig, PerceptionConfig
from perception.correspondence import Pairing, pair_objects
from perception.errors import CaseBuildError, NoTablePlaneError
from perception.frame import Frame
from perception.matching import MatchWeights
from perception.outline_fit import OUTLINE_NOISE_MAX_M
from perception.pipeline import SceneResult, perceive
from perception.pose_fit import fit_pose, nearest_equivalent
from perception.shape_model import MIN_CENTROID_CLEARANCE, ShapeEstimate, estimate_shape
from perception.table_frame import TABLE_PLANE
from planning.case import PAPER_WORKSPACE, PICK_PLACE, PUSH, Case
from planning.case_io import case_from_dict
from planning.errors import CaseFormatError

#: A built outline may leave the workspace by up to this much (m) at its start or goal
#: and is then cut at the edge (:func:`_clipped_to_workspace`): traced outlines reach
#: beyond the true footprints by 7.8-9.7 mm at their farthest point (median over objects,
#: D455 noise model, ``benchmarks/outline_noise.py``), twice the fit noise
#: ``OUTLINE_NOISE_MAX_M``.
EDGE_CLIP_M = 2.0 * OUTLINE_NOISE_MAX_M
#: A camera that moved more than this between the two frames (m, degrees) breaks a
#: start/goal pair without camera poses: their table frames differ.
CAMERA_MOVE_TOL = (0.02, 2.0)


@dataclass(frozen=True, eq=False)
class BuiltObject:
    """One object of a built case.

    Attributes:
        name: ``obj<k>``.
        shape: what the start frame showed (polygon, height, colour, symmetry).
        start, goal: ``(3,)`` poses (m, rad) in the frames' common frame.
        start_index, goal_index: indices of its masks in ``start_scene.objects`` and
            ``goal_scene.objects``.
        match_cost: appearance cost of the start/goal pair.
        goal_fit: IoU of the registered polygon with the goal mask.
        push_only: whether it may only be pushed.
    """

    name: str
    shape: ShapeEstimate
    start: np.ndarray
    goal: np.ndarray
    start_index: int
    goal_index: int
    match_cost: float
    goal_fit: float
    push_only: bool


@dataclass(eq=False)
class BuiltCase:
    """The result of :func:`build_case`.

    Attributes:
        case: the validated :class:`~planning.case.Case`.
        objects: per object, in the case's order.
        start_scene, goal_scene: the perception results of the two frames.
        alike: groups of names of look-alike objects (paired by least travel).
        reference_frame: ``robot_base`` or ``table_plane``.
        time_s: wall-clock seconds of the whole build.
    """

    case: Case
    objects: list[BuiltObject]
    start_scene: SceneResult
    goal_scene: SceneResult
    alike: list[list[str]] = field(default_factory=list)
    reference_frame: str = "robot_base"
    time_s: float = 0.0


def _perceive(frame: Frame, role: str, source: str, segmenter, config, workspace):
    try:
        return perceive(frame, None, segmenter=segmenter, config=config, strict=False,
                        workspace=workspace)
    except NoTablePlaneError as exc:
        raise CaseBuildError(f"no table in the {role} frame ({exc.reason})", source=source,
                             field="table") from None


def _camera_moved(a: SceneResult, b: SceneResult) -> tuple[float, float]:
    """Translation (m) and rotation (degrees) between the two frames' camera poses."""
    Ta, Tb = a.view.T_frame_camera, b.view.T_frame_camera
    d = float(np.linalg.norm(Ta[:3, 3] - Tb[:3, 3]))
    R = Ta[:3, :3].T @ Tb[:3, :3]
    ang = float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))
    return d, ang


def _workspace(start: SceneResult, workspace) -> tuple[float, float, float, float] | None:
    """The built case's workspace: the one given, else the paper's in the base frame;
    ``None`` in the table frame (:func:`_table_workspace` once the objects are known)."""
    if workspace is not None:
        return tuple(float(v) for v in workspace)
    if start.reference_frame != TABLE_PLANE:
        return PAPER_WORKSPACE
    return None


def _table_workspace(start: SceneResult, goal: SceneResult, objects: list["BuiltObject"]
                     ) -> tuple[float, float, float, float]:
    """Without a robot the workspace is what the camera saw: the bounding box of both
    frames' table regions and of every start and goal footprint (an object the image
    border cuts may reach past the visible table)."""
    boxes = [start.view.table.bounds, goal.view.table.bounds]
    for o in objects:
        for pose in (o.start, o.goal):
            v = o.shape.placed(pose)
            boxes.append((v[:, 0].min(), v[:, 0].max(), v[:, 1].min(), v[:, 1].max()))
    b = np.array(boxes, dtype=float)
    pad = 0.005
    return (float(b[:, 0].min() - pad), float(b[:, 1].max() + pad),
            float(b[:, 2].min() - pad), float(b[:, 3].max() + pad))


def _split_small(result: SceneResult, min_area: float) -> tuple[list, list]:
    """The result's objects at least ``min_area`` (m^2) large, and the smaller ones."""
    px = result.heightmap.grid.pixel_size ** 2
    kept = [o for o in result.objects if o.mask.sum() * px >= min_area]
    small = [o for o in result.objects if o.mask.sum() * px < min_area]
    return kept, small


def _shapes(objects: list, result: SceneResult, perception: PerceptionConfig,
            cfg: CaseBuildingConfig, source: str, role: str,
            min_clearance: float = MIN_CENTROID_CLEARANCE) -> list[ShapeEstimate]:
    shapes = []
    hm = result.heightmap
    for k, o in enumerate(objects):
        s = estimate_shape(o.mask, hm, cfg.polygon_tolerance, cfg.symmetry_iou,
                           perception.top_percentile, min_clearance=min_clearance)
        if s is None:
            raise CaseBuildError(f"the {role} object at ({o.pose[0]:.3f}, {o.pose[1]:.3f}) has "
                                 f"no usable outline", source=source, obj=f"#{k}")
        shapes.append(s)
    return shapes


def _check_count(start: list[ShapeEstimate], goal: list[ShapeEstimate], starts: str,
                 goals: str, weights: MatchWeights, cfg: CaseBuildingConfig) -> None:
    """Different counts: name the objects without a counterpart (best assignment)."""
    if len(start) == len(goal):
        return
    from scipy.optimize import linear_sum_assignment

    from perception.correspondence import cost_matrix

    if not start or not goal:
        raise CaseBuildError(f"{len(start)} objects in the start frame, {len(goal)} in the "
                             f"goal frame", source=f"{starts} / {goals}", field="objects")
    cost = cost_matrix(start, goal, weights, cfg.shape_scale)
    rows, cols = linear_sum_assignment(cost)
    if len(start) > len(goal):
        extra = sorted(set(range(len(start))) - set(rows.tolist()))
        where, frame, shapes = "start", starts, start
    else:
        extra = sorted(set(range(len(goal))) - set(cols.tolist()))
        where, frame, shapes = "goal", goals, goal
    at = ", ".join(f"({shapes[i].pose[0]:.3f}, {shapes[i].pose[1]:.3f})" for i in extra)
    raise CaseBuildError(f"{len(start)} objects in the start frame, {len(goal)} in the goal "
                         f"frame: no counterpart for the {where} object(s) at {at}",
                         source=frame, field="objects")


def _register(shape: ShapeEstimate, result: SceneResult, mask: np.ndarray,
              perception: PerceptionConfig) -> tuple[np.ndarray, float]:
    """Goal pose of ``shape`` from its goal ``mask`` (step 4 of the module docstring)."""
    hm = result.heightmap
    seen = mask & hm.valid
    fit = fit_pose(seen if seen.any() else mask, hm.grid, shape.polygon, shape.symmetry,
                   perception.coarse_step_deg, perception.fine_step_deg, known=hm.valid,
                   viewpoint=result.view.T_frame_camera[:2, 3])
    # the symmetry was measured on this very polygon: no other look-alike yaws to resolve
    pose = nearest_equivalent(fit.pose, shape.polygon, shape.symmetry, np.zeros(1),
                              float(shape.pose[2]))
    return pose, float(fit.score)


def _check_small(small: list, kept: list, result: SceneResult, cfg: CaseBuildingConfig,
                 min_area: float, source: str, role: str) -> None:
    """Raise for an isolated object smaller than ``min_area`` but not a speck: further than
    ``cfg.isolation`` from every kept object (nearer, it is a sliver of a neighbour)."""
    grid = result.heightmap.grid
    kept_xy = [grid.pixel_to_world(np.argwhere(o.mask)) for o in kept]
    for o in small:
        area = o.mask.sum() * grid.pixel_size ** 2
        if area < cfg.speck_area:
            continue
        xy = grid.pixel_to_world(np.argwhere(o.mask))
        near = any(np.min(np.linalg.norm(k[::5, None, :] - xy[None, ::3, :], axis=2))
                   <= cfg.isolation for k in kept_xy)
        if not near:
            c = xy.mean(axis=0)
            raise CaseBuildError(f"the {role} object at ({c[0]:.3f}, {c[1]:.3f}) is smaller "
                                 f"than the minimum area ({area * 1e4:.1f} cm^2 < "
                                 f"{min_area * 1e4:.1f} cm^2)", source=source, field="objects")


def build_case(start_frame: Frame, goal_frame: Frame, *, name: str = "from_frames",
               segmenter=None, perception: PerceptionConfig | None = None,
               settings: CaseBuildingConfig | None = None,
               push_only: tuple[str, ...] = (), push_only_above: float | None = None,
               workspace: tuple[float, float, float, float] | None = None,
               start_source: str | None = None, goal_source: str | None = None,
               suction_clearance_m: float | None = None) -> BuiltCase:
    """Build the case that turns ``start_frame``'s arrangement into ``goal_frame``'s.

    Args:
        start_frame, goal_frame: RGB-D frames of the same table (with camera poses in the
            robot base frame, or both without, from a camera that did not move).
        name: the case's name.
        segmenter: the segmenter (default: the footprint segmenter).
        perception: perception settings.
        settings: case-building settings (``CaseBuildingConfig``).
        push_only: names (``obj<k>``) of objects to make push-only.
        push_only_above: footprint area (m^2) above which objects are push-only
            (default ``settings.push_only_above``).
        workspace: ``(x_min, x_max, y_min, y_max)`` (m) of the case: the cell's workspace
            for robot frames (default the paper's); without camera poses, default what the
            camera saw (:func:`_table_workspace`).
        start_source, goal_source: how to name the frames in errors (default their names).
        suction_clearance_m: the least distance (m) of each object frame's origin (its
            suction point) from the outline where the outline allows it: the configured
            cup's reach plus ``PERCEPTION_SPARE_M``
            (:data:`perception.shape_model.MIN_CENTROID_CLEARANCE`, the default cup's,
            when ``None``).

    Raises:
        CaseBuildError: different object counts, an object without a counterpart, an
            object too small, too large or off the workspace, no table, a camera that
            moved between two frames without camera poses, or an unknown ``push_only``
            name.
    """
    t0 = time.perf_counter()
    cfg = settings or CaseBuildingConfig()
    pcfg = perception or PerceptionConfig()
    starts = start_source or start_frame.name
    goals = goal_source or goal_frame.name
    above = cfg.push_only_above if push_only_above is None else float(push_only_above)
    seg_ws = _segmentation_workspace(start_frame, goal_frame, workspace, starts, goals)
    seg, low, min_area = _segmenters(segmenter, cfg)
    start = _perceive(start_frame, "start", starts, low, pcfg, seg_ws)
    goal = _perceive(goal_frame, "goal", goals, low, pcfg, seg_ws)
    _check_fixed_camera(start, goal, starts, goals)
    ws = _workspace(start, workspace)
    start_objs = _objects_to_model(start, cfg, min_area, starts, "start")
    goal_objs = _objects_to_model(goal, cfg, min_area, goals, "goal")
    clearance = MIN_CENTROID_CLEARANCE if suction_clearance_m is None else suction_clearance_m
    start_shapes = _shapes(start_objs, start, pcfg, cfg, starts, "start", clearance)
    goal_shapes = _shapes(goal_objs, goal, pcfg, cfg, goals, "goal", clearance)
    pairing = _pair(start_shapes, goal_shapes, cfg, starts, goals)
    order, names = _names(start_shapes, push_only)
    objects = [_built_object(i, names[i], start_shapes[i], pairing, goal, goal_objs, pcfg,
                             names[i] in push_only or start_shapes[i].area > above)
               for i in order]
    if ws is None:
        ws = _table_workspace(start, goal, objects)
    objects = [_clipped_to_workspace(o, ws) for o in objects]
    _check_sizes(objects, ws, starts, goals)
    alike = [[names[i] for i in sorted(g, key=lambda i: order.index(i))] for g in pairing.alike]
    case = _validated_case(objects, ws, name, cfg, starts, goals, start, alike, seg.name)
    start.objects, goal.objects = start_objs, goal_objs
    return BuiltCase(case=case, objects=objects, start_scene=start, goal_scene=goal,
                     alike=alike, reference_frame=start.reference_frame,
                     time_s=time.perf_counter() - t0)


def _segmentation_workspace(start_frame: Frame, goal_frame: Frame, workspace, starts: str,
                            goals: str) -> tuple[float, float, float, float] | None:
    """The ``(x_min, x_max, y_min, y_max)`` (m, base frame) both frames are perceived over:
    ``workspace``, default the paper's, for frames with camera poses; ``None`` (the visible
    table) for frames without.

    Raises:
        CaseBuildError: one frame has a camera pose and the other has not.
    """
    if (start_frame.T_base_camera is None) != (goal_frame.T_base_camera is None):
        raise CaseBuildError("one frame has a camera pose and the other has not",
                             source=f"{starts} / {goals}", field="T_base_camera")
    if start_frame.T_base_camera is None:
        return None
    return tuple(workspace) if workspace is not None else PAPER_WORKSPACE


def _segmenters(segmenter, cfg: CaseBuildingConfig) -> tuple[object, object, float]:
    """The segmenter (default the footprint segmenter), the copy of it that segments down
    to specks (``min_area`` lowered to ``cfg.speck_area``, m^2, so that small objects are
    reported rather than dropped; the segmenter itself when it has no ``min_area``), and
    the segmenter's own ``min_area`` (m^2; 0 without one)."""
    from perception.segmenters import FootprintSegmenter
    seg = segmenter or FootprintSegmenter()
    min_area = float(getattr(seg, "min_area", 0.0))
    low = dataclasses.replace(seg, min_area=min(cfg.speck_area, min_area)) \
        if dataclasses.is_dataclass(seg) and hasattr(seg, "min_area") else seg
    return seg, low, min_area


def _check_fixed_camera(start: SceneResult, goal: SceneResult, starts: str, goals: str) -> None:
    """In the table frame (no camera poses) both frames' poses are relative to the camera:
    raise when it moved more than ``CAMERA_MOVE_TOL`` (m, degrees) between them."""
    if start.reference_frame != TABLE_PLANE:
        return
    d, ang = _camera_moved(start, goal)
    if d > CAMERA_MOVE_TOL[0] or ang > CAMERA_MOVE_TOL[1]:
        raise CaseBuildError(f"the camera moved {d * 1000:.0f} mm / {ang:.1f} deg between "
                             f"the frames; frames without a camera pose need a fixed "
                             f"camera", source=f"{starts} / {goals}", field="T_base_camera")


def _objects_to_model(result: SceneResult, cfg: CaseBuildingConfig, min_area: float,
                      source: str, role: str) -> list:
    """The result's objects at least ``min_area`` (m^2) large (:func:`_split_small`), after
    :func:`_check_small` found no isolated smaller object that is not a speck."""
    kept, small = _split_small(result, min_area)
    _check_small(small, kept, result, cfg, min_area, source, role)
    return kept


def _pair(start: list[ShapeEstimate], goal: list[ShapeEstimate], cfg: CaseBuildingConfig,
          starts: str, goals: str) -> Pairing:
    """Pair every start object with a goal object (step 3 of the module docstring).

    Raises:
        CaseBuildError: different counts (:func:`_check_count`), no object at all, or a
            start object whose best pair costs more than ``cfg.max_match_cost``.
    """
    weights = MatchWeights()
    _check_count(start, goal, starts, goals, weights, cfg)
    if not start:
        raise CaseBuildError("no object on the table", source=starts, field="objects")
    pairing: Pairing = pair_objects(start, goal, weights, cfg.shape_scale, cfg.alike_cost)
    for i, c in enumerate(pairing.cost):
        if c > cfg.max_match_cost:
            s = start[i]
            raise CaseBuildError(f"the start object at ({s.pose[0]:.3f}, {s.pose[1]:.3f}) has no "
                                 f"counterpart in the goal frame (best pair costs {c:.1f} > "
                                 f"{cfg.max_match_cost})", source=goals, field="objects")
    return pairing


def _names(shapes: list[ShapeEstimate], push_only: tuple[str, ...]
           ) -> tuple[list[int], dict[int, str]]:
    """The start objects' order in the case (by decreasing footprint area, m^2 rounded to
    1e-6, then by x, m) and their names ``obj<k>`` by start index.

    Raises:
        CaseBuildError: a ``push_only`` name that is not one of them.
    """
    order = sorted(range(len(shapes)), key=lambda i: (-round(shapes[i].area, 6), shapes[i].pose[0]))
    names = {i: f"obj{k}" for k, i in enumerate(order)}
    unknown = sorted(set(push_only) - set(names.values()))
    if unknown:
        raise CaseBuildError(f"no object called {', '.join(unknown)} (objects: obj0 .. "
                             f"obj{len(order) - 1})", source="--push-only")
    return order, names


def _built_object(i: int, name: str, shape: ShapeEstimate, pairing: Pairing,
                  goal: SceneResult, goal_objs: list, perception: PerceptionConfig,
                  push_only: bool) -> BuiltObject:
    """Start object ``i`` with its goal pose (its polygon registered to the paired goal
    mask, :func:`_register`; poses ``[x, y, yaw]`` in m, rad)."""
    j = int(pairing.goal_of[i])
    goal_pose, fit = _register(shape, goal, goal_objs[j].mask, perception)
    return BuiltObject(name=name, shape=shape, start=shape.pose.copy(), goal=goal_pose,
                       start_index=i, goal_index=j, match_cost=float(pairing.cost[i]),
                       goal_fit=fit, push_only=push_only)


def _clipped_to_workspace(o: BuiltObject, ws) -> BuiltObject:
    """``o`` with the parts of its outline that leave the workspace ``ws`` by at most
    ``EDGE_CLIP_M`` at its start or goal pose cut off: an object the case's wall clearance keeps a few millimetres from
    the edge is traced a little larger than it is (and a regularized corner reaches
    further), which is noise, not a footprint off the table. Larger overhangs are left
    for :func:`_check_sizes` to refuse."""
    x0, x1, y0, y1 = ws
    eps = 1e-5
    box = Polygon([(x0 + eps, y0 + eps), (x1 - eps, y0 + eps), (x1 - eps, y1 - eps),
                   (x0 + eps, y1 - eps)])
    poly = Polygon(o.shape.polygon)
    cut = False
    for pose in (o.start, o.goal):
        v = o.shape.placed(pose)
        out = max(x0 - v[:, 0].min(), v[:, 0].max() - x1, y0 - v[:, 1].min(),
                  v[:, 1].max() - y1)
        if not 0.0 < out <= EDGE_CLIP_M:
            continue
        c, s = np.cos(pose[2]), np.sin(pose[2])
        corners = np.asarray(box.exterior.coords)[:-1] - pose[:2]
        local = corners @ np.array([[c, -s], [s, c]])          # R(yaw)^T (p - t)
        piece = poly.intersection(Polygon(local))
        if piece.geom_type == "MultiPolygon":
            piece = max(piece.geoms, key=lambda g: g.area)
        if piece.geom_type != "Polygon" or piece.area < 0.9 * poly.area:
            return o
        poly, cut = piece, True
    if not cut:
        return o
    v = np.asarray(poly.exterior.coords, dtype=float)[:-1]
    if not poly.exterior.is_ccw:
        v = v[::-1]
    shape = dataclasses.replace(o.shape, polygon=v, area=float(poly.area))
    return dataclasses.replace(o, shape=shape)


def _check_sizes(objects: list[BuiltObject], ws, starts: str, goals: str) -> None:
    """An object larger than the workspace, or outside it, cannot be planned."""
    x0, x1, y0, y1 = ws
    room = sorted((x1 - x0, y1 - y0))
    for o in objects:
        ext = o.shape.polygon.max(axis=0) - o.shape.polygon.min(axis=0)
        if sorted(ext)[0] > room[0] or sorted(ext)[1] > room[1]:
            raise CaseBuildError(f"larger than the workspace ({ext[0]:.3f} x {ext[1]:.3f} m)",
                                 source=starts, obj=o.name, field="polygon")
        for pose, source, role in ((o.start, starts, "start"), (o.goal, goals, "goal")):
            v = o.shape.placed(pose)
            out = max(x0 - v[:, 0].min(), v[:, 0].max() - x1, y0 - v[:, 1].min(),
                      v[:, 1].max() - y1)
            if out > 0.0:
                raise CaseBuildError(f"the {role} footprint at ({pose[0]:.3f}, {pose[1]:.3f}) "
                                     f"leaves the workspace by {out * 1000:.0f} mm",
                                     source=source, obj=o.name, field=role)


def _case_dict(objects: list[BuiltObject], polygons: list[np.ndarray], ws, name: str,
               meta: dict) -> dict:
    return {
        "format": "remp-case/1", "name": name,
        "workspace": {"x": [float(ws[0]), float(ws[1])], "y": [float(ws[2]), float(ws[3])]},
        "objects": [{
            "name": o.name,
            "primitives": [PUSH] if o.push_only else [PICK_PLACE],
            "polygon": [[round(float(x), 5), round(float(y), 5)] for x, y in poly],
            "height": round(max(float(o.shape.height), 0.005), 4),
            "symmetry": int(o.shape.symmetry),
            **({"color": [round(float(c), 3) for c in o.shape.color]}
               if o.shape.color is not None else {}),
            "start": [round(float(v), 5) for v in o.start],
            "goal": [round(float(v), 5) for v in o.goal],
        } for o, poly in zip(objects, polygons)],
        "meta": meta,
    }


def _validated_case(objects: list[BuiltObject], ws, name: str, cfg: CaseBuildingConfig,
                    starts: str, goals: str, start: SceneResult, alike: list[list[str]],
                    segmenter: str) -> Case:
    """The case through the loader's rules; overlapping outlines (touching objects) are
    shrunk in steps of 0.5 mm up to ``cfg.max_separation`` first."""
    meta = {"built_from": {"start": starts, "goal": goals}, "segmenter": segmenter,
            "reference_frame": start.reference_frame,
            "look_alike": alike,
            "goal_fit_iou": {o.name: round(o.goal_fit, 3) for o in objects}}
    step = 0.0005
    shrink = 0.0
    while True:
        polygons = [_shrunk(o.shape.polygon, shrink) for o in objects]
        try:
            return case_from_dict(_case_dict(objects, polygons, ws, name, meta),
                                  source=f"{starts} / {goals}")
        except CaseFormatError as exc:
            if "overlaps" not in exc.reason or shrink + step > cfg.max_separation + 1e-12:
                source = goals if exc.field == "goal" else starts
                raise CaseBuildError(exc.reason, source=source, obj=exc.obj,
                                     field=exc.field) from None
            shrink += step


def _shrunk(polygon: np.ndarray, distance: float) -> np.ndarray:
    """``polygon`` moved in by ``distance`` (m, mitred), as ``(m, 2)`` vertices."""
    if distance <= 0:
        return polygon
    p = Polygon(polygon).buffer(-distance, join_style="mitre", mitre_limit=2.0)
    if p.geom_type == "MultiPolygon":
        p = max(p.geoms, key=lambda g: g.area)
    return np.asarray(p.exterior.coords, dtype=float)[:-1]
