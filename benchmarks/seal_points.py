"""Seal points on narrow and off-centre objects, end to end: ``remp-app run --robot sim``.

Usage::

    python benchmarks/seal_points.py [--widths 20 25 30 43] [--seeds 0 1 2 3 4]
        [--perception rgbd] [--paper CASE ...] [--config CELL.yaml] --out DIR

For each arm width ``w`` (mm) a case is written to ``DIR/cases/l<w>.yaml``: a push-only
L of two arms ``w`` wide (80 mm long; 90.2 mm for the 43 mm L, whose centroid then lies
6 mm from its inner edges' lines), its frame's origin at the area centroid, dragged
15 cm and turned by 0.7 rad, beside a small box that is picked and placed. Each case (and
each ``--paper`` case, resolved as ``remp-app run --case`` does) is run once per seed
with the 16 mm cup's defaults; per run: the exit code (2: refused before planning),
solved, actions, ``suction_miss`` faults, the lessons learned (``recovery`` events with
``learned``), the seal points of the L's actions (mm, object frame) and the landing
error. ``--config`` passes a configuration to every run (``suction.seal_tolerance_m: 0``
puts the first seal at the edge of enough, so that the lessons of
:mod:`app.run.lessons` show). Prints one line per run and a summary per case.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import shapely
import yaml


def l_polygon(w: float, a: float) -> list[list[float]]:
    """An L of arms ``w`` wide and ``a`` long (m), origin at its area centroid."""
    v = np.array([[0, 0], [a, 0], [a, w], [w, w], [w, a], [0, a]], dtype=float)
    c = shapely.Polygon(v).centroid
    return (v - [c.x, c.y]).round(6).tolist()


def write_l_case(path: Path, width_mm: float) -> Path:
    w = width_mm / 1000.0
    a = 0.0902 if width_mm >= 43 else 0.08
    case = {"format": "remp-case/1", "name": path.stem,
            "workspace": {"x": [-0.36, 0.42], "y": [-0.76, -0.24]},
            "objects": [{"name": "ell", "primitives": ["push"], "polygon": l_polygon(w, a),
                         "height": 0.05, "start": [0.0, -0.45, 0.3],
                         "goal": [0.15, -0.55, -0.4]},
                        {"name": "box", "primitives": ["pick_place"],
                         "polygon": [[-0.03, -0.02], [0.03, -0.02], [0.03, 0.02], [-0.03, 0.02]],
                         "height": 0.04, "start": [-0.2, -0.6, 0.0],
                         "goal": [-0.15, -0.4, 0.5]}]}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(case, sort_keys=False))
    return path


def run_one(case: str, seed: int, perception: str, out: Path, config: Path | None) -> dict:
    extra = ["--config", str(config)] if config is not None else []
    proc = subprocess.run([sys.executable, "-m", "app.cli", "run", "--robot", "sim",
                           "--case", case, "--seed", str(seed), "--perception", perception,
                           "--no-images", "--out", str(out), *extra],
                          capture_output=True, text=True)
    row = {"case": Path(case).stem, "seed": seed, "exit": proc.returncode}
    if not (out / "summary.json").exists():
        row["error"] = proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else ""
        return row
    summary = json.loads((out / "summary.json").read_text())
    events = [json.loads(x) for x in (out / "events.jsonl").read_text().splitlines()]
    row.update(solved=summary["solved"], actions=summary["actions"],
               misses=summary["faults"]["by_kind"].get("suction_miss", 0),
               lessons=sum(1 for e in events if e["event"] == "recovery" and "learned" in e),
               seal_points=[[round(1000 * v, 1) for v in e["seal_point"]] for e in events
                            if e["event"] == "action_started" and "seal_point" in e
                            and e["object"] == "ell"],
               landing_max_mm=summary.get("execution_error", {}).get("max_mm"))
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--widths", type=float, nargs="*", default=[20, 25, 30, 43])
    ap.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2, 3, 4])
    ap.add_argument("--perception", default="rgbd", choices=("rgbd", "truth"))
    ap.add_argument("--paper", nargs="*", default=[])
    ap.add_argument("--config", type=Path, default=None)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    cases = [str(write_l_case(args.out / "cases" / f"l{w:g}.yaml", w)) for w in args.widths]
    cases += list(args.paper)
    rows = []
    with open(args.out / "results.jsonl", "w") as log:
        for case in cases:
            for seed in args.seeds:
                row = run_one(case, seed, args.perception,
                              args.out / "runs" / f"{Path(case).stem}_s{seed}", args.config)
                rows.append(row)
                log.write(json.dumps(row) + "\n")
                log.flush()
                print(json.dumps(row), flush=True)
    for case in cases:
        mine = [r for r in rows if r["case"] == Path(case).stem]
        refused = sum(1 for r in mine if r["exit"] == 2)
        solved = sum(1 for r in mine if r.get("solved"))
        print(f"{Path(case).stem}: {len(mine)} runs, {solved} solved, {refused} refused "
              f"before planning, {sum(r.get('misses', 0) for r in mine)} suction misses, "
              f"{sum(r.get('lessons', 0) for r in mine)} lessons")
    return 0


if __name__ == "__main__":
    sys.exit(main())
