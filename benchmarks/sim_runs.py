"""End-to-end simulated runs over many cases: ``remp-app run --robot sim`` per case.

Usage::

    python benchmarks/sim_runs.py CASES_OR_DIRS... --planner pmmr --budget 2 \
        [--perception truth|rgbd] [--replan every|never] [--workers 2] [--seed 0] \
        [--inject KIND@N,...|random:P] [--camera d455|ideal] [--limit N] --out DIR

Writes ``DIR/runs/<case>/`` (each a run directory: events.jsonl, summary.json, plans/),
``DIR/results.csv`` (one row per case, appended and flushed as each run ends) and
prints completion, mean actions, mean robot time (simulated seconds), planning and
perception time, and the landing error of executed actions (commanded vs measured pose
of the moved object; mean and max over all actions) and, with ``--perception rgbd``,
the perception error (perceived against true poses, per observation) of the camera
``--camera`` (the D455 model by default, as ``remp-app run``), and the robot time the
actions took under the simulator's joint control against the robot-time model's
(``action_time_s``, ``model_action_time_s``). With ``--inject`` (as ``remp-app
run --inject``, seeded by ``--seed``; the recovery policy at its defaults) the rows also
count attempts, faults, recoveries and injected faults; ``benchmarks/fault_summary.py``
compares such a run with a clean one.
"""
from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
import time
from dataclasses import replace
from pathlib import Path

from app.config import load_config
from app.run.fault_injection import Injector, parse_inject
from app.run.loop import Episode, RgbdObserver, RunSettings, TruthObserver
from app.run.record import RunRecorder
from planning.case_io import load_case
from planning.planners import PlannerOptions
from robot.registry import create_robot

FIELDS = ["case", "n_objects", "planner", "perception", "replan", "solved", "actions",
          "robot_time_s", "plan_time_s", "perception_time_s", "wall_s", "exec_mean_mm",
          "exec_max_mm", "exec_mean_deg", "exec_max_deg", "camera", "action_time_s",
          "model_action_time_s", "perc_mean_mm",
          "perc_max_mm", "perc_mean_deg", "perc_max_deg", "stop_reason", "error",
          "attempts", "faults", "recovered", "faults_by_kind", "injected", "injected_detected"]


def case_files(items: list[str]) -> list[Path]:
    files: list[Path] = []
    for item in items:
        p = Path(item)
        if p.is_dir():
            files += sorted(q for q in p.iterdir() if q.suffix in (".yaml", ".txt"))
        else:
            files.append(p)
    return files


