"""``hbfs:paper``: Alg. 1 as published, step by step on hand-worked tables, against ours."""
from __future__ import annotations

import numpy as np

from planning.case import Case, ObjectSpec, Workspace
from planning.hbfs.paper import PaperHBFSEpisode
from planning.hbfs.params import HBFSParams
from planning.hbfs.search import HBFSEpisode
from planning.moves import DEFAULT_MARGIN, MoveChecker
from planning.planners import PlannerOptions, run_planner
from planning.sampling import AROUND_MAX_OFFSET, AROUND_MIN_OFFSET

HALF = 0.02  # m: half the side of the test squares
SQUARE = np.array([[-HALF, -HALF], [HALF, -HALF], [HALF, HALF], [-HALF, HALF]])
WORKSPACE = Workspace(-0.36, 0.42, -0.76, -0.24)


def square(name):
    return ObjectSpec(name, ("pick_place",), SQUARE, 0.04, 4)


def paper_episode(case, seed=0):
    params = HBFSParams(seed=seed, published=True)
    return PaperHBFSEpisode(case, params, np.random.default_rng(seed), MoveChecker(case))


def test_step_1_moves_the_cheapest_object_whose_exact_goal_is_free():
    # near's goal is 10 cm away (cost 0.306), far's 32 cm (cost 0.319): both free
    case = Case("two", WORKSPACE, (square("far"), square("near")),
                np.array([[0.0, -0.4, 0.0], [0.0, -0.5, 0.0]]),
                np.array([[0.30, -0.3, 0.0], [0.10, -0.5, 0.0]]))
    episode = paper_episode(case)
    action = episode.step(case.start)
    assert episode.rule == "1" and action.obj == 1
    assert np.allclose(action.to_pose, case.goal[1])


def test_step_2_moves_a_blocker_towards_its_own_goal_clear_of_the_blocked_goal():
    # a swap: each square stands on the other's goal, so no exact goal is free
    start = np.array([[0.0, -0.5, 0.0], [0.2, -0.5, 0.0]])
    case = Case("swap", WORKSPACE, (square("a"), square("b")), start, start[::-1].copy())
    episode = paper_episode(case)
    action = episode.step(case.start)
    assert episode.rule == "2"
    moved, other = action.obj, 1 - action.obj
    # "towards its own goal": the first tier, 3-15 cm per axis around the blocker's goal
    offset = np.abs(action.to_pose[:2] - case.goal[moved][:2])
    assert np.all(offset >= AROUND_MIN_OFFSET - 1e-9) and np.all(offset <= AROUND_MAX_OFFSET + 1e-9)
    goal_zone = case.objects[other].footprint(case.goal[other])
    assert case.objects[moved].footprint(action.to_pose).distance(goal_zone) > DEFAULT_MARGIN


def test_a_goal_blocked_only_by_the_margin_clears_the_blocker_where_ours_moves_in():
    # b, at its goal, stands 2 mm beside a's goal: a's exact goal fails the 4 mm margin.
    # The paper's step 1 has no move, so step 2 moves b away (it must come back); ours
    # takes a pose inside a's goal tolerance (1.5 cm) that clears b, and moves a in.
    gap = 0.002
    b_pose = [0.1 + 2 * HALF + gap, -0.5, 0.0]
    case = Case("margin", WORKSPACE, (square("a"), square("b")),
                np.array([[-0.2, -0.5, 0.0], b_pose]), np.array([[0.1, -0.5, 0.0], b_pose]))
    state = case.start.copy()
    off = ~case.at_goal(state)
    assert off.tolist() == [True, False]
    paper = paper_episode(case)
    assert paper.direct_to_goal(state, off) is None
    paper_action = paper.step(state)
    assert paper.rule == "2" and paper_action.obj == 1
    ours = HBFSEpisode(case, HBFSParams(seed=0), np.random.default_rng(0), MoveChecker(case))
    ours_action = ours.direct_to_goal(state, off)
    assert ours_action is not None and ours_action.obj == 0
    assert case.at_goal(ours_action.apply(state))[0]


def test_hbfs_paper_solves_a_swap_and_is_recorded_as_the_variant():
    start = np.array([[0.0, -0.5, 0.0], [0.2, -0.5, 0.0]])
    case = Case("swap", WORKSPACE, (square("a"), square("b")), start, start[::-1].copy())
    plan = run_planner("hbfs:paper", case, PlannerOptions(budget_s=20.0, seed=1,
                                                          extra={"restarts": 2}))
    assert plan.solved and len(plan.actions) == 3
    assert plan.planner == "hbfs:paper"
    assert plan.params["published"] is True and plan.params["variant"] == "paper"
    again = run_planner("hbfs:paper", case, PlannerOptions(budget_s=20.0, seed=1,
                                                           extra={"restarts": 2}))
    assert [a.to_pose.tolist() for a in again.actions] == [a.to_pose.tolist() for a in plan.actions]


