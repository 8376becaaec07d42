"""The percept-plan-act loop of ``remp-app run``: observe, plan, act, until solved.

One episode on one :class:`robot.interface.Robot`:

1. ``connect()`` and ``home()``;
2. observe the state (``truth``: the simulator's poses; ``rgbd``: a captured frame
   through the perception pipeline);
3. stop if it satisfies the goal test or the action budget is spent (with perceived
   poses: the case's tolerance less the perception's measured error,
   :mod:`planning.pose_uncertainty`; the planner plans to the case's own test, and to
   that stricter one once the case's passes);
4. plan from the observed state (``replan="every"``: before every action, executing
   the plan's first action; ``"never"``: once, executing the whole plan, then verifying).
   With ``every``, a planner that returns whole plans (HBFS, A*) is called again only
   when the rest of its previous plan, started from the observed poses, no longer
   solves the case in exact geometry (true footprints, every push swept at 1 mm);
   online planners (PMMR) search again after every action, the paper's protocol;
5. execute, record, observe again and verify: an object observed farther than the
   ``recovery.off_pose_*`` tolerances from where the robot believes it is (a slip, a
   nudge, a seal that gripped nothing) is an ``off_pose`` fault, and the loop plans again
   from what it sees (with either ``replan`` mode); go to 3.

Faults: a robot fault during an action or an observation is classified and, when its
kind is recoverable, recovered (:mod:`app.run.recovery`: stop, cup off, retreat, unlock a
protective stop, reconnect), after which the loop re-observes and plans from what it
sees; the failed action is not counted as executed. Every fault and every recovery
attempt is an event. ``--inject`` faults are armed attempt by attempt
(:mod:`app.run.fault_injection`).

Everything is written to the run directory as it happens (:class:`app.run.record.RunRecorder`);
on a fault that is not recovered, a perception failure or Ctrl-C the robot is stopped and
the summary is still written with its stop reason.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Callable, Protocol

import numpy as np

from app.run.lessons import Lessons
from app.run.record import RunRecorder
from app.run.recovery import PersonNeeded, Recovery, RecoveryFailed, RecoveryPolicy, fault_kind
from perception.errors import ObjectCountError, PerceptionError
from perception.overlay import draw_overlay
from perception.pipeline import perceive, poses_for_case
from perception.stance import ToppledError, stances, toppled_in
from planning.actions import Action
from planning.case import Case, yaw_error
from planning.cost import RobotTimeModel
from planning.errors import RempError
from planning.plan_io import Plan, write_plan
from planning.planners import PlannerOptions, run_planner, split_planner
from planning.pose_uncertainty import inner_tolerance
from planning.validator import validate_actions
from robot.errors import RobotFault

#: Planners that choose one action per search from the current state (the paper's PMMR):
#: with ``replan="every"`` they are asked for one action at a time (one search of their
#: per-step budget), warm-started with the rest of their previous plan.
ONLINE_PLANNERS = frozenset({"pmmr"})

STOP_REASONS = ("solved", "max_actions", "no_plan", "not_solved", "robot_fault",
                "recovery_failed", "perception_failed", "interrupted", "case_build_failed",
                "toppled")


class StateObserver(Protocol):
    """Turns what the robot sees into a ``(n, 3)`` state in the case's object order."""

    name: str

    def observe(self, robot, case: Case, expected: np.ndarray) -> tuple[np.ndarray, dict]:
        """The observed state and details for the event log (e.g. per-object scores).

        ``expected`` ``(n, 3)`` is what the robot believes the state is (the last observed
        state with the moved object at its commanded pose): a prior for telling identical
        objects and look-alike yaws apart, never a substitute for seeing."""


class TruthObserver:
    """``--perception truth``: the simulator's own object poses (backends with ``true_poses``)."""

    name = "truth"

    def observe(self, robot, case: Case, expected: np.ndarray) -> tuple[np.ndarray, dict]:
        if not hasattr(robot, "true_poses"):
            raise RempError(f"robot '{robot.name}' has no ground truth; use --perception rgbd")
        return np.asarray(robot.true_poses(), dtype=float), {}


