"""``remp-app run --robot sim|...``: the percept-plan-act loop on a robot backend.

Exit codes: 0 solved, 1 ran but not solved (out of actions, no plan, interrupted),
2 bad input, 3 robot fault (one that is never retried, or one recovery gave up on).
"""
from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

from rich.console import Console

from app.cell_check import check_real_cell, checked_case
from app.commands.common_options import (add_bring_up_options, add_budget_nodes_option,
                                         add_budget_option, add_camera_option, add_config_option,
                                         add_host_option, add_max_actions_option, add_out_option,
                                         add_planner_option, add_push_only_options,
                                         add_robot_option, add_secondary_option, add_seed_option,
                                         add_segmenter_option, add_variant_option,
                                         add_workers_option)
from app.config import given_keys
from app.exit_codes import EXIT_NOT_SOLVED, EXIT_OK, EXIT_ROBOT_FAULT
from app.options import (backend_options, check_action_limit, check_confirmation, check_positive,
                         config_from, planner_options)
from app.run.fault_injection import Injector, check_kinds, parse_inject
from app.run.image_task import ImageTask, cell_case, prepare_image_task
from app.run.loop import Episode, RgbdObserver, RunSettings, TruthObserver
from app.run.record import RunRecorder
from app.run.resume import read_resume_point
from perception.frame_io import save_frame
from perception.pipeline import perceive, poses_for_case
from perception.segmenters import create_segmenter
from planning.case import Case
from planning.case_io import load_case, resolve_case, save_case
from planning.errors import BadInputError
from planning.planners import with_max_actions
from robot.errors import RobotFault
from robot.registry import capture_arrangement, create_robot, injectable_kinds

PERCEPTION_MODES = ("truth", "rgbd")


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``run`` on the CLI's subparsers."""
    p = sub.add_parser("run", help="observe, plan and act on a robot until the goal is reached")
    add_robot_option(p)
    p.add_argument("--case", default=None,
                   help="case file or packaged case name (default: demo); with --goal-frame "
                   "on sim or ur5e-loopback, the objects the simulated cell holds (on ur5e "
                   "the table holds them: no case)")
    add_planner_option(p, "astar, hbfs, pmmr or greedy, as PLANNER[:VARIANT] (default: astar)")
    add_variant_option(p)
    add_budget_option(p, "planning budget in seconds (HBFS/A*: per plan; PMMR: per step)")
    add_workers_option(p, "planner worker processes (default 1)")
    add_secondary_option(p, "A* tie-break after the action count: cost (default) or robot_time")
    add_seed_option(p, "seed of planner and simulator (default 0)")
    p.add_argument("--perception", default="rgbd", choices=PERCEPTION_MODES,
                   help="rgbd: the RGB-D pipeline on the wrist camera's frames (default); "
                   "truth: poses read from the simulator")
    p.add_argument("--goal-from-image", action="store_true",
                   help="perceive the goal arrangement from a rendered goal image and plan "
                   "against it (the paper's start image + goal image)")
    p.add_argument("--goal-frame", default=None, metavar="GOAL_DIR",
                   help="the task from images: the goal arrangement as a recorded frame "
                   "(remp-app record); the case is built from the robot's start frame and "
                   "this one (shapes, names and poses from perception) and saved in the run "
                   "directory")
    p.add_argument("--shapes-from-image", action="store_true",
                   help="sim, ur5e-loopback: the same, with the goal frame rendered from the "
                   "case's goal; the planner and perception never read the case's polygons, "
                   "names or poses (only its primitives and tolerance, as a user would label "
                   "them); verdict and errors use the true geometry")
    add_push_only_options(p, prefix="with --goal-frame: ")
    add_camera_option(p)
    add_segmenter_option(p, "segmenter of --perception rgbd (default: footprint)")
    p.add_argument("--replan", default="every", choices=("every", "never"),
                   help="every: observe after each action and replan when the rest of the "
                   "plan no longer holds from the observed state (PMMR: a new search every "
                   "action) (default); never: plan once and verify at the end")
    add_max_actions_option(p)
    add_budget_nodes_option(p)
    p.add_argument("--gui", action="store_true", help="show the simulator's window")
    add_out_option(p, "run directory (default: runs/<case>-<time>)")
    p.add_argument("--no-images", action="store_true",
                   help="skip the per-step pictures and the GIF")
    add_config_option(p)
    p.add_argument("--inject", default=None, metavar="KIND@N[,...]|random:P",
                   help="inject faults (sim: suction_miss, drop, nudge; ur5e-loopback: "
                   "suction_miss, nudge, protective_stop, disconnect) during the N-th action "
                   "attempt, or each attempt with probability P, seeded by --seed; the loop "
                   "recovers as configured in the recovery: section")
    p.add_argument("--resume", default=None, metavar="RUN_DIR",
                   help="go on with a run that was killed: re-observe, then plan and act from "
                   "there; the actions its events.jsonl records as finished are never run "
                   "again (its case, robot, planner, perception, replan and seed are kept)")
    add_host_option(p)
    add_bring_up_options(p)
    return p


