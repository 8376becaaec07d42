"""C-space grid reachability and PushMotion paths on hand-built scenes and paper cases."""
from __future__ import annotations

import numpy as np
import pytest

from planning.case import Case, ObjectSpec, Workspace
from planning.geometry import any_collision, footprints_batch, inside_workspace
from planning.motion.cspace_grid import (FootprintKernels, GridSpec, _merge_yaw_wrap, bfs_cells,
                                         border_occupancy, build_cspace, compose_cspace,
                                         obstacle_layer)
from planning.motion.push_planner import MarginPolicy, PushMotion, PushResult
from planning.motion.sweep import (MAX_SEGMENT_TURN, first_collision, interpolate_path,
                                   segment_turns, split_large_turns)

#: Workspace of the hand-built scenes (m): 0.5 x 0.3.
BOUNDS = (0.0, 0.5, 0.0, 0.3)
#: Margin used throughout (m).
MARGIN = 0.004
#: Fraction of random poses on which the grid's centre-sampled answer must match
#: the exact check at the cell's own pose (disagreements lie within a cell of contact).
GRID_EXACT_AGREEMENT = 0.97


def rect(w: float, h: float) -> np.ndarray:
    """Counter-clockwise ``w x h`` rectangle (m) centred on the origin."""
    return np.array([[-w / 2, -h / 2], [w / 2, -h / 2], [w / 2, h / 2], [-w / 2, h / 2]])


def scene(polygons, poses, bounds=BOUNDS) -> Case:
    """A push-only case, object ``i`` = ``polygons[i]`` at ``poses[i]`` (goal = start)."""
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    objects = tuple(ObjectSpec(f"o{i}", ("push",), np.asarray(p, dtype=float))
                    for i, p in enumerate(polygons))
    return Case("scene", Workspace(*bounds), objects, poses.copy(), poses.copy())


def open_scene() -> Case:
    """A 6 cm square on the left, a small box in the top-right corner."""
    return scene([rect(0.06, 0.06), rect(0.05, 0.05)], [[0.1, 0.15, 0.0], [0.44, 0.25, 0.0]])


def walled_scene() -> Case:
    """A 6 cm square left of a wall (object 1) spanning the whole workspace depth."""
    return scene([rect(0.06, 0.06), rect(0.02, 0.3)], [[0.1, 0.15, 0.0], [0.25, 0.15, 0.0]])


def detour_scene() -> Case:
    """A 6 cm square and a block between it and its target: no straight or L-shaped push."""
    return scene([rect(0.06, 0.06), rect(0.08, 0.12)], [[0.1, 0.15, 0.0], [0.25, 0.15, 0.0]])


def assert_valid_push(case: Case, state: np.ndarray, obj: int, target, result: PushResult):
    """The contract of a returned path: exact ends and the validator's true-footprint check."""
    assert result.reason == "ok" and result.path is not None
    assert np.array_equal(result.path[0], state[obj])
    assert np.array_equal(result.path[-1], np.asarray(target, dtype=float))
    obstacles = [f for j, f in enumerate(case.footprints(state)) if j != obj]
    assert first_collision(case.objects[obj].polygon, result.path, obstacles,
                           case.workspace.bounds, margin=0.0) is None


# ------------------------------------------------------------------ grid level
def test_grid_open_scene_is_one_component():
    case = open_scene()
    spec = GridSpec.for_workspace(BOUNDS, 0.005, 36, case.objects[0].radius)
    g = build_cspace(FootprintKernels(case.objects[0].polygon, spec),
                     case.footprints(case.start)[1:], MARGIN)
    assert g.labels.shape == (36, 60, 100)
    assert g.n_components == 1
    assert g.component_of(case.start[:1])[0] == 1


