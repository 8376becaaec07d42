"""Push feasibility: C-space grid (PushMotion.reachable) vs per-query OMPL RRT-Connect.

For several paper cases (state = start arrangement) and moved objects, samples
random push targets (poses whose footprint keeps the margin from every other
object and lies inside the workspace) and answers each with

- the grid: build time of the C-space of (state, object), then one batched
  ``reachable`` call (time per query);
- RRT-Connect per query with the shapely margin-policy checker
  (``planning.motion.push_planner.MarginPolicy``), ``--rrt-timeout`` seconds;
- ``plan_path`` (grid path, no OMPL) for the grid-yes targets: does the executed
  path exist and validate.

Disagreements are re-run with RRT-Connect for ``--rerun-timeout`` seconds. Prints a
markdown report; ``--docs`` replaces the "## Push motion" section of that file.

    python benchmarks/push_grid_vs_rrt.py --cases ../shared/cases/paper --queries 40 \\
        --seed 0 --rrt-timeout 0.3 --docs docs/benchmarks.md
"""
from __future__ import annotations

import argparse
import os
import platform
import re
import sys
import time
from pathlib import Path

import numpy as np

from planning.case_io import load_case
from planning.motion.ompl_path import plan_rrt_connect
from planning.motion.push_planner import MarginPolicy, PushMotion
from planning.motion.sweep import first_collision

SECTION = "## Push motion"


def sample_targets(pm: PushMotion, case, state, obj, k, rng, max_tries=200):
    """``(k, 3)`` random poses of ``obj`` keeping the margin to the others, inside the workspace."""
    x0, x1, y0, y1 = case.workspace.bounds
    policy = MarginPolicy(case.objects[obj].polygon,
                          [f for j, f in enumerate(case.footprints(state)) if j != obj],
                          case.workspace.bounds, pm.margin)
    out = []
    for _ in range(max_tries):
        cand = np.stack([rng.uniform(x0, x1, 256), rng.uniform(y0, y1, 256),
                         rng.uniform(-np.pi, np.pi, 256)], axis=1)
        out.extend(cand[policy.valid(cand)])
        if len(out) >= k:
            break
    return np.array(out[:k])


