"""One RGB-D frame seen from above: points, table plane, table region and heightmap.

:func:`observe` is the first half of the pipeline, shared by every segmenter:

1. valid depth pixels (:func:`perception.points.valid_depth`);
2. the frame to work in: the robot base frame when the frame has ``T_base_camera``, else
   the table frame (:mod:`perception.table_frame`) from a plane fitted in camera
   coordinates;
3. the table plane in that frame (RANSAC, :func:`perception.table_plane.fit_table_plane`);
4. the table region (:func:`perception.table_region.find_table_region`);
5. the orthographic render over the requested bounds (the workspace plus a margin), or
   over the table region when none are given (:func:`perception.heightmap.render_heightmap`),
   with each heightmap pixel's source pixel in the image.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.config import PerceptionConfig
from perception.errors import NoTablePlaneError, PerceptionError
from perception.frame import Frame
from perception.heightmap import Grid, Heightmap, render_heightmap
from perception.points import deproject_image, valid_depth
from perception.table_frame import ROBOT_BASE, TABLE_PLANE, table_frame
from perception.table_plane import TablePlane, fit_table_plane
from perception.table_region import TableRegion, find_table_region


@dataclass(frozen=True, eq=False)
class SceneView:
    """A frame in the working frame, ready for segmentation.

    Attributes:
        frame: the RGB-D frame.
        reference_frame: ``"robot_base"`` (the frame's ``T_base_camera``) or
            ``"table_plane"`` (:mod:`perception.table_frame`).
        T_frame_camera: ``(4, 4)`` the camera pose in that frame.
        plane: the table plane in that frame.
        valid: ``(H, W)`` bool image pixels with a usable depth.
        points: ``(H, W, 3)`` float32 points in that frame (m), NaN where not valid.
        height: ``(H, W)`` float32 height of each pixel's point above the plane (m), NaN
            where not valid.
        table: the visible table region.
        heightmap: the orthographic render; ``heightmap.source`` holds the flat image
            index (``row * W + col``) of each heightmap pixel's point, -1 where none.
    """

    frame: Frame
    reference_frame: str
    T_frame_camera: np.ndarray
    plane: TablePlane
    valid: np.ndarray
    points: np.ndarray
    height: np.ndarray
    table: TableRegion
    heightmap: Heightmap

    @property
    def grid(self) -> Grid:
        return self.heightmap.grid


def _check_table_offset(plane: TablePlane, bounds, cfg: PerceptionConfig, name: str) -> None:
    """The plane must pass within ``cfg.max_table_offset`` of z = 0 under the bounds' centre."""
    x0, x1, y0, y1 = bounds
    centre_h = -float(plane.height_above(np.array([[(x0 + x1) / 2, (y0 + y1) / 2, 0.0]]))[0])
    if abs(centre_h) > cfg.max_table_offset:
        raise NoTablePlaneError(f"the plane found lies {centre_h * 1000:+.0f} mm from the "
                                f"nominal table top z = 0 (limit {cfg.max_table_offset * 1000:.0f}"
                                f" mm)", source=name, field="table_plane")


def _fit(points: np.ndarray, cfg: PerceptionConfig, name: str, max_tilt_deg: float) -> TablePlane:
    return fit_table_plane(points, distance_threshold=cfg.plane_threshold,
                           num_iterations=cfg.plane_iterations, sample_size=cfg.plane_sample,
                           seed=cfg.seed, max_tilt_deg=max_tilt_deg, source=name)


def table_bounds(table: TableRegion, cfg: PerceptionConfig) -> tuple[float, float, float, float]:
    """Heightmap bounds without a workspace: the table region's bounding box plus
    ``cfg.margin``, at most ``cfg.max_table_extent`` from the frame's origin per axis."""
    x0, x1, y0, y1 = table.bounds
    m, e = cfg.margin, cfg.max_table_extent
    return (max(x0 - m, -e), min(x1 + m, e), max(y0 - m, -e), min(y1 + m, e))


def observe(frame: Frame, config: PerceptionConfig | None = None,
            bounds: tuple[float, float, float, float] | None = None) -> SceneView:
    """Steps 1-5 of the module docstring.

    Args:
        frame: an RGB-D frame; with ``T_base_camera`` the table top must lie near z = 0
            of the base frame.
        config: perception settings.
        bounds: ``(x_min, x_max, y_min, y_max)`` (m) of the heightmap; ``None``: the table
            region (:func:`table_bounds`).

    Raises:
        PerceptionError: (field ``depth``) no valid depth pixel.
        NoTablePlaneError: no plane, a plane far from z = 0 (robot frames), or no table
            region.
    """
    cfg = config or PerceptionConfig()
    valid = valid_depth(frame, max_depth=cfg.max_depth, flying_jump=cfg.flying_jump)
    if not valid.any():
        raise PerceptionError("no valid depth pixel", source=frame.name, field="depth")
    if frame.T_base_camera is None:
        cam_points = deproject_image(frame, np.eye(4), valid)
        plane_cam = _fit(cam_points[valid], cfg, frame.name, max_tilt_deg=90.0)
        T = table_frame(plane_cam)
        reference = TABLE_PLANE
    else:
        T = np.asarray(frame.T_base_camera, dtype=float)
        reference = ROBOT_BASE
    points = deproject_image(frame, T, valid)
    if reference == TABLE_PLANE:
        plane = TablePlane.horizontal()
    else:
        plane = _fit(points[valid], cfg, frame.name, max_tilt_deg=30.0)
    height = np.full(valid.shape, np.nan, dtype=np.float32)
    height[valid] = plane.height_above(points[valid])
    table = find_table_region(points, height, band=cfg.table_band, source=frame.name)
    if bounds is None:
        bounds = table_bounds(table, cfg)
    if reference == ROBOT_BASE:
        _check_table_offset(plane, bounds, cfg, frame.name)
    grid = Grid.over(bounds, cfg.pixel_size)
    hm = render_heightmap(points[valid], np.asarray(frame.color)[valid], plane, grid,
                          max_height=cfg.max_height, with_source=True)
    flat = np.flatnonzero(valid.ravel())
    source = np.where(hm.source >= 0, flat[np.maximum(hm.source, 0)], -1)
    hm = Heightmap(grid=grid, height=hm.height, color=hm.color, source=source)
    return SceneView(frame=frame, reference_frame=reference, T_frame_camera=T, plane=plane,
                     valid=valid, points=points, height=height, table=table, heightmap=hm)
