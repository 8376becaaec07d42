"""The summary and plots of ``remp-app bench``: ``summary.md`` (the paper's columns plus
actions over the lower bound, per planner and per case), ``per_case.png`` (actions and
robot time per case and planner, like the paper's Fig. 3) and, for a budget sweep,
``budget_sweep.png`` (completion and actions against the budget, like its Fig. 5).
matplotlib is imported only when a plot is drawn.
"""
from __future__ import annotations

import statistics
from pathlib import Path

import numpy as np

from app.bench.jobs import Row


def _mean(xs) -> float:
    return statistics.fmean(xs) if xs else float("nan")


def summary_markdown(rows: list[Row], command: str) -> str:
    """The summary table: one line per planner, the paper's columns plus actions / bound,
    then (appended, issue 28) ``proven`` (rows whose valid plan meets the best sound bound)
    and ``best bound`` (mean of the rows' ``best_bound``); the per-case table appends the
    same two."""
    lines = ["# Benchmark summary", "", f"Command: `{command}`", "",
             "| planner | cases | trials | completion | actions (solved) | actions / lower bound "
             "| lower bound | robot time s (solved) | cost (solved) | plan time per case: mean "
             "| median | max | invalid plans | proven | best bound |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for planner in _labels(rows):
        rs = [r for r in rows if r.label == planner]
        ok = [r for r in rs if r.solved]
        times = [r.plan_time_s for r in rs]
        lines.append(
            f"| {planner} | {len({r.case for r in rs})} | {len(rs)} | "
            f"{100.0 * len(ok) / len(rs):.1f} % | {_mean([r.actions for r in ok]):.2f} | "
            f"{_mean([r.actions / r.lower_bound for r in ok if r.lower_bound]):.3f} | "
            f"{_mean([r.lower_bound for r in rs]):.2f} | "
            f"{_mean([r.robot_time_s for r in ok]):.1f} | {_mean([r.cost for r in ok]):.3f} | "
            f"{_mean(times):.2f} s | {statistics.median(times):.2f} s | {max(times):.2f} s | "
            f"{sum(not r.valid for r in rs)} | {sum(r.proven for r in rs)} | "
            f"{_mean([r.best_bound for r in rs]):.2f} |")
    lines += ["", "Per case (mean over trials):", "",
              "| case | n | planner | solved | actions | lower bound | plan time s | proven "
              "| best bound |",
              "|---|---|---|---|---|---|---|---|---|"]
    keys = sorted({(r.case, r.label) for r in rows})
    for case, planner in keys:
        rs = [r for r in rows if r.case == case and r.label == planner]
        ok = [r for r in rs if r.solved]
        lines.append(f"| {case} | {rs[0].n_objects} | {planner} | {len(ok)}/{len(rs)} | "
                     f"{_mean([r.actions for r in ok]):.2f} | {rs[0].lower_bound} | "
                     f"{_mean([r.plan_time_s for r in rs]):.2f} | "
                     f"{sum(r.proven for r in rs)}/{len(rs)} | {max(r.best_bound for r in rs)} |")
    errors = [r for r in rows if r.error]
    if errors:
        lines += ["", "Errors:", ""]
        lines += [f"- {r.case} {r.label} trial {r.trial}: {r.error}" for r in errors]
    unsolved = [r for r in rows if not r.solved]
    if unsolved:
        lines += ["", "Unsolved trials:", ""]
        lines += [f"- {r.case} {r.label} trial {r.trial} (seed {r.seed}): {r.actions} actions"
                  for r in unsolved]
    return "\n".join(lines) + "\n"


def _labels(rows: list[Row]) -> list[str]:
    """Row labels in first-seen order (planner order, then budget order)."""
    return list(dict.fromkeys(r.label for r in rows))


def _case_order(rows: list[Row]) -> list[str]:
    return sorted({r.case for r in rows}, key=lambda c: (next(r.n_objects for r in rows
                                                              if r.case == c), c))


def plot_per_case(rows: list[Row], path: Path) -> None:
    """Per case: mean actions (with the lower bound) and mean robot time of each planner
    over its solved trials (like the paper's Fig. 3)."""
    from matplotlib.figure import Figure
    cases = _case_order(rows)
    fig = Figure(figsize=(max(7.0, 0.28 * len(cases) + 2), 6.5))
    ax_a, ax_t = fig.add_subplot(2, 1, 1), fig.add_subplot(2, 1, 2)
    xs = np.arange(len(cases))
    bounds = [next(r.lower_bound for r in rows if r.case == c) for c in cases]
    ax_a.plot(xs, bounds, "k_", markersize=12, label="lower bound")
    for label in _labels(rows):
        sel = [[r for r in rows if r.case == c and r.label == label and r.solved] for c in cases]
        ax_a.plot(xs, [_mean([r.actions for r in s]) for s in sel], "o", label=label, alpha=0.8)
        ax_t.plot(xs, [_mean([r.robot_time_s for r in s]) for s in sel], "o", label=label,
                  alpha=0.8)
    ax_a.set_ylabel("actions (solved, mean)")
    ax_t.set_ylabel("robot time s (solved, mean)")
    for ax in (ax_a, ax_t):
        ax.set_xticks(xs)
        ax.set_xticklabels(cases, rotation=90, fontsize=6)
        ax.grid(alpha=0.3)
    ax_a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def plot_budget_sweep(rows: list[Row], path: Path) -> bool:
    """Completion and mean actions against the budget per planner (like the paper's Fig. 5).
    Returns False (and writes nothing) when no planner ran with several budgets."""
    from matplotlib.figure import Figure
    planners = [p for p in dict.fromkeys(r.planner for r in rows)
                if len({r.budget_s for r in rows if r.planner == p}) > 1]
    if not planners:
        return False
    fig = Figure(figsize=(8.0, 3.5))
    ax_c, ax_a = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    for p in planners:
        budgets = sorted({r.budget_s for r in rows if r.planner == p})
        comp, acts = [], []
        for b in budgets:
            rs = [r for r in rows if r.planner == p and r.budget_s == b]
            comp.append(100.0 * sum(r.solved for r in rs) / len(rs))
            acts.append(_mean([r.actions for r in rs if r.solved]))
        ax_c.plot(budgets, comp, "o-", label=p)
        ax_a.plot(budgets, acts, "o-", label=p)
    ax_c.set_xlabel("budget s")
    ax_c.set_ylabel("completion %")
    ax_a.set_xlabel("budget s")
    ax_a.set_ylabel("actions (solved, mean)")
    for ax in (ax_c, ax_a):
        ax.set_xscale("log", base=2)
        ax.grid(alpha=0.3)
    ax_a.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return True
