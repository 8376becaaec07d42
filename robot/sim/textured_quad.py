"""A flat textured quad lying in the simulated cell (render only, no collision shape).

The application lays printed things with it, for example a calibration board: it passes
the image and where the image sits, and the wrist camera renders the quad exactly there.
Image pixel ``(u, v)`` (column, row) covers the quad-frame rectangle
``x in [(u - u0) / s, (u + 1 - u0) / s]``, ``y in [(v - v0) / s, (v + 1 - v0) / s]`` with
``s`` = ``px_per_m`` and ``(u0, v0)`` = ``origin_px`` (the pixel corner at the quad frame's
origin); the quad lies in the frame's z = 0 plane. Files (the texture PNG and the OBJ
quad) go to a temporary directory owned by the returned handle.
"""
from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation


@dataclass
class TexturedQuad:
    """A quad in a physics client: its body id and the directory holding its files."""

    body: int
    directory: tempfile.TemporaryDirectory


def add_textured_quad(client, image: np.ndarray, px_per_m: float,
                      origin_px: tuple[float, float], T_base_quad: np.ndarray) -> TexturedQuad:
    """Add ``image`` (``(h, w)`` grey or ``(h, w, 3)`` BGR ``uint8``) as a static quad at
    ``T_base_quad`` ``(4, 4)`` (base frame, m), ``px_per_m`` pixels per metre, the quad
    frame's origin at pixel corner ``origin_px`` ``(u0, v0)`` (module docstring)."""
    files = tempfile.TemporaryDirectory(prefix="remp-quad-")
    d = Path(files.name)
    cv2.imwrite(str(d / "texture.png"), image)
    h, w = image.shape[:2]
    s = float(px_per_m)
    x0, y0 = -origin_px[0] / s, -origin_px[1] / s
    x1, y1 = x0 + w / s, y0 + h / s
    (d / "quad.obj").write_text(
        f"v {x0} {y0} 0\nv {x1} {y0} 0\nv {x1} {y1} 0\nv {x0} {y1} 0\n"
        "vt 0 1\nvt 1 1\nvt 1 0\nvt 0 0\nvn 0 0 -1\n"
        # both windings, so the quad shows from either side
        "f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\nf 1/1/1 3/3/1 2/2/1\nf 1/1/1 4/4/1 3/3/1\n")
    visual = client.createVisualShape(client.GEOM_MESH, fileName=str(d / "quad.obj"))
    T = np.asarray(T_base_quad, dtype=float)
    body = client.createMultiBody(baseMass=0, baseVisualShapeIndex=visual,
                                  basePosition=T[:3, 3].tolist(),
                                  baseOrientation=Rotation.from_matrix(T[:3, :3]).as_quat().tolist())
    texture = client.loadTexture(str(d / "texture.png"))
    client.changeVisualShape(body, -1, textureUniqueId=texture, rgbaColor=[1, 1, 1, 1])
    return TexturedQuad(body, files)
