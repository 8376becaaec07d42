"""A*'s proof mode (``--prove``) and the ordering bound (``planning/ordering_bound.py``).

Hand-made cases where the ordering bound is tight (it proves a plan the robust bound
cannot), where it must not fire (a dodge inside the goal tolerance exists), and one whose
gap no certificate can close (a true overlap 0.3 mm wide at the worst accepted pose). Every
plan made here also passes ``tests/bound_check.py`` (its ``best_bound`` included).
"""
from __future__ import annotations

import csv
import json
import math

import pytest
import yaml

from app.cli import main
from app.commands.plan import PROVE_NOT_PROVEN_EXIT
from planning.astar import AStarParams, plan_astar
from planning.case_io import case_from_dict
from planning.lower_bound import action_lower_bound
from planning.ordering_bound import accepted_set_blocked, ordering_lower_bound
from planning.robust_dependency import robust_lower_bound
from planning.validator import validate_actions

#: Every case below sits where the simulated arm reaches it (y shifted as in test_cli.py).
Y0 = -0.65


def _square(h: float) -> list:
    return [[-h, -h], [h, -h], [h, h], [-h, h]]


def _case(name: str, objects: list) -> dict:
    for obj in objects:
        obj.setdefault("primitives", ["pick_place"])
        for key in ("start", "goal"):
            obj[key] = [obj[key][0], obj[key][1] + Y0, obj[key][2]]
    return {"format": "remp-case/1", "name": name,
            "workspace": {"x": [0.0, 0.6], "y": [Y0, 0.4 + Y0]}, "objects": objects}


def union_case(dodge: bool = False) -> dict:
    """``a``'s goal overlaps ``b`` and ``c`` (10 mm each): it can dodge either within the
    15 mm tolerance, not both; ``b``'s and ``c``'s goals lie on ``a``'s start. No robust
    edge leaves ``a``, so the robust bound is 3; nobody can move first, so the ordering
    bound is 4, and 4 is optimal. With ``dodge`` the two leave a 68 mm gap for the 60 mm
    ``a``: 3 actions (``a`` shifted, then ``b``, ``c``), though the exact-footprint count
    says 4."""
    bx, cx = (0.242, 0.37) if dodge else (0.25, 0.35)
    return _case("union_dodge" if dodge else "union", [
        {"name": "a", "polygon": [[-0.03, -0.06], [0.03, -0.06], [0.03, 0.06], [-0.03, 0.06]],
         "start": [0.45, 0.3, 0.0], "goal": [0.3, 0.2, 0.0]},
        {"name": "b", "polygon": _square(0.03), "start": [bx, 0.2, 0.0], "goal": [0.45, 0.27, 0.0]},
        {"name": "c", "polygon": _square(0.03), "start": [cx, 0.2, 0.0], "goal": [0.45, 0.33, 0.0]},
    ])


def at_goal_case(tilt_deg: float = 9.9) -> dict:
    """A 500 mm bar at its goal but turned by ``tilt_deg`` (within the 10 degree tolerance):
    its end covers every accepted pose of the 30 mm square ``a``'s goal, so the bar must move
    once (to its exact yaw) before ``a`` lands: 2 actions against the robust bound's 1. At 3
    degrees ``a`` dodges the bar: 1 action."""
    return _case(f"at_goal_{tilt_deg:g}", [
        {"name": "a", "polygon": _square(0.015), "start": [0.1, 0.35, 0.0],
         "goal": [0.5, 0.285, 0.0]},
        {"name": "bar", "polygon": [[-0.25, -0.015], [0.25, -0.015], [0.25, 0.015],
                                    [-0.25, 0.015]],
         "start": [0.3, 0.245, math.radians(tilt_deg)], "goal": [0.3, 0.245, 0.0]},
    ])


