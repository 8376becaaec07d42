"""Image-defined tasks measured in simulation: ``remp-app run --robot sim --shapes-from-image``
per case, beside the same run with the case's known shapes.

Usage::

    python benchmarks/shapes_from_image.py [CASES_OR_DIRS_OR_NAMES...] [--planner astar] [--budget S]
        [--workers 1] [--seed 0] [--no-known] [--limit N]
        [--generate N COUNT SEED [--families rect,L]] --out DIR

For every case: one run with ``--shapes-from-image`` (the case is built from the rendered
goal frame and the start frame; the planner and perception never read the case's
polygons, names or poses) and, unless ``--no-known``, one with the known shapes
(``--perception rgbd``, the default loop). Writes ``DIR/runs/<case>/{image,known}/`` (run
directories; ``DIR/cases/`` the cases run), ``DIR/results.csv`` (one row per case, flushed as each case ends) and
``DIR/summary.md``: completion and mean actions of both modes, the per-object IoU of the
built polygons against the true footprints (median, 10th percentile, minimum) and the
goal-pose errors of the built goals (median, 90th percentile, maximum; mm and degrees),
the ``off_pose`` faults the loop met on objects that the action before did not move,
and the true objects without a half-turn symmetry (the true outline overlaps itself
turned half round by less than 0.95) that ended turned by half a turn (more than 90
degrees from their literal goal yaw).

``--generate N COUNT SEED`` adds ``COUNT`` generated cases of ``N`` objects
(:func:`planning.generator.random_cases.generate_case`, case seeds as ``generate_cases``
derives them; a seed the generator cannot draw for is skipped), drawn from the shape
families ``--families`` only (default: all), saved under ``DIR/cases/``.
"""
from __future__ import annotations

import argparse
import csv
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from shapely import affinity
from shapely.geometry import Polygon

from app.bench.jobs import collect_cases
from app.cli import main as remp_app
from planning.case_io import save_case
from planning.generator.random_cases import GeneratorParams, case_seed, generate_case
from planning.generator.shapes import FAMILIES

#: The true outline overlaps itself turned half round by less than this: no half-turn
#: symmetry (the case builder's ``symmetry_iou``).
HALF_TURN_IOU = 0.95

FIELDS = ["case", "n_objects", "built_objects", "solved", "solved_exact_yaw", "actions",
          "known_solved",
          "known_actions", "median_iou", "min_iou", "median_goal_mm", "max_goal_mm",
          "median_goal_deg", "max_goal_deg", "build_s", "plan_time_s", "wall_s",
          "off_pose_unmoved", "half_turned", "stop_reason", "error"]


def _half_turn_iou(polygon) -> float:
    p = Polygon(polygon)
    r = affinity.rotate(p, 180.0, origin=p.centroid)
    return float(p.intersection(r).area / p.union(r).area)


def _generate(n: int, count: int, seed: int, params: GeneratorParams) -> list:
    """``count`` generated cases of ``n`` objects, named ``gen_<n>_s<seed>_<k>`` as
    :func:`planning.generator.random_cases.generate_cases` names them; a case seed ``k``
    for which the generator draws no footprint (a family that the suction rules leave
    no room in) is skipped and the next one taken."""
    out, k = [], 0
    while len(out) < count and k < 10 * count + 10:
        try:
            out.append(generate_case(n, case_seed(seed, k), name=f"gen_{n}_s{seed}_{k:03d}",
                                     params=params))
        except RuntimeError as exc:
            print(f"case seed {k} skipped: {exc}", flush=True)
        k += 1
    return out


def off_pose_unmoved(run_dir: Path) -> list[str]:
    """``off_pose`` faults on objects the action before did not move: ``["obj3 (after
    action 2)", ...]`` from the run's ``events.jsonl``."""
    events = run_dir / "events.jsonl"
    if not events.exists():
        return []
    out, moved = [], None
    for line in events.read_text().splitlines():
        e = json.loads(line)
        if e.get("event") == "action_finished":
            moved = (e.get("object"), e.get("index"))
        elif e.get("event") == "fault" and e.get("kind") == "off_pose":
            for name in e.get("objects") or {}:
                if moved is None or name != moved[0]:
                    out.append(f"{name} (after action {None if moved is None else moved[1]})")
    return out


