"""Frames on disk: the ``remp-frame/1`` directory format.

A frame directory holds three files::

    FRAME_DIR/
      color.png    RGB, 8 bits per channel, H x W (written through OpenCV as BGR PNG)
      depth.png    16-bit unsigned PNG, H x W; metres = value * depth_scale; 0 = no depth
      frame.json   the sidecar (below)

``frame.json``::

    {"format": "remp-frame/1", "name": "frame_0001", "source": "sim", "timestamp": 0.0,
     "intrinsics": {"width": 848, "height": 480, "fx": 426.0, "fy": 426.0,
                    "cx": 424.0, "cy": 240.0},
     "depth_scale": 0.001,                 # metres per depth.png unit (0.001 = mm)
     "T_base_camera": [[...4 numbers...], x4],  # camera pose in the robot base frame;
                                           # null or absent: unknown (the table plane
                                           # then defines the frame)
     "ground_truth": {                     # optional: recorded test frames only
        "case": "case.yaml",               # the case shown, relative to FRAME_DIR
        "objects": [{"name": "o0", "pose": [x, y, yaw]}, ...]}}

Depth is stored as ``round(depth_m / depth_scale)``; depths beyond the 16-bit range are
stored as 0 (invalid). Every rejection raises :class:`~perception.errors.FrameFormatError`
naming the file and the field.

:func:`load_frame` also reads the image-pair layout of public RGB-D datasets
(``PREFIX-color.png``, ``PREFIX-depth.png`` and ``camera_params.json`` beside them;
:mod:`perception.dataset_frames`) when given ``PREFIX`` instead of a directory.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from perception.dataset_frames import is_image_pair, load_image_pair
from perception.errors import FrameFormatError
from perception.frame import Frame, Intrinsics
from perception.frame_files import check_number, read_color_depth, read_json_object
from planning.input_numbers import is_finite_number

FORMAT = "remp-frame/1"
COLOR_FILE = "color.png"
DEPTH_FILE = "depth.png"
SIDECAR_FILE = "frame.json"
CASE_FILE = "case.yaml"
_INTRINSIC_KEYS = ("width", "height", "fx", "fy", "cx", "cy")


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """True object poses stored with a recorded frame.

    Attributes:
        names: object names, in the case's order.
        poses: ``(n, 3)`` float64 SE(2) poses ``[x, y, yaw]``, base frame, metres/radians.
        case: path of the case file shown in the frame (absolute once loaded), or ``None``.
    """

    names: tuple[str, ...]
    poses: np.ndarray
    case: str | None = None


def save_frame(frame: Frame, directory: str | Path,
               ground_truth: GroundTruth | None = None) -> Path:
    """Write ``frame`` (and optional ground truth) as a ``remp-frame/1`` directory.

    ``ground_truth.case``, when given, is stored as written (relative to ``directory``).
    Returns the directory path.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    color = np.asarray(frame.color)
    if color.dtype != np.uint8 or color.ndim != 3 or color.shape[2] != 3:
        raise FrameFormatError("colour must be (H, W, 3) uint8", source=str(directory),
                               field="color")
    depth = np.asarray(frame.depth, dtype=np.float64)
    units = np.round(np.where(np.isfinite(depth) & (depth > 0), depth, 0.0) / frame.depth_scale)
    units[(units < 0) | (units > np.iinfo(np.uint16).max)] = 0
    if not cv2.imwrite(str(directory / COLOR_FILE), cv2.cvtColor(color, cv2.COLOR_RGB2BGR)):
        raise FrameFormatError("cannot write file", source=str(directory / COLOR_FILE))
    if not cv2.imwrite(str(directory / DEPTH_FILE), units.astype(np.uint16)):
        raise FrameFormatError("cannot write file", source=str(directory / DEPTH_FILE))
    k = frame.intrinsics
    sidecar: dict[str, Any] = {
        "format": FORMAT,
        "name": frame.name,
        "source": frame.source,
        "timestamp": float(frame.timestamp),
        "intrinsics": {"width": int(k.width), "height": int(k.height), "fx": float(k.fx),
                       "fy": float(k.fy), "cx": float(k.cx), "cy": float(k.cy)},
        "depth_scale": float(frame.depth_scale),
        "T_base_camera": (None if frame.T_base_camera is None
                          else np.asarray(frame.T_base_camera, dtype=float).tolist()),
    }
    if ground_truth is not None:
        sidecar["ground_truth"] = {
            "case": ground_truth.case,
            "objects": [{"name": n, "pose": [float(v) for v in p]}
                        for n, p in zip(ground_truth.names, np.asarray(ground_truth.poses))],
        }
    (directory / SIDECAR_FILE).write_text(json.dumps(sidecar, indent=1) + "\n")
    return directory


