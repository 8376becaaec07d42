"""UR5e kinematics in pure numpy: standard-DH forward kinematics and analytic inverse.

Frames: the robot base frame (DH frame 0: z up, the table plane at ``z = table_z``);
the flange is DH frame 6. Joint angles ``q`` are ``(6,)`` radians; poses are ``(4, 4)``
homogeneous transforms in metres. A tool (e.g. the suction cup) is a fixed transform
``T_flange_tool`` appended to the flange.

The inverse follows the closed-form UR solution (wrist point -> shoulder pan, wrist 2,
wrist 3, then the planar elbow problem): up to 8 solutions, each mapped onto the joint
limits by adding multiples of 2 pi, and the one closest to a seed configuration chosen.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from planning.arm.errors import NoIKSolutionError, OutOfReachError

#: UR5e standard DH parameters (m, rad), joints 1..6.
UR5E_D = np.array([0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996])
UR5E_A = np.array([0.0, -0.425, -0.3922, 0.0, 0.0, 0.0])
UR5E_ALPHA = np.array([np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0])

#: UR5e joint limits (rad): +-2 pi for every joint except the elbow (+-pi).
UR5E_LOWER = np.array([-2 * np.pi, -2 * np.pi, -np.pi, -2 * np.pi, -2 * np.pi, -2 * np.pi])
UR5E_UPPER = -UR5E_LOWER

#: Largest entry-wise residual of FK(q) - T (m, and unitless for the rotation part) above
#: which an IK candidate is rejected (numerical safety net).
IK_RESIDUAL_TOL = 1e-6
#: |sin(q5)| below this is treated as the wrist singularity (q6 taken from the seed).
WRIST_SINGULAR_EPS = 1e-9


@dataclass(frozen=True, eq=False)
class DH:
    """Standard Denavit-Hartenberg parameters of a 6-joint UR arm (m, rad), ``(6,)`` each,
    and the joint limits (rad)."""

    d: np.ndarray
    a: np.ndarray
    alpha: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


UR5E = DH(UR5E_D, UR5E_A, UR5E_ALPHA, UR5E_LOWER, UR5E_UPPER)


def dh_transform(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` as a ``(4, 4)`` transform."""
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


def fk_all(q, dh: DH = UR5E) -> list[np.ndarray]:
    """Transforms ``T_0_i`` (base to DH frame i) for i = 1..6, each ``(4, 4)``."""
    q = np.asarray(q, dtype=float).reshape(6)
    T = np.eye(4)
    out = []
    for i in range(6):
        T = T @ dh_transform(q[i], dh.d[i], dh.a[i], dh.alpha[i])
        out.append(T)
    return out


def fk(q, dh: DH = UR5E, T_flange_tool: np.ndarray | None = None) -> np.ndarray:
    """Pose ``(4, 4)`` of the flange (or of the tool when ``T_flange_tool`` is given)."""
    T = fk_all(q, dh)[-1]
    return T if T_flange_tool is None else T @ T_flange_tool


def pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """(position error m, rotation error rad) between two ``(4, 4)`` poses."""
    dp = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    dr = float(Rotation.from_matrix(T_a[:3, :3].T @ T_b[:3, :3]).magnitude())
    return dp, dr


