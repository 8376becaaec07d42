"""The image-defined task in a run: a case built from the robot's start frame and a goal
frame (``remp-app run --goal-frame``, ``--shapes-from-image``).

The robot captures the start arrangement at its observe pose; the case is built from that
frame and the goal frame (:func:`perception.case_builder.build_case`); the loop then
plans with the built case and perceives every observation against its shapes.

In the simulator (and the loopback cell) the true case is known, so the same path is
measurable (``--shapes-from-image``): the built case is linked to the true one
(:mod:`app.run.truth_link`), execution moves the true objects (:class:`BuiltCaseRobot`), and
the verdict and the errors reported use the true geometry.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Callable

import numpy as np

from app.cell_check import perception_clearance_of
from app.options import backend_options, push_only_names
from app.run.truth_link import (TruthLink, label_from_truth, link_to_truth, shape_report,
                                true_verdict)
from perception.case_builder import build_case
from perception.errors import CaseBuildError
from perception.frame_io import load_frame, save_frame
from planning.actions import Action
from planning.case import Case, Workspace
from planning.case_io import save_case
from robot.interface import ExecutionResult, GroundTruth
from robot.registry import capture_arrangement, create_robot


def cell_case(workspace) -> Case:
    """A case without objects over ``workspace`` ``(x_min, x_max, y_min, y_max)`` (m): what
    a real cell's backend needs to move to its observe pose before any case exists."""
    return Case(name="cell", workspace=Workspace(*workspace), objects=(),
                start=np.zeros((0, 3)), goal=np.zeros((0, 3)))


class BuiltCaseRobot:
    """A simulated backend that knows the truth, driven with a built case's actions.

    The poses the backend reports (after an action, ``true_poses``) are carried to the
    built frames. With ``readdress`` (the simulator, whose actions name its own objects)
    action ``k`` is re-addressed to the true object ``link.world_index[k]``: the cup goes
    where the built pose puts the suction point, which lies on the true object. Without
    (the loopback cell, whose programs are made from the built case and whose world moves
    whatever is under the cup) actions pass as they are. Everything else passes through.
    """

    def __init__(self, robot, link: TruthLink, readdress: bool = True):
        self.robot = robot
        self.link = link
        self.readdress = bool(readdress)
        self.name = robot.name

    def connect(self) -> None:
        self.robot.connect()

    def home(self) -> float:
        return self.robot.home()

    def capture(self):
        return self.robot.capture()

    def stop(self) -> None:
        self.robot.stop()

    def close(self) -> None:
        self.robot.close()

    def world_poses(self) -> np.ndarray:
        """``(n_true, 3)`` the true objects' poses."""
        return np.asarray(self.robot.true_poses(), dtype=float)

    def true_poses(self) -> np.ndarray:
        """``(n_built, 3)`` the built objects' frames on their true objects."""
        return self.link.to_built(self.world_poses())

    def execute(self, action: Action) -> ExecutionResult:
        # the seal point is the built object's (its frame), never the true object's own
        seal = action.seal_point if action.seal_point is not None else (0.0, 0.0)
        world = Action(action.kind, int(self.link.world_index[action.obj]), action.path, seal,
                       action.wrist_yaw) \
            if self.readdress else action
        result = self.robot.execute(world)
        after = None if result.poses_after is None else self.link.to_built(
            np.asarray(result.poses_after, dtype=float))
        return ExecutionResult(action=action, robot_time_s=result.robot_time_s,
                               poses_after=after, phases=result.phases)


@dataclasses.dataclass
class ImageTask:
    """What :func:`prepare_image_task` hands to the run loop.

    Attributes:
        robot: the backend to run the loop on (connected, at home).
        case: the built case (saved as ``case.yaml`` in the run directory).
        verdict: the true verdict at the end (simulated cells), or ``None``.
        built: the :class:`perception.case_builder.BuiltCase`.
        report: per object, the shape report against the truth (simulated cells).
    """

    robot: Any
    case: Case
    verdict: Callable[[], dict] | None
    built: Any
    report: dict | None = None

    def describe(self) -> str:
        """One line for the console."""
        text = (f"built {self.case.n} objects from the start and goal frames "
                f"({self.built.time_s:.2f} s, {self.built.reference_frame})")
        if self.report:
            ious = [r["start_iou"] for r in self.report.values()]
            errs = [r["goal_error_mm"] for r in self.report.values()]
            text += (f"; against the truth: median IoU {np.median(ious):.3f}, median goal "
                     f"error {np.median(errs):.1f} mm")
        if self.built.alike:
            text += "; look alike: " + "; ".join(", ".join(g) for g in self.built.alike)
        return text


def prepare_image_task(args, config, world: Case, out: Path, recorder, segmenter) -> ImageTask:
    """Capture the start frame, build the case, and set up the backend for the loop.

    ``world`` is what the simulated cell holds (``--case``), or :func:`cell_case` on the
    real cell. The goal frame is ``args.goal_frame`` or, with ``args.shapes_from_image``,
    rendered from ``world``'s goal. Both frames, the built case and its overlay are saved
    in ``out``; the ``case_built`` event records the build.

    Raises:
        CaseBuildError: the frames do not make a case (recorded as an ``error`` event).
    """
    camera = backend_options(args, config)
    options = dict(gui=args.gui, seed=args.seed, time_model=config.robot_time, config=config,
                   **camera)
    goal_frame, goal_source = _goal_frame(args, config, world, camera)
    save_frame(goal_frame, out / "goal_frame")
    robot = create_robot(args.robot, world, **options)
    try:
        start_frame, true_start = _capture_start(robot, world, out)
        built = _build(args, config, world, start_frame, goal_frame, goal_source, segmenter,
                       recorder)
        case, link, report = _link_to_world(args, built.case, world, true_start)
        _save_built_case(built, case, out, recorder, goal_source, report)
    except BaseException:
        robot.close()
        raise
    task_robot = _loop_robot(args, robot, world, case, link, options)
    verdict = None if link is None else _true_verdict(world, task_robot, config, report)
    return ImageTask(robot=task_robot, case=case, verdict=verdict, built=built, report=report)


