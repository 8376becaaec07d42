"""Turning candidate target poses into valid actions for one state.

:class:`MoveChecker` is what every planner uses to ask "where may object ``i``
go from this state?" and "give me the executable action". Placement validity:
the moved object's footprint inflated by ``margin`` overlaps no other object's
true footprint, and its true footprint is inside the workspace. Pushes also need
a collision-free path (:class:`planning.motion.push_planner.PushMotion`).

Goals in tight arrangements may lie closer than the margin to each other; a
planner may then place an object at its goal region with the margin waived
(``margin=0``: true footprints only), never a buffer pose.

Primitive choice: an object that allows pick-n-place is picked (it needs no
path); push is used for push-only objects.

The tool stack: :meth:`MoveChecker.make_action` gives an action only when some wrist yaw
keeps the cup, the flange and the camera housing clear of every object through it
(:func:`planning.arm.tool_stack.with_wrist_yaw`), and records that yaw; an action no
wrist yaw clears is not made (``None``), as a push without a path.
"""
from __future__ import annotations

import numpy as np
import shapely

from planning.actions import Action
from planning.arm.tool_stack import DEFAULT_STACK, ToolStack, with_wrist_yaw
from planning.case import Case
from planning.cost import pick_cost_estimate, push_cost_estimate
from planning.geometry import (OVERLAP_AREA_TOL, any_collision, inflate, inside_workspace,
                               within_reach)
from planning.motion.push_planner import PushMotion

#: Default safety margin (m) by which planners inflate the moved footprint.
DEFAULT_MARGIN = 0.004


