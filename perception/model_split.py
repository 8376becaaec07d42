"""Split a region that holds several touching, look-alike objects with the case's shapes.

The height segmenter cannot cut between touching objects of the same colour and height,
and a distance-transform watershed only cuts at necks (a narrow bar against a wide box has
none). Knowing the case's footprints, a region is *explained* by a few of them instead:
a footprint is placed where it covers the most region pixels still unexplained (all
translations at once with ``cv2.matchTemplate``, yaws on a grid); every footprint that
lies inside the region is tried first, the others are added greedily, the placements
are then refined against each other, and the explanation with the best score wins: the
IoU of its footprints with the region, a pixel two footprints share counted twice
(objects do not overlap). The region is cut only when that beats the best single
footprint; then every region pixel goes to the nearest placed footprint.

Scoring whole explanations matters on noisy frames. There a region is wider than its
objects (a pixel of outline noise all round, and the occluded gap between two objects a
centimetre apart closed into it), so a footprint larger than any object in it can still
lie 94 to 95 % inside it, and a footprint of the pair can lie in it at a wrong yaw.
Placing the largest footprint that fits first took such a decoy and left a remainder
nothing explained (the simulated D455 frames of the paper's case_8_1 and real_case_8_2:
the decoy's IoU is 0.80, the true pair's score 0.91 to 0.95).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

from perception.polygons import polygon_centroid
from perception.segmenters.base import grow_labels

_PAD = 2                       # pixels of empty border around the region's crop


def _template(polygon: np.ndarray, yaw: float, pixel_size: float) -> np.ndarray:
    """The polygon rotated by ``yaw`` about its centroid, rasterised (uint8 0/1), tight."""
    c, s = np.cos(yaw), np.sin(yaw)
    v = (np.asarray(polygon, float) - polygon_centroid(polygon)) @ np.array([[c, s], [-s, c]])
    px = v / pixel_size                                  # (x, y) -> (col, row) offsets
    px -= px.min(axis=0)
    w, h = (np.ceil(px.max(axis=0)) + 1).astype(int)
    img = np.zeros((h, w), np.uint8)
    cv2.fillPoly(img, [np.round(px * 16).astype(np.int32)], 1, shift=4)
    return img


def _point_symmetric(polygon: np.ndarray, tolerance: float = 1e-3) -> bool:
    """Whether ``polygon`` (m) maps onto itself when turned by 180 degrees about its
    centroid (every vertex has a mirrored vertex within ``tolerance``, m): then yaws
    in ``[0, 180)`` degrees give every template, otherwise ``[0, 360)`` are needed."""
    v = np.asarray(polygon, float)
    if len(v) > 1 and np.allclose(v[0], v[-1]):
        v = v[:-1]
    v = v - polygon_centroid(v)
    d = np.linalg.norm(v[:, None, :] + v[None, :, :], axis=2)
    return bool(np.all(d.min(axis=1) <= tolerance))


@dataclass(frozen=True, eq=False)
class _Template:
    """Footprint ``index`` at yaw number ``yaw_index`` of its grid: ``mask`` float32 0/1
    (for matchTemplate) of ``n`` pixels."""

    index: int
    yaw_index: int
    mask: np.ndarray
    n: float


def _templates(polygons: list[np.ndarray], pixel_size: float, yaw_step_deg: float
               ) -> list[list[_Template]]:
    """Per footprint, its templates on the yaw grid (``yaw_step_deg``, degrees)."""
    bank = []
    for i, poly in enumerate(polygons):
        v = np.ascontiguousarray(poly, dtype=float)
        masks = _footprint_masks(v.tobytes(), len(v), float(pixel_size), float(yaw_step_deg))
        bank.append([_Template(i, j, t, float(t.sum())) for j, t in enumerate(masks)])
    return bank


@functools.lru_cache(maxsize=256)
def _footprint_masks(vertices: bytes, count: int, pixel_size: float, yaw_step_deg: float
                     ) -> tuple[np.ndarray, ...]:
    """The float32 templates of one footprint (``count`` float64 vertices, m) on the yaw
    grid, over 180 degrees for a point-symmetric footprint, else 360 (cached: a frame's
    regions, and the frames of one run, share a case's footprints)."""
    poly = np.frombuffer(vertices, dtype=float).reshape(count, 2)
    span = 180.0 if _point_symmetric(poly) else 360.0
    out = []
    for yaw in np.radians(np.arange(0.0, span, yaw_step_deg)):
        t = _template(poly, yaw, pixel_size).astype(np.float32)
        t.setflags(write=False)
        out.append(t)
    return tuple(out)


@dataclass(frozen=True, eq=False)
class _Placement:
    """A template at column ``x``, row ``y`` (top-left, crop pixels); ``inside``: its
    pixels on the region pixels still unexplained."""

    template: _Template
    x: int
    y: int
    inside: float

    @property
    def window(self) -> tuple[slice, slice]:
        h, w = self.template.mask.shape
        return slice(self.y, self.y + h), slice(self.x, self.x + w)


def _placements(left: np.ndarray, templates: list[_Template]) -> list[_Placement]:
    """Per template that fits in ``left``'s crop, the translation with the most of its
    pixels on ``left`` (float32 0/1)."""
    out = []
    for t in templates:
        if t.mask.shape[0] > left.shape[0] or t.mask.shape[1] > left.shape[1]:
            continue
        _, top, _, (x, y) = cv2.minMaxLoc(cv2.matchTemplate(left, t.mask, cv2.TM_CCORR))
        out.append(_Placement(t, int(x), int(y), float(top)))
    return out


def _best(placements: list[_Placement]) -> _Placement | None:
    """The placement with the largest share of its footprint on unexplained pixels."""
    return max(placements, key=lambda p: p.inside / p.template.n, default=None)


class _Explanation:
    """Footprints placed on one region (crop pixels) and how well they explain it.

    The score is the IoU of the footprints with the region where a pixel two footprints
    share counts twice, as a pixel outside the region does (objects do not overlap):
    ``inter / (region + placed - inter)``, with ``inter`` the region pixels they cover
    and ``placed`` the sum of their areas (pixels). For one footprint it is its IoU.

    Attributes:
        region: ``(rows, cols)`` bool, the padded crop of the region.
        left: float32 0/1, region pixels no placed footprint covers yet.
        labels: int32, ``k`` on the region pixels footprint ``k`` (1-based) took first.
        placements: the placed footprints, in order.
        inter, placed: see above (pixels).
    """

    def __init__(self, region: np.ndarray):
        self.region = region
        self.left = region.astype(np.float32)
        self.labels = np.zeros(region.shape, np.int32)
        self.placements: list[_Placement] = []
        self.inter = 0.0
        self.placed = 0.0
        self.area = float(region.sum())

    @property
    def used(self) -> list[int]:
        """The placed footprints' indices."""
        return [p.template.index for p in self.placements]

    @property
    def score(self) -> float:
        return _overlap_iou(self.inter, self.area, self.placed)

    def score_with(self, p: _Placement) -> float:
        """The score after adding ``p`` (nothing changes)."""
        return _overlap_iou(self.inter + p.inside, self.area, self.placed + p.template.n)

    def add(self, p: _Placement) -> None:
        win = p.window
        take = (p.template.mask > 0) & (self.left[win] > 0)
        self.inter += float(take.sum())
        self.placed += p.template.n
        self.labels[win][take] = len(self.placements) + 1
        self.left[win][take] = 0.0
        self.placements.append(p)

    def contains(self, p: _Placement) -> float:
        """Share of ``p``'s footprint on region pixels (taken or not)."""
        t = p.template
        return float((t.mask > 0)[self.region[p.window]].sum()) / t.n

    def copy(self) -> _Explanation:
        out = _Explanation.__new__(_Explanation)
        out.region, out.area = self.region, self.area
        out.left, out.labels = self.left.copy(), self.labels.copy()
        out.placements, out.inter, out.placed = list(self.placements), self.inter, self.placed
        return out


def _overlap_iou(inter: float, area: float, placed: float) -> float:
    """``inter / (area + placed - inter)``: the IoU of footprints of ``placed`` pixels in
    all, ``inter`` of them on a region of ``area`` pixels, shared pixels counted twice."""
    union = area + placed - inter
    return inter / union if union > 0 else 0.0


def _fitting(state: _Explanation, bank: list[list[_Template]], min_containment: float,
             sizes: tuple[float, float] = (0.0, np.inf)) -> list[_Placement]:
    """The placement of every unused footprint of ``sizes[0]`` to ``sizes[1]`` pixels on
    the most region pixels still unexplained, of those that lie at least
    ``min_containment`` inside the region."""
    used = state.used
    out = []
    for i, ts in enumerate(bank):
        if (i in used or not ts or max(t.n for t in ts) < sizes[0]
                or min(t.n for t in ts) > sizes[1]):
            continue
        p = _best(_placements(state.left, ts))
        if p is not None and state.contains(p) >= min_containment:
            out.append(p)
    return out


def _sizes(state: _Explanation, slots: int, floor: float) -> tuple[float, float]:
    """Footprint areas (pixels) worth adding when the score must reach ``floor`` with
    at most ``slots`` more footprints: the score is at most ``placed / area`` and at most
    ``area / placed``, so the placed total must end between ``floor * area`` and
    ``area / floor``."""
    hi = state.area / floor - state.placed if floor > 0 else np.inf
    lo = floor * state.area - state.placed if slots == 1 else 0.0
    return lo, hi


def _bound(state: _Explanation) -> float:
    """The highest score any placement of ``state``'s footprints can reach (their total
    area against the region's: see :func:`_sizes`)."""
    lo, hi = sorted((state.placed, state.area))
    return lo / hi if hi > 0 else 0.0


def _complete(state: _Explanation, bank: list[list[_Template]], max_objects: int,
              min_containment: float, min_px: float, floor: float = 0.0) -> _Explanation:
    """Add footprints one at a time, each the one that raises the score most, while that
    raises it, fewer than ``max_objects`` are placed and ``min_px`` pixels are left;
    footprints that cannot bring the score to ``floor`` are not tried (:func:`_sizes`)."""
    while len(state.placements) < max_objects and state.left.sum() >= min_px:
        sizes = _sizes(state, max_objects - len(state.placements), floor)
        options = _fitting(state, bank, min_containment, sizes)
        if not options:
            break
        scores = [state.score_with(p) for p in options]
        k = int(np.argmax(scores))
        if scores[k] <= state.score:
            break
        state.add(options[k])
    return state


def _on(left: np.ndarray, p: _Placement) -> float:
    """Pixels of ``p``'s footprint on ``left`` (float32 0/1)."""
    return float(left[p.window][p.template.mask > 0].sum())


def _refine(state: _Explanation, bank: list[list[_Template]], rounds: int = 3
            ) -> _Explanation:
    """Re-place every footprint, in turn, where it covers the most region pixels the
    others leave (any yaw of the grid), for up to ``rounds`` rounds or until none moves:
    the first footprint was placed without knowing the others, and a region wider than
    its objects lets it lie at a wrong yaw or drift onto a neighbour's pixels."""
    placed = list(state.placements)
    for _ in range(rounds):
        moved = False
        for k, p in enumerate(placed):
            others = np.zeros(state.region.shape, bool)
            for j, q in enumerate(placed):
                if j != k:
                    others[q.window] |= q.template.mask > 0
            left = (state.region & ~others).astype(np.float32)
            q = _best(_placements(left, bank[p.template.index]))
            if q is not None and q.inside / q.template.n > _on(left, p) / p.template.n:
                placed[k] = q
                moved = True
        if not moved:
            break
    out = _Explanation(state.region)
    for p in placed:
        out.add(p)
    return out if out.score > state.score else state


@dataclass(eq=False)
class RegionSplit:
    """What :func:`explain_region` found.

    Attributes:
        pieces: disjoint bool masks covering the region, one per placed footprint; the
            region alone when no explanation by two or more footprints won.
        score: the winning explanation's score (:class:`_Explanation`; the IoU of its
            footprints with the region, shared pixels counted twice).
        single_score: the best IoU of one footprint (any yaw and translation) with it.
    """

    pieces: list[np.ndarray]
    score: float
    single_score: float


def explain_region(region: np.ndarray, polygons: list[np.ndarray], pixel_size: float,
                   max_objects: int, yaw_step_deg: float = 5.0, min_containment: float = 0.93,
                   min_area: float = 3e-4, min_gain: float = 0.02) -> RegionSplit:
    """Explain ``region`` (bool mask) by up to ``max_objects`` footprints from ``polygons``.

    Every footprint that lies at least ``min_containment`` inside the region is tried
    first, the others are added greedily (:func:`_complete`), and the explanation with
    the highest score wins. It cuts the region when it has two or more footprints and
    its score beats the best single footprint's IoU by ``min_gain``.

    Args:
        region: ``(rows, cols)`` bool, one connected region of a heightmap.
        polygons: candidate footprints (object frame, m); each may be used once.
        pixel_size: metres per pixel.
        max_objects: most pieces to cut.
        yaw_step_deg: yaw grid of the placement search (degrees).
        min_containment: share of a placed footprint that must lie inside the region.
        min_area: unexplained region area (m^2) below which no footprint is added.
        min_gain: score an explanation by several footprints must gain over one.
    """
    rows, cols = np.nonzero(region)
    r0, c0 = rows.min(), cols.min()
    crop = region[r0:rows.max() + 1, c0:cols.max() + 1]
    start = _Explanation(np.pad(crop, _PAD))
    bank = _templates(polygons, pixel_size, yaw_step_deg)
    scans = [_placements(start.left, ts) for ts in bank]
    single = max((_overlap_iou(p.inside, start.area, p.template.n) for ps in scans for p in ps),
                 default=0.0)
    firsts = [p for p in (_best(ps) for ps in scans)
              if p is not None and start.contains(p) >= min_containment]
    min_px = min_area / pixel_size ** 2
    best = None
    # largest first: a good explanation found early raises the floor, which prunes
    for first in sorted(firsts, key=lambda p: -p.template.n) if max_objects >= 2 else []:
        floor = max(single + min_gain, best.score if best is not None else 0.0)
        if first.template.n > start.area / floor:
            continue
        state = start.copy()
        state.add(first)
        state = _complete(state, bank, max_objects, min_containment, min_px, floor)
        if len(state.placements) >= 2 and _bound(state) > floor:
            state = _refine(state, bank)
        if len(state.placements) >= 2 and (best is None or state.score > best.score):
            best = state
    if best is None or best.score < single + min_gain:
        return RegionSplit([region], single, single)
    return RegionSplit(_pieces(best, region, crop, (r0, c0)), best.score, single)


def _pieces(state: _Explanation, region: np.ndarray, crop: np.ndarray,
            origin: tuple[int, int]) -> list[np.ndarray]:
    """Full-size masks of the placed footprints, every region pixel given to the
    nearest one."""
    r0, c0 = origin
    labels = grow_labels(state.labels, state.region, max_iter=max(crop.shape))
    out = []
    for k in range(1, len(state.placements) + 1):
        m = np.zeros(region.shape, bool)
        m[r0:r0 + crop.shape[0], c0:c0 + crop.shape[1]] = labels[_PAD:-_PAD, _PAD:-_PAD] == k
        if m.any():
            out.append(m)
    return out


def split_region(region: np.ndarray, polygons: list[np.ndarray], pixel_size: float,
                 max_objects: int, yaw_step_deg: float = 5.0, min_containment: float = 0.93,
                 min_area: float = 3e-4) -> list[np.ndarray]:
    """The pieces of :func:`explain_region`: disjoint bool masks covering ``region``
    (one per placed footprint), or ``[region]`` when no explanation by two or more
    footprints wins."""
    return explain_region(region, polygons, pixel_size, max_objects, yaw_step_deg,
                          min_containment, min_area).pieces
