"""``remp-app record --robot sim --case CASE --out FRAME_DIR``: capture one RGB-D frame.

Writes a ``remp-frame/1`` directory (:mod:`perception.frame_io`) plus ``case.yaml``; with
a backend that knows the truth (``sim``), the sidecar carries the true object poses.
Exit codes: 0 written, 2 bad input, 3 robot fault.
"""
from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from app.exit_codes import EXIT_OK


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``record`` on the CLI's subparsers."""
    p = subparsers.add_parser("record", help="capture an RGB-D frame (with ground truth in sim)")
    p.add_argument("--robot", default="sim", help="robot backend (default: sim)")
    p.add_argument("--case", required=True, help="case file or packaged case name")
    p.add_argument("--state", default="start", choices=("start", "goal"),
                   help="arrangement to put the objects in (sim only; default: start)")
    p.add_argument("--seed", type=int, default=0, help="backend seed (default 0)")
    p.add_argument("--out", required=True, help="frame directory to write")
    return p


def run(args: argparse.Namespace) -> int:
    """Capture and save one frame; returns the exit code. Raises RempError subclasses."""
    import numpy as np
    from rich.console import Console

    from perception.frame_io import CASE_FILE, GroundTruth, save_frame
    from planning.case_io import resolve_case, save_case
    from robot.registry import capture_arrangement

    case = resolve_case(args.case)
    poses = np.array(case.start if args.state == "start" else case.goal, dtype=float)
    out = Path(args.out)
    frame, truth = capture_arrangement(args.robot, case, poses, seed=args.seed)
    frame = dataclasses.replace(frame, name=out.name or frame.name)
    save_case(case, out / CASE_FILE)
    gt = None if truth is None else GroundTruth(names=case.names, poses=truth, case=CASE_FILE)
    save_frame(frame, out, ground_truth=gt)
    Console().print(f"wrote {out} ({frame.intrinsics.width}x{frame.intrinsics.height}, "
                    f"{'with' if gt else 'without'} ground truth, {args.state} of {case.name})")
    return EXIT_OK
