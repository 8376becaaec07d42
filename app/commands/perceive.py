"""``remp-app perceive FRAME_DIR``: run the perception pipeline on a recorded frame.

Exit codes: 0 every case object found (or, without ``--case``, the pipeline ran),
1 not all objects found (missing, extra, or off the workspace; also no table plane),
2 bad input (unreadable frame, unknown case or segmenter).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from rich.console import Console

from app.commands.common_options import add_json_option, add_out_option, add_segmenter_option
from app.exit_codes import EXIT_NOT_SOLVED, EXIT_OK
from perception.config import PerceptionConfig
from perception.frame_io import load_frame, load_ground_truth
from perception.image_labels import image_labels, save_labels
from perception.overlay import save_overlay
from perception.pipeline import perceive
from perception.pose_fit import equivalent_pose
from perception.segmenters import create_segmenter
from planning.case import yaw_error
from planning.case_io import resolve_case


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``perceive`` on the CLI's subparsers."""
    p = subparsers.add_parser("perceive", help="find the objects in a recorded RGB-D frame")
    p.add_argument("frame_dir", metavar="FRAME_DIR", help="a remp-frame/1 directory")
    p.add_argument("--case", default=None,
                   help="case file or packaged name: name the objects and fit their poses")
    add_segmenter_option(p, "mask source (default: footprint; sam needs the 'sam' extra)")
    p.add_argument("--sam-checkpoint", default=None,
                   help="your own SAM or MobileSAM checkpoint (.pth); default: MobileSAM's "
                   "installed weights (verified by SHA-256)")
    p.add_argument("--sam-model", default=None,
                   help="SAM model type: vit_t (MobileSAM, the default, its weights installed "
                   "by the sam extra), vit_b, vit_l or vit_h (with --sam-checkpoint)")
    add_json_option(p, "write remp-scene/1 JSON here")
    p.add_argument("--labels", default=None, metavar="LABELS.png",
                   help="write a 16-bit label image aligned with the colour image: 0 for "
                   "nothing, k for the k-th object of the scene JSON (objects, then unmatched)")
    add_out_option(p, "write an overlay picture (PNG) here")
    return p


def cmd_perceive(args: argparse.Namespace) -> int:
    """Run ``perceive``; returns the exit code. Raises RempError subclasses on failure."""
    frame = load_frame(args.frame_dir)
    case = resolve_case(args.case) if args.case else None
    options = {}
    if args.segmenter == "sam":
        options = {"checkpoint": args.sam_checkpoint, "model_type": args.sam_model}
    segmenter = create_segmenter(args.segmenter, config=PerceptionConfig(), **options)
    result = perceive(frame, case, segmenter=segmenter, strict=False)
    console = Console()
    truth = _truth(load_ground_truth(args.frame_dir), case)
    print(f"{frame.name}: {len(result.objects)} objects ({result.segmenter}, "
          f"{result.time_s:.2f} s)")
    if result.reference_frame != "robot_base":
        print("  no camera pose: poses in the table frame (z up from the table, origin "
              "where the optical axis meets it)")
    for o in result.objects:
        line = (f"  {o.name:14s} x {o.pose[0]:+.4f}  y {o.pose[1]:+.4f}  yaw "
                f"{o.pose[2] * 57.29578:+7.2f} deg  h {o.height:.3f}  score {o.score:.2f}")
        if o.name in truth:
            line += _error_text(o, truth[o.name], case)
        print(line)
    for o in result.unmatched:
        console.print(f"  unmatched {o.name} at ({o.pose[0]:+.4f}, {o.pose[1]:+.4f})")
    for name in result.missing:
        console.print(f"  missing {name}")
    for name in result.off_workspace:
        console.print(f"  off the workspace: {name}")
    if args.json_out:
        path = Path(args.json_out)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(result.to_dict(), indent=1) + "\n")
        console.print(f"wrote {path}")
    if args.labels:
        console.print(f"wrote {save_labels(image_labels(result), args.labels)}")
    if args.out:
        console.print(f"wrote {save_overlay(result, args.out, case)}")
    if case is not None and not result.complete:
        return EXIT_NOT_SOLVED  # not every object found
    return EXIT_OK


def _truth(gt, case) -> dict:
    if gt is None or case is None:
        return {}
    return {n: p for n, p in zip(gt.names, gt.poses) if n in case.names}


def _error_text(o, true_pose, case) -> str:
    spec = case.objects[case.index(o.name)]
    same = equivalent_pose(o.pose, spec.polygon, spec.symmetry, true_pose[2])
    d = (same[:2] - true_pose[:2]) * 1000
    dyaw = np.degrees(yaw_error(o.pose[2], true_pose[2], spec.symmetry))
    return f"  (truth: {d[0]:+.1f}, {d[1]:+.1f} mm, {dyaw:.1f} deg)"
