"""The files a frame on disk is made of, read and checked: its colour and depth PNGs
(against the intrinsics), JSON sidecars and the numbers in them.

Both on-disk layouts use these: ``remp-frame/1`` directories (:mod:`perception.frame_io`)
and dataset image pairs (:mod:`perception.dataset_frames`). Every rejection is a
:class:`~perception.errors.FrameFormatError` naming the file and the field.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from perception.errors import FrameFormatError
from perception.frame import Intrinsics
from planning.input_numbers import POSITIVE, number_problem


def read_json_object(path: Path) -> dict:
    """The JSON object in ``path``; a :class:`FrameFormatError` naming the file when it is
    missing, unreadable, not JSON or not an object."""
    if not path.is_file():
        raise FrameFormatError("missing file", source=str(path))
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise FrameFormatError(f"cannot read file ({exc})", source=str(path)) from exc
    except json.JSONDecodeError as exc:
        raise FrameFormatError(f"not valid JSON at line {exc.lineno}", source=str(path)) from exc
    if not isinstance(data, dict):
        raise FrameFormatError("expected a JSON object", source=str(path))
    return data


def check_number(value: Any, src: str, fld: str, positive: bool = False) -> float:
    """``value`` as a float when it is a finite number (and positive if asked:
    :func:`planning.input_numbers.number_problem` with its default messages); else a
    :class:`FrameFormatError` naming ``src`` and ``fld``."""
    problem = number_problem(value, POSITIVE if positive else None)
    if problem is not None:
        raise FrameFormatError(problem, source=src, field=fld)
    return float(value)


def read_png(path: Path, intr: Intrinsics, field: str, dtype, channels: int | None,
              expected: str) -> np.ndarray:
    """Read one PNG of a frame (``cv2.IMREAD_UNCHANGED``) and check its dtype, channel count
    (``None``: single channel) and size against the intrinsics; one-line errors name
    ``path`` and ``field``."""
    if not path.is_file():
        raise FrameFormatError("missing file", source=str(path))
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise FrameFormatError("not a readable PNG image", source=str(path))
    shape_ok = img.ndim == 2 if channels is None else (img.ndim == 3 and img.shape[2] == channels)
    if img.dtype != dtype or not shape_ok:
        raise FrameFormatError(f"expected {expected}, got dtype {img.dtype} shape {img.shape}",
                               source=str(path), field=field)
    if img.shape[:2] != (intr.height, intr.width):
        raise FrameFormatError(f"image is {img.shape[1]}x{img.shape[0]}, intrinsics say "
                               f"{intr.width}x{intr.height}", source=str(path), field=field)
    return img


def read_color_depth(color_path: Path, depth_path: Path, intr: Intrinsics,
                     depth_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The BGR colour image ``(H, W, 3)`` uint8 and the depth ``(H, W)`` float32 (m) of a
    frame on disk, checked against ``intr``; one-line errors name the file."""
    bgr = read_png(color_path, intr, "color", np.uint8, 3, "8-bit 3-channel RGB")
    raw = read_png(depth_path, intr, "depth", np.uint16, None, "a 16-bit single-channel PNG")
    if not np.any(raw):
        raise FrameFormatError("no valid depth pixel (all zero)", source=str(depth_path),
                               field="depth")
    return bgr, raw.astype(np.float32) * np.float32(depth_scale)
