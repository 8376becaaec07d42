"""``remp-app cases from-frames START_FRAME GOAL_FRAME --out CASE.yaml``: a case from a
start image and a goal image (:mod:`perception.case_builder`).

Exit codes: 0 written, 2 bad input (unreadable frames, no table, different object counts,
an object without a counterpart, too small, too large or off the workspace).
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from app.commands.common_options import (add_config_option, add_out_option, add_push_only_options,
                                         add_segmenter_option)
from app.cell_check import perception_clearance_of
from app.exit_codes import EXIT_OK
from app.options import config_from, push_only_names
from perception.case_builder import build_case
from perception.frame_io import load_frame
from perception.segmenters import create_segmenter
from planning.case_io import NAME_RE, load_case, save_case
from planning.errors import BadInputError


def add_parser(csub) -> argparse.ArgumentParser:
    """Register ``from-frames`` on the ``cases`` subparsers."""
    c = csub.add_parser("from-frames", help="build a case from a start frame and a goal frame")
    c.add_argument("start_frame", metavar="START_FRAME",
                   help="remp-frame/1 directory, or a dataset frame PREFIX (PREFIX-color.png)")
    c.add_argument("goal_frame", metavar="GOAL_FRAME", help="the goal arrangement, likewise")
    add_out_option(c, "case file to write (.yaml)", required=True)
    c.add_argument("--name", default=None, help="case name (default: the output file's stem)")
    add_push_only_options(c)
    add_segmenter_option(c, "mask source (default: footprint)")
    c.add_argument("--workspace", type=float, nargs=4, metavar=("X0", "X1", "Y0", "Y1"),
                   default=None, help="workspace (m; default: cell.workspace of the "
                   "configuration for robot frames, what the camera saw otherwise)")
    c.add_argument("--overlay", default=None, metavar="PNG",
                   help="draw both frames with each object's polygon, name and arrow")
    add_config_option(c)
    return c


def cmd_from_frames(args: argparse.Namespace) -> int:
    """Build the case, write it and print its objects; returns the exit code."""
    config = config_from(args)
    out = Path(args.out)
    name = args.name or out.stem
    if not NAME_RE.match(name):
        raise BadInputError(f"name must match [A-Za-z0-9_.-]+, got {name!r}", field="--name")
    if args.push_only_above is not None and args.push_only_above <= 0:
        raise BadInputError(f"must be positive, got {args.push_only_above}",
                            field="--push-only-above")
    if args.workspace is not None:
        x0, x1, y0, y1 = args.workspace
        if not (x0 < x1 and y0 < y1):
            raise BadInputError("needs X0 < X1 and Y0 < Y1", field="--workspace")
    push_only = push_only_names(args.push_only)
    start = load_frame(args.start_frame)
    goal = load_frame(args.goal_frame)
    segmenter = create_segmenter(args.segmenter, config=config.perception)
    built = build_case(start, goal, name=name, segmenter=segmenter,
                       perception=config.perception, settings=config.case_building,
                       push_only=push_only, push_only_above=args.push_only_above,
                       workspace=args.workspace or (config.cell.workspace
                                                    if start.T_base_camera is not None else None),
                       start_source=args.start_frame, goal_source=args.goal_frame,
                       suction_clearance_m=perception_clearance_of(config))
    save_case(built.case, out)
    load_case(out)   # the written file loads back under every rule
    console = Console()
    table = Table(title=f"{name}: {built.case.n} objects ({built.reference_frame}, "
                  f"{built.time_s:.2f} s)")
    for col in ("object", "cm^2", "h (m)", "sym", "moved by", "start x y yaw",
                "goal x y yaw", "fit"):
        table.add_column(col)

    def fmt(p):
        return f"{p[0]:+.3f} {p[1]:+.3f} {np.degrees(p[2]):+4.0f}°"

    for o, spec in zip(built.objects, built.case.objects):
        table.add_row(o.name, f"{o.shape.area * 1e4:.0f}", f"{spec.height:.3f}",
                      str(spec.symmetry), "push" if spec.push_only else "pick",
                      fmt(o.start), fmt(o.goal), f"{o.goal_fit:.2f}")
    console.print(table)
    for group in built.alike:
        console.print(f"look alike: {', '.join(group)}: paired with their goals by least travel")
    console.print(f"wrote {out}")
    if args.overlay:
        from app.render import render_built_case  # matplotlib: only for the overlay
        console.print(f"wrote {render_built_case(built, args.overlay)}")
    return EXIT_OK