def test_a_step_tries_at_most_its_push_budget_over_all_three_rules():
    from planning.hbfs.paper import PUSH_ATTEMPTS_PER_STEP

    pusher = ObjectSpec("p", ("push",), SQUARE, 0.04, 4)
    start = np.array([[0.0, -0.5, 0.0], [0.2, -0.5, 0.0]])
    case = Case("pushes", WORKSPACE, (pusher, square("b")), start,
                np.array([[0.1, -0.4, 0.0], [0.2, -0.5, 0.0]]))
    episode = paper_episode(case)
    tried = []

    def no_path(state, obj, pose):  # every move fails (a push: an OMPL time-out each)
        tried.append(obj)
        return None

    episode.checker.make_action = no_path
    assert episode.step(case.start) is None
    pushes = tried.count(0)
    assert 0 < pushes <= PUSH_ATTEMPTS_PER_STEP


def test_the_papers_push_check_asks_rrt_connect_before_a_push():
    pusher = ObjectSpec("p", ("push",), SQUARE, 0.04, 4)
    case = Case("push", WORKSPACE, (pusher,), np.array([[0.0, -0.5, 0.0]]),
                np.array([[0.15, -0.45, 0.0]]))
    params = HBFSParams(seed=0, published=True, push_check="rrt")
    episode = PaperHBFSEpisode(case, params, np.random.default_rng(0), MoveChecker(case))
    action = episode.step(case.start)
    assert episode.rule == "1" and action.kind == "push"
    assert episode._rrt_calls == 1          # one RRT-Connect check, then our push path
    assert case.is_solved(action.apply(case.start))


def test_step_2_read_as_the_release_greedys_steps_moves_a_blocker_along_its_line():
    # the swap again, read with towards="step": a blocker walks its 20 cm line to its goal
    # in 2 cm steps; 4 cm would touch the other square (inside the 4 mm margin), so the
    # cheapest free step clear of the blocked goal is 6 cm.
    start = np.array([[0.0, -0.5, 0.0], [0.2, -0.5, 0.0]])
    case = Case("swap", WORKSPACE, (square("a"), square("b")), start, start[::-1].copy())
    params = HBFSParams(seed=0, published=True, towards="step")
    episode = PaperHBFSEpisode(case, params, np.random.default_rng(0), MoveChecker(case))
    action = episode.step(case.start)
    assert episode.rule == "2"
    moved = action.obj
    line = case.goal[moved][:2] - start[moved][:2]
    expected = start[moved][:2] + 0.06 * line / np.linalg.norm(line)
    assert np.allclose(action.to_pose[:2], expected, atol=1e-9)
    assert action.to_pose[2] == 0.0


def test_step_3_draws_from_uniform_poses_or_every_sampler_by_reading():
    from planning.sampling import EXPANSION_COUNTS, buffer_candidates, uniform

    case = Case("one", WORKSPACE, (square("a"),), np.array([[0.0, -0.5, 0.0]]),
                np.array([[0.2, -0.4, 0.0]]))
    for reading, sample in (("uniform", lambda rng: uniform(case, case.objects[0],
                                                             EXPANSION_COUNTS.random, rng)),
                            ("samplers", lambda rng: buffer_candidates(case, case.start, 0, rng))):
        params = HBFSParams(seed=0, published=True, random_poses=reading)
        episode = PaperHBFSEpisode(case, params, np.random.default_rng(3), MoveChecker(case))
        action = episode.random_action(case.start)
        replay = np.random.default_rng(3)
        replay.permutation(case.n)            # the episode's draw of the object order
        candidates = sample(replay)
        same_xy = np.all(np.isclose(candidates[:, :2], action.to_pose[:2]), axis=1)
        same_yaw = np.isclose(np.cos(candidates[:, 2] - action.to_pose[2]), 1.0)
        assert np.any(same_xy & same_yaw), reading


def test_unknown_readings_are_refused_naming_the_field():
    import pytest

    with pytest.raises(ValueError, match="HBFSParams.towards: 'sideways'"):
        HBFSParams(published=True, towards="sideways")
    with pytest.raises(ValueError, match="HBFSParams.push_check"):
        HBFSParams(push_check="prm")
