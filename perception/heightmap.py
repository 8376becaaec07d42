"""Orthographic colour and height render of the workspace ("heightmap").

Pixel/world convention (the one place it is defined; tested in
``tests/perception/test_heightmap.py``): a :class:`Grid` over the base-frame rectangle
``x_min..x_max`` x ``y_min..y_max`` with square pixels of ``pixel_size`` metres;
**row <-> y, col <-> x**, row 0 at ``y_min``, col 0 at ``x_min``, and the *centre* of pixel
``(row, col)`` is at ``x = x_min + (col + 0.5) * pixel_size``,
``y = y_min + (row + 0.5) * pixel_size``. (Shown as an image with row 0 on top, +y points
down the picture.) OpenCV point coordinates on a grid image are ``(col, row)``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.table_plane import TablePlane

#: Default render resolution (m per pixel).
PIXEL_SIZE = 0.002


@dataclass(frozen=True)
class Grid:
    """The pixel grid of a heightmap; see the module docstring for the convention.

    Attributes:
        x_min, y_min: the outer corner of pixel (0, 0), base frame, metres.
        pixel_size: metres per pixel (square pixels).
        rows, cols: image size (``rows`` along y, ``cols`` along x).
    """

    x_min: float
    y_min: float
    pixel_size: float
    rows: int
    cols: int

    @classmethod
    def over(cls, bounds: tuple[float, float, float, float], pixel_size: float = PIXEL_SIZE
             ) -> "Grid":
        """The grid covering ``bounds`` ``(x_min, x_max, y_min, y_max)`` (m), rounded to whole pixels."""
        x0, x1, y0, y1 = (float(b) for b in bounds)
        return cls(x_min=x0, y_min=y0, pixel_size=float(pixel_size),
                   rows=max(1, int(round((y1 - y0) / pixel_size))),
                   cols=max(1, int(round((x1 - x0) / pixel_size))))

    @property
    def shape(self) -> tuple[int, int]:
        return (self.rows, self.cols)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` of the pixel area (m)."""
        ps = self.pixel_size
        return (self.x_min, self.x_min + self.cols * ps, self.y_min, self.y_min + self.rows * ps)

    def world_to_pixel(self, xy: np.ndarray) -> np.ndarray:
        """``(..., 2)`` base-frame ``[x, y]`` (m) -> ``(..., 2)`` float ``[row, col]``
        (integer values at pixel centres)."""
        xy = np.asarray(xy, dtype=float)
        col = (xy[..., 0] - self.x_min) / self.pixel_size - 0.5
        row = (xy[..., 1] - self.y_min) / self.pixel_size - 0.5
        return np.stack([row, col], axis=-1)

    def pixel_to_world(self, rc: np.ndarray) -> np.ndarray:
        """``(..., 2)`` ``[row, col]`` (float or int) -> ``(..., 2)`` base-frame ``[x, y]`` (m)."""
        rc = np.asarray(rc, dtype=float)
        x = self.x_min + (rc[..., 1] + 0.5) * self.pixel_size
        y = self.y_min + (rc[..., 0] + 0.5) * self.pixel_size
        return np.stack([x, y], axis=-1)


@dataclass(frozen=True, eq=False)
class Heightmap:
    """An orthographic render on a :class:`Grid`.

    Attributes:
        grid: the pixel grid.
        height: ``(rows, cols)`` float32 height above the table plane (m); NaN where no
            point fell (occluded or out of view).
        color: ``(rows, cols, 3)`` uint8 RGB of the highest point; 0 where no point fell.
        source: ``(rows, cols)`` int64 index (into the rendered points) of the point each
            pixel shows, -1 where none; ``None`` when not asked for.
    """

    grid: Grid
    height: np.ndarray
    color: np.ndarray
    source: np.ndarray | None = None

    @property
    def valid(self) -> np.ndarray:
        """``(rows, cols)`` bool: pixels that received a point."""
        return np.isfinite(self.height)