def half_turned(case, summary: dict) -> list[str]:
    """True objects of ``case`` without a half-turn symmetry that ended at their goal
    position (within the case's tolerance per axis) but more than 90 degrees from their
    literal goal yaw (``final_errors``' ``dx``, ``dy``, ``dyaw_exact_deg``)."""
    errors = summary.get("final_errors") or {}
    out = []
    tol = case.tolerance.position
    for obj in case.objects:
        e = errors.get(obj.name)
        if e is None or "dyaw_exact_deg" not in e:
            continue
        at_goal = abs(e.get("dx", 1.0)) <= tol and abs(e.get("dy", 1.0)) <= tol
        if at_goal and abs(e["dyaw_exact_deg"]) > 90.0 \
                and _half_turn_iou(obj.polygon) < HALF_TURN_IOU:
            out.append(f"{obj.name} ({e['dyaw_exact_deg']:.0f} deg)")
    return out


def _run(case: Path, out: Path, extra: list[str], planner_args: list[str]) -> dict:
    code = remp_app(["run", "--robot", "sim", "--case", str(case), "--out", str(out),
                     "--no-images", *planner_args, *extra])
    path = out / "summary.json"
    if not path.exists():
        return {"solved": False, "actions": 0, "stop_reason": f"exit {code}",
                "error": _last_error(out)}
    return json.loads(path.read_text())


def _last_error(run_dir: Path) -> str:
    events = run_dir / "events.jsonl"
    if not events.exists():
        return "no run directory"
    errors = [json.loads(line) for line in events.read_text().splitlines()
              if '"error"' in line]
    return errors[-1].get("message", "") if errors else ""


