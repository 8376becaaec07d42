"""``remp-app record --robot sim|ur5e|ur5e-loopback [--case CASE] --out FRAME_DIR``:
capture one RGB-D frame from the observe pose.

Writes a ``remp-frame/1`` directory (:mod:`perception.frame_io`). On a simulated cell
(``sim``, ``ur5e-loopback``) the case says what the table holds (default ``demo``,
arranged at ``--state``), ``case.yaml`` is written beside the frame and the sidecar
carries the true object poses. On the real cell (``ur5e``) the objects are whatever the
user arranged: no case (the observe pose follows the configuration's ``cell.workspace``).
This is how the goal of an image-defined task is recorded: arrange the goal, record it,
scatter the objects, ``remp-app run --robot ur5e --goal-frame FRAME_DIR``.
Exit codes: 0 written, 2 bad input, 3 robot fault.
"""
from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np
from rich.console import Console

from app.cell_check import check_real_cell, checked_case
from app.commands.common_options import (add_bring_up_options, add_camera_option, add_config_option,
                                         add_host_option, add_out_option, add_robot_option,
                                         add_seed_option)
from app.config import given_keys
from app.exit_codes import EXIT_OK
from app.options import backend_options, check_confirmation, config_from
from app.run.image_task import cell_case
from perception.frame_io import CASE_FILE, GroundTruth, save_frame
from planning.case_io import resolve_case, save_case
from planning.errors import BadInputError
from robot.registry import capture_arrangement, create_robot


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``record`` on the CLI's subparsers."""
    p = subparsers.add_parser("record", help="capture an RGB-D frame (with ground truth in sim)")
    add_robot_option(p)
    p.add_argument("--case", default=None,
                   help="simulated cells: case file or packaged case name (default: demo); "
                   "not on ur5e")
    p.add_argument("--state", default="start", choices=("start", "goal"),
                   help="arrangement to put the objects in (simulated cells; default: start)")
    add_seed_option(p, "backend seed (default 0)")
    add_config_option(p, "ur5e: the controller's address, the cell's workspace")
    add_out_option(p, "frame directory to write", required=True)
    add_host_option(p)
    add_camera_option(p)
    add_bring_up_options(p)
    return p


def cmd_record(args: argparse.Namespace) -> int:
    """Capture and save one frame; returns the exit code. Raises RempError subclasses."""
    config = config_from(args)
    camera = backend_options(args, config)  # --camera on the real cell: exit 2 here
    # the real cell's address and workspace: exit 2 before any socket is opened
    check_real_cell(args.robot, config, given_keys(args.config))
    check_confirmation(args)
    out = Path(args.out)
    console = Console()
    if args.robot == "ur5e":
        if args.case is not None or args.state != "start":
            raise BadInputError("the real cell records what is on the table: no --case or "
                                "--state", field="--case" if args.case else "--state")
        robot = create_robot("ur5e", checked_case(cell_case(config.cell.workspace), "ur5e", config),
                             time_model=config.robot_time, config=config, **camera)
        try:
            robot.connect()
            robot.home()
            frame = robot.capture()
        finally:
            robot.close()
        frame = dataclasses.replace(frame, name=out.name or frame.name)
        save_frame(frame, out)
        console.print(f"wrote {out} ({frame.intrinsics.width}x{frame.intrinsics.height}, "
                      f"from the real cell)")
        return EXIT_OK
    case = checked_case(resolve_case(args.case or "demo"), args.robot, config, args.case)
    poses = np.array(case.start if args.state == "start" else case.goal, dtype=float)
    frame, truth = capture_arrangement(args.robot, case, poses, seed=args.seed,
                                       time_model=config.robot_time, config=config, **camera)
    frame = dataclasses.replace(frame, name=out.name or frame.name)
    save_case(case, out / CASE_FILE)
    gt = None if truth is None else GroundTruth(names=case.names, poses=truth, case=CASE_FILE)
    save_frame(frame, out, ground_truth=gt)
    console.print(f"wrote {out} ({frame.intrinsics.width}x{frame.intrinsics.height}, "
                  f"{'with' if gt else 'without'} ground truth, {args.state} of {case.name})")
    return EXIT_OK
