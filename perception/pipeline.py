"""The perception pipeline: one RGB-D frame (+ optional case) -> a ``remp-scene/1`` result.

frame -> points, table plane, table region and orthographic height/colour render in the
base frame, or in the table frame when the frame has no camera pose
(:mod:`~perception.scene_view`) -> masks (:mod:`~perception.segmenters`; the default
:class:`~perception.segmenters.FootprintSegmenter` uses the camera image too) -> polygons
(:mod:`~perception.polygons`) -> with a case: assignment to the case's objects
(:mod:`~perception.matching`) and SE(2) pose fits (:mod:`~perception.pose_fit`).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from perception.config import PerceptionConfig
from perception.errors import ObjectCountError, OffWorkspaceError, PerceptionError
from perception.frame import Frame
from perception.heightmap import Grid, Heightmap
from perception.matching import Observation, match_objects
from perception.polygons import mask_polygon, polygon_area, polygon_extents
from perception.pose_fit import (NEAR_SYMMETRY_IOU, choose_branch, fit_pose, nearest_equivalent,
                                 principal_yaw, yaw_ambiguities)
from perception.scene_view import SceneView, observe
from perception.segmenters import FootprintSegmenter, Segmenter
from perception.table_frame import ROBOT_BASE
from perception.table_plane import TablePlane
from planning.errors import BadInputError

FORMAT = "remp-scene/1"


@dataclass(eq=False)
class SceneObject:
    """One perceived object.

    Attributes:
        name: the case object's name, or ``obj<k>`` without a case / when unmatched.
        pose: ``(3,)`` ``[x, y, yaw]`` base frame (m, rad). With a case: the fitted pose
            of the case's polygon (yaw modulo its symmetry); otherwise the mask centroid
            and its principal axis (modulo pi).
        polygon: ``(m, 2)`` observed outline (approxPolyDP of the mask): in the base frame
            when matched to a case object, in the object frame defined by ``pose`` otherwise.
        height: top height above the table (m).
        score: IoU of the mask with the placed case polygon (1.0 without a case).
        mask: ``(rows, cols)`` bool on the heightmap grid.
    """

    name: str
    pose: np.ndarray
    polygon: np.ndarray
    height: float
    score: float
    mask: np.ndarray

    def to_dict(self) -> dict:
        return {"name": self.name, "pose": [round(float(v), 6) for v in self.pose],
                "polygon": [[round(float(x), 5), round(float(y), 5)] for x, y in self.polygon],
                "height": round(float(self.height), 5), "score": round(float(self.score), 4)}


@dataclass(eq=False)
class SceneResult:
    """What :func:`perceive` found.

    Attributes:
        frame: the frame's name.
        objects: matched objects (case order) or all objects (without a case).
        unmatched: observed objects no case object was assigned to.
        missing: names of case objects that were not found.
        time_s: wall-clock seconds of :func:`perceive`.
        heightmap, plane: intermediate results (for overlays and debugging).
        case: the case's name, or ``None``.
        segmenter: the segmenter's name.
        off_workspace: names of matched objects whose footprint leaves the workspace
            (only filled when ``perceive`` ran with ``strict=False``).
        reference_frame: ``"robot_base"`` or ``"table_plane"`` (the frame had no camera
            pose; :mod:`perception.table_frame`): the frame of every pose and polygon.
        view: the segmented view (points, table region; for case building and overlays).
    """

    frame: str
    objects: list[SceneObject]
    unmatched: list[SceneObject] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)
    time_s: float = 0.0
    heightmap: Heightmap | None = None
    plane: TablePlane | None = None
    case: str | None = None
    segmenter: str = "footprint"
    off_workspace: list[str] = field(default_factory=list)
    reference_frame: str = ROBOT_BASE
    view: SceneView | None = None

    @property
    def complete(self) -> bool:
        """True when every case object was found inside the workspace and nothing was left
        over."""
        return not self.missing and not self.unmatched and not self.off_workspace

    def to_dict(self) -> dict:
        """The ``remp-scene/1`` document (``spec/outputs.md``), plus the added fields
        ``case``, ``segmenter``, ``missing``, ``off_workspace``, ``reference_frame``
        (``robot_base``, or ``table_plane`` for a frame without a camera pose: z up from
        the table, origin where the optical axis meets it), ``T_frame_camera`` (the
        camera pose in that frame) and ``table_region`` (the visible table's convex hull,
        ``[[x, y], ...]``)."""
        out = {"format": FORMAT, "frame": self.frame,
               "objects": [o.to_dict() for o in self.objects],
               "unmatched": [o.to_dict() for o in self.unmatched],
               "time_s": round(float(self.time_s), 4),
               "case": self.case, "segmenter": self.segmenter, "missing": list(self.missing),
               "off_workspace": list(self.off_workspace),
               "reference_frame": self.reference_frame}
        if self.view is not None:
            out["T_frame_camera"] = [[round(float(v), 6) for v in row]
                                     for row in self.view.T_frame_camera]
            out["table_region"] = [[round(float(x), 4), round(float(y), 4)]
                                   for x, y in self.view.table.hull]
        return out


def _observation(mask: np.ndarray, hm: Heightmap, cfg: PerceptionConfig) -> Observation:
    hs = hm.height[mask]
    hs = hs[np.isfinite(hs)]
    top = float(np.percentile(hs, cfg.top_percentile)) if hs.size else 0.0
    top_px = mask & (np.nan_to_num(hm.height, nan=0.0) > 0.8 * top)
    color = np.median(hm.color[top_px], axis=0) / 255.0 if top_px.any() else None
    rows, cols = np.nonzero(mask)
    centre = hm.grid.pixel_to_world(np.array([rows.mean(), cols.mean()]))
    area = float(mask.sum()) * hm.grid.pixel_size ** 2
    pts = hm.grid.pixel_to_world(np.stack([rows, cols], axis=1))
    # Pixel-centre extents grow by one pixel to cover the pixels' full area.
    ext = polygon_extents(pts) + hm.grid.pixel_size
    return Observation(area=area, extents=ext, height=top, color=color, centre=centre)


def _split_merged(masks: list[np.ndarray], case, grid: Grid, min_area: float
                  ) -> list[np.ndarray]:
    """Fewer regions than case objects: cut the regions big enough to hold two objects
    with the case's footprints (:func:`~perception.model_split.explain_region`), those
    whose cut explains them best (score gained over one footprint) first, while the
    count stays within the case's; keep the result only if it finds the case's count."""
    from perception.model_split import explain_region

    polys = [np.asarray(o.polygon, dtype=float) for o in case.objects]
    areas = sorted(polygon_area(p) for p in polys)
    two_smallest = (areas[0] + areas[1]) if len(areas) > 1 else np.inf
    px = grid.pixel_size ** 2
    cuts = []
    for i, m in enumerate(masks):
        if m.sum() * px >= 0.9 * two_smallest:
            cut = explain_region(m, polys, grid.pixel_size, case.n - len(masks) + 1,
                                 min_area=min_area)
            if len(cut.pieces) > 1:
                cuts.append((cut.score - cut.single_score, i, cut.pieces))
    pieces = {i: [m] for i, m in enumerate(masks)}
    count = len(masks)
    for _, i, cut in sorted(cuts, key=lambda c: -c[0]):
        if count + len(cut) - 1 <= case.n:
            pieces[i] = cut
            count += len(cut) - 1
    out = [p for i in range(len(masks)) for p in pieces[i]]
    return out if len(out) == case.n else masks


_AMBIGUITIES: dict[bytes, np.ndarray] = {}


def _yaw_ambiguities(spec) -> np.ndarray:
    """:func:`yaw_ambiguities` of a case object's polygon, cached by its vertices."""
    key = np.ascontiguousarray(spec.polygon, dtype=float).tobytes()
    if key not in _AMBIGUITIES:
        _AMBIGUITIES[key] = yaw_ambiguities(spec.polygon)
    return _AMBIGUITIES[key]


