"""``planning.generator.workspaces`` and ``workspace="mixed"``: the tables, their reach, the draw."""
from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from planning.arm.mounts import T_flange_tool
from planning.case import PAPER_WORKSPACE
from planning.cost import RobotTimeModel
from planning.errors import BadInputError
from planning.generator.random_cases import (GeneratorParams, generate_case, generate_cases,
                                             params_from_meta)
from planning.generator.workspaces import (HARD_AREA_PER_OBJECT, MAX_CORNER_RADIUS, MIN_NEAR_RADIUS,
                                           NORMAL_AREA_PER_OBJECT, WORKSPACES, corner_radii,
                                           draw_workspace, eligible_workspaces, workspace_area)
from robot.reach import check_case_reach

HARD = GeneratorParams(difficulty="hard")


def test_the_catalogue_holds_the_papers_table_and_varied_others():
    assert WORKSPACES["paper"] == PAPER_WORKSPACE
    areas = [workspace_area(b) for b in WORKSPACES.values()]
    assert min(areas) < 0.5 * max(areas)                  # sizes differ
    aspects = [max(b[1] - b[0], b[3] - b[2]) / min(b[1] - b[0], b[3] - b[2])
               for b in WORKSPACES.values()]
    assert min(aspects) == pytest.approx(1.0) and max(aspects) > 3.0
    for name, bounds in WORKSPACES.items():
        near, far = corner_radii(bounds)
        if name != "paper":
            assert near >= MIN_NEAR_RADIUS - 1e-9 and far <= MAX_CORNER_RADIUS + 1e-9, name


def test_corner_radii():
    assert corner_radii((1.0, 2.0, -1.0, 1.0)) == pytest.approx((1.0, np.hypot(2, 1)))
    assert corner_radii((-0.5, 0.5, 0.3, 0.4)) == pytest.approx((0.3, np.hypot(0.5, 0.4)))


@pytest.mark.parametrize("name", sorted(WORKSPACES))
def test_a_hard_case_on_every_table_is_within_the_arms_reach(name):
    case = generate_case(8, 1, WORKSPACES[name], params=HARD)
    assert case.workspace.bounds == WORKSPACES[name]
    checked = check_case_reach(case, RobotTimeModel(), T_flange_tool())
    assert checked.workspace.reach is not None


def test_eligibility_and_draw():
    assert eligible_workspaces(4, NORMAL_AREA_PER_OBJECT["prism"]) == list(WORKSPACES)
    big = eligible_workspaces(20, NORMAL_AREA_PER_OBJECT["prism"])
    assert set(big) == {"paper", "large_behind"}
    assert eligible_workspaces(40, 0.02) == ["large_behind"]     # none large enough: the largest
    assert eligible_workspaces(20, 0.0) == list(WORKSPACES)
    assert "small" in eligible_workspaces(16, HARD_AREA_PER_OBJECT)
    assert set(eligible_workspaces(20, HARD_AREA_PER_OBJECT)) == set(WORKSPACES) - {"small"}
    draws = Counter(draw_workspace(np.random.default_rng(s), 6, 0.0)[0] for s in range(300))
    assert set(draws) == set(WORKSPACES)
    assert min(draws.values()) > 20


def test_mixed_workspaces_are_drawn_per_case_and_recorded():
    cases = generate_cases(4, 4, seed=1, workspace="mixed", params=HARD)
    names = [c.meta["generator"]["workspace_name"] for c in cases]
    assert len(set(names)) >= 3
    for case, name in zip(cases, names):
        assert case.workspace.bounds == WORKSPACES[name]
        assert tuple(case.meta["generator"]["workspace"]) == WORKSPACES[name]
    # case k keeps its table whatever the count
    assert [c.meta["generator"]["workspace_name"]
            for c in generate_cases(4, 2, seed=1, workspace="mixed", params=HARD)] == names[:2]
    # regenerated from its file
    g = cases[0].meta["generator"]
    again = generate_case(g["n_objects"], g["seed"], "mixed", name=cases[0].name,
                          params=params_from_meta(cases[0].meta))
    assert again.meta == cases[0].meta


def test_normal_mixed_cases_use_only_tables_large_enough():
    cases = generate_cases(15, 3, seed=0, workspace="mixed")
    allowed = eligible_workspaces(15, NORMAL_AREA_PER_OBJECT["prism"])
    assert all(c.meta["generator"]["workspace_name"] in allowed for c in cases)
    assert all(c.meta["difficulty"] == "normal" for c in cases)


def test_unknown_workspace_word_is_bad_input():
    with pytest.raises(BadInputError, match="mixed"):
        generate_case(4, 0, "round")
