"""The ``remp-app`` command line.

Exit codes: 0 solved / ok, 1 ran but not solved (or a plan is invalid),
2 bad input or usage, 3 robot or hardware fault. Errors print one line naming
the file, the object and the field.
"""
from __future__ import annotations

import argparse
import sys

from app.exit_codes import EXIT_BAD_INPUT, EXIT_NOT_SOLVED, EXIT_ROBOT_FAULT
from app.options import add_variant_option, apply_variant
from planning.errors import BadInputError, RempError


class _Parser(argparse.ArgumentParser):
    """argparse that exits with code 2 and a one-line message on usage errors."""

    def error(self, message):  # noqa: D401 - argparse API
        self.print_usage(sys.stderr)
        print(f"remp-app: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_INPUT)


def _add_planner_options(p: argparse.ArgumentParser, multi: bool = False) -> None:
    p.add_argument("--planner", default="astar",
                   help="astar, hbfs, pmmr or greedy (the release's greedy baseline), each "
                   "as PLANNER[:VARIANT] (pmmr:paper: the paper's PMMR)"
                   + (", or comma-separated names" if multi else "") + " (default: astar)")
    add_variant_option(p)
    p.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    if multi:
        p.add_argument("--budget", type=_budget_term, action="append", default=None,
                       metavar="[PLANNER=]SECONDS[,...]",
                       help="planning budget in seconds, or a comma-separated sweep like 1,2,4,8 "
                       "(HBFS: total; PMMR: per step); PLANNER=1,2,4,8 gives one planner its "
                       "own (repeatable; planners without one use the bare value or their "
                       "default)")
    else:
        p.add_argument("--budget", type=float, default=None,
                       help="planning budget in seconds (HBFS: total; PMMR: per step, PMMR-X)")
    p.add_argument("--max-actions", type=int, default=None,
                   help="stop unsolved after this many actions (default 20)")
    p.add_argument("--restarts", type=int, default=None, help="HBFS restarts (default 6)")
    p.add_argument("--iterations", type=int, default=None,
                   help="PMMR simulations per step (deterministic with --workers 1)")
    p.add_argument("--depth", type=int, default=None, help="PMMR tree depth limit (default 2N+2)")
    p.add_argument("--c", type=float, default=None, help="PMMR exploration constant (default 1.5)")
    p.add_argument("--top-k", type=int, default=None, help="PMMR rewards kept for Q (default 100)")
    p.add_argument("--no-base-reward", action="store_true",
                   help="PMMR ablation: do not subtract the base reward R_b")
    p.add_argument("--action-set", choices=("targeted", "paper"), default=None,
                   help="PMMR action set: targeted (A* move set, targeted rollouts; default) "
                   "or paper (the release's sampling and random rollouts)")
    p.add_argument("--no-follow-incumbent", action="store_true",
                   help="PMMR ablation: execute the highest-Q child even when a complete plan "
                   "seen says otherwise (the paper's rule)")
    p.add_argument("--secondary", choices=("cost", "robot_time"), default=None,
                   help="A* tie-break after the action count: cost (the paper's action "
                   "cost; default) or robot_time (seconds of the configured robot-time model)")
    p.add_argument("--config", default=None, help="YAML configuration file")


def _add_cell_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", default="sim",
                   help="the cell whose reach the case must fit: sim (default), "
                   "ur5e-loopback or ur5e (the configured camera calibration)")


def _budget_term(text: str) -> tuple[str | None, list[float]]:
    """One ``--budget`` of ``bench``: ``(None, [1, 2])`` for ``1,2``, ``("pmmr", [1, 2])``
    for ``pmmr=1,2``."""
    name, sep, values = text.partition("=")
    if not sep:
        return None, _budget_list(text)
    if not name.strip():
        raise argparse.ArgumentTypeError(f"expected PLANNER=SECONDS[,...], got {text!r}")
    return name.strip(), _budget_list(values)


