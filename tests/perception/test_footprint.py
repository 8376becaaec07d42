"""FootprintSegmenter and its pieces on synthetic data: rings are one object, shadows are
unknown, touching plain boxes split, printed ones stay whole, the table frame and the
table region."""
from __future__ import annotations

import numpy as np
from perception_synth import render_prisms

from perception.heightmap import Grid, Heightmap
from perception.pipeline import perceive, poses_for_case
from perception.segmenters import FootprintSegmenter, Segmenter, create_segmenter
from perception.segmenters.footprint import fill_holes
from perception.table_frame import table_frame
from perception.table_plane import TablePlane
from planning.case import Case, ObjectSpec, Workspace

PS = 0.002


def _rect(w, d):
    return np.array([[-w / 2, -d / 2], [w / 2, -d / 2], [w / 2, d / 2], [-w / 2, d / 2]])


def test_protocol_and_factory():
    assert isinstance(FootprintSegmenter(), Segmenter)
    assert create_segmenter("footprint").name == "footprint"


def test_fill_holes_fills_only_enclosed_regions():
    m = np.zeros((20, 20), bool)
    m[5:15, 5:15] = True
    m[8:12, 8:12] = False          # a hole
    m[0:3, 0:20] = True            # a bar at the border, open below
    out = fill_holes(m)
    assert out[8:12, 8:12].all() and not out[4, 4] and not out[18, 18]


def test_ring_on_the_heightmap_is_one_object():
    """A bowl seen from above: a high rim ring around a low inside is one footprint."""
    h = np.zeros((120, 120), np.float32)
    c = np.full((120, 120, 3), 150, np.uint8)
    rr, cc = np.mgrid[0:120, 0:120]
    r = np.hypot(rr - 60, cc - 60)
    h[(r < 30) & (r > 26)] = 0.05        # the rim
    h[r <= 26] = 0.004                   # the inside, at table height
    c[r < 30] = (230, 230, 230)
    masks = FootprintSegmenter().segment(h, c, PS)
    assert len(masks) == 1
    assert abs(masks[0].sum() - np.sum(r < 30)) < 0.05 * np.sum(r < 30)


def test_touching_plain_boxes_split_printed_box_stays_whole():
    h = np.zeros((150, 200), np.float32)
    c = np.full((150, 200, 3), 150, np.uint8)
    a = np.zeros(h.shape, bool)
    b = np.zeros(h.shape, bool)
    a[40:100, 30:90] = True
    b[50:90, 90:160] = True               # touching a, same height
    h[a | b] = 0.05
    c[a] = (200, 40, 40)
    c[b] = (40, 60, 200)
    assert len(FootprintSegmenter().segment(h, c, PS)) == 2
    # the same two regions, both printed with a fine two-colour pattern: one object
    rng = np.random.default_rng(0)
    noise = rng.random(h.shape) < 0.5
    c2 = c.copy()
    c2[(a | b) & noise] = (240, 220, 30)
    assert len(FootprintSegmenter().segment(h, c2, PS)) == 1


def test_table_frame_from_a_plane():
    """A camera 0.8 m above a table, pitched 50 degrees: the table frame has z up along
    the normal, the origin on the optical axis and the camera above it."""
    pitch = np.radians(50.0)
    # table normal in camera coordinates (camera looks down at the table, y down)
    n = np.array([0.0, -np.sin(pitch), -np.cos(pitch)])
    plane = TablePlane(normal=n, offset=0.8)                 # n . p + 0.8 = 0
    T = table_frame(plane)
    assert np.isclose(T[2, 3], 0.8, atol=1e-9)               # camera height above the table
    axis_hit = np.linalg.inv(T) @ np.array([0.0, 0.0, 0.0, 1.0])
    origin_cam = axis_hit[:3]
    assert np.allclose(np.cross(origin_cam, [0, 0, 1]), 0, atol=1e-9)   # on the optical axis
    assert np.isclose(n @ origin_cam + 0.8, 0.0, atol=1e-9)             # on the table
    assert np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
    assert T[2, 2] < 0                                       # optical axis points down


def test_touching_same_height_boxes_from_a_frame():
    """Through the whole pipeline: two touching boxes of different colours, same height,
    are two objects without a case."""
    objs = (ObjectSpec("r", ("pick_place",), _rect(0.10, 0.06), 0.05, 2, (0.85, 0.2, 0.2)),
            ObjectSpec("b", ("pick_place",), _rect(0.08, 0.08), 0.05, 4, (0.2, 0.3, 0.85)))
    start = np.array([[-0.05, -0.5, 0.0], [0.0405, -0.5, 0.0]])
    f = render_prisms(objs, start)
    res = perceive(f)
    assert len(res.objects) == 2
    case = Case(name="touch", workspace=Workspace(-0.36, 0.42, -0.76, -0.24), objects=objs,
                start=start, goal=start.copy())
    state = poses_for_case(perceive(f, case), case)
    assert np.max(np.abs(state[:, :2] - start[:, :2])) < 0.003


