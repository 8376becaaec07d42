"""Whether each perceived object still stands on its base: its measured top and tilt.

After a drop an object may lie tilted or on its side, taller or wider than the model the
planners use. The camera tells: per object, from the heights inside its mask on the
heightmap (base frame, heights above the table plane, m):

- the measured top height: the ``TOP_PERCENTILE`` percentile of the mask's heights (a
  robust high percentile: a few noisy or mixed edge pixels do not raise it);
- the top's tilt: a least-squares plane ``z = a x + b y + c`` through the mask's pixels
  higher than ``UPPER_SHARE`` of that top (a flat top, a bowl's rim; a side wall seen
  from above is steep and sparse), ``tilt = atan(hypot(a, b))``;
- flat on its base when the measured top is within ``HEIGHT_TOLERANCE_M`` of the model's
  height, the tilt is under ``TILT_TOLERANCE_DEG`` and, where the model's footprint area
  is given, the observed outline's area is within ``AREA_RATIO_TOLERANCE`` of it.

An object knocked over usually no longer looks like its case object from above, so the
strict pipeline refuses the frame (:class:`~perception.errors.ObjectCountError`);
:func:`toppled_in` pairs the case objects a loose perception missed with the
observations it could not match, nearest to where each object was believed to be.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from perception.errors import PerceptionError
from perception.heightmap import Heightmap
from perception.polygons import polygon_area

#: Percentile (0..100) of a mask's heights taken as the object's measured top.
TOP_PERCENTILE = 95.0
#: Pixels higher than this share of the measured top are the top the tilt is fitted to.
UPPER_SHARE = 0.5
#: Measured top vs the model's height (m) beyond which an object is not on its base:
#: several times the simulated D455's error on an object's top (docs/benchmarks.md,
#: "After a drop": within 3 mm on the generated cases' objects standing on their base).
HEIGHT_TOLERANCE_M = 0.010
#: Tilt of the fitted top (degrees) beyond which an object is not on its base.
TILT_TOLERANCE_DEG = 10.0
#: Observed outline area / the model footprint's area (or its inverse) beyond which an
#: object is not on its base (a cylinder as tall as it is wide, on its side: same top,
#: level ridge, a rectangle 4/pi = 1.27 times the disc's area).
AREA_RATIO_TOLERANCE = 1.25
#: Fewest top pixels a tilt is fitted to (fewer: the tilt is reported 0).
MIN_TOP_PIXELS = 12


@dataclass(frozen=True)
class Stance:
    """One object's stance as measured.

    Attributes:
        name: the case object's name (or ``obj<k>`` for an unmatched observation).
        top_m: measured top height above the table (m).
        model_m: the case object's height (m), ``None`` when unknown.
        tilt_deg: tilt of the fitted top (degrees from horizontal).
        area_m2: the mask's area (m^2).
        footprint: ``(m, 2)`` the observed outline, base frame (m).
        flat: on its base (``HEIGHT_TOLERANCE_M``, ``TILT_TOLERANCE_DEG``).
    """

    name: str
    top_m: float
    model_m: float | None
    tilt_deg: float
    area_m2: float
    footprint: np.ndarray
    flat: bool

    def to_dict(self) -> dict:
        out = {"object": self.name, "top_m": round(self.top_m, 4),
               "tilt_deg": round(self.tilt_deg, 1), "area_m2": round(self.area_m2, 5),
               "footprint": [[round(float(x), 4), round(float(y), 4)] for x, y in self.footprint],
               "flat": self.flat}
        if self.model_m is not None:
            out["model_m"] = round(self.model_m, 4)
        return out


def top_and_tilt(mask: np.ndarray, hm: Heightmap) -> tuple[float, float]:
    """``(top_m, tilt_deg)`` of the heights inside ``mask`` ``(rows, cols)`` bool on
    ``hm``'s grid (module docstring); ``(0, 0)`` for an empty mask."""
    h = np.where(mask, hm.height, np.nan)
    seen = np.isfinite(h)
    if not seen.any():
        return 0.0, 0.0
    top = float(np.percentile(h[seen], TOP_PERCENTILE))
    upper = seen & (np.nan_to_num(h, nan=-1.0) > UPPER_SHARE * top)
    if upper.sum() < MIN_TOP_PIXELS:
        return top, 0.0
    rows, cols = np.nonzero(upper)
    xy = hm.grid.pixel_to_world(np.stack([rows, cols], axis=1))
    A = np.column_stack([xy, np.ones(len(xy))])
    (a, b, _), *_ = np.linalg.lstsq(A, h[rows, cols].astype(float), rcond=None)
    return top, math.degrees(math.atan(math.hypot(a, b)))


