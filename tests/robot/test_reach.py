"""Reachability before motion: the tool-down reach annulus of the UR5e with the cup, the
case and plan checks, and planners that sample target poses only where the arm reaches."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planning.actions import Action
from planning.arm.kinematics import ik, tool_down_pose
from planning.arm.mounts import TOOL_LENGTH, T_flange_tool
from planning.case import Workspace
from planning.case_io import resolve_case
from planning.cost import RobotTimeModel
from planning.errors import BadInputError
from planning.planners import PlannerOptions, run_planner
from robot.errors import NoIKSolutionError, OutOfReachError
from robot.reach import (REACH_EDGE_MARGIN, REACH_MIN_RADIUS, case_reach, check_case_reach,
                         check_plan_reach, ik_radius_limit, with_reach)

#: Distance (m) either side of the boundary at which IK must agree with the limit.
BOUNDARY_PROBE = 1e-3


def _reachable(x: float, y: float, z: float, yaw: float) -> bool:
    seed = np.array([-1.6, -1.73, -2.2, -0.81, 1.6, 0.0])
    try:
        ik(tool_down_pose(x, y, z, yaw), seed, T_flange_tool=T_flange_tool())
        return True
    except (OutOfReachError, NoIKSolutionError):
        return False


@pytest.mark.parametrize("z", [0.02, 0.15, 0.40])
def test_radius_limit_is_the_ik_boundary_at_any_azimuth(z):
    r = ik_radius_limit(z, TOOL_LENGTH)
    assert 0.6 < r < 1.0
    for azimuth in np.linspace(-np.pi, np.pi, 7):
        c, s = np.cos(azimuth), np.sin(azimuth)
        inside, outside = r - BOUNDARY_PROBE, r + BOUNDARY_PROBE
        assert _reachable(inside * c, inside * s, z, azimuth + 1.0)
        assert not _reachable(outside * c, outside * s, z, azimuth + 1.0)


def test_higher_tools_reach_less_far():
    limits = [ik_radius_limit(z, TOOL_LENGTH) for z in (0.0, 0.1, 0.2, 0.3, 0.45)]
    assert all(a > b for a, b in zip(limits, limits[1:]))


def test_every_packaged_case_is_served_and_gets_its_annulus():
    model = RobotTimeModel()
    for name in ("demo", "gen_4_a", "gen_6_a", "gen_8_a", "gen_10_a"):
        case = check_case_reach(resolve_case(name), model, T_flange_tool())
        r_min, r_max = case.workspace.reach
        assert r_min == REACH_MIN_RADIUS
        assert r_max == pytest.approx(case_reach(case, model, TOOL_LENGTH)[1])
        # the paper's workspace lies inside it entirely: its buffers are not restricted
        ws = case.workspace
        corners = np.array([[x, y] for x in (ws.x_min, ws.x_max) for y in (ws.y_min, ws.y_max)])
        assert np.hypot(*corners.T).max() < r_max


def test_a_goal_beyond_reach_names_the_object_and_the_pose():
    case = resolve_case("gen_4_a")
    r_max = case_reach(case, RobotTimeModel(), TOOL_LENGTH)[1]
    goal = case.goal.copy()
    goal[2, :2] = [0.0, -(r_max + 0.01)]
    far = replace(case, goal=goal, workspace=Workspace(-0.5, 0.5, -1.2, -0.2))
    with pytest.raises(BadInputError) as info:
        check_case_reach(far, RobotTimeModel(), T_flange_tool(), source="far.yaml")
    line = info.value.one_line()
    name = case.objects[2].name
    assert line.startswith(f"far.yaml, object '{name}', field 'goal'")
    assert f"(0.000, {-(r_max + 0.01):.3f}) m" in line and "out of the arm's reach" in line


def test_a_pose_in_the_base_cylinder_is_refused():
    case = resolve_case("gen_4_a")
    start = case.start.copy()
    start[0, :2] = [0.05, -0.1]
    near = replace(case, start=start, workspace=Workspace(-0.5, 0.5, -0.8, 0.0))
    with pytest.raises(BadInputError, match="singular cylinder"):
        check_case_reach(near, RobotTimeModel(), T_flange_tool())


def test_a_drag_through_the_base_cylinder_or_beyond_reach_is_refused():
    case = resolve_case("gen_4_a")
    reach = (0.2, 0.88)
    through = Action.push(0, np.array([[-0.3, -0.1, 0.0], [0.3, -0.1, 0.0]]))
    with pytest.raises(BadInputError, match="action 0 passes 0.100 m from the base axis"):
        check_plan_reach(case, [through], reach, source="plan.json")
    beyond = Action.pick_place(1, np.array([0.0, -0.5, 0.0]), np.array([0.0, -0.95, 0.0]))
    with pytest.raises(BadInputError, match="beyond the arm's reach"):
        check_plan_reach(case, [beyond], reach)
    fine = Action.push(0, np.array([[-0.3, -0.5, 0.0], [0.3, -0.5, 0.0]]))
    check_plan_reach(case, [fine], reach)


def _wide_served_case():
    """gen_6_a on a workspace that runs past the arm (x up to 1.3 m), with its reach set."""
    case = resolve_case("gen_6_a")
    ws = case.workspace
    wide = replace(case, workspace=Workspace(ws.x_min, 1.3, ws.y_min, ws.y_max))
    reach = case_reach(wide, RobotTimeModel(), TOOL_LENGTH)
    assert reach[1] < 1.3 - REACH_EDGE_MARGIN
    return wide, with_reach(wide, reach), reach


def test_every_target_generator_rejects_poses_beyond_reach():
    """The move checks of HBFS/PMMR (MoveChecker), the rollouts (RolloutScene) and A*'s
    buffer grid: free poses beyond the arm's reach are not targets once the reach is set."""
    from planning.astar import AStarParams, AStarSearch
    from planning.moves import MoveChecker
    from planning.pmmr.rollout_scene import RolloutScene

    wide, served, reach = _wide_served_case()
    state = wide.start
    j = next(i for i, o in enumerate(wide.objects) if o.can_pick)
    far = np.array([[1.15, -0.50, 0.0], [1.0, -0.35, 1.0]])     # free, but out of reach
    assert np.all(np.hypot(far[:, 0], far[:, 1]) > reach[1])
    assert MoveChecker(wide).free_mask(state, j, far).all()
    assert not MoveChecker(served).free_mask(state, j, far).any()
    assert not MoveChecker(served).free_mask(state, j, far, by_distance=True).any()
    assert RolloutScene(wide, state, 0.004).free(j, far).all()
    assert not RolloutScene(served, state, 0.004).free(j, far).any()
    buffers = AStarSearch(served, AStarParams()).buffer_moves(state, j, 10_000,
                                                              np.ones(wide.n, dtype=bool))
    unrestricted = AStarSearch(wide, AStarParams()).buffer_moves(state, j, 10_000,
                                                                 np.ones(wide.n, dtype=bool))
    radius = lambda moves: np.array([np.hypot(*pose[:2]) for _, pose in moves])
    assert radius(unrestricted).max() > reach[1]     # the grid does cover the far part
    assert buffers and radius(buffers).max() <= reach[1]