def test_a_small_box_against_a_large_one_in_line_is_not_one_rim():
    """case_8_3 of the paper after its first action: a 42 cm^2 red box set 4 mm (the
    planners' margin) from a 147 cm^2 blue one, aligned, same height. Together they tile
    their hull like the two sides of a rim with no table showing between; the rim rule
    must see two materials (median chroma apart) and keep them apart."""
    objs = (ObjectSpec("red", ("pick_place",), _rect(0.055, 0.075), 0.05, 2, (0.85, 0.45, 0.4)),
            ObjectSpec("blue", ("pick_place",), _rect(0.105, 0.14), 0.05, 4, (0.55, 0.65, 0.75)))
    start = np.array([[-0.225, -0.4711, 0.0], [-0.225, -0.5826, 0.0]])   # 4 mm apart
    res = perceive(render_prisms(objs, start))
    assert len(res.objects) == 2
    # the pair is a rim by every other rule: without the colour condition it merges
    blind = FootprintSegmenter(rim_chroma=float("inf"))
    assert len(perceive(render_prisms(objs, start), segmenter=blind).objects) == 1


def test_heightmap_source_points_back_to_the_image():
    from perception.scene_view import observe
    objs = (ObjectSpec("r", ("pick_place",), _rect(0.10, 0.06), 0.05, 2, (0.85, 0.2, 0.2)),)
    f = render_prisms(objs, np.array([[0.0, -0.5, 0.3]]))
    view = observe(f)
    hm = view.heightmap
    src = hm.source
    ok = src >= 0
    pts = view.points.reshape(-1, 3)[src[ok]]
    rc = hm.grid.world_to_pixel(pts[:, :2])
    rows, cols = np.nonzero(ok)
    # each pixel's point falls in (or next to, for filled holes) that pixel
    assert np.max(np.abs(rc[:, 0] - rows)) <= 1.5 and np.max(np.abs(rc[:, 1] - cols)) <= 1.5
    assert isinstance(hm, Heightmap) and isinstance(hm.grid, Grid)


def test_a_marker_lying_flat_is_an_object():
    """A 1.5 cm high marker (lower than the seed height) beside a box: two objects."""
    objs = (ObjectSpec("box", ("pick_place",), _rect(0.10, 0.06), 0.06, 2, (0.85, 0.2, 0.2)),
            ObjectSpec("marker", ("pick_place",), _rect(0.13, 0.015), 0.015, 2,
                       (0.2, 0.3, 0.85)))
    poses = np.array([[-0.10, -0.5, 0.2], [0.12, -0.55, -0.4]])
    res = perceive(render_prisms(objs, poses))
    assert len(res.objects) == 2
    heights = sorted(o.height for o in res.objects)
    assert abs(heights[0] - 0.015) < 0.004 and abs(heights[1] - 0.06) < 0.004



class _IdentityGrid:
    """A heightmap grid whose cell (row, col) is at the point ``(x, y) = (row, col)``."""

    def __init__(self, shape):
        self.shape = shape

    def world_to_pixel(self, xy):
        return np.asarray(xy, dtype=float)


def _occlusion_view(height: np.ndarray, image_cell: np.ndarray | None = None):
    """A minimal scene view (what step 5b reads) of a camera image as large as the
    heightmap ``height`` (m above the table, NaN = unknown): image pixel (v, u) sees the
    cell ``image_cell[v, u]`` (``(rows, cols, 2)``; default the cell (v, u))."""
    from types import SimpleNamespace
    rows, cols = height.shape
    if image_cell is None:
        image_cell = np.stack(np.mgrid[0:rows, 0:cols], -1)
    grid = _IdentityGrid(height.shape)
    hv = height[image_cell[..., 0], image_cell[..., 1]]
    hm = SimpleNamespace(height=height, valid=np.isfinite(height), grid=grid)
    return SimpleNamespace(heightmap=hm, grid=grid, valid=np.isfinite(hv), height=hv,
                           points=np.concatenate([image_cell, np.nan_to_num(hv)[..., None]],
                                                 -1).astype(float))


