"""The ``remp-app`` command line.

Exit codes: 0 solved / ok, 1 ran but not solved (or a plan is invalid),
2 bad input or usage, 3 robot or hardware fault. Errors print one line naming
the file, the object and the field.
"""
from __future__ import annotations

import argparse
import sys

from app.commands import (bench, board, calibrate, cases, perceive, plan, record, reproduce, run,
                          validate)
from app.exit_codes import EXIT_BAD_INPUT, EXIT_NOT_SOLVED, EXIT_ROBOT_FAULT
from app.options import apply_variant
from planning.errors import BadInputError, RempError
from robot.errors import RobotFault

#: The subcommands in the order ``remp-app --help`` lists them: each module registers its
#: parser (``add_parser``) and runs it (the function here, returning the exit code).
COMMANDS = {
    "plan": (plan.add_parser, plan.cmd_plan),
    "bench": (bench.add_parser, bench.cmd_bench),
    "validate": (validate.add_parser, validate.cmd_validate),
    "run": (run.add_parser, run.cmd_run),
    "perceive": (perceive.add_parser, perceive.cmd_perceive),
    "record": (record.add_parser, record.cmd_record),
    "calibrate": (calibrate.add_parser, calibrate.cmd_calibrate),
    "board": (board.add_parser, board.cmd_board),
    "reproduce": (reproduce.add_parser, reproduce.cmd_reproduce),
    "cases": (cases.add_parser, cases.cmd_cases),
}


class _Parser(argparse.ArgumentParser):
    """argparse that exits with code 2 and a one-line message on usage errors."""

    def error(self, message):  # noqa: D401 - argparse API
        self.print_usage(sys.stderr)
        print(f"remp-app: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="remp-app", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add_parser, _ in COMMANDS.values():
        add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``remp-app`` console script; returns the exit code."""
    raw = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(raw)
    args._argv = raw
    try:
        apply_variant(args)
        _, command = COMMANDS[args.command]
        return command(args)
    except BadInputError as exc:
        print(f"remp-app: error: {exc.one_line()}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("remp-app: interrupted", file=sys.stderr)
        return 130
    except RempError as exc:
        print(f"remp-app: error: {exc}", file=sys.stderr)
        return EXIT_ROBOT_FAULT if isinstance(exc, RobotFault) else EXIT_NOT_SOLVED


if __name__ == "__main__":
    raise SystemExit(main())
