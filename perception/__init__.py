"""RGB-D frame -> point cloud -> orthographic render -> masks -> polygons -> SE(2) poses.

Modules (one job each; nothing is imported here, so ``import perception`` stays cheap):

- :mod:`perception.frame` -- the :class:`Frame` / :class:`Intrinsics` types.
- :mod:`perception.frame_io` -- the ``remp-frame/1`` directory format (save/load, ground truth).
- :mod:`perception.points` -- depth -> base-frame points and colours.
- :mod:`perception.table_plane` -- seeded open3d RANSAC table plane.
- :mod:`perception.heightmap` -- the pixel/world :class:`Grid` convention and the render.
- :mod:`perception.segmenters` -- the :class:`Segmenter` protocol, ``HeightSegmenter``,
  ``SamSegmenter`` (optional extra ``sam``).
- :mod:`perception.polygons` -- mask -> contour -> polygon; areas, centroids, extents.
- :mod:`perception.pose_fit` -- SE(2) pose of a known polygon from a mask, modulo symmetry.
- :mod:`perception.matching` -- Hungarian assignment of observations to case objects.
- :mod:`perception.pipeline` -- ``perceive(frame, case) -> SceneResult`` (``remp-scene/1``)
  and ``poses_for_case(result, case) -> (n, 3)``.
- :mod:`perception.overlay` -- a picture of a result.
- :mod:`perception.depth_noise` -- a seeded depth-noise model for robustness checks.
- :mod:`perception.config` -- :class:`PerceptionConfig`, every perception number.
- :mod:`perception.errors` -- ``PerceptionError`` (exit 1) and ``FrameFormatError`` (exit 2).
"""