_BRANCHES: dict[bytes, np.ndarray] = {}


def _yaw_branches(spec) -> np.ndarray:
    """The rotations (rad) under which a case object's polygon overlaps itself by at
    least ``NEAR_SYMMETRY_IOU`` (:func:`~perception.pose_fit.choose_branch`), cached."""
    key = np.ascontiguousarray(spec.polygon, dtype=float).tobytes() + bytes([spec.symmetry])
    if key not in _BRANCHES:
        branches = np.zeros(1)
        if spec.symmetry < 12:          # rounder: every yaw passes the goal test anyway
            period = 2.0 * np.pi / spec.symmetry
            a = yaw_ambiguities(spec.polygon, NEAR_SYMMETRY_IOU)
            r = np.mod(a + 0.5 * period, period) - 0.5 * period     # modulo the symmetry
            branches = np.concatenate([[0.0], a[np.abs(r) > np.radians(1.0)]])
        _BRANCHES[key] = branches
    return _BRANCHES[key]


def workspace_bounds(workspace, cfg: PerceptionConfig) -> tuple[float, float, float, float]:
    """The heightmap bounds of a workspace ``(x_min, x_max, y_min, y_max)`` (m): the
    workspace plus ``cfg.margin`` on every side."""
    x0, x1, y0, y1 = workspace
    m = cfg.margin
    return (x0 - m, x1 + m, y0 - m, y1 + m)