def thin_case() -> dict:
    """A true two-cycle whose edge ``a -> b`` is an overlap 0.3 mm wide at ``a``'s worst
    accepted pose: too thin to certify (no disc of ``DISC_RADIUS`` fits), so the bounds say
    2 while every plan needs 3."""
    return _case("thin", [
        {"name": "a", "polygon": _square(0.03), "start": [0.45, 0.3, 0.0], "goal": [0.3, 0.2, 0.0]},
        {"name": "b", "polygon": _square(0.03), "start": [0.3447, 0.2, 0.0],
         "goal": [0.45, 0.3, 0.0]},
    ])


def _load(d: dict):
    return case_from_dict(d, d["name"] + ".yaml")


def _prove(case, **kw):
    plan = plan_astar(case, AStarParams(prove=True, budget_s=30.0, **kw))
    report = validate_actions(case, plan.actions)
    assert report.valid
    return plan, plan.extra["certificate"]


def test_ordering_bound_is_tight_where_nobody_can_move_first():
    case = _load(union_case())
    assert robust_lower_bound(case).actions == 3
    bound = ordering_lower_bound(case)
    assert (bound.actions, bound.extra, bound.exact) == (4, 1, True)
    plan, cert = _prove(case)
    assert plan.solved and len(plan.actions) == 4
    assert cert["result"] == "proven" and cert["best_bound"] == 4
    assert cert["bound_argument"] == "ordering" and cert["gap"] == 0
    assert plan.extra["best_bound"] == 4 and plan.extra["proven"] is True
    assert plan.extra["lower_bound"] == 3  # outputs.md's column keeps its definition


def test_ordering_bound_does_not_fire_when_a_dodge_exists():
    case = _load(union_case(dodge=True))
    assert action_lower_bound(case).actions == 4  # the exact-footprint count: not a bound
    assert ordering_lower_bound(case).actions == 3
    plan, cert = _prove(case)
    assert len(plan.actions) == 3 and cert["result"] == "proven"
    assert cert["bound_argument"] == "robust_mfvs"


@pytest.mark.parametrize("tilt, bound", [(9.9, 2), (3.0, 1)])
def test_an_object_at_its_goal_that_blocks_counts_one_move(tilt, bound):
    case = _load(at_goal_case(tilt))
    assert robust_lower_bound(case).actions == 1
    assert ordering_lower_bound(case).actions == bound
    plan, cert = _prove(case)
    assert len(plan.actions) == bound and cert["result"] == "proven"


def test_a_sliver_below_the_certificates_resolution_is_not_claimed():
    case = _load(thin_case())
    assert action_lower_bound(case).actions == 3  # the true optimum
    assert ordering_lower_bound(case).actions == 2
    a, b = case.index("a"), case.index("b")
    assert not accepted_set_blocked(case, a, [case.objects[b].footprint(case.start[b])])
    plan, cert = _prove(case)
    assert len(plan.actions) == 3
    assert cert["result"] == "optimal_for_move_set" and cert["gap"] == 1
    assert cert["move_set"]["buffer_pool"] == "any"  # the plan meets the move-set bound


def test_accepted_set_blocked_is_false_when_one_accepted_pose_is_free():
    case = _load(union_case())
    a, b, c = (case.index(n) for n in "abc")
    starts = [case.objects[j].footprint(case.start[j]) for j in (b, c)]
    assert accepted_set_blocked(case, a, starts)  # both: no pose of the tolerance is free
    assert not accepted_set_blocked(case, a, starts[:1])  # one: shift 15 mm away from it
    assert not accepted_set_blocked(case, a, starts[1:])


def test_a_node_budget_too_small_claims_nothing():
    case = _load(union_case())
    plan = plan_astar(case, AStarParams(prove=True, budget_nodes=1))
    cert = plan.extra["certificate"]
    assert not plan.solved
    assert cert["result"] == "unsolved" and cert["gap"] is None
    assert not cert["proven_optimal"] and not cert["optimal_for_move_set"]


def _write(tmp_path, d: dict):
    path = tmp_path / f"{d['name']}.yaml"
    path.write_text(yaml.safe_dump(d))
    return path


