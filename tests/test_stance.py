"""After a drop, believe the camera: measured tops and tilts (perception.stance), the loop's
``toppled`` stop, and the fault campaign's per-run summary (benchmarks/fault_campaign.py)."""
from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from perception.heightmap import Grid, Heightmap
from perception.stance import (HEIGHT_TOLERANCE_M, TILT_TOLERANCE_DEG, is_flat, stance_of,
                               top_and_tilt)

REPO = Path(__file__).resolve().parents[1]


def _heightmap(height: np.ndarray, pixel=0.002) -> Heightmap:
    grid = Grid(x_min=0.0, y_min=0.0, pixel_size=pixel, rows=height.shape[0],
                cols=height.shape[1])
    return Heightmap(grid=grid, height=height.astype(np.float32),
                     color=np.zeros((*height.shape, 3), dtype=np.uint8))


def _square_mask(n=60, inner=(10, 50)) -> np.ndarray:
    mask = np.zeros((n, n), dtype=bool)
    mask[inner[0]:inner[1], inner[0]:inner[1]] = True
    return mask


def test_a_flat_top_is_measured_at_its_height_and_untilted():
    rng = np.random.default_rng(0)
    mask = _square_mask()
    h = np.where(mask, 0.05 + rng.normal(0, 0.001, mask.shape), 0.0)
    top, tilt = top_and_tilt(mask, _heightmap(h))
    assert abs(top - 0.05) < 0.003 and tilt < 2.0
    outline = np.array([[0.02, 0.02], [0.10, 0.02], [0.10, 0.10], [0.02, 0.10]])
    st = stance_of("box", mask, outline, _heightmap(h), 0.05, 0.0064)
    assert st.flat and st.to_dict()["model_m"] == 0.05


def test_a_tilted_top_or_a_wrong_height_is_off_its_base():
    mask = _square_mask()
    rows, cols = np.indices(mask.shape)
    x = (cols + 0.5) * 0.002
    tilted = np.where(mask, 0.03 + math.tan(math.radians(25)) * (x - 0.02), 0.0)
    top, tilt = top_and_tilt(mask, _heightmap(tilted))
    assert abs(tilt - 25.0) < 2.0 and tilt > TILT_TOLERANCE_DEG
    assert not is_flat(top, top, tilt)
    assert not is_flat(0.05 + 1.5 * HEIGHT_TOLERANCE_M, 0.05, 0.0)
    assert is_flat(0.05 + 0.5 * HEIGHT_TOLERANCE_M, 0.05, 0.0)
    assert not is_flat(0.05, 0.05, 0.0, area_ratio=1.5)  # a cylinder on its side


TALL = {"format": "remp-case/1", "name": "tall_topple",
        "workspace": {"x": [-0.3, 0.3], "y": [-0.7, -0.3]},
        "objects": [{"name": "tall", "primitives": ["pick_place"],
                     "polygon": [[-0.025, -0.02], [0.025, -0.02], [0.025, 0.02],
                                 [-0.025, 0.02]],
                     "height": 0.14, "model": {"type": "box"},
                     "start": [-0.15, -0.5, 0.0], "goal": [0.15, -0.5, 0.0]},
                    {"name": "low", "primitives": ["pick_place"],
                     "polygon": [[-0.03, -0.03], [0.03, -0.03], [0.03, 0.03], [-0.03, 0.03]],
                     "height": 0.04, "start": [0.0, -0.62, 0.0], "goal": [0.0, -0.40, 0.0]}]}


def test_a_toppled_object_stops_the_run_with_its_measured_height(tmp_path):
    """The tall box (0.05 x 0.04 x 0.14 m) lies on its side, as after a drop onto an edge
    (the simulator's own drops fall level and land on their base): the RGB-D observation
    measures its top at the box's 0.04 m side, not the model's 0.14 m, the run records
    ``toppled`` with the measured outline and stops with ``stop_reason: toppled`` before
    any motion (seeded camera noise)."""
    import yaml
    from scipy.spatial.transform import Rotation

    from app.run.loop import Episode, RgbdObserver, RunSettings
    from app.run.record import RunRecorder
    from planning.case_io import load_case
    from planning.cost import RobotTimeModel
    from planning.planners import PlannerOptions
    from robot.registry import create_robot

    (tmp_path / "tall.yaml").write_text(yaml.safe_dump(TALL, sort_keys=False))
    case = load_case(tmp_path / "tall.yaml")
    robot = create_robot("sim", case, seed=3)
    robot.connect()
    robot.home()
    scene = robot.scene
    body = scene.objects[0].body
    pos, quat = scene.client.getBasePositionAndOrientation(body)
    on_side = (Rotation.from_quat(quat) * Rotation.from_euler("x", 90, degrees=True)).as_quat()
    scene.client.resetBasePositionAndOrientation(body, [pos[0], pos[1], pos[2] + 0.05], on_side)
    robot._hold(1.5)
    assert math.degrees(scene.tilt(0)) > 80
    settings = RunSettings(planner="greedy", options=PlannerOptions(seed=0), max_actions=4)
    rec = RunRecorder(tmp_path / "run")
    try:
        summary = Episode(robot, case, settings, RgbdObserver(), rec, RobotTimeModel(),
                          draw_steps=False).run()
    finally:
        rec.close()
    events = [json.loads(line) for line in (tmp_path / "run" / "events.jsonl").read_text()
              .splitlines()]
    toppled = [e for e in events if e["event"] == "toppled"]
    assert summary["stop_reason"] == "toppled" and summary["actions"] == 0
    assert [e["object"] for e in toppled] == ["tall"]
    assert abs(toppled[0]["top_m"] - 0.04) < 0.006 and toppled[0]["model_m"] == 0.14
    assert not toppled[0]["flat"] and len(toppled[0]["footprint"]) >= 3
    assert "'tall' is off its base" in summary["error"]
    assert not any(e["event"] == "action_started" for e in events)


