"""The default segmenter: one mask per footprint on the table, for household objects.

Objects are found in the camera image (:mod:`perception.segmenters.image_regions`), where
occlusion does not cut them, then each one's **footprint** is built on the heightmap:

1. the heightmap pixels whose point belongs to the object (``Heightmap.source``), and
   high pixels of no object next to them;
2. gaps closed through *unknown* pixels only (no depth: occlusion shadows, missing
   returns) with a disk of ``close_radius``; visible table is never added;
3. pieces separated by unknown space joined (the convex hull of the pieces, restricted
   to the pieces and unknown pixels: a drill's head and its base behind the head's
   shadow), pieces smaller than ``min_piece_fraction`` of the largest dropped;
4. holes filled (the inside of a bowl, the occluded inside of a mug); then low pixels
   in or near the footprint that have the object's hue rather than the table's join it
   (the inside bottom and the lower wall of a shallow bowl read at table height);
5. objects merged into one footprint when one lies mostly inside the other's convex hull
   (``contain_fraction``: a shaker standing in a bowl, a can lying on another) or when
   together they close a ring that neither closes alone (``ring_gain``), or when their
   tops are as high and no table shows between them (``rim_*``: the inside and the
   outside of a cup, which the rim's occlusion separates in the image), or when a small
   piece sits against a larger one with no table between (``fragment_*``);
5b. two objects joined when they are the two visible ends of one object partly hidden
   behind another (``occluded_*``): their tops are as high (the ``rim_*`` level test),
   the space between them on the table is unknown (the occluder's shadow) rather than
   visible table or a third object's footprint, and in the camera image what lies
   between them is a third object (the occluder, standing in front);
   two objects one behind the other along the line of sight also leave unknown space
   between them, but they meet in the image (a depth step), the two ends do not;
5c. two objects joined when they are two arcs of one round rim (``round_*``): an upright
   bowl, pot or cup seen obliquely shows its near outer wall and its far inner wall,
   which the rim's occlusion separates in the image and whose inside is unknown or
   reads at table height; their tops are as high, their joint convex hull is round (it
   fills at least ``round_fill`` of its smallest enclosing circle: a disc fills 1, a
   square 0.64, two touching discs 0.57) and each of the two spans that circle (its own
   enclosing circle's radius is at least ``round_span`` of it), not a small piece
   beside a large one;
6. a footprint split where it falls into flat-topped parts of clearly different,
   uniform hues (touching plain boxes; printed packaging is not uniform and a
   two-coloured tool is not flat: they stay whole);
7. footprints smaller than ``min_area``, larger than ``max_area``, or lying mostly off
   the table region dropped.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
import shapely

from perception.segmenters.base import disjoint, grow_labels
from perception.segmenters.image_regions import ImageRegionParams, image_regions


def _disk(radius_px: int) -> np.ndarray:
    r = max(int(radius_px), 1)
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))


def fill_holes(mask: np.ndarray) -> np.ndarray:
    """``mask`` with every region of ``~mask`` not connected to the image border filled."""
    m = mask.astype(np.uint8)
    pad = np.pad(1 - m, 1, constant_values=1)
    n, labels = cv2.connectedComponents(pad, connectivity=4)
    outside = labels == labels[0, 0]
    return ~outside[1:-1, 1:-1]


def _window(mask: np.ndarray, pad: int) -> tuple[slice, slice]:
    """Row and column slices of ``mask``'s bounding box grown by ``pad`` pixels (clipped):
    the per-object steps run on that window, not on the whole grid."""
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    if rows.size == 0:
        return slice(0, 0), slice(0, 0)
    return (slice(max(rows[0] - pad, 0), min(rows[-1] + pad + 1, mask.shape[0])),
            slice(max(cols[0] - pad, 0), min(cols[-1] + pad + 1, mask.shape[1])))


def _hull_mask(mask: np.ndarray) -> np.ndarray:
    """The filled convex hull of ``mask``'s pixels (bool, same shape)."""
    pts = cv2.findNonZero(mask.astype(np.uint8))
    out = np.zeros(mask.shape, np.uint8)
    if pts is not None:
        cv2.fillConvexPoly(out, cv2.convexHull(pts), 1)
    return out.astype(bool) | mask


