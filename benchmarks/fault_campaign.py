"""A fault campaign on generated cases nobody tuned for (issue 27 item 7).

Usage::

    python benchmarks/fault_campaign.py [--seeds 0-29 | --cases N] [--inject random:0.3]
        [--no-clean] [--planner astar] [--budget 10] [--seed 7] --out DIR
    python benchmarks/fault_campaign.py --merge DIR1 DIR2 ... --out DIR

Case ``k`` (generator seed ``k``) is drawn by :func:`campaign_spec`: 4-10 objects
(``4 + k % 7``), ``--models mixed`` for even ``k`` and prisms for odd, ``--difficulty
hard`` when ``k // 2`` is odd and ``normal`` otherwise, the workspace ``mixed`` (one of
the six tables around the base, ``planning.generator.workspaces``). Each case is written
to ``DIR/cases/`` and run end to end with ``remp-app run --robot sim --perception rgbd``
(the D455 camera model) once with ``--inject`` (default ``random:0.3``) and, unless
``--no-clean``, once without faults, each in a subprocess of its own
(``DIR/runs/<mode>/<case>/``).

Per run (:func:`summarize_run`, from the run directory's ``summary.json`` and
``events.jsonl``): solved, stop reason, actions, faults by kind, recoveries, unexpected
collisions (``fault`` events of kind ``collision``: the arm or the carried object hit
something; no injected fault is a collision), faults with neither a recovery event nor
the run's stop after them (``unanswered``), ``toppled`` events, and, against the clean
run of the same case, the extra actions per fault. Writes ``DIR/results.json``,
``DIR/results.csv`` (appended as each run ends) and ``DIR/summary.md`` (a markdown table
and the totals); prints progress.
"""
from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from planning.case_io import save_case
from planning.generator.random_cases import GeneratorParams, generate_case

#: Objects per case: ``MIN_OBJECTS + k % OBJECT_SPAN`` (4..10).
MIN_OBJECTS = 4
OBJECT_SPAN = 7

FIELDS = ["case", "mode", "n_objects", "models", "difficulty", "workspace", "solved",
          "stop_reason", "actions", "faults", "faults_by_kind", "recovered", "collisions",
          "unanswered", "toppled", "injected", "extra_actions_per_fault", "wall_s", "error"]


@dataclass(frozen=True)
class CaseSpec:
    """One campaign case: generator seed, object count, model set and difficulty."""

    seed: int
    n_objects: int
    models: str
    difficulty: str

    @property
    def name(self) -> str:
        return f"fc_{self.seed:02d}_{self.n_objects}{self.models[0]}{self.difficulty[0]}"


