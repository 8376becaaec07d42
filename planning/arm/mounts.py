"""The nominal mounts on the UR5e's flange (DH frame 6): the suction tool and the wrist camera.

These are data: the simulator builds its tool links from them, the planners' robot-time
model and the reach checks solve IK for the cup tip with :func:`T_flange_tool`, and
:func:`T_flange_camera` is the camera mount used until a calibration (``remp-app
calibrate``) replaces it; the application passes a calibrated mount to the backends.

Frames: the flange frame is DH frame 6 (z along the tool axis); the camera frame follows
the OpenCV convention of :mod:`perception.frame` (x right, y down, z forward along the
optical axis). Units: metres.
"""
from __future__ import annotations

import numpy as np

#: Flange to suction-cup tip (m), along the flange z axis.
TOOL_LENGTH = 0.10
#: Suction-cup radius (m): a 16 mm cup, the default ``suction.cup_diameter_m``.
CUP_RADIUS = 0.008
#: Lateral offset (m) of the camera's optical centre from the tool axis, along flange -x.
CAMERA_OFFSET_X = 0.10
#: Distance (m) of the optical centre below the flange plane, along the tool axis.
CAMERA_BELOW_FLANGE = 0.02
#: The camera's housing (m): along the camera's x (the stereo baseline), y, and depth
#: behind the lens (a RealSense D455 is 124 x 29 x 26 mm); the simulator's camera link
#: and the planners' tool-stack check (:mod:`planning.arm.tool_stack`) use it.
CAMERA_HOUSING = (0.124, 0.029, 0.026)
#: The wrist's last link at the flange, as a cylinder on the flange's axis (m): radius
#: (the UR5e's 3rd wrist link is about 75 mm across, with a few mm spare) and how far it
#: reaches back from the flange plane that the tool-stack check considers.
FLANGE_RADIUS = 0.045
FLANGE_DEPTH = 0.05


def T_flange_tool() -> np.ndarray:
    """``(4, 4)`` transform from the flange (DH frame 6) to the cup tip."""
    T = np.eye(4)
    T[2, 3] = TOOL_LENGTH
    return T


def T_flange_camera() -> np.ndarray:
    """``(4, 4)`` nominal camera pose (OpenCV frame) in the flange frame.

    The camera looks along the flange z axis; its x axis is the flange's -x axis and its
    y axis the flange's -y axis (a half turn about z), and it sits ``CAMERA_OFFSET_X`` along
    flange -x and ``CAMERA_BELOW_FLANGE`` towards the cup tip, so that the cup stays
    outside the field of view.
    """
    T = np.eye(4)
    T[:3, :3] = np.diag([-1.0, -1.0, 1.0])
    T[:3, 3] = (-CAMERA_OFFSET_X, 0.0, CAMERA_BELOW_FLANGE)
    return T
