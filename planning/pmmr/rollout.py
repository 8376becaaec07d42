"""PMMR's reward shaping and biased rollouts (DESIGN.md, "PMMR").

Rewards: ``r_o`` = 0.7 per object at its goal (x1.1 for push-only objects);
``R_o(s)`` their sum; the goal reward ``R_g = 2 * 0.7 * N``; the base reward
``R_b = R_o(s_0)`` of the search root. A state reached with accumulated cost
``c`` (since the root) scores ``R = max(0, (R_g if solved else R_o(s)) - c - R_b)``.
A rollout of ``m`` steps below the root returns
``max(beta * max_{i<m} R_i, R_m) * gamma^m`` with beta = 0.5, gamma = 0.9.

Rollout policy: at depth ``d`` (actions below the root), with probability
``theta_sim(d) = max(-0.106 + 0.231 d - 0.013 d^2, 0.2)`` try direct-to-goal
moves of the objects off their goals in random order; otherwise (or when none
is feasible) a random object's rollout-sized sample set (7 around goal, 7
random, 5 around current) in random order. Rollout states are new almost every
step, so a C-space grid per push (~25 ms) would dominate: rollouts accept a push
only along the straight sweep (position and yaw together, sampled every
``ROLLOUT_SWEEP_STEP``), a pessimistic but cheap test, and test the margin by
distance (:class:`RolloutScene`); tree expansion uses the grid and the
planners' exact checks. Costs are the straight-line estimates.

Targeted policy (``policy="targeted"``, beyond the paper; the default of
:class:`~planning.pmmr.search.PMMRParams`): each step is
:func:`planning.pmmr.targeted_rollout.targeted_move`, and a paper-style random move
only when it finds none. These rollouts end at the goal far more often than the
paper's, so they rank nodes by the actions a plan really needs and hand the
planner complete plans (anytime).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.case import Case
from planning.moves import MoveChecker
from planning.pmmr.rollout_scene import RolloutScene
from planning.pmmr.targeted_rollout import TARGETED_DEFER_SHARE, targeted_move
from planning.sampling import ROLLOUT_COUNTS, buffer_candidates, goal_variants

OBJECT_REWARD = 0.7
PUSH_ONLY_FACTOR = 1.1
#: How many free candidates per object a rollout tries to sweep before giving up on it.
ROLLOUT_SWEEP_TRIES = 3
#: Rollout policies: the paper's (theta_sim-biased random) and the targeted one.
ROLLOUT_POLICIES = ("paper", "targeted")


@dataclass(frozen=True)
class RewardModel:
    """Reward constants of one search.

    Attributes:
        object_rewards: ``(n,)`` reward per object at goal.
        goal_reward: ``R_g``.
        base_reward: ``R_b`` (0 when disabled for the ablation).
        beta, gamma: the rollout return's max-blend and discount.
    """

    object_rewards: np.ndarray
    goal_reward: float
    base_reward: float
    beta: float = 0.5
    gamma: float = 0.9

    @classmethod
    def for_root(cls, case: Case, root_at_goal: np.ndarray, use_base: bool = True,
                 beta: float = 0.5, gamma: float = 0.9) -> "RewardModel":
        r = np.array([OBJECT_REWARD * (PUSH_ONLY_FACTOR if o.push_only else 1.0)
                      for o in case.objects])
        base = float(r[root_at_goal].sum()) if use_base else 0.0
        return cls(r, 2.0 * OBJECT_REWARD * case.n, base, beta, gamma)

    def state_reward(self, at_goal: np.ndarray, cost: float) -> float:
        """``R`` of a state with goal flags ``at_goal`` reached at ``cost`` since the root."""
        value = self.goal_reward if at_goal.all() else float(self.object_rewards[at_goal].sum())
        return max(0.0, value - cost - self.base_reward)

    def rollout_return(self, rewards: list[float], depth: int) -> float:
        """``max(beta * max_{i<m} R_i, R_m) * gamma^m``; ``rewards`` = ``R_0..R_m``."""
        if not rewards:
            return 0.0
        earlier = max(rewards[:-1], default=0.0)
        return max(self.beta * earlier, rewards[-1]) * self.gamma ** depth


def theta_sim(depth: int) -> float:
    """Probability of trying direct-to-goal moves at rollout depth ``depth``."""
    return max(-0.106 + 0.231 * depth - 0.013 * depth * depth, 0.2)


def rollout(case: Case, checker: MoveChecker, rewards: RewardModel, state: np.ndarray,
            depth: int, cost: float, max_depth: int, rng: np.random.Generator,
            moves: list | None = None, policy: str = "paper") -> float:
    """One simulation from ``state`` at ``depth`` below the root with ``cost`` so far.

    ``policy`` is ``"paper"`` or ``"targeted"`` (module docstring). If ``moves`` is a
    list, the simulated moves ``(obj, pose)`` are appended to it, so a rollout that
    reaches the goal hands the planner a complete plan (anytime).
    """
    if policy not in ROLLOUT_POLICIES:
        raise ValueError(f"unknown rollout policy {policy!r}; expected one of {ROLLOUT_POLICIES}")
    scene = RolloutScene(case, state, checker.margin)
    at = case.at_goal(scene.state)
    trace = [rewards.state_reward(at, cost)]
    d = depth
    defer = rng.random() < TARGETED_DEFER_SHARE
    while d < max_depth and not at.all():
        move = None
        if policy == "targeted":
            move = targeted_move(case, checker, scene, at, rng, defer)
        elif rng.random() < theta_sim(d):
            move = _direct_move(case, checker, scene, at, rng)
        if move is None:
            move = _random_move(case, checker, scene, rng)
        if move is None:
            break
        obj, pose, c = move
        if moves is not None:
            moves.append((obj, pose.copy()))
        scene.move(obj, pose)
        s = scene.state
        cost += c
        d += 1
        at = case.at_goal(s)
        trace.append(rewards.state_reward(at, cost))
    return rewards.rollout_return(trace, d)


def rollouts(case: Case, checker: MoveChecker, rewards: RewardModel, state: np.ndarray,
             depth: int, cost: float, max_depth: int, count: int,
             rng: np.random.Generator, policy: str = "paper") -> tuple[list[float], list | None]:
    """``count`` rollouts; their returns and the shortest move list that reached the goal."""
    values, best = [], None
    for _ in range(count):
        moves: list = []
        values.append(rollout(case, checker, rewards, state, depth, cost, max_depth, rng, moves,
                              policy))
        end = np.array(state, dtype=float)
        for obj, pose in moves:
            end[obj] = pose
        if case.is_solved(end) and (best is None or len(moves) < len(best)):
            best = moves
    return values, best


def _first_movable(scene: RolloutScene, checker, obj, poses, order):
    """The first pose (in ``order``) the object can move to under the rollout's rules."""
    free = scene.free(obj, poses)
    tried = 0
    for k in order:
        if not free[k]:
            continue
        if not checker.uses_push(obj) or scene.straight_push_ok(obj, poses[k]):
            return poses[k]
        tried += 1
        if tried >= ROLLOUT_SWEEP_TRIES:
            return None
    return None


def _direct_move(case, checker, scene, at, rng):
    """A move of an off-goal object (random order) to a free goal pose."""
    s = scene.state
    for i in rng.permutation(np.flatnonzero(~at)):
        i = int(i)
        poses = goal_variants(case.goal[i], case.tolerance.position, case.objects[i].symmetry,
                              float(s[i, 2]))
        pose = _first_movable(scene, checker, i, poses, range(len(poses)))
        if pose is not None:
            return i, pose, float(checker.cost_estimate(s, i, pose[None])[0])
    return None


def _random_move(case, checker, scene, rng):
    s = scene.state
    for j in rng.permutation(case.n):
        j = int(j)
        cand = buffer_candidates(case, s, j, rng, ROLLOUT_COUNTS)
        pose = _first_movable(scene, checker, j, cand, rng.permutation(len(cand)))
        if pose is not None:
            return j, pose, float(checker.cost_estimate(s, j, pose[None])[0])
    return None