def test_plan_prove_exit_codes_and_json(tmp_path, capsys):
    union = _write(tmp_path, union_case())
    out = tmp_path / "union.json"
    assert main(["plan", str(union), "--prove", "--budget", "30", "--json", str(out)]) == 0
    assert "proven optimal: 4 actions = the sound lower bound (ordering) 4" in \
        capsys.readouterr().out
    doc = json.loads(out.read_text())
    assert doc["extra"]["best_bound"] == 4 and doc["extra"]["proven"] is True
    assert doc["extra"]["certificate"]["result"] == "proven"
    thin = _write(tmp_path, thin_case())
    assert main(["plan", str(thin), "--prove", "--budget", "30"]) == PROVE_NOT_PROVEN_EXIT
    text = capsys.readouterr().out
    assert "not proven: 3 actions, best sound lower bound 2, gap 1" in text
    assert "optimal for the move set" in text
    # without --prove a solved plan is exit 0, as before
    assert main(["plan", str(thin)]) == 0
    capsys.readouterr()
    # a budget too small: no plan, exit 1; --prove is A*'s: exit 2 for another planner
    assert main(["plan", str(union), "--prove", "--budget-nodes", "1"]) == 1
    assert main(["plan", str(union), "--prove", "--planner", "hbfs"]) == 2
    assert "--prove" in capsys.readouterr().err


def test_bench_records_proven_and_best_bound(tmp_path):
    union, thin = _write(tmp_path, union_case()), _write(tmp_path, thin_case())
    out = tmp_path / "bench"
    assert main(["bench", str(union), str(thin), "--planner", "astar", "--prove", "--budget",
                 "30", "--trials", "1", "--out", str(out)]) == 0
    rows = {r["case"]: r for r in csv.DictReader((out / "results.csv").open())}
    assert list(rows["union"])[-2:] == ["best_bound", "proven"]  # appended columns
    assert (rows["union"]["lower_bound"], rows["union"]["best_bound"],
            rows["union"]["proven"]) == ("3", "4", "True")
    assert (rows["thin"]["actions"], rows["thin"]["best_bound"],
            rows["thin"]["proven"]) == ("3", "2", "False")
    summary = (out / "summary.md").read_text()
    assert "| proven | best bound |" in summary
    assert "| union | 3 | astar | 1/1 | 4.00 | 3 |" in summary
    # a results.csv from before the two columns still resumes, and is rewritten with them
    lines = (out / "results.csv").read_text().splitlines()
    old = [",".join(next(csv.reader([line]))[:-2]) for line in lines[:1]]
    cells = [next(csv.reader([line])) for line in lines[1:]]
    rewritten = tmp_path / "old"
    rewritten.mkdir()
    with (rewritten / "results.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(old[0].split(","))
        for c in cells:
            w.writerow(c[:-2])
    from app.bench.results import read_finished_rows
    back = {r.case: r for r in read_finished_rows(rewritten / "results.csv")}
    assert back["union"].best_bound == 3 and back["union"].proven is False  # = lower_bound
    assert back["thin"].best_bound == 2 and back["thin"].proven is False


def test_ordering_bound_cut_short_is_still_a_bound():
    """Cut by its time or effort limit, the search claims only the sizes it refuted."""
    case = _load(union_case())
    for kw in ({"time_limit_s": 0.0}, {"max_tests": 0}, {"max_queries": 0}):
        cut = ordering_lower_bound(case, **kw)
        assert (cut.actions, cut.exact) == (3, False)  # the robust bound, nothing more
    assert ordering_lower_bound(case, stop_at=3).actions == 3  # no search past a known plan


def test_small_objects_get_yaw_cells_no_finer_than_the_validators_step():
    from planning.motion.sweep import SWEEP_STEP
    from planning.ordering_bound import ObjectCSpace

    d = union_case()
    d["objects"][1]["polygon"] = _square(0.003)  # radius 4.2 mm
    case = _load(d)
    space = ObjectCSpace(case, case.index("b"))
    assert space.dyaw >= SWEEP_STEP / (0.003 * math.sqrt(2))
    assert ordering_lower_bound(case).actions >= robust_lower_bound(case).actions