def _read_sidecar(directory: Path) -> dict:
    if not directory.is_dir():
        raise FrameFormatError("no such frame directory (nor a dataset frame PREFIX with "
                               "PREFIX-color.png and PREFIX-depth.png)", source=str(directory))
    path = directory / SIDECAR_FILE
    data = read_json_object(path)
    if data.get("format") != FORMAT:
        raise FrameFormatError(f"unknown format {data.get('format')!r} (expected {FORMAT!r})",
                               source=str(path), field="format")
    return data


def _intrinsics(data: dict, src: str) -> Intrinsics:
    raw = data.get("intrinsics")
    if not isinstance(raw, dict):
        raise FrameFormatError("missing or not an object", source=src, field="intrinsics")
    vals = {}
    for key in _INTRINSIC_KEYS:
        if key not in raw:
            raise FrameFormatError("missing required field", source=src, field=f"intrinsics.{key}")
        vals[key] = check_number(raw[key], src, f"intrinsics.{key}", positive=key != "cx" and key != "cy")
    for key in ("width", "height"):
        if vals[key] != int(vals[key]):
            raise FrameFormatError("must be an integer", source=src, field=f"intrinsics.{key}")
        vals[key] = int(vals[key])
    return Intrinsics(**vals)


def _pose_matrix(raw: Any, src: str) -> np.ndarray:
    # numpy alone would also take "1" and true as numbers
    numbers = isinstance(raw, list) and all(
        isinstance(row, list) and all(is_finite_number(v) for v in row) for row in raw)
    try:
        T = np.array(raw, dtype=float) if numbers else None
    except ValueError:  # rows of different lengths
        T = None
    if T is None or T.shape != (4, 4):
        raise FrameFormatError("expected a 4 x 4 matrix of finite numbers", source=src,
                               field="T_base_camera")
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-4) or not np.allclose(T[3], [0, 0, 0, 1]) \
            or np.linalg.det(R) < 0:
        raise FrameFormatError("not a rigid transform (rotation not orthonormal or last row "
                               "not 0 0 0 1)", source=src, field="T_base_camera")
    return T


def load_frame(directory: str | Path) -> Frame:
    """Read a ``remp-frame/1`` directory (or a dataset frame ``PREFIX``, see
    :func:`perception.dataset_frames.load_image_pair`) into a :class:`~perception.frame.Frame`.

    Raises:
        FrameFormatError: missing directory or file, malformed sidecar, an image of the
            wrong size or dtype, or a depth image without a single valid pixel.
    """
    directory = Path(directory)
    if not directory.is_dir():
        if is_image_pair(directory):
            return load_image_pair(directory)
    data = _read_sidecar(directory)
    src = str(directory / SIDECAR_FILE)
    intr = _intrinsics(data, src)
    raw_T = data.get("T_base_camera")
    T = None if raw_T is None else _pose_matrix(raw_T, src)
    depth_scale = check_number(data.get("depth_scale"), src, "depth_scale", positive=True)
    timestamp = check_number(data.get("timestamp", 0.0), src, "timestamp")
    name = data.get("name", directory.name)
    source = data.get("source", "unknown")
    for fld, val in (("name", name), ("source", source)):
        if not isinstance(val, str):
            raise FrameFormatError(f"expected a string, got {val!r}", source=src, field=fld)

    bgr, depth = read_color_depth(directory / COLOR_FILE, directory / DEPTH_FILE, intr,
                                  depth_scale)
    return Frame(color=cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), depth=depth, intrinsics=intr,
                 T_base_camera=T, depth_scale=depth_scale, timestamp=timestamp, source=source,
                 name=name)


def load_ground_truth(directory: str | Path) -> GroundTruth | None:
    """The sidecar's ground-truth block, or ``None`` when the frame has none.

    ``case`` is resolved against ``directory``. Dataset frames (``PREFIX``,
    :mod:`perception.dataset_frames`) carry none.
    """
    directory = Path(directory)
    if not directory.is_dir():
        if is_image_pair(directory):
            return None
    data = _read_sidecar(directory)
    src = str(directory / SIDECAR_FILE)
    gt = data.get("ground_truth")
    if gt is None:
        return None
    if not isinstance(gt, dict) or not isinstance(gt.get("objects"), list):
        raise FrameFormatError("expected {'case': ..., 'objects': [...]}", source=src,
                               field="ground_truth")
    names, poses = [], []
    for i, entry in enumerate(gt["objects"]):
        if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
            raise FrameFormatError("each object needs a 'name' string", source=src,
                                   field=f"ground_truth.objects[{i}]")
        pose = entry.get("pose")
        if not isinstance(pose, list) or len(pose) != 3:
            raise FrameFormatError("expected [x, y, yaw]", source=src, obj=entry["name"],
                                   field="ground_truth.pose")
        poses.append([check_number(v, src, "ground_truth.pose") for v in pose])
        names.append(entry["name"])
    case = gt.get("case")
    if case is not None and not isinstance(case, str):
        raise FrameFormatError("expected a file name", source=src, field="ground_truth.case")
    return GroundTruth(names=tuple(names), poses=np.array(poses, dtype=float).reshape(-1, 3),
                       case=str(directory / case) if case else None)
