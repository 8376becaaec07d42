"""Frame -> state time (and accuracy) of the perception pipeline.

Usage (from the repository root)::

    python benchmarks/perception_speed.py [--frames tests/data/frames] [--repeats 5]
                                          [--segmenter height] [--noise]
    python benchmarks/perception_speed.py --sim CASE_OR_DIR ... [--repeats 1]

Default: every recorded ``remp-frame/1`` directory with ground truth under ``--frames``
(``tests/data/frames``, made by ``tests/perception/record_frames.py``). ``--sim`` instead
captures fresh frames with the PyBullet mirror (``robot.sim.backend.SimRobot``), one with
the objects at the case's start and one at its goal, for every case file given (``.yaml``
or the paper's ``.txt``; directories are searched for both); perception gets that state as
its ``reference`` (what a run loop knows from its previous step; ``--no-reference``
leaves perception with the case's start, which is all it has for a first observation).

Each frame is perceived once as a warm-up (which also pays the one-off ``import open3d``),
then ``perceive(frame, case)`` + ``poses_for_case`` are timed ``--repeats`` times (wall
clock, and the process's CPU time, which shows what other load on a shared machine did to
the wall clock). Printed:
per frame the median time and the worst position (mm, per axis) and yaw (degrees, modulo
the object's symmetry) errors against the ground truth, then the median and maximum time
over all runs and the worst errors. ``--noise`` adds seeded depth noise (1.5 mm) and 5 %
missing pixels first.
"""
from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from perception.depth_noise import add_depth_noise
from perception.frame_io import load_frame, load_ground_truth
from perception.pipeline import perceive, poses_for_case
from perception.pose_fit import equivalent_pose
from perception.segmenters import create_segmenter
from planning.case import yaw_error
from planning.case_io import load_case

DEFAULT_FRAMES = Path(__file__).resolve().parents[1] / "tests" / "data" / "frames"


def recorded(frames_dir: Path):
    """Yield ``(label, frame, case, truth (n, 3), reference or None)`` of recorded frames."""
    for d in sorted(p for p in frames_dir.iterdir() if (p / "frame.json").is_file()):
        gt = load_ground_truth(d)
        if gt is not None and gt.case is not None:
            yield d.name, load_frame(d), load_case(gt.case), gt.poses, None


def simulated(specs: list[str]):
    """Yield the same for fresh sim captures at each case's start and goal."""
    from robot.registry import capture_arrangement

    files = []
    for s in specs:
        p = Path(s)
        files += sorted(p.glob("*.yaml")) + sorted(p.glob("*.txt")) if p.is_dir() else [p]
    for f in files:
        case = load_case(f)
        for which, poses in (("start", case.start), ("goal", case.goal)):
            frame, truth = capture_arrangement("sim", case, poses)
            yield f"{case.name}:{which}", frame, case, truth, poses


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", default=str(DEFAULT_FRAMES))
    ap.add_argument("--sim", nargs="+", default=None, metavar="CASE_OR_DIR")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--segmenter", default="footprint")
    ap.add_argument("--noise", action="store_true")
    ap.add_argument("--no-reference", action="store_true",
                    help="do not give perception the state the objects were put in")
    args = ap.parse_args(argv)
    seg = create_segmenter(args.segmenter)
    all_times, cpu_times = [], []
    worst_pos, worst_yaw, n_frames, n_objects, n_incomplete = 0.0, 0.0, 0, 0, 0
    source = simulated(args.sim) if args.sim else recorded(Path(args.frames))
    for k, (label, frame, case, truth, reference) in enumerate(source):
        if args.no_reference:
            reference = None
        if args.noise:
            frame = add_depth_noise(frame, seed=100 + k)
        result = perceive(frame, case, segmenter=seg, strict=False, reference=reference)
        if not result.complete:
            n_incomplete += 1
            print(f"{label:24s} INCOMPLETE: missing {result.missing}, "
                  f"{len(result.unmatched)} unmatched, off workspace {result.off_workspace}")
            continue
        times = []
        for _ in range(args.repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            state = poses_for_case(perceive(frame, case, segmenter=seg, reference=reference),
                                   case)
            times.append(time.perf_counter() - t0)
            cpu_times.append(time.process_time() - c0)
        pos, yaw = [], []
        for j, obj in enumerate(case.objects):
            same = equivalent_pose(state[j], obj.polygon, obj.symmetry, truth[j, 2])
            pos.append(np.max(np.abs(same[:2] - truth[j, :2])))
            yaw.append(np.degrees(yaw_error(state[j, 2], truth[j, 2], obj.symmetry)))
        worst_pos, worst_yaw = max(worst_pos, max(pos)), max(worst_yaw, max(yaw))
        all_times += times
        n_frames += 1
        n_objects += case.n
        print(f"{label:24s} {case.n:2d} objects  median {statistics.median(times):.3f} s  "
              f"max error {max(pos) * 1000:.2f} mm / {max(yaw):.2f} deg  "
              f"(mean {np.mean(pos) * 1000:.2f} mm / {np.mean(yaw):.2f} deg)", flush=True)
    if not all_times:
        print("no frame perceived completely")
        return 1
    print(f"frame -> state ({args.segmenter}{', noisy' if args.noise else ''}): "
          f"{n_frames} frames, {n_objects} objects, {n_incomplete} incomplete; "
          f"{len(all_times)} timed runs: median {statistics.median(all_times):.3f} s, "
          f"max {max(all_times):.3f} s (process CPU time: median "
          f"{statistics.median(cpu_times):.3f} s, max {max(cpu_times):.3f} s); worst error {worst_pos * 1000:.2f} mm / "
          f"{worst_yaw:.2f} deg")
    return 0 if n_incomplete == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
