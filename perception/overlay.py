"""A picture of a perception result: the colour render with masks, outlines, poses, names."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

#: Display scale of the overlay (output pixels per heightmap pixel).
SCALE = 2


def draw_overlay(result, case=None) -> np.ndarray:
    """``(rows*SCALE, cols*SCALE, 3)`` uint8 RGB picture of ``result`` (a SceneResult).

    Shows the heightmap's colour render flipped upside down so that base +x points right
    and +y up (as in a plot of the table seen from above), each mask tinted, its observed outline (white), the case
    polygon placed at the fitted pose (yellow), the pose's position and yaw (a line along
    the object's x axis), and the name with its score. Unmatched objects are drawn in red.
    """
    hm = result.heightmap
    grid = hm.grid
    img = hm.color.astype(np.float32)
    img[~hm.valid] = (40, 40, 40)
    rng = np.random.default_rng(0)
    everything = [(o, True) for o in result.objects] + [(o, False) for o in result.unmatched]
    for o, _ in everything:
        tint = rng.integers(60, 255, 3).astype(np.float32)
        img[o.mask] = 0.55 * img[o.mask] + 0.45 * tint
    img = cv2.resize(img.astype(np.uint8), (grid.cols * SCALE, grid.rows * SCALE),
                     interpolation=cv2.INTER_NEAREST)[::-1].copy()
    height_px = grid.rows * SCALE

    def to_px(xy):
        rc = grid.world_to_pixel(np.asarray(xy, dtype=float))
        px = np.round((rc[..., ::-1] + 0.5) * SCALE - 0.5).astype(np.int32)     # (col, row)
        px[..., 1] = height_px - 1 - px[..., 1]                                    # flip rows
        return px

    specs = {o.name: o for o in case.objects} if case is not None else {}
    for o, matched in everything:
        poly = o.polygon if (matched and o.name in specs) else _to_world(o.polygon, o.pose)
        cv2.polylines(img, [to_px(poly)], True, (255, 255, 255) if matched else (255, 0, 0), 1)
        if matched and o.name in specs:
            c, s = np.cos(o.pose[2]), np.sin(o.pose[2])
            placed = specs[o.name].polygon @ np.array([[c, s], [-s, c]]) + o.pose[:2]
            cv2.polylines(img, [to_px(placed)], True, (255, 230, 0), 1, cv2.LINE_AA)
        p0 = to_px(o.pose[:2])
        p1 = to_px(o.pose[:2] + 0.03 * np.array([np.cos(o.pose[2]), np.sin(o.pose[2])]))
        cv2.circle(img, tuple(int(v) for v in p0), 3, (0, 0, 0), -1)
        cv2.line(img, tuple(int(v) for v in p0), tuple(int(v) for v in p1), (0, 0, 0), 2)
        label = f"{o.name} {o.score:.2f}"
        org = (int(p0[0]) + 5, int(p0[1]) - 5)
        cv2.putText(img, label, org, cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 3, cv2.LINE_AA)
        cv2.putText(img, label, org, cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1,
                    cv2.LINE_AA)
    return img


def _to_world(local: np.ndarray, pose: np.ndarray) -> np.ndarray:
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return np.asarray(local) @ np.array([[c, s], [-s, c]]) + pose[:2]


def save_overlay(result, path: str | Path, case=None) -> Path:
    """Write :func:`draw_overlay` as a PNG; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(draw_overlay(result, case), cv2.COLOR_RGB2BGR))
    return path
