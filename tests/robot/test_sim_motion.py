"""Timed tool paths: trapezoid progress and the phase plans of the primitives (no PyBullet)."""
from __future__ import annotations

import numpy as np
import pytest

from planning.actions import Action
from planning.arm.phases import MOVE, SEAL_GAP, plan_action
from planning.arm.tool_motion import ToolWaypoint, segment_samples, trapezoid_progress
from planning.case_io import resolve_case
from planning.cost import RobotTimeModel, cumulative_yaw


def test_trapezoid_progress_is_monotone_rest_to_rest():
    t = np.linspace(0.0, 2.0, 401)
    for t_acc in (0.1, 0.5, 5.0):
        s = trapezoid_progress(t, 2.0, t_acc)
        assert s[0] == 0.0 and s[-1] == pytest.approx(1.0)
        assert np.all(np.diff(s) >= -1e-12)
        v = np.diff(s) / np.diff(t)
        assert v[0] < 0.1 * v.max() and v[-1] < 0.1 * v.max()   # starts and ends at rest


def test_segment_samples_end_exactly_and_count_steps():
    a, b = ToolWaypoint.at(0, 0, 0, 0.0), ToolWaypoint.at(0.3, 0, 0.1, 1.0)
    out = segment_samples(a, b, 1.0, 1 / 240, 0.5)
    assert len(out) == 240 and out[-1] is b
    assert np.all(np.diff([w.xyz[0] for w in out]) >= 0)


def test_cumulative_yaw_takes_the_shorter_arc():
    path = np.array([[0, 0, 3.0], [0, 0, -3.0], [0, 0, -2.0]])
    assert np.allclose(cumulative_yaw(path), [3.0, 2 * np.pi - 3.0, 2 * np.pi - 2.0])


def test_phase_plans_follow_the_time_model():
    case = resolve_case("demo")
    model = RobotTimeModel()
    p = case.start
    actions = [Action.pick_place(2, p[2], p[2] + [0.1, 0.0, 3.0]),
               Action.push(0, [p[0], p[0] + [-0.1, 0.0, 0.5], p[0] + [-0.1, -0.1, -0.5]])]
    for action in actions:
        phases = plan_action(action, case, model)
        assert [(ph.name, ph.seconds) for ph in phases] == model.phases(action, case)
        moves = [ph for ph in phases if ph.kind == MOVE]
        for ph in moves:
            assert sum(seg.seconds for seg in ph.segments) == pytest.approx(ph.seconds)
        top = case.objects[action.obj].height + SEAL_GAP
        ends = {ph.name: ph.segments[-1].end for ph in moves}
        assert np.allclose(ends["descend"].xyz, [*action.from_pose[:2], top])
        assert np.allclose(ends["return"].xyz, model.home_for(case.workspace))
        # the long moves are joint-space transits, the rest straight tool lines
        assert [ph.name for ph in moves if ph.segments[0].joint] == ["approach", "return"]
        last = ends["place"] if "place" in ends else ends["drag"]
        assert np.allclose(last.xyz, [*action.to_pose[:2], top])
        # the wrist turns by the object's (shorter-arc) yaw change
        turn = last.yaw - ends["descend"].yaw
        assert turn == pytest.approx(cumulative_yaw(action.path)[-1] - action.path[0, 2])
