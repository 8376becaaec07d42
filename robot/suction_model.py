"""Whether the suction cup seals on an object and holds it: geometry and forces.

The configuration's ``suction`` section (:class:`SuctionModel`):

- **Seal.** The cup seals when its footprint, a disc of ``cup_diameter_m`` around the
  cup's axis, lies on the object's flat top (:func:`planning.seal.seal_region`: the
  polygon of a prism, a box or a cylinder; the inside floor of a bowl), shrunk by
  ``seal_margin_m``, and the top is tilted at most ``tilt_tolerance_deg`` from the cup's
  axis. Where the cup is sent to seal is chosen with ``seal_tolerance_m`` of margin
  (:mod:`planning.seal`, :meth:`SuctionModel.seal_check`).
- **Hold.** The vacuum's holding force is ``cups * vacuum_kpa * 1000 * pi (d / 2)^2``
  (N: the pressure difference over the cups' area); a lift holds when the object's
  weight under the lift's acceleration, ``mass * (g + a)`` times ``safety_factor``, does
  not exceed it (``a`` is the time model's straight-line tool acceleration; the vertical
  lift is the worst load of a pick-n-place, a transfer's sideways acceleration adds less).
- **Push-only from mass.** An object whose case gives its ``mass`` (kg) is pick-n-place
  only when the cup can lift it (:func:`can_lift`); :func:`primitives_from_mass` takes
  ``pick_place`` from a heavier one. Objects without a mass keep the case's primitives
  (the rule of the case format).

Lengths in metres, masses in kilograms, forces in newtons.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import shapely

from planning.arm.tool import DEFAULT_CUP_DIAMETER_M, DEFAULT_SEAL_MARGIN_M, suction_clearance
from planning.case import ObjectSpec
from planning.errors import SettingError
from planning.seal import SEAL_TOLERANCE_M, SealCheck, seal_region

#: Standard gravity (m/s^2).
GRAVITY = 9.81
#: Deepest press of a seal (m) and fastest final approach (m/s) accepted.
MAX_PRESS_DEPTH = 0.02
MAX_PRESS_SPEED = 0.05
#: Largest seal tolerance (m) accepted.
MAX_SEAL_TOLERANCE = 0.02


@dataclass(frozen=True)
class SuctionModel:
    """The suction gripper (the configuration's ``suction`` section).

    Attributes:
        cups: number of cups sealing together.
        cup_diameter_m: diameter of one cup's seal (m).
        vacuum_kpa: pressure below atmosphere the vacuum generator reaches (kPa).
        safety_factor: load factor a lift must keep below the holding force (the
            vacuum industry's 2 for a vertical lift).
        tilt_tolerance_deg: largest angle (degrees) between the top and the cup's axis
            that still seals.
        seal_margin_m: the cup's lip must lie this far (m) inside the top's edge.
        press_depth_m: on the UR5e cells, how far (m, 0 to ``MAX_PRESS_DEPTH``) below the
            perceived grasp surface the cup tip is driven to seal, compressing its lip
            (:func:`robot.ur.script.action_program`: a final approach at
            ``press_speed_mps`` from the seal height, ``SEAL_GAP`` above the surface);
            0: the cup stops at the seal height, as in the simulator.
        press_speed_mps: the speed (m/s, 0 to ``MAX_PRESS_SPEED``) of that final approach
            (a speed-limited ``movel``: plain URScript has no force-limited move).
        seal_tolerance_m: the margin (m) a seal point must keep beyond the cup's reach:
            the error of where the cup lands on an object, perception's and execution's
            (:data:`planning.seal.SEAL_TOLERANCE_M`, 3 mm, and its numbers); an object
            with less anywhere on its flat top is refused before planning.
    """

    cups: int = 1
    cup_diameter_m: float = DEFAULT_CUP_DIAMETER_M
    vacuum_kpa: float = 60.0
    safety_factor: float = 2.0
    tilt_tolerance_deg: float = 10.0
    seal_margin_m: float = DEFAULT_SEAL_MARGIN_M
    press_depth_m: float = 0.0
    press_speed_mps: float = 0.01
    seal_tolerance_m: float = SEAL_TOLERANCE_M

    def __post_init__(self) -> None:
        if not isinstance(self.cups, int) or self.cups < 1:
            raise SettingError("cups", f"must be at least 1, got {self.cups}")
        for name in ("cup_diameter_m", "vacuum_kpa"):
            if not getattr(self, name) > 0:
                raise SettingError(name, f"must be positive, got {getattr(self, name)}")
        if self.safety_factor < 1.0:
            raise SettingError("safety_factor", f"must be at least 1, got {self.safety_factor}")
        if not self.seal_margin_m >= 0.0:
            raise SettingError("seal_margin_m", f"must be non-negative, got {self.seal_margin_m}")
        if not 0.0 <= self.seal_tolerance_m <= MAX_SEAL_TOLERANCE:
            raise SettingError("seal_tolerance_m", f"must lie in [0, {MAX_SEAL_TOLERANCE}] m, "
                                                   f"got {self.seal_tolerance_m}")
        if not 0.0 <= self.press_depth_m <= MAX_PRESS_DEPTH:
            raise SettingError("press_depth_m", f"must lie in [0, {MAX_PRESS_DEPTH}] m, got "
                                                f"{self.press_depth_m}")
        if not 0.0 < self.press_speed_mps <= MAX_PRESS_SPEED:
            raise SettingError("press_speed_mps", f"must lie in (0, {MAX_PRESS_SPEED}] m/s, "
                                                  f"got {self.press_speed_mps}")
        if not 0.0 <= self.tilt_tolerance_deg < 90.0:
            raise SettingError("tilt_tolerance_deg",
                               f"must lie in [0, 90), got {self.tilt_tolerance_deg}")

    def seal_check(self) -> SealCheck:
        """This cup and tolerance, for choosing and checking seal points
        (:mod:`planning.seal`)."""
        return SealCheck(self.cup_diameter_m, self.seal_margin_m, self.seal_tolerance_m)

    def clearance(self, spare_m: float = 0.0) -> float:
        """Distance (m) a suction point keeps from an outline for this cup: its radius,
        the seal margin and ``spare_m`` (:func:`planning.arm.tool.suction_clearance`)."""
        return suction_clearance(self.cup_diameter_m, self.seal_margin_m, spare_m)

    @property
    def holding_force_n(self) -> float:
        """The vacuum's holding force (N)."""
        return self.cups * self.vacuum_kpa * 1000.0 * math.pi * (self.cup_diameter_m / 2) ** 2

    def lift_load_n(self, mass_kg: float, accel: float) -> float:
        """The load (N) a lift of ``mass_kg`` at ``accel`` m/s^2 puts on the cup, times the
        safety factor."""
        return self.safety_factor * mass_kg * (GRAVITY + accel)

    def can_lift(self, mass_kg: float, accel: float) -> bool:
        """Whether the cup holds ``mass_kg`` through a lift at ``accel`` m/s^2."""
        return self.lift_load_n(mass_kg, accel) <= self.holding_force_n

    def seal_problem(self, spec: ObjectSpec, axis_xy, tilt_deg: float) -> str | None:
        """Why the cup cannot seal on ``spec`` with its axis at ``axis_xy`` ``(2,)`` (m,
        object frame) and the top tilted ``tilt_deg`` from it; ``None`` when it seals."""
        if tilt_deg > self.tilt_tolerance_deg:
            return (f"the top is tilted {tilt_deg:.1f} deg from the cup "
                    f"(tolerance {self.tilt_tolerance_deg:g} deg)")
        lip = shapely.Point(float(axis_xy[0]), float(axis_xy[1])).buffer(
            self.cup_diameter_m / 2 + self.seal_margin_m, quad_segs=16)
        if not seal_region(spec).contains(lip):
            return (f"the cup ({self.cup_diameter_m * 1000:.0f} mm) overhangs the flat top at "
                    f"({axis_xy[0] * 1000:+.0f}, {axis_xy[1] * 1000:+.0f}) mm")
        return None


def primitives_from_mass(spec: ObjectSpec, model: SuctionModel, accel: float
                         ) -> tuple[str, ...]:
    """The primitives of ``spec`` once its mass is known: ``pick_place`` dropped when the
    cup cannot lift it (``accel``: the lift's acceleration, m/s^2); unchanged without a
    mass."""
    if spec.mass is None or model.can_lift(spec.mass, accel):
        return spec.primitives
    return tuple(p for p in spec.primitives if p != "pick_place")