def _campaign():
    spec = importlib.util.spec_from_file_location("fault_campaign",
                                                  REPO / "benchmarks" / "fault_campaign.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(spec.name, module)  # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_the_campaign_draws_its_cases_and_parses_its_seeds():
    fc = _campaign()
    specs = [fc.campaign_spec(k) for k in range(30)]
    assert {s.n_objects for s in specs} == set(range(4, 11))
    assert {s.models for s in specs} == {"mixed", "prism"}
    assert {s.difficulty for s in specs} == {"normal", "hard"}
    assert fc.parse_seeds("0-3,7") == [0, 1, 2, 3, 7]
    with pytest.raises(ValueError):
        fc.parse_seeds("")


def test_the_campaign_summarises_a_run_directory(tmp_path):
    """Faults by kind, recoveries, collisions, a fault with no answer after it, toppled
    events and the extra actions per fault, from a hand-written run directory."""
    fc = _campaign()
    run = tmp_path / "run"
    run.mkdir()
    events = [{"event": "start"},
              {"event": "fault", "kind": "drop"}, {"event": "recovery", "outcome": "replanned"},
              {"event": "fault", "kind": "off_pose"}, {"event": "fault", "kind": "collision"},
              {"event": "recovery", "outcome": "gave_up"},
              {"event": "toppled", "object": "a"}, {"event": "stop", "reason": "robot_fault"}]
    (run / "events.jsonl").write_text("\n".join(json.dumps(e) for e in events) + "\n")
    (run / "summary.json").write_text(json.dumps(
        {"solved": False, "stop_reason": "robot_fault", "actions": 5, "error": "hit",
         "faults": {"count": 3, "recovered": 1}, "injected": {"count": 2}}))
    res = fc.summarize_run(run)
    assert res["faults_by_kind"] == {"drop": 1, "off_pose": 1, "collision": 1}
    assert (res["faults"], res["recovered"], res["collisions"], res["unanswered"],
            res["toppled"], res["injected"]) == (3, 1, 1, 1, 1, 2)
    assert fc.extra_actions_per_fault({**res, "solved": True}, {"solved": True, "actions": 2}) \
        == pytest.approx(1.0)
    assert fc.extra_actions_per_fault(res, {"solved": True, "actions": 2}) is None
    row = {"case": "c", "mode": "faults", "n_objects": 4, "models": "mixed",
           "difficulty": "hard", "workspace": "small", **res, "faults_by_kind": "drop:1",
           "extra_actions_per_fault": 1.0}
    table = fc.markdown([row])
    assert "| c | faults | 4 | mixed | hard | small | no | robot_fault | 5 |" in table
    assert "- faults: 0/1 solved, 3 faults, 1 recovered, 1 collisions, 1 unanswered" in table


def test_the_lift_clears_every_object_measured_on_its_base():
    """An object the loop goes on with is measured at most ``HEIGHT_TOLERANCE_M`` above its
    model (taller is ``toppled``, the run stops); the transfer carries the held object's
    bottom ``lift_clearance`` above the tallest model, so above every measured top too."""
    from planning.actions import Action
    from planning.arm.phases import plan_action
    from planning.case_io import case_from_dict
    from planning.cost import RobotTimeModel

    model = RobotTimeModel()
    assert HEIGHT_TOLERANCE_M < model.lift_clearance
    case = case_from_dict(TALL)
    low = case.objects[1]
    action = Action("pick_place", 1, np.array([case.start[1], case.goal[1]]))
    transfer = next(p for p in plan_action(action, case, model) if p.name == "transfer")
    bottom = transfer.segments[-1].end.xyz[2] - model.table_z - low.grasp_height
    tallest_measured = max(o.height for o in case.objects) + HEIGHT_TOLERANCE_M
    assert bottom - tallest_measured >= model.lift_clearance - HEIGHT_TOLERANCE_M > 0


def test_the_campaign_reads_back_its_csv(tmp_path):
    import csv

    fc = _campaign()
    row = {"case": "c", "mode": "clean", "n_objects": 4, "models": "prism",
           "difficulty": "normal", "workspace": "strip", "solved": False,
           "stop_reason": "no_plan", "actions": 0, "faults": 1, "faults_by_kind": "drop:1",
           "recovered": 1, "collisions": 0, "unanswered": 0, "toppled": 0, "injected": 1,
           "extra_actions_per_fault": "", "wall_s": 12.5, "error": ""}
    with open(tmp_path / "results.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=fc.FIELDS)
        writer.writeheader()
        writer.writerow(row)
    back = fc.read_rows(tmp_path / "results.csv")
    assert back == [{**row, "solved": False, "extra_actions_per_fault": None}]
    assert "| c | clean | 4 | prism | normal | strip | no | no_plan | 0 |" in fc.markdown(back)