def _segmenter(args: argparse.Namespace, config):
    return create_segmenter(args.segmenter, config=config.perception)


def _planner_defaults(args: argparse.Namespace) -> None:
    """The planner options ``run`` does not expose, at their defaults (for
    :func:`app.options.planner_options`)."""
    args.iterations = args.restarts = args.depth = args.top_k = args.c = None
    args.no_base_reward = args.no_follow_incumbent = False
    args.action_set = None


def _observer(args: argparse.Namespace, config):
    if args.perception == "truth":
        return TruthObserver()
    return RgbdObserver(segmenter=_segmenter(args, config), config=config.perception)


def goal_from_image(case, args, config, out: Path):
    """The case with its goal replaced by the poses perceived in a goal image.

    The simulator renders the goal arrangement (a separate backend instance with the
    objects at ``case.goal``); the frame is saved under ``out/goal_frame`` and perceived
    with the case's shapes. Returns ``(case, details)``.
    """
    if args.robot != "sim":
        raise BadInputError("a goal image can only be rendered with --robot sim for now",
                            source="--goal-from-image")
    # seed + 1: the goal frame's noise is not the run's first frame's
    frame, _ = capture_arrangement("sim", case, case.goal, seed=args.seed + 1,
                                   time_model=config.robot_time,
                                   **backend_options(args, config))
    save_frame(frame, out / "goal_frame")
    result = perceive(frame, case, segmenter=_segmenter(args, config), config=config.perception,
                      reference=case.goal)
    goal = poses_for_case(result, case)
    errors = {name: {"dx": float(goal[i, 0] - case.goal[i, 0]),
                     "dy": float(goal[i, 1] - case.goal[i, 1])} for i, name in enumerate(case.names)}
    return dataclasses.replace(case, goal=goal), {"goal_frame": "goal_frame", "perceived_goal_errors": errors,
                                       "perception_s": result.time_s}


def _check_image_flags(args: argparse.Namespace) -> None:
    """The image-task flags go together only in the ways they make sense."""
    if args.goal_frame and args.shapes_from_image:
        raise BadInputError("give either a goal frame or --shapes-from-image", field="--goal-frame")
    if (args.goal_frame or args.shapes_from_image) and args.goal_from_image:
        raise BadInputError("--goal-from-image perceives the goal with the case's shapes; "
                            "--goal-frame and --shapes-from-image build the shapes",
                            field="--goal-from-image")
    if args.shapes_from_image and args.robot not in ("sim", "ur5e-loopback"):
        raise BadInputError("needs a simulated cell that can render the goal (sim, "
                            "ur5e-loopback)", field="--shapes-from-image")
    if (args.push_only or args.push_only_above is not None) and not args.goal_frame:
        raise BadInputError("only with --goal-frame (--shapes-from-image takes the case's "
                            "primitives)", field="--push-only" if args.push_only
                            else "--push-only-above")
    if args.push_only_above is not None:
        check_positive(args.push_only_above, "--push-only-above")


def _prepare_image_task(args, config, case, out: Path, recorder: RunRecorder,
                        console) -> ImageTask:
    """:func:`app.run.image_task.prepare_image_task`; when it fails (frames that make no case,
    a robot fault while capturing) the run directory still gets its ``summary.json``."""
    try:
        with console.status(f"{case.name}: building the case from the start and goal frames"):
            task = prepare_image_task(args, config, case, out, recorder, _segmenter(args, config))
            # the case built from the frames must fit the arm too (before the first action)
            return dataclasses.replace(task, case=checked_case(task.case, args.robot, config,
                                                               str(out / "case.yaml")))
    except (BadInputError, RobotFault) as exc:
        reason = "robot_fault" if isinstance(exc, RobotFault) else "case_build_failed"
        message = f"{type(exc).__name__}: {exc.one_line()}"
        if reason == "robot_fault":
            recorder.event("error", step=0, reason=reason, message=message)
        recorder.event("stop", reason=reason, solved=False)
        recorder.write_summary({"robot": args.robot, "case": case.name, "planner": args.planner,
                                "perception": args.perception, "replan": args.replan,
                                "solved": False, "actions": 0, "robot_time_s": 0.0,
                                "plan_time_s": 0.0, "perception_time_s": 0.0,
                                "final_errors": {}, "stop_reason": reason, "seed": args.seed,
                                "error": message})
        recorder.close()
        raise


