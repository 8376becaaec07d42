"""How long building a case from two frames takes (``remp-app cases from-frames``).

Usage (from the repository root)::

    python benchmarks/from_frames_speed.py [--pair START GOAL ...] [--sim CASE ...]
                                           [--repeats 5] [--cli]

Pairs: the recorded pair ``tests/data/frame_pairs/rearrange`` (848x480, simulator), the
real pair ``../shared/real-frames/uoc/000000`` / ``000001`` (640x480) when present, every
``--pair START GOAL`` given, and for every ``--sim`` case a fresh 848x480 capture of its
start and goal. Each pair is built once as a warm-up (the one-off ``import open3d`` and
the first allocations), then :func:`perception.case_builder.build_case` is timed
``--repeats`` times (wall clock and process CPU time). ``--cli`` also times the whole
command ``remp-app cases from-frames`` in a fresh process (interpreter start, imports,
frame files, the build and the written case), ``--repeats`` times.
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from perception.case_builder import build_case
from perception.frame_io import load_frame

ROOT = Path(__file__).resolve().parents[1]
RECORDED = ROOT / "tests" / "data" / "frame_pairs" / "rearrange"
REAL = ROOT.parent / "shared" / "real-frames" / "uoc"


def pairs(args) -> list[tuple[str, object, object, tuple[str, str] | None]]:
    """``(label, start frame, goal frame, (start path, goal path) or None)``."""
    out = [("recorded rearrange (848x480)", load_frame(RECORDED / "start"),
            load_frame(RECORDED / "goal"), (str(RECORDED / "start"), str(RECORDED / "goal")))]
    if (REAL / "000001-depth.png").is_file():
        out.append(("real uoc 000000->000001 (640x480)", load_frame(REAL / "000000"),
                    load_frame(REAL / "000001"), (str(REAL / "000000"), str(REAL / "000001"))))
    for a, b in zip(args.pair[::2], args.pair[1::2]):
        out.append((f"{a} -> {b}", load_frame(a), load_frame(b), (a, b)))
    if args.sim:
        from planning.case_io import resolve_case
        from robot.registry import capture_arrangement
        for spec in args.sim:
            case = resolve_case(spec)
            s, _ = capture_arrangement("sim", case, case.start)
            g, _ = capture_arrangement("sim", case, case.goal)
            out.append((f"sim {case.name} (848x480)", s, g, None))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pair", nargs=2, action="extend", default=[], metavar=("START", "GOAL"))
    ap.add_argument("--sim", nargs="*", default=None, metavar="CASE")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cli", action="store_true", help="also time the command in a new process")
    args = ap.parse_args(argv)
    for label, start, goal, paths in pairs(args):
        built = build_case(start, goal)
        wall, cpu = [], []
        for _ in range(args.repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            build_case(start, goal)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        print(f"{label}: {built.case.n} objects; build_case median {statistics.median(wall):.3f} s "
              f"(max {max(wall):.3f} s; CPU median {statistics.median(cpu):.3f} s)", flush=True)
        if args.cli and paths is not None:
            cli = []
            with tempfile.TemporaryDirectory() as tmp:
                for k in range(args.repeats):
                    t0 = time.perf_counter()
                    subprocess.run([sys.executable, "-m", "app.cli", "cases", "from-frames",
                                    paths[0], paths[1], "--out", f"{tmp}/c{k}.yaml"],
                                   check=True, capture_output=True)
                    cli.append(time.perf_counter() - t0)
            print(f"    remp-app cases from-frames (new process): median "
                  f"{statistics.median(cli):.2f} s, max {max(cli):.2f} s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