@dataclass
class FootprintSegmenter:
    """See the module docstring. Lengths in metres, areas in m^2.

    Attributes:
        regions: thresholds of the image-space step.
        absorb_pixels: high heightmap pixels of no object join the object they touch, up
            to this many pixels away.
        seal_pixels: holes are filled as if the outline were grown by this many pixels
            (and shrunk back): a thin rim broken by a pixel still encloses its inside.
        close_radius: radius of the closing through unknown pixels (m).
        min_piece_fraction: pieces of a footprint smaller than this share of its largest
            piece are dropped (stray points).
        contain_fraction: merge an object into another when this share of its footprint
            lies inside the other's convex hull.
        ring_gain: merge two objects when, each grown by ``close_radius``, they enclose
            together more than this share of their areas beyond what each encloses
            alone (they close a ring between them).
        table_color_margin, grow_distance, min_brightness: a low pixel in a footprint's
            convex hull or within ``grow_distance`` (m) of it joins the object when its
            chromaticity (``rgb / sum``) is closer to the object's median than to the
            table's and further than ``table_color_margin`` from the table's (shadows
            keep the table's chromaticity); pixels and objects darker than
            ``min_brightness`` (mean of R, G, B in 0..255) take no part; a patch smaller
            than ``min_fill_area`` (m^2) is the foot of a wall and stays out.
        rim_tolerance, rim_table_fraction, rim_hull_fill: merge two objects whose tops
            are as high (within ``max(rim_tolerance, 15 %)``, m), whose joint convex hull
            shows at most ``rim_table_fraction`` of visible table and whose own hulls
            fill at least ``rim_hull_fill`` of it (the two sides of one rim tile it; two
            objects side by side in each other's shadow do not), and whose median
            chroma (CIE a*, b* of their high pixels) differ by at most ``rim_chroma``
            (one rim is one material; two plain boxes side by side are not).
        fragment_fraction, fragment_area, fragment_table_fraction: a piece smaller than
            this share of its neighbour and than ``fragment_area`` (m^2) joins it,
            whatever its height, when their joint convex hull shows at most this share of
            visible table (a sliver of a bowl's outer wall; a small object standing in
            a big one's shadow is larger than a sliver).
        color_edge: chroma difference (CIE a*, b*; 3x3 gradient) that bounds a colour
            part (lightness is left out: shading changes it within one object).
        uniform_color: largest a*/b* standard deviation of a part that counts as uniform.
        min_part_fraction, min_part_area: colour parts smaller than this share of the
            footprint, or than this area (m^2), do not split it.
        flat_tolerance: a colour part splits off only when its top is flat within this
            (m, 10th to 90th percentile): plain boxes side by side, not the orange and
            black halves of a drill.
        occluded_table_fraction: (step 5b) the space between two objects' footprints
            (their joint convex hull less both) may show at most this share of visible
            table, and hold at most this share of other objects' footprints, for them to
            be the two ends of one hidden object (the occluder stands in front of the
            hidden part, not between the ends: three boxes packed in a row stay three).
        occluded_image_fraction: (step 5b) at least this share of the image pixels
            between the two (their joint image hull less both) must belong to a third
            object.
        occluded_apart_pixels: (step 5b) two objects whose image regions come closer
            than this (image pixels) are not joined: the image step has told them apart
            (a depth step between them: one stands behind the other).
        round_fill, round_span: (step 5c) the joint hull of two arcs of one rim fills at
            least ``round_fill`` of its smallest enclosing circle, and each arc's own
            enclosing circle has at least ``round_span`` of that circle's radius.
        min_area, max_area: footprint areas kept (m^2); 5 cm^2 is about the smallest
            top a suction cup can seal on, and drops slivers of a larger object.
        min_on_table: share of a footprint that must lie on the table region.
    """

    regions: ImageRegionParams = field(default_factory=ImageRegionParams)
    absorb_pixels: int = 3
    seal_pixels: int = 2
    close_radius: float = 0.008
    min_piece_fraction: float = 0.1
    contain_fraction: float = 0.6
    ring_gain: float = 0.15
    color_edge: float = 14.0
    uniform_color: float = 6.0
    min_part_fraction: float = 0.2
    min_part_area: float = 5e-4
    flat_tolerance: float = 0.006
    table_color_margin: float = 0.025
    min_brightness: float = 40.0
    grow_distance: float = 0.03
    min_fill_area: float = 1e-4
    rim_tolerance: float = 0.015
    rim_table_fraction: float = 0.10
    rim_hull_fill: float = 0.78
    rim_chroma: float = 15.0
    fragment_fraction: float = 0.25
    fragment_table_fraction: float = 0.05
    fragment_area: float = 1e-3
    occluded_table_fraction: float = 0.10
    occluded_image_fraction: float = 0.5
    occluded_apart_pixels: int = 3
    round_fill: float = 0.75
    round_span: float = 0.8
    min_area: float = 5e-4
    max_area: float = 0.25
    min_on_table: float = 0.5
    name: str = "footprint"

    # -- the Segmenter protocol on a bare heightmap (no camera image) -------------------
    def segment(self, height: np.ndarray, color: np.ndarray, pixel_size: float
                ) -> list[np.ndarray]:
        """Without the camera image: connected above-table regions of the heightmap,
        holes filled, split by colour (steps 4, 6 and 7 without the image-space step)."""
        h = np.nan_to_num(np.asarray(height, dtype=np.float32), nan=0.0)
        fg = cv2.morphologyEx((h > self.regions.min_height).astype(np.uint8), cv2.MORPH_OPEN,
                              np.ones((3, 3), np.uint8))
        n, labels = cv2.connectedComponents(fg, connectivity=8)
        masks = [fill_holes(labels == k) for k in range(1, n)]
        masks = self._split_colors(masks, color, pixel_size, height)
        px = pixel_size * pixel_size
        return disjoint([m for m in masks if self.min_area <= m.sum() * px <= self.max_area])

    # -- with the whole view ---------------------------------------------------------
    def segment_view(self, view) -> list[np.ndarray]:
        """Footprint masks ``(rows, cols)`` bool on ``view``'s heightmap grid, pairwise
        disjoint (a :class:`perception.scene_view.SceneView`)."""
        hm = view.heightmap
        grid = hm.grid
        px_area = grid.pixel_size ** 2
        on_table = self._on_table_image(view)
        labels = image_regions(view.frame.depth, view.height, on_table, self.regions)
        if labels.max() == 0:
            return []
        src = hm.source
        hm_labels = np.where(src >= 0, labels.ravel()[np.maximum(src, 0)], 0)
        # high pixels whose image pixel fell out of every region (noise, a mixed return)
        # go to the region they touch
        high = np.nan_to_num(hm.height, nan=0.0) > self.regions.min_height
        hm_labels = grow_labels(hm_labels, high, max_iter=self.absorb_pixels)
        unknown = ~hm.valid
        r_px = int(round(self.close_radius / grid.pixel_size))
        masks = []
        for k in range(1, int(labels.max()) + 1):
            m = self._complete(hm_labels == k, unknown, r_px)
            if m.any():
                masks.append(m)
        masks = self._fill_concavities(masks, hm)
        masks = self._merge(masks, hm.height, r_px, grid.pixel_size, hm.color)
        masks = self._join_occluded(masks, view)
        masks = self._join_round_rims(masks, hm.height)
        masks = self._split_colors(masks, hm.color, grid.pixel_size, hm.height)
        table = self._table_mask(view)
        out = []
        for m in masks:
            area = m.sum() * px_area
            if not self.min_area <= area <= self.max_area:
                continue
            if (m & table).sum() < self.min_on_table * m.sum():
                continue
            out.append(m)
        return disjoint(sorted(out, key=lambda m: -int(m.sum())))

    def _on_table_image(self, view) -> np.ndarray:
        """``(H, W)`` bool image pixels whose point lies over the table hull."""

        pts = view.points
        ok = view.valid.copy()
        xy = pts[ok][:, :2]
        inside = shapely.contains_xy(view.table.polygon, xy[:, 0].astype(float),
                                     xy[:, 1].astype(float))
        ok[ok] = inside
        return ok

    def _table_mask(self, view) -> np.ndarray:
        """The table hull rasterised on the heightmap grid (bool)."""
        grid = view.grid
        rc = grid.world_to_pixel(view.table.hull)
        poly = np.round(rc[:, ::-1] * 16).astype(np.int32).reshape(-1, 1, 2)   # (col, row)
        out = np.zeros(grid.shape, np.uint8)
        cv2.fillPoly(out, [poly], 1, lineType=cv2.LINE_8, shift=4)
        return out.astype(bool)

    def _complete(self, seen: np.ndarray, unknown: np.ndarray, r_px: int) -> np.ndarray:
        """Steps 2-4 of the module docstring for one object's visible pixels."""
        if not seen.any():
            return seen
        win = _window(seen, 2 * r_px + 2)
        out = np.zeros_like(seen)
        out[win] = self._complete_window(seen[win], unknown[win], r_px)
        return out

    def _complete_window(self, seen: np.ndarray, unknown: np.ndarray, r_px: int) -> np.ndarray:
        closed = cv2.morphologyEx(seen.astype(np.uint8), cv2.MORPH_CLOSE, _disk(r_px)).astype(bool)
        m = seen | (closed & unknown)
        n, lab, stats, _ = cv2.connectedComponentsWithStats(m.astype(np.uint8), connectivity=8)
        if n > 2:
            areas = stats[1:, cv2.CC_STAT_AREA]
            keep = np.flatnonzero(areas >= self.min_piece_fraction * areas.max()) + 1
            m = np.isin(lab, keep)
            if len(keep) > 1:
                m |= _hull_mask(m) & unknown
                n2, lab2, st2, _ = cv2.connectedComponentsWithStats(m.astype(np.uint8),
                                                                    connectivity=8)
                if n2 > 2:   # still apart (visible table between): keep the largest piece
                    m = lab2 == 1 + int(np.argmax(st2[1:, cv2.CC_STAT_AREA]))
        return _fill_sealed_holes(m, _disk(self.seal_pixels))

    def _fill_concavities(self, masks: list[np.ndarray], hm) -> list[np.ndarray]:
        """Step 4b of the module docstring: visible pixels of no object in a footprint's
        convex hull or within ``grow_distance`` of it, connected to it, whose chromaticity
        (``rgb / (r + g + b)``, which shading leaves alone) is the object's rather than the
        table's, join it. Dark pixels and dark objects (mean RGB under ``min_brightness``)
        have no reliable chromaticity and are left out."""
        rgb = hm.color.astype(np.float32)
        total = rgb.sum(axis=2)
        chroma = rgb[..., :2] / np.maximum(total, 1.0)[..., None]
        bright = total >= 3 * self.min_brightness
        low = hm.valid & (np.nan_to_num(hm.height, nan=np.inf) < self.regions.min_height)
        claimed = np.zeros(low.shape, bool)
        for m in masks:
            claimed |= m
        table_px = low & ~claimed & bright
        if table_px.sum() < 50:
            return masks
        table_c = np.median(chroma[table_px], axis=0)
        grow_px = int(round(self.grow_distance / hm.grid.pixel_size))
        px_area = hm.grid.pixel_size ** 2
        near = _disk(grow_px)
        out = []
        for k, full in enumerate(masks):
            win = _window(full, grow_px + 2)
            m, valid = full[win], hm.valid[win]
            others = np.zeros(m.shape, bool)
            for j, o in enumerate(masks):
                if j != k:
                    others |= o[win]
            seen = m & valid & bright[win]
            # candidates: seen pixels of no object (table-level, or dropped between the
            # height thresholds, like the floor of a bowl as thick as min_height)
            cand = ((_hull_mask(m) | cv2.dilate(m.astype(np.uint8), near).astype(bool))
                    & ~m & ~others & valid & bright[win])
            if cand.sum() < 10 or seen.sum() < 0.5 * (m & valid).sum():
                out.append(full)
                continue
            c_win = chroma[win]
            obj_c = np.median(c_win[seen], axis=0)
            d_obj = np.linalg.norm(c_win[cand] - obj_c, axis=1)
            d_tab = np.linalg.norm(c_win[cand] - table_c, axis=1)
            take = np.zeros(m.shape, bool)
            take[cand] = (d_tab > self.table_color_margin) & (d_obj < d_tab)
            n, comp, cstats, _ = cv2.connectedComponentsWithStats(take.astype(np.uint8),
                                                                  connectivity=8)
            ring = cv2.dilate(m.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
            touching = np.unique(comp[ring & take])
            # a few pixels along the outline are the foot of a wall, not a floor or a
            # lower wall seen at table height: they would only blur the outline
            touching = [t for t in touching if t > 0
                        and cstats[t, cv2.CC_STAT_AREA] * px_area >= self.min_fill_area]
            add = np.isin(comp, touching)
            grown = full.copy()
            grown[win] = _fill_sealed_holes(m | add, _disk(self.seal_pixels))
            out.append(grown)
        return out

    def _merge(self, masks: list[np.ndarray], height: np.ndarray, r_px: int,
               pixel_size: float, color: np.ndarray | None = None) -> list[np.ndarray]:
        """Step 5 of the module docstring, until no pair merges."""
        px_area = pixel_size * pixel_size
        masks = list(masks)
        h = np.nan_to_num(height, nan=np.inf)
        table = h < self.regions.min_height        # visible table (unknown is +inf)
        k = _disk(r_px)
        chroma = None if color is None else _chroma_image(color)
        high = h > self.regions.min_height

        def same_color(win, a, b) -> bool:
            # the two sides of one rim are one material: their median chroma agree
            if chroma is None:
                return True
            c, up = chroma[win], high[win]
            c1, c2 = c[a & up], c[b & up]
            if not len(c1) or not len(c2):
                return True
            return float(np.linalg.norm(np.median(c1, axis=0) - np.median(c2, axis=0))) \
                <= self.rim_chroma

        def top(m):
            v = height[m]
            v = v[np.isfinite(v)]
            return float(np.percentile(v, 95)) if v.size else 0.0

        changed = True
        while changed and len(masks) > 1:
            changed = False
            areas = [int(m.sum()) for m in masks]
            boxes = [cv2.boundingRect(m.astype(np.uint8)) for m in masks]
            for i in range(len(masks)):
                for j in range(i + 1, len(masks)):
                    if not _boxes_touch(boxes[i], boxes[j]):
                        continue
                    win = _window(masks[i] | masks[j], 2 * r_px + 2)
                    a, b, tab = masks[i][win], masks[j][win], table[win]
                    small, big = (a, b) if areas[i] <= areas[j] else (b, a)
                    inside = (small & _hull_mask(big)).sum() >= self.contain_fraction * small.sum()
                    closes = _encloses(a, b, k) > self.ring_gain * (areas[i] + areas[j])
                    same_rim = False
                    if not (inside or closes):
                        ta, tb = top(masks[i]), top(masks[j])
                        level = abs(ta - tb) <= max(self.rim_tolerance, 0.15 * max(ta, tb))
                        fragment = (small.sum() < self.fragment_fraction * big.sum()
                                    and small.sum() * px_area < self.fragment_area)
                        if level or fragment:
                            hull = _hull_mask(a | b)
                            share = self.rim_table_fraction if level else self.fragment_table_fraction
                            same_rim = (tab & hull).sum() <= share * hull.sum()
                            if same_rim and level and not fragment:
                                # the two sides of one rim tile their joint hull; two
                                # objects side by side leave the space between them
                                tiled = (_hull_mask(a).sum() + _hull_mask(b).sum()) / hull.sum()
                                same_rim = tiled >= self.rim_hull_fill and same_color(
                                    win, a, b)
                    if inside or closes or same_rim:
                        merged = np.zeros_like(masks[i])
                        merged[win] = _closed_fill(a | b, k)
                        masks[i] = merged
                        del masks[j]
                        changed = True
                        break
                if changed:
                    break
        return masks

    def _join_occluded(self, masks: list[np.ndarray], view) -> list[np.ndarray]:
        """Step 5b of the module docstring, until no pair joins. A joined footprint is the
        two footprints and the unknown pixels of their joint convex hull (the hidden part)."""
        hm = view.heightmap
        h = np.nan_to_num(hm.height, nan=np.inf)
        table = h < self.regions.min_height        # visible table (unknown is +inf)
        unknown = ~hm.valid
        masks = list(masks)

        def top(m):
            v = hm.height[m]
            v = v[np.isfinite(v)]
            return float(np.percentile(v, 95)) if v.size else 0.0

        changed = True
        while changed and len(masks) > 2:
            changed = False
            owner = _image_owner(view, masks)
            tops = [top(m) for m in masks]
            for i in range(len(masks)):
                for j in range(i + 1, len(masks)):
                    ta, tb = tops[i], tops[j]
                    if abs(ta - tb) > max(self.rim_tolerance, 0.15 * max(ta, tb)):
                        continue
                    both = masks[i] | masks[j]
                    win = _window(both, 2)
                    hull = _hull_mask(both[win])
                    gap = hull & ~both[win]
                    if not gap.any() or (gap & table[win]).sum() > (
                            self.occluded_table_fraction * gap.sum()):
                        continue
                    others = np.zeros(hull.shape, bool)
                    for k, o in enumerate(masks):
                        if k not in (i, j):
                            others |= o[win]
                    if (gap & others).sum() > self.occluded_table_fraction * gap.sum():
                        continue      # a third object stands between them: a packed row
                    ia, ib = owner == i + 1, owner == j + 1
                    near_a = cv2.dilate(ia.astype(np.uint8), _disk(self.occluded_apart_pixels))
                    if (near_a.astype(bool) & ib).any():
                        continue      # they meet in the image: the image step told them apart
                    iwin = _window(ia | ib, 2)
                    ihull = _hull_mask((ia | ib)[iwin])
                    igap = ihull & ~(ia | ib)[iwin]
                    third = igap & (owner[iwin] > 0)
                    if not igap.any() or third.sum() < self.occluded_image_fraction * igap.sum():
                        continue
                    merged = both.copy()
                    merged[win] |= hull & unknown[win] & ~others
                    masks[i] = merged
                    del masks[j]
                    changed = True
                    break
                if changed:
                    break
        return masks

    def _join_round_rims(self, masks: list[np.ndarray], height: np.ndarray
                         ) -> list[np.ndarray]:
        """Step 5c of the module docstring, until no pair joins; the joined footprint is
        the two arcs' convex hull (the rim's round outline, its inside included) less
        other objects' pixels. ``height``: the heightmap (m, NaN unknown)."""
        masks = list(masks)

        def top(m):
            v = height[m]
            v = v[np.isfinite(v)]
            return float(np.percentile(v, 95)) if v.size else 0.0

        def radius(m) -> float:
            pts = cv2.findNonZero(m.astype(np.uint8))
            return float(cv2.minEnclosingCircle(pts)[1]) + 0.5 if pts is not None else 0.0

        changed = True
        while changed and len(masks) > 1:
            changed = False
            tops = [top(m) for m in masks]
            boxes = [cv2.boundingRect(m.astype(np.uint8)) for m in masks]
            for i in range(len(masks)):
                for j in range(i + 1, len(masks)):
                    ta, tb = tops[i], tops[j]
                    if abs(ta - tb) > max(self.rim_tolerance, 0.15 * max(ta, tb)):
                        continue
                    # the arcs of one rim may lie a rim's width apart (the unknown inside)
                    pad = int(min(max(boxes[i][2:]), max(boxes[j][2:])))
                    if not _boxes_touch(boxes[i], boxes[j], pad=pad):
                        continue
                    win = _window(masks[i] | masks[j], 2)
                    a, b = masks[i][win], masks[j][win]
                    r = radius(a | b)
                    if min(radius(a), radius(b)) < self.round_span * r:
                        continue
                    if _hull_mask(a | b).sum() < self.round_fill * np.pi * r * r:
                        continue
                    others = np.zeros(a.shape, bool)
                    for q, o in enumerate(masks):
                        if q not in (i, j):
                            others |= o[win]
                    merged = np.zeros_like(masks[i])
                    merged[win] = (_hull_mask(a | b) & ~others) | a | b
                    masks[i] = merged
                    del masks[j]
                    changed = True
                    break
                if changed:
                    break
        return masks

    def _split_colors(self, masks: list[np.ndarray], color: np.ndarray, pixel_size: float,
                      height: np.ndarray) -> list[np.ndarray]:
        """Step 6 of the module docstring: parts of uniform hue with flat tops (within
        ``flat_tolerance``)."""
        if self.color_edge is None:
            return masks
        lab = cv2.cvtColor(cv2.GaussianBlur(color, (3, 3), 0).astype(np.float32) / 255.0,
                           cv2.COLOR_RGB2Lab)
        k3 = np.ones((3, 3), np.uint8)
        # chroma only (a*, b*): shading changes lightness within one object
        grad = np.max(np.stack([cv2.morphologyEx(lab[..., c], cv2.MORPH_GRADIENT, k3)
                                for c in (1, 2)]), axis=0)
        edges = grad > self.color_edge
        high = np.nan_to_num(height, nan=0.0) > self.regions.min_height
        out = []
        min_px = self.min_part_area / (pixel_size * pixel_size)
        for m in masks:
            # parts are the object's own surfaces: what lies at table height inside a
            # footprint (the floor of a bowl, a filled hole) is no part
            core = (m & ~edges & high).astype(np.uint8)
            n, parts, stats, _ = cv2.connectedComponentsWithStats(core, connectivity=4)
            big = [p for p in range(1, n) if stats[p, cv2.CC_STAT_AREA]
                   >= max(min_px, self.min_part_fraction * m.sum())]
            uniform = all(float(np.max(lab[parts == p][:, 1:].std(axis=0))) <= self.uniform_color
                          and _spread(height[parts == p]) <= self.flat_tolerance for p in big)
            if len(big) < 2 or not uniform:
                out.append(m)
                continue
            seeds = np.zeros(m.shape, np.int32)
            for q, p in enumerate(big, 1):
                seeds[parts == p] = q
            grown = grow_labels(seeds, m, max_iter=200)
            out += [grown == q for q in range(1, len(big) + 1)]
        return out


def _image_owner(view, masks: list[np.ndarray]) -> np.ndarray:
    """``(H, W)`` int32 image labels: ``k`` where the camera pixel's point falls in a cell
    of ``masks[k - 1]`` (heightmap grid of ``view``) and stands above the table's
    ``min``-height noise (4 mm); 0 elsewhere (table, background, no depth)."""
    rows, cols = view.grid.shape
    cell = np.zeros((rows, cols), np.int32)
    for k, m in enumerate(masks, start=1):
        cell[m & (cell == 0)] = k
    out = np.zeros(view.valid.shape, np.int32)
    cand = view.valid & (np.nan_to_num(view.height, nan=-1.0) >= 0.004)
    vs, us = np.nonzero(cand)
    rc = np.rint(view.grid.world_to_pixel(view.points[vs, us, :2])).astype(int)
    ok = (rc[:, 0] >= 0) & (rc[:, 0] < rows) & (rc[:, 1] >= 0) & (rc[:, 1] < cols)
    out[vs[ok], us[ok]] = cell[rc[ok, 0], rc[ok, 1]]
    return out


def _chroma_image(color: np.ndarray) -> np.ndarray:
    """``(rows, cols, 2)`` CIE a*, b* of an RGB ``uint8`` image (lightness left out)."""
    lab = cv2.cvtColor(color.astype(np.float32) / 255.0, cv2.COLOR_RGB2Lab)
    return lab[..., 1:]


def _spread(heights: np.ndarray) -> float:
    """90th minus 10th percentile (m) of the finite ``heights``; inf for none."""
    v = heights[np.isfinite(heights)]
    return float(np.percentile(v, 90) - np.percentile(v, 10)) if v.size else np.inf


def _closed_fill(mask: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """``mask`` dilated by ``kernel``, holes filled, eroded back (and ``mask`` itself): one
    footprint from pieces that almost close a ring."""
    d = fill_holes(cv2.dilate(mask.astype(np.uint8), kernel).astype(bool))
    return cv2.erode(d.astype(np.uint8), kernel).astype(bool) | mask


def _fill_sealed_holes(mask: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """``mask`` with its holes filled, counting as holes also the regions that a gap
    narrower than ``kernel`` lets out (a thin rim broken by a pixel): the holes of the
    mask grown by ``kernel``, grown back by it. Unlike a closing, it adds nothing to the
    outline's outside (no fillets in concave corners)."""
    k = kernel.astype(np.uint8)
    core = _enclosed(cv2.dilate(mask.astype(np.uint8), k).astype(bool))
    return fill_holes(mask) | cv2.dilate(core.astype(np.uint8), k).astype(bool)


def _enclosed(mask: np.ndarray) -> np.ndarray:
    """The holes of ``mask`` (bool): what :func:`fill_holes` adds."""
    return fill_holes(mask) & ~mask


def _encloses(a: np.ndarray, b: np.ndarray, kernel: np.ndarray) -> int:
    """Pixels that ``a`` and ``b``, each dilated by ``kernel``, enclose together beyond what
    each encloses alone (a ring that the two close between them)."""
    da = cv2.dilate(a.astype(np.uint8), kernel).astype(bool)
    db = cv2.dilate(b.astype(np.uint8), kernel).astype(bool)
    return int(_enclosed(da | db).sum() - _enclosed(da).sum() - _enclosed(db).sum())


def _boxes_touch(a, b, pad: int = 2) -> bool:
    """Whether two ``cv2.boundingRect`` boxes ``(x, y, w, h)`` overlap or lie within ``pad``."""
    ax, ay, aw, ah = a
    bx, by, bw, bh = b
    return not (ax > bx + bw + pad or bx > ax + aw + pad or ay > by + bh + pad
                or by > ay + ah + pad)
