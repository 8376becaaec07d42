"""HBFS's settings and the result of one restart, shared by both readings of Alg. 1
(:mod:`planning.hbfs.search`, ours; :mod:`planning.hbfs.paper`, as published)."""
from __future__ import annotations

from dataclasses import dataclass, field

from planning.actions import Action
from planning.cost import action_cost
from planning.moves import DEFAULT_MARGIN


@dataclass(frozen=True)
class HBFSParams:
    """HBFS settings.

    Attributes:
        seed: base seed; restart ``r`` uses the ``r``-th child of ``SeedSequence(seed)``.
        restarts: number of independent greedy runs.
        workers: worker processes (1 = run in this process, deterministic).
        budget_s: total wall-clock budget (s); no restart starts after it.
        step_budget_s: per-step budget (s); a step over it falls through to step 3.
        max_actions: an episode stops unsolved after this many actions.
        margin: safety margin (m) of placement and push checks.
        restart_noise: restarts after the first multiply candidate costs by
            ``uniform(1 - noise, 1 + noise)``, so they break ties differently (not
            used by the published algorithm, whose restarts differ by seed only).
        published: run Alg. 1 as published (:class:`planning.hbfs.paper.PaperHBFSEpisode`,
            the ``hbfs:paper`` variant) instead of ours.
        push_check: with ``published``: ``"grid"`` (default), push feasibility from the
            shared push planner; ``"rrt"``, first RRT-Connect under 0.3 s per candidate
            push, as the paper's code (its time-outs are false "no"s).
        towards: with ``published``, step 2's reading of "towards their own goals":
            ``"around_goal"`` (default), the release's around-goal samples (3-15 cm per
            axis from the blocker's goal); ``"step"``, the release greedy's rule (b), the
            blocker's line to its goal in 2 cm steps, its yaw turned 10 deg per step.
        random_poses: with ``published``, step 3's "random valid action":
            ``"samplers"`` (default), a random object to one of DESIGN.md's expansion
            samples (around goal, random, around current, grid); ``"uniform"``, to one
            of ``SampleCounts.random`` uniform poses only.
    """

    seed: int = 0
    restarts: int = 6
    workers: int = 1
    budget_s: float = 60.0
    step_budget_s: float = 5.0
    max_actions: int = 20
    margin: float = DEFAULT_MARGIN
    restart_noise: float = 0.3
    published: bool = False
    push_check: str = "grid"
    towards: str = "around_goal"
    random_poses: str = "samplers"

    def __post_init__(self):
        for name, allowed in (("push_check", ("grid", "rrt")),
                              ("towards", ("around_goal", "step")),
                              ("random_poses", ("samplers", "uniform"))):
            if getattr(self, name) not in allowed:
                raise ValueError(f"HBFSParams.{name}: {getattr(self, name)!r} is not one of "
                                 f"{', '.join(allowed)}")


@dataclass
class Episode:
    """One greedy run: executed actions, whether it solved the case, per-step seconds."""

    actions: list[Action]
    solved: bool
    step_times: list[float] = field(default_factory=list)
    seed_index: int = 0

    def key(self) -> tuple:
        """Sort key: solved first, then fewer actions, then lower cost."""
        return (not self.solved, len(self.actions), sum(action_cost(a) for a in self.actions))
