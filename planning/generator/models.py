"""Objects with solid models for the case generator (``GeneratorParams.models = "mixed"``).

:func:`draw_model_objects` draws cylinders, boxes and bowls (docs/object-models.md) with
footprints that match their models: a ``ROUND_VERTICES``-gon inscribed in the circle of
the radius for the round ones (centred on the object-frame origin, the suction point), the
rectangle for a box. The distribution is :class:`ModelMix` (lengths in metres); sizes are
rounded to ``SIZE_DECIMALS`` decimals (1 mm), vertices to 10 micrometres like the prism
families' (:data:`planning.generator.shapes.VERTEX_DECIMALS`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.case import BOWL, BOX, CYLINDER, ObjectModel, ObjectSpec
from planning.generator.shapes import VERTEX_DECIMALS
from planning.object_models import ROUND_VERTICES, rectangle_polygon, round_polygon, solid_volume

#: Model types drawn by ``mixed``, in the order of ``ModelMix.weights``.
MIXED_TYPES = (CYLINDER, BOX, BOWL)
#: Sizes (radii, sides, heights) are rounded to this many decimals (1 mm).
SIZE_DECIMALS = 3


@dataclass(frozen=True)
class ModelMix:
    """The distribution of ``mixed`` objects (all ranges ``(min, max)``, uniform).

    Attributes:
        weights: relative weights of cylinder, box and bowl (``MIXED_TYPES``).
        every_type: with at least 3 objects, each type appears at least once.
        cylinder_radius: cylinder radius, m.
        cylinder_height: cylinder height, m.
        box_length: a box's long side, m.
        box_ratio: short side / long side of a box (the short side is at least
            ``GeneratorParams.min_side``).
        box_height: box height, m.
        bowl_radius: a bowl's rim radius, m.
        bowl_height: bowl height, m (base ratio, wall and bottom: the format's defaults).
        round_vertices: vertices of the footprint polygon of a round model.
    """

    weights: tuple[float, float, float] = (0.4, 0.3, 0.3)
    every_type: bool = True
    cylinder_radius: tuple[float, float] = (0.03, 0.06)
    cylinder_height: tuple[float, float] = (0.04, 0.12)
    box_length: tuple[float, float] = (0.05, 0.16)
    box_ratio: tuple[float, float] = (0.4, 1.0)
    box_height: tuple[float, float] = (0.03, 0.10)
    bowl_radius: tuple[float, float] = (0.06, 0.09)
    bowl_height: tuple[float, float] = (0.05, 0.08)
    round_vertices: int = ROUND_VERTICES


@dataclass
class DrawnModel:
    """One drawn object: ``kind`` (model type), ``polygon`` ``(m, 2)`` (m, counter-clockwise,
    object frame), ``height`` (m), ``model`` (the case file's mapping), ``symmetry`` (goal
    test order), ``volume`` (m^3 of the solid), ``diameter`` (m, largest vertex distance)."""

    kind: str
    polygon: np.ndarray
    height: float
    model: dict
    symmetry: int
    volume: float
    diameter: float


def _size(rng: np.random.Generator, bounds: tuple[float, float]) -> float:
    return round(float(rng.uniform(*bounds)), SIZE_DECIMALS)


def draw_model(rng: np.random.Generator, kind: str, mix: ModelMix, min_side: float) -> DrawnModel:
    """One object of model type ``kind`` (``MIXED_TYPES``)."""
    if kind == BOX:
        length = _size(rng, mix.box_length)
        width = max(min_side, round(length * float(rng.uniform(*mix.box_ratio)), SIZE_DECIMALS))
        polygon = rectangle_polygon(length, width)
        height, symmetry = _size(rng, mix.box_height), 2
    else:
        radius_range, height_range = ((mix.cylinder_radius, mix.cylinder_height)
                                      if kind == CYLINDER else (mix.bowl_radius, mix.bowl_height))
        polygon = round_polygon(_size(rng, radius_range), mix.round_vertices)
        height, symmetry = _size(rng, height_range), int(mix.round_vertices)
    polygon = np.round(polygon, VERTEX_DECIMALS) + 0.0
    spec = ObjectSpec(kind, ("pick_place",), polygon, height, model=ObjectModel(kind))
    d = polygon[:, None, :] - polygon[None, :, :]
    return DrawnModel(kind, polygon, height, {"type": kind}, symmetry, solid_volume(spec),
                      float(np.sqrt(np.max(np.sum(d * d, axis=-1)))))


def draw_model_objects(rng: np.random.Generator, n: int, mix: ModelMix,
                       min_side: float) -> list[DrawnModel]:
    """``n`` objects: types by ``mix.weights`` (one of each first, in random places, when
    ``mix.every_type`` and ``n >= 3``), then each drawn by :func:`draw_model`."""
    w = np.asarray(mix.weights, dtype=float)
    kinds = [str(k) for k in rng.choice(MIXED_TYPES, size=n, p=w / w.sum())]
    if mix.every_type and n >= len(MIXED_TYPES):
        slots = rng.permutation(n)[:len(MIXED_TYPES)]
        for slot, kind in zip(slots, MIXED_TYPES):
            kinds[int(slot)] = kind
    return [draw_model(rng, k, mix, min_side) for k in kinds]
