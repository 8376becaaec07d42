"""Lower bounds, dependency cycles, fill and generation time of generated cases, by difficulty.

Usage::

    python benchmarks/generator_stats.py [--sizes 4 6 8 10 12 15 20] [--count 20] [--seed 0]
        [--difficulties normal hard] [--workspace paper|mixed] [--paper DIR] [--out FILE.md]

For every difficulty and size, generates the ``count`` cases that ``remp-app cases generate
--objects N --count COUNT --seed SEED --difficulty D`` would write (case ``k`` is
``generate_case(N, case_seed(SEED, k))``). Each case is timed on its own. Prints one
markdown table and writes it to ``--out`` when given. With ``--paper DIR`` (the folder of
the paper's ``.txt`` cases, e.g. ``../shared/cases/paper``) it first adds two rows, for its
15 real-robot cases (``real_case_*``) and its 25 simulated ones (``case_*``), 4-8 objects
each. Columns:

- ``bound``: :func:`planning.lower_bound.action_lower_bound` on the start: mean and
  ``[min-median-max]``.
- ``MFVS``: the bound minus the objects off goal (all of them, in generated cases), that is,
  the buffer moves any plan needs if it places every object exactly at its goal: mean, then
  ``value:count`` for each value.
- ``robust MFVS``: the same on the robust dependency graph
  (:func:`planning.robust_dependency.robust_lower_bound`), the buffer moves that no
  placement within the goal tolerance avoids.
- ``cycles``: elementary cycles of the start's dependency graph
  (:func:`planning.dependency_cycles.count_simple_cycles`): mean ``[median, max]``; ``with``
  is the share of cases with at least one.
- ``push on cycle``: mean number of push-only objects in a strongly connected component
  that holds a cycle.
- ``fill``: total footprint area / workspace area, mean ``[min-max]``.
- ``witness``: mean witness length (an upper bound on the optimal number of actions).
- ``time``: generation time per case, mean / max, seconds (wall clock).

A seed for which the generator gives up (``BadInputError`` after ``max_attempts``) is
counted in the ``objects`` column and left out of the statistics.
"""
from __future__ import annotations

import argparse
import statistics
import time
from collections import Counter
from pathlib import Path

import numpy as np

from planning.case import PAPER_WORKSPACE
from planning.case_io import import_paper_case
from planning.dependency_cycles import count_simple_cycles
from planning.errors import BadInputError
from planning.generator.random_cases import GeneratorParams, case_seed, generate_case
from planning.generator.shapes import area
from planning.generator.workspaces import MIXED
from planning.lower_bound import action_lower_bound, dependency_graph, strongly_connected_components
from planning.robust_dependency import robust_lower_bound

HEADER = ("| difficulty | objects | bound mean [min-med-max] | MFVS mean (value:count) | "
          "robust MFVS mean (value:count) | cycles mean [median, max] | with a cycle | "
          "push on cycle | fill mean [min-max] | witness | time mean / max |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|")


def case_row(case, seconds: float | None) -> dict:
    """The measured quantities of one case (``seconds``: its generation time, if generated)."""
    bound = action_lower_bound(case)
    robust = robust_lower_bound(case)
    adj = dependency_graph(case, case.start)
    cycles, exact = count_simple_cycles(adj)
    on_cycle = [v for comp in strongly_connected_components(adj) if len(comp) > 1 for v in comp]
    x0, x1, y0, y1 = case.workspace.bounds
    fill = sum(area(o.polygon) for o in case.objects) / ((x1 - x0) * (y1 - y0))
    return {"bound": bound.actions, "mfvs": bound.mfvs, "bound_exact": bound.exact,
            "robust_mfvs": robust.mfvs,
            "cycles": cycles, "cycles_exact": exact,
            "push_on_cycle": sum(case.objects[v].push_only for v in on_cycle),
            "fill": fill, "witness": case.meta.get("witness_actions"), "seconds": seconds}


def summary(difficulty: str, n, rows: list[dict], failed: int = 0) -> str:
    """One markdown table row (``failed``: seeds that gave no case; a row without times
    shows ``-`` for them)."""
    if not rows:
        return f"| {difficulty} | {n} | no case ({failed} failed) |" + " |" * 8
    b = [r["bound"] for r in rows]
    m = Counter(r["mfvs"] for r in rows)
    rm = Counter(r["robust_mfvs"] for r in rows)
    c = [r["cycles"] for r in rows]
    f = [r["fill"] for r in rows]
    t = [r["seconds"] for r in rows if r["seconds"] is not None]
    timing = f"{np.mean(t):.2f} / {max(t):.2f} s" if t else "-"
    w = [r["witness"] for r in rows if r["witness"] is not None]
    witness = f"{np.mean(w):.1f}" if w else "-"
    capped = "" if all(r["cycles_exact"] for r in rows) else " (capped)"
    inexact = "" if all(r["bound_exact"] for r in rows) else " (some bounds not exact)"
    objects = f"{n} ({failed} of {failed + len(rows)} failed)" if failed else f"{n}"
    return (f"| {difficulty} | {objects} | {np.mean(b):.2f} "
            f"[{min(b)}-{statistics.median(b):g}-{max(b)}]{inexact} | {np.mean([r['mfvs'] for r in rows]):.2f} "
            f"({' '.join(f'{k}:{m[k]}' for k in sorted(m))}) | "
            f"{np.mean([r['robust_mfvs'] for r in rows]):.2f} "
            f"({' '.join(f'{k}:{rm[k]}' for k in sorted(rm))}) | "
            f"{np.mean(c):.1f} [{statistics.median(c):g}, {max(c)}]{capped} | "
            f"{np.mean([x > 0 for x in c]):.0%} | "
            f"{np.mean([r['push_on_cycle'] for r in rows]):.2f} | "
            f"{np.mean(f):.3f} [{min(f):.3f}-{max(f):.3f}] | "
            f"{witness} | {timing} |")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[4, 6, 8, 10, 12, 15, 20])
    parser.add_argument("--count", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--difficulties", nargs="*", default=["normal", "hard"])
    parser.add_argument("--workspace", choices=("paper", MIXED), default="paper")
    parser.add_argument("--paper", default=None, help="folder of the paper's .txt cases")
    parser.add_argument("--out", default=None, help="markdown file for the table")
    args = parser.parse_args()
    workspace = PAPER_WORKSPACE if args.workspace == "paper" else MIXED
    lines = [HEADER]
    print(HEADER, flush=True)
    if args.paper:
        for label, pattern in (("paper real", "real_case_*.txt"), ("paper sim", "case_*.txt")):
            files = sorted(Path(args.paper).glob(pattern))
            rows = [case_row(import_paper_case(f), None) for f in files]
            lines.append(summary(f"{label} ({len(rows)})", "4-8", rows))
            print(lines[-1], flush=True)
    for difficulty in args.difficulties:
        params = GeneratorParams(difficulty=difficulty)
        for n in args.sizes:
            rows, failed = [], 0
            for k in range(args.count):
                t0 = time.perf_counter()
                try:
                    case = generate_case(n, case_seed(args.seed, k), workspace, params=params)
                except BadInputError:
                    failed += 1
                    continue
                rows.append(case_row(case, time.perf_counter() - t0))
            lines.append(summary(difficulty, n, rows, failed))
            print(lines[-1], flush=True)
    if args.out:
        Path(args.out).write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