def test_grid_matches_exact_check_on_random_cell_poses():
    case = scene([rect(0.1, 0.03), rect(0.06, 0.06), rect(0.05, 0.12)],
                 [[0.1, 0.1, 0.3], [0.3, 0.2, 0.0], [0.4, 0.08, 0.7]])
    spec = GridSpec.for_workspace(BOUNDS, 0.005, 36, case.objects[0].radius)
    obstacles = case.footprints(case.start)[1:]
    g = build_cspace(FootprintKernels(case.objects[0].polygon, spec), obstacles, MARGIN)
    rng = np.random.default_rng(0)
    cells = np.stack([rng.integers(0, n, 3000) for n in spec.shape], axis=1)
    poses = spec.cell_poses(cells)
    polys = footprints_batch(case.objects[0].polygon, poses)
    grown = [o.buffer(MARGIN) for o in obstacles]
    exact = inside_workspace(polys, BOUNDS) & ~any_collision(polys, grown, area_tol=0.0)
    grid = g.labels[cells[:, 0], cells[:, 1], cells[:, 2]] > 0
    assert np.mean(grid == exact) >= GRID_EXACT_AGREEMENT


@pytest.mark.parametrize("yaw_sweep, margin, inset", [(False, MARGIN, 0.0),
                                                      (True, MARGIN + 0.0025, 0.0025)])
def test_composed_layers_equal_the_full_build(yaw_sweep, margin, inset):
    """Per-obstacle layers (cached by the push planner) OR-ed with the border give the
    same labelled grid as one full FFT build, including obstacles at the wall."""
    case = scene([rect(0.1, 0.03), rect(0.02, 0.3), rect(0.05, 0.12), rect(0.04, 0.04)],
                 [[0.1, 0.1, 0.3], [0.25, 0.15, 0.0], [0.4, 0.08, 0.7], [0.48, 0.28, 0.2]])
    spec = GridSpec.for_workspace(BOUNDS, 0.005, 36, case.objects[0].radius)
    kernels = FootprintKernels(case.objects[0].polygon, spec, yaw_sweep=yaw_sweep)
    obstacles = case.footprints(case.start)[1:]
    full = build_cspace(kernels, obstacles, margin, wall_inset=inset)
    composed = compose_cspace(spec, border_occupancy(kernels, wall_inset=inset),
                              [obstacle_layer(kernels, o, margin) for o in obstacles])
    assert full.n_components > 1
    assert composed.n_components == full.n_components
    assert np.array_equal(composed.labels, full.labels)


def test_push_motion_reuses_obstacle_layers():
    case = scene([rect(0.06, 0.06), rect(0.05, 0.05), rect(0.04, 0.08)],
                 [[0.1, 0.15, 0.0], [0.44, 0.25, 0.0], [0.3, 0.1, 0.0]])
    push = PushMotion(case, margin=MARGIN)
    state = case.start.copy()
    assert push.reachable(state, 0, np.array([[0.2, 0.2, 0.0]]))[0]
    moved = state.copy()
    moved[2] = (0.3, 0.2, 0.0)  # one obstacle moves: one new layer, one reused
    push.reachable(moved, 0, np.array([[0.2, 0.2, 0.0]]))
    assert push.stats["grid_builds"] == 2
    assert push.stats["layer_builds"] == 3 and push.stats["layer_hits"] == 1


def test_yaw_wrap_merge_joins_labels():
    labels = np.zeros((4, 1, 3), dtype=np.int32)
    labels[0, 0, 0] = 1
    labels[3, 0, 0] = 2
    labels[1, 0, 2] = 3
    merged, n = _merge_yaw_wrap(labels, 3)
    assert n == 2
    assert merged[0, 0, 0] == merged[3, 0, 0] != merged[1, 0, 2]
    assert merged[1, 0, 1] == 0


def test_bfs_crosses_the_yaw_wrap():
    mask = np.zeros((36, 1, 1), dtype=bool)
    mask[[34, 35, 0, 1, 2], 0, 0] = True
    cells = bfs_cells(mask, (34, 0, 0), (2, 0, 0))
    assert cells[:, 0].tolist() == [34, 35, 0, 1, 2]
    assert bfs_cells(mask, (34, 0, 0), (10, 0, 0)) is None


# -------------------------------------------------------------- reachability
def test_open_scene_reachable_everywhere_free():
    case = open_scene()
    pm = PushMotion(case, margin=MARGIN)
    targets = np.array([[0.3, 0.1, 0.0], [0.2, 0.22, 1.0], [0.4, 0.06, -2.5]])
    assert pm.reachable(case.start, 0, targets).all()


