"""Turning parsed command-line arguments and the configuration into planner options, the
configuration and a simulated camera (the options themselves:
:mod:`app.commands.common_options`)."""
from __future__ import annotations

import argparse
import dataclasses
import math
import sys

from app.cell_check import UR_CELLS, camera_mount
from app.config import AppConfig, load_config
from planning.errors import BadInputError
from planning.planners import PlannerOptions, check_max_actions, check_options, split_planner


def push_only_names(text: str) -> tuple[str, ...]:
    """The names of ``--push-only``."""
    return tuple(n.strip() for n in (text or "").split(",") if n.strip())


def backend_options(args: argparse.Namespace, config: AppConfig) -> dict:
    """The options of the backend ``--robot`` names, from the command line and the
    configuration.
    ``{"camera_noise": model}`` for a simulated cell's backend (``sim``,
    ``ur5e-loopback``): the configuration's ``sim_camera``, its model replaced by
    ``--camera``; ``{"camera_mount": T}`` for the UR5e cells (the real one, whose camera
    is real: ``--camera`` there is a BadInputError, and the loopback), mounted as
    ``ur5e.calibration`` says (:func:`app.cell_check.camera_mount`); on every cell ``{"tool": config.tool}`` (the
    configured TCP and payload, :class:`planning.arm.tool.Tool`: the backends read no
    configuration of their own); on the UR5e cells also the bring-up options
    (:func:`motion_options`)."""
    chosen = getattr(args, "camera", None)
    robot = getattr(args, "robot", "sim")
    motion = motion_options(args)
    if robot == "ur5e":
        if chosen is not None:
            raise BadInputError("the real cell's camera is real: --camera is for simulated "
                                "cells", field="--camera")
        return {"camera_mount": camera_mount("ur5e", config), "tool": config.tool, **motion}
    noise = config.sim_camera
    if chosen is not None and chosen != noise.model:
        noise = dataclasses.replace(noise, model=chosen)
    mount = {"camera_mount": camera_mount(robot, config)} if robot in UR_CELLS else {}
    return {"camera_noise": noise, "tool": config.tool, **mount, **motion}


class FirstMotionPrompt:
    """The confirmation before a UR5e cell's first motion (``--yes`` skips it): shows the
    backend's description (controller, workspace, speed, first move) on ``stderr`` and
    waits for ``yes`` on ``stdin``; asked once per command, however many backends it
    creates. Anything but ``y``/``yes`` (or the end of the input) is a
    :class:`BadInputError` naming ``--yes``: nothing has moved."""

    def __init__(self, stdin=None, stderr=None):
        self.stdin = stdin if stdin is not None else sys.stdin
        self.stderr = stderr if stderr is not None else sys.stderr
        self.confirmed = False

    def __call__(self, text: str) -> None:
        if self.confirmed:
            return
        print("remp-app is about to move the arm:\n  " + text.replace("\n", "\n  "),
              file=self.stderr)
        print("Move? [yes/no] ", end="", file=self.stderr, flush=True)
        answer = self.stdin.readline()
        if answer.strip().lower() not in ("y", "yes"):
            raise BadInputError("the first motion was not confirmed: nothing moved (--yes "
                                "confirms it in advance)", field="--yes")
        self.confirmed = True


def check_confirmation(args: argparse.Namespace) -> None:
    """On the UR5e cells (:data:`app.cell_check.UR_CELLS`) the first motion is confirmed
    at a terminal or by ``--yes``: without either, a :class:`BadInputError` naming
    ``--yes``, before any socket is opened. ``--power-on`` off those cells is one too."""
    robot = getattr(args, "robot", "sim")
    if getattr(args, "power_on", False) and robot not in UR_CELLS:
        raise BadInputError(f"--robot {robot} has no power to switch on (--power-on is for "
                            f"{' and '.join(UR_CELLS)})", field="--power-on")
    if robot in UR_CELLS and not getattr(args, "yes", False) and not _is_terminal(sys.stdin):
        raise BadInputError(f"--robot {robot} asks before the first motion, and there is no "
                            f"terminal to ask at: pass --yes to confirm in advance",
                            field="--yes")


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def motion_options(args: argparse.Namespace) -> dict:
    """``{"power_on": --power-on, "confirm": the prompt or None}`` for the UR5e cells'
    backends (``{}`` for the others); the prompt (:class:`FirstMotionPrompt`, absent with
    ``--yes``) is one per command (kept on ``args``)."""
    if getattr(args, "robot", "sim") not in UR_CELLS or not hasattr(args, "yes"):
        return {}
    if args.yes:
        confirm = None
    else:
        confirm = getattr(args, "_first_motion_prompt", None)
        if confirm is None:
            confirm = args._first_motion_prompt = FirstMotionPrompt()
    return {"power_on": bool(getattr(args, "power_on", False)), "confirm": confirm}


def check_positive(value, flag: str, allow_zero: bool = False) -> None:
    """Reject a non-positive numeric flag with a one-line error naming it."""
    if value is None:
        return
    if value < 0 or (value == 0 and not allow_zero):
        raise BadInputError(f"must be {'non-negative' if allow_zero else 'positive'}, got {value}",
                            field=flag)


