"""``remp-app calibrate --robot sim``: eye-in-hand calibration of the wrist camera.

Lays a ChArUco board (:class:`calibration.charuco.CharucoTarget` defaults: 7 x 5 squares
of 40 mm, 30 mm markers, DICT_5X5_100) on the table at ``--board-centre``, drives the arm
through ``--views`` planned views (:mod:`calibration.poses`), detects the board in every
frame and solves for the camera mount (:mod:`calibration.hand_eye`). Writes a
``remp-calibration/1`` YAML: the mount ``T_flange_camera`` (4 x 4, metres), the solver,
the views used and rejected with their reasons, the board spread (the check without
ground truth) and, in simulation, the error against the true mount.

Exit codes: 0 calibrated, 1 too few usable views, 2 bad input, 3 robot fault. Only the
simulated cell for now (``--robot ur5e`` needs the RealSense camera source).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import yaml
from rich.console import Console

from app.cell_check import checked_case
from app.commands.common_options import (add_config_option, add_out_option, add_robot_option,
                                         add_seed_option)
from app.exit_codes import EXIT_OK
from app.options import config_from
from calibration.charuco import CharucoTarget
from calibration.hand_eye import pose_error
from calibration.poses import board_on_table
from calibration.procedure import CALIBRATION_FORMAT, run_calibration
from planning.arm.mounts import T_flange_camera, T_flange_tool
from planning.case import Case, Workspace
from planning.cell_layout import workspace_centre
from planning.errors import BadInputError


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``calibrate`` on the CLI's subparsers."""
    p = subparsers.add_parser("calibrate", help="eye-in-hand calibration of the wrist camera")
    add_robot_option(p, "robot backend (default: sim; only sim yet)")
    p.add_argument("--views", type=int, default=15, help="planned views (default 15)")
    add_seed_option(p, "seed of the view planner (default 0)")
    p.add_argument("--board-centre", type=float, nargs=2, metavar=("X", "Y"), default=None,
                   help="where the board lies (m, base frame; default: the centre of the "
                   "configured cell.workspace)")
    add_config_option(p, "its cell section")
    add_out_option(p, "YAML file to write", default="calibration.yaml")
    return p


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Calibrate and write the result; returns the exit code. Raises RempError subclasses."""
    from robot.sim.backend import SimRobot  # the simulator: only when calibrating

    if args.robot != "sim":
        raise BadInputError("calibration runs only on the simulated cell for now (the UR5e "
                            "needs the RealSense camera source)", source="--robot")
    if args.views < 3:
        raise BadInputError(f"at least 3 views are needed, got {args.views}", source="--views")
    config = config_from(args)
    console = Console()
    target = CharucoTarget()
    workspace = Workspace(*config.cell.workspace)
    centre_xy = workspace_centre(workspace) if args.board_centre is None else args.board_centre
    centre = np.array([*centre_xy, 0.0])
    # an empty cell over the configured workspace: home and the IK seed follow it
    empty = checked_case(Case("calibration", workspace, (), np.zeros((0, 3)), np.zeros((0, 3))),
                         args.robot, config, "cell.workspace")
    with console.status("calibrating") as status, \
            SimRobot(empty, time_model=config.robot_time, config=config) as robot:
        texture = target.texture()
        robot.add_textured_quad(texture.image, texture.px_per_m, texture.origin_px,
                                board_on_table(target.size_m, centre[:2], table_z=0.001))
        run_ = run_calibration(robot, target, centre, args.views,
                               np.random.default_rng(args.seed), T_flange_camera(),
                               T_flange_tool(),
                               progress=lambda k, n: status.update(f"view {k}/{n}"))
    result = run_.result
    truth_mm, truth_deg = pose_error(result.T_flange_camera, T_flange_camera())
    doc = {
        "format": CALIBRATION_FORMAT,
        "robot": args.robot,
        "T_flange_camera": np.round(result.T_flange_camera, 9).tolist(),
        "solver": result.solver,
        "views": {"planned": args.views,
                  "used": [run_.reached[i] for i in result.used],
                  "rejected": [{"view": run_.reached[i], "reason": r} for i, r in result.rejected]
                  + [{"view": i, "reason": r} for i, r in run_.unreachable]},
        "board_spread": {"mm": round(result.spread_mm, 3), "deg": round(result.spread_deg, 4)},
        "error_vs_true_mount": {"mm": round(truth_mm, 3), "deg": round(truth_deg, 4)},
        "target": {"squares": [target.squares_x, target.squares_y], "square_m": target.square_m,
                   "marker_m": target.marker_m, "dictionary": target.dictionary},
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
    console.print(f"calibrated from {len(result.used)} of {args.views} views "
                  f"({result.solver}): board spread {result.spread_mm:.2f} mm / "
                  f"{result.spread_deg:.3f} deg; against the simulator's true mount "
                  f"{truth_mm:.2f} mm / {truth_deg:.3f} deg; wrote {out}")
    return EXIT_OK
