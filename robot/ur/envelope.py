"""The real arm's safety envelope: every URScript program is checked against it before
it is sent (:meth:`robot.ur.backend.UR5eRobot._run`).

The check reads the program **text** (what reaches the socket, not the phase plans it
was built from), tracks the joints through it from the reported ones, and refuses the
whole program with one :class:`~robot.errors.EnvelopeViolation` (naming the program, the
statement's line and text, the quantity, its value and the limit) at the first motion
that

- takes the cup tip (the TCP of ``set_tcp``) outside :attr:`SafetyEnvelope.box` or below
  ``table_z + min_tool_height``, at its start, its end or on the way;
- exceeds ``max_tool_speed`` or ``max_tool_accel`` (the TCP's linear speed and
  acceleration) or ``max_joint_speed`` (any joint) at the peak of its speed profile.

Units: metres, radians, seconds; positions in the robot base frame (z up).

Statements checked: ``def NAME():`` ... ``end``; ``set_tcp(p[...])`` (the TCP is the
flange until one is seen; when the driver gives the configured TCP, ``tcp`` of
:func:`check_program`, every ``set_tcp`` must set exactly that one (within
``TCP_TOLERANCE``) and no motion may come before it, since the controller's TCP is then
the installation's, not the one checked); ``set_payload(m, [cx, cy, cz])`` and
``set_target_payload(m, [cx, cy, cz])`` only when the driver gives the payloads it
computed (``payloads``: the statement's name, the mass in kg and the centre of gravity in
the flange frame in m, each within ``PAYLOAD_TOLERANCE``), and then exactly those; ``movel(p[...], a=, v=, t=, r=)``; ``movej([q1, ..., q6], a=,
v=, t=, r=)`` and ``movej(p[...], ...)`` (the pose solved with
:func:`planning.arm.kinematics.ik` from the current joints, the closest solution, as the
controller picks it); ``sleep(s)``; ``set_tool_digital_out(n, b)``,
``set_standard_digital_out(n, b)``; ``textmsg(...)``; ``#`` comments (from the ``#`` to the
end of the line, as the loopback controller reads them). Arguments must be literals.

Conservative choices (each refuses rather than guesses):

- anything else is refused as not checkable: other functions, variables, expressions,
  control flow, a ``movel`` to joints, a non-zero blend radius ``r`` (we only send
  rest-to-rest motions, and a blend changes the path), an untimed ``movel`` that only
  turns the tool (the controller times pure rotations by rules of its own);
- **paths**: a ``movel`` is a straight tool line (its orientation turning about one
  fixed axis), so its endpoints decide the box and the height (both are convex). Its
  joint path is followed from the current joints at samples (every
  ``LINE_SAMPLE_DISTANCE`` m and ``LINE_SAMPLE_TURN`` rad, refined until no joint steps
  more than ``LINE_SAMPLE_STEP`` rad), each sample the analytic IK branch nearest to the
  one before (:func:`planning.arm.kinematics_batch.follow_path`), as the controller moving
  along the line does; the joints it ends at are tracked, which is not always the IK
  solution closest to the start (the loopback's and :func:`robot.ur.script.action_program`'s
  choice): after a long line they can differ by a turn of wrist 3 or by the shoulder
  branch. A line without such a path (out of reach or through a singularity on the way)
  or leaving the joint limits is refused. A ``movej`` interpolates the joints linearly,
  so its tool path is curved: it is sampled every ``JOINT_SAMPLE_STEP`` rad of the
  largest joint change (forward kinematics with the TCP), and every sample must lie
  inside the limits shrunk by half the largest distance between neighbouring samples
  (the path between two samples stays that close to one of them);
- **speed profiles**: every motion follows a progress ``s(t)`` from 0 to 1 along its path,
  and a peak speed is ``max |dX/ds| * max ds/dt`` (position X of the tool, or a joint),
  a peak tool acceleration ``max |d2X/ds2| * (max ds/dt)^2 + max |dX/ds| * max d2s/dt2``.
  Without ``t`` the controller's trapezoid is known: the leading quantity (the tool's
  path length for ``movel``, the largest joint change for ``movej``) accelerates at
  ``a`` to at most ``v``, defaults ``MOVEL_DEFAULTS`` / ``MOVEJ_DEFAULTS`` as in the
  URScript manual. With ``t`` the manual says only that the time takes precedence over
  ``a`` and ``v``; we assume a symmetric trapezoid whose ramps each last between
  ``MIN_RAMP_FRACTION`` of ``t`` and ``t / 2``, and take the worst case of that family:
  peak ``ds/dt <= 2 / t`` (the triangle) and peak ``d2s/dt2 <= 1 / (f (1 - f) t^2)``
  (the shortest ramps). The robot-time model's own profiles (ramps of ``speed / accel``
  seconds) lie in that family for every move up to about 1 m of tool line or pi rad of
  joint change; the worst case is up to twice their peak speed.

Defaults: the UR5e's rated joint speed (pi rad/s) and a tool acceleration of 4 m/s^2, so
that under these worst-case rules the default envelope admits the planners' programs
(the default model's straight lines peak below 1.0 m/s, its joint transits below about
2.9 m/s^2); lines that pass close to the base axis while the tool turns can still exceed
pi rad/s on wrist 3, and are refused: the robot-time model times straight lines by the
tool's speed and yaw rate, not by the joints.

The check also returns the program's nominal duration (seconds: motions and sleeps at
speed fraction 1), which the driver uses for its finish deadline.
"""
from __future__ import annotations

