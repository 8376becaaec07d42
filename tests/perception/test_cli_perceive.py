"""``remp-app perceive`` and ``remp-app record`` through the CLI entry point."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from perception.frame_io import load_frame, load_ground_truth

FRAMES_DIR = Path(__file__).resolve().parents[1] / "data" / "frames"


def test_perceive_with_case_writes_scene_and_overlay(tmp_path, capsys):
    d = FRAMES_DIR / "touching"
    out_json, out_png = tmp_path / "scene.json", tmp_path / "overlay.png"
    rc = main(["perceive", str(d), "--case", str(d / "case.yaml"), "--json", str(out_json),
               "--out", str(out_png)])
    assert rc == 0
    doc = json.loads(out_json.read_text())
    assert doc["format"] == "remp-scene/1" and doc["frame"] == "touching"
    assert {o["name"] for o in doc["objects"]} == set(load_ground_truth(d).names)
    assert out_png.stat().st_size > 1000
    assert "red_box" in capsys.readouterr().out


def test_perceive_without_case_names_objects(tmp_path):
    rc = main(["perceive", str(FRAMES_DIR / "rotated"), "--json", str(tmp_path / "s.json")])
    assert rc == 0
    doc = json.loads((tmp_path / "s.json").read_text())
    assert [o["name"] for o in doc["objects"]] == [f"obj{i}" for i in range(5)]


def test_perceive_wrong_case_is_not_found(tmp_path, capsys):
    rc = main(["perceive", str(FRAMES_DIR / "touching"), "--case",
               str(FRAMES_DIR / "nonconvex" / "case.yaml")])
    assert rc == 1
    assert "missing" in capsys.readouterr().out


def test_perceive_bad_frame_is_bad_input(tmp_path, capsys):
    d = tmp_path / "broken"
    shutil.copytree(FRAMES_DIR / "border", d)
    (d / "depth.png").unlink()
    assert main(["perceive", str(d)]) == 2
    err = capsys.readouterr().err
    assert "depth.png" in err and "missing file" in err and err.count("\n") == 1


def test_record_sim_frame_round_trips(tmp_path):
    pytest.importorskip("pybullet")
    out = tmp_path / "rec"
    assert main(["record", "--robot", "sim", "--case", "demo", "--state", "goal",
                 "--out", str(out)]) == 0
    frame = load_frame(out)
    gt = load_ground_truth(out)
    assert frame.name == "rec" and frame.depth.shape == (480, 848)
    assert Path(gt.case).is_file()
    from planning.case_io import resolve_case
    case = resolve_case("demo")
    assert gt.names == case.names
    assert np.allclose(gt.poses[:, :2], case.goal[:, :2], atol=0.003)
    assert main(["perceive", str(out), "--case", "demo"]) == 0