class MoveChecker:
    """Validity of target poses and construction of actions, for one case.

    Args:
        case: the case (static geometry).
        margin: inflation (m) of the moved footprint in placement checks.
        push_motion: push feasibility and paths; built from ``case`` when omitted.
        seed: seed of the push planner's randomness (OMPL), when it is built here.
        stack: the tool stack every action must clear (the nominal camera mount and
            tool by default).
    """

    def __init__(self, case: Case, margin: float = DEFAULT_MARGIN,
                 push_motion: PushMotion | None = None, seed: int = 0,
                 stack: ToolStack = DEFAULT_STACK):
        self.case = case
        self.margin = margin
        self.push = push_motion or PushMotion(case, margin=margin, seed=seed)
        self.stack = stack
        # objects some other object (or its own rim) is tall enough to meet the stack of
        # (static: heights do not change); the others need no stack check
        reach = stack.lowest_above_tip() - stack.clearance_m
        tallest = max(o.height for o in case.objects)
        self._stack_checked = [o.height > o.grasp_height + reach or tallest > o.grasp_height + reach
                               for o in case.objects]

    def needs_stack_check(self, obj: int) -> bool:
        """Whether an action on ``obj`` may bring the tool stack near an object (some
        object is taller than the stack's lowest corner at its seal); when not,
        :meth:`make_action` records no wrist yaw."""
        return self._stack_checked[obj]

    def uses_push(self, obj: int) -> bool:
        """Whether object ``obj`` is moved by pushing (it cannot be picked)."""
        return not self.case.objects[obj].can_pick

    def free_mask(self, state: np.ndarray, obj: int, poses: np.ndarray,
                  margin: float | None = None, by_distance: bool = False,
                  polys: np.ndarray | None = None) -> np.ndarray:
        """``(k,)`` bool: target poses where ``obj`` fits (inflated by ``margin``, default the
        checker's, vs the others' true footprints; true footprint inside the workspace).

        ``by_distance`` tests the margin as "no other footprint within ``margin``"
        (``dwithin``: a round inflation, much cheaper than buffering many poses); it may
        take the footprints of ``poses`` precomputed as ``polys``."""
        margin = self.margin if margin is None else margin
        if by_distance and margin > 0:
            return self._free_by_distance(state, obj, poses, margin, polys)
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        if len(poses) == 0:
            return np.zeros(0, dtype=bool)
        spec = self.case.objects[obj]
        polys = spec.footprints(poses)
        ok = inside_workspace(polys, self.case.workspace.bounds) \
            & within_reach(poses, self.case.workspace.reach)
        others = [self.case.objects[j].footprint(state[j]) for j in range(self.case.n) if j != obj]
        grown = inflate(polys, margin) if margin > 0 else polys
        hit = any_collision(grown, others, area_tol=0.0 if margin > 0 else OVERLAP_AREA_TOL)
        return ok & ~hit

    def _free_by_distance(self, state, obj, poses, margin, polys=None) -> np.ndarray:
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        if polys is None:
            polys = self.case.objects[obj].footprints(poses)
        ok = inside_workspace(polys, self.case.workspace.bounds) \
            & within_reach(poses, self.case.workspace.reach)
        others = [self.case.objects[j].footprint(state[j]) for j in range(self.case.n) if j != obj]
        if others and ok.any():
            hit, _ = shapely.STRtree(others).query(polys, predicate="dwithin", distance=margin)
            ok[np.unique(hit)] = False
        return ok

    def feasible_mask(self, state: np.ndarray, obj: int, poses: np.ndarray,
                      conservative: bool = False, margin: float | None = None) -> np.ndarray:
        """``(k,)`` bool: free targets (see :meth:`free_mask`) that the object's primitive can
        reach (push: C-space grid; ``conservative`` uses the push planner's conservative
        path grid)."""
        ok = self.free_mask(state, obj, poses, margin)
        if self.uses_push(obj) and ok.any():
            idx = np.flatnonzero(ok)
            reach = self.push.reachable(state, obj, np.asarray(poses)[idx], conservative)
            ok[idx[~reach]] = False
        return ok

    def reachable_without(self, state: np.ndarray, obj: int, targets: np.ndarray,
                          removed: int, conservative: bool = True) -> np.ndarray:
        """``(k,)`` bool: push reachability of ``targets`` for ``obj`` if object ``removed``
        were not on the table (it is parked far outside the workspace for the query)."""
        parked = np.array(state, dtype=float, copy=True)
        x0, x1, y0, y1 = self.case.workspace.bounds
        parked[removed] = (x1 + 10.0 * (x1 - x0 + y1 - y0), y1, 0.0)
        return self.push.reachable(parked, obj, np.asarray(targets, dtype=float).reshape(-1, 3),
                                   conservative)

    def free_samples(self, state: np.ndarray, obj: int, count: int,
                     rng: np.random.Generator, conservative: bool = True) -> np.ndarray:
        """Up to ``count`` target poses sampled from the free configuration space of ``obj``
        (only the part its push can reach, for push-only objects); ``(k, 3)``.
        ``conservative`` picks the push planner's path grid over its feasibility grid."""
        return self.push.sample_free(state, obj, count, rng, reachable_only=self.uses_push(obj),
                                     conservative=conservative)

    def cost_estimate(self, state: np.ndarray, obj: int, poses: np.ndarray) -> np.ndarray:
        """Paper cost of moving ``obj`` to each pose (pushes: straight-line lower bound); ``(k,)``."""
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        start = np.repeat(state[obj][None, :], len(poses), axis=0)
        if self.uses_push(obj):
            return push_cost_estimate(start, poses)
        return pick_cost_estimate(start, poses)

    def make_action(self, state: np.ndarray, obj: int, pose: np.ndarray) -> Action | None:
        """The executable action moving ``obj`` to ``pose``, or ``None`` if no push path
        exists or no wrist yaw keeps the tool stack clear (:meth:`needs_stack_check`;
        the chosen yaw is the action's ``wrist_yaw``).

        The caller has checked that ``pose`` is free (``free_mask``).
        """
        if not self.uses_push(obj):
            action = Action.pick_place(obj, state[obj], pose)
        else:
            result = self.push.plan_path(state, obj, np.asarray(pose, dtype=float))
            if result.path is None:
                return None
            action = Action.push(obj, result.path)
        if not self._stack_checked[obj]:
            return action
        return with_wrist_yaw(action, self.case, state, self.stack)

    def actions_for(self, state: np.ndarray, moves) -> list[Action] | None:
        """Executable actions for ``moves`` ``[(obj, pose), ...]`` applied in turn from
        ``state`` (push paths planned by :meth:`make_action`), or ``None`` if a push has
        no path. Targets are not re-checked for collisions: validate the result."""
        s = np.array(state, dtype=float)
        out = []
        for obj, pose in moves:
            action = self.make_action(s, obj, pose)
            if action is None:
                return None
            out.append(action)
            s = action.apply(s)
        return out
