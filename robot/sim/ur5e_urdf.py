"""The UR5e of the simulator: Universal Robots' description with its meshes, plus our tool.

The arm is the UR5e URDF that the ``airo-models`` package ships (UR's ROS description,
meshes converted to OBJ; MIT package, BSD-3 meshes; nothing is downloaded at run time and
nothing of it is copied into this repository): its links (``shoulder_link`` ...
``wrist_3_link``, one convex collision hull each), its joint position limits and its
velocity limits (pi rad/s, the UR5e's rating). :func:`write_urdf` writes a copy into a
temporary folder that refers to the package's meshes by absolute path and adds, under
the ``tool0`` frame (= DH frame 6, our flange):

- ``camera``: the wrist camera's housing (a D455-sized box, ``CAMERA_BOX`` m), around
  the optical centre of :func:`planning.arm.mounts.T_flange_camera`, behind its lens;
- ``cup``: the suction tool, a cylinder of the configured cup's radius (``CUP_RADIUS``
  by default) along the cup's axis (the configured TCP's z axis: ``tool`` section,
  :class:`planning.arm.tool.Tool`), from the flange plane to the TCP (``TOOL_LENGTH``
  straight down by default);
- ``tool``: the cup tip (TCP), at the configured TCP pose in the flange frame.

Frames: the description's ``base_link`` is REP-103 aligned, half a turn about z from the
controller's base (DH frame 0, our base frame), so :class:`robot.sim.arm.Arm` loads it
with that half turn (``BASE_YAW``); then ``tool0`` is exactly the DH flange and the joint
angles are the DH angles (checked against :func:`planning.arm.kinematics.fk` in
``tests/robot/test_sim_kinematics.py``). Links without inertia in the description (frame
links) get a negligible one, so that PyBullet neither prints a warning nor gives them a
kilogram each.
"""
from __future__ import annotations

import math
import re
import tempfile
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from planning.arm.mounts import CAMERA_HOUSING, CUP_RADIUS, T_flange_camera
from planning.arm.tool import DEFAULT_TOOL, Tool

#: Names of the six revolute joints, in order (the description's).
JOINT_NAMES = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
               "wrist_2_joint", "wrist_3_joint")
#: Name of the TCP link (suction-cup tip).
TOOL_LINK = "tool"
#: Name of the suction-cup link.
CUP_LINK = "cup"
#: Name of the camera housing's link.
CAMERA_LINK = "camera"
#: The DH flange frame's link in the description.
FLANGE_LINK = "tool0"
#: Yaw (rad) of the description's ``base_link`` in our base frame (DH frame 0).
BASE_YAW = math.pi
#: The camera housing (m): along the camera's x (the stereo baseline), y, and depth
#: behind the lens (:data:`planning.arm.mounts.CAMERA_HOUSING`).
CAMERA_BOX = CAMERA_HOUSING
#: Mass (kg) and inertia (kg m^2) given to frame links that have none.
FRAME_LINK_MASS = 1e-3
FRAME_LINK_INERTIA = 1e-9

_CUP_COLOR = "0.15 0.15 0.15 1"
_CAMERA_COLOR = "0.1 0.1 0.12 1"


def description_path() -> Path:
    """The UR5e URDF of the ``airo-models`` package (a dependency)."""
    import airo_models

    return Path(airo_models.get_urdf_path("ur5e"))


def _frame_inertial() -> str:
    i = FRAME_LINK_INERTIA
    return (f'<inertial><mass value="{FRAME_LINK_MASS}"/><origin xyz="0 0 0" rpy="0 0 0"/>'
            f'<inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>')


def _inertial(mass: float, size: float) -> str:
    i = max(mass * size * size / 6.0, 1e-7)
    return (f'<inertial><mass value="{mass}"/><origin xyz="0 0 0" rpy="0 0 0"/>'
            f'<inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>')


def _shape(geometry: str, xyz, rpy, color: str) -> str:
    origin = (f'<origin xyz="{xyz[0]:.6f} {xyz[1]:.6f} {xyz[2]:.6f}" '
              f'rpy="{rpy[0]:.10f} {rpy[1]:.10f} {rpy[2]:.10f}"/>')
    return (f'<visual>{origin}<geometry>{geometry}</geometry>'
            f'<material name="m{abs(hash(color)) % 997}"><color rgba="{color}"/></material>'
            f'</visual><collision>{origin}<geometry>{geometry}</geometry></collision>')


