"""Shortening a found plan by merging or dropping repeated moves of one object.

A plan often moves an object twice: to a buffer, later on (to its goal). Two rewrites
may save that action, each tried on every pair of consecutive moves ``k1 < k2`` of
the same object:

- *merge*: at ``k1`` the object goes straight to ``k2``'s target, and ``k2`` goes;
- *drop*: ``k1`` goes, the object waits where it was until ``k2``.

A rewrite is kept when the whole rewritten sequence can be carried out from the start
(every pick-n-place target free, every push replanned by the push planner) and still
ends solved; the result is validated in exact geometry by the caller.
"""
from __future__ import annotations

import time

import numpy as np

from planning.actions import Action
from planning.case import Case
from planning.moves import MoveChecker

Move = tuple[int, np.ndarray]


def realise(case: Case, checker: MoveChecker, moves: list[Move],
            deadline: float) -> list[Action] | None:
    """The actions carrying out ``moves`` (object, target pose) from the start, or ``None``
    when a target is occupied, a push has no path, the end state is not solved, or the
    deadline (``time.monotonic()`` seconds) passes. The safety margin is kept, except at
    goal poses, where the true footprints must only not overlap (as in the planners)."""
    state = case.start.copy()
    goal_ok = case.at_goal
    out = []
    for obj, pose in moves:
        if time.monotonic() > deadline:
            return None
        target = np.asarray(pose, dtype=float)[None]
        probe = state.copy()
        probe[obj] = target[0]
        margin = 0.0 if goal_ok(probe)[obj] else None
        if not checker.free_mask(state, obj, target, margin=margin)[0]:
            return None
        action = checker.make_action(state, obj, target[0])
        if action is None:
            return None
        state = action.apply(state)
        out.append(action)
    return out if case.is_solved(state) else None


def _rewrites(moves: list[Move]):
    """Candidate move lists one action shorter (module docstring), in plan order."""
    last: dict[int, int] = {}
    pairs = []
    for k, (obj, _) in enumerate(moves):
        if obj in last:
            pairs.append((last[obj], k))
        last[obj] = k
    for k1, k2 in pairs:
        merged = list(moves)
        merged[k1] = moves[k2]
        del merged[k2]
        yield merged
        dropped = list(moves)
        del dropped[k1]
        yield dropped


def shorten(case: Case, checker: MoveChecker, actions: list[Action],
            deadline: float) -> list[Action]:
    """Apply rewrites (module docstring) while one shortens the plan and time remains."""
    best = list(actions)
    moves = [(a.obj, a.path[-1].copy()) for a in best]
    improved = True
    while improved and time.monotonic() < deadline:
        improved = False
        for candidate in _rewrites(moves):
            realised = realise(case, checker, candidate, deadline)
            if realised is not None:
                best, moves, improved = realised, candidate, True
                break
    return best
