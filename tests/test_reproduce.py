"""``remp-app reproduce``: the paper's rows and ours, the budget scale, resuming, the data
file of the paper's numbers."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from app.bench.jobs import failed_row
from app.bench.paper_results import load_paper_results
from app.bench.reproduce import reproduce_jobs, targets
from app.cli import main
from planning.case import Case, ObjectSpec, Workspace
from planning.case_io import save_case
from planning.errors import BadInputError
from planning.planners import PlannerOptions

SQUARE = np.array([[-0.02, -0.02], [0.02, -0.02], [0.02, 0.02], [-0.02, 0.02]])
WORKSPACE = Workspace(-0.36, 0.42, -0.76, -0.24)
#: A budget scale that keeps the paper's budgets (40 s per step, ...) under a second.
FAST_SCALE = "0.01"


def _swap_cases(tmp_path):
    """A directory with one 2-object swap (lower bound 3 actions)."""
    start = np.array([[0.0, -0.5, 0.0], [0.2, -0.5, 0.0]])
    objects = tuple(ObjectSpec(n, ("pick_place",), SQUARE, 0.04, 4) for n in ("a", "b"))
    d = tmp_path / "cases"
    d.mkdir()
    save_case(Case("swap", WORKSPACE, objects, start, start[::-1].copy()), d / "swap.yaml")
    return d


def _labels(path):
    return [(r["label"], r["budget_s"]) for r in csv.DictReader(path.open())]


def test_the_targets_hold_the_papers_rows_and_ours():
    paper = load_paper_results()
    rows = targets(paper)
    table1 = {r.label: r for r in rows["table1"]}
    assert table1["hbfs:paper"].planner == "hbfs:paper"
    assert table1["hbfs:paper"].paper_key == "hbfs"
    assert table1["pmmr:paper-40"].planner == "pmmr:paper"
    assert table1["pmmr:paper-40"].paper_budget_s == 40.0
    assert {"hbfs", "pmmr-40", "astar", "greedy"} <= set(table1)
    table2 = {r.label: r for r in rows["table2"]}
    assert table2["pmmr:paper-40-depth3"].options == {"depth": 3}
    assert table2["pmmr:paper-40-no-base-reward"].options == {"base_reward": False}
    labels = [r.label for r in rows["all"]]
    assert len(labels) == len(set(labels))
    assert set(labels) == {r.label for t in ("table1", "table2", "fig5") for r in rows[t]}
    # the paper's numbers, with their table and row
    assert paper.rows["hbfs"].metrics == {"robot_time_s": 36.22, "completion_pct": 54.5,
                                          "actions": 13.72, "plan_time_s": 30.04}
    assert paper.rows["pmmr-40"].source("completion") == \
        "Table I, row PMMR-40, column completion"


def test_the_budget_scale_multiplies_the_papers_budgets_only():
    rows = {r.label: r for r in targets(load_paper_results())["table1"]}
    case = Case("one", WORKSPACE, (ObjectSpec("a", ("pick_place",), SQUARE, 0.04, 4),),
                np.array([[0.0, -0.5, 0.0]]), np.array([[0.2, -0.5, 0.0]]))
    kept = failed_row(case, "astar", PlannerOptions(), 0, "astar", "kept from before")
    jobs, total = reproduce_jobs(list(rows.values()), [case], 2, PlannerOptions(seed=7), 0.1,
                                 finished=[kept])
    assert total == 2 * len(rows) and len(jobs) == total - 1
    by = {(j.label, j.trial): j for j in jobs}
    assert by[("pmmr:paper-40", 0)].options.budget_s == pytest.approx(4.0)
    assert by[("hbfs:paper", 1)].options.budget_s == pytest.approx(6.0)
    assert by[("hbfs:paper", 1)].options.seed == 8
    assert by[("astar", 1)].options.budget_s is None     # its own default, not scaled
    # a kept row of another protocol under the same label is refused, not reused
    other = failed_row(case, "pmmr:paper", PlannerOptions(budget_s=8.0), 0, "pmmr:paper-40", "")
    with pytest.raises(BadInputError, match="pmmr:paper-40 trial 0 was run with pmmr:paper"):
        reproduce_jobs(list(rows.values()), [case], 1, PlannerOptions(), 0.1, finished=[other])


def test_reproduce_table1_writes_the_table_and_goes_on_from_its_rows(tmp_path, capsys):
    cases = _swap_cases(tmp_path)
    out = tmp_path / "rep"
    args = ["reproduce", "table1", "--trials", "1", "--budget-scale", FAST_SCALE,
            "--cases", str(cases), "--out", str(out)]
    assert main(args) == 0
    table = (out / "table1.md").read_text()
    assert "| HBFS | paper, Table I |" in table and "54.5 %" in table
    assert "this run: `hbfs:paper`" in table and "this run: `pmmr:paper-40`" in table
    assert "0.4 s per step (40 x 0.01)" in table
    rows = _labels(out / "results.csv")
    assert [label for label, _ in rows] == ["hbfs:paper", "pmmr:paper-40", "hbfs", "pmmr-40",
                                            "astar", "greedy"]
    assert dict(rows)["pmmr:paper-40"] == "0.4"
    protocol = json.loads((out / "reproduce.json").read_text())
    assert protocol["budget_scale"] == 0.01 and protocol["cases"] == ["swap"]
    for r in csv.DictReader((out / "results.csv").open()):
        assert r["valid"] == "True", r
        # the ones whose budget the swap never nears (it takes them milliseconds) solve it
        if r["label"] in ("astar", "greedy", "hbfs:paper"):
            assert r["solved"] == "True", r
    before = (out / "results.csv").read_text()
    assert main(args) == 0                       # all rows there: nothing runs again
    assert (out / "results.csv").read_text() == before
    capsys.readouterr()
    # another budget scale into the same directory would mix two protocols
    assert main([*args[:5], "0.02", *args[6:]]) == 2
    assert "--budget-scale" in capsys.readouterr().err


def test_fig5_draws_the_budget_sweep(tmp_path):
    cases = _swap_cases(tmp_path)
    out = tmp_path / "rep"
    assert main(["reproduce", "fig5", "--trials", "1", "--budget-scale", "0.005",
                 "--cases", str(cases), "--out", str(out)]) == 0
    assert (out / "fig5.png").stat().st_size > 10_000
    assert (out / "per_case.png").stat().st_size > 10_000
    text = (out / "fig5.md").read_text()
    assert "| PMMR-60 | paper, Table II |" in text and "99.5 %" in text
    assert "this run: `pmmr-60`" in text


def test_missing_cases_and_a_bad_data_file_are_one_line_errors(tmp_path, capsys):
    assert main(["reproduce", "table1", "--cases", str(tmp_path / "nope"),
                 "--out", str(tmp_path / "o")]) == 2
    assert "--cases" in capsys.readouterr().err
    bad = "schema: remp-paper-results/1\nrows:\n  - {key: x, table: I, row: X, planner: hbfs," \
          " budget_s: 1, actions: -2}\n"
    with pytest.raises(BadInputError, match="object 'x', field 'actions'"):
        load_paper_results(bad, source="bad.yaml")
    # the shared number check (planning.input_numbers): a bool is no number, a budget > 0
    for value, field in (("true", "actions"), (".nan", "actions")):
        text = bad.replace("actions: -2", f"{field}: {value}")
        with pytest.raises(BadInputError, match=f"field '{field}': must be a non-negative"):
            load_paper_results(text, source="bad.yaml")
    with pytest.raises(BadInputError, match="field 'budget_s': must be a positive number"):
        load_paper_results(bad.replace("budget_s: 1", "budget_s: 0").replace("-2", "2"),
                           source="bad.yaml")


def test_targets_share_their_rows_and_a_row_without_a_plan_runs_again(tmp_path, capsys):
    cases = _swap_cases(tmp_path)
    out = tmp_path / "rep"
    common = ["--trials", "1", "--budget-scale", FAST_SCALE, "--cases", str(cases),
              "--out", str(out)]
    assert main(["reproduce", "table1", *common]) == 0
    # the greedy row as a lost task leaves it: no plan, an error
    rows = list(csv.DictReader((out / "results.csv").open()))
    for r in rows:
        if r["label"] == "greedy":
            r.update(params="{}", error="RuntimeError: lost", valid="False", solved="False")
    with (out / "results.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    assert main(["reproduce", "table2", *common]) == 0
    labels = [label for label, _ in _labels(out / "results.csv")]
    # table2's pmmr-40 and astar are table1's rows: not run twice; greedy is not table2's
    assert labels.count("pmmr-40") == 1 and labels.count("astar") == 1
    assert "pmmr:paper-40-depth3" in labels and (out / "table2.md").is_file()
    assert main(["reproduce", "table1", *common]) == 0          # the lost row runs again
    greedy = [r for r in csv.DictReader((out / "results.csv").open()) if r["label"] == "greedy"]
    assert len(greedy) == 1 and greedy[0]["valid"] == "True"
    capsys.readouterr()
    # a bench folder is not a reproduce run: its rows are not taken
    bench = tmp_path / "bench"
    bench.mkdir()
    (bench / "results.csv").write_text((out / "results.csv").read_text())
    assert main(["reproduce", "table1", *common[:-1], str(bench)]) == 2
    assert "no reproduce.json" in capsys.readouterr().err


def test_the_all_rows_actions_count_an_unsolved_trial_at_the_releases_step_cap():
    from app.bench.jobs import Row
    from app.bench.reproduce_report import UNSOLVED_STEPS, row_stats, table_markdown

    def row(trial, solved, actions):
        return Row(case="c", n_objects=4, planner="hbfs:paper", params="{}", trial=trial,
                   seed=trial, solved=solved, actions=actions, lower_bound=4, cost=1.0,
                   robot_time_s=30.0, plan_time_s=1.0, max_step_time_s=0.5, error="",
                   valid=True, budget_s=6.0, label="hbfs:paper")

    rows = [row(0, True, 6), row(1, False, 3)]       # the unsolved one stopped at 3 actions
    stats = row_stats(rows)
    assert stats["completion_pct"] == 50.0 and stats["actions"] == 6.0
    assert stats["actions_all"] == (6 + UNSOLVED_STEPS) / 2 == 13.0
    spec = [r for r in targets(load_paper_results())["table1"] if r.label == "hbfs:paper"]
    protocol = {"cases": ["c"], "budget_scale": 0.1, "workers": 1, "seed": 0}
    text, gaps = table_markdown("table1", spec, rows, load_paper_results(), protocol)
    # against the paper's 54.5 % / 13.72: completion -4.5, solved actions -7.72, all -0.72
    assert "| 50.0 % | 6.00 | 13.00 |" in text and "| -4.5 points | -7.72 | -0.72 |" in text
    assert gaps == ["HBFS: actions (solved) -7.72"]
