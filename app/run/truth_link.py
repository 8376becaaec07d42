"""A case built from images judged against the true case it was made from (simulated
cells, ``remp-app run --shapes-from-image``).

Each built object is paired with the true object whose start footprint it overlaps
most; its primitives and the goal tolerance can be taken from the truth (what a user
would label by hand on the overlay); a built object's frame sits on its true object at
the fixed SE(2) offset ``inv(true_start) ∘ built_start`` measured at the start
(:func:`planning.geometry.se2_compose`); the verdict and the reported errors use the
true geometry.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from shapely.geometry import Polygon

from perception.pose_fit import nearest_equivalent, yaw_ambiguities
from planning.case import Case, yaw_error
from planning.geometry import se2_compose, se2_inverse, transform_vertices


def footprint_iou(a_poly: np.ndarray, a_pose, b_poly: np.ndarray, b_pose) -> float:
    """IoU of two placed polygons (object frames ``(m, 2)`` at ``[x, y, yaw]``)."""
    pa = Polygon(transform_vertices(a_poly, a_pose))
    pb = Polygon(transform_vertices(b_poly, b_pose))
    union = pa.union(pb).area
    return float(pa.intersection(pb).area / union) if union > 0 else 0.0


@dataclasses.dataclass(frozen=True)
class TruthLink:
    """How a built case sits on the true one.

    Attributes:
        world_index: ``(n_built,)`` the true object of each built object.
        offsets: ``(n_built, 3)`` built frame in the true object's frame (SE(2)).
        start_iou: ``(n_built,)`` IoU of the built footprint with the true one at the start.
    """

    world_index: np.ndarray
    offsets: np.ndarray
    start_iou: np.ndarray

    def to_built(self, world_poses: np.ndarray) -> np.ndarray:
        """True poses ``(n_true, 3)`` -> poses of the built objects' frames ``(n_built, 3)``."""
        return np.array([se2_compose(world_poses[i], off)
                         for i, off in zip(self.world_index, self.offsets)])


def link_to_truth(built: Case, truth: Case, true_start: np.ndarray) -> TruthLink:
    """Pair each built object with the true object its start footprint overlaps most.

    Raises:
        ValueError: when two built objects overlap the same true object most (the
            segmentation merged or split objects); the caller reports it.
    """
    n = built.n
    world_index = np.zeros(n, dtype=int)
    ious = np.zeros(n)
    for k, (obj, pose) in enumerate(zip(built.objects, built.start)):
        scores = [footprint_iou(obj.polygon, pose, t.polygon, tp)
                  for t, tp in zip(truth.objects, true_start)]
        world_index[k] = int(np.argmax(scores))
        ious[k] = max(scores)
    if len(set(world_index.tolist())) != n:
        raise ValueError("two built objects lie on the same true object")
    offsets = np.array([se2_compose(se2_inverse(true_start[i]), built.start[k])
                        for k, i in enumerate(world_index)])
    return TruthLink(world_index=world_index, offsets=offsets, start_iou=ious)


def label_from_truth(built: Case, truth: Case, link: TruthLink) -> Case:
    """``built`` with each object's primitives taken from its true object and the true
    case's goal tolerance (what a user labels by hand on the overlay)."""
    objects = tuple(dataclasses.replace(obj, primitives=truth.objects[i].primitives)
                    for obj, i in zip(built.objects, link.world_index))
    return dataclasses.replace(built, objects=objects, tolerance=truth.tolerance)


def shape_report(built: Case, truth: Case, link: TruthLink) -> dict:
    """Per built object: its true object, the IoU of the built polygon with the true
    footprint at the start, and the goal-pose error (the built goal against the true goal
    carried to the built frame; mm and degrees, yaw modulo the built symmetry)."""
    out = {}
    for k, obj in enumerate(built.objects):
        i = int(link.world_index[k])
        expected = se2_compose(truth.goal[i], link.offsets[k])
        d = built.goal[k, :2] - expected[:2]
        dyaw = float(np.degrees(yaw_error(built.goal[k, 2], expected[2], obj.symmetry)))
        out[obj.name] = {"true_object": truth.objects[i].name,
                         "start_iou": round(float(link.start_iou[k]), 4),
                         "goal_error_mm": round(1000 * float(math.hypot(*d)), 2),
                         "goal_error_deg": round(dyaw, 2)}
    return out


def true_verdict(truth: Case, world_poses: np.ndarray, look_alike_iou: float = 0.95
                 ) -> dict:
    """The true objects at ``world_poses`` against the true goal, as far as images can
    state it.

    A goal image cannot say which of the yaws that look the same is meant (a rectangle,
    declared without symmetry, turned half round). The yaws that look the same are the
    rotations under which the true outline overlaps itself by at least
    ``look_alike_iou`` (:func:`perception.pose_fit.yaw_ambiguities`): the criterion by
    which the case builder declares a symmetry (``case_building.symmetry_iou``). Each
    object is judged against the equivalent of its goal pose nearest to where it ended
    (``solved``, ``final_errors``); ``solved_exact_yaw`` and ``dyaw_exact_deg`` hold the
    case's literal goal test, which an image-defined task cannot be held to.
    """
    errors = {}
    equivalent_goal = np.array(truth.goal, dtype=float)
    for i, obj in enumerate(truth.objects):
        equivalent_goal[i] = nearest_equivalent(truth.goal[i], obj.polygon, obj.symmetry,
                                                yaw_ambiguities(obj.polygon, look_alike_iou),
                                                float(world_poses[i, 2]))
        d = world_poses[i] - equivalent_goal[i]
        errors[obj.name] = {
            "dx": float(d[0]), "dy": float(d[1]),
            "dyaw_deg": float(np.degrees(yaw_error(world_poses[i, 2], equivalent_goal[i, 2],
                                                   obj.symmetry))),
            "dyaw_exact_deg": float(np.degrees(yaw_error(world_poses[i, 2], truth.goal[i, 2],
                                                         obj.symmetry)))}
    judged = dataclasses.replace(truth, goal=equivalent_goal)
    return {"solved": judged.is_solved(world_poses),
            "solved_exact_yaw": truth.is_solved(world_poses), "final_errors": errors}
