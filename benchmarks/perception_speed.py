"""Frame -> state time (and accuracy) of the perception pipeline on recorded frames.

Usage (from the repository root)::

    python benchmarks/perception_speed.py [--frames tests/data/frames] [--repeats 5]
                                          [--segmenter height] [--noise]

For every recorded ``remp-frame/1`` directory with ground truth (``tests/data/frames``,
made by ``tests/perception/record_frames.py``), loads the frame and its case once, then
times ``perceive(frame, case)`` + ``poses_for_case`` ``--repeats`` times after one
warm-up call (which also pays the one-off ``import open3d``). Prints, per frame, the
median time and the worst position (mm, per axis) and yaw (degrees, modulo symmetry)
errors against the ground truth, then the median and maximum time over all runs.
``--noise`` adds seeded depth noise (1.5 mm) and 5 % missing pixels first.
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", default=str(DEFAULT_FRAMES))
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--segmenter", default="height")
    ap.add_argument("--noise", action="store_true")
    args = ap.parse_args(argv)
    seg = create_segmenter(args.segmenter)
    all_times = []
    worst_pos, worst_yaw = 0.0, 0.0
    dirs = sorted(d for d in Path(args.frames).iterdir() if (d / "frame.json").is_file())
    for k, d in enumerate(dirs):
        gt = load_ground_truth(d)
        if gt is None or gt.case is None:
            continue
        frame, case = load_frame(d), load_case(gt.case)
        if args.noise:
            frame = add_depth_noise(frame, seed=100 + k)
        perceive(frame, case, segmenter=seg)                      # warm-up
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            state = poses_for_case(perceive(frame, case, segmenter=seg), case)
            times.append(time.perf_counter() - t0)
        pos, yaw = [], []
        for j, obj in enumerate(case.objects):
            same = equivalent_pose(state[j], obj.polygon, obj.symmetry, gt.poses[j, 2])
            pos.append(np.max(np.abs(same[:2] - gt.poses[j, :2])))
            yaw.append(np.degrees(yaw_error(state[j, 2], gt.poses[j, 2], obj.symmetry)))
        worst_pos, worst_yaw = max(worst_pos, max(pos)), max(worst_yaw, max(yaw))
        all_times += times
        print(f"{d.name:12s} {case.n} objects  median {statistics.median(times):.3f} s  "
              f"max error {max(pos) * 1000:.2f} mm / {max(yaw):.2f} deg  "
              f"(mean {np.mean(pos) * 1000:.2f} mm / {np.mean(yaw):.2f} deg)")
    print(f"frame -> state ({args.segmenter}{', noisy' if args.noise else ''}, "
          f"{len(all_times)} runs): median {statistics.median(all_times):.3f} s, "
          f"max {max(all_times):.3f} s; worst error {worst_pos * 1000:.2f} mm / "
          f"{worst_yaw:.2f} deg")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
