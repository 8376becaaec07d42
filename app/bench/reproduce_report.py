"""The tables and the figure of ``remp-app reproduce``: the paper's rows beside this run's.

Each table lists, for every row of its target, the paper's numbers (where the paper gives
them, with table and row), this run's, and the gap between them; then our planners' rows.
Completion is the share of (case, trial) rows solved with a valid plan; actions, robot time
and the ratio to the lower bound are means over the solved rows; plan time is the mean
over all rows. A second actions column averages every row, an unsolved one counted at
:data:`UNSOLVED_STEPS`: the release's benchmark averages every trial's steps, and its loop
runs an unsolved trial to its 20-step cap (``../shared/reference/remp-upstream.md``,
section 1), so the paper's one actions number is likely that quantity. The paper's ratio
is its mean actions over the mean lower bound of the cases (it gives no per-case numbers).
Its robot time is PyBullet wall-clock; ours is the kinematic robot-time model, so the two
are not the same quantity.
"""
from __future__ import annotations

import json
import statistics
import traceback
from pathlib import Path

from rich.console import Console

from app.bench.jobs import Row
from app.bench.paper_results import PaperResults
from app.bench.report import plot_per_case

#: The distance from the paper's numbers we state (issue #17): a gap over it is listed for
#: explanation. Completion in points, actions in actions.
COMPLETION_GAP_POINTS = 10.0
ACTIONS_GAP = 1.5
#: The release's closed loop stops after this many steps; an unsolved trial logs it.
UNSOLVED_STEPS = 20
TITLES = {"table1": "Table I", "table2": "Table II", "fig5": "Fig. 5"}


def _mean(xs) -> float:
    xs = list(xs)
    return statistics.fmean(xs) if xs else float("nan")


def row_stats(rows: list[Row]) -> dict:
    """Completion (%), actions, actions / lower bound, robot time (s) over the solved rows,
    actions over all rows (an unsolved one at :data:`UNSOLVED_STEPS`), plan time per row
    (s), row and case counts, the budget (s) of ``rows`` (one label)."""
    ok = [r for r in rows if r.solved]
    return {"completion_pct": 100.0 * len(ok) / len(rows) if rows else float("nan"),
            "actions": _mean(r.actions for r in ok),
            "actions_all": _mean(r.actions if r.solved else UNSOLVED_STEPS for r in rows),
            "ratio": _mean(r.actions / r.lower_bound for r in ok if r.lower_bound),
            "robot_time_s": _mean(r.robot_time_s for r in ok),
            "plan_time_s": _mean(r.plan_time_s for r in rows),
            "rows": len(rows), "cases": len({r.case for r in rows}),
            "budget_s": rows[0].budget_s if rows else None}


def _num(v, fmt: str, unit: str = "") -> str:
    return "-" if v is None or v != v else f"{v:{fmt}}{unit}"


def _default_budget(rows: list[Row]) -> float | None:
    """The budget (s) a row's planner ran with by default, from its recorded params."""
    for r in rows:
        try:
            value = json.loads(r.params).get("budget_s")
        except (ValueError, AttributeError):
            continue
        if isinstance(value, (int, float)):
            return float(value)
    return None


def _budget(row, protocol: dict, rows: list[Row]) -> str:
    if row.paper_budget_s is None:
        default = _default_budget(rows)
        return "its default" + (f", {default:g} s" if default is not None else "")
    per = " per step" if row.planner.startswith("pmmr") else ""
    return (f"{row.paper_budget_s * protocol['budget_scale']:g} s{per} "
            f"({row.paper_budget_s:g} x {protocol['budget_scale']:g})")


