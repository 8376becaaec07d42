"""Named table workspaces for the case generator, and the per-case draw of ``mixed``.

The paper used one workspace for all 40 of its cases (``PAPER_WORKSPACE``, 0.78 x 0.52 m in
front of the base). ``WORKSPACES`` adds five tables of other sizes (0.20-0.44 m^2), shapes
(long side / short side from 1, a square, to 3.1, a strip; one deeper than wide) and places
around the base. Each one lies entirely within the reach
annulus of the UR5e with the cup (docs/cell.md): every corner is at most
``MAX_CORNER_RADIUS`` from the base axis, and the nearest point is at least
``MIN_NEAR_RADIUS`` from it. The paper's own table is the exception: its far corner is at
0.868 m, which the cell reaches for the paper's object heights. Bounds are
``(x_min, x_max, y_min, y_max)`` in metres, in the robot base frame.

:func:`draw_workspace` picks one uniformly among the tables :func:`eligible_workspaces`
allows for ``n`` objects. A table is allowed when its area is at least ``n *
min_area_per_object``. The generator's normal difficulty passes
``NORMAL_AREA_PER_OBJECT[models]``: normal objects are not scaled to the table, and their
total footprint must stay under ``GeneratorParams.max_fill`` (35 %; the mean footprint is
about 0.0105 m^2 for both model sets). Hard cases scale their objects to the table, but keep
them at least 5 cm wide (``HardParams.min_width``), so they pass ``HARD_AREA_PER_OBJECT``.
"""
from __future__ import annotations

import math

import numpy as np

from planning.case import PAPER_WORKSPACE

#: Name -> ``(x_min, x_max, y_min, y_max)`` in m, robot base frame.
WORKSPACES: dict[str, tuple[float, float, float, float]] = {
    "paper": PAPER_WORKSPACE,                     # 0.78 x 0.52 m, in front (the paper's)
    "large_behind": (-0.42, 0.42, 0.22, 0.74),    # 0.84 x 0.52 m, behind the base
    "square": (-0.275, 0.275, -0.80, -0.25),      # 0.55 x 0.55 m, in front
    "strip": (-0.50, 0.50, -0.62, -0.30),         # 1.00 x 0.32 m, long and shallow, in front
    "deep_right": (0.28, 0.68, -0.35, 0.35),      # 0.40 x 0.70 m, to the right of the base
    "small": (-0.25, 0.25, -0.70, -0.30),         # 0.50 x 0.40 m, in front
}
#: The value of ``--workspace`` (and ``workspace=``) that draws one of ``WORKSPACES`` per case.
MIXED = "mixed"
#: Largest distance (m) from the base axis of a corner of the added tables.
MAX_CORNER_RADIUS = 0.855
#: Smallest distance (m) from the base axis to the added tables (the reach check's minimum
#: radius is 0.20 m).
MIN_NEAR_RADIUS = 0.22
#: Slack (m^2) of the area comparison (the tables' areas carry float round-off).
AREA_TOL = 1e-9
#: Table area (m^2) per object that the normal difficulty needs, by ``GeneratorParams.models``
#: (module docstring). Measured: normal prism cases of 15 objects on the 0.30 m^2 square and
#: of 10 on the 0.20 m^2 table, and mixed-model ones of 12 on the square and 8 on the small
#: table, generate for seeds 0-3; mixed-model ones of 15 on the square do not.
NORMAL_AREA_PER_OBJECT = {"prism": 0.02, "mixed": 0.025}
#: Table area (m^2) per object that hard cases need. Measured: hard cases of 16 objects on the
#: 0.20 m^2 table generate for seeds 0-2 (in 1-3 s); of 20 objects they do not (200 attempts).
HARD_AREA_PER_OBJECT = 0.0125


def workspace_area(bounds) -> float:
    """Area (m^2) of a workspace ``(x_min, x_max, y_min, y_max)``."""
    x0, x1, y0, y1 = bounds
    return float((x1 - x0) * (y1 - y0))


def corner_radii(bounds) -> tuple[float, float]:
    """``(nearest, farthest)`` distance (m) from the base axis of a point of the rectangle."""
    x0, x1, y0, y1 = bounds
    near_x = 0.0 if x0 <= 0.0 <= x1 else min(abs(x0), abs(x1))
    near_y = 0.0 if y0 <= 0.0 <= y1 else min(abs(y0), abs(y1))
    far = max(math.hypot(x, y) for x in (x0, x1) for y in (y0, y1))
    return math.hypot(near_x, near_y), far


def eligible_workspaces(n_objects: int, min_area_per_object: float) -> list[str]:
    """Names of the tables of area at least ``n_objects * min_area_per_object`` (m^2), in
    ``WORKSPACES`` order; the largest table when none is large enough."""
    names = [k for k, b in WORKSPACES.items()
             if workspace_area(b) >= n_objects * min_area_per_object - AREA_TOL]
    return names or [max(WORKSPACES, key=lambda k: workspace_area(WORKSPACES[k]))]


def draw_workspace(rng: np.random.Generator, n_objects: int,
                   min_area_per_object: float) -> tuple[str, tuple[float, float, float, float]]:
    """One eligible table, uniformly: ``(name, bounds)``."""
    names = eligible_workspaces(n_objects, min_area_per_object)
    name = names[int(rng.integers(len(names)))]
    return name, WORKSPACES[name]