def action_times(events_path: Path) -> tuple[float, float]:
    """Robot seconds of a run's finished actions: what the robot took
    (``action_robot_time_s``) and what the robot-time model says (their phases)."""
    measured = modelled = 0.0
    for line in events_path.read_text().splitlines():
        event = json.loads(line)
        if event.get("event") == "action_finished":
            measured += float(event["action_robot_time_s"])
            modelled += float(sum(seconds for _, seconds in event["phases"]))
    return measured, modelled


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="+")
    ap.add_argument("--planner", default="pmmr")
    ap.add_argument("--budget", type=float, default=None)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--perception", default="truth", choices=("truth", "rgbd"))
    ap.add_argument("--replan", default="every", choices=("every", "never"))
    ap.add_argument("--max-actions", type=int, default=20)
    ap.add_argument("--inject", default=None, help="faults to inject (remp-app run --inject)")
    ap.add_argument("--camera", default="d455", choices=("d455", "ideal"),
                    help="the simulated camera (remp-app run --camera; default d455)")
    ap.add_argument("--limit", type=int, default=None, help="only the first N cases")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)

    config = load_config(None)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    files = case_files(args.cases)[: args.limit]
    rows = []
    with open(out / "results.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=FIELDS)
        writer.writeheader()
        for k, path in enumerate(files):
            case = load_case(path)
            options = PlannerOptions(seed=args.seed, workers=args.workers, budget_s=args.budget,
                                     max_actions=args.max_actions,
                                     margin=config.planning.margin)
            settings = RunSettings(args.planner, options, args.replan, args.max_actions,
                                   camera=args.camera)
            observer = TruthObserver() if args.perception == "truth" else RgbdObserver()
            robot = create_robot("sim", case, seed=args.seed, time_model=config.robot_time,
                                 camera_noise=replace(config.sim_camera, model=args.camera))
            injector = Injector(parse_inject(args.inject), robot, args.seed, case.name) \
                if args.inject else None
            rec = RunRecorder(out / "runs" / case.name)
            t0 = time.monotonic()
            try:
                s = Episode(robot, case, settings, observer, rec, config.robot_time,
                            draw_steps=False, recovery=config.recovery,
                            injector=injector).run()
            finally:
                rec.close()
            ex = s.get("execution_error", {})
            pe = s.get("perception_error", {})
            measured, modelled = action_times(out / "runs" / case.name / "events.jsonl")
            row = {"case": case.name, "n_objects": case.n, "planner": args.planner,
                   "perception": args.perception, "replan": args.replan,
                   "solved": s["solved"], "actions": s["actions"],
                   "robot_time_s": round(s["robot_time_s"], 3),
                   "plan_time_s": round(s["plan_time_s"], 3),
                   "perception_time_s": round(s["perception_time_s"], 3),
                   "wall_s": round(time.monotonic() - t0, 2),
                   "exec_mean_mm": round(ex.get("mean_mm", math.nan), 3),
                   "exec_max_mm": round(ex.get("max_mm", math.nan), 3),
                   "exec_mean_deg": round(ex.get("mean_deg", math.nan), 3),
                   "exec_max_deg": round(ex.get("max_deg", math.nan), 3),
                   "camera": args.camera,
                   "action_time_s": round(measured, 3),
                   "model_action_time_s": round(modelled, 3),
                   "perc_mean_mm": round(pe.get("mean_mm", math.nan), 3),
                   "perc_max_mm": round(pe.get("max_mm", math.nan), 3),
                   "perc_mean_deg": round(pe.get("mean_deg", math.nan), 3),
                   "perc_max_deg": round(pe.get("max_deg", math.nan), 3),
                   "stop_reason": s["stop_reason"], "error": s.get("error", ""),
                   "attempts": s["attempts"], "faults": s["faults"]["count"],
                   "recovered": s["faults"]["recovered"],
                   "faults_by_kind": " ".join(f"{k}:{n}" for k, n in
                                              sorted(s["faults"]["by_kind"].items())),
                   "injected": s.get("injected", {}).get("count", 0),
                   "injected_detected": s.get("injected", {}).get("detected", 0)}
            writer.writerow(row)
            fh.flush()
            rows.append((row, s))
            print(f"[{k + 1}/{len(files)}] {case.name}: {s['stop_reason']}, {s['actions']} actions, "
                  f"robot {s['robot_time_s']:.1f} s, plan {s['plan_time_s']:.1f} s, "
                  f"wall {row['wall_s']:.0f} s", flush=True)
    solved = [r for r, _ in rows if r["solved"]]
    print(f"\n{len(solved)}/{len(rows)} solved ({100 * len(solved) / max(1, len(rows)):.1f} %)")
    if solved:
        print(f"mean actions (solved) {statistics.mean(r['actions'] for r in solved):.2f}; "
              f"mean robot time (solved) {statistics.mean(r['robot_time_s'] for r in solved):.1f} s; "
              f"median plan time {statistics.median(r['plan_time_s'] for r, _ in rows):.1f} s; "
              f"median perception time per run {statistics.median(r['perception_time_s'] for r, _ in rows):.2f} s")
    print_errors("landing error per run", [s["execution_error"] for _, s in rows
                                           if "execution_error" in s])
    timed = [r for r, _ in rows if r["model_action_time_s"] > 0]
    if timed:
        ratios = [r["action_time_s"] / r["model_action_time_s"] for r in timed]
        print(f"robot time of the actions / the robot-time model: per run mean {statistics.mean(ratios):.4f}, "
              f"min {min(ratios):.4f}, max {max(ratios):.4f}; all runs "
              f"{sum(r['action_time_s'] for r in timed) / sum(r['model_action_time_s'] for r in timed):.4f}")
    print_errors(f"perception error per run ({args.camera})",
                 [s["perception_error"] for _, s in rows if "perception_error" in s])


def print_errors(label: str, errors: list[dict]) -> None:
    """One line: the mean of the runs' mean errors and the worst, in mm and degrees."""
    if errors:
        print(f"{label}: mean of means {statistics.mean(e['mean_mm'] for e in errors):.2f} mm / "
              f"{statistics.mean(e['mean_deg'] for e in errors):.2f} deg; worst "
              f"{max(e['max_mm'] for e in errors):.2f} mm / {max(e['max_deg'] for e in errors):.2f} deg")


if __name__ == "__main__":
    main()
