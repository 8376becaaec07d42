"""Timed tool motions: straight-line tool paths with trapezoidal progress profiles.

A :class:`ToolWaypoint` is a downward tool pose (position ``(3,)`` m in the base frame,
yaw rad, not wrapped so that a rotation's direction is explicit). A segment between two
waypoints lasts a given number of seconds (taken from the robot-time model) and is
sampled every physics step ``dt``; progress follows a trapezoidal speed profile with
acceleration phases of ``t_acc`` seconds (shortened to half the duration when needed).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ToolWaypoint:
    """A downward tool pose: ``xyz`` ``(3,)`` metres (base frame) and ``yaw`` radians."""

    xyz: np.ndarray
    yaw: float

    @classmethod
    def at(cls, x: float, y: float, z: float, yaw: float) -> "ToolWaypoint":
        return cls(np.array([x, y, z], dtype=float), float(yaw))


def trapezoid_progress(t: np.ndarray, duration: float, t_acc: float) -> np.ndarray:
    """Progress ``s(t)`` in [0, 1] of a rest-to-rest trapezoidal profile of ``duration`` s.

    ``t_acc`` (s) is the length of each acceleration ramp (clipped to ``duration / 2``).
    """
    t = np.clip(np.asarray(t, dtype=float), 0.0, duration)
    if duration <= 0.0:
        return np.ones_like(t)
    ta = float(np.clip(t_acc, 1e-9, duration / 2.0))
    v = 1.0 / (duration - ta)            # peak progress rate (1/s)
    a = v / ta
    s = np.where(t < ta, 0.5 * a * t * t,
                 np.where(t <= duration - ta, 0.5 * a * ta * ta + v * (t - ta),
                          1.0 - 0.5 * a * (duration - t) ** 2))
    return np.clip(s, 0.0, 1.0)


def pivot_point(w: ToolWaypoint, pivot) -> np.ndarray:
    """``(3,)`` base-frame position (m) of the point ``pivot`` ``(2,)`` (m, tool frame,
    at the tool tip's height) of the downward tool pose ``w``."""
    c, s = np.cos(w.yaw), np.sin(w.yaw)
    return w.xyz + np.array([c * pivot[0] - s * pivot[1], s * pivot[0] + c * pivot[1], 0.0])


def segment_samples(start: ToolWaypoint, end: ToolWaypoint, duration: float, dt: float,
                    t_acc: float, pivot=None) -> list[ToolWaypoint]:
    """Tool poses at each physics step of a straight segment; the last one is ``end``.

    The number of samples is ``max(1, round(duration / dt))``; position and yaw are
    interpolated with the same progress (synchronised translation and rotation).
    ``pivot``: ``(2,)`` a point fixed to the tool (m, tool frame) that moves on the
    straight line instead of the tool tip (a held object's origin: the tip then sweeps
    the arc the turn gives it); ``None``: the tip moves straight.
    """
    n = max(1, int(round(duration / dt)))
    t = np.arange(1, n + 1) * (duration / n)
    s = trapezoid_progress(t, duration, t_acc)
    if pivot is None:
        out = [ToolWaypoint(start.xyz + si * (end.xyz - start.xyz),
                            start.yaw + si * (end.yaw - start.yaw)) for si in s[:-1]]
    else:
        a, b = pivot_point(start, pivot), pivot_point(end, pivot)
        out = []
        for si in s[:-1]:
            yaw = start.yaw + si * (end.yaw - start.yaw)
            c, sn = np.cos(yaw), np.sin(yaw)
            p = a + si * (b - a)
            out.append(ToolWaypoint(p - np.array([c * pivot[0] - sn * pivot[1],
                                                  sn * pivot[0] + c * pivot[1], 0.0]), yaw))
    out.append(end)
    return out


def pivot_pieces(start: ToolWaypoint, end: ToolWaypoint, pivot, max_turn: float
                 ) -> list[ToolWaypoint]:
    """The ends of straight tool-tip lines that follow the pivoted segment of
    :func:`segment_samples` (from ``start`` to ``end`` with ``pivot``, ``(2,)`` m, tool
    frame): its poses at ``k`` equal steps of progress, ``k`` the fewest that turn by at
    most ``max_turn`` rad each; the last one is ``end`` (``[end]`` alone without a pivot
    or a turn). Along such a line the pivot leaves its straight path by at most
    ``|pivot| (1 - cos(max_turn / 2))`` m. For controllers whose straight lines move the
    tool tip (URScript's ``movel``)."""
    turn = abs(float(end.yaw - start.yaw))
    k = max(1, int(np.ceil(turn / max_turn - 1e-9)))
    if pivot is None or k == 1:
        return [end]
    a, b = pivot_point(start, pivot), pivot_point(end, pivot)
    out = []
    for j in range(1, k):
        u = j / k
        yaw = start.yaw + u * (end.yaw - start.yaw)
        c, sn = np.cos(yaw), np.sin(yaw)
        out.append(ToolWaypoint(a + u * (b - a) - np.array([c * pivot[0] - sn * pivot[1],
                                                            sn * pivot[0] + c * pivot[1], 0.0]),
                                yaw))
    out.append(end)
    return out
