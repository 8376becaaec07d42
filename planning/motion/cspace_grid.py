"""Configuration-space grid of one moved object among fixed obstacles (SE(2), FFT).

The C-space of object ``obj`` (polygon in its object frame) with the other objects
fixed is sampled on a regular grid of reference poses: ``nx * ny`` cells of
``resolution`` metres covering the workspace, times ``yaw_bins`` yaw slices.

Cell ``(k, iy, ix)`` (array order: yaw, row, column) is the pose
``(x_min + (ix + 0.5) * res, y_min + (iy + 0.5) * res, wrap(k * 2 pi / yaw_bins))``.

Construction (Kavraki 1995 style, ``reference/planning-anchors.md`` section 3b):

1. Rasterise the obstacle map on cell centres of a padded grid: the other objects'
   true footprints grown by ``margin`` (round buffer: "within ``margin`` of an
   obstacle") and everything outside the workspace rectangle (not grown: the
   workspace test uses the true footprint).
2. Rasterise the moved footprint at every yaw slice into kernels (cell centres
   inside the rotated polygon, origin at the reference point); their FFTs depend
   only on the object and the grid shape and are computed once (:class:`FootprintKernels`).
3. One batched real FFT correlation for all yaws; a cell is a C-obstacle where the
   overlap count exceeds 0.5.
4. Free cells are labelled with ``scipy.ndimage.label`` (6-connectivity in
   (yaw, y, x)) and labels touching across the yaw wrap-around (slice
   ``yaw_bins - 1`` next to slice 0) are merged with a union-find pass.

Composition from layers. The overlap count is a sum over obstacles, so the C-obstacles
are the union of one layer per obstacle (:func:`obstacle_layer`: a local FFT over the
obstacle's bounding box) and the border's (:func:`border_occupancy`);
:func:`compose_cspace` ORs cached layers and labels the result, the same grid as
:func:`build_cspace` bit for bit, in about 3 ms instead of 10-20 ms.

Caveat: centre sampling is *not* conservative (a footprint may overlap an obstacle
by up to about half a cell between samples, and a rotation between two 10-degree
slices sweeps ``radius * 10 deg`` at the corners). Answers are therefore
optimistic at the scale of a cell; every path built from the grid is validated in
exact geometry by the caller (:mod:`planning.motion.push_planner`).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import shapely
from scipy import fft as sfft
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from planning.geometry import wrap_angle

#: 6-connectivity in (yaw, y, x).
_STRUCTURE_6 = ndimage.generate_binary_structure(3, 1)

#: Correlation value above which a cell is a C-obstacle (counts are integers; FFT
#: round-off in float32 is far below 0.5).
OCCUPIED_THRESHOLD = 0.5

#: Local FFT lengths of :func:`obstacle_layer` are rounded up to a multiple of this (cells).
LOCAL_FFT_STEP = 16

#: Kernel transforms kept per object and padded shape (about 1-2 MB each).
FLIPPED_FFT_CACHE_SIZE = 24

#: Quadrant segments of the round buffer that grows obstacles by the margin.
BUFFER_QUAD_SEGS = 4


@dataclass(frozen=True)
class GridSpec:
    """Geometry of the grid (metres, radians).

    Attributes:
        bounds: workspace ``(x_min, x_max, y_min, y_max)``.
        resolution: cell size (m), same in x and y.
        yaw_bins: number of yaw slices over ``[0, 2 pi)``.
        nx, ny: cells per row / per column covering the workspace.
        pad: cells of padding (occupied, off the workspace) on each side of the
            obstacle map; at least the largest kernel half-width.
    """

    bounds: tuple[float, float, float, float]
    resolution: float
    yaw_bins: int
    nx: int
    ny: int
    pad: int

    @classmethod
    def for_workspace(cls, bounds: Sequence[float], resolution: float, yaw_bins: int,
                      max_radius: float) -> "GridSpec":
        """A grid covering ``bounds`` for objects of up to ``max_radius`` metres."""
        x0, x1, y0, y1 = (float(b) for b in bounds)
        nx = int(math.ceil((x1 - x0) / resolution - 1e-9))
        ny = int(math.ceil((y1 - y0) / resolution - 1e-9))
        pad = int(math.ceil(max_radius / resolution)) + 1
        return cls((x0, x1, y0, y1), float(resolution), int(yaw_bins), nx, ny, pad)

    @property
    def dyaw(self) -> float:
        """Yaw step (rad) between slices."""
        return 2.0 * math.pi / self.yaw_bins

    @property
    def map_shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the padded obstacle map: at least ``pad`` cells on each
        side of the workspace cells, rounded up to fast FFT lengths."""
        return (sfft.next_fast_len(self.ny + 2 * self.pad, real=True),
                sfft.next_fast_len(self.nx + 2 * self.pad, real=True))

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(yaw_bins, ny, nx)`` of the C-space arrays."""
        return (self.yaw_bins, self.ny, self.nx)

    def cell_poses(self, cells: np.ndarray) -> np.ndarray:
        """Poses ``(k, 3)`` of cells ``(k, 3)`` given as ``(yaw, iy, ix)`` indices."""
        cells = np.asarray(cells).reshape(-1, 3)
        out = np.empty((len(cells), 3))
        out[:, 0] = self.bounds[0] + (cells[:, 2] + 0.5) * self.resolution
        out[:, 1] = self.bounds[2] + (cells[:, 1] + 0.5) * self.resolution
        out[:, 2] = wrap_angle(cells[:, 0] * self.dyaw)
        return out

    def pose_cells(self, poses: np.ndarray) -> np.ndarray:
        """Nearest cells ``(k, 3)`` ``(yaw, iy, ix)`` of poses ``(k, 3)``, clipped into the grid."""
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        ix = np.floor((poses[:, 0] - self.bounds[0]) / self.resolution).astype(int)
        iy = np.floor((poses[:, 1] - self.bounds[2]) / self.resolution).astype(int)
        k = np.mod(np.rint(poses[:, 2] / self.dyaw).astype(int), self.yaw_bins)
        return np.stack([k, np.clip(iy, 0, self.ny - 1), np.clip(ix, 0, self.nx - 1)], axis=1)

    def map_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Cell-centre coordinates ``(xs, ys)`` (m) of the padded map's columns and rows."""
        res = self.resolution
        xs = self.bounds[0] + (np.arange(self.map_shape[1]) - self.pad + 0.5) * res
        ys = self.bounds[2] + (np.arange(self.map_shape[0]) - self.pad + 0.5) * res
        return xs, ys


