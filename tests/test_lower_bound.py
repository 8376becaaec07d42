"""Dependency graph, MFVS against brute force, the paper cases' bounds, and the check of
every plan the suite makes against the sound bound (``bound_check``)."""
from __future__ import annotations

from itertools import combinations

import bound_check
import numpy as np
import pytest

from planning.case_io import load_case
from planning.lower_bound import (action_lower_bound, dependency_graph, is_acyclic,
                                  minimum_feedback_vertex_set_size, strongly_connected_components)
from planning.robust_dependency import robust_lower_bound


def brute_force_mfvs(adj):
    n = len(adj)
    for k in range(n + 1):
        for removed in combinations(range(n), k):
            rest = [v for v in range(n) if v not in removed]
            if is_acyclic(adj, rest):
                return k


def test_mfvs_matches_brute_force_on_random_graphs():
    rng = np.random.default_rng(0)
    for trial in range(60):
        n = int(rng.integers(2, 9))
        adj = rng.random((n, n)) < rng.uniform(0.1, 0.5)
        np.fill_diagonal(adj, False)
        got, exact = minimum_feedback_vertex_set_size(adj)
        assert exact
        assert got == brute_force_mfvs(adj), (trial, adj.astype(int))


def test_scc_partition():
    adj = np.zeros((5, 5), dtype=bool)
    adj[0, 1] = adj[1, 0] = True        # cycle {0, 1}
    adj[2, 3] = adj[3, 4] = adj[4, 2] = True  # cycle {2, 3, 4}
    adj[1, 2] = True
    comps = sorted(strongly_connected_components(adj))
    assert comps == [[0, 1], [2, 3, 4]]


def test_swap_needs_one_buffer(small_case):
    # a and b swap places: a 2-cycle, so 2 off-goal objects + 1 buffer move; slab is off goal too
    adj = dependency_graph(small_case, small_case.start)
    assert adj[0, 1] and adj[1, 0] and not adj[2].any()
    lb = action_lower_bound(small_case)
    assert (lb.off_goal, lb.mfvs, lb.actions, lb.exact) == (3, 1, 4, True)
    assert action_lower_bound(small_case, small_case.goal).actions == 0


def test_paper_cases_average(paper_dir):
    bounds = [action_lower_bound(load_case(f)).actions for f in sorted(paper_dir.glob("*.txt"))]
    assert len(bounds) == 40
    assert np.mean(bounds) == pytest.approx(6.75)


def test_paper_cases_sound_bound(paper_dir):
    """The tolerance-robust bound that ``lower_bound`` reports: 258 on the 40 cases (6.45
    per case) against the exact-footprint count's 270; never above that count."""
    cases = [load_case(f) for f in sorted(paper_dir.glob("*.txt"))]
    sound = [robust_lower_bound(c).actions for c in cases]
    assert sum(sound) == 258
    assert all(s <= action_lower_bound(c).actions for s, c in zip(sound, cases))
    # four paper cases that valid plans solve below the exact-footprint count (issue 27)
    below = {c.name: s for s, c in zip(sound, cases)
             if c.name in ("case_4_5", "case_6_1", "case_7_5", "case_8_1")}
    assert below == {"case_4_5": 5, "case_6_1": 6, "case_7_5": 7, "case_8_1": 8}


def test_every_planner_entry_point_is_bound_checked():
    """The hook of conftest.py wraps each planner, so every plan a test makes in-process is
    checked against the sound bound (``bound_check.check_plan_against_bound``)."""
    from importlib import import_module

    from planning.planners import PLANNERS

    for module_name, name in bound_check.PLANNER_ENTRY_POINTS:
        assert getattr(getattr(import_module(module_name), name), "bound_checked", False), name
    assert set(PLANNERS) == {"astar", "hbfs", "pmmr", "greedy"}


def test_bound_check_refuses_a_plan_that_beats_the_bound(small_case):
    from planning.actions import Action
    from planning.plan_io import Plan

    s, g = small_case.start, small_case.goal
    # three valid-looking actions for a case whose bound is 4: claimed solved, invalid
    short = Plan(case="small", planner="fake", params={}, solved=True, plan_time_s=0.0,
                 max_step_time_s=0.0, actions=[Action.pick_place(0, s[0], g[0]),
                                               Action.pick_place(1, s[1], g[1]),
                                               Action.push(2, [s[2], g[2]])],
                 extra={"lower_bound": 4})
    with pytest.raises(AssertionError, match="below the bound 4 does not validate"):
        bound_check.check_plan_against_bound(small_case, short)
    short.extra["lower_bound"] = 6
    with pytest.raises(AssertionError, match="reports lower_bound 6, the sound bound is 4"):
        bound_check.check_plan_against_bound(small_case, short)


def test_plan_and_bench_report_the_sound_bound(tmp_path, case_dict, capsys):
    """``remp-app plan`` and ``bench`` report the sound bound: 4 for the small case (a swap
    and a slab), 5 for demo (whose exact-footprint count is 6)."""
    import csv
    import json

    import yaml

    from app.cli import main

    case_dict["workspace"]["y"] = [v - 0.65 for v in case_dict["workspace"]["y"]]
    for obj in case_dict["objects"]:     # where the arm reaches it (as in test_cli.py)
        for key in ("start", "goal"):
            obj[key][1] -= 0.65
    small = tmp_path / "small.yaml"
    small.write_text(yaml.safe_dump(case_dict))
    plan_json = tmp_path / "plan.json"
    assert main(["plan", str(small), "--planner", "hbfs", "--restarts", "2",
                 "--json", str(plan_json)]) == 0
    assert "(lower bound 4)" in capsys.readouterr().out
    assert json.loads(plan_json.read_text())["extra"]["lower_bound"] == 4
    out = tmp_path / "bench"
    assert main(["bench", str(small), "demo", "--planner", "hbfs", "--trials", "1",
                 "--restarts", "2", "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert {(r["case"], r["lower_bound"]) for r in rows} == {("small", "4"), ("demo", "5")}
    assert all(int(r["lower_bound"]) <= int(r["actions"]) for r in rows if r["solved"] == "True")
