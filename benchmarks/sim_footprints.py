"""Footprints without a case on simulator frames: counts and outline IoU.

Usage (from the repository root)::

    python benchmarks/sim_footprints.py [CASES_OR_NAMES ...] [--mixed 6,8 --count 4]

For every case (default: the packaged ``demo`` and ``gen_8_a``, five of the paper's cases
when ``../shared/cases/paper`` is present, and the mixed-model cases that
``remp-app cases generate --objects N --count 4 --seed 0 --models mixed`` writes for N = 6
and 8), the simulator renders the start and the goal arrangement; each frame is
perceived without the case (the footprint segmenter, the workspace as the render's
bounds), each footprint turned into an outline (:func:`perception.shape_model.estimate_shape`),
and the outline compared with the best-overlapping true footprint. Prints the frames whose
object count is wrong or whose worst IoU is under 0.85, then the number of such frames
and the IoU median, 10th percentile and minimum over all objects.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from app.run.truth_link import footprint_iou
from perception.pipeline import perceive
from perception.shape_model import estimate_shape
from planning.case_io import resolve_case
from planning.generator.random_cases import GeneratorParams, generate_cases

PAPER = Path(__file__).resolve().parents[2] / "shared" / "cases" / "paper"
PAPER_SAMPLE = ("real_case_5_1", "real_case_7_2", "real_case_8_3", "case_6_3", "case_8_4")


def default_cases(mixed: list[int], count: int) -> list:
    cases = [resolve_case("demo"), resolve_case("gen_8_a")]
    if PAPER.is_dir():
        cases += [resolve_case(str(PAPER / f"{name}.txt")) for name in PAPER_SAMPLE]
    for n in mixed:
        cases += generate_cases(n, count, 0, params=GeneratorParams(models="mixed"))
    return cases


def main(argv=None) -> int:
    from robot.registry import capture_arrangement

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*")
    ap.add_argument("--mixed", default="6,8", help="object counts of mixed-model cases")
    ap.add_argument("--count", type=int, default=4, help="mixed-model cases per count")
    args = ap.parse_args(argv)
    mixed = [int(v) for v in args.mixed.split(",") if v.strip()]
    cases = [resolve_case(c) for c in args.cases] or default_cases(mixed, args.count)
    ious, bad, frames = [], 0, 0
    for case in cases:
        for which, poses in (("start", case.start), ("goal", case.goal)):
            frame, truth = capture_arrangement("sim", case, poses)
            result = perceive(frame, None, strict=False, workspace=case.workspace.bounds)
            frame_ious = []
            for o in result.objects:
                shape = estimate_shape(o.mask, result.heightmap)
                frame_ious.append(max(footprint_iou(shape.polygon, shape.pose, t.polygon, p)
                                      for t, p in zip(case.objects, truth)))
            frames += 1
            wrong = len(result.objects) != case.n
            bad += wrong
            ious += frame_ious
            if wrong or min(frame_ious, default=0.0) < 0.85:
                print(f"{case.name} {which}: {len(result.objects)}/{case.n} objects, worst IoU "
                      f"{min(frame_ious, default=0.0):.3f}", flush=True)
    print(f"{frames} frames, {len(ious)} objects: {bad} frames with a wrong count; IoU median "
          f"{np.median(ious):.4f}, p10 {np.percentile(ious, 10):.4f}, min {min(ious):.3f}")
    return 0 if bad == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
