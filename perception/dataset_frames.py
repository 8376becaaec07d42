"""Frames in the image-pair layout of public RGB-D datasets (no robot, no camera pose).

A frame is named by a path prefix ``DIR/PREFIX``; the files are::

    DIR/PREFIX-color.png     RGB, 8 bits per channel, H x W
    DIR/PREFIX-depth.png     16-bit depth, H x W; metres = value * depth_scale, 0 = none
    DIR/camera_params.json   pinhole intrinsics shared by the folder's frames:
                             {"fx", "fy", "x_offset" (= cx), "y_offset" (= cy),
                              "img_width", "img_height", optional "depth_scale"
                              (metres per unit, default 0.001: millimetres)}

This is the layout of, e.g., the demo frames of NVlabs/UnseenObjectClustering. The camera
pose is unknown (``T_base_camera = None``): :func:`perception.pipeline.perceive` defines the
frame from the table plane. Every rejection raises
:class:`~perception.errors.FrameFormatError` naming the file and the field.
"""
from __future__ import annotations

from pathlib import Path

import cv2

from perception.errors import FrameFormatError
from perception.frame import Frame, Intrinsics
from perception.frame_files import check_number, read_color_depth, read_json_object

CAMERA_FILE = "camera_params.json"
COLOR_SUFFIX = "-color.png"
DEPTH_SUFFIX = "-depth.png"
#: camera_params.json key -> Intrinsics field
_KEYS = {"img_width": "width", "img_height": "height", "fx": "fx", "fy": "fy",
         "x_offset": "cx", "y_offset": "cy"}


def is_image_pair(prefix: str | Path) -> bool:
    """True when ``PREFIX-color.png`` or ``PREFIX-depth.png`` exists."""
    prefix = Path(prefix)
    return any(prefix.with_name(prefix.name + s).is_file() for s in (COLOR_SUFFIX, DEPTH_SUFFIX))


def _camera(path: Path) -> tuple[Intrinsics, float]:
    data = read_json_object(path)
    vals = {}
    for key, name in _KEYS.items():
        if key not in data:
            raise FrameFormatError("missing required field", source=str(path), field=key)
        vals[name] = check_number(data[key], str(path), key, positive=name not in ("cx", "cy"))
    for name, key in (("width", "img_width"), ("height", "img_height")):
        if vals[name] != int(vals[name]):
            raise FrameFormatError("must be an integer", source=str(path), field=key)
        vals[name] = int(vals[name])
    scale = check_number(data.get("depth_scale", 0.001), str(path), "depth_scale", positive=True)
    return Intrinsics(**vals), scale


def load_image_pair(prefix: str | Path) -> Frame:
    """Read the dataset frame ``prefix`` (see the module docstring) as a
    :class:`~perception.frame.Frame` with ``T_base_camera = None``, named after the prefix."""
    prefix = Path(prefix)
    intr, scale = _camera(prefix.parent / CAMERA_FILE)
    bgr, depth = read_color_depth(prefix.with_name(prefix.name + COLOR_SUFFIX),
                                  prefix.with_name(prefix.name + DEPTH_SUFFIX), intr, scale)
    return Frame(color=cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), depth=depth, intrinsics=intr,
                 T_base_camera=None, depth_scale=scale, source=f"dataset:{prefix.parent.name}",
                 name=prefix.name)
