"""``remp-app calibrate``: eye-in-hand calibration of the wrist camera, in the simulator
(``--robot sim``), on the loopback cell (``--robot ur5e-loopback``) or on the arm
(``--robot ur5e``).

The board is the printed ChArUco target (``remp-app board``; 7 x 5 squares,
DICT_5X5_100) at the sizes the configuration's ``calibration`` section gives (what the
user measured on the print: ``square_m``, ``marker_m``). It lies on the table at
``--board-centre`` (default: the centre of ``cell.workspace``): the simulator and the
loopback world lay it there themselves, on the arm the user puts it there. The arm is
driven through ``--views`` planned views (:mod:`calibration.poses`, planned with the
nominal mount and the configured TCP); each frame is taken once the arm is still and
paired with the flange pose of the joints reported then (:func:`calibration.procedure.run_calibration`),
and the mount is solved (:mod:`calibration.hand_eye`).

On the UR5e cells every view is one program through the driver
(:class:`robot.ur.backend.UR5eRobot`): checked against the safety envelope before it is
sent, over the controller's sockets; a still capture waits until the reported joint
speeds are below ``robot.ur.backend.STILL_JOINT_SPEED``. ``--robot ur5e`` is brought up
as ``run`` is: the configuration must give ``ur5e.host`` (or ``--host``) and
``cell.workspace``; the dashboard checks (software version, remote control, safety
status, robot mode; ``--power-on`` to power on and release the brakes); the first motion
is confirmed at the terminal (or by ``--yes``) and leaves the current pose straight up.
The frames come from the configured camera source (``camera``, a RealSense, on the arm;
the loopback world's rendering on ``ur5e-loopback``, from a true mount that differs from
the nominal by ``loopback.camera_mount_offset``).

Writes a ``remp-calibration/1`` YAML: the mount ``T_flange_camera`` (4 x 4, metres), the
solver, the views used and rejected with their reasons, the board spread (the check
without ground truth), the error against the nominal mount and, where the cell knows it
(sim, ur5e-loopback), against the true mount. ``run``, ``record`` and ``cases
from-frames`` (through the frames ``record`` writes) use it when ``ur5e.calibration``
names it.

Exit codes: 0 calibrated, 1 too few usable views, 2 bad input (a refused bring-up
included), 3 robot fault.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import yaml
from rich.console import Console

from app.cell_check import check_real_cell, checked_case, tool_of
from app.commands.common_options import (add_bring_up_options, add_config_option,
                                         add_host_option, add_out_option, add_robot_option,
                                         add_seed_option)
from app.config import given_keys
from app.exit_codes import EXIT_OK
from app.options import backend_options, check_confirmation, config_from
from calibration.hand_eye import pose_error
from calibration.poses import board_on_table
from calibration.procedure import CALIBRATION_FORMAT, run_calibration
from planning.arm.mounts import T_flange_camera
from planning.case import Case, Workspace
from planning.cell_layout import workspace_centre
from planning.errors import BadInputError
from robot.registry import create_robot

#: Height (m) of the board's face above the table where the cell lays it (its plate).
BOARD_THICKNESS_M = 0.001


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``calibrate`` on the CLI's subparsers."""
    p = subparsers.add_parser("calibrate", help="eye-in-hand calibration of the wrist camera")
    add_robot_option(p, "sim (default), ur5e-loopback or ur5e")
    p.add_argument("--views", type=int, default=15, help="planned views (default 15)")
    add_seed_option(p, "seed of the view planner (default 0)")
    p.add_argument("--board-centre", type=float, nargs=2, metavar=("X", "Y"), default=None,
                   help="where the board lies (m, base frame; default: the centre of the "
                   "configured cell.workspace)")
    add_config_option(p, "its cell, calibration (the board as measured), ur5e and tool "
                      "sections")
    add_out_option(p, "YAML file to write", default="calibration.yaml")
    add_host_option(p)
    add_bring_up_options(p)
    return p


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Calibrate and write the result; returns the exit code. Raises RempError subclasses."""
    if args.views < 3:
        raise BadInputError(f"at least 3 views are needed, got {args.views}", source="--views")
    config = config_from(args)
    # the real cell's address and workspace, and a way to confirm the first motion:
    # exit 2 before any socket is opened (as run)
    # the simulator keeps its ideal camera (the figures in docs/benchmarks.md); every cell
    # moves the configured tool
    options = backend_options(args, config) if args.robot != "sim" else {"tool": config.tool}
    check_real_cell(args.robot, config, given_keys(args.config))
    check_confirmation(args)
    target = config.calibration.target()
    workspace = Workspace(*config.cell.workspace)
    centre_xy = workspace_centre(workspace) if args.board_centre is None else args.board_centre
    table_z = config.robot_time.table_z
    centre = np.array([*centre_xy, table_z])
    # an empty cell over the configured workspace: home and the IK seed follow it
    empty = checked_case(Case("calibration", workspace, (), np.zeros((0, 3)), np.zeros((0, 3))),
                         args.robot, config, "cell.workspace")
    robot = create_robot(args.robot, empty, seed=args.seed, time_model=config.robot_time,
                         config=config, **options)
    console = Console(stderr=True)
    try:
        if hasattr(robot, "add_textured_quad"):  # a simulated cell lays the board itself
            texture = target.texture()
            robot.add_textured_quad(texture.image, texture.px_per_m, texture.origin_px,
                                    board_on_table(target.size_m, centre[:2],
                                                   table_z=table_z + BOARD_THICKNESS_M))
        robot.connect()
        run_ = run_calibration(robot, target, centre, args.views,
                               np.random.default_rng(args.seed), T_flange_camera(),
                               tool_of(config).T_flange_tcp(),
                               progress=lambda k, n: console.print(f"view {k}/{n}",
                                                                   highlight=False))
        true_mount = robot.true_camera_mount() if hasattr(robot, "true_camera_mount") else None
        programs = getattr(robot, "programs_sent", None)
    finally:
        robot.close()
    result = run_.result
    nominal_mm, nominal_deg = pose_error(result.T_flange_camera, T_flange_camera())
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
        "error_vs_nominal_mount": {"mm": round(nominal_mm, 3), "deg": round(nominal_deg, 4)},
        "target": {"squares": [target.squares_x, target.squares_y], "square_m": target.square_m,
                   "marker_m": target.marker_m, "dictionary": target.dictionary},
    }
    line = (f"calibrated from {len(result.used)} of {args.views} views ({result.solver}): "
            f"board spread {result.spread_mm:.2f} mm / {result.spread_deg:.3f} deg; "
            f"{nominal_mm:.2f} mm / {nominal_deg:.3f} deg from the nominal mount")
    if true_mount is not None:
        truth_mm, truth_deg = pose_error(result.T_flange_camera, true_mount)
        doc["error_vs_true_mount"] = {"mm": round(truth_mm, 3), "deg": round(truth_deg, 4)}
        doc["true_mount"] = np.round(true_mount, 9).tolist()
        line += f", {truth_mm:.2f} mm / {truth_deg:.3f} deg from the cell's true mount"
    if programs is not None:
        doc["programs_sent"] = int(programs)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(yaml.safe_dump(doc, sort_keys=False, default_flow_style=None))
    Console().print(f"{line}; wrote {out}", highlight=False)
    return EXIT_OK