class FootprintKernels:
    """FFTs of one object's footprint rasterised at every yaw slice (static per object).

    Kernel cell ``(dy, dx)`` (cell offsets from the reference point, ``|d| <= pad``)
    is set when the offset's centre ``(dx * res, dy * res)`` lies in the polygon
    rotated by the slice yaw; with ``yaw_sweep`` in the union of the polygon rotated
    over the whole slice (slice yaw +- half a step, sampled at quarter steps), which
    makes the kernel (nearly) conservative for rotations between neighbouring slices. The kernel is stored flipped and wrapped so that a
    circular convolution with the padded obstacle map gives, at every map cell, the
    number of footprint cells that fall on obstacle cells.
    """

    def __init__(self, polygon: np.ndarray, spec: GridSpec, yaw_sweep: bool = False):
        self.spec = spec
        self.yaw_sweep = bool(yaw_sweep)
        res, pad = spec.resolution, spec.pad
        offs = np.arange(-pad, pad + 1)
        dx, dy = np.meshgrid(offs * res, offs * res)
        rows, cols = spec.map_shape
        kernels = np.zeros((spec.yaw_bins, rows, cols), dtype=np.float32)
        poly = np.asarray(polygon, dtype=float)
        # Index (-d) mod N holds K(d): convolution then equals correlation.
        ri = np.mod(-offs, rows)
        ci = np.mod(-offs, cols)
        subs = (-0.5, -0.25, 0.0, 0.25, 0.5) if self.yaw_sweep else (0.0,)
        #: ``(yaw_bins, 2 pad + 1, 2 pad + 1)`` bool, unflipped: ``inside[k, pad + dy,
        #: pad + dx]`` when offset ``(dx, dy)`` cells lies in the footprint at slice ``k``
        self.inside = np.zeros((spec.yaw_bins, 2 * pad + 1, 2 * pad + 1), dtype=bool)
        for k in range(spec.yaw_bins):
            shapes = []
            for f in subs:
                yaw = (k + f) * spec.dyaw
                c, s = math.cos(yaw), math.sin(yaw)
                shapes.append(shapely.Polygon(poly @ np.array([[c, -s], [s, c]]).T))
            shape = shapes[0] if len(shapes) == 1 else shapely.union_all(shapes)
            inside = shapely.contains_xy(shape, dx, dy)
            kernels[k][np.ix_(ri, ci)] = inside.astype(np.float32)
            self.inside[k] = inside
        self.cells = kernels.reshape(spec.yaw_bins, -1).sum(axis=1)
        self.fft = sfft.rfft2(kernels, axes=(1, 2))
        self._flipped_ffts: dict[tuple[int, int], np.ndarray] = {}

    def flipped_fft(self, shape: tuple[int, int]) -> np.ndarray:
        """``rfft2`` of the kernels flipped in (y, x) (so that a linear convolution is the
        correlation), zero-padded to ``shape``; cached per shape (see :func:`obstacle_layer`)."""
        hit = self._flipped_ffts.get(shape)
        if hit is None:
            if len(self._flipped_ffts) >= FLIPPED_FFT_CACHE_SIZE:
                self._flipped_ffts.clear()
            flipped = self.inside[:, ::-1, ::-1].astype(np.float32)
            hit = self._flipped_ffts[shape] = sfft.rfft2(flipped, s=shape, axes=(1, 2))
        return hit