def _budget_list(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds or a list like 1,2,4,8, got {text!r}")
    if not values:
        raise argparse.ArgumentTypeError("empty budget list")
    return values


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="remp-app", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("plan", help="plan one case and print the plan")
    p.add_argument("case", help="case file (.yaml or the paper's .txt) or packaged name (demo)")
    _add_planner_options(p)
    _add_cell_option(p)
    p.add_argument("--json", dest="json_out", default=None, help="write the remp-plan/1 JSON here")
    p.add_argument("--out", default=None, help="write a picture of the plan (PNG)")

    p = sub.add_parser("bench", help="benchmark planners on cases; writes results.csv, summary.md")
    p.add_argument("cases", nargs="+", help="case files or directories of .yaml/.txt cases")
    _add_planner_options(p, multi=True)
    p.add_argument("--trials", type=int, default=5, help="trials per case and planner (default 5)")
    out = p.add_mutually_exclusive_group(required=True)
    out.add_argument("--out", help="output directory (a new benchmark)")
    out.add_argument("--resume", metavar="OUT_DIR",
                     help="go on with the benchmark in OUT_DIR (same cases and options): the "
                     "rows already in its results.csv are kept and not run again")
    p.add_argument("--executor", choices=("local", "ray"), default="local",
                   help="local: one row after the other in this process (default); ray: one "
                   "Ray task per row, each reserving --workers CPUs (the ray extra)")
    p.add_argument("--ray-address", default=None, metavar="auto|HOST:PORT",
                   help="with --executor ray: the cluster to join (auto: the one this machine "
                   "belongs to, see `ray start`); default: a new local Ray instance")

    p = sub.add_parser("validate", help="replay a remp-plan/1 plan with true footprints")
    p.add_argument("case")
    p.add_argument("plan")
    _add_cell_option(p)
    p.add_argument("--config", default=None, help="YAML configuration file")

    from app.commands.run import add_parser as add_run_parser
    add_run_parser(sub)
    from app.commands.perceive import add_parser as add_perceive_parser
    add_perceive_parser(sub)
    from app.commands.record import add_parser as add_record_parser
    add_record_parser(sub)
    from app.commands.calibrate import add_parser as add_calibrate_parser
    add_calibrate_parser(sub)
    from app.bench.reproduce import add_parser as add_reproduce_parser
    add_reproduce_parser(sub)

    cases = sub.add_parser("cases", help="import, validate, show and generate cases")
    csub = cases.add_subparsers(dest="cases_command", required=True, parser_class=_Parser)
    c = csub.add_parser("import", help="convert the paper's .txt cases to remp-case/1 YAML")
    c.add_argument("sources", nargs="+")
    c.add_argument("--out", required=True, help="output directory")
    c = csub.add_parser("validate", help="check case files against every loading rule")
    c.add_argument("files", nargs="+")
    c = csub.add_parser("show", help="draw start and goal side by side")
    c.add_argument("case")
    c.add_argument("--out", required=True, help="PNG path")
    c = csub.add_parser("generate", help="generate random feasible, non-trivial cases")
    c.add_argument("--objects", type=int, required=True)
    c.add_argument("--count", type=int, required=True)
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--workspace", nargs="+", metavar="WS", default=None,
                   help="four bounds X0 X1 Y0 Y1 in metres (default: the paper's table), or "
                        "mixed: one of six tables drawn per case (docs/case-generator.md)")
    c.add_argument("--models", choices=("prism", "mixed"), default="prism",
                   help="prism: extruded polygons (default); mixed: cylinders, boxes and bowls "
                        "with their `model` (docs/object-models.md)")
    c.add_argument("--difficulty", default="normal", metavar="{normal,hard}",
                   help="normal (default) or hard: dependency cycles that force buffer moves, "
                        "push-only swaps, the fill of the paper's real-robot cases")
    c.add_argument("--out", required=True, help="output directory")
    from app.commands.cases_from_frames import add_parser as add_from_frames_parser
    add_from_frames_parser(csub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``remp-app`` console script; returns the exit code."""
    raw = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(raw)
    args._argv = raw
    try:
        apply_variant(args)
        if args.command == "plan":
            from app.commands.plan import cmd_plan
            return cmd_plan(args)
        if args.command == "bench":
            from app.bench.runner import cmd_bench
            return cmd_bench(args)
        if args.command == "reproduce":
            from app.bench.reproduce import cmd_reproduce
            return cmd_reproduce(args)
        if args.command == "validate":
            from app.commands.plan import cmd_validate
            return cmd_validate(args)
        if args.command == "run":
            from app.commands.run import cmd_run
            return cmd_run(args)
        if args.command == "perceive":
            from app.commands import perceive as cmd_perceive
            return cmd_perceive.run(args)
        if args.command == "record":
            from app.commands import record as cmd_record
            return cmd_record.run(args)
        if args.command == "calibrate":
            from app.commands import calibrate as cmd_calibrate
            return cmd_calibrate.run(args)
        if args.command == "cases":
            from app.commands import cases as cmd_cases
            return cmd_cases.dispatch(args)
    except BadInputError as exc:
        print(f"remp-app: error: {exc.one_line()}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("remp-app: interrupted", file=sys.stderr)
        return 130
    except RempError as exc:
        print(f"remp-app: error: {exc}", file=sys.stderr)
        from robot.errors import RobotFault
        return EXIT_ROBOT_FAULT if isinstance(exc, RobotFault) else EXIT_NOT_SOLVED
    return EXIT_BAD_INPUT


if __name__ == "__main__":
    raise SystemExit(main())