def is_flat(top_m: float, model_m: float, tilt_deg: float, area_ratio: float = 1.0) -> bool:
    """On its base: top within ``HEIGHT_TOLERANCE_M`` of the model (m), tilt (degrees)
    under ``TILT_TOLERANCE_DEG``, outline area / model area within
    ``AREA_RATIO_TOLERANCE``."""
    return (abs(top_m - model_m) <= HEIGHT_TOLERANCE_M and tilt_deg <= TILT_TOLERANCE_DEG
            and 1.0 / AREA_RATIO_TOLERANCE <= area_ratio <= AREA_RATIO_TOLERANCE)


def stance_of(name: str, mask: np.ndarray, footprint: np.ndarray, hm: Heightmap,
              model_m: float | None, model_area_m2: float | None = None) -> Stance:
    """The :class:`Stance` of one mask (``footprint``: its outline, base frame, m;
    ``model_m``, ``model_area_m2``: the case object's height, m, and footprint area, m^2;
    the area is not compared when ``None``)."""
    top, tilt = top_and_tilt(mask, hm)
    area = float(mask.sum()) * hm.grid.pixel_size ** 2 if len(footprint) < 3 else \
        polygon_area(footprint)
    ratio = 1.0 if not model_area_m2 else area / model_area_m2
    flat = model_m is not None and is_flat(top, model_m, tilt, ratio)
    return Stance(name, top, model_m, tilt, area, np.asarray(footprint, dtype=float), flat)


def stances(result, case) -> list[Stance]:
    """The stance of every matched object of a :class:`perception.pipeline.SceneResult`
    (case order)."""
    hm = result.heightmap
    return [stance_of(o.name, o.mask, o.polygon, hm, case.objects[case.index(o.name)].height)
            for o in result.objects]


def toppled_in(result, case, believed: np.ndarray) -> list[Stance] | None:
    """The case objects a loose perception (``strict=False``) missed, each paired with an
    observation it left unmatched (nearest to the ``(n, 3)`` ``believed`` poses, m), as
    :class:`Stance` under the case object's name, when the two counts agree and each such
    object is measured off its base; else ``None`` (objects missing or extra for another
    reason)."""
    if not result.missing or len(result.missing) != len(result.unmatched):
        return None
    idx = [case.index(n) for n in result.missing]
    centres = np.array([o.pose[:2] for o in result.unmatched])
    cost = np.linalg.norm(believed[idx][:, None, :2] - centres[None, :, :], axis=2)
    rows, cols = linear_sum_assignment(cost)
    out = []
    for r, c in zip(rows, cols):
        spec = case.objects[idx[r]]
        seen = result.unmatched[c]
        # an unmatched observation's outline is in its own frame: back to the base frame
        x, y, yaw = (float(v) for v in seen.pose)
        R = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
        outline = np.asarray(seen.polygon, dtype=float) @ R.T + [x, y]
        st = stance_of(spec.name, seen.mask, outline, result.heightmap, spec.height,
                       polygon_area(spec.polygon))
        if st.flat:
            return None  # on its base, only unlike its model: not a fall
        out.append(st)
    return out


class ToppledError(PerceptionError):
    """Objects observed off their base (``stances``: their :class:`Stance`, measured in
    frame ``frame``): a suction cup cannot right them, and the planners' footprints and
    heights no longer describe them."""

    def __init__(self, fallen: list[Stance], frame: str):
        self.stances = list(fallen)
        self.frame = frame
        super().__init__("; ".join(
            f"'{st.name}' is off its base (top {1000 * st.top_m:.0f} mm, model "
            f"{1000 * (st.model_m or 0.0):.0f} mm, tilt {st.tilt_deg:.0f} deg, outline "
            f"{1e4 * st.area_m2:.0f} cm^2)" for st in fallen) + "; a person must stand it up",
            source=frame, obj=fallen[0].name if len(fallen) == 1 else None, field="stance")