def _camera_model(args: argparse.Namespace, config) -> str | None:
    """The simulated camera's model name for the record, ``None`` on the real cell."""
    noise = backend_options(args, config).get("camera_noise")
    return noise.model if noise is not None else None


def cmd_run(args: argparse.Namespace) -> int:
    """Run ``run``: a new run, or (``--resume``) the rest of a killed one; returns the exit
    code. Everything refused as bad input is refused before the robot moves."""
    config = config_from(args)
    if args.resume:
        if args.inject:
            raise BadInputError("a resumed run injects no faults", field="--inject")
        return _resume(args, config)
    inject = _inject_spec(args)
    check_positive(args.max_actions, "--max-actions")
    _planner_defaults(args)
    options = planner_options(args, config)
    camera = backend_options(args, config)  # --camera on the real cell: exit 2 here
    image_task = bool(args.goal_frame or args.shapes_from_image)
    _check_image_flags(args)
    # the real cell's address and workspace, and a way to confirm the first motion:
    # exit 2 before any socket is opened
    check_real_cell(args.robot, config, given_keys(args.config))
    check_confirmation(args)
    case = _run_case(args, config, image_task)
    if not image_task:
        check_action_limit(options, [case], args)  # below the sound bound: exit 2, no motion
    out = _new_run_dir(args, case)
    console = Console(stderr=True)
    recorder = RunRecorder(out)
    robot, case, verdict = _set_up_task(args, config, case, camera, image_task, out, recorder,
                                        console)
    if image_task:
        check_action_limit(options, [case], args)
    options = with_max_actions(options, case)  # unset: derived from the case of the run
    settings = RunSettings(planner=args.planner, options=options, replan=args.replan,
                           max_actions=options.max_actions, camera=_camera_model(args, config))
    summary = _run_episode(args, config, robot, case, settings, recorder, console, inject,
                           verdict)
    return _report(summary, out, args, console)


def _inject_spec(args: argparse.Namespace):
    """``--inject`` parsed and its fault kinds checked against ``--robot``, or ``None``."""
    if not args.inject:
        return None
    inject = parse_inject(args.inject)
    check_kinds(inject, args.robot, injectable_kinds(args.robot))
    return inject


def _run_case(args: argparse.Namespace, config, image_task: bool) -> Case:
    """The case of the run (``--case``, default ``demo``; a real cell's image task: the
    empty cell), checked against the arm's reach: a case the arm cannot serve is exit 2
    before anything moves, with no run directory."""
    if args.case is None and image_task and args.robot == "ur5e":
        case = cell_case(config.cell.workspace)
    else:
        case = resolve_case(args.case or "demo")
    return checked_case(case, args.robot, config, args.case)


def _new_run_dir(args: argparse.Namespace, case: Case) -> Path:
    """``--out``, default ``runs/<case>-<time>``; one that holds a finished run is a
    BadInputError."""
    out = Path(args.out) if args.out else Path("runs") / f"{case.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    if out.exists() and (out / "summary.json").exists():
        raise BadInputError("run directory already holds a finished run; choose another --out",
                            source=str(out))
    return out


def _set_up_task(args: argparse.Namespace, config, case: Case, camera: dict, image_task: bool,
                 out: Path, recorder: RunRecorder, console: Console):
    """The robot the loop runs on, the case it plans with and the true verdict of an image
    task on a simulated cell (else ``None``).

    Without an image task ``case`` is saved as ``case.yaml`` (the case of record, for
    ``--resume``), its goal replaced by the perceived one with ``--goal-from-image``, and
    the backend created for it; an image task builds the case from the frames
    (:func:`_prepare_image_task`, which writes the case it built)."""
    if not image_task:
        save_case(case, out / "case.yaml")
    if args.goal_from_image:
        with console.status(f"{case.name}: perceiving the goal image"):
            case, details = goal_from_image(case, args, config, out)
        recorder.event("goal_perceived", goal={n: case.goal[i] for i, n in enumerate(case.names)},
                       **details)
    if image_task:
        task = _prepare_image_task(args, config, case, out, recorder, console)
        console.print(task.describe())
        return task.robot, task.case, task.verdict
    robot = create_robot(args.robot, case, gui=args.gui, seed=args.seed,
                         time_model=config.robot_time, config=config, **camera)
    return robot, case, None