import ast
import math
import re
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from planning.arm.kinematics import UR5E, fk, ik
from planning.arm.kinematics_batch import fk_frames, follow_path, jacobian
from planning.cost import trapezoid_time
from planning.errors import SettingError
from planning.input_numbers import finite_number, is_finite
from robot.errors import EnvelopeViolation, NoIKSolutionError

#: URScript's ``movel`` defaults: tool acceleration (m/s^2) and speed (m/s).
MOVEL_DEFAULTS = (1.2, 0.25)
#: URScript's ``movej`` defaults: leading-joint acceleration (rad/s^2) and speed (rad/s).
MOVEJ_DEFAULTS = (1.4, 1.05)
#: Shortest ramp assumed for a timed motion, as a fraction of its duration.
MIN_RAMP_FRACTION = 0.2
#: ``movej`` tool-path samples: one per this many radians of the largest joint change.
JOINT_SAMPLE_STEP = 0.01
#: ``movel`` joint-path samples: at least one per ``LINE_SAMPLE_DISTANCE`` m of the line
#: and per ``LINE_SAMPLE_TURN`` rad of the tool's turn, then more until no joint moves more
#: than ``LINE_SAMPLE_STEP`` rad between samples (at most ``MAX_LINE_SAMPLES``).
LINE_SAMPLE_DISTANCE = 0.01
LINE_SAMPLE_TURN = 0.05
LINE_SAMPLE_STEP = 0.05
MIN_LINE_SAMPLES = 9
MAX_LINE_SAMPLES = 2000
#: Tool motions shorter than this (m) and turns smaller than this (rad) count as none.
MOTION_EPS = 1e-9
#: Relative slack on every limit (round-off of values written with 4-6 decimals).
LIMIT_SLACK = 1e-9
#: Joint names, base to wrist 3, for messages.
JOINT_NAMES = ("base", "shoulder", "elbow", "wrist 1", "wrist 2", "wrist 3")
#: Longest statement text quoted in a message (characters).
QUOTE_CHARS = 120
#: Largest difference of a ``set_tcp`` from the configured TCP (m for its position, and
#: for the entries of its rotation matrix): the programs write poses with 6 decimals.
TCP_TOLERANCE = 2e-6
#: Largest difference (kg, m) of a payload statement's values from an allowed payload.
PAYLOAD_TOLERANCE = 2e-6

_DEF = re.compile(r"def\s+([A-Za-z_][A-Za-z0-9_]*)\(\)\s*:")
_CALL = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)\((.*)\)")
_POSE_LITERAL = re.compile(r"\bp\[([^\[\]]*)\]")
_POSE_MARK = "__pose__"
_MOTION_PARAMS = ("a", "v", "t", "r")
_BOX_NAMES = ("x_min", "x_max", "y_min", "y_max", "z_min", "z_max")


class EnvelopeSettingError(SettingError):
    """An inconsistent :class:`SafetyEnvelope` field (``field`` names it, ``reason`` says
    what is wrong; the configuration loader reports both)."""


