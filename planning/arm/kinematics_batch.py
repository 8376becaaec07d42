"""UR5e kinematics for many configurations at once (vectorised numpy), the same
conventions as :mod:`planning.arm.kinematics` (standard DH, base frame, metres, radians).

- :func:`fk_frames`: every DH frame for ``(n, 6)`` joint rows;
- :func:`jacobian`: geometric Jacobians of points fixed to the flange;
- :func:`ik_candidates`: the 8 analytic inverse-kinematics branches for ``(n, 4, 4)``
  flange poses (NaN where a branch does not exist or sits on the wrist singularity);
- :func:`follow_path`: the continuous joint path through a sequence of tool poses from
  known start joints, the branch chosen for continuity as a controller moving along the
  path does.

Used where a path is checked at many samples (:mod:`robot.ur.envelope`); the scalar
functions of :mod:`planning.arm.kinematics` stay the reference (the tests compare both).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from planning.arm.kinematics import DH, UR5E, WRIST_SINGULAR_EPS, rigid_inverse, wrap_joint

#: Largest residual (m, and rotation-matrix entries) of a solution in :func:`follow_path`.
PATH_RESIDUAL_TOL = 1e-6


@lru_cache(maxsize=64)
def _dh_basis(d: float, a: float, alpha: float) -> np.ndarray:
    """``(3, 4, 4)`` constant matrices ``A, B, C`` of ``Rz(theta) Tz(d) Tx(a) Rx(alpha) =
    cos(theta) A + sin(theta) B + C`` (a pure function of the DH constants, memoised)."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    basis = np.array([[[1, 0, 0, a], [0, ca, -sa, 0], [0, 0, 0, 0], [0, 0, 0, 0]],
                      [[0, -ca, sa, 0], [1, 0, 0, a], [0, 0, 0, 0], [0, 0, 0, 0]],
                      [[0, 0, 0, 0], [0, 0, 0, 0], [0, sa, ca, d], [0, 0, 0, 1]]], dtype=float)
    basis.setflags(write=False)
    return basis


def _dh(theta: np.ndarray, d: float, a: float, alpha: float) -> np.ndarray:
    """``(n, 4, 4)`` ``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` for angles ``theta`` ``(n,)``."""
    A, B, C = _dh_basis(float(d), float(a), float(alpha))
    return np.cos(theta)[:, None, None] * A + np.sin(theta)[:, None, None] * B + C


def _inverse(T: np.ndarray) -> np.ndarray:
    """Inverses of rigid transforms ``(n, 4, 4)``."""
    out = np.zeros_like(T)
    Rt = T[:, :3, :3].transpose(0, 2, 1)
    out[:, :3, :3] = Rt
    out[:, :3, 3] = -(Rt @ T[:, :3, 3:])[:, :, 0]
    out[:, 3, 3] = 1.0
    return out


def fk_frames(Q, dh: DH = UR5E) -> np.ndarray:
    """``(n, 7, 4, 4)`` base-to-frame transforms ``T_0_i``, i = 0..6 (6 the flange), for
    joint rows ``Q`` ``(n, 6)`` (rad)."""
    Q = np.asarray(Q, dtype=float).reshape(-1, 6)
    basis = np.stack([_dh_basis(float(dh.d[i]), float(dh.a[i]), float(dh.alpha[i]))
                      for i in range(6)], axis=1)                    # (3, 6, 4, 4)
    links = np.cos(Q)[:, :, None, None] * basis[0] + np.sin(Q)[:, :, None, None] * basis[1] \
        + basis[2]                                                   # (n, 6, 4, 4)
    out = np.empty((len(Q), 7, 4, 4))
    out[:, 0] = np.eye(4)
    for i in range(6):
        out[:, i + 1] = out[:, i] @ links[:, i]
    return out