@pytest.mark.parametrize("planner, extra", [("astar", {}), ("hbfs", {"restarts": 1}),
                                            ("pmmr", {"iterations": 60})])
def test_planners_plan_inside_the_reach(planner, extra):
    """Every planner still solves the case with the reach set, every pose inside it."""
    _, served, reach = _wide_served_case()
    plan = run_planner(planner, served, PlannerOptions(seed=0, workers=1, budget_s=20.0,
                                                       extra=extra))
    assert plan.solved and plan.actions
    for action in plan.actions:
        r = np.hypot(*np.asarray(action.path)[:, :2].T)
        assert np.all((r >= reach[0]) & (r <= reach[1])), (planner, action)


def test_home_or_observe_pose_beyond_reach_is_refused():
    """A configured home beyond the arm's reach, or an observe height it cannot lift the
    camera to, is refused naming the setting to change."""
    from planning.arm.mounts import T_flange_camera
    from robot.cell_poses import observe_pose

    case = resolve_case("gen_4_a")
    far_home = RobotTimeModel(home=(1.2, 0.0, 0.45))
    with pytest.raises(BadInputError, match="set cell.home inside the arm's reach"):
        check_case_reach(case, far_home, T_flange_tool())
    model = RobotTimeModel()
    high = observe_pose(case.workspace, model, T_flange_tool(), T_flange_camera(), 1.5)
    with pytest.raises(BadInputError, match="lower cell.observe_height"):
        check_case_reach(case, model, T_flange_tool(), observe=high)
    fine = observe_pose(case.workspace, model, T_flange_tool(), T_flange_camera())
    assert check_case_reach(case, model, T_flange_tool(), observe=fine).workspace.reach


def test_push_paths_go_around_the_base_cylinder():
    """A push-only box dragged from one side of the base to the other on a table that
    reaches the base: without the reach its path runs straight past the axis at 0.12 m;
    with it, the grid and OMPL treat the singular cylinder as an obstacle and every
    segment keeps ``r_min`` from the axis."""
    from planning.case import Case, ObjectSpec
    from planning.geometry import segment_distance_to_origin
    from planning.motion.push_planner import PushMotion

    box = np.array([[-0.03, -0.03], [0.03, -0.03], [0.03, 0.03], [-0.03, 0.03]])
    obj = ObjectSpec("slab", ("push",), box, 0.04, 4)
    start, goal = np.array([[-0.30, -0.12, 0.0]]), np.array([[0.30, -0.12, 0.0]])
    case = Case("across", Workspace(-0.45, 0.45, -0.70, -0.05), (obj,), start, goal)
    reach = (REACH_MIN_RADIUS, 0.88)
    free = PushMotion(case).plan_path(start, 0, goal[0])
    assert free.path is not None
    assert min(segment_distance_to_origin(a[:2], b[:2])
               for a, b in zip(free.path[:-1], free.path[1:])) < reach[0]
    kept = PushMotion(with_reach(case, reach)).plan_path(start, 0, goal[0])
    assert kept.path is not None
    closest = min(segment_distance_to_origin(a[:2], b[:2])
                  for a, b in zip(kept.path[:-1], kept.path[1:]))
    assert closest >= reach[0]