class RgbdObserver:
    """``--perception rgbd``: capture a frame and run the perception pipeline on it."""

    name = "rgbd"

    def __init__(self, segmenter=None, config=None):
        self.segmenter = segmenter
        self.config = config
        #: the last observation's frame and perception result (for the step pictures)
        self.last: tuple | None = None

    def observe(self, robot, case: Case, expected: np.ndarray) -> tuple[np.ndarray, dict]:
        """Also measures every object's stance (:mod:`perception.stance`): the details'
        ``heights`` (measured tops, m); an object off its base raises
        :class:`~perception.stance.ToppledError` (one that no longer looks like its case
        object from above is found by a loose perception of the same frame)."""
        frame = robot.capture()
        try:
            result = perceive(frame, case, segmenter=self.segmenter, config=self.config,
                              reference=expected)
        except ObjectCountError:
            loose = perceive(frame, case, segmenter=self.segmenter, config=self.config,
                             reference=expected, strict=False)
            fallen = toppled_in(loose, case, expected)
            if not fallen:
                raise
            self.last = (frame, loose)
            raise ToppledError(fallen, frame.name) from None
        self.last = (frame, result)
        measured = stances(result, case)
        fallen = [st for st in measured if not st.flat]
        if fallen:
            raise ToppledError(fallen, frame.name)
        state = poses_for_case(result, case)
        scores = {o.name: float(o.score) for o in result.objects}
        return state, {"frame": frame.name, "scores": scores, "pipeline_s": result.time_s,
                       "heights": {st.name: round(st.top_m, 4) for st in measured}}


@dataclass(frozen=True)
class RunSettings:
    """How one episode runs.

    Attributes:
        planner: planner name, ``PLANNER[:VARIANT]`` (``planning.planners.PLANNERS``).
        options: planner options; ``max_actions`` is replaced by the actions left.
        replan: ``"every"`` (plan before each action) or ``"never"`` (plan once).
        max_actions: actions executed before the run stops unsolved.
        camera: a simulated cell's camera model (``d455`` or ``ideal``, the
            configuration's ``sim_camera.model`` or ``--camera``), recorded in the ``start``
            event and the summary; ``None`` for the real cell.
    """

    planner: str
    options: PlannerOptions
    replan: str = "every"
    max_actions: int = 20
    camera: str | None = None


def pose_errors(case: Case, obj: int, measured: np.ndarray, target: np.ndarray) -> dict:
    """``{"dx", "dy"}`` (m) and ``"dyaw_deg"`` (modulo the object's symmetry) of one object."""
    sym = case.objects[obj].symmetry
    dyaw = float(yaw_error(measured[2], target[2], sym))
    return {"dx": float(measured[0] - target[0]), "dy": float(measured[1] - target[1]),
            "dyaw_deg": math.degrees(dyaw)}


def _error_stats(errors: list[dict]) -> dict:
    """``{mean_mm, max_mm, mean_deg, max_deg}`` of :func:`pose_errors` dicts (position
    error the planar distance; angle the absolute yaw error)."""
    pos = np.array([math.hypot(e["dx"], e["dy"]) for e in errors])
    ang = np.array([abs(e["dyaw_deg"]) for e in errors])
    return {"mean_mm": float(1000 * pos.mean()), "max_mm": float(1000 * pos.max()),
            "mean_deg": float(ang.mean()), "max_deg": float(ang.max())}


def _state_dict(case: Case, state: np.ndarray) -> dict:
    return {name: [float(v) for v in pose] for name, pose in zip(case.names, state)}


