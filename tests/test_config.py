"""The YAML configuration: defaults, overrides, one-line errors naming file and field."""
from __future__ import annotations

import pytest

from app.config import given_keys, load_config
from planning.errors import BadInputError


def test_defaults():
    cfg = load_config(None)
    # None: the action limit is derived from each case (planning.planners.default_max_actions)
    assert cfg.planning.margin == 0.004 and cfg.planning.max_actions is None
    assert cfg.robot_time.push_speed < cfg.robot_time.tool_speed


def test_overrides(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("planning: {margin: 0.002}\nrobot_time: {home: [0.0, -0.4, 0.5], push_speed: 0.05}\n")
    cfg = load_config(p)
    assert cfg.planning.margin == 0.002 and cfg.planning.max_actions is None
    assert cfg.robot_time.home == (0.0, -0.4, 0.5) and cfg.robot_time.push_speed == 0.05


def test_perception_section(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("perception: {pixel_size: 0.003, sam_checkpoint: /models/sam_vit_b.pth}\n")
    cfg = load_config(p)
    assert cfg.perception.pixel_size == 0.003
    assert cfg.perception.sam_checkpoint == "/models/sam_vit_b.pth"
    assert cfg.perception.sam_model_type == "vit_t"


def test_ur5e_section(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("ur5e: {host: 127.0.0.1, suction_pin: 3, suction_tool_output: false}\n")
    cfg = load_config(p)
    assert (cfg.ur5e.host, cfg.ur5e.suction_pin, cfg.ur5e.suction_tool_output) == (
        "127.0.0.1", 3, False)
    assert cfg.ur5e.primary_port == 30001 and cfg.ur5e.dashboard_port == 29999


@pytest.mark.parametrize("text, field", [
    ("planing: {}\n", "planing"),
    ("planning: {margn: 1}\n", "planning.margn"),
    ("planning: {margin: fast}\n", "planning.margin"),
    ("planning: {max_actions: 2.5}\n", "planning.max_actions"),
    ("planning: {max_actions: -1}\n", "planning.max_actions"),
    ("planning: {max_actions: many}\n", "planning.max_actions"),
    ("robot_time: {home: [0, 1]}\n", "robot_time.home"),
    ("perception: {pixel_size: -1}\n", "perception.pixel_size"),
    ("perception: {sam_model_type: 3}\n", "perception.sam_model_type"),
    ("perception: {sam_checkpoint: [a]}\n", "perception.sam_checkpoint"),
    ("ur5e: {host: 10}\n", "ur5e.host"),
    ("ur5e: {primary_port: 30001.5}\n", "ur5e.primary_port"),
    ("ur5e: {suction_tool_output: 1}\n", "ur5e.suction_tool_output"),
    ("cell: {home: [0, 0.5]}\n", "cell.home"),
    ("cell: {home: [0, 0.5, x]}\n", "cell.home"),
    ("cell: {home_yaw_deg: north}\n", "cell.home_yaw_deg"),
    ("cell: {home: [0, -0.5, 0.45]}\nrobot_time: {home: [0, -0.4, 0.45]}\n", "cell.home"),
    ("safety: {max_tool_speed: -1}\n", "safety.max_tool_speed"),
    ("robot_time: {table_z: .nan}\n", "robot_time.table_z"),
    ("robot_time: {table_z: low}\n", "robot_time.table_z"),
    ("robot_time: {table_z: 2.0}\n", "robot_time.table_z"),
    ("ur5e: {speed_fraction: 0.0}\n", "ur5e.speed_fraction"),
    ("ur5e: {speed_fraction: 1.5}\n", "ur5e.speed_fraction"),
    ("loopback: {remote_control: no_way}\n", "loopback.remote_control"),
    ("loopback: {robot_mode: BOOTING}\n", "loopback.robot_mode"),
    ("loopback: {unlock_lockout_s: -1}\n", "loopback.unlock_lockout_s"),
    ("recovery: {unlock_protective_stops: 1}\n", "recovery.unlock_protective_stops"),
])
def test_errors_name_file_and_field(tmp_path, text, field):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(BadInputError) as info:
        load_config(p)
    msg = info.value.one_line()
    assert "bad.yaml" in msg and f"field '{field}'" in msg


def test_cell_home_reaches_the_time_model(tmp_path):
    import math

    from planning.case import Workspace

    p = tmp_path / "cell.yaml"
    p.write_text("cell: {workspace: [-0.4, 0.4, 0.25, 0.85], home: [0.0, 0.5, 0.4], "
                 "home_yaw_deg: -90, observe_height: 0.5}\n")
    cfg = load_config(p)
    ws = Workspace(*cfg.cell.workspace)
    assert tuple(cfg.robot_time.home_for(ws)) == (0.0, 0.5, 0.4)
    assert cfg.robot_time.home_yaw_for(ws) == pytest.approx(-math.pi / 2)
    assert cfg.cell.observe_height == 0.5
    # without overrides the home follows the workspace
    q = tmp_path / "plain.yaml"
    q.write_text("cell: {workspace: [-0.4, 0.4, 0.25, 0.85]}\n")
    plain = load_config(q)
    assert tuple(plain.robot_time.home_for(ws)) == pytest.approx((0.0, 0.55, 0.45))



def test_a_slower_envelope_slows_the_time_model_lines(tmp_path):
    p = tmp_path / "slow.yaml"
    p.write_text("safety: {max_joint_speed: 2.5}\n")
    assert load_config(p).robot_time.max_joint_rate == 2.5
    assert load_config(None).robot_time.max_joint_rate == 3.0


def test_a_table_below_the_base_lowers_the_safety_box_floor(tmp_path):
    """``robot_time.table_z`` may be negative; without ``safety.box`` its floor follows
    the table (0.05 m below it); a given box is kept as it is."""
    p = tmp_path / "c.yaml"
    p.write_text("robot_time: {table_z: -0.25}\n")
    cfg = load_config(p)
    assert cfg.robot_time.table_z == -0.25
    assert cfg.safety.box[4] == pytest.approx(-0.30) and cfg.safety.box[5] == 1.0
    p.write_text("robot_time: {table_z: -0.25}\nsafety: {box: [-0.5, 0.5, -0.9, 0.1, -0.4, 0.8]}\n")
    assert load_config(p).safety.box == (-0.5, 0.5, -0.9, 0.1, -0.4, 0.8)
    assert load_config(None).safety.box[4] == -0.05


def test_the_file_keys_given_and_the_new_sections(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("cell: {workspace: [-0.3, 0.3, -0.7, -0.3]}\n"
                 "ur5e: {speed_fraction: 0.25}\n"
                 "loopback: {remote_control: false, robot_mode: POWER_OFF}\n"
                 "recovery: {unlock_protective_stops: true}\n")
    cfg = load_config(p)
    assert "cell.workspace" in given_keys(p) and "cell.home" not in given_keys(p)
    assert given_keys(None) == frozenset()
    assert cfg.ur5e.speed_fraction == 0.25 and cfg.recovery.unlock_protective_stops
    assert not cfg.loopback.remote_control and cfg.loopback.robot_mode == "POWER_OFF"
    assert not load_config(None).recovery.unlock_protective_stops


def test_the_cell_example_loads_and_sets_every_key_of_every_section():
    """``docs/cell.example.yaml`` (the walkthrough's example, docs/real-cell.md) loads and
    sets every section of :class:`AppConfig` and every field of each, so a new key
    cannot leave the example behind silently; its controller is a placeholder name."""
    from dataclasses import fields
    from pathlib import Path

    import yaml

    from app.config import SECTIONS, AppConfig, section_keys

    path = Path(__file__).resolve().parent.parent / "docs" / "cell.example.yaml"
    cfg = load_config(path)
    raw = yaml.safe_load(path.read_text())
    assert set(raw) == set(SECTIONS)
    defaults = AppConfig()
    for name in SECTIONS:
        expected = set(section_keys(getattr(defaults, name)))
        assert set(raw[name]) == expected, name
        # a field left out is copied from a section that exists (robot_time.tool: tool)
        for f in fields(getattr(defaults, name)):
            assert f.name in expected or f.metadata["from_section"] in SECTIONS
    assert given_keys(path) == frozenset(f"{s}.{k}" for s in SECTIONS for k in raw[s])
    assert cfg.ur5e.host == "ur5e.example"
    assert cfg.cell.workspace == tuple(raw["cell"]["workspace"])
