"""The remp-app command line end to end on real files: exit codes, outputs, errors."""
from __future__ import annotations

import csv
import json

import pytest
import yaml

from app.cli import main
from planning.case_io import load_case

#: Shift (m) along y that puts the small case where the arm reaches it (0.25-0.65 m in
#: front of the base; the fixture's own table starts at the base axis).
REACHABLE_SHIFT_Y = -0.65


def reachable(case_dict: dict) -> dict:
    """``case_dict`` moved by ``REACHABLE_SHIFT_Y``: the same task, inside the arm's reach."""
    case_dict["workspace"]["y"] = [v + REACHABLE_SHIFT_Y for v in case_dict["workspace"]["y"]]
    for obj in case_dict["objects"]:
        for key in ("start", "goal"):
            obj[key][1] += REACHABLE_SHIFT_Y
    return case_dict


@pytest.fixture
def small_yaml(tmp_path, case_dict):
    p = tmp_path / "small.yaml"
    p.write_text(yaml.safe_dump(reachable(case_dict)))
    return p


def test_a_case_the_arm_cannot_reach_is_refused_by_plan_and_validate(tmp_path, case_dict,
                                                                     capsys):
    """The fixture's own table starts at the base axis: object 'a' at (0.1, 0.1) is inside
    the singular cylinder, refused with one line before planning (exit 2)."""
    p = tmp_path / "near.yaml"
    p.write_text(yaml.safe_dump(case_dict))
    for argv in (["plan", str(p)], ["validate", str(p), str(tmp_path / "none.json")]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1
        assert "near.yaml, object 'a', field 'start'" in err[0]
        assert "singular cylinder" in err[0]


def test_cases_import_and_validate_paper(paper_dir, tmp_path, capsys):
    sources = [str(p) for p in sorted(paper_dir.glob("*.txt"))]
    assert main(["cases", "import", *sources, "--out", str(tmp_path / "yaml")]) == 0
    written = sorted((tmp_path / "yaml").glob("*.yaml"))
    assert len(written) == 40
    assert main(["cases", "validate", *map(str, written)]) == 0
    assert capsys.readouterr().out.count(": ok (") == 40


def test_cases_validate_reports_one_line(tmp_path, case_dict, capsys):
    case_dict["objects"][1]["polygon"][0] = ["x", 0]
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(case_dict))
    assert main(["cases", "validate", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0
    assert "bad.yaml" in err and "object 'b'" in err and "field 'polygon'" in err


def test_usage_error_exit_code(small_yaml):
    with pytest.raises(SystemExit) as info:
        main(["plan", str(small_yaml), "--workers", "two"])
    assert info.value.code == 2
    assert main(["plan", str(small_yaml), "--workers", "0"]) == 2
    assert main(["plan", str(small_yaml), "--planner", "nope"]) == 2


def test_plan_then_validate(small_yaml, tmp_path, capsys):
    plan_path = tmp_path / "plan.json"
    png = tmp_path / "plan.png"
    assert main(["plan", str(small_yaml), "--planner", "hbfs", "--json", str(plan_path),
                 "--out", str(png), "--restarts", "2"]) == 0
    out = capsys.readouterr().out
    assert "SOLVED" in out and "push" in out
    doc = json.loads(plan_path.read_text())
    assert doc["format"] == "remp-plan/1" and doc["solved"] is True
    assert doc["totals"]["actions"] == len(doc["actions"]) >= 4
    assert png.stat().st_size > 1000
    assert main(["validate", str(small_yaml), str(plan_path)]) == 0
    # tamper: the first action lands its object on another object's start pose
    first = doc["actions"][0]
    other = next(o for o in yaml.safe_load(small_yaml.read_text())["objects"]
                 if o["name"] != first["object"])
    if first["type"] == "pick_place":
        first["to"] = other["start"]
    else:
        first["path"][-1] = other["start"]
    plan_path.write_text(json.dumps(doc))
    assert main(["validate", str(small_yaml), str(plan_path)]) == 1
    err = capsys.readouterr().err
    assert "overlaps" in err or "collision" in err


def test_validate_rejects_malformed_plan(small_yaml, tmp_path, capsys):
    p = tmp_path / "p.json"
    p.write_text(json.dumps({"format": "remp-plan/1", "actions": [
        {"type": "pick_place", "object": "zz", "from": [0, 0, 0], "to": [0, 0, 0]}]}))
    assert main(["validate", str(small_yaml), str(p)]) == 2
    err = capsys.readouterr().err
    assert "p.json" in err and "actions[0].object" in err


def test_bench_writes_table(tmp_path, small_yaml, capsys):
    out = tmp_path / "bench"
    assert main(["bench", str(small_yaml), "demo", "--planner", "hbfs", "--trials", "2",
                 "--restarts", "2", "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert len(rows) == 4
    assert list(rows[0])[:14] == ["case", "n_objects", "planner", "params", "trial", "seed",
                                  "solved", "actions", "lower_bound", "cost", "robot_time_s",
                                  "plan_time_s", "max_step_time_s", "error"]
    assert {r["seed"] for r in rows} == {"0", "1"}
    assert all(r["valid"] == "True" for r in rows)
    assert len(list((out / "plans").glob("*.json"))) == 4
    summary = (out / "summary.md").read_text()
    assert "| hbfs |" in summary and "actions / lower bound" in summary
    assert (out / "per_case.png").stat().st_size > 1000
    assert not (out / "budget_sweep.png").exists()


def test_cases_generate_and_show(tmp_path):
    out = tmp_path / "gen"
    assert main(["cases", "generate", "--objects", "5", "--count", "2", "--seed", "3",
                 "--out", str(out)]) == 0
    files = sorted(out.glob("*.yaml"))
    assert len(files) == 2 and all(load_case(f).n == 5 for f in files)
    png = tmp_path / "c.png"
    assert main(["cases", "show", str(files[0]), "--out", str(png)]) == 0
    assert png.stat().st_size > 1000
    assert main(["cases", "generate", "--objects", "0", "--count", "1", "--out", str(out)]) == 2


def test_cases_generate_hard_on_mixed_workspaces(tmp_path, capsys):
    out = tmp_path / "hard"
    assert main(["cases", "generate", "--objects", "5", "--count", "3", "--seed", "2",
                 "--difficulty", "hard", "--workspace", "mixed", "--out", str(out)]) == 0
    files = sorted(out.glob("*.yaml"))
    assert len(files) == 3
    for f in files:
        case = load_case(f)
        assert case.n == 5 and case.meta["difficulty"] == "hard"
        assert case.meta["lower_bound_actions"] > case.n          # a cycle: a buffer move
        assert case.meta["generator"]["workspace_name"]
        assert case.workspace.bounds == tuple(case.meta["generator"]["workspace"])
    assert main(["cases", "validate", *map(str, files)]) == 0
    normal = tmp_path / "normal"
    assert main(["cases", "generate", "--objects", "4", "--count", "1", "--difficulty", "normal",
                 "--workspace", "-0.3", "0.3", "-0.7", "-0.3", "--out", str(normal)]) == 0
    case = load_case(next(normal.glob("*.yaml")))
    assert case.meta["difficulty"] == "normal" and case.workspace.bounds == (-0.3, 0.3, -0.7, -0.3)


@pytest.mark.parametrize("flags, named", [
    (["--difficulty", "brutal"], "--difficulty"),
    (["--difficulty", "HARD"], "--difficulty"),
    (["--workspace", "round"], "--workspace"),
    (["--workspace", "0", "1", "0"], "--workspace"),
    (["--workspace", "1", "0", "0", "1"], "--workspace"),
    (["--difficulty", "hard", "--objects", "1"], "--objects"),
])
def test_cases_generate_bad_difficulty_or_workspace_is_one_line_exit_2(tmp_path, capsys, flags,
                                                                         named):
    argv = ["cases", "generate", "--objects", "4", "--count", "1", "--out", str(tmp_path / "o")]
    assert main(argv + flags) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"field '{named}'" in err
    assert not (tmp_path / "o").exists()


def test_planner_specific_flags(small_yaml, tmp_path, capsys):
    assert main(["plan", str(small_yaml), "--iterations", "50"]) == 2
    assert "--iterations" in capsys.readouterr().err
    plan_path = tmp_path / "p.json"
    assert main(["plan", str(small_yaml), "--planner", "pmmr", "--iterations", "120",
                 "--budget", "30", "--json", str(plan_path)]) == 0
    assert main(["validate", str(small_yaml), str(plan_path)]) == 0


def test_pmmr_ablation_switches_reach_the_planner(small_yaml, tmp_path, capsys):
    plan_path = tmp_path / "paper.json"
    assert main(["plan", str(small_yaml), "--planner", "pmmr", "--iterations", "120",
                 "--budget", "30", "--action-set", "paper", "--no-follow-incumbent",
                 "--json", str(plan_path)]) == 0
    params = json.loads(plan_path.read_text())["params"]
    assert params["action_set"] == "paper" and params["follow_incumbent"] is False
    assert main(["plan", str(small_yaml), "--no-follow-incumbent"]) == 2  # not for A*
    assert "--follow-incumbent" in capsys.readouterr().err
    with pytest.raises(SystemExit) as usage:
        main(["plan", str(small_yaml), "--planner", "pmmr", "--action-set", "nope"])
    assert usage.value.code == 2


def test_bench_budget_sweep(tmp_path, small_yaml):
    out = tmp_path / "sweep"
    assert main(["bench", str(small_yaml), "--planner", "hbfs,pmmr", "--budget", "5,10",
                 "--iterations", "60", "--restarts", "2", "--trials", "1",
                 "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert sorted(r["label"] for r in rows) == ["hbfs-10", "hbfs-5", "pmmr-10", "pmmr-5"]
    assert (out / "budget_sweep.png").stat().st_size > 1000
    assert "| pmmr-5 |" in (out / "summary.md").read_text()


def test_bench_budget_sweep_for_one_planner(tmp_path, small_yaml):
    """``--budget pmmr=5,10`` sweeps PMMR only; HBFS keeps the bare budget, unlabelled."""
    out = tmp_path / "sweep"
    assert main(["bench", str(small_yaml), "--planner", "hbfs,pmmr", "--budget", "pmmr=5,10",
                 "--budget", "20", "--iterations", "60", "--restarts", "2", "--trials", "1",
                 "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert [(r["label"], r["budget_s"]) for r in rows] == [
        ("hbfs", "20"), ("pmmr-5", "5"), ("pmmr-10", "10")]


@pytest.mark.parametrize("budgets, named", [
    (["astar=1,2"], "'astar' is not a benchmarked planner"),
    (["pmmr=1", "pmmr=2"], "two budget lists for pmmr"),
    (["1", "2"], "two budget lists for every planner"),
    (["pmmr=0"], "must be positive"),
])
def test_bench_bad_budget_terms_are_one_line_exit_2(tmp_path, small_yaml, capsys, budgets,
                                                    named):
    argv = ["bench", str(small_yaml), "--planner", "hbfs,pmmr", "--out", str(tmp_path / "b")]
    for b in budgets:
        argv += ["--budget", b]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert named in err and "--budget" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "b").exists()


def test_the_default_planner_is_astar(small_yaml, tmp_path):
    plan_path = tmp_path / "plan.json"
    assert main(["plan", str(small_yaml), "--json", str(plan_path)]) == 0
    doc = json.loads(plan_path.read_text())
    assert doc["planner"] == "astar" and doc["solved"] is True


def test_astar_secondary_objective_from_the_command_line(small_yaml, tmp_path, capsys):
    """``--secondary robot_time`` reaches A* with the configuration's robot-time model;
    another planner refuses the flag with a one-line error naming it."""
    config = tmp_path / "config.yaml"
    config.write_text(yaml.safe_dump({"robot_time": {"tool_speed": 0.25}}))
    plan_path = tmp_path / "plan.json"
    assert main(["plan", str(small_yaml), "--secondary", "robot_time", "--config", str(config),
                 "--json", str(plan_path)]) == 0
    doc = json.loads(plan_path.read_text())
    assert doc["params"]["secondary"] == "robot_time"
    assert doc["params"]["time_model"]["tool_speed"] == 0.25
    # the plan's recorded objective is the robot time the writer computed with that model
    assert doc["extra"]["secondary"]["value"] == pytest.approx(doc["totals"]["robot_time_s"],
                                                                rel=1e-9)
    capsys.readouterr()
    assert main(["plan", str(small_yaml), "--planner", "hbfs", "--secondary", "cost"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "--secondary" in err and "astar" in err


def test_calibrate_in_simulation_writes_the_mount(tmp_path, capsys):
    import numpy as np

    from calibration.hand_eye import pose_error
    from planning.arm.mounts import T_flange_camera

    out = tmp_path / "calib.yaml"
    assert main(["calibrate", "--views", "8", "--out", str(out)]) == 0
    doc = yaml.safe_load(out.read_text())
    assert doc["format"] == "remp-calibration/1"
    T = np.array(doc["T_flange_camera"])
    mm, deg = pose_error(T, T_flange_camera())
    assert T.shape == (4, 4) and mm < 3.0 and deg < 0.5
    assert doc["error_vs_true_mount"]["mm"] == pytest.approx(mm, abs=1e-3)
    assert len(doc["views"]["used"]) + len(doc["views"]["rejected"]) == 8
    # the application reads the written mount (ur5e.calibration) and hands it to the UR5e
    # backend, which reads no calibration file itself
    import argparse

    from app.config import load_config
    from app.options import backend_options
    from planning.case_io import resolve_case
    from robot.ur.backend import UR5eRobot
    from robot.ur.settings import UR5eSettings

    config_path = tmp_path / "cell.yaml"
    config_path.write_text(yaml.safe_dump({"ur5e": {"host": "127.0.0.1",
                                                    "calibration": str(out)}}))
    config = load_config(str(config_path))
    options = backend_options(argparse.Namespace(robot="ur5e", camera=None), config)
    np.testing.assert_allclose(options["camera_mount"], T, atol=1e-9)
    robot = UR5eRobot(resolve_case("demo"), settings=config.ur5e,
                      T_flange_cam=options["camera_mount"])
    np.testing.assert_allclose(robot.T_flange_cam, T, atol=1e-9)
    nominal = UR5eRobot(resolve_case("demo"), settings=UR5eSettings(host="127.0.0.1",
                                                                    calibration=str(out)))
    np.testing.assert_allclose(nominal.T_flange_cam, T_flange_camera(), atol=0.0)
    capsys.readouterr()
    assert main(["calibrate", "--robot", "ur5e"]) == 2
    assert main(["calibrate", "--views", "4", "--board-centre", "2", "2",
                 "--out", str(tmp_path / "far.yaml")]) == 1
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "reachable" in err and not (tmp_path / "far.yaml").exists()


def test_run_on_an_unreachable_ur5e_is_a_recorded_robot_fault(tmp_path):
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))  # bound, never listening: connections are refused
        port = s.getsockname()[1]
        config = tmp_path / "cell.yaml"
        config.write_text(yaml.safe_dump({"ur5e": {"host": "127.0.0.1", "primary_port": port,
                                                   "dashboard_port": port,
                                                   "connect_timeout_s": 1.0},
                                          "cell": {"workspace": [-0.36, 0.42, -0.76, -0.24]}}))
        out = tmp_path / "run"
        assert main(["run", "--robot", "ur5e", "--config", str(config), "--out", str(out),
                     "--no-images", "--yes"]) == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop_reason"] == "robot_fault"
    assert "cannot connect to the controller" in summary["error"]


def test_ur5e_without_a_controller_address_is_bad_input(tmp_path, capsys):
    """There is no default controller: without ur5e.host the run is refused (exit 2)."""
    assert main(["run", "--robot", "ur5e", "--out", str(tmp_path / "run")]) == 2
    assert "ur5e.host" in capsys.readouterr().err


def test_variant_flag_names_the_variant_of_the_planners(small_yaml, tmp_path, capsys):
    plan_path = tmp_path / "hbfs-paper.json"
    assert main(["plan", str(small_yaml), "--planner", "hbfs", "--variant", "paper",
                 "--budget", "20", "--json", str(plan_path)]) == 0
    doc = json.loads(plan_path.read_text())
    assert doc["planner"] == "hbfs:paper" and doc["params"]["published"] is True
    assert main(["plan", str(small_yaml), "--planner", "astar", "--variant", "paper"]) == 2
    assert "unknown variant 'paper' of astar" in capsys.readouterr().err
    assert main(["plan", str(small_yaml), "--planner", "hbfs:ours", "--variant", "paper"]) == 2
    assert "--variant" in capsys.readouterr().err
    out = tmp_path / "b"
    assert main(["bench", str(small_yaml), "--planner", "hbfs,pmmr", "--variant", "paper",
                 "--trials", "1", "--budget", "2", "--restarts", "1", "--out", str(out)]) in (0, 1)
    labels = [r["label"] for r in csv.DictReader((out / "results.csv").open())]
    assert labels == ["hbfs:paper", "pmmr:paper"]


def test_variant_reaches_budget_terms_and_is_refused_on_a_resumed_run(small_yaml, tmp_path,
                                                                       capsys):
    out = tmp_path / "b"
    assert main(["bench", str(small_yaml), "--planner", "hbfs,pmmr", "--variant", "paper",
                 "--trials", "1", "--budget", "pmmr=1,2", "--restarts", "1",
                 "--out", str(out)]) in (0, 1)
    rows = [(r["label"], r["budget_s"]) for r in csv.DictReader((out / "results.csv").open())]
    assert rows == [("hbfs:paper", ""), ("pmmr:paper-1", "1"), ("pmmr:paper-2", "2")]
    assert main(["run", "--resume", str(tmp_path / "no-run"), "--variant", "paper"]) == 2
    err = capsys.readouterr().err
    assert "--variant" in err and "keeps its planner" in err


def test_default_action_limit_follows_the_case(monkeypatch):
    """Unset, the limit is max(20, 2 x the sound lower bound), for every planner."""
    import planning.planners as planners
    from planning.case_io import resolve_case
    from planning.planners import PlannerOptions, default_max_actions, run_planner

    case = resolve_case("demo")  # bound 5: the release's 20
    assert default_max_actions(case) == 20
    plan = run_planner("greedy", case, PlannerOptions())
    assert plan.params["max_actions"] == 20
    bound = type("Bound", (), {"actions": 25})()
    monkeypatch.setattr(planners, "robust_lower_bound", lambda c: bound)
    assert default_max_actions(case) == 50
    assert run_planner("greedy", case, PlannerOptions()).params["max_actions"] == 50
    assert run_planner("greedy", case, PlannerOptions(max_actions=7)).params["max_actions"] == 7


def test_an_action_limit_below_the_sound_bound_is_exit_2(tmp_path, capsys):
    """``--max-actions`` (or ``planning.max_actions``) below the case's sound lower bound
    (demo: 5) is refused before planning, naming the flag or field and the bound; at the
    bound it plans."""
    assert main(["plan", "demo", "--planner", "greedy", "--max-actions", "4"]) == 2
    err = capsys.readouterr().err
    assert "--max-actions" in err and "sound lower bound" in err and "5 actions" in err
    config = tmp_path / "c.yaml"
    config.write_text("planning: {max_actions: 3}\n")
    for argv in (["plan", "demo", "--planner", "greedy"],
                 ["bench", "demo", "--planner", "greedy", "--trials", "1",
                  "--out", str(tmp_path / "b")],
                 ["run", "--case", "demo", "--planner", "greedy", "--no-images",
                  "--out", str(tmp_path / "r")]):
        assert main(argv + ["--config", str(config)]) == 2
        err = capsys.readouterr().err
        assert "planning.max_actions" in err and "5 actions" in err
    assert not (tmp_path / "r").exists()  # refused before the run started
    assert main(["plan", "demo", "--planner", "greedy", "--max-actions", "5"]) in (0, 1)


def test_budget_nodes_gives_the_same_plan_twice(tmp_path, capsys):
    """``--budget-nodes`` on plan (and bench): the same plan twice, recorded in the params;
    it is A*'s, and replaces --budget."""
    plans = []
    for k in range(2):
        path = tmp_path / f"p{k}.json"
        assert main(["plan", "gen_8_a", "--budget-nodes", "20", "--json", str(path)]) == 0
        plans.append(json.loads(path.read_text()))
    assert plans[0]["actions"] == plans[1]["actions"]
    assert plans[0]["params"]["budget_nodes"] == 20
    capsys.readouterr()
    assert main(["plan", "demo", "--planner", "pmmr", "--budget-nodes", "20"]) == 2
    assert "--budget-nodes" in capsys.readouterr().err
    assert main(["plan", "demo", "--budget", "5", "--budget-nodes", "20"]) == 2
    assert "--budget-nodes" in capsys.readouterr().err
    out = tmp_path / "bench"
    assert main(["bench", "demo", "--planner", "astar,greedy", "--trials", "1",
                 "--budget-nodes", "50", "--out", str(out)]) == 0
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert {r["planner"] for r in rows} == {"astar", "greedy"} and all(r["solved"] == "True"
                                                                        for r in rows)