class Episode:
    """One run of the loop; :meth:`run` returns the ``remp-run/1`` summary (also written)."""

    def __init__(self, robot, case: Case, settings: RunSettings, observer: StateObserver,
                 recorder: RunRecorder, time_model: RobotTimeModel,
                 on_step: Callable[[str], None] | None = None, draw_steps: bool = True,
                 verdict: Callable[[], dict] | None = None, resume=None,
                 recovery: RecoveryPolicy | None = None, injector=None, seal=None):
        self.robot = robot
        self.case = case
        self.settings = settings
        self.observer = observer
        self.rec = recorder
        self.time_model = time_model
        self.on_step = on_step or (lambda text: None)
        self.draw_steps = draw_steps
        #: the final judgement when the case the loop plans with is not the truth (a case
        #: built from images): called once before the robot closes, it returns at least
        #: ``solved``; see :meth:`summary`
        self.verdict = verdict
        self._verdict: dict | None = None
        self.executed: list[Action] = []
        self.execution_errors: list[dict] = []
        #: per RGB-D observation on a backend that knows the truth: ``_error_stats``
        self.perception_errors: list[dict] = []
        self.plan_time_s = 0.0
        self.perception_time_s = 0.0
        self.robot_time_s = 0.0
        self.state: np.ndarray | None = None
        self.step = 0
        #: the previous plan after its first action, as actions
        self.rest: list[Action] = []
        #: the state the robot believes in: the last observation + commanded poses since
        self.expected = case.start.copy()
        #: the goal test the loop stops on: where poses are perceived, the case's
        #: tolerance less the perception's measured error
        #: (:data:`planning.pose_uncertainty.PERCEPTION_POSE_ERROR`), so that a true error
        #: at the tolerance's edge is corrected rather than declared done; the planner
        #: plans to it once the case's own test passes (:meth:`_plan`)
        self.goal_case = case if observer.name == "truth" else replace(
            case, tolerance=inner_tolerance(case.tolerance))
        #: how faults are recovered (:mod:`app.run.recovery`), and the ``--inject`` faults
        #: (:class:`app.run.fault_injection.Injector`) or ``None``
        self.recovery = Recovery(recovery if recovery is not None else RecoveryPolicy(),
                                 robot, recorder.event, after=self._truth_fields)
        self.injector = injector
        #: the seal points refused so far and what follows (``seal``: the configured cup's
        #: :class:`planning.seal.SealCheck`, the default cup's when ``None``)
        self.lessons = Lessons(seal)
        #: action attempts so far (executed or faulted), the kind injected into the
        #: current one, and one record per fault (``kind``, ``index``, ``injected``)
        self.attempts = 0
        self._injected: str | None = None
        self.faults: list[dict] = []
        self.injections: list[dict] = []
        self._last_fault: tuple[str, str] | None = None
        #: recovery robot time already added to ``robot_time_s`` (s)
        self._recovery_counted = 0.0
        #: a killed run this one goes on with (:class:`app.run.resume.ResumePoint`): its
        #: finished actions count, and are never executed again
        self.resume = resume
        if resume is not None:
            self.executed = list(resume.actions)
            self.execution_errors = list(resume.landing_errors)
            self.perception_errors = list(resume.perception_errors)
            self.robot_time_s = resume.robot_time_s
            self.plan_time_s = resume.plan_time_s
            self.perception_time_s = resume.perception_time_s
            self.step = max(len(resume.actions), resume.next_step)
            self.attempts = resume.attempts
            self.faults = list(resume.faults)
            self.recovery.recovered = resume.recovered
            self.expected = np.array(resume.belief, dtype=float)
            recorder.robot_time_s = self.robot_time_s

    # -- pieces ----------------------------------------------------------------
    def _observe(self) -> np.ndarray:
        segmenter = getattr(getattr(self.observer, "segmenter", None), "name", None)
        self.on_step(f"step {self.step}: observing ({self.observer.name}"
                     + (f", {segmenter} masks" if segmenter else "") + ")")
        t0 = time.monotonic()
        try:
            state, details = self.observer.observe(self.robot, self.case, self.expected)
        except ToppledError as exc:
            # not righted by suction, and its footprint and height are not the model's:
            # the run stops for a person (docs/recovery.md, "After a drop")
            self.perception_time_s += time.monotonic() - t0
            for st in exc.stances:
                self.rec.event("toppled", step=self.step, frame=exc.frame, **st.to_dict())
            raise
        seconds = time.monotonic() - t0
        self.perception_time_s += seconds
        self.state = state
        self.expected = state.copy()
        error = self._perception_error(state)
        if error is not None:
            self.perception_errors.append(error)
            details = {**details, "perception_error": error}
        self.rec.event("observation", step=self.step, perception=self.observer.name,
                       seconds=seconds, poses=_state_dict(self.case, state),
                       at_goal=[bool(v) for v in self.case.at_goal(state)], **details)
        if self.draw_steps:
            self._draw_step(state)
        return state

    def _perception_error(self, state: np.ndarray) -> dict | None:
        """Where the backend knows the truth and the poses were perceived: the perceived
        ``state`` against the true poses, ``{mean_mm, max_mm, mean_deg, max_deg}`` over
        the objects (angles modulo symmetry); else ``None``."""
        if self.observer.name == "truth" or not hasattr(self.robot, "true_poses"):
            return None
        truth = np.asarray(self.robot.true_poses(), dtype=float)
        errors = [pose_errors(self.case, i, state[i], truth[i]) for i in range(self.case.n)]
        return _error_stats(errors)

    def _draw_step(self, state: np.ndarray) -> None:
        """``steps/step_KK.png``: the plot of ``state`` and, after an RGB-D observation,
        the camera's colour image and the perceived masks beside it."""
        from app.render import render_step  # matplotlib: only when steps are drawn

        camera = masks = None
        last = getattr(self.observer, "last", None)
        if last is not None:
            frame, result = last
            camera, masks = frame.color, draw_overlay(result, self.case)
        render_step(self.case, state, self.rec.step_image_path(self.step),
                    title=f"{self.case.name}: step {self.step}, "
                    f"{len(self.executed)} actions, robot {self.robot_time_s:.1f} s",
                    camera=camera, masks=masks)

    def _still_valid_rest(self, state: np.ndarray) -> list[Action] | None:
        """The previous plan's remaining actions, started from the observed poses, when they
        still solve the case from ``state`` in exact geometry (true footprints, every push
        swept); else ``None``."""
        if not self.rest:
            return None
        rebased = []
        for k, a in enumerate(self.rest):
            if all(b.obj != a.obj for b in self.rest[:k]):  # its first move in the rest
                path = a.path.copy()
                path[0] = state[a.obj]
                a = Action(a.kind, a.obj, path, a.seal_point, a.wrist_yaw)
            rebased.append(a)
        report = validate_actions(self.case, rebased, start=state, seal=self.lessons.check)
        return rebased if report.valid and report.solved else None

    def _plan(self, state: np.ndarray, online: bool) -> Plan:
        left = self.settings.max_actions - len(self.executed)
        if not online:
            rest = self._still_valid_rest(state)
            if rest is not None:
                plan = Plan(case=self.case.name, planner=self.settings.planner,
                            params={"reused": True}, actions=rest, solved=True, plan_time_s=0.0)
                self.rec.event("plan", step=self.step, planner=self.settings.planner,
                               actions=len(rest), solved=True, plan_time_s=0.0, reused=True)
                self.on_step(f"step {self.step}: the plan still holds ({len(rest)} to go)")
                return plan
        self.on_step(f"step {self.step}: planning with {self.settings.planner}")
        options = replace(self.settings.options, max_actions=1 if online else left)
        if online:
            # one step per call, but complete plans up to the actions left are kept
            options = replace(options, extra={**options.extra, "plan_limit": left})
        if online and self.rest:
            # warm start: the rest of the previous plan, if it still solves from here
            moves = tuple((int(a.obj), tuple(float(v) for v in a.path[-1])) for a in self.rest)
            options = replace(options, extra={**options.extra, "incumbent": moves})
        # the case's own goal test, and the stricter one once that passes: the last
        # corrections of objects seen inside the tolerance but not by the margin
        target = self.goal_case if self.case.is_solved(state) else self.case
        sub = replace(target, start=state.copy())
        plan = run_planner(self.settings.planner, sub, options)
        self.plan_time_s += plan.plan_time_s
        path = self.rec.plan_path(self.step)
        write_plan(plan, sub, self.time_model, path)
        self.rec.event("plan", step=self.step, planner=self.settings.planner,
                       actions=len(plan.actions), solved=plan.solved,
                       plan_time_s=plan.plan_time_s, file=str(path.relative_to(self.rec.dir)))
        return plan

    def _execute(self, action: Action) -> dict | None:
        """Execute ``action`` and record it; returns what an injected fault that let it
        finish did (``ExecutionResult.injected``). A fault propagates, its partial robot
        time counted."""
        name = self.case.objects[action.obj].name
        index = len(self.executed)
        self.attempts += 1
        self._injected = self.injector.arm(self.attempts) if self.injector else None
        extra = {"injected": self._injected} if self._injected else {}
        if self._injected:
            self.injections.append({"kind": self._injected, "attempt": self.attempts,
                                    "index": index})
        seal = {} if action.seal_point is None else {"seal_point": list(action.seal_point)}
        if action.wrist_yaw is not None:
            seal["wrist_yaw"] = round(float(action.wrist_yaw), 6)
        self.rec.event("action_started", step=self.step, index=index, type=action.kind,
                       object=name, path=action.path, attempt=self.attempts, **seal, **extra)
        self.on_step(f"action {index + 1}: {action.kind} {name}"
                     + (f" (injecting {self._injected})" if self._injected else ""))
        try:
            result = self.robot.execute(action)
        except RobotFault as fault:
            self.robot_time_s += float(getattr(fault, "robot_time_s", 0.0) or 0.0)
            self.rec.robot_time_s = self.robot_time_s
            raise
        self.robot_time_s += result.robot_time_s
        self.rec.robot_time_s = self.robot_time_s
        self.executed.append(action)
        self.expected = self.expected.copy()
        self.expected[action.obj] = action.path[-1]
        fields = {}
        if result.poses_after is not None:
            err = pose_errors(self.case, action.obj, np.asarray(result.poses_after)[action.obj],
                              action.path[-1])
            self.execution_errors.append(err)
            fields["landing_error"] = err
        truth = self.robot.true_poses() if hasattr(self.robot, "true_poses") \
            else result.poses_after
        if truth is not None:
            # what a resumed simulated cell starts from (``remp-app run --resume``)
            fields["true_poses"] = _state_dict(self.case, np.asarray(truth))
        if result.injected is not None:
            fields["injected"] = result.injected
        self.rec.event("action_finished", step=self.step, index=index, type=action.kind,
                       object=name, action_robot_time_s=result.robot_time_s,
                       phases=[[n, s] for n, s in result.phases], **fields)
        return result.injected

    # -- faults ----------------------------------------------------------------
    def _on_fault(self, kind: str, index: int, message: str, injected: str | None,
                  lesson=None, **details) -> None:
        """Record a fault and recover from it (:class:`app.run.recovery.Recovery`); raises
        :class:`RecoveryFailed` when the run must stop. ``lesson``: what a fault with a
        deterministic cause changes (:class:`app.run.lessons.Lesson`): the case the loop
        plans with from now on, or a stop with its reason."""
        self._last_fault = (kind, message)
        self.faults.append({"kind": kind, "index": index, "injected": injected})
        extra = {"injected": injected} if injected else {}
        self.rec.event("fault", kind=kind, index=index, step=self.step, message=message,
                       **extra, **details)
        self.on_step(f"fault ({kind}): {message}")
        if lesson is not None and lesson.change == "stop" and self.recovery.retries(kind):
            self.on_step(f"not retried: {lesson.reason}")
            self.recovery.give_up(kind, index, lesson.reason, **lesson.fields)
        learned = None if lesson is None or lesson.change == "stop" else \
            {"change": lesson.change, "reason": lesson.reason, **lesson.fields}
        self.recovery.handle(kind, index, message, report=details.get("report"),
                             learned=learned)
        self.faults[-1]["recovered"] = True
        if learned is not None:
            # the objects as learned (a seal point, the primitives); the goal test kept
            self.case = lesson.case
            self.goal_case = replace(self.goal_case, objects=lesson.case.objects)
            self.on_step(f"learned: {lesson.reason}")

    def _truth_fields(self) -> dict:
        """``{"true_poses": ...}`` where the backend knows the truth (for ``--resume``)."""
        if not hasattr(self.robot, "true_poses"):
            return {}
        return {"true_poses": _state_dict(self.case, np.asarray(self.robot.true_poses()))}

    def _robot_fault(self, fault: RobotFault, index: int, action: Action | None = None) -> None:
        """Record and recover from ``fault``, met executing ``action`` (``None``: while
        observing); a deterministic seal miss is learned from (:mod:`app.run.lessons`)."""
        injected, self._injected = self._injected, None
        kind = fault_kind(fault)
        lesson = self.lessons.after_miss(fault, action, self.case, bool(injected)) \
            if kind == "suction_miss" and action is not None else None
        if fault.action_index is not None:
            # the backend counts its execute calls; the run counts executed actions
            fault.action_index = index
        details = {"object": fault.obj} if fault.obj else {}
        # a collision: the arm's link and what it touched; a UR protective stop: the
        # controller's report and the cup's state; a fault the vacuum input found: what
        # detected it, the phase and the cup tip's position (m, base frame)
        for key in ("link", "hit", "report", "cup", "detected_by", "phase", "at_xyz"):
            if getattr(fault, key, None):
                details[key] = getattr(fault, key)
        if getattr(fault, "cause", None):
            details["cause"] = fault.cause
        self._on_fault(kind, index, f"{type(fault).__name__}: {fault.one_line()}",
                       injected, lesson, **details)
        self._count_recovery_time()

    def _count_recovery_time(self) -> None:
        """Robot time of the recovery motions goes into the run's robot time."""
        added = self.recovery.robot_time_s - self._recovery_counted
        self._recovery_counted = self.recovery.robot_time_s
        self.robot_time_s += added
        self.rec.robot_time_s = self.robot_time_s

    def _observe_recovering(self) -> np.ndarray:
        """:meth:`_observe`, recovering from robot faults met on the way (a dropped
        connection, a protective stop while moving to the observe pose)."""
        while True:
            try:
                return self._observe()
            except RobotFault as fault:
                self._injected = None
                self._robot_fault(fault, len(self.executed))

    def _off_pose(self, belief: np.ndarray, state: np.ndarray) -> dict:
        """Objects observed farther than the policy's tolerances from ``belief``:
        ``{name: pose errors}`` (:func:`pose_errors`)."""
        p = self.recovery.policy
        off = {}
        for i, name in enumerate(self.case.names):
            err = pose_errors(self.case, i, state[i], belief[i])
            if math.hypot(err["dx"], err["dy"]) > p.off_pose_m or abs(err["dyaw_deg"]) > p.off_pose_deg:
                off[name] = err
        return off

    # -- the loop --------------------------------------------------------------
    def run(self) -> dict:
        """Run the episode to its end; returns the ``remp-run/1`` summary (also written,
        with the ``stop`` event and, when steps are drawn, the GIF). A robot fault that is
        not recovered, a perception failure or Ctrl-C ends it with that stop reason; the
        robot is stopped and closed however it ends."""
        s = self.settings
        online = s.replan == "every" and split_planner(s.planner)[0] in ONLINE_PLANNERS
        self._record_start()
        reason, error = "not_solved", None
        try:
            reason = self._act_until_done(online)
        except KeyboardInterrupt:
            reason, error = "interrupted", "interrupted by the user (Ctrl-C)"
        except RecoveryFailed as exc:
            kind, message = self._last_fault
            if isinstance(exc, PersonNeeded):
                reason, error = "robot_fault", f"{message}: {exc}"
            elif self.recovery.retries(kind):
                reason, error = "recovery_failed", f"{message} (recovery gave up: {exc})"
            else:
                reason, error = "robot_fault", message
        except RobotFault as exc:
            reason, error = "robot_fault", f"{type(exc).__name__}: {exc.one_line()}"
        except RempError as exc:
            if not isinstance(exc, PerceptionError):
                raise
            reason = "toppled" if isinstance(exc, ToppledError) else "perception_failed"
            error = f"{type(exc).__name__}: {exc}"
        finally:
            try:
                if self.verdict is not None:
                    self._verdict = self.verdict()
            finally:
                self._safe_stop()
        return self._finish(reason, error)

    def _record_start(self) -> None:
        """The ``start`` event of a new run, or the ``resumed`` event of a resumed one."""
        s = self.settings
        if self.resume is None:
            self.rec.event("start", case=self.case.name, robot=self.robot.name,
                           planner=s.planner, perception=self.observer.name, replan=s.replan,
                           max_actions=s.max_actions, seed=s.options.seed,
                           **({} if s.camera is None else {"camera": s.camera}))
        else:
            self.rec.event("resumed", step=self.step, actions_kept=len(self.executed),
                           in_flight=self.resume.in_flight)

    def _act_until_done(self, online: bool) -> str:
        """Connect, home and observe, then plan, act and observe until the goal test or a
        limit ends the run; returns the stop reason (``solved``, ``max_actions``,
        ``no_plan``, ``not_solved``). Faults that are not recovered propagate."""
        s = self.settings
        self.robot.connect()
        self.robot_time_s += float(self.robot.home() or 0.0)
        self.rec.robot_time_s = self.robot_time_s
        state = self._observe_recovering()
        plan_queue: list[Action] = []
        planned_once = False
        while True:
            if self.goal_case.is_solved(state):
                return "solved"
            if len(self.executed) >= s.max_actions:
                return "max_actions"
            if not plan_queue:
                if s.replan == "never" and planned_once:
                    return "not_solved"
                plan = self._plan(state, online)
                planned_once = True
                if not plan.actions:
                    return "no_plan"
                plan_queue = list(plan.actions[:1] if s.replan == "every" else plan.actions)
                self.rest = list(plan.actions[1:])
            state, replan = self._act(plan_queue.pop(0))
            if replan:
                plan_queue, planned_once = [], False

    def _act(self, action: Action) -> tuple[np.ndarray, bool]:
        """Execute ``action`` and observe: the ``(n, 3)`` observed state, and whether the
        loop must plan again from it (a robot fault during the action, recovered, after
        which the action is not executed; objects observed off their expected poses)."""
        try:
            injected = self._execute(action)
        except RobotFault as fault:
            self._robot_fault(fault, len(self.executed), action)
            # plan again from what is seen; the failed action is not executed
            self.rest = []
            self.step += 1
            return self._observe_recovering(), True
        self.step += 1
        belief = self.expected.copy()
        state = self._observe_recovering()
        off = self._off_pose(belief, state)
        if not off:
            return state, False
        self._off_pose_fault(off, injected)
        self.rest = []
        self.expected = state.copy()
        return state, True

    def _off_pose_fault(self, off: dict, injected: dict | None) -> None:
        """Record (and recover from) the ``off_pose`` fault of the last executed action:
        the objects ``off`` their expected poses (:meth:`_off_pose`), attributed to the
        fault ``injected`` into the action, if one was and it was not skipped."""
        kind = injected.get("kind") if injected and "skipped" not in injected else None
        self._on_fault("off_pose", len(self.executed) - 1,
                       f"{len(off)} object(s) off the expected pose: "
                       + ", ".join(f"{n} {1000 * math.hypot(e['dx'], e['dy']):.0f} mm "
                                   f"{e['dyaw_deg']:.0f} deg" for n, e in off.items()),
                       kind, objects=off)

    def _finish(self, reason: str, error: str | None) -> dict:
        """Record the end of the run (its ``error`` and ``stop`` events, the summary and
        the GIF); returns the summary."""
        if error:
            self.rec.event("error", step=self.step, reason=reason, message=error)
        summary = self.summary(reason, error)
        self.rec.event("stop", reason=reason, solved=summary["solved"])
        self.rec.write_summary(summary)
        if self.draw_steps:
            self.rec.write_gif()
        return summary

    def _safe_stop(self) -> None:
        try:
            self.robot.stop()
        finally:
            self.robot.close()

    def summary(self, reason: str, error: str | None) -> dict:
        state = self.state if self.state is not None else self.case.start
        final_errors = {name: pose_errors(self.case, i, state[i], self.case.goal[i])
                        for i, name in enumerate(self.case.names)}
        out = {"robot": self.robot.name, "case": self.case.name, "planner": self.settings.planner,
               "perception": self.observer.name, "replan": self.settings.replan,
               "solved": reason == "solved", "actions": len(self.executed),
               "robot_time_s": self.robot_time_s, "plan_time_s": self.plan_time_s,
               "perception_time_s": self.perception_time_s, "final_errors": final_errors,
               "stop_reason": reason, "seed": self.settings.options.seed}
        if self.settings.camera is not None:
            out["camera"] = self.settings.camera
        if self.execution_errors:
            out["execution_error"] = _error_stats(self.execution_errors)
        if self.perception_errors:
            out["perception_error"] = {
                "mean_mm": float(np.mean([e["mean_mm"] for e in self.perception_errors])),
                "max_mm": float(max(e["max_mm"] for e in self.perception_errors)),
                "mean_deg": float(np.mean([e["mean_deg"] for e in self.perception_errors])),
                "max_deg": float(max(e["max_deg"] for e in self.perception_errors)),
                "observations": len(self.perception_errors)}
        by_kind: dict[str, int] = {}
        for f in self.faults:
            by_kind[f["kind"]] = by_kind.get(f["kind"], 0) + 1
        out["attempts"] = self.attempts
        out["faults"] = {"count": len(self.faults),
                         "recovered": sum(1 for f in self.faults if f.get("recovered")),
                         "by_kind": by_kind}
        out["recovery_wait_s"] = self.recovery.wait_s
        if self.injector is not None:
            injected: dict[str, int] = {}
            for i in self.injections:
                injected[i["kind"]] = injected.get(i["kind"], 0) + 1
            out["injected"] = {"spec": self.injector.spec.text, "count": len(self.injections),
                               "by_kind": injected,
                               "detected": sum(1 for f in self.faults if f.get("injected"))}
        if self._verdict is not None:
            # the loop's belief (perceived poses against the built case) and the truth
            out["perceived_solved"] = out["solved"]
            out["perceived_final_errors"] = out["final_errors"]
            out["solved"] = bool(self._verdict["solved"])
            out.update({k: v for k, v in self._verdict.items() if k != "solved"})
        if error:
            out["error"] = error
        return out
