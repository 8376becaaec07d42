"""Fast free-space tests for rollouts (PMMR's and the targeted policy's)."""
from __future__ import annotations

import numpy as np
import shapely

from planning.case import Case
from planning.geometry import any_collision, inside_workspace, within_reach
from planning.motion.sweep import interpolate_path

#: Sampling step (m of vertex travel) of the rollouts' straight push sweep.
ROLLOUT_SWEEP_STEP = 0.004


class RolloutScene:
    """Fast free-space tests for rollouts: footprints of the current state, margin by distance.

    A target (or a sampled pose of a straight push) is free when its true footprint is
    inside the workspace and no other object's true footprint lies within ``margin``
    (``shapely.dwithin``: a round inflation, cheaper than buffering the footprint).
    """

    def __init__(self, case: Case, state: np.ndarray, margin: float):
        self.case = case
        self.margin = margin
        self.state = np.array(state, dtype=float)
        self.polys = case.footprints(self.state)

    def move(self, obj: int, pose: np.ndarray) -> None:
        self.state[obj] = pose
        self.polys[obj] = self.case.objects[obj].footprint(pose)

    def free(self, obj: int, poses: np.ndarray, margin: float | None = None) -> np.ndarray:
        """``(k,)`` bool for target poses ``(k, 3)`` of ``obj`` (``margin`` default: the
        scene's; 0 tests true-footprint overlap only)."""
        margin = self.margin if margin is None else margin
        polys = self.case.objects[obj].footprints(poses)
        ok = inside_workspace(polys, self.case.workspace.bounds) \
            & within_reach(poses, self.case.workspace.reach)
        others = [p for j, p in enumerate(self.polys) if j != obj]
        if others and ok.any():
            if margin > 0:
                hit, _ = shapely.STRtree(others).query(polys, predicate="dwithin",
                                                       distance=margin)
                ok[np.unique(hit)] = False
            else:
                ok &= ~any_collision(polys, others)
        return ok

    def straight_push_ok(self, obj: int, pose: np.ndarray) -> bool:
        spec = self.case.objects[obj]
        poses = interpolate_path(np.stack([self.state[obj], pose]), spec.radius,
                                 ROLLOUT_SWEEP_STEP)
        return bool(self.free(obj, poses).all())
