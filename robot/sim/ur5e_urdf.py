"""A UR5e + suction-cup URDF of our own, generated from the standard DH parameters.

Link frames: URDF link ``link{i}`` (i = 1..6) is DH frame ``i-1`` rotated by joint angle
``q_i`` about its z axis, so that joint ``i`` is a plain revolute joint about z whose
origin is the fixed part ``Tz(d) Tx(a) Rx(alpha)`` of DH row ``i-1``. ``flange`` is DH
frame 6, ``tool`` is the suction-cup tip (TCP), ``TOOL_LENGTH`` below the flange along
the flange z axis. Every link's inertial frame is its link frame, so PyBullet's link
(centre-of-mass) poses are the kinematic frames. Geometry: cylinders only (metres).
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from robot.sim.kinematics import UR5E, DH

#: Flange to suction-cup tip (m), along the flange z axis.
TOOL_LENGTH = 0.10
#: Suction-cup radius (m).
CUP_RADIUS = 0.012
#: Names of the six revolute joints, in order.
JOINT_NAMES = tuple(f"joint{i}" for i in range(1, 7))
#: Name of the TCP link (suction-cup tip).
TOOL_LINK = "tool"
#: Name of the suction-cup link.
CUP_LINK = "cup"

_ARM_COLOR = "0.55 0.58 0.62 1"
_JOINT_COLOR = "0.25 0.45 0.75 1"
_CUP_COLOR = "0.15 0.15 0.15 1"


def T_flange_tool() -> np.ndarray:
    """``(4, 4)`` transform from the flange (DH frame 6) to the cup tip."""
    T = np.eye(4)
    T[2, 3] = TOOL_LENGTH
    return T


def _rpy_of_rx(alpha: float) -> str:
    return f"{alpha:.10f} 0 0"


def _cylinder(xyz, rpy, radius, length, color) -> str:
    geom = f'<geometry><cylinder radius="{radius}" length="{length}"/></geometry>'
    origin = f'<origin xyz="{xyz[0]:.6f} {xyz[1]:.6f} {xyz[2]:.6f}" rpy="{rpy}"/>'
    return (f'<visual>{origin}{geom}<material name="c{abs(hash(color)) % 997}">'
            f'<color rgba="{color}"/></material></visual>'
            f'<collision>{origin}{geom}</collision>')


def _inertial(mass: float) -> str:
    i = max(mass * 0.005, 1e-5)
    return (f'<inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{mass}"/>'
            f'<inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>')


def _segments(d: float, a: float, radius: float, color: str) -> str:
    """Cylinders along +z by ``d`` then along x by ``a`` (a link's DH offsets)."""
    out = ""
    if abs(d) > 1e-9:
        out += _cylinder((0, 0, d / 2), "0 0 0", radius, abs(d), color)
    if abs(a) > 1e-9:
        out += _cylinder((a / 2, 0, d), f"0 {np.pi / 2:.10f} 0", radius * 0.8, abs(a), color)
    return out


def urdf_text(dh: DH = UR5E) -> str:
    """The URDF document (a string) of the arm, the flange and the suction-cup tool."""
    masses = [3.7, 8.4, 2.3, 1.2, 1.2, 0.25]
    radii = [0.06, 0.055, 0.045, 0.045, 0.045, 0.04]
    parts = ['<?xml version="1.0"?>', '<robot name="remp_ur5e_suction">']
    parts.append('<link name="base_link">' + _inertial(4.0)
                 + _cylinder((0, 0, 0.045), "0 0 0", 0.075, 0.09, _ARM_COLOR) + '</link>')
    parent = "base_link"
    prev = None
    for i in range(6):
        link = f"link{i + 1}"
        geom = _segments(dh.d[i], dh.a[i], radii[i], _ARM_COLOR if i < 5 else _JOINT_COLOR)
        # a joint housing along the joint axis (z of this link frame)
        geom += _cylinder((0, 0, 0), "0 0 0", radii[i] * 1.05, 0.02, _JOINT_COLOR)
        parts.append(f'<link name="{link}">' + _inertial(masses[i]) + geom + '</link>')
        if prev is None:
            xyz, rpy = (0.0, 0.0, 0.0), "0 0 0"
        else:
            d, a, al = dh.d[prev], dh.a[prev], dh.alpha[prev]
            xyz, rpy = (a, 0.0, d), _rpy_of_rx(al)
        parts.append(
            f'<joint name="{JOINT_NAMES[i]}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{link}"/><origin xyz="{xyz[0]:.6f} {xyz[1]:.6f} {xyz[2]:.6f}" '
            f'rpy="{rpy}"/><axis xyz="0 0 1"/>'
            f'<limit lower="{dh.lower[i]:.6f}" upper="{dh.upper[i]:.6f}" effort="330" '
            f'velocity="3.14"/></joint>')
        parent, prev = link, i
    d, a, al = dh.d[5], dh.a[5], dh.alpha[5]
    parts.append('<link name="flange">' + _inertial(0.05) + '</link>')
    parts.append(f'<joint name="flange_fixed" type="fixed"><parent link="link6"/>'
                 f'<child link="flange"/><origin xyz="{a:.6f} 0 {d:.6f}" rpy="{_rpy_of_rx(al)}"/>'
                 f'</joint>')
    parts.append(f'<link name="{CUP_LINK}">' + _inertial(0.05)
                 + _cylinder((0, 0, TOOL_LENGTH / 2), "0 0 0", CUP_RADIUS, TOOL_LENGTH, _CUP_COLOR)
                 + '</link>')
    parts.append(f'<joint name="cup_fixed" type="fixed"><parent link="flange"/>'
                 f'<child link="{CUP_LINK}"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>')
    parts.append(f'<link name="{TOOL_LINK}">' + _inertial(0.01) + '</link>')
    parts.append(f'<joint name="tool_fixed" type="fixed"><parent link="{CUP_LINK}"/>'
                 f'<child link="{TOOL_LINK}"/><origin xyz="0 0 {TOOL_LENGTH:.6f}" rpy="0 0 0"/>'
                 f'</joint>')
    parts.append('</robot>')
    return "\n".join(parts)


def write_urdf(directory: str | Path | None = None, dh: DH = UR5E) -> Path:
    """Write the URDF into ``directory`` (a new temporary folder when ``None``); its path."""
    folder = Path(directory) if directory is not None else Path(tempfile.mkdtemp(prefix="remp_ur5e_"))
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "ur5e_suction.urdf"
    path.write_text(urdf_text(dh))
    return path
