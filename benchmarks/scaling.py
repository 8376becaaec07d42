"""How each planner's quality and time grow with the number of objects on hard tables.

Usage::

    python benchmarks/scaling.py --out DIR [--sizes 4,6,8,10,12,15,20] [--count 8] \
        [--seed 0] [--planners astar,hbfs,pmmr] [--workers 1] \
        [--executor local|ray] [--ray-address auto|HOST:PORT]

For every size it generates ``--count`` hard cases (``remp-app cases generate
--difficulty hard``, into ``DIR/cases/n<N>/``), then runs ``remp-app bench`` once per
(size, planner) on them with one trial, the planner's default budget and
``--max-actions`` of :func:`max_actions` (into
``DIR/bench/n<N>-<planner>/``; ``--executor ray`` runs the rows as Ray tasks). A
benchmark directory that exists is resumed (``bench --resume``), so a killed study goes
on where it stopped. It writes ``DIR/scaling.md`` (one table per measure: rows the
planners, columns the sizes) and ``DIR/scaling_<measure>.png``:

- completion: solved rows / rows (%);
- actions / lower bound: mean over the solved rows (``lower_bound`` of results.csv:
  objects off goal + minimum feedback vertex set);
- median and p90 plan time (s) over all rows;
- peak memory (MB): the largest resident set of the ``bench`` process and the planner
  processes it waited for (``os.wait4``'s ``ru_maxrss``; not measured with
  ``--executor ray``, whose tasks run in Ray's own workers).
"""
from __future__ import annotations

import argparse
import csv
import os
import statistics
import subprocess
import sys
from pathlib import Path

MEASURES = (("completion", "completion (%)"), ("ratio", "actions / lower bound"),
            ("median_plan_s", "median plan time (s)"), ("p90_plan_s", "p90 plan time (s)"),
            ("peak_mb", "peak memory (MB)"))


def _remp(args: list[str]) -> list[str]:
    return [sys.executable, "-c", "import sys; from app.cli import main; "
            "raise SystemExit(main(sys.argv[1:]))", *args]


def _run_measured(cmd: list[str]) -> tuple[int, float]:
    """Run ``cmd``; its exit code and peak resident memory (MB) as ``os.wait4`` reports."""
    proc = subprocess.Popen(cmd)
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, usage.ru_maxrss / 1024.0  # KiB on Linux


def generate(out: Path, n: int, count: int, seed: int) -> Path:
    """The hard cases of size ``n`` (generated once; kept when the directory exists)."""
    where = out / "cases" / f"n{n}"
    if not (where.is_dir() and len(list(where.glob("*.yaml"))) >= count):
        subprocess.run(_remp(["cases", "generate", "--objects", str(n), "--count", str(count),
                              "--seed", str(seed), "--difficulty", "hard",
                              "--out", str(where)]), check=True)
    return where


def bench(out: Path, cases: Path, n: int, planner: str, args) -> Path:
    """``remp-app bench`` of one (size, planner); its directory. Appends the peak memory
    to ``DIR/memory.csv``."""
    where = out / "bench" / f"n{n}-{planner}"
    common = ["--planner", planner, "--trials", "1", "--workers", str(args.workers),
              "--seed", str(args.seed), "--executor", args.executor,
              "--max-actions", str(max_actions(n))]
    if args.ray_address:
        common += ["--ray-address", args.ray_address]
    if (where / "results.csv").exists():
        cmd = ["bench", str(cases), *common, "--resume", str(where)]
    else:
        cmd = ["bench", str(cases), *common, "--out", str(where)]
    code, peak_mb = _run_measured(_remp(cmd))
    with open(out / "memory.csv", "a", newline="") as fh:
        csv.writer(fh).writerow([n, planner, f"{peak_mb:.1f}", code])
    return where


def max_actions(n: int) -> int:
    """The action limit of a size-``n`` benchmark: twice the objects, at least the
    default 20 (hard cases of 20 objects need 23 to 25 actions at least)."""
    return max(20, 2 * n)


def _p90(xs: list[float]) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(0.9 * (len(xs) - 1))))]


def measures(results: Path) -> dict:
    """The measures of one benchmark's results.csv."""
    rows = list(csv.DictReader(results.open()))
    solved = [r for r in rows if r["solved"] == "True"]
    ratios = [int(r["actions"]) / max(1, int(r["lower_bound"])) for r in solved]
    times = [float(r["plan_time_s"]) for r in rows]
    return {"rows": len(rows),
            "completion": 100.0 * len(solved) / max(1, len(rows)),
            "ratio": statistics.mean(ratios) if ratios else float("nan"),
            "median_plan_s": statistics.median(times) if times else float("nan"),
            "p90_plan_s": _p90(times) if times else float("nan")}


def _peaks(out: Path) -> dict:
    peaks: dict = {}
    path = out / "memory.csv"
    if path.exists():
        for n, planner, mb, _ in csv.reader(path.open()):
            peaks[(int(n), planner)] = max(peaks.get((int(n), planner), 0.0), float(mb))
    return peaks


def report(out: Path, sizes: list[int], planners: list[str], executor: str) -> str:
    """``scaling.md`` and the plots from what ``DIR/bench`` holds."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table: dict = {}
    peaks = _peaks(out)
    for n in sizes:
        for p in planners:
            results = out / "bench" / f"n{n}-{p}" / "results.csv"
            if results.exists():
                m = measures(results)
                m["peak_mb"] = peaks.get((n, p), float("nan")) if executor == "local" \
                    else float("nan")
                table[(n, p)] = m
    lines = [f"# Scaling on hard cases ({', '.join(map(str, sizes))} objects)", ""]
    for key, title in MEASURES:
        lines += [f"## {title}", "", "| planner | " + " | ".join(f"{n}" for n in sizes) + " |",
                  "|---|" + "---|" * len(sizes)]
        for p in planners:
            cells = []
            for n in sizes:
                m = table.get((n, p))
                cells.append("-" if m is None else f"{m[key]:.3g}"
                             + (f" ({m['rows']})" if key == "completion" else ""))
            lines.append(f"| {p} | " + " | ".join(cells) + " |")
        lines.append("")
        fig, ax = plt.subplots(figsize=(5, 3.2))
        for p in planners:
            xs = [n for n in sizes if (n, p) in table]
            ax.plot(xs, [table[(n, p)][key] for n in xs], marker="o", label=p)
        ax.set_xlabel("objects")
        ax.set_ylabel(title)
        ax.grid(alpha=0.3)
        ax.legend()
        fig.tight_layout()
        fig.savefig(out / f"scaling_{key}.png", dpi=120)
        plt.close(fig)
    text = "\n".join(lines)
    (out / "scaling.md").write_text(text + "\n")
    return text


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--sizes", default="4,6,8,10,12,15,20")
    ap.add_argument("--count", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--planners", default="astar,hbfs,pmmr")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--executor", default="local", choices=("local", "ray"))
    ap.add_argument("--ray-address", default=None)
    ap.add_argument("--report-only", action="store_true", help="only write the tables")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    sizes = [int(s) for s in args.sizes.split(",")]
    planners = args.planners.split(",")
    if not args.report_only:
        for n in sizes:
            cases = generate(out, n, args.count, args.seed)
            for p in planners:
                print(f"== {n} objects, {p}", flush=True)
                bench(out, cases, n, p, args)
    print(report(out, sizes, planners, args.executor))


if __name__ == "__main__":
    main()
