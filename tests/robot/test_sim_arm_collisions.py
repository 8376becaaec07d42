"""Whole-arm collisions in the simulator: a link other than the cup that hits an object is
a fault that names the link and the object, and the run records both."""
from __future__ import annotations

import json
import math

import pytest
import yaml

from planning.actions import Action
from planning.case_io import load_case
from robot.errors import UnexpectedCollisionError

#: The chip's top (m) and the ring of towers around it: 12 towers, 3.5 cm wide, their
#: centres 9 cm from the chip's, so that the gaps between them (1.2 cm) are narrower than
#: the camera housing (2.9 cm), which reaches 3.8-16.2 cm out from the tool axis and
#: hangs 8 cm above the cup tip.
CHIP_HEIGHT = 0.02
RING_RADIUS = 0.09
TOWERS = 12
#: Towers taller than the housing when the cup seals on the chip, but below the approach
#: height (0.13 m), so that only the descent can hit them; and towers too low to reach it.
TALL, LOW = 0.12, 0.02


def tower_case(path, tower_height: float):
    """A pick-n-place chip inside a ring of towers that never move."""
    def square(h):
        return [[-h, -h], [h, -h], [h, h], [-h, h]]

    cx, cy = 0.05, -0.50
    objects = [{"name": "chip", "primitives": ["pick_place"], "polygon": square(0.02),
                "height": CHIP_HEIGHT, "symmetry": 4, "start": [cx, cy, 0.0],
                "goal": [0.30, -0.40, 0.0]}]
    for k in range(TOWERS):
        a = 2 * math.pi * k / TOWERS
        pose = [cx + RING_RADIUS * math.cos(a), cy + RING_RADIUS * math.sin(a), a]
        objects.append({"name": f"tower{k}", "primitives": ["pick_place"],
                        "polygon": square(0.0175), "height": tower_height, "symmetry": 4,
                        "start": pose, "goal": pose})
    doc = {"format": "remp-case/1", "name": "towers", "frame": "robot_base",
           "workspace": {"x": [-0.36, 0.42], "y": [-0.76, -0.24]},
           "tolerance": {"position": 0.015, "angle_deg": 10.0}, "objects": objects}
    path.write_text(yaml.safe_dump(doc))
    return load_case(path)


@pytest.mark.parametrize("tower_height", [TALL, LOW])
def test_the_camera_housing_hitting_a_tall_object_is_a_fault_naming_both(tmp_path,
                                                                         tower_height):
    from robot.sim.backend import SimRobot

    case = tower_case(tmp_path / "towers.yaml", tower_height)
    with SimRobot(case) as robot:
        action = Action.pick_place(0, case.start[0], case.goal[0])
        if tower_height == LOW:  # the same motion with the towers below the housing
            robot.execute(action)
            return
        with pytest.raises(UnexpectedCollisionError) as fault:
            robot.execute(action)
    assert fault.value.link == "camera"
    assert fault.value.hit.startswith("tower")
    assert "camera" in str(fault.value) and fault.value.hit in str(fault.value)


def test_the_planners_refuse_what_the_simulator_would_hit(tmp_path):
    """The tool-stack check (planning.arm.tool_stack) agrees with the simulator's arm: in
    the ring of tall towers no wrist yaw clears the chip's pick, so the run plans nothing
    and stops before any motion (``no_plan``, no fault); with the low towers the default
    yaw clears."""
    from app.cli import main
    from planning.arm.tool_stack import choose_wrist_yaw

    for height, ok in ((TALL, False), (LOW, True)):
        case = tower_case(tmp_path / f"towers_{height}.yaml", height)
        action = Action.pick_place(0, case.start[0], case.goal[0])
        choice = choose_wrist_yaw(action, case, case.start)
        assert choice.ok is ok and choice.default.ok is ok
        if not ok:
            assert choice.default.hit[0] == "camera"
    out = tmp_path / "run"
    code = main(["run", "--robot", "sim", "--case", str(tmp_path / f"towers_{TALL}.yaml"),
                 "--perception", "truth", "--no-images", "--out", str(out)])
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert code == 1 and not [e for e in events if e["event"] == "fault"]
    assert not [e for e in events if e["event"] == "action_started"]
    assert json.loads((out / "summary.json").read_text())["stop_reason"] == "no_plan"
