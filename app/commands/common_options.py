"""The command-line options several ``remp-app`` subcommands share, each defined once.

Every builder adds one option (or one family: :func:`add_planner_options`,
:func:`add_executor_options`) to a parser or an argument group; what legitimately differs
between the subcommands (the help text, whether it is required, its default) is a
parameter. Turning the parsed options into planner options and the configuration is
:mod:`app.options`.
"""
from __future__ import annotations

import argparse

from perception.config import SEGMENTERS
from robot.sim.depth_camera_noise import CAMERA_MODELS

#: ``--robot`` of the subcommands that drive a robot backend.
ROBOT_HELP = "robot backend (default: sim)"
#: ``--robot`` of ``plan`` and ``validate``, which only check the case against a cell.
CELL_HELP = ("the cell whose reach the case must fit: sim (default), ur5e-loopback or ur5e "
             "(the configured camera calibration)")


def add_out_option(p, help: str, *, required: bool = False, default: str | None = None,
                   metavar: str | None = None) -> None:
    """``--out``: where a subcommand writes (a file or a directory, as ``help`` says)."""
    p.add_argument("--out", required=required, default=default, metavar=metavar, help=help)


def add_config_option(p, about: str | None = None) -> None:
    """``--config``: the YAML configuration file (:func:`app.config.load_config`);
    ``about`` (in parentheses after the help) says which of its sections matter."""
    p.add_argument("--config", default=None, help="YAML configuration file"
                   + (f" ({about})" if about else ""))


def add_robot_option(p, help: str = ROBOT_HELP) -> None:
    """``--robot NAME``: the backend (or, :data:`CELL_HELP`, the cell), default ``sim``."""
    p.add_argument("--robot", default="sim", help=help)


def add_seed_option(p, help: str | None = None) -> None:
    """``--seed N`` (default 0)."""
    p.add_argument("--seed", type=int, default=0, help=help)


def add_json_option(p, help: str) -> None:
    """``--json PATH`` (``args.json_out``): where a subcommand writes its JSON document."""
    p.add_argument("--json", dest="json_out", default=None, help=help)


def add_segmenter_option(p, help: str) -> None:
    """``--segmenter NAME``: the mask source of the perception pipeline
    (:data:`perception.config.SEGMENTERS`, the first the default)."""
    p.add_argument("--segmenter", default=SEGMENTERS[0], choices=SEGMENTERS, help=help)


def add_trials_option(p, help: str) -> None:
    """``--trials N`` (default 5)."""
    p.add_argument("--trials", type=int, default=5, help=help)


def add_planner_option(p, help: str) -> None:
    """``--planner PLANNER[:VARIANT]`` (default ``astar``)."""
    p.add_argument("--planner", default="astar", help=help)


def add_variant_option(p) -> None:
    """``--variant NAME``: the variant of every ``--planner`` named without one."""
    p.add_argument("--variant", default=None,
                   help="the variant of the planner(s) named without one: paper (hbfs:paper, "
                   "pmmr:paper) or ours (the default); same as --planner PLANNER:VARIANT")


def add_workers_option(p, help: str) -> None:
    """``--workers N``: a planner's worker processes (default 1)."""
    p.add_argument("--workers", type=int, default=1, help=help)


def add_budget_option(p, help: str) -> None:
    """``--budget SECONDS``: one planning budget (default: the planner's)."""
    p.add_argument("--budget", type=float, default=None, help=help)


def add_budget_sweep_option(p) -> None:
    """``bench``'s ``--budget [PLANNER=]SECONDS[,...]`` (repeatable): a list of
    ``(planner or None, [seconds, ...])`` terms (:func:`app.options.budgets_by_planner`)."""
    p.add_argument("--budget", type=_budget_term, action="append", default=None,
                   metavar="[PLANNER=]SECONDS[,...]",
                   help="planning budget in seconds, or a comma-separated sweep like 1,2,4,8 "
                   "(HBFS: total; PMMR: per step); PLANNER=1,2,4,8 gives one planner its "
                   "own (repeatable; planners without one use the bare value or their "
                   "default)")


def add_max_actions_option(p) -> None:
    """``--max-actions N`` (default: ``planning.max_actions`` of the configuration, else
    derived from the case: :func:`planning.planners.default_max_actions`)."""
    p.add_argument("--max-actions", type=int, default=None,
                   help="stop unsolved after this many actions (default: planning.max_actions "
                   "of the configuration, else max(20, 2 x the case's sound lower bound); "
                   "below the bound: exit 2)")


