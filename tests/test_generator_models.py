"""``GeneratorParams(models="mixed")`` / ``cases generate --models mixed``: cylinders, boxes
and bowls with matching polygons, feasible by construction; prism output unchanged."""
from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
import yaml

from app.cli import main
from planning.case_io import case_from_dict, dump_case, load_case, resolve_case
from planning.generator.models import ModelMix
from planning.generator.random_cases import (GeneratorParams, generate_case,
                                             generate_case_with_witness, is_push_only,
                                             params_from_meta)
from planning.generator.shapes import area, diameter
from planning.object_models import rectangle_fit, round_fit, solid_volume
from planning.validator import validate_actions

MIXED = GeneratorParams(models="mixed")


@pytest.fixture(scope="module")
def mixed():
    return [generate_case_with_witness(n, seed, params=MIXED) for n in (3, 6) for seed in (0, 1)]


def test_every_case_has_all_three_types_with_matching_polygons(mixed):
    mix = ModelMix()
    for case, _ in mixed:
        assert Counter(o.model_type for o in case.objects).keys() == {"cylinder", "box", "bowl"}
        for o in case.objects:
            kind = o.model_type
            assert o.name.startswith(kind)
            if kind == "box":
                _, (length, width), _, corner = rectangle_fit(o.polygon)
                assert len(o.polygon) == 4 and corner < 1e-6 and o.symmetry == 2
                assert mix.box_length[0] - 1e-9 <= max(length, width) <= mix.box_length[1] + 1e-9
                assert min(length, width) >= MIXED.min_side - 1e-9
                assert mix.box_height[0] <= o.height <= mix.box_height[1]
            else:
                centre, radius, _ = round_fit(o.polygon)
                assert len(o.polygon) == 32 and o.symmetry == 32
                assert np.hypot(*centre) < 1e-6
                r_range, h_range = ((mix.cylinder_radius, mix.cylinder_height) if kind == "cylinder"
                                    else (mix.bowl_radius, mix.bowl_height))
                assert r_range[0] - 1e-4 <= radius <= r_range[1] + 1e-4
                assert h_range[0] <= o.height <= h_range[1]


def test_mixed_cases_are_feasible_by_construction(mixed):
    for case, witness in mixed:
        report = validate_actions(case, witness)
        assert report.valid and report.solved, report.errors
        assert not case.at_goal(case.start).any()


def test_push_only_rule_uses_the_solid_volume(mixed):
    for case, _ in mixed:
        for o in case.objects:
            want = is_push_only(area(o.polygon), o.height, diameter(o.polygon), MIXED,
                                volume=solid_volume(o))
            assert o.push_only == want, o.name
    bowls = [o for case, _ in mixed for o in case.objects if o.model_type == "bowl"]
    # a bowl's shell is light although its footprint times its height is not
    assert any(not b.push_only and is_push_only(area(b.polygon), b.height,
                                                diameter(b.polygon), MIXED) for b in bowls)


def test_mixed_is_deterministic_round_trips_and_regenerates_from_meta(mixed):
    case = mixed[0][0]
    assert dump_case(generate_case(3, 0, params=MIXED)) == dump_case(case)
    assert dump_case(case_from_dict(yaml.safe_load(dump_case(case)), "x")) == dump_case(case)
    params = params_from_meta(case.meta)
    assert params == MIXED
    assert case.meta["generator"]["params"]["models"] == "mixed"


def test_prism_output_is_unchanged():
    case = generate_case(5, 6, name="demo")
    assert "models" not in case.meta["generator"]["params"]
    assert "model_mix" not in case.meta["generator"]["params"]
    assert all(o.model is None for o in case.objects)
    # the packaged demo was generated before models existed: same seed, same file
    assert dump_case(case) == dump_case(resolve_case("demo"))
    assert params_from_meta(case.meta) == GeneratorParams()


def test_unknown_model_set_is_bad_input():
    from planning.errors import BadInputError
    with pytest.raises(BadInputError, match="models"):
        GeneratorParams(models="spheres")


def test_cli_generates_mixed_cases(tmp_path):
    out = tmp_path / "mixed"
    assert main(["cases", "generate", "--objects", "4", "--count", "2", "--seed", "1",
                 "--models", "mixed", "--out", str(out)]) == 0
    files = sorted(out.glob("*.yaml"))
    assert len(files) == 2
    for f in files:
        case = load_case(f)
        assert {o.model_type for o in case.objects} == {"cylinder", "box", "bowl"}
        assert all("model" in o for o in yaml.safe_load(f.read_text())["objects"])
    assert main(["cases", "validate", *map(str, files)]) == 0
    plain = tmp_path / "plain"
    assert main(["cases", "generate", "--objects", "4", "--count", "1", "--seed", "1",
                 "--out", str(plain)]) == 0
    assert "model:" not in next(plain.glob("*.yaml")).read_text()