def run(args) -> str:
    files = sorted(Path(args.cases).glob("*.txt"))[::args.every]
    rng = np.random.default_rng(args.seed)
    rows, agree = [], np.zeros((2, 2), dtype=int)
    build_ms, query_us, rrt_ms, rrt_solved, n_total = [], [], [], 0, 0
    plan_ok, plan_n, plan_ms, methods = 0, 0, [], {}
    reruns = []
    for f in files:
        case = load_case(f)
        state = case.start
        objs = [i for i in range(case.n) if case.objects[i].push_only][:args.objects] or [0]
        for obj in objs:
            pm = PushMotion(case, seed=args.seed, use_ompl=False)
            pm.grid(state, obj)  # kernels (static per object) outside the timing
            pm._grids.clear()
            targets = sample_targets(pm, case, state, obj, args.queries, rng)
            t0 = time.perf_counter()
            pm.grid(state, obj)
            t1 = time.perf_counter()
            grid_yes = pm.reachable(state, obj, targets)
            t2 = time.perf_counter()
            build_ms.append((t1 - t0) * 1e3)
            query_us.append((t2 - t1) / len(targets) * 1e6)
            obstacles = [fp for j, fp in enumerate(case.footprints(state)) if j != obj]
            radius = case.objects[obj].radius
            rrt_yes = np.zeros(len(targets), dtype=bool)
            for q, t in enumerate(targets):
                policy = MarginPolicy(case.objects[obj].polygon, obstacles, case.workspace.bounds,
                                      pm.margin, start=state[obj], target=t)
                r = plan_rrt_connect(policy.valid_pose, state[obj], t, case.workspace.bounds,
                                     radius, timeout_s=args.rrt_timeout, seed=args.seed + q,
                                     simplify=False)
                rrt_ms.append(r.solve_s * 1e3)
                rrt_yes[q] = r.status == "exact"
                if grid_yes[q] != rrt_yes[q]:
                    r5 = plan_rrt_connect(policy.valid_pose, state[obj], t,
                                          case.workspace.bounds, radius,
                                          timeout_s=args.rerun_timeout, seed=args.seed + 1000 + q,
                                          simplify=False)
                    reruns.append((bool(grid_yes[q]), bool(rrt_yes[q]), r5.status == "exact",
                                   r5.solve_s))
                if grid_yes[q]:
                    tp = time.perf_counter()
                    res = pm.plan_path(state, obj, t)
                    plan_ms.append((time.perf_counter() - tp) * 1e3)
                    plan_n += 1
                    if res.path is not None:
                        assert first_collision(case.objects[obj].polygon, res.path, obstacles,
                                               case.workspace.bounds, margin=0.0) is None
                        plan_ok += 1
                        methods[res.method] = methods.get(res.method, 0) + 1
            for g, r in zip(grid_yes, rrt_yes):
                agree[int(g), int(r)] += 1
            rrt_solved += int(rrt_yes.sum())
            n_total += len(targets)
            rows.append((case.name, obj, len(targets), int(grid_yes.sum()), int(rrt_yes.sum()),
                         int((grid_yes == rrt_yes).sum()), build_ms[-1], query_us[-1]))
            print(f"{case.name} obj {obj}: grid {grid_yes.sum()}/{len(targets)} rrt "
                  f"{rrt_yes.sum()}/{len(targets)} build {build_ms[-1]:.1f} ms", file=sys.stderr)

    def q(v, p):
        return float(np.percentile(v, p)) if len(v) else float("nan")

    g_yes_r5 = sum(1 for g, r, r5, _ in reruns if g and r5)
    g_yes_n = sum(1 for g, r, _, _ in reruns if g)
    g_no_r5 = sum(1 for g, r, r5, _ in reruns if not g and r5)
    g_no_n = sum(1 for g, r, _, _ in reruns if not g)
    lines = [
        SECTION, "",
        "Push feasibility from the C-space grid (`PushMotion.reachable`) vs per-query OMPL",
        "RRT-Connect with the shapely margin-policy checker (`MarginPolicy.valid_pose`), on the",
        "start arrangements of the paper's cases (push-only objects moved), random targets that",
        "keep the 4 mm margin. Grid: 5 mm cells, 36 yaw slices, centre sampling.",
        "", "Command (from the repository root):", "",
        "```",
        f"python benchmarks/push_grid_vs_rrt.py --cases {args.cases} --queries {args.queries} "
        f"--seed {args.seed} --rrt-timeout {args.rrt_timeout} --every {args.every} "
        f"--objects {args.objects} --docs docs/benchmarks.md",
        "```", "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores "
        "(shared with another job while measured), one process.", "",
        "| measure | value |", "|---|---|",
        f"| (state, object) pairs / queries | {len(rows)} / {n_total} |",
        f"| grid build per (state, object), median / p90 / max | {q(build_ms, 50):.1f} / "
        f"{q(build_ms, 90):.1f} / {q(build_ms, 100):.1f} ms |",
        f"| grid query (batched `reachable`), median per target | {q(query_us, 50):.0f} us |",
        f"| RRT-Connect per query ({args.rrt_timeout} s limit), median / mean / p90 | "
        f"{q(rrt_ms, 50):.1f} / {np.mean(rrt_ms):.1f} / {q(rrt_ms, 90):.1f} ms |",
        f"| RRT-Connect solved | {rrt_solved}/{n_total} |",
        f"| grid reachable | {int(agree[1].sum())}/{n_total} |",
        f"| agreement grid vs RRT | {int(agree[0, 0] + agree[1, 1])}/{n_total} |",
        f"| grid yes, RRT no ({args.rrt_timeout} s) / solved by RRT in {args.rerun_timeout} s | "
        f"{int(agree[1, 0])} / {g_yes_r5} of {g_yes_n} |",
        f"| grid no, RRT yes / solved again in {args.rerun_timeout} s | {int(agree[0, 1])} / "
        f"{g_no_r5} of {g_no_n} |",
        f"| `plan_path` (no OMPL) on grid-yes targets: validated paths | {plan_ok}/{plan_n} "
        f"({', '.join(f'{k} {v}' for k, v in sorted(methods.items()))}) |",
        f"| `plan_path` time, median / p90 / max | {q(plan_ms, 50):.1f} / {q(plan_ms, 90):.1f} / "
        f"{q(plan_ms, 100):.1f} ms |",
        "", "Agreement matrix (rows: grid, columns: RRT-Connect at the short limit):", "",
        "| | RRT yes | RRT no |", "|---|---|---|",
        f"| grid yes | {agree[1, 1]} | {agree[1, 0]} |",
        f"| grid no | {agree[0, 1]} | {agree[0, 0]} |",
        "", "Notes: kernel FFTs (static per object) are computed before the build timing;",
        "\"grid yes / RRT no\" at the short limit is mostly RRT timing out on feasible narrow",
        "pushes (see the re-run row); \"grid no / RRT yes\" would be grid false negatives. Grid-yes",
        "targets without a validated `plan_path` (OMPL off) are where centre sampling was",
        "optimistic or the grid path could not be refined in exact geometry; with OMPL on,",
        "`plan_path` then spends up to `ompl_timeout_s` more and may report `timeout`.",
        "", "Per (case, object):", "",
        "| case | object | queries | grid yes | RRT yes | agree | build ms | query us |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]} | {r[5]} | {r[6]:.1f} | "
                     f"{r[7]:.0f} |")
    return "\n".join(lines) + "\n"


def write_section(path: Path, text: str) -> None:
    """Replace (or append) the ``## Push motion`` section of ``path``, leaving the rest."""
    old = path.read_text() if path.exists() else "# Benchmarks\n"
    pattern = re.compile(r"^## Push motion\n.*?(?=^## |\Z)", re.S | re.M)
    if pattern.search(old):
        new = pattern.sub(lambda m: text + "\n", old, count=1)
    else:
        new = old.rstrip("\n") + "\n\n" + text
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(new)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cases", default="../shared/cases/paper", help="folder of paper .txt cases")
    p.add_argument("--queries", type=int, default=40, help="random targets per (state, object)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--rrt-timeout", type=float, default=0.3, help="RRT-Connect limit (s)")
    p.add_argument("--rerun-timeout", type=float, default=5.0, help="limit for disagreements (s)")
    p.add_argument("--every", type=int, default=5, help="use every N-th case (sorted by name)")
    p.add_argument("--objects", type=int, default=2, help="push-only objects per case")
    p.add_argument("--docs", type=Path, default=None, help="markdown file to update")
    args = p.parse_args(argv)
    text = run(args)
    print(text)
    if args.docs is not None:
        write_section(args.docs, text)
    return 0


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    os._exit(code)  # skips nanobind's leak report at interpreter exit