def segment(view: SceneView, segmenter: Segmenter) -> list[np.ndarray]:
    """Masks of ``view``: segmenters that read the whole view (``segment_view``, e.g. the
    footprint segmenter) get it, the others the heightmap."""
    if hasattr(segmenter, "segment_view"):
        return segmenter.segment_view(view)
    hm = view.heightmap
    return segmenter.segment(hm.height, hm.color, hm.grid.pixel_size)


def perceive(frame: Frame, case=None, segmenter: Segmenter | None = None,
             config: PerceptionConfig | None = None, strict: bool = True,
             reference: np.ndarray | None = None,
             workspace: tuple[float, float, float, float] | None = None) -> SceneResult:
    """Find the objects in ``frame``; with ``case``, name them and fit their poses.

    Args:
        frame: an RGB-D frame; with ``T_base_camera`` (base frame, table top near z = 0),
            or without (the table plane then defines the frame: :mod:`perception.table_frame`).
        case: a :class:`planning.case.Case`, or ``None`` (objects named ``obj<k>``).
        segmenter: a :class:`~perception.segmenters.Segmenter` (default
            :class:`~perception.segmenters.FootprintSegmenter`).
        config: perception settings.
        strict: raise when the objects found do not match the case (otherwise report
            them in ``unmatched`` / ``missing``).
        reference: ``(n, 3)`` poses where the case's objects are believed to be (in a
            percept-plan-act loop: the previous state); default the case's start. A camera
            cannot tell identical copies apart, nor the yaws of a shape that looks the
            same rotated (a rectangle declared ``symmetry: 1``, a nearly round polygon):
            such ties go to the assignment and the yaw closest to the reference
            (:func:`~perception.pose_fit.yaw_ambiguities`).
        workspace: ``(x_min, x_max, y_min, y_max)`` (m) to render, plus the margin;
            default the case's workspace, without a case the visible table region.

    Raises:
        NoTablePlaneError: no table plane (or no table region) in the frame.
        ObjectCountError: (``strict``) object count differs, or an object is unlike the
            case object it was assigned to (assignment cost, or fit IoU < ``min_score``).
        OffWorkspaceError: (``strict``) a matched object's footprint leaves the workspace.
        PerceptionError: no valid depth.
    """
    t0 = time.perf_counter()
    cfg = config or PerceptionConfig()
    seg = segmenter or FootprintSegmenter()
    if workspace is None and case is not None:
        workspace = case.workspace.bounds
    view = observe(frame, cfg, None if workspace is None else workspace_bounds(workspace, cfg))
    masks = _object_masks(view, seg, case)
    polys = [mask_polygon(m, view.grid) for m in masks]
    obs = [_observation(m, view.heightmap, cfg) for m in masks]
    if case is None:
        objects = [_unnamed_object(masks[i], polys[i], obs[i], f"obj{i}")
                   for i in range(len(masks))]
        return SceneResult(frame=frame.name, objects=objects, time_s=time.perf_counter() - t0,
                           heightmap=view.heightmap, plane=view.plane, segmenter=seg.name,
                           reference_frame=view.reference_frame, view=view)

    ref = _reference_poses(case, reference, frame.name)
    assigned, extra, missing = match_objects(obs, case.objects, source=frame.name,
                                             strict=strict, reference=ref)
    objects, rejected = _fit_assigned(view, case, assigned, masks, polys, obs, ref, cfg,
                                      strict, frame.name)
    extra += [i for i, _ in rejected]
    missing += [j for _, j in rejected]
    unmatched = [_unnamed_object(masks[i], polys[i], obs[i], f"obj{i}") for i in sorted(extra)]
    missing_names = [case.objects[j].name for j in sorted(missing)]
    outside = _check_workspace(objects, case, cfg, frame.name, strict)
    return SceneResult(frame=frame.name, objects=objects, unmatched=unmatched,
                       missing=missing_names, time_s=time.perf_counter() - t0,
                       heightmap=view.heightmap, plane=view.plane, case=case.name,
                       segmenter=seg.name, off_workspace=outside,
                       reference_frame=view.reference_frame, view=view)


