"""Footprints in simulator frames without a case: a bowl seen from the side of the image
(its near rim, cut off by depth steps on both sides, must not become an object or leave
the footprint open), a cylinder and a box; a small object in a bigger one's shadow."""
from __future__ import annotations

import numpy as np
import pytest

from app.run.truth_link import footprint_iou
from perception.pipeline import perceive
from perception.shape_model import estimate_shape
from planning.case_io import case_from_dict
from planning.object_models import rectangle_polygon, round_polygon

#: Built outline against the true footprint, every object.
MIN_IOU = 0.90


def _case():
    def obj(name, polygon, height, pose, model):
        return {"name": name, "primitives": ["pick_place"], "polygon": np.round(polygon, 5).tolist(),
                "height": height, "start": pose, "goal": pose, "model": model}
    return case_from_dict({
        "format": "remp-case/1", "name": "edge_bowls",
        "workspace": {"x": [-0.36, 0.42], "y": [-0.76, -0.24]},
        "objects": [
            # bowls towards the corners of the view, where the camera sees under their rims
            # a deep bowl in the corner of the view (from `cases generate --models mixed
            # --seed 0`, the second 6-object case): its near rim is a strip between two
            # depth steps in the image
            obj("bowl_ne", round_polygon(0.061), 0.066, [0.3363, -0.408, 0.1266],
                {"type": "bowl"}),
            obj("bowl_sw", round_polygon(0.08), 0.07, [-0.27, -0.66, 0.0], {"type": "bowl"}),
            obj("cyl", round_polygon(0.04), 0.10, [-0.05, -0.40, 0.0], {"type": "cylinder"}),
            obj("box", rectangle_polygon(0.12, 0.07), 0.06, [0.10, -0.62, 0.5], {"type": "box"}),
        ]}, "edge_bowls.yaml")


@pytest.mark.parametrize("seed", [0])
def test_bowls_at_the_edge_of_the_view_are_whole(seed):
    from robot.registry import capture_arrangement
    case = _case()
    frame, truth = capture_arrangement("sim", case, case.start, seed=seed)
    result = perceive(frame, None, strict=False, workspace=case.workspace.bounds)
    assert len(result.objects) == case.n
    for o in result.objects:
        shape = estimate_shape(o.mask, result.heightmap)
        best = max(footprint_iou(shape.polygon, shape.pose, t.polygon, p)
                   for t, p in zip(case.objects, truth))
        assert best >= MIN_IOU, (shape.pose, best)


def test_a_small_object_in_a_big_ones_shadow_stays_apart():
    """The packaged gen_8_a at its goal: a star beside a taller convex object, their
    gap in the convex one's occlusion shadow; without a case, eight objects."""
    from planning.case_io import resolve_case
    from robot.registry import capture_arrangement
    case = resolve_case("gen_8_a")
    frame, _ = capture_arrangement("sim", case, case.goal)
    result = perceive(frame, None, strict=False, workspace=case.workspace.bounds)
    assert len(result.objects) == case.n
