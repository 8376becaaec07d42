"""What an injected fault does to the objects on the table (``remp-app run --inject``).

Pure geometry on the case's footprints (shapely), shared by the simulated backends:

- :func:`nudged_pose`: where a nudged object ends, a seeded random SE(2) offset of
  ``NUDGE_DISTANCE`` metres and up to ``NUDGE_MAX_TURN`` radians that leaves it inside the
  workspace, within the arm's reach and clear of every other object, so that the table
  stays a state the planners accept;
- :func:`free_to_drop`: whether an object dropped at a pose lands on free table.

Poses are SE(2) ``[x, y, yaw]`` (m, rad) in the robot base frame, states ``(n, 3)``.
"""
from __future__ import annotations

import numpy as np
import shapely

from planning.case import Case
from planning.geometry import within_reach, wrap_angle

#: Distance range (m) of a nudge's translation, and its largest turn (rad).
NUDGE_DISTANCE = (0.03, 0.08)
NUDGE_MAX_TURN = np.radians(30.0)
#: Clearance (m) a nudged or dropped object keeps from every other object and from the
#: workspace's edge.
CLEARANCE = 0.01
#: Offsets tried per object before another object is chosen.
NUDGE_TRIES = 60


def free_to_drop(case: Case, poses: np.ndarray, obj: int, pose) -> bool:
    """True when object ``obj`` at ``pose`` ``(3,)`` lies inside the workspace and within
    reach, at least ``CLEARANCE`` from the workspace edge and from the other objects at
    ``poses`` ``(n, 3)``."""
    ws = case.workspace
    footprint = case.objects[obj].footprint(np.asarray(pose, dtype=float))
    x0, y0, x1, y1 = footprint.bounds
    if (x0 < ws.x_min + CLEARANCE or y0 < ws.y_min + CLEARANCE
            or x1 > ws.x_max - CLEARANCE or y1 > ws.y_max - CLEARANCE):
        return False
    if not within_reach(np.asarray(pose)[None, :2], ws.reach)[0]:
        return False
    others = [case.objects[k].footprint(poses[k]) for k in range(case.n) if k != obj]
    return all(shapely.distance(footprint, o) >= CLEARANCE for o in others)


def nudged_pose(case: Case, poses: np.ndarray, rng: np.random.Generator,
                obj: int | None = None) -> tuple[int, np.ndarray] | None:
    """A nudge: ``(object index, new pose (3,))``, or ``None`` when no object can be moved
    (every offset tried collides or leaves the table).

    The object is ``obj`` or, when ``None``, drawn from ``rng``; then offsets are drawn
    (direction uniform, distance uniform in ``NUDGE_DISTANCE``, turn uniform within
    ``NUDGE_MAX_TURN``) until one satisfies :func:`free_to_drop`; other objects are tried
    in a random order after ``NUDGE_TRIES`` failures."""
    poses = np.asarray(poses, dtype=float)
    order = [obj] if obj is not None else list(rng.permutation(case.n))
    for i in order:
        for _ in range(NUDGE_TRIES):
            angle = rng.uniform(-np.pi, np.pi)
            dist = rng.uniform(*NUDGE_DISTANCE)
            turn = rng.uniform(-NUDGE_MAX_TURN, NUDGE_MAX_TURN)
            pose = poses[i] + np.array([dist * np.cos(angle), dist * np.sin(angle), turn])
            pose[2] = wrap_angle(pose[2])
            if free_to_drop(case, poses, int(i), pose):
                return int(i), pose
    return None