def add_budget_nodes_option(p) -> None:
    """``--budget-nodes N``: A*'s deterministic budget in node expansions instead of seconds
    (:attr:`planning.astar.AStarParams.budget_nodes`)."""
    p.add_argument("--budget-nodes", type=int, default=None, metavar="N",
                   help="A*: a budget of N node expansions instead of seconds, every share of "
                   "the search (rollouts, rounds, the two-worker portfolio) counted in nodes, "
                   "so the plan is the same on any machine (not with --budget)")


def add_prove_option(p) -> None:
    """``--prove``: A*'s proof mode (:attr:`planning.astar.AStarParams.prove`)."""
    p.add_argument("--prove", action="store_true",
                   help="A*: search until the plan is proven optimal (its length equals a "
                   "sound lower bound) or the budget ends (default budget 120 s); reports "
                   "the best sound bound and the kind of proof: proven, optimal for the "
                   "move set, or the gap")


def add_secondary_option(p, help: str) -> None:
    """``--secondary cost|robot_time``: A*'s tie-break after the action count."""
    p.add_argument("--secondary", choices=("cost", "robot_time"), default=None, help=help)


def add_planner_options(p, multi: bool = False) -> None:
    """The planner options of ``plan`` (``multi`` False: one planner, one budget) and
    ``bench`` (``multi``: comma-separated planners, budget sweeps), then ``--config``."""
    add_planner_option(p, "astar, hbfs, pmmr or greedy (the release's greedy baseline), each "
                       "as PLANNER[:VARIANT] (pmmr:paper: the paper's PMMR)"
                       + (", or comma-separated names" if multi else "") + " (default: astar)")
    add_variant_option(p)
    add_seed_option(p, "base seed (default 0)")
    add_workers_option(p, "worker processes (default 1)")
    if multi:
        add_budget_sweep_option(p)
    else:
        add_budget_option(p, "planning budget in seconds (HBFS: total; PMMR: per step, PMMR-X)")
    add_budget_nodes_option(p)
    add_prove_option(p)
    add_max_actions_option(p)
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
    add_secondary_option(p, "A* tie-break after the action count: cost (the paper's action "
                         "cost; default) or robot_time (seconds of the configured robot-time "
                         "model)")
    add_config_option(p)


def add_executor_options(p, executor_help: str, ray_address_help: str) -> None:
    """``--executor local|ray`` and ``--ray-address auto|HOST:PORT`` of ``bench`` and
    ``reproduce`` (:func:`app.bench.executors.executor_from_args` checks them)."""
    p.add_argument("--executor", choices=("local", "ray"), default="local", help=executor_help)
    p.add_argument("--ray-address", default=None, metavar="auto|HOST:PORT",
                   help=ray_address_help)


def add_push_only_options(p, prefix: str = "") -> None:
    """``--push-only NAMES`` and ``--push-only-above M2``: which objects of a case built
    from frames may only be pushed (help texts start with ``prefix``)."""
    p.add_argument("--push-only", default="",
                   help=f"{prefix}comma-separated built objects (obj0, obj1, ...) to make "
                   "push-only")
    p.add_argument("--push-only-above", type=float, default=None, metavar="M2",
                   help=f"{prefix}footprint area (m^2) above which a built object is push-only "
                   "(default: case_building.push_only_above of the configuration, 0.02)")


def add_camera_option(p) -> None:
    """``--camera d455|ideal``: the simulated wrist camera's model."""
    p.add_argument("--camera", choices=CAMERA_MODELS, default=None,
                   help="simulated cells: d455 (depth noise, stereo shadows, dropouts on "
                   "dark and shiny surfaces, a small mount error; the default, see "
                   "docs/sim-camera.md) or ideal (the renderer's frame as it is); default: "
                   "sim_camera.model of the configuration")


def add_host_option(p) -> None:
    """``--host``: the UR controller's address (overrides ``ur5e.host``; no default)."""
    p.add_argument("--host", default=None,
                   help="the UR controller's address for --robot ur5e (overrides ur5e.host; "
                   "there is no default)")


def add_bring_up_options(p) -> None:
    """``--power-on`` and ``--yes``: the UR5e cells' bring-up (checked by
    :func:`app.options.check_confirmation`, passed on by :func:`app.options.motion_options`)."""
    p.add_argument("--power-on", action="store_true",
                   help="ur5e, ur5e-loopback: power the arm on and release its brakes when "
                   "it is not running (each step awaited); without it such an arm is refused")
    p.add_argument("--yes", action="store_true",
                   help="confirm the first motion in advance (for scripts); without it "
                   "ur5e and ur5e-loopback show the controller, workspace, speed and first "
                   "move and ask at the terminal (no terminal: exit 2); accepted with "
                   "every --robot")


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