def rigid_inverse(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid ``(4, 4)`` transform."""
    out = np.eye(4)
    R = T[:3, :3]
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def wrap_joint(x):
    """Joint angle(s) (rad, scalar or array) wrapped to [-pi, pi): the convention of the
    analytic solutions before they are mapped onto the joint limits."""
    return (np.asarray(x) + np.pi) % (2 * np.pi) - np.pi


def ik_all(T_target: np.ndarray, dh: DH = UR5E, q6_default: float = 0.0,
           verify: bool = True) -> list[np.ndarray]:
    """All analytic solutions ``(6,)`` (angles wrapped to [-pi, pi)) for flange pose ``T_target``.

    Raises :class:`OutOfReachError` when the wrist point is out of the arm's reach (no
    shoulder or no elbow solution). Each returned solution satisfies FK to
    ``IK_RESIDUAL_TOL`` (checked when ``verify``; :func:`ik` checks only the one it picks).
    ``q6_default`` is used for q6 at the wrist singularity.
    """
    d1, d4, d5, d6 = dh.d[0], dh.d[3], dh.d[4], dh.d[5]
    a2, a3 = dh.a[1], dh.a[2]
    T = np.asarray(T_target, dtype=float)
    R, p = T[:3, :3], T[:3, 3]
    p5 = p - d6 * R[:, 2]
    r = float(np.hypot(p5[0], p5[1]))
    if r < abs(d4):
        raise OutOfReachError(f"wrist point {np.round(p5, 3).tolist()} is inside the shoulder offset")
    psi = np.arctan2(p5[1], p5[0])
    phi = np.arccos(np.clip(d4 / r, -1.0, 1.0))
    sols = []
    elbow_reachable = False
    for th1 in (psi + phi + np.pi / 2, psi - phi + np.pi / 2):
        s1, c1 = np.sin(th1), np.cos(th1)
        c5 = (p[0] * s1 - p[1] * c1 - d4) / d6
        if abs(c5) > 1.0 + 1e-9:
            continue
        c5 = float(np.clip(c5, -1.0, 1.0))
        for th5 in (np.arccos(c5), -np.arccos(c5)):
            s5 = np.sin(th5)
            if abs(s5) < WRIST_SINGULAR_EPS:
                th6 = q6_default
            else:
                th6 = np.arctan2((-R[0, 1] * s1 + R[1, 1] * c1) / s5,
                                 (R[0, 0] * s1 - R[1, 0] * c1) / s5)
            T01 = dh_transform(th1, d1, 0.0, dh.alpha[0])
            T45 = dh_transform(th5, d5, 0.0, dh.alpha[4])
            T56 = dh_transform(th6, d6, 0.0, dh.alpha[5])
            T14 = rigid_inverse(T01) @ T @ rigid_inverse(T45 @ T56)
            # the elbow plane is the xy plane of frame 1 (joints 2-4 rotate about z1)
            px, py = T14[0, 3], T14[1, 3]
            L2 = px * px + py * py
            c3 = (L2 - a2 * a2 - a3 * a3) / (2 * a2 * a3)
            if abs(c3) > 1.0 + 1e-9:
                continue
            elbow_reachable = True
            c3 = float(np.clip(c3, -1.0, 1.0))
            for th3 in (np.arccos(c3), -np.arccos(c3)):
                th2 = np.arctan2(py, px) - np.arctan2(a3 * np.sin(th3), a2 + a3 * np.cos(th3))
                T12 = dh_transform(th2, 0.0, a2, dh.alpha[1])
                T23 = dh_transform(th3, 0.0, a3, dh.alpha[2])
                T34 = rigid_inverse(T12 @ T23) @ T14
                th4 = np.arctan2(T34[1, 0], T34[0, 0])
                q = wrap_joint(np.array([th1, th2, th3, th4, th5, th6]))
                if not verify or np.max(np.abs(fk(q, dh)[:3, :] - T[:3, :])) < IK_RESIDUAL_TOL:
                    sols.append(q)
    if not sols and not elbow_reachable:
        raise OutOfReachError(f"tool position {np.round(p, 3).tolist()} is out of the arm's reach")
    return sols


def branch_of(q, dh: DH = UR5E) -> tuple[int, int, int]:
    """The IK branch ``(shoulder, elbow, wrist)`` of joints ``q`` ``(6,)`` (rad), each +1 or
    -1: which of the two shoulder-pan solutions for the wrist point (``psi +- phi``), the
    sign of the elbow angle ``q3``, the sign of ``sin(q5)`` (wrist up or flipped)."""
    q = np.asarray(q, dtype=float).reshape(6)
    T = fk(q, dh)
    p5 = T[:3, 3] - dh.d[5] * T[:3, 2]
    psi = np.arctan2(p5[1], p5[0])
    shoulder = 1 if float(wrap_joint(q[0] - psi - np.pi / 2)) >= 0.0 else -1
    elbow = 1 if float(wrap_joint(q[2])) >= 0.0 else -1
    wrist = 1 if np.sin(q[4]) >= 0.0 else -1
    return shoulder, elbow, wrist


def ik(T_target: np.ndarray, seed, dh: DH = UR5E, T_flange_tool: np.ndarray | None = None,
       max_joint_step: float | None = None, keep_branch: bool = False,
       yaw_turn: float | None = None) -> np.ndarray:
    """The solution ``(6,)`` closest to ``seed`` (max-norm of the joint difference) for a
    flange pose, or a tool pose when ``T_flange_tool`` is given.

    Every joint of a solution is shifted by multiples of 2 pi towards the seed and must lie
    within the joint limits. ``max_joint_step`` (rad), when given, rejects solutions farther
    than that from the seed (no branch flips inside a continuous motion). ``keep_branch``
    takes only solutions on the seed's branch (:func:`branch_of`): a joint-space transit
    that keeps the arm's posture even where another branch is closer in the joints (a
    big wrist turn must not swing the shoulder over). ``yaw_turn`` (rad, tool-down poses
    only) is the unwrapped tool yaw change from the seed's pose to the target's: with the
    cup pointing down the tool yaw is ``q1 - q6`` plus a constant of the branch, so the
    last wrist joint is taken at ``q6_seed + (q1 - q1_seed) - yaw_turn`` exactly rather
    than at its copy nearest the seed (a planned wrist turn of more than pi keeps its
    direction, and the joint stays where the plan's yaw excursion put it).
    Raises :class:`OutOfReachError` or :class:`NoIKSolutionError`.
    """
    T = np.asarray(T_target, dtype=float)
    if T_flange_tool is not None:
        T = T @ rigid_inverse(T_flange_tool)
    seed = np.asarray(seed, dtype=float).reshape(6)
    sols = ik_all(T, dh, q6_default=float(seed[5]), verify=False)
    best, best_d = None, np.inf
    if sols:
        Q = seed + wrap_joint(np.array(sols) - seed)
        if yaw_turn is not None:
            want6 = seed[5] + (Q[:, 0] - seed[0]) - float(yaw_turn)
            Q[:, 5] = want6 + wrap_joint(Q[:, 5] - want6)
        # bring into the limits by whole turns when the nearest copy lies outside
        Q = np.where(Q > dh.upper + 1e-12, Q - 2 * np.pi, Q)
        Q = np.where(Q < dh.lower - 1e-12, Q + 2 * np.pi, Q)
        ok = np.all((Q <= dh.upper + 1e-12) & (Q >= dh.lower - 1e-12), axis=1)
        if keep_branch:
            want = branch_of(seed, dh)
            ok &= np.array([branch_of(q, dh) == want for q in Q])
        dist = np.max(np.abs(Q - seed), axis=1)
        for k in np.argsort(np.where(ok, dist, np.inf), kind="stable"):
            if not ok[k]:
                break
            if np.max(np.abs(fk(Q[k], dh)[:3, :] - T[:3, :])) < IK_RESIDUAL_TOL:
                best, best_d = Q[k], float(dist[k])
                break
    if best is None:
        branch = " on the current branch" if keep_branch else ""
        raise NoIKSolutionError(f"no joint solution within limits{branch} for tool position "
                                f"{np.round(T[:3, 3], 3).tolist()}")
    if max_joint_step is not None and best_d > max_joint_step:
        raise NoIKSolutionError(f"the closest joint solution is {best_d:.2f} rad from the "
                                f"current configuration (branch change)")
    return best


def tool_down_pose(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    """A ``(4, 4)`` tool pose at ``(x, y, z)`` (m, base frame) pointing straight down.

    The tool z axis is ``-z_base``; the tool x axis makes angle ``yaw`` (rad) with
    ``x_base``: ``R = Rz(yaw) Rx(pi)``.
    """
    c, s = np.cos(yaw), np.sin(yaw)
    T = np.eye(4)
    T[:3, :3] = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])
    T[:3, 3] = (x, y, z)
    return T


def tool_yaw(T: np.ndarray) -> float:
    """Yaw (rad) of a downward tool pose's x axis in the base xy plane."""
    return float(np.arctan2(T[1, 0], T[0, 0]))