@dataclass(frozen=True, eq=False)
class CSpaceGrid:
    """The labelled C-space of one moved object among fixed obstacles.

    Attributes:
        spec: grid geometry.
        labels: ``(yaw_bins, ny, nx)`` component id per cell, 0 = C-obstacle; ids are
            merged across the yaw wrap-around.
        n_components: number of free components (ids ``1..n_components``).
        timings: seconds spent per build step (``raster``, ``fft``, ``label``).
    """

    spec: GridSpec
    labels: np.ndarray
    n_components: int
    timings: dict

    @property
    def free(self) -> np.ndarray:
        """``(yaw_bins, ny, nx)`` bool, True where the cell centre pose is free."""
        return self.labels > 0

    def component_of(self, poses: np.ndarray) -> np.ndarray:
        """Component id ``(k,)`` of the nearest cell of each pose ``(k, 3)`` (0: occupied)."""
        c = self.spec.pose_cells(poses)
        return self.labels[c[:, 0], c[:, 1], c[:, 2]].astype(np.int64)


def _raster_patch(spec: GridSpec, polygon, xs: np.ndarray,
                  ys: np.ndarray) -> tuple[int, int, np.ndarray] | None:
    """Cells of the padded map whose centres lie in ``polygon``: ``(r0, c0, patch)``, the
    patch ``(h, w)`` bool covering the polygon's bounding box from map cell ``(r0, c0)``;
    ``None`` when the box misses the map."""
    rows, cols = spec.map_shape
    res = spec.resolution
    bx0, by0, bx1, by1 = polygon.bounds
    c0 = max(int(math.floor((bx0 - xs[0]) / res)), 0)
    c1 = min(int(math.ceil((bx1 - xs[0]) / res)) + 1, cols)
    r0 = max(int(math.floor((by0 - ys[0]) / res)), 0)
    r1 = min(int(math.ceil((by1 - ys[0]) / res)) + 1, rows)
    if c0 >= c1 or r0 >= r1:
        return None
    gx, gy = np.meshgrid(xs[c0:c1], ys[r0:r1])
    return r0, c0, shapely.contains_xy(polygon, gx, gy)


def _grown(obstacles: Sequence, margin: float) -> np.ndarray:
    arr = np.asarray(obstacles, dtype=object)
    return shapely.buffer(arr, margin, quad_segs=BUFFER_QUAD_SEGS) if margin > 0 else arr


def rasterise_obstacles(spec: GridSpec, obstacles: Sequence, margin: float,
                        wall_inset: float = 0.0) -> np.ndarray:
    """The padded obstacle map ``spec.map_shape`` as float32 (1 = occupied).

    Args:
        spec: grid geometry.
        obstacles: true footprints (shapely polygons, case frame) of the fixed objects.
        margin: growth (m) of every obstacle (the planner's safety margin).
        wall_inset: cells whose centres lie within this distance (m) inside the
            workspace edge are occupied too (a conservative grid's wall).
    """
    rows, cols = spec.map_shape
    occ = np.zeros((rows, cols), dtype=bool)
    xs, ys = spec.map_centres()
    # Cells whose centres lie off the workspace (the padding, and the last partial
    # row/column when the workspace is not a whole number of cells).
    x0, x1, y0, y1 = spec.bounds
    w = float(wall_inset)
    occ[:, (xs < x0 + w) | (xs > x1 - w)] = True
    occ[(ys < y0 + w) | (ys > y1 - w), :] = True
    if len(obstacles):
        for g in _grown(obstacles, margin):
            patch = _raster_patch(spec, g, xs, ys)
            if patch is not None:
                r0, c0, inside = patch
                occ[r0:r0 + inside.shape[0], c0:c0 + inside.shape[1]] |= inside
    return occ.astype(np.float32)


