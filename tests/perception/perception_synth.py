"""Synthetic RGB-D frames of prisms on a table, ray-cast in numpy (test helper, not a test).

A top-down pinhole camera (OpenCV axes: x right, y down, z forward) at ``eye`` looking
straight down: camera x = base x, camera y = -base y, camera z = -base z. Each pixel's
ray hits the table (z = 0), a prism's top face (z = height) or a prism's side wall (found
by bisection between the top plane and the table along the ray). Colours: tops at the
object's colour, walls darker, the table grey.
"""
from __future__ import annotations

import numpy as np
from matplotlib.path import Path as MplPath

from perception.frame import D455_848x480, Frame, Intrinsics

TABLE_RGB = np.array([150, 150, 145], dtype=np.uint8)


def top_down_pose(eye) -> np.ndarray:
    """``T_base_camera`` ``(4, 4)`` of a camera at ``eye`` (m) looking straight down."""
    T = np.eye(4)
    T[:3, :3] = np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])
    T[:3, 3] = eye
    return T


def _inside(polygon, pose, xy) -> np.ndarray:
    c, s = np.cos(pose[2]), np.sin(pose[2])
    d = xy - np.asarray(pose[:2])
    local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)
    return MplPath(np.asarray(polygon)).contains_points(local)


def render_prisms(objects, poses, eye=(0.03, -0.50, 0.60), intrinsics: Intrinsics = D455_848x480,
                  name: str = "synthetic") -> Frame:
    """Ray-cast ``objects`` (sequence of :class:`ObjectSpec`) at ``poses`` ``(n, 3)``.

    Returns a :class:`Frame` with float32 depth (m) and uint8 RGB colour.
    """
    k = intrinsics
    T = top_down_pose(np.asarray(eye, dtype=float))
    v, u = np.mgrid[0:k.height, 0:k.width]
    d_cam = np.stack([(u - k.cx) / k.fx, (v - k.cy) / k.fy, np.ones_like(u, float)], -1)
    d = d_cam.reshape(-1, 3) @ T[:3, :3].T
    o = T[:3, 3]
    t_best = (0.0 - o[2]) / d[:, 2]                      # the table
    rgb = np.tile(TABLE_RGB, (d.shape[0], 1))
    table_xy = o[:2] + t_best[:, None] * d[:, :2]
    for spec, pose in zip(objects, np.asarray(poses, dtype=float)):
        col = np.array(spec.color if spec.color is not None else (0.8, 0.3, 0.3)) * 255
        t_top = (spec.height - o[2]) / d[:, 2]
        top_xy = o[:2] + t_top[:, None] * d[:, :2]
        top_in = _inside(spec.polygon, pose, top_xy)
        hit = top_in & (t_top < t_best)
        t_best[hit] = t_top[hit]
        rgb[hit] = np.clip(col * 0.95, 0, 255).astype(np.uint8)
        wall = ~top_in & _inside(spec.polygon, pose, table_xy)
        idx = np.nonzero(wall)[0]
        if idx.size:
            lo, hi = t_top[idx].copy(), t_best[idx].copy()     # outside at lo, inside at hi
            for _ in range(14):
                mid = 0.5 * (lo + hi)
                ins = _inside(spec.polygon, pose, o[:2] + mid[:, None] * d[idx, :2])
                hi = np.where(ins, mid, hi)
                lo = np.where(ins, lo, mid)
            closer = hi < t_best[idx]
            idx = idx[closer]
            t_best[idx] = hi[closer]
            rgb[idx] = np.clip(col * 0.6, 0, 255).astype(np.uint8)
    depth = t_best.reshape(k.height, k.width).astype(np.float32)  # d_cam has z = 1
    return Frame(color=rgb.reshape(k.height, k.width, 3), depth=depth, intrinsics=k,
                 T_base_camera=T, depth_scale=0.001, timestamp=0.0, source="synthetic",
                 name=name)