def _ends_scene(between: str):
    """Two 5 cm high ends A (cols 10-29) and B (cols 50-69) of rows 20-39 on a heightmap.
    ``"occluder"``: between them (cols 30-49) unknown, the shadow of a 20 cm object C
    standing in front (rows 40-49, cols 30-49); the camera sees C's side where it would
    see the hidden middle (image pixels rows 20-39, cols 30-49 see C's cells). ``"table"``:
    the same C, the table between A and B visible. ``"packed"``: C (20 cm) stands between
    A and B (a row of three), unknown around it. ``"touching"``: A and B reach each other
    (cols 30-49, rows 22-39), C in rows 20-21."""
    h = np.zeros((60, 80))
    a = np.zeros(h.shape, bool)
    b = np.zeros(h.shape, bool)
    a[20:40, 10:30] = True
    b[20:40, 50:70] = True
    c = np.zeros(h.shape, bool)
    h[a | b] = 0.05
    cell = np.stack(np.mgrid[0:60, 0:80], -1)
    if between in ("occluder", "table"):
        c[40:50, 30:50] = True
        h[c] = 0.20
        if between == "occluder":
            h[20:40, 30:50] = np.nan
        cell[20:40, 30:50, 0] = 40 + (cell[20:40, 30:50, 0] - 20) // 2
    elif between == "packed":
        h[20:40, 30:50] = np.nan
        c[25:35, 30:50] = True
        h[c] = 0.20
    elif between == "touching":
        a[22:40, 30:40] = True
        b[22:40, 40:50] = True
        h[22:40, 30:50] = 0.05
        c[20:22, 30:50] = True
        h[c] = 0.20
    return _occlusion_view(h, cell), [a, b, c]


def test_join_occluded_joins_the_two_ends_of_a_hidden_object():
    """Step 5b: level ends, only unknown space between them on the table, the occluder
    between them in the image: one object covering both ends and the hidden middle; the
    occluder stays its own."""
    view, masks = _ends_scene("occluder")
    out = FootprintSegmenter()._join_occluded(masks, view)
    assert len(out) == 2
    joined = [m for m in out if m[30, 15] and m[30, 60]]
    assert len(joined) == 1 and joined[0][30, 40]         # the hidden middle (unknown)
    assert not joined[0][45, 40]                          # not the occluder
    # without the occluder in the image between them they stay apart
    assert len(FootprintSegmenter(occluded_image_fraction=1.01)._join_occluded(
        masks, view)) == 3


def test_join_occluded_keeps_apart_ends_with_table_between_or_meeting_in_the_image():
    """Step 5b's counter-cases: visible table between the two (two objects side by side),
    a third object's footprint between them (three boxes packed in a row), or the two
    meeting in the image (the image step split them at a depth step)."""
    seg = FootprintSegmenter()
    for between in ("table", "packed", "touching"):
        view, masks = _ends_scene(between)
        assert len(seg._join_occluded(masks, view)) == 3, between




def _rim_arcs(outer=30, centre=(50, 50), shape=(100, 100)):
    """The two arcs of an upright bowl's rim seen obliquely, on a heightmap: the near outer
    wall (a thick crescent, the lower half of a ring) and the far inner wall (a thin arc,
    the upper third of the ring); the inside unknown (NaN), the table 0. Heights 8 cm."""
    r, c = np.mgrid[0:shape[0], 0:shape[1]]
    d = np.hypot(r - centre[0], c - centre[1])
    ring = d <= outer
    near = ring & (d >= outer - 12) & (r > centre[0] + 2)
    far = ring & (d >= outer - 5) & (r < centre[0] - 12)
    h = np.zeros(shape)
    h[ring] = np.nan
    h[near | far] = 0.08
    return h, [near, far]


def test_join_round_rims_joins_the_two_arcs_of_one_bowl():
    """Step 5c: two level arcs whose joint hull is round and each spans the circle: one
    footprint covering the rim's inside."""
    h, masks = _rim_arcs()
    out = FootprintSegmenter()._join_round_rims(masks, h)
    assert len(out) == 1 and out[0][50, 50]
    # a rule that asked for more than a disc can fill keeps them apart
    assert len(FootprintSegmenter(round_fill=1.01)._join_round_rims(masks, h)) == 2


def test_join_round_rims_keeps_apart_squares_discs_and_small_pieces():
    """Step 5c's counter-cases: two touching square boxes (hull fill 0.64), two touching
    round cans (0.57), a small level piece beside a disc (it does not span the circle),
    and the arcs of one bowl at different heights."""
    seg = FootprintSegmenter()
    h = np.zeros((100, 120))
    a = np.zeros(h.shape, bool)
    b = np.zeros(h.shape, bool)
    a[30:70, 10:50] = True
    b[30:70, 51:91] = True
    h[a | b] = 0.08
    assert len(seg._join_round_rims([a, b], h)) == 2
    r, c = np.mgrid[0:100, 0:120]
    a, b = np.hypot(r - 50, c - 30) <= 20, np.hypot(r - 50, c - 71) <= 20
    assert len(seg._join_round_rims([a, b], h)) == 2
    a, b = np.hypot(r - 50, c - 50) <= 30, (np.abs(r - 50) <= 6) & (c >= 82) & (c <= 92)
    assert len(seg._join_round_rims([a, b], h)) == 2
    h, (near, far) = _rim_arcs()
    h[far] = 0.02
    assert len(seg._join_round_rims([near, far], h)) == 2