def table_markdown(name: str, spec_rows, rows: list[Row], paper: PaperResults,
                   protocol: dict) -> tuple[str, list[str]]:
    """The markdown of one target and its gaps over the thresholds (one line each)."""
    by_label = {r.label: [x for x in rows if x.label == r.label] for r in spec_rows}
    bounds = {r.case: r.lower_bound for r in rows}
    mean_bound = _mean(bounds.values())
    n_cases = len(protocol["cases"])
    lines = [f"# The paper's {TITLES[name]} beside this run", "",
             f"Paper: {paper.paper}; its protocol: {paper.protocol.get('cases')} cases, "
             f"{paper.protocol.get('trials')} trials, {paper.protocol.get('cores')} cores.", "",
             f"This run: {n_cases} cases, trials per row as counted below, budget scale "
             f"{protocol['budget_scale']:g} (the paper's budgets x {protocol['budget_scale']:g}), "
             f"{protocol['workers']} worker(s) per planner, seed {protocol['seed']}; mean lower "
             f"bound of the cases {mean_bound:.2f} actions.", "",
             f"| row | source | budget | rows | completion | actions (solved) | actions (all "
             f"rows, unsolved = {UNSOLVED_STEPS}) | actions / lower bound | robot time s "
             f"(solved) | plan time per case s |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    gaps = []
    for spec in spec_rows:
        mine = row_stats(by_label[spec.label])
        ours_line = (f"| {spec.title} | this run: `{spec.label}` | "
                     f"{_budget(spec, protocol, by_label[spec.label])} | {mine['rows']} | "
                     f"{_num(mine['completion_pct'], '.1f', ' %')} | {_num(mine['actions'], '.2f')} | "
                     f"{_num(mine['actions_all'], '.2f')} | {_num(mine['ratio'], '.3f')} | "
                     f"{_num(mine['robot_time_s'], '.1f')} (model) | "
                     f"{_num(mine['plan_time_s'], '.1f')} |")
        if spec.paper_key is None:
            lines.append(ours_line)
            continue
        pr = paper.rows[spec.paper_key]
        m = pr.metrics
        ratio = m["actions"] / mean_bound if "actions" in m and mean_bound == mean_bound else None
        budget = (f"none given (ours: {pr.budget_s:g} s)" if pr.budget_ours else
                  f"{pr.budget_s:g} s{' per step' if pr.planner.startswith('pmmr') else ''}")
        lines.append(f"| {pr.row} | paper, Table {pr.table} | {budget}, "
                     f"{paper.protocol.get('cores')} cores | "
                     f"{paper.protocol.get('cases', 0) * paper.protocol.get('trials', 0)} | "
                     f"{_num(m.get('completion_pct'), '.1f', ' %')} | {_num(m.get('actions'), '.2f')} | "
                     f"{_num(m.get('actions'), '.2f')} | {_num(ratio, '.3f')} | "
                     f"{_num(m.get('robot_time_s'), '.2f')} (PyBullet) | "
                     f"{_num(m.get('plan_time_s'), '.1f')} |")
        lines.append(ours_line)
        d_comp = mine["completion_pct"] - m["completion_pct"] if "completion_pct" in m else None
        d_act = mine["actions"] - m["actions"] if "actions" in m else None
        d_all = mine["actions_all"] - m["actions"] if "actions" in m else None
        lines.append(f"| | gap (this run - paper) | | | {_num(d_comp, '+.1f', ' points')} | "
                     f"{_num(d_act, '+.2f')} | {_num(d_all, '+.2f')} | | | |")
        if d_comp is not None and d_comp == d_comp and abs(d_comp) > COMPLETION_GAP_POINTS:
            gaps.append(f"{pr.row}: completion {d_comp:+.1f} points")
        for what, d in (("actions (solved)", d_act), ("actions (all rows)", d_all)):
            if d is not None and d == d and abs(d) > ACTIONS_GAP:
                gaps.append(f"{pr.row}: {what} {d:+.2f}")
    lines += ["", "Robot time: the paper's is PyBullet wall-clock, ours the kinematic "
              "robot-time model (not the same quantity). The paper's ratio to the lower bound "
              "is its mean actions over this run's mean lower bound. The paper gives one "
              "actions number, shown in both actions columns: the release's benchmark "
              "averages every trial's steps, an unsolved trial running to the loop's "
              f"{UNSOLVED_STEPS}-step cap, so it is likely the second column's quantity."]
    if gaps:
        lines += ["", f"Gaps over {COMPLETION_GAP_POINTS:g} points of completion or "
                  f"{ACTIONS_GAP:g} actions (explained in docs/benchmarks.md):", ""]
        lines += [f"- {g}" for g in gaps]
    return "\n".join(lines) + "\n", gaps


def plot_fig5(spec_rows, rows: list[Row], paper: PaperResults, path: Path) -> None:
    """Completion and actions against the paper's budget per step: the paper's PMMR, this
    run's ``pmmr:paper`` and ``pmmr``, and ``astar`` as a line."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 3.6))
    ax_c, ax_a = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    sweeps: dict[str, list] = {}
    for spec in spec_rows:
        if spec.paper_budget_s is None:
            mine = row_stats([r for r in rows if r.label == spec.label])
            for ax, key in ((ax_c, "completion_pct"), (ax_a, "actions")):
                ax.axhline(mine[key], color="k", ls="--", lw=1, label=spec.title)
            continue
        series = "pmmr:paper (this run)" if spec.paper_key else "pmmr (ours, this run)"
        sweeps.setdefault(series, []).append(
            (spec.paper_budget_s, row_stats([r for r in rows if r.label == spec.label])))
        if spec.paper_key:
            m = paper.rows[spec.paper_key].metrics
            sweeps.setdefault("PMMR (paper)", []).append(
                (spec.paper_budget_s, {"completion_pct": m.get("completion_pct", float("nan")),
                                       "actions": m.get("actions", float("nan"))}))
    for series, points in sweeps.items():
        points.sort(key=lambda p: p[0])
        xs = [p[0] for p in points]
        style = "s-" if "paper)" in series else "o-"
        ax_c.plot(xs, [p[1]["completion_pct"] for p in points], style, label=series)
        ax_a.plot(xs, [p[1]["actions"] for p in points], style, label=series)
    for ax, label in ((ax_c, "completion %"), (ax_a, "actions (solved, mean)")):
        ax.set_xlabel("the paper's budget, s per step")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    ax_a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def write_reports(target: str, all_targets: dict, rows: list[Row], paper: PaperResults,
                  protocol: dict, out: Path) -> list[Path]:
    """Write ``DIR/<table>.md`` for ``target`` (all three for ``all``), ``fig5.png`` with
    ``fig5``, and ``per_case.png`` (actions and robot time per case and row); print each
    table (to stdout, unwrapped); return the paths written."""
    names = ["table1", "table2", "fig5"] if target == "all" else [target]
    written = []
    console = Console(soft_wrap=True)
    for name in names:
        text, _ = table_markdown(name, all_targets[name], rows, paper, protocol)
        path = out / f"{name}.md"
        path.write_text(text)
        written.append(path)
        console.print(text, markup=False, highlight=False)
        if name == "fig5" and _plotted(lambda: plot_fig5(all_targets[name], rows, paper,
                                                          out / "fig5.png")):
            written.append(out / "fig5.png")
    # every row of the target per case, like bench's (the paper's Fig. 3)
    if _plotted(lambda: plot_per_case(rows, out / "per_case.png")):
        written.append(out / "per_case.png")
    return written


def _plotted(draw) -> bool:
    """Run ``draw()``; a plot failure is printed and must not lose the tables (as in
    ``bench``). Returns whether it drew."""
    try:
        draw()
    except Exception:  # a plot failure must not lose the tables
        traceback.print_exc()
        return False
    return True