@dataclass(frozen=True)
class SafetyEnvelope:
    """Limits every program must respect (the configuration's ``safety`` section).

    Attributes:
        box: ``(x_min, x_max, y_min, y_max, z_min, z_max)`` (m, base frame) the cup tip
            (the program's TCP) stays in; the default is generous around the UR5e's reach
            (0.85 m plus the cup).
        min_tool_height: lowest height (m, >= 0) of the cup tip above the table
            (``table_z`` of the robot-time model). The cup seals ``SEAL_GAP`` above an
            object's grasp surface, which is at or above the table, so 0 admits every
            grasp.
        max_tool_speed: the cup tip's peak linear speed (m/s).
        max_tool_accel: the cup tip's peak linear acceleration (m/s^2).
        max_joint_speed: any joint's peak speed (rad/s); the default is the UR5e's rated
            speed, pi (180 degrees/s).
    """

    box: tuple[float, float, float, float, float, float] = (-0.95, 0.95, -0.95, 0.95,
                                                            -0.05, 1.0)
    min_tool_height: float = 0.0
    max_tool_speed: float = 1.0
    max_tool_accel: float = 4.0
    max_joint_speed: float = math.pi

    def __post_init__(self):
        box = tuple(float(v) for v in self.box)
        if len(box) != 6 or not all(math.isfinite(v) for v in box):
            raise EnvelopeSettingError("box", f"expected 6 finite numbers, got {self.box!r}")
        for axis in range(3):
            lo, hi = box[2 * axis], box[2 * axis + 1]
            if lo >= hi:
                raise EnvelopeSettingError("box", f"{_BOX_NAMES[2 * axis]} {lo} must be below "
                                                  f"{_BOX_NAMES[2 * axis + 1]} {hi}")
        object.__setattr__(self, "box", box)
        if not (is_finite(self.min_tool_height) and self.min_tool_height >= 0.0):
            raise EnvelopeSettingError("min_tool_height", f"expected a number >= 0, got "
                                                          f"{self.min_tool_height!r}")
        for name in ("max_tool_speed", "max_tool_accel", "max_joint_speed"):
            value = getattr(self, name)
            if not (is_finite(value) and value > 0.0):
                raise EnvelopeSettingError(name, f"expected a number > 0, got {value!r}")


# ----------------------------------------------------------------- parsing
@dataclass(frozen=True)
class PoseLiteral:
    """A ``p[x, y, z, rx, ry, rz]`` literal (m, rotation vector rad)."""

    values: tuple[float, ...]

    def matrix(self) -> np.ndarray:
        """``(4, 4)`` the pose as a transform."""
        T = np.eye(4)
        T[:3, :3] = Rotation.from_rotvec(self.values[3:]).as_matrix()
        T[:3, 3] = self.values[:3]
        return T


@dataclass(frozen=True)
class Statement:
    """One statement of a program.

    Attributes:
        line: its line number in the program text (1 is the ``def`` line), the number the
            controller's error messages use.
        text: the statement without its comment (quoted in messages).
        fn: the function called.
        args, kwargs: the literal arguments (a pose is a :class:`PoseLiteral`, a joint
            vector a list).
    """

    line: int
    text: str
    fn: str
    args: tuple
    kwargs: dict


@dataclass(frozen=True)
class _Where:
    """The program and line a violation names."""

    program: str
    line: int
    text: str

    def fault(self, what: str) -> EnvelopeViolation:
        text = self.text if len(self.text) <= QUOTE_CHARS else self.text[:QUOTE_CHARS - 3] + "..."
        return EnvelopeViolation(self.program, self.line, text, what)


def _literal(node: ast.AST):
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
            and node.func.id == _POSE_MARK:
        values = ast.literal_eval(node.args[0]) if len(node.args) == 1 else None
        if not isinstance(values, list) or len(values) != 6:
            raise ValueError("a pose needs 6 numbers")
        return PoseLiteral(tuple(finite_number(v) for v in values))
    return ast.literal_eval(node)


def _statement(where: _Where, code: str) -> Statement:
    m = _CALL.fullmatch(code)
    if not m:
        raise where.fault("not checkable: not a function call with literal arguments")
    source = _POSE_LITERAL.sub(lambda g: f"{_POSE_MARK}([{g.group(1)}])", m.group(2))
    try:
        call = ast.parse(f"f({source})", mode="eval").body
        args = tuple(_literal(a) for a in call.args)
        kwargs = {k.arg: _literal(k.value) for k in call.keywords}
    except (SyntaxError, ValueError, TypeError) as exc:
        raise where.fault(f"not checkable: arguments are not literals ({exc})") from None
    if None in kwargs:
        raise where.fault("not checkable: ** arguments")
    return Statement(where.line, code, m.group(1), args, kwargs)