def _object_masks(view: SceneView, seg: Segmenter, case) -> list[np.ndarray]:
    """The objects' ``(rows, cols)`` bool masks on ``view``'s heightmap grid: the
    segmenter's (:func:`segment`); with a case and fewer regions than its objects (touching
    objects of the same colour and height), regions cut by the case's footprints
    (:func:`_split_merged`) for segmenters with a ``min_area`` (m^2) and no watershed."""
    masks = segment(view, seg)
    if (case is not None and len(masks) < case.n and hasattr(seg, "min_area")
            and not getattr(seg, "watershed", False)):
        # Too few regions: touching objects of the same colour and height.
        masks = _split_merged(masks, case, view.grid, seg.min_area)
    return masks


def _unnamed_object(mask: np.ndarray, polygon: np.ndarray, ob: Observation,
                    name: str) -> SceneObject:
    """A perceived object that no case object names: pose ``[x, y, yaw]`` (m, rad) at the
    mask's centroid ``ob.centre`` with the mask's principal axis (yaw modulo pi), and the
    ``(m, 2)`` outline ``polygon`` (m) moved from the heightmap's frame into that pose's
    object frame."""
    c = ob.centre
    yaw = principal_yaw(mask)
    R = np.array([[np.cos(yaw), np.sin(yaw)], [-np.sin(yaw), np.cos(yaw)]])
    local = (polygon - c) @ R.T
    return SceneObject(name=name, pose=np.array([c[0], c[1], yaw]), polygon=local,
                       height=ob.height, score=1.0, mask=mask)


def _reference_poses(case, reference: np.ndarray | None, source: str) -> np.ndarray:
    """``(n, 3)`` float poses ``[x, y, yaw]`` (m, rad) where the case's objects are
    believed to be: ``reference``, default the case's start.

    Raises:
        BadInputError: (naming ``source``) not ``case.n`` finite poses.
    """
    ref = np.asarray(case.start if reference is None else reference, dtype=float)
    if ref.shape != (case.n, 3) or not np.all(np.isfinite(ref)):
        raise BadInputError(f"reference must be {case.n} finite poses [x, y, yaw], got shape "
                            f"{ref.shape}", source=source, field="reference")
    return ref


def _fit_assigned(view: SceneView, case, assigned: dict[int, int], masks: list[np.ndarray],
                  polys: list[np.ndarray], obs: list[Observation], ref: np.ndarray,
                  cfg: PerceptionConfig, strict: bool, source: str
                  ) -> tuple[list[SceneObject], list[tuple[int, int]]]:
    """Fit each case object's polygon to the mask assigned to it (``assigned``: mask
    index -> case object index), in the case's order.

    Returns:
        The matched objects (pose ``[x, y, yaw]`` in m, rad; the observed outline
        ``polys[i]`` in the view's frame, m), and the ``(mask, case object)`` index pairs
        whose fit overlaps less than ``cfg.min_score`` (IoU; only when not ``strict``).

    Raises:
        ObjectCountError: (``strict``) a fit below ``cfg.min_score``.
    """
    by_spec = {j: i for i, j in assigned.items()}
    objects, rejected = [], []
    for j, spec in enumerate(case.objects):
        if j not in by_spec:
            continue
        i = by_spec[j]
        pose, score = _fit_case_object(view, masks[i], obs[i].height, spec, ref[j, 2], cfg)
        if score < cfg.min_score:
            if strict:
                raise ObjectCountError(
                    f"the object found at ({obs[i].centre[0]:.3f}, {obs[i].centre[1]:.3f}) "
                    f"does not look like it (overlap {score:.2f} < {cfg.min_score})",
                    source=source, obj=spec.name, field="objects")
            rejected.append((i, j))
            continue
        objects.append(SceneObject(name=spec.name, pose=pose, polygon=polys[i],
                                   height=obs[i].height, score=score, mask=masks[i]))
    return objects, rejected