def test_wall_blocks_the_far_side():
    case = walled_scene()
    pm = PushMotion(case, margin=MARGIN)
    near_side = np.array([[0.1, 0.08, 0.5], [0.18, 0.25, 0.0]])
    far_side = np.array([[0.4, 0.15, 0.0], [0.35, 0.08, 1.2]])
    assert pm.reachable(case.start, 0, near_side).all()
    assert not pm.reachable(case.start, 0, far_side).any()
    r = pm.plan_path(case.start, 0, far_side[0])
    assert (r.path, r.reason, r.method, r.length) == (None, "disconnected", "", 0.0)


def test_colliding_and_outside_targets_are_unreachable():
    case = open_scene()
    pm = PushMotion(case, margin=MARGIN)
    targets = np.array([[0.44, 0.25, 0.0], [0.01, 0.15, 0.0], [0.3, 0.15, 0.0]])
    assert pm.reachable(case.start, 0, targets).tolist() == [False, False, True]


def test_reachable_grid_is_cached_by_obstacle_poses():
    case = open_scene()
    pm = PushMotion(case, margin=MARGIN)
    t = np.array([[0.3, 0.1, 0.0]])
    pm.reachable(case.start, 0, t)
    moved = case.start.copy()
    moved[0] = [0.2, 0.1, 0.3]  # moving the object itself keeps its grid
    pm.reachable(moved, 0, t)
    assert pm.stats["grid_builds"] == 1
    assert pm.grid(case.start, 0) is pm.grid(moved, 0)


# ------------------------------------------------------------------ plan_path
def test_straight_push_in_open_scene():
    case = open_scene()
    pm = PushMotion(case, margin=MARGIN)
    target = [0.3, 0.1, 0.4]
    r = pm.plan_path(case.start, 0, target)
    assert r.method == "straight"
    assert_valid_push(case, case.start, 0, target, r)
    assert r.length == pytest.approx(np.hypot(0.2, 0.05))


def test_detour_uses_the_grid_and_validates():
    case = detour_scene()
    pm = PushMotion(case, margin=MARGIN, use_ompl=False)
    target = [0.4, 0.15, 0.0]
    assert pm.reachable(case.start, 0, np.array([target]))[0]
    r = pm.plan_path(case.start, 0, target)
    assert r.method == "grid"
    assert_valid_push(case, case.start, 0, target, r)


def test_ompl_fallback_when_forced():
    case = detour_scene()
    pm = PushMotion(case, margin=MARGIN, use_grid=False, ompl_timeout_s=2.0, seed=3)
    target = [0.4, 0.15, 0.0]
    r = pm.plan_path(case.start, 0, target)
    assert r.method == "ompl"
    assert_valid_push(case, case.start, 0, target, r)


def test_invalid_ends():
    case = open_scene()
    pm = PushMotion(case, margin=MARGIN)
    assert pm.plan_path(case.start, 0, [0.44, 0.25, 0.0]).reason == "goal_invalid"
    assert pm.plan_path(case.start, 0, [0.49, 0.15, 0.0]).reason == "goal_invalid"
    bad = case.start.copy()
    bad[0] = [0.42, 0.24, 0.0]  # overlaps object 1
    r = pm.plan_path(bad, 0, [0.2, 0.1, 0.0])
    assert (r.path, r.reason, r.method) == (None, "start_invalid", "")
    assert not pm.reachable(bad, 0, np.array([[0.2, 0.1, 0.0]])).any()