def parse_program(text: str) -> tuple[str, list[Statement]]:
    """The program's name and statements (comments and blank lines dropped).

    Raises:
        EnvelopeViolation: not one ``def NAME():`` ... ``end`` block of checkable
            statements.
    """
    lines = [(k, line.split("#", 1)[0].strip()) for k, line in enumerate(text.split("\n"), 1)]
    code = [(k, c) for k, c in lines if c]
    if not code:
        raise _Where("?", 1, "").fault("not checkable: an empty program")
    first_line, first = code[0]
    m = _DEF.fullmatch(first)
    if not m:
        raise _Where("?", first_line, first).fault("not checkable: a program starts with "
                                                   "'def NAME():'")
    name = m.group(1)
    last_line, last = code[-1]
    if last != "end" or len(code) < 2:
        raise _Where(name, last_line, last).fault("not checkable: a program ends with 'end'")
    return name, [_statement(_Where(name, k, c), c) for k, c in code[1:-1]]


# ----------------------------------------------------------------- speed profiles
@dataclass(frozen=True)
class Timing:
    """A motion's progress profile ``s(t)``, ``s`` from 0 to 1.

    Attributes:
        seconds: its duration (s) at speed fraction 1.
        rate: the peak ``ds/dt`` (1/s).
        accel: the peak ``|d2s/dt2|`` (1/s^2).
    """

    seconds: float
    rate: float
    accel: float


def timed(seconds: float) -> Timing:
    """The worst case of a motion given ``t=seconds``: a symmetric trapezoid with ramps
    between ``MIN_RAMP_FRACTION * seconds`` and ``seconds / 2`` (module docstring)."""
    f = MIN_RAMP_FRACTION
    return Timing(seconds, 2.0 / seconds, 1.0 / (f * (1.0 - f) * seconds * seconds))


def by_limits(length: float, speed: float, accel: float) -> Timing:
    """The controller's trapezoid for a leading quantity of ``length`` (m or rad) at
    ``speed`` and ``accel`` (its units per s and s^2); nothing for a zero length."""
    if length <= MOTION_EPS:
        return Timing(0.0, 0.0, 0.0)
    return Timing(trapezoid_time(length, speed, accel),
                  min(speed, math.sqrt(accel * length)) / length, accel / length)


# ----------------------------------------------------------------- motion paths
@dataclass(frozen=True)
class PathSamples:
    """A motion's path, sampled.

    Attributes:
        points: ``(n, 3)`` cup-tip positions (m, base frame), ends included.
        margin: distance (m) by which the box and the height limit are shrunk for these
            samples (0 when the path between them is straight).
        tool_rate: largest ``|dX/ds|`` of the cup tip (m).
        tool_curvature: largest ``|d2X/ds2|`` of the cup tip (m).
        joint_rates: ``(6,)`` largest ``|dq_i/ds|`` per joint (rad).
    """

    points: np.ndarray
    margin: float
    tool_rate: float
    tool_curvature: float
    joint_rates: np.ndarray


def joint_path(q0: np.ndarray, q1: np.ndarray, tcp: np.ndarray) -> PathSamples:
    """A ``movej`` from ``q0`` to ``q1`` ``(6,)`` (linear in the joints), its tool path
    sampled every ``JOINT_SAMPLE_STEP`` rad of the largest joint change."""
    dq = q1 - q0
    n = max(2, math.ceil(float(np.max(np.abs(dq))) / JOINT_SAMPLE_STEP) + 1)
    s = np.linspace(0.0, 1.0, n)
    frames = fk_frames(q0 + s[:, None] * dq)
    points = (frames[:, 6] @ tcp)[:, :3, 3]
    velocity = jacobian(frames, points)[:, :3, :] @ dq            # dX/ds, (n, 3)
    curvature = np.linalg.norm(np.diff(velocity, axis=0), axis=1) / np.diff(s)
    chord = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return PathSamples(points, 0.5 * float(np.max(chord)),
                       float(np.max(np.linalg.norm(velocity, axis=1))),
                       float(np.max(curvature)), np.abs(dq))


