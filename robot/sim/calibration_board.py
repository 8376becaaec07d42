"""A printed calibration board lying in the simulated cell: a textured quad rendered by
the wrist camera exactly where :func:`calibration.poses.board_on_table` says it is.

The quad spans the board image including its white margin, its texture is
:meth:`calibration.charuco.CharucoTarget.image`, and it sits ``lift_m`` above the table so
that the table does not z-fight it. Files (the texture PNG and the OBJ quad) go to a
temporary directory owned by the returned handle.
"""
from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from calibration.charuco import CharucoTarget
from robot.sim.suction import quat_from_matrix

#: Texture resolution (pixels per metre of board) and white margin (pixels).
TEXTURE_PX_PER_M = 2000.0
TEXTURE_MARGIN_PX = 60


@dataclass
class BoardBody:
    """A board in a physics client: its body id and the directory holding its files."""

    body: int
    directory: tempfile.TemporaryDirectory


def add_board(client, target: CharucoTarget, T_base_target: np.ndarray) -> BoardBody:
    """Add ``target`` at ``T_base_target`` ``(4, 4)`` (board frame of
    :mod:`calibration.charuco`, base frame, m) as a static textured quad."""
    files = tempfile.TemporaryDirectory(prefix="remp-board-")
    d = Path(files.name)
    s, m = TEXTURE_PX_PER_M, TEXTURE_MARGIN_PX
    image = target.image(s, m)
    cv2.imwrite(str(d / "board.png"), image)
    h, w = image.shape
    # image pixel u spans board x in [(u - m) / s, (u + 1 - m) / s]
    x0, y0 = -m / s, -m / s
    x1, y1 = x0 + w / s, y0 + h / s
    (d / "board.obj").write_text(
        f"v {x0} {y0} 0\nv {x1} {y0} 0\nv {x1} {y1} 0\nv {x0} {y1} 0\n"
        "vt 0 1\nvt 1 1\nvt 1 0\nvt 0 0\nvn 0 0 -1\n"
        # both windings, so the quad shows from either side
        "f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\nf 1/1/1 3/3/1 2/2/1\nf 1/1/1 4/4/1 3/3/1\n")
    visual = client.createVisualShape(client.GEOM_MESH, fileName=str(d / "board.obj"))
    T = np.asarray(T_base_target, dtype=float)
    body = client.createMultiBody(baseMass=0, baseVisualShapeIndex=visual,
                                  basePosition=T[:3, 3].tolist(),
                                  baseOrientation=quat_from_matrix(T[:3, :3]))
    texture = client.loadTexture(str(d / "board.png"))
    client.changeVisualShape(body, -1, textureUniqueId=texture, rgbaColor=[1, 1, 1, 1])
    return BoardBody(body, files)