def test_tight_start_and_tight_goal_are_allowed():
    # Object 0 starts 1 mm from object 1 and must end 1.5 mm from object 2.
    case = scene([rect(0.06, 0.06), rect(0.06, 0.06), rect(0.06, 0.06)],
                 [[0.1, 0.15, 0.0], [0.161, 0.15, 0.0], [0.3, 0.2365, 0.0]])
    pm = PushMotion(case, margin=MARGIN)
    target = [0.3, 0.175, 0.0]
    policy = MarginPolicy(case.objects[0].polygon, case.footprints(case.start)[1:], BOUNDS,
                          MARGIN, start=case.start[0], target=target)
    assert policy.valid(np.stack([case.start[0], target])).all()
    assert pm.reachable(case.start, 0, np.array([target]))[0]
    r = pm.plan_path(case.start, 0, target)
    assert_valid_push(case, case.start, 0, target, r)
    # The margin is only waived near the ends: a pose grazing object 1 mid-way fails.
    strict = MarginPolicy(case.objects[0].polygon, case.footprints(case.start)[1:], BOUNDS, MARGIN)
    assert not strict.valid(case.start[:1])[0]


def test_path_cache_returns_the_same_object():
    case = detour_scene()
    pm = PushMotion(case, margin=MARGIN, use_ompl=False)
    a = pm.plan_path(case.start, 0, [0.4, 0.15, 0.0])
    b = pm.plan_path(case.start.copy(), 0, np.array([0.4, 0.15, 0.0]))
    assert a is b and pm.stats["path_hits"] == 1


def test_deterministic_with_fixed_seed():
    case = detour_scene()
    paths = []
    for _ in range(2):
        pm = PushMotion(case, margin=MARGIN, use_grid=False, ompl_timeout_s=2.0, seed=7)
        paths.append(pm.plan_path(case.start, 0, [0.4, 0.15, 0.0]).path)
    np.testing.assert_array_equal(paths[0], paths[1])
    grid_paths = [PushMotion(case, margin=MARGIN).plan_path(case.start, 0, [0.4, 0.15, 0.0]).path
                  for _ in range(2)]
    np.testing.assert_array_equal(grid_paths[0], grid_paths[1])


def test_paper_case_pushes_validate(paper_dir):
    from planning.case_io import load_case

    case = load_case(paper_dir / "case_6_1.txt")
    pm = PushMotion(case, use_ompl=False)
    rng = np.random.default_rng(0)
    x0, x1, y0, y1 = case.workspace.bounds
    targets = np.stack([rng.uniform(x0, x1, 12), rng.uniform(y0, y1, 12),
                        rng.uniform(-np.pi, np.pi, 12)], axis=1)
    for obj in range(case.n):
        ok = pm.reachable(case.start, obj, targets)
        for t, yes in zip(targets[:4], ok[:4]):
            r = pm.plan_path(case.start, obj, t)
            if r.path is not None:
                assert_valid_push(case, case.start, obj, t, r)
            if not yes:
                assert r.path is None or r.method in ("straight", "rotate_translate")


@pytest.mark.parametrize("turn", [np.pi, -np.pi, np.radians(178.5), np.radians(179.5)])
def test_half_turn_push_is_split_into_smaller_turns(turn):
    """A push whose target is (nearly) half a turn from its start never comes back as one
    segment of 179 degrees or more: the planner cuts it, turning the way it checked."""
    case = open_scene()
    pm = PushMotion(case, margin=MARGIN)
    start = case.start[0]
    target = [0.3, 0.1, float(start[2] + turn)]
    r = pm.plan_path(case.start, 0, target)
    assert r.path is not None
    turns = np.abs(segment_turns(r.path))
    assert np.all(turns < MAX_SEGMENT_TURN) and len(r.path) >= 3
    assert_valid_push(case, case.start, 0, target, r)


def test_split_large_turns_sweeps_the_same_poses():
    path = np.array([[0.1, 0.1, -0.7695], [0.2, 0.15, -0.7695 + np.pi], [0.25, 0.15, 0.0]])
    out = split_large_turns(path)
    assert len(out) == 4 and np.all(np.abs(segment_turns(out)[:2]) < np.radians(90.001))
    np.testing.assert_array_equal(out[[0, 2, 3]], path)   # the waypoints are kept as given
    radius = 0.05
    np.testing.assert_allclose(interpolate_path(out, radius)[[0, -1]],
                               interpolate_path(path, radius)[[0, -1]])
    # the pieces turn the way interpolate_path turned the whole segment (+pi at a tie)
    assert np.sum(segment_turns(out)[:2]) == pytest.approx(np.pi)
    np.testing.assert_array_equal(split_large_turns(out), out)