def _correlate_map(kernels: FootprintKernels, occ_map: np.ndarray) -> np.ndarray:
    """``(yaw_bins, ny, nx)`` bool C-obstacle of the moved object over a padded map."""
    spec = kernels.spec
    map_fft = sfft.rfft2(occ_map)
    prod = kernels.fft * map_fft[None]
    corr = sfft.irfft2(prod, s=spec.map_shape, axes=(1, 2), overwrite_x=True)
    p = spec.pad
    return corr[:, p:p + spec.ny, p:p + spec.nx] > OCCUPIED_THRESHOLD


def build_cspace(kernels: FootprintKernels, obstacles: Sequence, margin: float,
                 wall_inset: float = 0.0) -> CSpaceGrid:
    """Build and label the C-space of the object of ``kernels`` among ``obstacles``.

    Args:
        kernels: the moved object's kernel FFTs (their ``spec`` defines the grid).
        obstacles: true footprints of the fixed objects (shapely polygons, case frame).
        margin: obstacle growth (m).
        wall_inset: see :func:`rasterise_obstacles`.

    Returns:
        A :class:`CSpaceGrid`; about 10-20 ms for the paper's workspace at 5 mm, 36 yaws.
        :func:`compose_cspace` builds the same grid from cached per-obstacle layers.
    """

    t0 = time.perf_counter()
    occ_map = rasterise_obstacles(kernels.spec, obstacles, margin, wall_inset)
    t1 = time.perf_counter()
    occupied = _correlate_map(kernels, occ_map)
    t2 = time.perf_counter()
    grid = label_free(kernels.spec, ~occupied)
    grid.timings.update({"raster": t1 - t0, "fft": t2 - t1,
                         "total": time.perf_counter() - t0})
    return grid


@dataclass(frozen=True, eq=False)
class ObstacleLayer:
    """The C-obstacle that one fixed obstacle makes for one moved object.

    Attributes:
        iy0, ix0: C-space cell (row, column) of the mask's first cell (the mask lies
            inside the grid).
        mask: ``(yaw_bins, h, w)`` bool, True where the moved footprint (reference pose at
            the cell centre, slice yaw) covers a cell centre of the grown obstacle.
    """

    iy0: int
    ix0: int
    mask: np.ndarray

    @property
    def nbytes(self) -> int:
        return int(self.mask.nbytes)


