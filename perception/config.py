"""Perception settings (one place for every perception number)."""
from __future__ import annotations

from dataclasses import dataclass, fields

from planning.case import PAPER_WORKSPACE
from planning.errors import SettingError
from planning.input_numbers import is_finite_number

#: Segmenter names (``--segmenter``, :func:`perception.segmenters.create_segmenter`); the
#: first is the default.
SEGMENTERS = ("footprint", "height", "sam")
#: Coarsest heightmap resolution (m per pixel) accepted: at 2 cm a 3 cm object is one pixel.
MAX_PIXEL_SIZE = 0.02
#: SAM model types: MobileSAM's ``vit_t`` (the default), then segment-anything's.
SAM_MODEL_TYPES = ("vit_t", "vit_b", "vit_l", "vit_h")


def _check_ranges(settings, ranges: dict[str, tuple]) -> None:
    """Raise :class:`SettingError` naming the first field of ``settings`` outside its range:
    ``ranges[name] = (low, high, low_open, integer)``, ``None`` for an open side; a field
    may be ``None`` only when its type says so (``float | None``). Every number the pipeline divides
    by or loops over is in here, so that a value which would crash the pipeline or make it
    do nothing is refused when the configuration is read."""
    optional = {f.name for f in fields(settings) if "None" in str(f.type)}
    for name, (low, high, low_open, integer) in ranges.items():
        value = getattr(settings, name)
        if value is None and name in optional:
            continue
        kind = "an integer" if integer else "a number"
        if not is_finite_number(value) or (integer and value != int(value)):
            raise SettingError(name, f"must be {kind}, got {value!r}")
        if low is not None and (value <= low if low_open else value < low):
            raise SettingError(name, f"must be {'>' if low_open else '>='} {low:g}, got {value!r}")
        if high is not None and value > high:
            raise SettingError(name, f"must be <= {high:g}, got {value!r}")


@dataclass(frozen=True)
class PerceptionConfig:
    """Settings of :func:`perception.pipeline.perceive`.

    Attributes:
        pixel_size: heightmap resolution (m per pixel).
        margin: the heightmap covers the workspace plus this border (m) on every side.
        default_workspace: ``(x_min, x_max, y_min, y_max)`` (m) used without a case.
        max_height: points higher than this above the table (m) are ignored.
        max_depth: depths beyond this (m) are invalid.
        flying_jump: depth edges (m) whose in-between "flying" pixels are dropped
            (:func:`perception.points.flying_pixels`); ``None`` keeps them.
        plane_threshold: RANSAC inlier distance (m).
        plane_iterations: RANSAC iterations.
        plane_sample: points given to RANSAC (a seeded random subset).
        max_table_offset: the fitted plane must pass within this distance (m) of the
            nominal table top z = 0 under the workspace centre (else a large object's top
            was taken for the table, or the calibration is off).
        table_band: image pixels within this distance (m) of the table plane are table
            (:mod:`perception.table_region`).
        max_table_extent: without a workspace the heightmap covers the table region, at
            most this far (m) from the frame's origin along x and y.
        seed: seed of every random choice in perception.
        top_percentile: the object's height is this percentile of its mask's heights.
        workspace_tolerance: a fitted footprint may leave the workspace by this much (m)
            before :class:`~perception.errors.OffWorkspaceError` is raised.
        coarse_step_deg, fine_step_deg: yaw search steps of the pose fit (degrees).
        top_tolerance: for the pose fit, mask pixels further than this (m) from the
            object's top height are treated as unknown (flying pixels, a neighbour's edge).
        min_score: a matched object whose fitted polygon overlaps its mask less than this
            (IoU) is rejected: it does not look like the case's object.
        sam_checkpoint: path of a SAM or MobileSAM checkpoint of ``sam_model_type``, or
            ``None``: MobileSAM's weights installed by the ``sam`` extra (verified).
        sam_model_type: ``vit_t`` (MobileSAM, the default), or segment-anything's
            ``vit_b``, ``vit_l`` or ``vit_h`` (which need ``sam_checkpoint``).
    """

    pixel_size: float = 0.002
    margin: float = 0.03
    default_workspace: tuple[float, float, float, float] = PAPER_WORKSPACE
    max_height: float = 0.30
    max_depth: float = 3.0
    flying_jump: float | None = 0.01
    plane_threshold: float = 0.004
    plane_iterations: int = 300
    plane_sample: int = 20000
    max_table_offset: float = 0.03
    table_band: float = 0.01
    max_table_extent: float = 2.0
    seed: int = 0
    top_percentile: float = 90.0
    workspace_tolerance: float = 0.006
    coarse_step_deg: float = 5.0
    fine_step_deg: float = 1.0
    top_tolerance: float = 0.012
    min_score: float = 0.75
    sam_checkpoint: str | None = None
    sam_model_type: str = "vit_t"

    def __post_init__(self) -> None:
        #: (low, high, low open, integer)
        positive, non_negative = (0.0, None, True, False), (0.0, None, False, False)
        _check_ranges(self, {
            "pixel_size": (0.0, MAX_PIXEL_SIZE, True, False), "margin": non_negative, "max_height": positive,
            "max_depth": positive, "flying_jump": positive, "plane_threshold": positive,
            "plane_iterations": (1, None, False, True), "plane_sample": (3, None, False, True),
            "max_table_offset": positive, "table_band": positive,
            "max_table_extent": positive, "seed": (0, None, False, True),
            "top_percentile": (0.0, 100.0, True, False), "workspace_tolerance": non_negative,
            "coarse_step_deg": positive, "fine_step_deg": positive, "top_tolerance": positive,
            "min_score": (0.0, 1.0, False, False)})
        if self.fine_step_deg > self.coarse_step_deg:
            raise SettingError("fine_step_deg", f"must be at most coarse_step_deg "
                               f"({self.coarse_step_deg:g}), got {self.fine_step_deg:g}")
        if self.sam_model_type not in SAM_MODEL_TYPES:
            raise SettingError("sam_model_type", f"must be one of {', '.join(SAM_MODEL_TYPES)}, "
                               f"got {self.sam_model_type!r}")


