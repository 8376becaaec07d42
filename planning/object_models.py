"""Solid models of objects over their footprint polygons (the optional ``model`` key).

Pure geometry, no simulator: the loader's checks (:func:`parse_model`), and what the
simulator and the generator derive from a model: radius, rectangle, bowl profile, volume
and centre of mass. Frames: the object frame of the case (metres; origin = suction point,
``z = 0`` on the table). See docs/object-models.md.

- ``cylinder``: a round polygon (its whole outline, vertices and edges, within
  ``ROUND_TOL`` of the circle of the polygon's circumradius about its area centroid, the
  centroid within ``CENTRE_TOL`` of the origin); the solid is the cylinder of that radius
  and the object's ``height``.
- ``box``: a rectangle (4 vertices, every corner within ``RIGHT_ANGLE_TOL_DEG`` of 90
  degrees); the solid is the box over it, of the object's ``height``.
- ``bowl``: a round polygon (as for the cylinder) gives the rim radius ``R``; the solid is
  an open truncated-cone shell (:class:`BowlGeometry`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from shapely.geometry import Polygon

from planning.case import (BOWL, BOX, CYLINDER, MODEL_DEFAULTS, MODEL_TYPES, PRISM, ObjectModel,
                           ObjectSpec)

#: Largest distance (m) of a round polygon's outline (vertices and edges) inside the circle
#: of its circumradius about its area centroid.
ROUND_TOL = 0.003
#: Largest distance (m) of a round polygon's area centroid from the object-frame origin.
CENTRE_TOL = 0.001
#: Largest deviation (degrees) of a box polygon's corners from a right angle.
RIGHT_ANGLE_TOL_DEG = 1.0


def area_centroid(polygon) -> np.ndarray:
    """``(2,)`` area centroid (m, object frame) of a simple polygon ``(m, 2)``."""
    c = Polygon(np.asarray(polygon, dtype=float)).centroid
    return np.array([c.x, c.y])


def round_fit(polygon) -> tuple[np.ndarray, float, float]:
    """``(centre (2,), radius, deviation)`` of a polygon taken as a circle (m): the centre is
    the area centroid, the radius the largest vertex distance from it (circumradius), the
    deviation how far inside that circle the outline comes (vertices and edges: a square's
    vertices all lie on its circumcircle, its edge midpoints do not)."""
    poly = np.asarray(polygon, dtype=float)
    c = area_centroid(poly)
    radius = float(np.linalg.norm(poly - c, axis=1).max())
    a = poly - c
    e = np.roll(poly, -1, axis=0) - poly
    t = np.clip(-np.sum(a * e, axis=1) / np.maximum(np.sum(e * e, axis=1), 1e-30), 0.0, 1.0)
    nearest = float(np.linalg.norm(a + t[:, None] * e, axis=1).min())
    return c, radius, radius - nearest


def rectangle_fit(polygon) -> tuple[np.ndarray, tuple[float, float], float, float]:
    """``(centre (2,), (length, width), yaw, corner_error_deg)`` of a 4-vertex polygon.

    ``length`` (m) is along the first edge (vertex 0 to 1), whose direction is ``yaw``
    (rad, object frame); the sides are the means of opposite edges; ``corner_error_deg`` is
    the largest deviation of a corner from 90 degrees. ``ValueError`` for another vertex count.
    """
    poly = np.asarray(polygon, dtype=float)
    if len(poly) != 4:
        raise ValueError(f"a rectangle has 4 vertices, got {len(poly)}")
    edges = np.roll(poly, -1, axis=0) - poly
    lengths = np.linalg.norm(edges, axis=1)
    worst = 0.0
    for k in range(4):
        a, b = edges[k - 1], edges[k]
        cos = float(np.dot(-a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
        worst = max(worst, abs(math.degrees(math.acos(max(-1.0, min(1.0, cos)))) - 90.0))
    yaw = math.atan2(edges[0, 1], edges[0, 0])
    size = (float((lengths[0] + lengths[2]) / 2), float((lengths[1] + lengths[3]) / 2))
    return poly.mean(axis=0), size, float(yaw), worst


@dataclass(frozen=True)
class BowlGeometry:
    """A bowl: an open shell of revolution about the vertical axis through ``centre``.

    Outside, a truncated cone from the base radius ``base`` on the table to the rim radius
    ``rim`` at ``height``; inside, the outer cone offset inwards by ``wall`` (measured
    perpendicular to the wall) down to a flat floor at ``bottom``. All lengths in metres.
    """

    centre: tuple[float, float]
    rim: float
    height: float
    base: float
    wall: float
    bottom: float

    @property
    def slant(self) -> float:
        """Horizontal width (m) of the wall: ``wall`` over the cosine of its slope."""
        return self.wall * math.hypot(self.rim - self.base, self.height) / self.height

    @property
    def outer_at_bottom(self) -> float:
        """Outer radius (m) at the floor's height ``bottom``."""
        return self.base + (self.rim - self.base) * self.bottom / self.height

    @property
    def inner_rim(self) -> float:
        """Inner radius (m) at the rim."""
        return self.rim - self.slant

    @property
    def floor(self) -> float:
        """Radius (m) of the flat inside floor (at height ``bottom``)."""
        return self.outer_at_bottom - self.slant

    def profile(self) -> np.ndarray:
        """``(6, 2)`` the solid's half cross-section ``(r, z)`` (m), counter-clockwise from
        the axis on the table: base edge, rim outside, rim inside, floor edge, floor centre."""
        return np.array([[0.0, 0.0], [self.base, 0.0], [self.rim, self.height],
                         [self.inner_rim, self.height], [self.floor, self.bottom],
                         [0.0, self.bottom]])

    def volume_and_com_z(self) -> tuple[float, float]:
        """Volume (m^3) of the solid of revolution and the height (m) of its centre of mass."""
        p = self.profile()
        m_r, m_rz = profile_moment(p, 1, 0), profile_moment(p, 1, 1)
        return float(2.0 * math.pi * m_r), float(m_rz / m_r)

    def inertia(self, density: float) -> tuple[float, float, float]:
        """Principal moments of inertia ``(Ixx, Iyy, Izz)`` (kg m^2) about the centre of mass
        of the solid of ``density`` (kg/m^3); z is the axis."""
        p = self.profile()
        _, zc = self.volume_and_com_z()
        m3 = profile_moment(p, 3, 0)
        # integral of r (z - zc)^2 over the profile
        m_rzz = profile_moment(p, 1, 2) - 2 * zc * profile_moment(p, 1, 1) \
            + zc * zc * profile_moment(p, 1, 0)
        izz = density * 2.0 * math.pi * m3
        ixx = density * (math.pi * m3 + 2.0 * math.pi * m_rzz)
        return float(ixx), float(ixx), float(izz)