def _fit_case_object(view: SceneView, mask: np.ndarray, top: float, spec, ref_yaw: float,
                     cfg: PerceptionConfig) -> tuple[np.ndarray, float]:
    """The pose ``[x, y, yaw]`` (m, rad) of case object ``spec`` registered to its
    ``(rows, cols)`` ``mask`` (:func:`~perception.pose_fit.fit_pose` on the flat top's
    pixels, :func:`_top_evidence`; ``top`` is the object's top height, m), the yaw taken
    among those the camera cannot tell apart closest to ``ref_yaw`` (rad: the yaw
    branches of a near-symmetric outline, :func:`~perception.pose_fit.choose_branch`,
    then its look-alike rotations); and the fit's IoU."""
    hm = view.heightmap
    fit_mask, off_top = _top_evidence(mask, hm, top, cfg)
    fit = fit_pose(fit_mask, view.grid, spec.polygon, spec.symmetry,
                   cfg.coarse_step_deg, cfg.fine_step_deg, known=hm.valid & ~off_top,
                   viewpoint=view.T_frame_camera[:2, 3])
    branches = _yaw_branches(spec)
    if len(branches) > 1:
        # near-symmetric: of the branches the mask cannot tell apart, the one nearest the
        # reference (an object that did not move keeps its yaw)
        fit = choose_branch(fit_mask, view.grid, spec.polygon, fit.pose, spec.symmetry,
                            branches, ref_yaw, known=hm.valid & ~off_top,
                            viewpoint=view.T_frame_camera[:2, 3])
    pose = nearest_equivalent(fit.pose, spec.polygon, spec.symmetry,
                              _yaw_ambiguities(spec), ref_yaw)
    return pose, fit.score


def _top_evidence(mask: np.ndarray, hm: Heightmap, top: float, cfg: PerceptionConfig
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The pixels of ``mask`` a pose fit may use, and those it must treat as unknown: both
    ``(rows, cols)`` bool. Prisms have flat tops: seen pixels farther than
    ``cfg.top_tolerance`` (m) from the top height ``top`` (m) are not evidence, nor are the
    pixels a footprint took over from unknown space; when that would drop more than half
    the seen pixels, all seen pixels are used (and none is unknown)."""
    seen = mask & hm.valid
    off_top = seen & (np.abs(np.nan_to_num(hm.height, nan=0.0) - top) > cfg.top_tolerance)
    fit_mask = seen & ~off_top
    if fit_mask.sum() < 0.5 * seen.sum():
        fit_mask, off_top = seen, np.zeros_like(off_top)
    return fit_mask, off_top


def _check_workspace(objects: list[SceneObject], case, cfg: PerceptionConfig, source: str,
                     strict: bool) -> list[str]:
    """Names of objects whose placed footprint leaves the workspace by more than
    ``cfg.workspace_tolerance``; with ``strict`` the first raises OffWorkspaceError."""
    x0, x1, y0, y1 = case.workspace.bounds
    tol = cfg.workspace_tolerance
    outside = []
    for ob in objects:
        spec = case.objects[case.index(ob.name)]
        c, s = np.cos(ob.pose[2]), np.sin(ob.pose[2])
        v = spec.polygon @ np.array([[c, s], [-s, c]]) + ob.pose[:2]
        out = max(x0 - v[:, 0].min(), v[:, 0].max() - x1, y0 - v[:, 1].min(), v[:, 1].max() - y1)
        if out > tol:
            if strict:
                raise OffWorkspaceError(f"footprint leaves the workspace by {out * 1000:.0f} "
                                        f"mm (pose {ob.pose[0]:.3f}, {ob.pose[1]:.3f})",
                                        source=source, obj=ob.name, field="pose")
            outside.append(ob.name)
    return outside


def poses_for_case(result: SceneResult, case) -> np.ndarray:
    """The ``(n, 3)`` float64 state in ``case``'s object order, yaw wrapped to (-pi, pi].

    Raises:
        PerceptionError: (naming the object) when a case object is missing from ``result``.
    """
    found = {o.name: o.pose for o in result.objects}
    state = np.zeros((case.n, 3))
    for j, name in enumerate(case.names):
        if name not in found:
            raise PerceptionError("object not found in the frame", source=result.frame, obj=name)
        state[j] = found[name]
    state[:, 2] = np.mod(state[:, 2] + np.pi, 2 * np.pi) - np.pi
    state[:, 2] = np.where(state[:, 2] == -np.pi, np.pi, state[:, 2])
    return state
