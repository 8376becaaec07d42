"""Perception errors: every failure names the frame file (or frame) and the field or object.

- :class:`PerceptionError` (a :class:`~planning.errors.RempError`): the pipeline ran but
  could not produce a state (no table plane, objects missing, an object off the
  workspace). The CLI maps it to exit code 1 ("not all objects found").
- :class:`FrameFormatError` (also a :class:`~planning.errors.BadInputError`): a frame on
  disk is missing, malformed or inconsistent. The CLI maps it to exit code 2.
"""
from __future__ import annotations

from planning.errors import BadInputError, LocatedError


class PerceptionError(LocatedError):
    """Perception could not turn a frame into a state.

    Attributes (of :class:`~planning.errors.LocatedError`): ``reason``; ``source``, the
    frame (directory or name) at fault; ``obj``, the object concerned, when there is one;
    ``field``, the field or stage concerned (e.g. ``depth``, ``table_plane``).
    """


class FrameFormatError(PerceptionError, BadInputError):
    """A frame directory breaks a rule of ``remp-frame/1`` (see :mod:`perception.frame_io`)."""


class NoTablePlaneError(PerceptionError):
    """RANSAC found no plane with enough inliers."""


class ObjectCountError(PerceptionError):
    """The number of observed objects differs from the case's."""


class OffWorkspaceError(PerceptionError):
    """An observed object lies (partly) outside the case's workspace."""


class CaseBuildError(PerceptionError, BadInputError):
    """Two frames do not make a case: object counts differ, an object has no counterpart,
    is too small or too large, leaves the workspace, or a frame shows no table."""