def _turns(w: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``(n, 3, 3)`` rotations ``exp(s_k [w])`` for the rotation vector ``w`` (rad)."""
    angle = float(np.linalg.norm(w))
    out = np.broadcast_to(np.eye(3), (len(s), 3, 3)).copy()
    if angle < MOTION_EPS:
        return out
    k = w / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    th = s * angle
    return out + np.sin(th)[:, None, None] * K + (1 - np.cos(th))[:, None, None] * (K @ K)


def _line_poses(T0: np.ndarray, T1: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(n, 4, 4)`` tool poses along the straight line from ``T0`` to ``T1`` (the
    orientation turning about one fixed axis), and the constant ``d(pose)/ds`` ``(6,)``
    (linear m, angular rad; base frame)."""
    s = np.linspace(0.0, 1.0, n)
    dp = T1[:3, 3] - T0[:3, 3]
    w = Rotation.from_matrix(T0[:3, :3].T @ T1[:3, :3]).as_rotvec()  # tool frame
    poses = np.broadcast_to(np.eye(4), (n, 4, 4)).copy()
    poses[:, :3, :3] = T0[:3, :3] @ _turns(w, s)
    poses[:, :3, 3] = T0[:3, 3] + s[:, None] * dp
    return poses, np.concatenate([dp, T0[:3, :3] @ w])


def line_path(where: _Where, q0: np.ndarray, T0: np.ndarray, T1: np.ndarray,
              tcp: np.ndarray) -> tuple[PathSamples, np.ndarray]:
    """A ``movel`` from the tool pose ``T0`` (joints ``q0``) to ``T1``: a straight tool
    line, its joint path followed from ``q0`` at samples (module docstring); the path and
    the joints ``(6,)`` it ends at (rad, continuous from ``q0``).

    Raises:
        EnvelopeViolation: no continuous joint path follows the line, or it leaves the
            joint limits.
    """
    distance = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
    turn = float(Rotation.from_matrix(T0[:3, :3].T @ T1[:3, :3]).magnitude())
    n = max(MIN_LINE_SAMPLES, math.ceil(distance / LINE_SAMPLE_DISTANCE) + 1,
            math.ceil(turn / LINE_SAMPLE_TURN) + 1)
    for _ in range(2):
        poses, twist = _line_poses(T0, T1, n)
        Q = follow_path(poses, q0, T_flange_tool=tcp)
        if Q is None:
            raise where.fault("not checkable: no continuous joint path follows the line "
                              "(out of reach or a singularity on the way)")
        biggest = float(np.max(np.abs(np.diff(Q, axis=0))))
        if biggest <= LINE_SAMPLE_STEP or n >= MAX_LINE_SAMPLES:
            break
        n = min(MAX_LINE_SAMPLES, math.ceil((n - 1) * biggest / LINE_SAMPLE_STEP) + 1)
    _check_joint_limits(where, Q)
    frames = fk_frames(Q)
    J = jacobian(frames, (frames[:, 6] @ tcp)[:, :3, 3])
    try:
        rates = np.linalg.solve(J, np.broadcast_to(twist, (len(Q), 6))[:, :, None])[:, :, 0]
    except np.linalg.LinAlgError:
        raise where.fault("not checkable: the line passes a singularity") from None
    mean_rates = np.abs(np.diff(Q, axis=0)) * (len(Q) - 1)
    rates = np.maximum(np.abs(rates).max(axis=0), mean_rates.max(axis=0))
    return PathSamples(np.stack([T0[:3, 3], T1[:3, 3]]), 0.0, distance, 0.0, rates), Q[-1]


def _check_joint_limits(where: _Where, Q: np.ndarray) -> None:
    low = Q < UR5E.lower - LIMIT_SLACK
    high = Q > UR5E.upper + LIMIT_SLACK
    if low.any() or high.any():
        k = int(np.argmax((low | high).any(axis=0)))
        value = float(Q[:, k].min() if low[:, k].any() else Q[:, k].max())
        raise where.fault(f"{JOINT_NAMES[k]} joint at {value:.3f} rad passes its limit "
                          f"[{UR5E.lower[k]:.3f}, {UR5E.upper[k]:.3f}] rad")


# ----------------------------------------------------------------- limits
def _check_points(where: _Where, path: PathSamples, envelope: SafetyEnvelope,
                  table_z: float) -> None:
    lo = np.array(envelope.box[0::2]) + path.margin
    hi = np.array(envelope.box[1::2]) - path.margin
    floor = table_z + envelope.min_tool_height + path.margin
    P = path.points
    bad = np.any(P < lo - LIMIT_SLACK, axis=1) | np.any(P > hi + LIMIT_SLACK, axis=1) | \
        (P[:, 2] < floor - LIMIT_SLACK)
    if not bad.any():
        return
    p = P[int(np.argmax(bad))]
    at = f"tool at ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m"
    shrunk = f" (shrunk by {path.margin:.4f} m between samples)" if path.margin > 0 else ""
    for axis in range(3):
        if p[axis] < lo[axis] - LIMIT_SLACK:
            raise where.fault(f"{at}: {'xyz'[axis]} {p[axis]:.4f} m < box "
                              f"{_BOX_NAMES[2 * axis]} {lo[axis]:.4f} m{shrunk}")
        if p[axis] > hi[axis] + LIMIT_SLACK:
            raise where.fault(f"{at}: {'xyz'[axis]} {p[axis]:.4f} m > box "
                              f"{_BOX_NAMES[2 * axis + 1]} {hi[axis]:.4f} m{shrunk}")
    raise where.fault(f"{at}: height z {p[2]:.4f} m < table_z + min_tool_height "
                      f"{floor:.4f} m{shrunk}")


def _over(value: float, limit: float) -> bool:
    return value > limit * (1.0 + LIMIT_SLACK)


def _check_rates(where: _Where, path: PathSamples, timing: Timing,
                 envelope: SafetyEnvelope) -> None:
    speed = path.tool_rate * timing.rate
    if _over(speed, envelope.max_tool_speed):
        raise where.fault(f"tool speed {speed:.3f} m/s > max_tool_speed "
                          f"{envelope.max_tool_speed:.3f} m/s")
    accel = path.tool_curvature * timing.rate ** 2 + path.tool_rate * timing.accel
    if _over(accel, envelope.max_tool_accel):
        raise where.fault(f"tool acceleration {accel:.3f} m/s^2 > max_tool_accel "
                          f"{envelope.max_tool_accel:.3f} m/s^2")
    joints = path.joint_rates * timing.rate
    k = int(np.argmax(joints))
    if _over(float(joints[k]), envelope.max_joint_speed):
        raise where.fault(f"{JOINT_NAMES[k]} joint speed {joints[k]:.3f} rad/s > "
                          f"max_joint_speed {envelope.max_joint_speed:.3f} rad/s")


# ----------------------------------------------------------------- statements
@dataclass(frozen=True)
class _Motion:
    target: object
    a: float
    v: float
    t: float


def _motion_args(where: _Where, stmt: Statement, defaults: tuple[float, float]) -> _Motion:
    names = ("target",) + _MOTION_PARAMS
    if len(stmt.args) > len(names):
        raise where.fault(f"not checkable: {stmt.fn} takes at most {len(names)} arguments")
    values = dict(zip(names, stmt.args))
    for key, value in stmt.kwargs.items():
        if key not in _MOTION_PARAMS or key in values:
            raise where.fault(f"not checkable: argument {key}= of {stmt.fn}")
        values[key] = value
    if "target" not in values:
        raise where.fault(f"not checkable: {stmt.fn} without a target")
    try:
        a, v, t, r = (finite_number(values.get(k, d)) for k, d in
                      zip(_MOTION_PARAMS, (defaults[0], defaults[1], 0.0, 0.0)))
    except ValueError as exc:
        raise where.fault(f"not checkable: {exc}") from None
    if r != 0.0:
        raise where.fault(f"not checkable: blend radius r={r:g} (only rest-to-rest motions "
                          f"are checked)")
    if t < 0.0:
        raise where.fault(f"not checkable: negative time t={t:g}")
    if t == 0.0 and (a <= 0.0 or v <= 0.0):
        raise where.fault(f"not checkable: a={a:g}, v={v:g} must be positive")
    return _Motion(values["target"], a, v, t)


class _Program:
    """The arm's state through one program: joints (rad), TCP, elapsed nominal seconds."""

    def __init__(self, name: str, envelope: SafetyEnvelope, q_start: np.ndarray,
                 table_z: float, tcp: np.ndarray | None = None, payloads=None):
        self.name, self.envelope, self.table_z = name, envelope, float(table_z)
        self.q = np.asarray(q_start, dtype=float).reshape(6).copy()
        self.tcp = np.eye(4)
        self.expected_tcp = None if tcp is None else np.asarray(tcp, dtype=float)
        self.tcp_set = False
        self.payloads = None if payloads is None else tuple(payloads)
        self.seconds = 0.0

    def run(self, stmt: Statement) -> None:
        where = _Where(self.name, stmt.line, stmt.text)
        handler = _HANDLERS.get(stmt.fn)
        if handler is None:
            raise where.fault(f"not checkable: unknown statement {stmt.fn!r} (checked: "
                              f"{', '.join(sorted(_HANDLERS))})")
        handler(self, where, stmt)

    def _solve(self, where: _Where, T: np.ndarray) -> np.ndarray:
        try:
            return ik(T, self.q, T_flange_tool=self.tcp)
        except NoIKSolutionError as exc:
            raise where.fault(f"not checkable: no joint solution for the target "
                              f"({exc.reason})") from None

    def _tcp_known(self, where: _Where) -> None:
        if self.expected_tcp is not None and not self.tcp_set:
            raise where.fault("a motion before set_tcp: the controller's TCP would be the "
                              "installation's, not the configured one (tool.tcp_xyz_m)")

    def _finish(self, where: _Where, path: PathSamples, timing: Timing, q1: np.ndarray):
        _check_points(where, path, self.envelope, self.table_z)
        _check_rates(where, path, timing, self.envelope)
        self.q = q1
        self.seconds += timing.seconds

    def movel(self, where: _Where, stmt: Statement) -> None:
        m = _motion_args(where, stmt, MOVEL_DEFAULTS)
        self._tcp_known(where)
        if not isinstance(m.target, PoseLiteral):
            raise where.fault("not checkable: movel to a joint vector (send a pose)")
        T0, T1 = fk(self.q, T_flange_tool=self.tcp), m.target.matrix()
        distance = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
        turn = float(Rotation.from_matrix(T0[:3, :3].T @ T1[:3, :3]).magnitude())
        if m.t == 0.0 and distance <= MOTION_EPS and turn > MOTION_EPS:
            raise where.fault("not checkable: an untimed movel that only turns the tool")
        timing = timed(m.t) if m.t > 0.0 else by_limits(distance, m.v, m.a)
        path, q1 = line_path(where, self.q, T0, T1, self.tcp)
        self._finish(where, path, timing, q1)

    def movej(self, where: _Where, stmt: Statement) -> None:
        m = _motion_args(where, stmt, MOVEJ_DEFAULTS)
        self._tcp_known(where)
        if isinstance(m.target, PoseLiteral):
            q1 = self._solve(where, m.target.matrix())
        else:
            try:
                q1 = np.array([finite_number(v) for v in m.target], dtype=float)
            except (TypeError, ValueError):
                q1 = np.zeros(0)
            if q1.shape != (6,):
                raise where.fault("not checkable: movej needs a pose or 6 joint angles")
            _check_joint_limits(where, q1[None])
        spread = float(np.max(np.abs(q1 - self.q)))
        timing = timed(m.t) if m.t > 0.0 else by_limits(spread, m.v, m.a)
        self._finish(where, joint_path(self.q, q1, self.tcp), timing, q1)

    def set_tcp(self, where: _Where, stmt: Statement) -> None:
        if len(stmt.args) != 1 or stmt.kwargs or not isinstance(stmt.args[0], PoseLiteral):
            raise where.fault("not checkable: set_tcp takes one pose p[...]")
        tcp = stmt.args[0].matrix()
        if self.expected_tcp is not None:
            dp = float(np.max(np.abs(tcp[:3, 3] - self.expected_tcp[:3, 3])))
            dr = float(np.max(np.abs(tcp[:3, :3] - self.expected_tcp[:3, :3])))
            if max(dp, dr) > TCP_TOLERANCE:
                x = self.expected_tcp[:3, 3]
                rv = Rotation.from_matrix(self.expected_tcp[:3, :3]).as_rotvec()
                raise where.fault(
                    f"set_tcp differs from the configured TCP p[{x[0]:.6f}, {x[1]:.6f}, "
                    f"{x[2]:.6f}, {rv[0]:.6f}, {rv[1]:.6f}, {rv[2]:.6f}] (tool.tcp_xyz_m, "
                    f"tool.tcp_rpy_deg) by {1000 * dp:.3f} mm, rotation entries {dr:.2e}")
        self.tcp = tcp
        self.tcp_set = True

    def payload(self, where: _Where, stmt: Statement) -> None:
        if self.payloads is None:
            raise where.fault(f"not checkable: {stmt.fn} (no payload is configured: "
                              f"tool.mass_kg)")
        args = stmt.args
        try:
            if len(args) != 2 or stmt.kwargs or not isinstance(args[1], list) \
                    or len(args[1]) != 3:
                raise ValueError
            mass = finite_number(args[0])
            cog = np.array([finite_number(v) for v in args[1]])
        except (TypeError, ValueError):
            raise where.fault(f"not checkable: {stmt.fn} takes a mass and [cx, cy, cz]") \
                from None
        for fn, m, c in self.payloads:
            if fn == stmt.fn and abs(mass - m) <= PAYLOAD_TOLERANCE \
                    and float(np.max(np.abs(cog - np.asarray(c)))) <= PAYLOAD_TOLERANCE:
                return
        allowed = "; ".join(f"{fn}({m:.6f}, [{c[0]:.6f}, {c[1]:.6f}, {c[2]:.6f}])"
                            for fn, m, c in self.payloads)
        raise where.fault(f"payload {mass:.6f} kg at {np.round(cog, 6).tolist()} m is none "
                          f"of the computed ones (tool and held objects): {allowed}")

    def sleep(self, where: _Where, stmt: Statement) -> None:
        try:
            seconds = finite_number(stmt.args[0]) if len(stmt.args) == 1 and not stmt.kwargs \
                else -1.0
        except ValueError:
            seconds = -1.0
        if seconds < 0.0:
            raise where.fault("not checkable: sleep takes one number of seconds >= 0")
        self.seconds += seconds

    def digital_out(self, where: _Where, stmt: Statement) -> None:
        args = stmt.args
        if len(args) != 2 or stmt.kwargs or isinstance(args[0], bool) \
                or not isinstance(args[0], int) or args[0] < 0 or not isinstance(args[1], bool):
            raise where.fault(f"not checkable: {stmt.fn} takes an output number and True "
                              f"or False")

    def textmsg(self, where: _Where, stmt: Statement) -> None:
        if stmt.kwargs or any(isinstance(a, PoseLiteral) for a in stmt.args):
            raise where.fault("not checkable: textmsg takes plain literals")


_HANDLERS = {
    "movel": _Program.movel,
    "movej": _Program.movej,
    "set_tcp": _Program.set_tcp,
    "set_payload": _Program.payload,
    "set_target_payload": _Program.payload,
    "sleep": _Program.sleep,
    "set_tool_digital_out": _Program.digital_out,
    "set_standard_digital_out": _Program.digital_out,
    "textmsg": _Program.textmsg,
}


def check_program(text: str, envelope: SafetyEnvelope, q_start: np.ndarray,
                  table_z: float, tcp: np.ndarray | None = None,
                  payloads=None) -> float:
    """Check the program ``text`` against ``envelope`` (module docstring).

    Args:
        text: the URScript program, exactly as it will be sent.
        envelope: the limits.
        q_start: ``(6,)`` the joints (rad) the program starts from (the reported ones).
        table_z: the table's height (m, base frame; the robot-time model's).
        tcp: ``(4, 4)`` the configured TCP in the flange frame (m): every ``set_tcp``
            must set it, before the first motion; ``None``: any ``set_tcp`` is followed.
        payloads: the payload statements allowed, ``(name, mass kg, (cx, cy, cz) m)``
            each (``set_payload`` or ``set_target_payload``; the tool alone and the tool
            with each held object of known mass); ``None``: payload statements are
            refused.

    Returns:
        The program's nominal duration (s): its motions' durations (``t``, or the
        controller's trapezoid from ``a`` and ``v``) and its sleeps, at speed fraction 1.

    Raises:
        EnvelopeViolation: the first motion that leaves the envelope, or the first
            statement that cannot be checked; it names the program, the line and the
            statement.
    """
    name, statements = parse_program(text)
    program = _Program(name, envelope, q_start, table_z, tcp, payloads)
    for stmt in statements:
        program.run(stmt)
    return program.seconds