def obstacle_layer(kernels: FootprintKernels, obstacle, margin: float) -> ObstacleLayer | None:
    """The :class:`ObstacleLayer` of ``obstacle`` (true footprint, case frame) grown by
    ``margin`` (m) for the object of ``kernels``: a local FFT correlation over the
    obstacle's bounding box (``None`` when it misses the map). OR-ing the layers of all
    obstacles with :func:`border_occupancy` gives exactly the C-obstacles of
    :func:`build_cspace` (overlap counts are non-negative, so "any count > 0.5" is "some
    obstacle's count > 0.5")."""
    spec = kernels.spec
    xs, ys = spec.map_centres()
    patch = _raster_patch(spec, _grown([obstacle], margin)[0], xs, ys)
    if patch is None:
        return None
    r0, c0, inside = patch
    pad = spec.pad
    size = kernels.inside.shape[1]
    full = (inside.shape[0] + size - 1, inside.shape[1] + size - 1)
    # FFT lengths rounded up to a multiple of LOCAL_FFT_STEP, so that few kernel
    # transforms serve every patch (the "full" linear convolution fits without wrap).
    fshape = tuple(sfft.next_fast_len(-(-f // LOCAL_FFT_STEP) * LOCAL_FFT_STEP, real=True)
                   for f in full)
    patch_fft = sfft.rfft2(inside.astype(np.float32), s=fshape)
    corr = sfft.irfft2(kernels.flipped_fft(fshape) * patch_fft[None], s=fshape,
                       axes=(1, 2))[:, :full[0], :full[1]]
    # Output row u is map row r0 - pad + u, i.e. C-space row r0 - 2 pad + u; keep the
    # part inside the grid.
    iy0, ix0 = r0 - 2 * pad, c0 - 2 * pad
    y0, x0 = max(-iy0, 0), max(-ix0, 0)
    y1 = min(corr.shape[1], spec.ny - iy0)
    x1 = min(corr.shape[2], spec.nx - ix0)
    if y0 >= y1 or x0 >= x1:
        return None
    return ObstacleLayer(iy0 + y0, ix0 + x0, corr[:, y0:y1, x0:x1] > OCCUPIED_THRESHOLD)


def border_occupancy(kernels: FootprintKernels, wall_inset: float = 0.0) -> np.ndarray:
    """``(yaw_bins, ny, nx)`` bool: cells where the moved footprint leaves the workspace
    (shrunk by ``wall_inset`` m), the C-obstacle of an empty table."""
    return _correlate_map(kernels, rasterise_obstacles(kernels.spec, [], 0.0, wall_inset))


def compose_cspace(spec: GridSpec, border: np.ndarray,
                   layers: Sequence[ObstacleLayer | None]) -> CSpaceGrid:
    """Label the C-space whose C-obstacles are ``border`` (:func:`border_occupancy`) and
    the union of ``layers`` (:func:`obstacle_layer`, one per fixed obstacle)."""

    t0 = time.perf_counter()
    occupied = border.copy()
    for layer in layers:
        if layer is None:
            continue
        h, w = layer.mask.shape[1:]
        occupied[:, layer.iy0:layer.iy0 + h, layer.ix0:layer.ix0 + w] |= layer.mask
    t1 = time.perf_counter()
    grid = label_free(spec, ~occupied)
    grid.timings.update({"compose": t1 - t0, "total": time.perf_counter() - t0})
    return grid


def label_free(spec: GridSpec, free: np.ndarray) -> CSpaceGrid:
    """Label the free cells ``(yaw_bins, ny, nx)`` bool: 6-connected components in
    (yaw, y, x), merged across the yaw wrap-around."""

    t0 = time.perf_counter()
    labels, n = ndimage.label(free, structure=_STRUCTURE_6)
    if n > 0:
        labels, n = _merge_yaw_wrap(labels, n)
    dtype = np.uint16 if n < np.iinfo(np.uint16).max else np.int32
    labels = labels.astype(dtype, copy=False)
    return CSpaceGrid(spec, labels, int(n), {"label": time.perf_counter() - t0})


def _merge_yaw_wrap(labels: np.ndarray, n: int) -> tuple[np.ndarray, int]:
    """Merge labels of free cells adjacent across the yaw wrap (last slice next to first)."""
    a, b = labels[0], labels[-1]
    both = (a > 0) & (b > 0)
    if not both.any():
        return labels, n
    codes = np.unique(a[both].astype(np.int64) * (n + 1) + b[both])
    pa, pb = codes // (n + 1), codes % (n + 1)
    if np.all(pa == pb):
        return labels, n
    graph = coo_matrix((np.ones(len(codes), dtype=np.int8), (pa, pb)), shape=(n + 1, n + 1))
    n_cc, cc = connected_components(graph, directed=False)
    # Node 0 (the obstacle label) has no edges and is visited first, so it keeps
    # component 0 and the free components are 1..n_cc-1.
    lut = cc.astype(np.int64)
    if lut[0] != 0:
        lut = np.where(lut == lut[0], 0, np.where(lut < lut[0], lut + 1, lut))
    lut = lut.astype(np.uint16 if n_cc < np.iinfo(np.uint16).max else np.int32)
    return lut[labels], int(n_cc - 1)


def bfs_cells(mask: np.ndarray, src: Sequence[int] | np.ndarray,
              goal: Sequence[int] | np.ndarray) -> np.ndarray | None:
    """Shortest 6-connected cell path in ``mask`` from ``src`` to ``goal`` (yaw wraps).

    Args:
        mask: ``(yaw_bins, ny, nx)`` bool, the cells that may be used.
        src: one cell ``(yaw, iy, ix)``; must be in ``mask``.
        goal: one cell ``(yaw, iy, ix)``, or a bool array shaped like ``mask``
            (any of its cells in ``mask`` ends the search: the nearest one is used).

    Returns:
        ``(k, 3)`` int cells from ``src`` to the goal cell (each step changes one index
        by one, yaw modulo ``yaw_bins``), or ``None`` if no goal cell is reachable. A
        wavefront from ``src`` over flat indices, stopped at the first level that reaches
        the goal; ties in the backtrack keep the previous step's direction (fewer turns).
    """
    K, H, W = mask.shape
    flat = mask.ravel()
    s = int(np.ravel_multi_index(tuple(src), mask.shape))
    if isinstance(goal, np.ndarray) and goal.shape == mask.shape:
        goal_flat = (goal & mask).ravel()
    else:
        goal_flat = np.zeros(flat.size, dtype=bool)
        d = int(np.ravel_multi_index(tuple(goal), mask.shape))
        goal_flat[d] = flat[d]
    if not flat[s] or not goal_flat.any():
        return None
    dist = np.full(flat.size, -1, dtype=np.int32)
    owner = np.empty(flat.size, dtype=np.int64)
    dist[s] = 0
    frontier = np.array([s], dtype=np.int64)
    level = 0
    hw = H * W
    hit = s if goal_flat[s] else -1
    while frontier.size and hit < 0:
        level += 1
        nb = _neighbours(frontier, K, H, W, hw)
        nb = nb[flat[nb]]
        nb = nb[dist[nb] < 0]
        # Deduplicate without sorting: the last write of each index wins.
        pos = np.arange(nb.size, dtype=np.int64)
        owner[nb] = pos
        nb = nb[owner[nb] == pos]
        dist[nb] = level
        frontier = nb
        reached = nb[goal_flat[nb]]
        if reached.size:
            hit = int(reached[0])
    if hit < 0:
        return None
    cells = [hit]
    cur, last = hit, -1
    while dist[cur] > 0:
        nbs = _neighbours(np.array([cur]), K, H, W, hw)
        ok = nbs[dist[nbs] == dist[cur] - 1]
        nxt = int(ok[0])
        if last >= 0:
            for cand in ok:
                if _step_kind(cur, int(cand), hw, W) == last:
                    nxt = int(cand)
                    break
        last = _step_kind(cur, nxt, hw, W)
        cells.append(nxt)
        cur = nxt
    cells.reverse()
    return np.stack(np.unravel_index(np.array(cells), mask.shape), axis=1)


def erode_wrapped(mask: np.ndarray, cells: int = 1) -> np.ndarray:
    """Erode a ``(yaw_bins, ny, nx)`` bool mask by ``cells`` in every axis (cube
    structuring element), the yaw axis wrapping around; cells beyond the x/y edges
    count as free (the workspace walls are already C-obstacle cells inside the grid)."""
    if cells <= 0:
        return mask.copy()
    padded = np.concatenate([mask[-cells:], mask, mask[:cells]], axis=0)
    out = ndimage.binary_erosion(padded, structure=np.ones((3, 3, 3), dtype=bool),
                                 iterations=cells, border_value=1)
    return out[cells:-cells]


def _neighbours(idx: np.ndarray, K: int, H: int, W: int, hw: int) -> np.ndarray:
    """Flat indices of the 6-neighbours (yaw wrapping, x/y clipped) of flat indices ``idx``."""
    k = idx // hw
    rem = idx - k * hw
    iy = rem // W
    ix = rem - iy * W
    out = [((k + 1) % K) * hw + rem, ((k - 1) % K) * hw + rem]
    out.append((idx + W)[iy < H - 1])
    out.append((idx - W)[iy > 0])
    out.append((idx + 1)[ix < W - 1])
    out.append((idx - 1)[ix > 0])
    return np.concatenate(out)


def _step_kind(a: int, b: int, hw: int, W: int) -> int:
    """0 for a yaw step, 1 for a y step, 2 for an x step between neighbouring flat indices."""
    if a // hw != b // hw:
        return 0
    return 1 if abs(a - b) == W else 2


def segment_in_mask(spec: GridSpec, mask: np.ndarray, a: Sequence[float],
                    b: Sequence[float]) -> bool:
    """Whether every sample of the straight SE(2) segment ``a -> b`` falls on a ``mask`` cell.

    Samples are at most half a cell of translation and half a yaw slice apart (yaw
    along the shorter arc). Grid-level only: callers validate in exact geometry.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    dyaw = float(wrap_angle(b[2] - a[2]))
    n = int(max(math.hypot(b[0] - a[0], b[1] - a[1]) / (0.5 * spec.resolution),
                abs(dyaw) / (0.5 * spec.dyaw))) + 2
    t = np.linspace(0.0, 1.0, n)[:, None]
    poses = np.empty((n, 3))
    poses[:, :2] = a[:2] + t * (b[:2] - a[:2])
    poses[:, 2] = a[2] + t[:, 0] * dyaw
    c = spec.pose_cells(poses)
    return bool(mask[c[:, 0], c[:, 1], c[:, 2]].all())