@dataclass(frozen=True)
class CaseBuildingConfig:
    """Settings of building a case from a start and a goal frame
    (:func:`perception.case_builder.build_case`, ``remp-app cases from-frames``).

    Attributes:
        push_only_above: objects whose footprint is larger than this (m^2) are push-only
            (too heavy to lift, the paper's rule of thumb); ``--push-only`` names more.
        polygon_tolerance: largest distance (m) of a built polygon from its mask's
            contour (approxPolyDP).
        symmetry_iou: self-overlap under a rotation that makes it a symmetry.
        max_match_cost: a start/goal pair costing more than this has no counterpart
            (cost terms as in :class:`perception.matching.MatchWeights`, plus the
            outlines' Hu-moment distance over ``shape_scale``; the same object costs
            about 1 in simulator frames and up to 10 in the real frame pair).
        shape_scale: scale of ``cv2.matchShapes`` (I1) in the pair cost (large: on real
            frames an object's outline changes with what hides it; measured up to 8 for
            the same object seen twice).
        alike_cost: two objects of one frame closer than this look alike: they are
            paired with their goals by least total travel (identical copies cost under
            0.5; two bowls of one size whose reds differ visibly cost 2.6).
        speck_area: masks smaller than this (m^2) are noise.
        isolation: a mask smaller than the segmenter's minimum area but larger than
            ``speck_area`` and further than this (m) from every object is a small object
            the cell cannot handle (an error), not a sliver of a neighbour.
        max_separation: overlapping built footprints (touching objects) are shrunk by
            up to this much (m) to make the start and goal states valid.
    """

    push_only_above: float = 0.02
    polygon_tolerance: float = 0.002
    symmetry_iou: float = 0.95
    max_match_cost: float = 15.0
    shape_scale: float = 0.5
    alike_cost: float = 1.5
    speck_area: float = 1.5e-4
    isolation: float = 0.02
    max_separation: float = 0.002

    def __post_init__(self) -> None:
        positive, non_negative = (0.0, None, True, False), (0.0, None, False, False)
        _check_ranges(self, {
            "push_only_above": non_negative, "polygon_tolerance": positive,
            "symmetry_iou": (0.0, 1.0, True, False), "max_match_cost": positive,
            "shape_scale": positive, "alike_cost": non_negative, "speck_area": non_negative,
            "isolation": non_negative, "max_separation": non_negative})