def render_heightmap(points: np.ndarray, colors: np.ndarray, plane: TablePlane, grid: Grid,
                     max_height: float = 0.30, min_height: float = -0.02,
                     fill_holes: bool = True, with_source: bool = False) -> Heightmap:
    """Render base-frame points into ``grid``: per pixel, the highest point wins.

    Args:
        points: ``(N, 3)`` base-frame points (m).
        colors: ``(N, 3)`` uint8 RGB.
        plane: heights are measured above this plane.
        grid: the output grid; points outside it are dropped.
        max_height, min_height: points outside this height band (m) are dropped
            (the robot's arm above, the floor below).
        fill_holes: fill empty pixels that have at least 5 of 8 filled neighbours with
            the highest neighbour (sparse sampling far from the camera); occlusion
            shadows, which are wider, stay empty.
        with_source: also return, per pixel, the index of the point it shows
            (``Heightmap.source``).
    """
    pts = np.asarray(points, dtype=np.float32)
    h = plane.height_above(pts)
    col = np.floor((pts[:, 0] - grid.x_min) / grid.pixel_size).astype(np.int64)
    row = np.floor((pts[:, 1] - grid.y_min) / grid.pixel_size).astype(np.int64)
    keep = ((col >= 0) & (col < grid.cols) & (row >= 0) & (row < grid.rows)
            & (h >= min_height) & (h <= max_height))
    kept = np.flatnonzero(keep)
    lin = row[keep] * grid.cols + col[keep]
    h = h[keep]
    cols_ = np.asarray(colors)[keep]
    # Sort by pixel, then by height (0.1 mm steps, for ordering only; values stay exact).
    hq = np.clip(np.round((h - min_height) * 1e4), 0, (1 << 20) - 1).astype(np.int64)
    order = np.argsort((lin << 20) | hq)
    lin_s = lin[order]
    last = np.ones(lin_s.size, dtype=bool)   # the highest point of each pixel
    last[:-1] = lin_s[1:] != lin_s[:-1]
    sel = order[last]
    height = np.full(grid.rows * grid.cols, np.nan, dtype=np.float32)
    color = np.zeros((grid.rows * grid.cols, 3), dtype=np.uint8)
    height[lin[sel]] = h[sel]
    color[lin[sel]] = cols_[sel]
    height = height.reshape(grid.shape)
    color = color.reshape(grid.rows, grid.cols, 3)
    source = None
    if with_source:
        source = np.full(grid.rows * grid.cols, -1, dtype=np.int64)
        source[lin[sel]] = kept[sel]
        source = source.reshape(grid.shape)
    if fill_holes:
        height, color, source = _fill_sparse_holes(height, color, source)
    return Heightmap(grid=grid, height=height, color=color, source=source)


def _fill_sparse_holes(height: np.ndarray, color: np.ndarray, source: np.ndarray | None
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """One pass: an empty pixel with >= 5 filled 8-neighbours takes the highest one."""
    empty = ~np.isfinite(height)
    if not empty.any():
        return height, color, source
    hp = np.pad(np.where(empty, -np.inf, height), 1, constant_values=-np.inf)
    cp = np.pad(color, ((1, 1), (1, 1), (0, 0)))
    rr, cc = np.nonzero(empty)
    offs = np.array([(dr, dc) for dr in (0, 1, 2) for dc in (0, 1, 2) if (dr, dc) != (1, 1)])
    nr = rr[:, None] + offs[None, :, 0]            # padded coordinates of the 8 neighbours
    nc = cc[:, None] + offs[None, :, 1]
    vals = hp[nr, nc]                              # (k, 8)
    fill = np.isfinite(vals).sum(axis=1) >= 5
    if not fill.any():
        return height, color, source
    best = np.argmax(vals[fill], axis=1)
    sr, sc = nr[fill, best], nc[fill, best]
    height = height.copy()
    color = color.copy()
    height[rr[fill], cc[fill]] = hp[sr, sc]
    color[rr[fill], cc[fill]] = cp[sr, sc]
    if source is not None:
        source = source.copy()
        source[rr[fill], cc[fill]] = np.pad(source, 1, constant_values=-1)[sr, sc]
    return height, color, source