def campaign_spec(k: int) -> CaseSpec:
    """The campaign's case ``k`` (module docstring)."""
    return CaseSpec(seed=k, n_objects=MIN_OBJECTS + k % OBJECT_SPAN,
                    models="mixed" if k % 2 == 0 else "prism",
                    difficulty="hard" if (k // 2) % 2 else "normal")


def parse_seeds(text: str) -> list[int]:
    """``"0-29"``, ``"3,5,7"`` or a mix (``"0-4,9"``) -> sorted generator seeds."""
    seeds: set[int] = set()
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part:
            lo, hi = part.split("-", 1)
            seeds.update(range(int(lo), int(hi) + 1))
        else:
            seeds.add(int(part))
    if not seeds or min(seeds) < 0:
        raise ValueError(f"--seeds needs non-negative seeds, got {text!r}")
    return sorted(seeds)


def summarize_run(run_dir: Path) -> dict:
    """One run's campaign figures from its ``summary.json`` and ``events.jsonl``.

    Returns ``solved``, ``stop_reason``, ``actions``, ``faults`` (count), ``faults_by_kind``
    (``{kind: n}``), ``recovered`` (faults recovered), ``collisions`` (fault events of kind
    ``collision``), ``unanswered`` (fault events followed by neither a ``recovery`` event
    nor the ``stop`` event), ``toppled`` (``toppled`` events), ``injected`` (faults
    injected) and ``error``."""
    summary = json.loads((run_dir / "summary.json").read_text())
    events = [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()
              if line.strip()]
    faults = [i for i, e in enumerate(events) if e.get("event") == "fault"]
    unanswered = 0
    for i in faults:
        nxt = next((e for e in events[i + 1:]
                    if e.get("event") in ("recovery", "stop", "fault")), None)
        if nxt is None or nxt.get("event") == "fault":
            unanswered += 1
    by_kind: dict[str, int] = {}
    for i in faults:
        kind = events[i].get("kind", "?")
        by_kind[kind] = by_kind.get(kind, 0) + 1
    return {"solved": bool(summary["solved"]), "stop_reason": summary["stop_reason"],
            "actions": int(summary["actions"]), "faults": len(faults), "faults_by_kind": by_kind,
            "recovered": int(summary.get("faults", {}).get("recovered", 0)),
            "collisions": by_kind.get("collision", 0), "unanswered": unanswered,
            "toppled": sum(1 for e in events if e.get("event") == "toppled"),
            "injected": int(summary.get("injected", {}).get("count", 0)),
            "error": summary.get("error", "")}


def extra_actions_per_fault(faulty: dict, clean: dict | None) -> float | None:
    """(actions with faults - actions without) / faults, both solved; else ``None``."""
    if clean is None or not faulty["faults"] or not (faulty["solved"] and clean["solved"]):
        return None
    return (faulty["actions"] - clean["actions"]) / faulty["faults"]


def run_case(case_path: Path, out: Path, args, inject: str | None) -> float:
    """``remp-app run`` on one case in a subprocess; returns its wall seconds."""
    # ``python -m app.cli`` (= remp-app) from the working directory: a copy of the
    # repository runs its own code
    cmd = [sys.executable, "-m", "app.cli", "run", "--robot", "sim",
           "--case", str(case_path), "--perception", "rgbd", "--planner", args.planner,
           "--seed", str(args.seed), "--no-images", "--out", str(out)]
    if args.budget is not None:
        cmd += ["--budget", str(args.budget)]
    if inject:
        cmd += ["--inject", inject]
    t0 = time.monotonic()
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout)
    if not (out / "summary.json").exists():
        raise RuntimeError(f"{case_path.name}: no summary (exit {proc.returncode}): "
                           f"{proc.stderr.strip().splitlines()[-1:]}")
    return time.monotonic() - t0


def read_rows(path: Path) -> list[dict]:
    """The rows of a campaign's ``results.csv`` (every finished run), typed as written."""
    ints = ("n_objects", "actions", "faults", "recovered", "collisions", "unanswered",
            "toppled", "injected")
    rows = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            r = dict(r)
            r["solved"] = r["solved"] == "True"
            for key in ints:
                r[key] = int(r[key])
            r["extra_actions_per_fault"] = float(r["extra_actions_per_fault"]) \
                if r["extra_actions_per_fault"] else None
            r["wall_s"] = float(r["wall_s"])
            rows.append(r)
    return rows


def markdown(rows: list[dict]) -> str:
    """The per-run table and the totals per mode."""
    lines = ["| case | mode | n | models | difficulty | workspace | solved | stop | actions | "
             "faults (by kind) | recovered | collisions | unanswered | toppled | extra/fault |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        extra = "" if r["extra_actions_per_fault"] in (None, "") else \
            f"{float(r['extra_actions_per_fault']):.2f}"
        lines.append(f"| {r['case']} | {r['mode']} | {r['n_objects']} | {r['models']} | "
                     f"{r['difficulty']} | {r['workspace']} | {'yes' if r['solved'] else 'no'} | "
                     f"{r['stop_reason']} | {r['actions']} | {r['faults']} "
                     f"({r['faults_by_kind'] or '-'}) | {r['recovered']} | {r['collisions']} | "
                     f"{r['unanswered']} | {r['toppled']} | {extra} |")
    lines.append("")
    for mode in sorted({r["mode"] for r in rows}):
        sub = [r for r in rows if r["mode"] == mode]
        extras = [float(r["extra_actions_per_fault"]) for r in sub
                  if r["extra_actions_per_fault"] not in (None, "")]
        lines.append(f"- {mode}: {sum(1 for r in sub if r['solved'])}/{len(sub)} solved, "
                     f"{sum(r['faults'] for r in sub)} faults, "
                     f"{sum(r['recovered'] for r in sub)} recovered, "
                     f"{sum(r['collisions'] for r in sub)} collisions, "
                     f"{sum(r['unanswered'] for r in sub)} unanswered, "
                     f"{sum(r['toppled'] for r in sub)} toppled"
                     + (f", extra actions per fault {sum(extras) / len(extras):.2f} "
                        f"(mean over {len(extras)} solved pairs)" if extras else ""))
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="0-29", help="generator seeds, e.g. 0-29 or 0,3,5")
    ap.add_argument("--cases", type=int, default=None, help="only the first N of --seeds")
    ap.add_argument("--inject", default="random:0.3")
    ap.add_argument("--no-clean", action="store_true", help="skip the runs without faults")
    ap.add_argument("--planner", default="astar")
    ap.add_argument("--budget", type=float, default=None)
    ap.add_argument("--seed", type=int, default=7, help="the runs' --seed")
    ap.add_argument("--timeout", type=float, default=900.0, help="wall seconds per run")
    ap.add_argument("--merge", nargs="+", default=None, metavar="DIR",
                    help="only join the results.csv of earlier campaign directories (run "
                         "side by side over parts of the seeds) into --out's summary.md")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    if args.merge:
        rows = [r for d in args.merge for r in read_rows(Path(d) / "results.csv")]
        rows.sort(key=lambda r: (r["case"], r["mode"]))
        Path(args.out).mkdir(parents=True, exist_ok=True)
        (Path(args.out) / "results.json").write_text(json.dumps(rows, indent=1))
        (Path(args.out) / "summary.md").write_text(markdown(rows))
        print(markdown(rows))
        return 0

    seeds = parse_seeds(args.seeds)[: args.cases]
    out = Path(args.out)
    (out / "cases").mkdir(parents=True, exist_ok=True)
    modes = [("faults", args.inject)] + ([] if args.no_clean else [("clean", None)])
    rows: list[dict] = []
    with open(out / "results.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=FIELDS)
        writer.writeheader()
        for k, seed in enumerate(seeds):
            spec = campaign_spec(seed)
            case = generate_case(spec.n_objects, spec.seed, "mixed", name=spec.name,
                                 params=GeneratorParams(models=spec.models,
                                                        difficulty=spec.difficulty))
            path = save_case(case, out / "cases" / f"{spec.name}.yaml")
            workspace = case.meta.get("generator", {}).get("workspace_name", "")
            results = {}
            for mode, inject in reversed(modes):  # clean first: extra actions need it
                run_dir = out / "runs" / mode / spec.name
                try:
                    wall = run_case(path, run_dir, args, inject)
                    res = summarize_run(run_dir)
                except (RuntimeError, subprocess.TimeoutExpired) as exc:
                    wall, res = float("nan"), {"solved": False, "stop_reason": "campaign_error",
                                               "actions": 0, "faults": 0, "faults_by_kind": {},
                                               "recovered": 0, "collisions": 0,
                                               "unanswered": 0, "toppled": 0, "injected": 0,
                                               "error": str(exc)[:300]}
                results[mode] = res
                extra = extra_actions_per_fault(res, results.get("clean")) \
                    if mode == "faults" else None
                row = {"case": spec.name, "mode": mode, "n_objects": spec.n_objects,
                       "models": spec.models, "difficulty": spec.difficulty,
                       "workspace": workspace, **res,
                       "faults_by_kind": " ".join(f"{k2}:{n}" for k2, n in
                                                  sorted(res["faults_by_kind"].items())),
                       "extra_actions_per_fault": "" if extra is None else round(extra, 3),
                       "wall_s": round(wall, 1)}
                writer.writerow(row)
                fh.flush()
                rows.append(row)
                print(f"[{k + 1}/{len(seeds)}] {spec.name} {mode}: {res['stop_reason']}, "
                      f"{res['actions']} actions, {res['faults']} faults "
                      f"({row['faults_by_kind'] or '-'}), {res['collisions']} collisions, "
                      f"{res['unanswered']} unanswered, wall {wall:.0f} s", flush=True)
            (out / "results.json").write_text(json.dumps(rows, indent=1))
            (out / "summary.md").write_text(markdown(rows))
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