def jacobian(frames: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``(n, 6, 6)`` geometric Jacobians, linear rows first (base frame), of the points
    ``(n, 3)`` (m, base frame) rigidly attached to the flange; ``frames`` from
    :func:`fk_frames`."""
    z = frames[:, :6, :3, 2]
    o = frames[:, :6, :3, 3]
    J = np.empty((len(frames), 6, 6))
    J[:, :3, :] = np.cross(z, points[:, None, :] - o).transpose(0, 2, 1)
    J[:, 3:, :] = z.transpose(0, 2, 1)
    return J


def ik_candidates(T_flange, dh: DH = UR5E) -> np.ndarray:
    """``(n, 8, 6)`` the analytic solutions (rad, wrapped to [-pi, pi)) of flange poses
    ``(n, 4, 4)``, in the order of :func:`planning.arm.kinematics.ik_all` (shoulder, then
    wrist, then elbow branch); NaN where a branch does not exist (out of reach) or is on
    the wrist singularity. Unverified: callers check the residual of the ones they use.

    The branches are carried as a trailing axis that doubles at each choice (2, 4, 8)."""
    T = np.asarray(T_flange, dtype=float).reshape(-1, 4, 4)
    d1, d4, d5, d6 = dh.d[0], dh.d[3], dh.d[4], dh.d[5]
    a2, a3 = dh.a[1], dh.a[2]
    R, p = T[:, :3, :3], T[:, :3, 3]
    p5 = p - d6 * R[:, :, 2]
    r = np.hypot(p5[:, 0], p5[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        phi = np.where(r >= abs(d4), np.arccos(np.clip(d4 / r, -1.0, 1.0)), np.nan)
    psi = np.arctan2(p5[:, 1], p5[:, 0])
    th1 = np.stack([psi + phi, psi - phi], axis=1) + np.pi / 2           # (n, 2)
    s1, c1 = np.sin(th1), np.cos(th1)
    c5 = (p[:, 0, None] * s1 - p[:, 1, None] * c1 - d4) / d6
    c5 = np.where(np.abs(c5) <= 1.0 + 1e-9, np.clip(c5, -1.0, 1.0), np.nan)
    th5 = np.stack([np.arccos(c5), -np.arccos(c5)], axis=2).reshape(-1, 4)  # (n, 4)
    th1, s1, c1 = (np.repeat(x, 2, axis=1) for x in (th1, s1, c1))
    s5 = np.sin(th5)
    s5 = np.where(np.abs(s5) < WRIST_SINGULAR_EPS, np.nan, s5)
    with np.errstate(invalid="ignore"):
        th6 = np.arctan2((-R[:, 0, 1, None] * s1 + R[:, 1, 1, None] * c1) / s5,
                         (R[:, 0, 0, None] * s1 - R[:, 1, 0, None] * c1) / s5)
    T4 = np.repeat(T, 4, axis=0)
    T14 = _inverse(_dh(th1.ravel(), d1, 0.0, dh.alpha[0])) @ T4 @ _inverse(
        _dh(th5.ravel(), d5, 0.0, dh.alpha[4]) @ _dh(th6.ravel(), d6, 0.0, dh.alpha[5]))
    px, py = T14[:, 0, 3], T14[:, 1, 3]
    c3 = (px * px + py * py - a2 * a2 - a3 * a3) / (2 * a2 * a3)
    c3 = np.where(np.abs(c3) <= 1.0 + 1e-9, np.clip(c3, -1.0, 1.0), np.nan)
    th3 = np.stack([np.arccos(c3), -np.arccos(c3)], axis=1).ravel()     # (8n,)
    px, py = np.repeat(px, 2), np.repeat(py, 2)
    th2 = np.arctan2(py, px) - np.arctan2(a3 * np.sin(th3), a2 + a3 * np.cos(th3))
    T34 = _inverse(_dh(th2, 0.0, a2, dh.alpha[1]) @ _dh(th3, 0.0, a3, dh.alpha[2])) @ \
        np.repeat(T14, 2, axis=0)
    th4 = np.arctan2(T34[:, 1, 0], T34[:, 0, 0])
    q = np.stack([np.repeat(th1.ravel(), 2), th2, th3, th4, np.repeat(th5.ravel(), 2),
                  np.repeat(th6.ravel(), 2)], axis=1)
    return wrap_joint(q).reshape(len(T), 8, 6)


def _distances(C: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Max-norm of the wrapped differences of candidates ``(..., 8, 6)`` to ``q``
    ``(..., 1, 6)`` or ``(6,)``: ``(..., 8)``, infinite for a missing branch."""
    d = np.max(np.abs(wrap_joint(C - q)), axis=-1)
    return np.where(np.isnan(d), np.inf, d)


def _keep_branch(C: np.ndarray, q0: np.ndarray) -> np.ndarray | None:
    """``(m, 6)`` the path along the branch nearest to ``q0`` at the first sample, when
    that branch stays the nearest to the previous joints at every sample; else None."""
    j = int(np.argmin(_distances(C[0], q0)))
    branch = C[:, j]
    if np.isnan(branch).any():
        return None
    path = q0 + np.cumsum(wrap_joint(np.diff(np.vstack([q0, branch]), axis=0)), axis=0)
    previous = np.vstack([q0, path[:-1]])
    if np.any(np.argmin(_distances(C, previous[:, None, :]), axis=1) != j):
        return None
    return path


def _step_by_step(C: np.ndarray, q0: np.ndarray) -> np.ndarray | None:
    """``(m, 6)`` the nearest candidate to the previous joints, sample by sample; None
    when a sample has no solution."""
    path = np.empty((len(C), 6))
    q = q0
    for k in range(len(C)):
        dist = _distances(C[k], q)
        j = int(np.argmin(dist))
        if not np.isfinite(dist[j]):
            return None
        q = path[k] = q + wrap_joint(C[k, j] - q)
    return path


def follow_path(T_tool: np.ndarray, q_start, T_flange_tool: np.ndarray | None = None,
                dh: DH = UR5E) -> np.ndarray | None:
    """``(n, 6)`` joints (rad, continuous: not wrapped) through the tool poses
    ``T_tool`` ``(n, 4, 4)`` (the first one the pose at ``q_start``, which starts the
    path), each the branch solution nearest to the joints before, as a controller moving
    along the poses does; ``None`` when a sample has no solution, or the chosen ones miss
    their pose by more than ``PATH_RESIDUAL_TOL``.

    Samples must be dense enough that the nearest branch is the continuous one (joint
    steps well below the distance between branches). Joint limits are not applied."""
    T = np.asarray(T_tool, dtype=float).reshape(-1, 4, 4)
    if T_flange_tool is not None:
        T = T @ rigid_inverse(T_flange_tool)
    q0 = np.asarray(q_start, dtype=float).reshape(6)
    if len(T) < 2:
        return q0[None].copy()
    C = ik_candidates(T[1:], dh)
    rest = _keep_branch(C, q0)
    if rest is None:
        rest = _step_by_step(C, q0)
        if rest is None:
            return None
    path = np.vstack([q0, rest])
    residual = float(np.max(np.abs(fk_frames(path, dh)[:, 6, :3, :] - T[:, :3, :])))
    return path if residual < PATH_RESIDUAL_TOL else None
