"""Points, the pixel/world convention (both directions, once), and the heightmap render."""
from __future__ import annotations

import numpy as np

from perception.frame import Frame, Intrinsics
from perception.heightmap import Grid, render_heightmap
from perception.points import deproject
from perception.table_plane import TablePlane


def test_pixel_world_convention_both_directions():
    g = Grid.over((-0.36, 0.42, -0.76, -0.24), 0.002)
    assert g.shape == (260, 390)                     # rows <-> y (0.52 m), cols <-> x (0.78 m)
    # The centre of pixel (row 0, col 0) is half a pixel inside the (x_min, y_min) corner.
    assert np.allclose(g.pixel_to_world([0, 0]), [-0.359, -0.759])
    # Row follows y, column follows x.
    assert np.allclose(g.pixel_to_world([10, 3]), [-0.36 + 3.5 * 0.002, -0.76 + 10.5 * 0.002])
    assert np.allclose(g.world_to_pixel([-0.36 + 3.5 * 0.002, -0.76 + 10.5 * 0.002]), [10, 3])
    rng = np.random.default_rng(1)
    rc = rng.uniform(0, 250, (20, 2))
    assert np.allclose(g.world_to_pixel(g.pixel_to_world(rc)), rc)
    # A point rendered into the heightmap lands in the pixel world_to_pixel names.
    p = np.array([[0.1234, -0.4567, 0.05]], np.float32)
    hm = render_heightmap(p, np.array([[255, 0, 0]], np.uint8), TablePlane.horizontal(), g,
                          fill_holes=False)
    r, c = np.round(g.world_to_pixel(p[0, :2])).astype(int)
    assert np.isclose(hm.height[r, c], 0.05) and tuple(hm.color[r, c]) == (255, 0, 0)
    assert np.isfinite(hm.height).sum() == 1


def test_highest_point_wins_and_heights_are_above_the_plane():
    g = Grid.over((0.0, 0.01, 0.0, 0.01), 0.002)
    pts = np.array([[0.003, 0.003, 0.01], [0.003, 0.003, 0.04], [0.0031, 0.0032, 0.02],
                    [0.009, 0.009, 0.5]], np.float32)
    cols = np.array([[1, 1, 1], [2, 2, 2], [3, 3, 3], [4, 4, 4]], np.uint8)
    plane = TablePlane.horizontal(z=0.005)
    hm = render_heightmap(pts, cols, plane, g, max_height=0.3, fill_holes=False)
    assert np.isclose(hm.height[1, 1], 0.035) and tuple(hm.color[1, 1]) == (2, 2, 2)
    assert not np.isfinite(hm.height[4, 4])          # above max_height: dropped


def test_sparse_holes_filled_wide_gaps_kept():
    g = Grid.over((0.0, 0.04, 0.0, 0.04), 0.002)
    rc = np.stack(np.meshgrid(np.arange(20), np.arange(20), indexing="ij"), -1).reshape(-1, 2)
    keep = ~((rc[:, 0] == 5) & (rc[:, 1] == 5))      # one isolated hole
    keep &= ~((rc[:, 0] >= 10) & (rc[:, 0] < 16) & (rc[:, 1] >= 10) & (rc[:, 1] < 16))
    xy = g.pixel_to_world(rc[keep])
    pts = np.c_[xy, np.full(len(xy), 0.02)].astype(np.float32)
    hm = render_heightmap(pts, np.zeros((len(pts), 3), np.uint8), TablePlane.horizontal(), g)
    assert np.isclose(hm.height[5, 5], 0.02)
    assert not np.isfinite(hm.height[13, 13])


def test_deproject_known_pixel():
    k = Intrinsics(width=8, height=6, fx=4.0, fy=5.0, cx=3.5, cy=2.5)
    depth = np.zeros((6, 8), np.float32)
    depth[1, 6] = 0.8
    T = np.eye(4)
    T[:3, :3] = [[1, 0, 0], [0, -1, 0], [0, 0, -1]]   # looking down
    T[:3, 3] = [0.1, -0.5, 0.9]
    f = Frame(color=np.zeros((6, 8, 3), np.uint8), depth=depth, intrinsics=k, T_base_camera=T)
    pts, cols = deproject(f)
    cam = np.array([(6 - 3.5) * 0.8 / 4.0, (1 - 2.5) * 0.8 / 5.0, 0.8])
    assert pts.shape == (1, 3) and cols.shape == (1, 3)
    assert np.allclose(pts[0], T[:3, :3] @ cam + T[:3, 3], atol=1e-6)


def test_flying_pixels_are_the_in_between_ones():
    from perception.points import flying_pixels
    d = np.full((5, 8), 0.60, np.float32)
    d[:, 4:] = 0.55                      # a 5 cm step: both sides are real
    d[2, 4] = 0.575                      # a mixed return on the edge
    d[0, 0] = 0.0                        # invalid pixels are no neighbours
    fly = flying_pixels(d)
    assert fly[2, 4] and fly.sum() == 1
