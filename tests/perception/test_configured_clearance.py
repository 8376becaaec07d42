"""The suction point perception gives a built object keeps the configured cup's clearance
from its outline (``suction.cup_diameter_m``, ``suction.seal_margin_m`` plus
``PERCEPTION_SPARE_M``), not a figure derived by hand from the default cup."""
from __future__ import annotations

import numpy as np
import pytest
import yaml
from perception_synth import render_prisms
from shapely.geometry import Polygon

from app.cell_check import perception_clearance_of
from app.cli import main
from app.config import load_config
from perception.case_builder import build_case
from perception.frame_io import save_frame
from perception.shape_model import MIN_CENTROID_CLEARANCE, suction_point
from planning.arm.tool import PERCEPTION_SPARE_M
from planning.case import ObjectSpec
from planning.case_io import load_case
from robot.suction_model import SuctionModel

#: Legs (m) of a right triangle whose centroid lies 16 mm from its outline and whose
#: incentre (the pole of inaccessibility) 19.9 mm: the centroid is the suction point for
#: the default cup (13 mm), the incentre for a 30 mm cup with a 2 mm seal margin (21 mm).
LEG = 0.068
#: A 30 mm cup with a 2 mm seal margin.
WIDE = {"cup_diameter_m": 0.03, "seal_margin_m": 0.002}
#: How far (m) the built origin may lie from the true centroid or incentre (the outline
#: is perceived to about a pixel, 2 mm; the two points are 4 mm apart).
POINT_TOL = 0.0015


def _triangle() -> np.ndarray:
    tri = np.array([[0.0, 0.0], [LEG, 0.0], [0.0, LEG]])
    return tri - tri.mean(axis=0)          # centroid at the origin


def _incentre() -> np.ndarray:
    r = LEG * (2.0 - np.sqrt(2.0)) / 2.0
    return np.array([r, r]) - np.array([LEG, LEG]) / 3.0


def test_suction_point_follows_the_clearance_it_is_given():
    poly = Polygon(_triangle())
    wide = SuctionModel(**WIDE).clearance(PERCEPTION_SPARE_M)
    assert MIN_CENTROID_CLEARANCE == pytest.approx(0.013) and wide == pytest.approx(0.021)
    np.testing.assert_allclose(suction_point(poly), [0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(suction_point(poly, wide), _incentre(), atol=2e-4)


def test_the_configured_cup_sets_the_perceived_suction_point(tmp_path):
    """``cases from-frames --config``: a 30 mm cup moves a triangle's frame origin from its
    centroid to its incentre; ``build_case`` without the clearance keeps the default."""
    path = tmp_path / "cell.yaml"
    path.write_text(yaml.safe_dump({"suction": WIDE}))
    assert perception_clearance_of(load_config(str(path))) == pytest.approx(0.021)
    assert perception_clearance_of(load_config(None)) == MIN_CENTROID_CLEARANCE
    spec = ObjectSpec("tri", ("pick_place",), _triangle(), height=0.03, color=(0.2, 0.5, 0.8))
    start, goal = np.array([[0.03, -0.50, 0.0]]), np.array([[0.08, -0.45, 0.0]])
    frames = [save_frame(render_prisms((spec,), p, name=n), tmp_path / n)
              for p, n in ((start, "start"), (goal, "goal"))]
    origins = {}
    for name, extra in (("default", []), ("wide", ["--config", str(path)])):
        out = tmp_path / f"{name}.yaml"
        assert main(["cases", "from-frames", *map(str, frames), "--out", str(out),
                     *extra]) == 0
        built = load_case(out)
        # where the built object's frame origin lies on the true triangle (its frame)
        origins[name] = built.start[0][:2] - start[0, :2]
    np.testing.assert_allclose(origins["default"], [0.0, 0.0], atol=POINT_TOL)
    np.testing.assert_allclose(origins["wide"], _incentre(), atol=POINT_TOL)
    # the library's default is the default cup's
    direct = build_case(render_prisms((spec,), start, name="s"),
                        render_prisms((spec,), goal, name="g"))
    np.testing.assert_allclose(direct.case.start[0][:2] - start[0, :2], [0.0, 0.0],
                               atol=POINT_TOL)
