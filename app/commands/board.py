"""``remp-app board --out board.pdf``: the printable calibration board
(:func:`calibration.board.write_board_pdf`).

One landscape page (``--paper a4`` or ``letter``; the board itself is the same size on
both and fits either with ``calibration.board.MIN_MARGIN_MM`` margins): the ChArUco
target ``remp-app calibrate`` looks for, drawn at ``--square-mm`` / ``--marker-mm``
(default 35 / 26 mm), with those sizes, a 100 mm ruler and the next step printed under
it. After printing, measure a square and a marker and set ``calibration.square_m`` and
``calibration.marker_m`` (metres) to what you measured.

Exit codes: 0 written, 2 bad input (a board that does not fit the papers, an unknown
paper, a file that cannot be written).
"""
from __future__ import annotations

import argparse

from rich.console import Console

from app.commands.common_options import add_out_option
from app.exit_codes import EXIT_OK
from calibration.board import PAPERS, PRINT_MARKER_M, PRINT_SQUARE_M, write_board_pdf
from planning.errors import BadInputError


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``board`` on the CLI's subparsers."""
    p = subparsers.add_parser("board", help="write the printable calibration board (PDF)")
    add_out_option(p, "PDF file to write", default="board.pdf")
    p.add_argument("--paper", default="a4", choices=sorted(PAPERS),
                   help="page size of the PDF (default a4; the board fits both)")
    p.add_argument("--square-mm", type=float, default=1000 * PRINT_SQUARE_M,
                   help=f"square side to draw (mm, default {1000 * PRINT_SQUARE_M:g})")
    p.add_argument("--marker-mm", type=float, default=1000 * PRINT_MARKER_M,
                   help=f"marker side to draw (mm, default {1000 * PRINT_MARKER_M:g})")
    return p


def cmd_board(args: argparse.Namespace) -> int:
    """Write the board; returns the exit code. Raises BadInputError."""
    try:
        drawn = write_board_pdf(args.out, args.paper, args.square_mm / 1000.0,
                                args.marker_mm / 1000.0)
    except OSError as exc:
        raise BadInputError(f"cannot write the PDF ({exc.strerror})", source=args.out) from None
    w, h = drawn["board_mm"]
    Console().print(f"wrote {args.out}: {args.paper} landscape, board {w:.0f} x {h:.0f} mm, "
                    f"squares {args.square_mm:g} mm, markers {args.marker_mm:g} mm; print at "
                    f"100 %, measure, and set calibration.square_m / marker_m", highlight=False)
    return EXIT_OK