def _run_episode(args: argparse.Namespace, config, robot, case: Case, settings: RunSettings,
                 recorder: RunRecorder, console: Console, inject, verdict) -> dict:
    """Run the loop (:class:`app.run.loop.Episode`) under a status line, with the
    ``--inject`` faults; returns its summary. The recorder is closed however it ends."""
    status = console.status(f"{case.name}: starting the {args.robot} robot")
    status.start()

    def on_step(text: str) -> None:
        status.update(f"{case.name}: {text}")
        console.log(text)

    try:
        injector = None
        if inject is not None:
            injector = Injector(inject, robot, args.seed, case.name)
        episode = Episode(robot, case, settings, _observer(args, config), recorder,
                          config.robot_time, on_step=on_step, draw_steps=not args.no_images,
                          verdict=verdict, recovery=config.recovery, injector=injector,
                          seal=config.suction.seal_check())
        return episode.run()
    finally:
        status.stop()
        recorder.close()


def _report(summary: dict, out: Path, args: argparse.Namespace, console: Console) -> int:
    """Print the run's headline and return its exit code."""
    if summary["solved"]:
        headline = "SOLVED"
    elif summary.get("perceived_solved"):
        headline = "NOT SOLVED (the loop saw the goal; the true objects are not all at it)"
    else:
        headline = f"NOT SOLVED ({summary['stop_reason']})"
    console.print(f"{headline}: {summary['actions']} actions, robot time "
                  f"{summary['robot_time_s']:.1f} s, planning {summary['plan_time_s']:.1f} s, "
                  f"perception {summary['perception_time_s']:.1f} s")
    if summary.get("error"):
        console.print(f"remp-app: error: {summary['error']}")
    console.print(f"wrote {out}/summary.json, events.jsonl"
                  + ("" if args.no_images else ", steps/, run.gif"))
    faults = summary.get("faults") or {}
    if faults.get("count"):
        kinds = ", ".join(f"{k} {n}" for k, n in sorted(faults["by_kind"].items()))
        console.print(f"faults: {faults['count']} ({kinds}), {faults['recovered']} recovered")
    if summary["stop_reason"] in ("robot_fault", "recovery_failed"):
        return EXIT_ROBOT_FAULT
    return EXIT_OK if summary["solved"] else EXIT_NOT_SOLVED


def _resume(args: argparse.Namespace, config) -> int:
    """``run --resume RUN_DIR``: the killed run's case and settings, its finished actions
    kept (:mod:`app.run.resume`); a simulated cell starts from the true poses after the
    last finished action. The summary covers the whole run."""
    out = Path(args.resume)
    if not (out / "case.yaml").is_file():
        raise BadInputError("no case.yaml in the run directory (written by runs since the "
                            "resume support; image-defined runs cannot be resumed yet)",
                            source=str(out), field="--resume")
    case = load_case(out / "case.yaml")
    point = read_resume_point(out, case)
    start = point.start
    args.robot, args.planner = start["robot"], start["planner"]
    args.perception, args.replan = start["perception"], start["replan"]
    args.seed, args.max_actions = int(start["seed"]), int(start["max_actions"])
    # runs from before the camera model was recorded had the ideal camera
    args.camera = None if args.robot == "ur5e" else (point.camera or "ideal")
    check_real_cell(args.robot, config, given_keys(args.config))
    check_confirmation(args)
    _planner_defaults(args)
    options = planner_options(args, config)
    case = checked_case(case, args.robot, config, str(out / "case.yaml"))
    robot = create_robot(args.robot, case, gui=args.gui, seed=args.seed,
                         time_model=config.robot_time, config=config,
                         **backend_options(args, config),
                         **({} if args.robot == "ur5e" or point.true_poses is None
                            else {"start": point.true_poses}))
    settings = RunSettings(planner=args.planner, options=options, replan=args.replan,
                           max_actions=options.max_actions, camera=_camera_model(args, config))
    console = Console(stderr=True)
    console.print(f"resuming {out}: {len(point.actions)} actions finished"
                  + (f", {point.in_flight} was being moved" if point.in_flight else ""))
    recorder = RunRecorder(out)
    try:
        episode = Episode(robot, case, settings, _observer(args, config), recorder,
                          config.robot_time, on_step=console.log,
                          draw_steps=not args.no_images, resume=point,
                          recovery=config.recovery, seal=config.suction.seal_check())
        summary = episode.run()
    finally:
        recorder.close()
    return _report(summary, out, args, console)
