"""How far a perceived pose may be from the true one: the perception's measured error,
as one named quantity, and the goal tolerance that leaves room for it.

A loop that stops when the *perceived* poses pass the goal test stops with true errors up
to the tolerance plus the perception error: an object seen 9.5 degrees off its goal may
be 11 degrees off in truth. Stopping only when every perceived error is inside the
tolerance less ``PERCEPTION_POSE_ERROR`` (:func:`inner_tolerance`) makes a true error at
the tolerance's edge something the loop corrects rather than declares done.

The figures (docs/benchmarks.md) are the worst per-object errors measured, rounded up:

- poses the RGB-D loop perceived against the simulator's true poses, the paper's 40 cases
  with the D455 noise model: worst 2.88 mm (leaving out `case_5_5`, where two
  identical-looking objects traded places, 150 mm), 1.76 degrees with the ideal camera
  ("The simulator that looks and fails like the cell");
- the goal poses of cases built from images (``--shapes-from-image``, the paper's 15
  real-robot cases): max 3.18 mm / 2.39 degrees ("--shapes-from-image on the paper's 15
  real-robot cases").

Other margins that must cover where perception puts an object (a suction seal's room on
a perceived top) can use the same quantity. It lives in ``planning`` (pure numbers, no
perception code) so that every layer can import it.
"""
from __future__ import annotations

from dataclasses import dataclass

from planning.case import Tolerance


@dataclass(frozen=True)
class PoseUncertainty:
    """A bound on the error of a perceived SE(2) pose.

    Attributes:
        position_m: planar position error (m); bounds each axis too.
        angle_deg: yaw error (degrees).
    """

    position_m: float
    angle_deg: float


#: The perception's measured pose error (module docstring): 3.2 mm and 2.4 degrees.
PERCEPTION_POSE_ERROR = PoseUncertainty(position_m=0.0032, angle_deg=2.4)

#: The inner tolerance is never tighter than this share of the case's tolerance (a case
#: with a tolerance close to the perception error still has a reachable goal test).
MIN_INNER_SHARE = 0.25


def inner_tolerance(tolerance: Tolerance, error: PoseUncertainty = PERCEPTION_POSE_ERROR
                    ) -> Tolerance:
    """``tolerance`` less ``error`` on each of position (m) and yaw (degrees): a perceived
    pose inside it is inside ``tolerance`` in truth whenever the perception's error is
    within ``error``; never below ``MIN_INNER_SHARE`` of ``tolerance``."""
    return Tolerance(
        position=max(tolerance.position - error.position_m,
                     MIN_INNER_SHARE * tolerance.position),
        angle_deg=max(tolerance.angle_deg - error.angle_deg,
                      MIN_INNER_SHARE * tolerance.angle_deg))
