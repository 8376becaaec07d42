"""A whole plan from the planner, executed in the simulator, solves the case."""
from __future__ import annotations

import dataclasses

import numpy as np

from planning.case import at_goal_mask
from planning.case_io import resolve_case
from planning.planners import PlannerOptions, run_planner

#: Every executed object lands within this of its action's target (m, degrees).
LANDING_POS_TOL = 0.005
LANDING_YAW_TOL_DEG = 3.0


def four_object_case():
    """The packaged demo case without its ellipse: 4 objects, 1 push-only."""
    case = resolve_case("demo")
    keep = [i for i, o in enumerate(case.objects) if o.name != "ellipse0"]
    return dataclasses.replace(case, name="demo4", objects=tuple(case.objects[i] for i in keep),
                               start=case.start[keep], goal=case.goal[keep])


def test_astar_plan_solves_the_case_in_simulation():
    from robot.sim.backend import SimRobot

    case = four_object_case()
    plan = run_planner("astar", case, PlannerOptions(seed=0))
    assert plan.actions
    with SimRobot(case) as robot:
        for action in plan.actions:
            res = robot.execute(action)
            d = res.poses_after[action.obj] - action.to_pose
            assert np.hypot(d[0], d[1]) < LANDING_POS_TOL
            assert abs(np.degrees(np.angle(np.exp(1j * d[2])))) < LANDING_YAW_TOL_DEG
        final = robot.true_poses()
        assert at_goal_mask(final, case.goal, case.symmetries, case.tolerance).all()
        assert robot.total_robot_time_s > 0