def _goal_frame(args, config, world: Case, camera: dict):
    """The goal frame and what it came from: ``args.goal_frame`` loaded, or with
    ``args.shapes_from_image`` ``world`` rendered at its goal."""
    if args.shapes_from_image:
        # seed + 1: the goal frame's noise is not the start frame's
        goal_frame, _ = capture_arrangement(args.robot, world, world.goal, seed=args.seed + 1,
                                            time_model=config.robot_time, config=config,
                                            **camera)
        return goal_frame, "goal rendered from the case"
    return load_frame(args.goal_frame), str(args.goal_frame)


def _capture_start(robot, world: Case, out: Path):
    """Connect ``robot``, home it and capture the start frame (saved as
    ``out/start_frame``); returns the frame and, where the backend knows the truth and
    ``world`` has objects, their ``(n, 3)`` true poses (else ``None``)."""
    robot.connect()
    robot.home()
    start_frame = robot.capture()
    save_frame(start_frame, out / "start_frame")
    truth = world.n > 0 and isinstance(robot, GroundTruth)
    true_start = np.asarray(robot.true_poses(), dtype=float) if truth else None
    return start_frame, true_start


def _build(args, config, world: Case, start_frame, goal_frame, goal_source: str, segmenter,
           recorder):
    """The case built from the two frames (:func:`perception.case_builder.build_case`),
    over ``world``'s workspace (the configured ``cell.workspace`` on the real cell) when
    the start frame is in the robot's base frame; a build that fails is an ``error``
    event and a CaseBuildError."""
    workspace = world.workspace.bounds if world.n else config.cell.workspace
    push_only = push_only_names(args.push_only)
    name = f"{world.name}_from_images" if world.n else "from_images"
    try:
        return build_case(start_frame, goal_frame, name=name, segmenter=segmenter,
                          perception=config.perception, settings=config.case_building,
                          push_only=push_only, push_only_above=args.push_only_above,
                          workspace=workspace if start_frame.T_base_camera is not None
                          else None, start_source="start frame", goal_source=goal_source,
                          suction_clearance_m=perception_clearance_of(config))
    except CaseBuildError as exc:
        recorder.event("error", step=0, reason="case_build_failed", message=exc.one_line())
        raise


def _link_to_world(args, case: Case, world: Case, true_start: np.ndarray | None):
    """The built ``case`` linked to the true ``world`` (at its ``(n, 3)`` ``true_start``
    poses, :func:`app.run.truth_link.link_to_truth`): ``(case, link, report)``, the case
    labelled from the truth with ``args.shapes_from_image`` and the shape report against
    the truth; ``(case, None, None)`` without the truth. Built objects that do not map
    one to one onto the true ones are a CaseBuildError."""
    if true_start is None:
        return case, None, None
    try:
        link = link_to_truth(case, world, true_start)
    except ValueError as exc:
        raise CaseBuildError(f"the built objects do not map one to one onto the "
                             f"case's ({exc})", source="start frame",
                             field="objects") from None
    if args.shapes_from_image:
        case = label_from_truth(case, world, link)
    return case, link, shape_report(case, world, link)


def _save_built_case(built, case: Case, out: Path, recorder, goal_source: str,
                     report: dict | None) -> None:
    """``case`` (the built case, labelled) as ``out/case.yaml`` and ``built``'s case, its
    overlay as ``out/case_built.png``, and the ``case_built`` event."""
    from app.render import render_built_case  # matplotlib: only for an image task

    save_case(case, out / "case.yaml")
    built.case = case
    render_built_case(built, out / "case_built.png")
    recorder.event("case_built", case="case.yaml", objects=case.n, alike=built.alike,
                   build_s=built.time_s, reference_frame=built.reference_frame,
                   goal_frame=goal_source, shapes=report,
                   goal_fit_iou={o.name: o.goal_fit for o in built.objects})


def _loop_robot(args, robot, world: Case, case: Case, link: TruthLink | None, options: dict):
    """The backend the loop drives with the built ``case``: the simulator as it is, its
    actions re-addressed to the true objects (:class:`BuiltCaseRobot`); a UR5e backend
    (which makes its programs from the case) closed and created again for the built case,
    wrapped to report poses in the built frames where the truth is known."""
    if args.robot == "sim" and link is not None:
        return BuiltCaseRobot(robot, link, readdress=True)
    # the UR5e backends make their programs from the case: one for the built case
    robot.close()
    extra = {"world": world} if args.robot == "ur5e-loopback" else {}
    fresh = create_robot(args.robot, case, **options, **extra)
    return BuiltCaseRobot(fresh, link, readdress=False) if link is not None else fresh


def _true_verdict(world: Case, task_robot: BuiltCaseRobot, config,
                  report: dict | None) -> Callable[[], dict]:
    """The run's final judgement against the truth (:func:`app.run.truth_link.true_verdict`
    with the shape report and the true case's name), called once before the robot
    closes."""
    def verdict() -> dict:
        result = true_verdict(world, task_robot.world_poses(),
                              config.case_building.symmetry_iou)
        result["shapes"] = report
        result["true_case"] = world.name
        return result
    return verdict