def apply_variant(args: argparse.Namespace) -> None:
    """Fold ``--variant V`` into ``args.planner``: every name without a variant gets
    ``:V`` (``--planner hbfs,pmmr --variant paper`` -> ``hbfs:paper,pmmr:paper``), and so
    do the names of ``bench``'s ``--budget PLANNER=LIST`` terms. A name whose own variant
    differs, a planner without variant ``V``, or ``--variant`` on a resumed ``run`` (which
    keeps its planner) is a BadInputError naming ``--variant``."""
    variant = getattr(args, "variant", None)
    if variant is None or not hasattr(args, "planner"):
        return
    if getattr(args, "command", None) == "run" and getattr(args, "resume", None):
        raise BadInputError("a resumed run keeps its planner", field="--variant")
    variant = variant.strip()

    def with_variant(spec: str) -> str:
        name, _, own = spec.partition(":")
        if own and own != variant:
            raise BadInputError(f"{spec} names variant {own!r}, not {variant!r}",
                                field="--variant")
        try:
            split_planner(f"{name}:{variant}")  # an unknown planner or variant: exit 2
        except BadInputError as exc:
            raise BadInputError(exc.reason, field="--variant") from None
        return f"{name}:{variant}"

    args.planner = ",".join(with_variant(p.strip()) for p in args.planner.split(",")
                            if p.strip())
    if isinstance(getattr(args, "budget", None), list):
        args.budget = [(None if name is None else with_variant(name), values)
                       for name, values in args.budget]


def planner_options(args: argparse.Namespace, config: AppConfig) -> PlannerOptions:
    """PlannerOptions from the flags of ``plan``/``bench``, defaults from ``config``."""
    check_positive(args.workers, "--workers")
    budget = args.budget
    if isinstance(budget, list):  # bench's --budget terms: budgets_by_planner checks them
        budget = None
    check_positive(budget, "--budget")
    check_positive(args.max_actions, "--max-actions")
    extra = planner_extra(args)
    if extra.get("secondary") == "robot_time":
        extra["time_model"] = config.robot_time  # the configured model, not the default
    if "budget_nodes" in extra and args.budget not in (None, []):
        raise BadInputError("a node budget replaces the seconds: give --budget or "
                            "--budget-nodes, not both", field="--budget-nodes")
    check_positive(config.planning.max_actions, "planning.max_actions")
    return PlannerOptions(
        seed=args.seed, workers=args.workers, budget_s=budget,
        max_actions=args.max_actions if args.max_actions is not None else config.planning.max_actions,
        margin=config.planning.margin, extra=extra)


def check_action_limit(options: PlannerOptions, cases, args: argparse.Namespace) -> None:
    """An action limit the user set (``--max-actions``, else ``planning.max_actions`` of
    the configuration) below the sound lower bound of one of ``cases`` is a
    :class:`BadInputError` naming it and the bound (:func:`planning.planners.check_max_actions`);
    an unset one (``None``) is derived per case when planning."""
    if options.max_actions is None:
        return
    flag = getattr(args, "max_actions", None) is not None
    for case in cases:
        check_max_actions(options.max_actions, case,
                          field="--max-actions" if flag else "planning.max_actions",
                          source=None if flag else getattr(args, "config", None))


def budgets_by_planner(terms: list[tuple[str | None, list[float]]] | None,
                       planners: list[str]) -> dict[str, list[float | None]]:
    """The budgets (seconds) each planner of ``bench`` runs with, from its ``--budget``
    terms: ``PLANNER=LIST`` for one planner, a bare ``LIST`` for every planner without
    its own, ``[None]`` (the planner's default budget) for the rest. A term naming a
    planner that is not benchmarked, or one given twice, is a BadInputError."""
    own: dict[str, list[float]] = {}
    bare: list[float] | None = None
    for name, values in terms or []:
        for v in values:
            if not math.isfinite(v):
                raise BadInputError(f"must be a finite number of seconds, got {v}",
                                    field="--budget")
            check_positive(v, "--budget")
        if name is None:
            if bare is not None:
                raise BadInputError("two budget lists for every planner; give one, or "
                                    "PLANNER=LIST for one planner", field="--budget")
            bare = values
        elif name not in planners:
            raise BadInputError(f"{name!r} is not a benchmarked planner "
                                f"(--planner {','.join(planners)})", field="--budget")
        elif name in own:
            raise BadInputError(f"two budget lists for {name}", field="--budget")
        else:
            own[name] = values
    return {p: list(own.get(p, bare if bare is not None else [None])) for p in planners}


def planner_extra(args: argparse.Namespace) -> dict:
    """The planner-specific flags the user set, validated; keys of ``PLANNER_OPTIONS``."""
    extra = {}
    for flag, key in (("--restarts", "restarts"), ("--iterations", "iterations"),
                      ("--depth", "depth"), ("--top-k", "top_k"),
                      ("--budget-nodes", "budget_nodes")):
        value = getattr(args, key, None)
        if value is not None:
            check_positive(value, flag)
            extra[key] = value
    if getattr(args, "c", None) is not None:
        check_positive(args.c, "--c", allow_zero=True)
        extra["c"] = args.c
    if getattr(args, "no_base_reward", False):
        extra["base_reward"] = False
    if getattr(args, "action_set", None) is not None:
        extra["action_set"] = args.action_set
    if getattr(args, "no_follow_incumbent", False):
        extra["follow_incumbent"] = False
    if getattr(args, "secondary", None) is not None:
        extra["secondary"] = args.secondary
    if getattr(args, "prove", False):
        extra["prove"] = True
    planners = [p.strip() for p in args.planner.split(",") if p.strip()]
    check_options(planners, extra)
    return extra


def config_from(args: argparse.Namespace) -> AppConfig:
    """The configuration of ``--config`` with the command-line overrides (``--host``)."""
    config = load_config(getattr(args, "config", None))
    host = getattr(args, "host", None)
    if host is not None:
        if not host.strip():
            raise BadInputError("empty controller address", source="--host")
        config = dataclasses.replace(config, ur5e=dataclasses.replace(config.ur5e, host=host))
    return config

