"""Segmenters: orthographic height + colour render -> one boolean mask per object.

``FootprintSegmenter`` (no learning, the default: objects found in the camera image, one
footprint each on the render), ``HeightSegmenter`` (the render alone: height steps and
colour edges) and ``SamSegmenter`` (MobileSAM or SAM prompted from the depth, optional
extra ``sam``; imported lazily) share the :class:`Segmenter` protocol; the footprint segmenter also reads the
whole :class:`~perception.scene_view.SceneView` (``segment_view``).
"""
from perception.config import SEGMENTERS
from perception.segmenters.base import Segmenter, clean_mask
from perception.segmenters.footprint import FootprintSegmenter
from perception.segmenters.height import HeightSegmenter
from planning.errors import BadInputError

__all__ = ["Segmenter", "FootprintSegmenter", "HeightSegmenter", "SEGMENTERS", "clean_mask",
           "create_segmenter"]


def create_segmenter(name: str, config=None, **options) -> Segmenter:
    """``"footprint"`` -> :class:`FootprintSegmenter`, ``"height"`` ->
    :class:`HeightSegmenter`, ``"sam"`` -> :class:`SamSegmenter`.

    ``config`` (a :class:`~perception.config.PerceptionConfig`) gives SAM's checkpoint and
    model type; ``options`` override any field.
    Raises :class:`~planning.errors.BadInputError` (field ``--segmenter``) for other names.
    """

    if name == "footprint":
        return FootprintSegmenter(**options)
    if name == "height":
        return HeightSegmenter(**options)
    if name == "sam":
        from perception.segmenters.sam import SamSegmenter
        if config is not None:
            defaults = {"checkpoint": config.sam_checkpoint, "model_type": config.sam_model_type}
            options = {**defaults, **{k: v for k, v in options.items() if v is not None}}
        return SamSegmenter(**options)
    raise BadInputError(f"unknown segmenter {name!r}; choose {', '.join(SEGMENTERS)}",
                        source="--segmenter")