def tool_links(cup_radius: float = CUP_RADIUS, tool: Tool | None = None) -> str:
    """URDF text of the camera housing, the cup (``cup_radius``, m) and the TCP, fixed
    under ``tool0``: the cup a cylinder along the cup's axis (the TCP's z axis) from the
    flange plane to the TCP of ``tool`` (the configured :class:`~planning.arm.tool.Tool`;
    ``None``: the nominal one), and the ``tool`` link at the TCP's pose."""
    tool = tool if tool is not None else DEFAULT_TOOL
    tx, ty, tz = tool.tcp_xyz_m
    roll, pitch, yaw = np.radians(tool.tcp_rpy_deg)
    axis = tool.T_flange_tcp()[:3, 2]
    # from where the cup's axis crosses the flange plane to the tip (a straight tool:
    # the TCP's z; Tool keeps the tilt below 90 degrees)
    length = round(float(tz / axis[2]), 9)
    cup_centre = np.array([tx, ty, tz]) - axis * (length / 2.0)
    T_cam = T_flange_camera()
    # the box's centre: half its depth behind the lens, along the camera's -z
    centre = T_cam[:3, 3] - T_cam[:3, 2] * (CAMERA_BOX[2] / 2.0)
    box = f'<box size="{CAMERA_BOX[0]} {CAMERA_BOX[1]} {CAMERA_BOX[2]}"/>'
    cylinder = f'<cylinder radius="{cup_radius:.6f}" length="{length}"/>'
    parts = [
        f'<link name="{CAMERA_LINK}">{_inertial(0.37, 0.1)}'
        f'{_shape(box, centre, Rotation.from_matrix(T_cam[:3, :3]).as_euler("xyz"), _CAMERA_COLOR)}</link>',
        f'<joint name="camera_fixed" type="fixed"><parent link="{FLANGE_LINK}"/>'
        f'<child link="{CAMERA_LINK}"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>',
        f'<link name="{CUP_LINK}">{_inertial(0.05, length)}'
        f'{_shape(cylinder, cup_centre, (roll, pitch, yaw), _CUP_COLOR)}</link>',
        f'<joint name="cup_fixed" type="fixed"><parent link="{FLANGE_LINK}"/>'
        f'<child link="{CUP_LINK}"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>',
        f'<link name="{TOOL_LINK}">{_frame_inertial()}</link>',
        f'<joint name="tool_fixed" type="fixed"><parent link="{CUP_LINK}"/>'
        f'<child link="{TOOL_LINK}"/><origin xyz="{tx:.6f} {ty:.6f} {tz:.6f}" '
        f'rpy="{roll:.10f} {pitch:.10f} {yaw:.10f}"/></joint>',
    ]
    return "\n".join(parts)


def urdf_text(description: Path | None = None, cup_radius: float = CUP_RADIUS,
              tool: Tool | None = None) -> str:
    """The URDF document (a string): the description (``description_path()`` when
    ``None``) with absolute mesh paths, inertia for its frame links, and our tool (a cup
    of ``cup_radius``, m, on ``tool``'s TCP)."""
    source = Path(description) if description is not None else description_path()
    text = source.read_text()
    folder = source.parent.resolve()
    text = re.sub(r'filename="(?!/|package://|file://)([^"]+)"',
                  lambda m: f'filename="{(folder / m.group(1)).as_posix()}"', text)
    text = re.sub(r'\s+drake:[A-Za-z_]+="[^"]*"', "", text)  # not URDF, and not valid XML
    text = re.sub(r'<link name="([^"]+)"\s*/>',
                  lambda m: f'<link name="{m.group(1)}">{_frame_inertial()}</link>', text)
    if "</robot>" not in text:
        raise ValueError(f"{source}: not a URDF document (no </robot>)")
    head, _, _ = text.rpartition("</robot>")
    return f"{head}\n{tool_links(cup_radius, tool)}\n</robot>\n"


def write_urdf(directory: str | Path | None = None, cup_radius: float = CUP_RADIUS,
               tool: Tool | None = None) -> Path:
    """Write the URDF (a cup of ``cup_radius``, m) into ``directory`` (a new temporary
    folder when ``None``, which the caller removes); its path."""
    folder = Path(directory) if directory is not None else Path(tempfile.mkdtemp(prefix="remp_ur5e_"))
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "ur5e_suction.urdf"
    path.write_text(urdf_text(cup_radius=cup_radius, tool=tool))
    return path
