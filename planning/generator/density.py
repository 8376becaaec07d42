"""Fit a hard case's objects to its table: scale footprints to a fill, make the heaviest push-only.

*Fill* (or density) is the total footprint area over the workspace area. The paper's 15
real-robot cases have fills 0.106-0.353 (mean 0.253; 14 of 15 at 0.209 or more), its 25
simulated cases 0.078-0.218 (mean 0.145). The normal generator's objects do not depend on
the table: on the paper's table they fill 0.11 on average at 4 objects and 0.31 at 20
(docs/case-generator.md).

:func:`density_scales` finds one scale factor per object, ``f_i = clip(s, lo_i, hi_i)``
with a common ``s``. The bounds keep every object at least ``min_side`` wide
(``lo_i = min_side / width_i``) and at most ``max_diameter`` long
(``hi_i = max_diameter / diameter_i``). ``s`` is found by bisection so that the scaled areas
``sum(f_i^2 a_i)`` make the target fill. Footprints are scaled about their object-frame
origin (the suction point), which therefore stays inside them.

:func:`heaviest` chooses the push-only objects of a hard case: the ``floor(share * n + 0.5)``
heaviest. In each of the paper's 15 real cases the largest object is push-only (and in three
of them an 11 cm one too). A size rule on scaled objects would make almost every object
push-only at 4 objects and almost none at 20.
"""
from __future__ import annotations

import numpy as np

#: Bisection steps of :func:`density_scales` (relative precision about 2^-60).
BISECTION_STEPS = 60


def density_scales(areas: np.ndarray, diameters: np.ndarray, widths: np.ndarray,
                   target_area: float, min_side: float, max_diameter: float) -> np.ndarray | None:
    """Scale factors ``(n,)`` that make the total footprint area ``target_area``.

    Args:
        areas: footprint areas, m^2.
        diameters: largest vertex-to-vertex distances, m.
        widths: short sides of the minimum-area bounding rectangles, m.
        target_area: wanted total area, m^2.
        min_side: smallest width after scaling, m.
        max_diameter: largest diameter after scaling, m.

    Returns:
        the factors, or ``None`` when no common ``s`` reaches ``target_area`` within the
        bounds (the objects are too thin to fill the table, or too many to fit).
    """
    a = np.asarray(areas, dtype=float)
    lo = min_side / np.asarray(widths, dtype=float)
    hi = np.maximum(lo, max_diameter / np.asarray(diameters, dtype=float))

    def total(s: float) -> float:
        return float(np.sum(np.clip(s, lo, hi) ** 2 * a))

    s_lo, s_hi = float(lo.min()), float(hi.max())
    if not total(s_lo) <= target_area <= total(s_hi):
        return None
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (s_lo + s_hi)
        if total(mid) < target_area:
            s_lo = mid
        else:
            s_hi = mid
    return np.clip(0.5 * (s_lo + s_hi), lo, hi)


def heaviest(masses: np.ndarray, share: float) -> np.ndarray:
    """Bool mask ``(n,)`` of the ``floor(share * n + 0.5)`` heaviest objects (ties: lower
    index)."""
    masses = np.asarray(masses, dtype=float)
    k = int(np.floor(share * len(masses) + 0.5))
    mask = np.zeros(len(masses), dtype=bool)
    mask[np.argsort(-masses, kind="stable")[:k]] = True
    return mask
