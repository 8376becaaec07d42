"""Turning command-line arguments and the configuration into planner options."""
from __future__ import annotations

import argparse

from app.config import AppConfig, load_config
from planning.errors import BadInputError
from planning.planners import PlannerOptions


def check_positive(value, flag: str, allow_zero: bool = False) -> None:
    """Reject a non-positive numeric flag with a one-line error naming it."""
    if value is None:
        return
    if value < 0 or (value == 0 and not allow_zero):
        raise BadInputError(f"must be {'non-negative' if allow_zero else 'positive'}, got {value}",
                            field=flag)


def planner_options(args: argparse.Namespace, config: AppConfig) -> PlannerOptions:
    """PlannerOptions from the flags of ``plan``/``bench``, defaults from ``config``."""
    check_positive(args.workers, "--workers")
    check_positive(args.budget, "--budget")
    check_positive(args.max_actions, "--max-actions")
    check_positive(args.restarts, "--restarts")
    extra = {}
    if args.restarts is not None:
        extra["restarts"] = args.restarts
    return PlannerOptions(
        seed=args.seed, workers=args.workers, budget_s=args.budget,
        max_actions=args.max_actions if args.max_actions is not None else config.planning.max_actions,
        margin=config.planning.margin, extra=extra)


def config_from(args: argparse.Namespace) -> AppConfig:
    return load_config(getattr(args, "config", None))