def _built_objects(run_dir: Path) -> int:
    events = run_dir / "events.jsonl"
    if not events.exists():
        return 0
    for line in events.read_text().splitlines():
        e = json.loads(line)
        if e.get("event") == "case_built":
            return int(e["objects"])
    return 0


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*")
    ap.add_argument("--generate", nargs=3, type=int, metavar=("N", "COUNT", "SEED"),
                    help="also COUNT generated cases of N objects")
    ap.add_argument("--families", default=None,
                    help="with --generate: comma-separated shape families (default: all)")
    ap.add_argument("--planner", default="astar")
    ap.add_argument("--budget", type=float, default=None)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-known", action="store_true", help="skip the known-shape runs")
    ap.add_argument("--limit", type=int, default=None, help="only the first N cases")
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    planner_args = ["--planner", args.planner, "--workers", str(args.workers),
                    "--seed", str(args.seed)]
    if args.budget is not None:
        planner_args += ["--budget", str(args.budget)]
    cases = collect_cases(args.cases) if args.cases else []
    if args.generate:
        params = GeneratorParams()
        if args.families:
            chosen = args.families.split(",")
            unknown = sorted(set(chosen) - set(FAMILIES))
            if unknown:
                ap.error(f"--families: unknown {', '.join(unknown)} (families: "
                         f"{', '.join(FAMILIES)})")
            params = GeneratorParams(family_weights=tuple(1.0 if f in chosen else 0.0
                                                          for f in FAMILIES))
        cases += _generate(*args.generate, params)
    if not cases:
        ap.error("no cases: give case files, directories or names, or --generate")
    cases = cases[: args.limit]
    rows, ious, goal_mm, goal_deg = [], [], [], []
    with open(out / "results.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=FIELDS)
        writer.writeheader()
        for k, case in enumerate(cases):
            path = save_case(case, out / "cases" / f"{case.name}.yaml")
            t0 = time.monotonic()
            image_dir = out / "runs" / case.name / "image"
            s = _run(path, image_dir, ["--shapes-from-image"], planner_args)
            wall = time.monotonic() - t0
            known = {} if args.no_known else _run(path, out / "runs" / case.name / "known", [],
                                                  planner_args)
            shapes = s.get("shapes") or {}
            i = [v["start_iou"] for v in shapes.values()]
            m = [v["goal_error_mm"] for v in shapes.values()]
            d = [v["goal_error_deg"] for v in shapes.values()]
            ious += i
            goal_mm += m
            goal_deg += d
            built_s = None
            for line in (image_dir / "events.jsonl").read_text().splitlines() \
                    if (image_dir / "events.jsonl").exists() else []:
                e = json.loads(line)
                if e.get("event") == "case_built":
                    built_s = e.get("build_s")
            row = {"case": case.name, "n_objects": case.n,
                   "built_objects": _built_objects(image_dir),
                   "solved": bool(s.get("solved")),
                   "solved_exact_yaw": s.get("solved_exact_yaw", ""),
                   "actions": s.get("actions", 0),
                   "known_solved": known.get("solved", ""), "known_actions": known.get("actions", ""),
                   "median_iou": round(float(np.median(i)), 4) if i else "",
                   "min_iou": round(float(np.min(i)), 4) if i else "",
                   "median_goal_mm": round(float(np.median(m)), 2) if m else "",
                   "max_goal_mm": round(float(np.max(m)), 2) if m else "",
                   "median_goal_deg": round(float(np.median(d)), 2) if d else "",
                   "max_goal_deg": round(float(np.max(d)), 2) if d else "",
                   "build_s": round(built_s, 3) if built_s is not None else "",
                   "plan_time_s": round(s.get("plan_time_s", 0.0), 2),
                   "wall_s": round(wall, 1),
                   "off_pose_unmoved": "; ".join(off_pose_unmoved(image_dir)),
                   "half_turned": "; ".join(half_turned(case, s)),
                   "stop_reason": s.get("stop_reason", ""),
                   "error": s.get("error", "")}
            writer.writerow(row)
            fh.flush()
            rows.append(row)
            verdict = "solved" if row["solved"] else f"NOT solved ({row['stop_reason']})"
            print(f"[{k + 1}/{len(cases)}] {case.name}: image {verdict} "
                  f"{row['actions']} actions (known: {row['known_actions']}), IoU median "
                  f"{row['median_iou']}, goal {row['median_goal_mm']} mm / "
                  f"{row['median_goal_deg']} deg, {wall:.0f} s"
                  + (f", off_pose on unmoved: {row['off_pose_unmoved']}" if row["off_pose_unmoved"] else "")
                  + (f", turned half round: {row['half_turned']}" if row["half_turned"] else ""),
                  flush=True)
    command = " ".join(["python", "benchmarks/shapes_from_image.py",
                        *(sys.argv[1:] if argv is None else argv)])
    text = summarise(rows, ious, goal_mm, goal_deg, command)
    (out / "summary.md").write_text(text)
    print("\n" + text)


def _pct(values, q):
    return float(np.percentile(values, q)) if values else float("nan")


def summarise(rows: list[dict], ious, goal_mm, goal_deg, command: str) -> str:
    """The markdown summary of :func:`main`'s rows."""
    n = len(rows)
    solved = [r for r in rows if r["solved"]]
    known = [r for r in rows if r["known_solved"] is True]
    both = [r for r in rows if r["solved"] and r["known_solved"] is True]
    ran_known = any(r["known_solved"] != "" for r in rows)
    exact = [r for r in rows if r["solved_exact_yaw"] is True]
    lines = [f"# --shapes-from-image on {n} cases", "", f"`{command}`", "",
             "| | image-defined | known shapes |", "|---|---|---|",
             f"| solved | {len(solved)}/{n} | {f'{len(known)}/{n}' if ran_known else '-'} |",
             f"| solved, yaw also exact where the camera cannot tell (the case's literal goal "
             f"test) | {len(exact)}/{n} | - |"]
    if solved:
        lines.append(f"| mean actions (solved) | {statistics.mean(r['actions'] for r in solved):.2f} | "
                     + (f"{statistics.mean(r['known_actions'] for r in known):.2f} |" if known else "- |"))
    if both:
        lines.append(f"| mean actions (both solved, {len(both)} cases) | "
                     f"{statistics.mean(r['actions'] for r in both):.2f} | "
                     f"{statistics.mean(r['known_actions'] for r in both):.2f} |")
    lines += ["", f"Per object ({len(ious)}): built polygon IoU against the true footprint "
              f"median {_pct(ious, 50):.3f}, p10 {_pct(ious, 10):.3f}, min "
              f"{min(ious) if ious else float('nan'):.3f}; goal-pose error median "
              f"{_pct(goal_mm, 50):.2f} mm / {_pct(goal_deg, 50):.2f} deg, p90 "
              f"{_pct(goal_mm, 90):.2f} mm / {_pct(goal_deg, 90):.2f} deg, max "
              f"{max(goal_mm) if goal_mm else float('nan'):.2f} mm / "
              f"{max(goal_deg) if goal_deg else float('nan'):.2f} deg.", ""]
    unmoved = [r for r in rows if r["off_pose_unmoved"]]
    turned = [r for r in rows if r["half_turned"]]
    lines.append(f"`off_pose` faults on objects the action before did not move: "
                 f"{sum(len(r['off_pose_unmoved'].split('; ')) for r in unmoved)}"
                 + (" (" + "; ".join(f"{r['case']}: {r['off_pose_unmoved']}" for r in unmoved)
                    + ")" if unmoved else "") + ".")
    lines.append(f"Objects without a half-turn symmetry (true outline under {HALF_TURN_IOU}) "
                 f"left turned by half a turn: "
                 f"{sum(len(r['half_turned'].split('; ')) for r in turned)}"
                 + (" (" + "; ".join(f"{r['case']}: {r['half_turned']}" for r in turned)
                    + ")" if turned else "") + ".")
    lines.append("")
    failed = [r for r in rows if not r["solved"]]
    if failed:
        lines.append("Not solved: " + "; ".join(f"{r['case']} ({r['stop_reason']}: "
                                                f"{r['error'][:120]})" for r in failed))
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    main()
