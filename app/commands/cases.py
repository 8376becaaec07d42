"""``remp-app cases import|validate|show|generate|from-frames``: convert, check, draw and
generate cases (``from-frames``: :mod:`app.commands.cases_from_frames`).

Exit codes: 0 ok, 2 bad input (``validate``: some file does not load).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from app.commands import cases_from_frames
from app.commands.common_options import add_out_option, add_seed_option
from planning.case_io import import_paper_case, load_case, resolve_case, save_case
from planning.errors import BadInputError, CaseFormatError
from planning.generator.hard import DIFFICULTIES
from planning.generator.random_cases import GeneratorParams, generate_cases
from planning.generator.workspaces import MIXED


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``cases`` and its subcommands on the CLI's subparsers."""
    cases = subparsers.add_parser("cases", help="import, validate, show and generate cases")
    # the subcommands parse like the top parser (a usage error: one line, exit 2)
    csub = cases.add_subparsers(dest="cases_command", required=True, parser_class=type(cases))
    c = csub.add_parser("import", help="convert the paper's .txt cases to remp-case/1 YAML")
    c.add_argument("sources", nargs="+")
    add_out_option(c, "output directory", required=True)
    c = csub.add_parser("validate", help="check case files against every loading rule")
    c.add_argument("files", nargs="+")
    c = csub.add_parser("show", help="draw start and goal side by side")
    c.add_argument("case")
    add_out_option(c, "PNG path", required=True)
    c = csub.add_parser("generate", help="generate random feasible, non-trivial cases")
    c.add_argument("--objects", type=int, required=True)
    c.add_argument("--count", type=int, required=True)
    add_seed_option(c)
    c.add_argument("--workspace", nargs="+", metavar="WS", default=None,
                   help="four bounds X0 X1 Y0 Y1 in metres (default: the paper's table), or "
                        "mixed: one of six tables drawn per case (docs/case-generator.md)")
    c.add_argument("--models", choices=("prism", "mixed"), default="prism",
                   help="prism: extruded polygons (default); mixed: cylinders, boxes and bowls "
                        "with their `model` (docs/object-models.md)")
    c.add_argument("--difficulty", default="normal", metavar="{normal,hard}",
                   help="normal (default) or hard: dependency cycles that force buffer moves, "
                        "push-only swaps, the fill of the paper's real-robot cases")
    add_out_option(c, "output directory", required=True)
    cases_from_frames.add_parser(csub)
    return cases


def cmd_import(args: argparse.Namespace) -> int:
    out = Path(args.out)
    for src in args.sources:
        case = import_paper_case(src)
        # The written file must load back to the same case: validate it now.
        dst = save_case(case, out / f"{case.name}.yaml")
        load_case(dst)
        print(f"{src} -> {dst} ({case.n} objects)")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    bad = 0
    for f in args.files:
        try:
            case = load_case(f)
        except CaseFormatError as exc:
            print(f"remp-app: error: {exc.one_line()}", file=sys.stderr)
            bad += 1
            continue
        print(f"{f}: ok ({case.n} objects)")
    return 2 if bad else 0


def cmd_show(args: argparse.Namespace) -> int:
    from app.render import render_case  # matplotlib: only for the picture
    case = resolve_case(args.case)
    render_case(case, args.out)
    print(f"wrote {args.out}")
    return 0


def _workspace_arg(values: list[str]) -> tuple[float, float, float, float] | str:
    """``--workspace``: four bounds in metres, or the word ``mixed``."""
    if values == [MIXED]:
        return MIXED
    try:
        bounds = tuple(float(v) for v in values)
    except ValueError:
        bounds = ()
    if len(bounds) != 4:
        raise BadInputError(f"needs X0 X1 Y0 Y1 (metres) or {MIXED}, got {' '.join(values)!r}",
                            field="--workspace")
    x0, x1, y0, y1 = bounds
    if not (x0 < x1 and y0 < y1):
        raise BadInputError("needs X0 < X1 and Y0 < Y1", field="--workspace")
    return bounds


def cmd_generate(args: argparse.Namespace) -> int:
    if args.objects < 1 or args.count < 1:
        raise BadInputError("must be at least 1", field="--objects" if args.objects < 1 else "--count")
    difficulty = getattr(args, "difficulty", "normal")
    if difficulty not in DIFFICULTIES:
        raise BadInputError(f"needs one of {', '.join(DIFFICULTIES)}, got {difficulty!r}",
                            field="--difficulty")
    if difficulty == "hard" and args.objects < 2:
        raise BadInputError("hard cases need at least 2 objects (a dependency cycle)",
                            field="--objects")
    kwargs = {}
    if args.workspace is not None:
        kwargs["workspace"] = _workspace_arg(args.workspace)
    models = getattr(args, "models", "prism")
    if models != "prism" or difficulty != "normal":
        kwargs["params"] = GeneratorParams(models=models, difficulty=difficulty)
    cases = generate_cases(args.objects, args.count, args.seed, **kwargs)
    for case in cases:
        dst = save_case(case, Path(args.out) / f"{case.name}.yaml")
        print(f"wrote {dst}")
    return 0


def cmd_cases(args: argparse.Namespace) -> int:
    """Run the ``cases`` subcommand ``args.cases_command``; returns its exit code."""
    if args.cases_command == "from-frames":
        return cases_from_frames.cmd_from_frames(args)
    return {"import": cmd_import, "validate": cmd_validate, "show": cmd_show,
            "generate": cmd_generate}[args.cases_command](args)