def profile_moment(profile: np.ndarray, a: int, b: int) -> float:
    """``integral of r^a z^b dr dz`` over a counter-clockwise polygon ``(k, 2)`` of ``(r, z)``
    points (Green's theorem: the boundary integral of ``r^(a+1) z^b / (a+1) dz``, exact by
    Gauss-Legendre quadrature on each edge)."""
    t, w = np.polynomial.legendre.leggauss((a + b) // 2 + 2)
    t, w = (t + 1.0) / 2.0, w / 2.0
    p = np.asarray(profile, dtype=float)
    q = np.roll(p, -1, axis=0)
    total = 0.0
    for (r0, z0), (r1, z1) in zip(p, q):
        r, z = r0 + t * (r1 - r0), z0 + t * (z1 - z0)
        total += float(np.sum(w * r ** (a + 1) * z ** b)) * (z1 - z0) / (a + 1)
    return total


def bowl_geometry(spec: ObjectSpec) -> BowlGeometry:
    """The :class:`BowlGeometry` of a bowl object (rim from the polygon's circumradius)."""
    centre, rim, _ = round_fit(spec.polygon)
    m = spec.model
    return BowlGeometry((float(centre[0]), float(centre[1])), rim, float(spec.height),
                        m.value("base_ratio") * rim, m.value("wall"), m.value("bottom"))


def solid_volume(spec: ObjectSpec) -> float:
    """Volume (m^3) of the object's solid (the prism: footprint area times height)."""
    kind = spec.model_type
    if kind == CYLINDER:
        return math.pi * round_fit(spec.polygon)[1] ** 2 * spec.height
    if kind == BOX:
        length, width = rectangle_fit(spec.polygon)[1]
        return length * width * spec.height
    if kind == BOWL:
        return bowl_geometry(spec).volume_and_com_z()[0]
    return float(Polygon(spec.polygon).area * spec.height)


def parse_model(chk, raw: Any, name: str, polygon: np.ndarray, height: float) -> ObjectModel | None:
    """Check an object's ``model`` mapping against its polygon and height.

    ``chk`` is the loader's checker (``fail(reason, obj, field)``, ``number(value, obj,
    field)``). Returns ``None`` for the prism (also when ``type: prism`` is written).
    """
    if not isinstance(raw, dict):
        chk.fail(f"model must be a mapping with a type, got {raw!r}", name, "model")
    if "type" not in raw:
        chk.fail("missing required field", name, "model.type")
    kind = raw["type"]
    if kind not in MODEL_TYPES:
        chk.fail(f"unknown model type {kind!r} (expected {', '.join(MODEL_TYPES)})", name,
                 "model.type")
    allowed = MODEL_DEFAULTS[kind]
    unknown = sorted(set(map(str, raw)) - {"type"} - set(allowed))
    if unknown:
        takes = f"takes {', '.join(sorted(allowed))}" if allowed else "takes no other keys"
        chk.fail(f"unknown key(s) {', '.join(unknown)} (a {kind} {takes})", name,
                 f"model.{unknown[0]}")
    params = {}
    for key in allowed:
        if key in raw:
            v = chk.number(raw[key], name, f"model.{key}")
            if v <= 0.0:
                chk.fail(f"must be positive, got {v}", name, f"model.{key}")
            params[key] = v
    if kind == PRISM:
        return None
    model = ObjectModel(kind, params)
    if kind in (CYLINDER, BOWL):
        centre, radius, deviation = round_fit(polygon)
        if deviation > ROUND_TOL:
            chk.fail(f"a {kind} needs a round polygon: its outline comes {deviation * 1000:.1f} "
                     f"mm inside the circle of radius {radius:.4f} m about the centroid (at "
                     f"most {ROUND_TOL * 1000:g} mm)", name, "model")
        off = float(np.hypot(*centre))
        if off > CENTRE_TOL:
            chk.fail(f"a {kind}'s polygon centroid must be at the object-frame origin (the "
                     f"suction point): it is {off * 1000:.1f} mm away (at most "
                     f"{CENTRE_TOL * 1000:g} mm)", name, "model")
    if kind == BOX:
        if len(polygon) != 4:
            chk.fail(f"a box needs a rectangle polygon (4 vertices), got {len(polygon)} "
                     f"vertices", name, "model")
        corner = rectangle_fit(polygon)[3]
        if corner > RIGHT_ANGLE_TOL_DEG:
            chk.fail(f"a box needs a rectangle polygon: a corner is {corner:.2f} deg off 90 "
                     f"(at most {RIGHT_ANGLE_TOL_DEG:g} deg)", name, "model")
    if kind == BOWL:
        ratio = model.value("base_ratio")
        if ratio > 1.0:
            chk.fail(f"must be at most 1 (the base cannot be wider than the rim), got {ratio}",
                     name, "model.base_ratio")
        bottom = model.value("bottom")
        if bottom >= height:
            chk.fail(f"the bottom ({bottom} m) must be thinner than the height ({height} m)",
                     name, "model.bottom")
        rim = round_fit(polygon)[1]
        geo = BowlGeometry((0.0, 0.0), rim, height, ratio * rim, model.value("wall"), bottom)
        if geo.floor <= 0.0:
            chk.fail(f"the wall ({geo.wall} m thick) leaves no floor inside the bowl (floor "
                     f"radius {geo.floor * 1000:.1f} mm)", name, "model.wall")
    return model


#: Vertices of the polygon of a round model made by :func:`round_polygon`.
ROUND_VERTICES = 32


def round_polygon(radius: float, vertices: int = ROUND_VERTICES) -> np.ndarray:
    """``(vertices, 2)`` regular polygon (m, counter-clockwise) inscribed in the circle of
    ``radius`` (m) about the origin: the footprint of a cylinder or bowl of that radius."""
    t = np.linspace(0.0, 2.0 * np.pi, int(vertices), endpoint=False)
    return np.column_stack([radius * np.cos(t), radius * np.sin(t)])


def rectangle_polygon(length: float, width: float) -> np.ndarray:
    """``(4, 2)`` rectangle (m, counter-clockwise) centred on the origin, ``length`` along x:
    the footprint of a box."""
    a, b = length / 2.0, width / 2.0
    return np.array([[-a, -b], [a, -b], [a, b], [-a, b]])
