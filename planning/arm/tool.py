"""The suction tool as configured (the configuration's ``tool`` section): where its TCP
(the cup tip) sits on the flange and what it weighs, and the clearances every suction
point keeps from an outline, derived from the cup.

Frames: the flange frame is DH frame 6 (z along the tool axis, away from the wrist); the
TCP pose is given in it as a translation (m) and roll-pitch-yaw angles (degrees, ``R =
Rz(yaw) Ry(pitch) Rx(roll)``, as URScript's ``rpy2rotvec``). The default is the nominal
tool of :mod:`planning.arm.mounts`: the cup tip ``TOOL_LENGTH`` = 0.10 m along flange z,
not turned. The payload's centre of gravity is in the flange frame too (m), as URScript's
``set_payload`` / ``set_target_payload`` take it. Masses in kilograms.

This lives in ``planning`` because planning (the reach and time models), perception (the
suction-point clearance) and the robot backends (the programs, the envelope, the
simulator's cup link) all need it, and planning imports none of the others.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from planning.arm.mounts import CUP_RADIUS, TOOL_LENGTH
from planning.errors import SettingError

#: The default cup (the configuration's ``suction.cup_diameter_m`` and
#: ``suction.seal_margin_m``; :class:`robot.suction_model.SuctionModel` takes its
#: defaults from here).
DEFAULT_CUP_DIAMETER_M = 2 * CUP_RADIUS
DEFAULT_SEAL_MARGIN_M = 0.001
#: What perception's suction point keeps beyond the cup's reach (m): where it puts an
#: outline is uncertain by about this much (:mod:`perception.shape_model`).
PERCEPTION_SPARE_M = 0.004
#: What the case generator's suction point keeps beyond the cup's reach (m)
#: (:mod:`planning.generator.shapes`).
GENERATOR_SPARE_M = 0.002
#: Largest TCP offset and centre-of-gravity offset (m) from the flange accepted.
MAX_OFFSET_M = 0.5
#: Largest tilt (degrees) of the cup's axis from the flange's z axis: beyond it the cup
#: would point back past the flange's plane.
MAX_TILT_DEG = 80.0
#: Largest tool mass (kg): the UR5e's rated payload.
MAX_PAYLOAD_KG = 5.0


def suction_clearance(cup_diameter_m: float = DEFAULT_CUP_DIAMETER_M,
                      seal_margin_m: float = DEFAULT_SEAL_MARGIN_M,
                      spare_m: float = 0.0) -> float:
    """Distance (m) a suction point keeps from an object's outline so that the cup's lip
    lies ``seal_margin_m`` inside it: the cup's radius, the margin and ``spare_m``."""
    return round(cup_diameter_m / 2.0 + seal_margin_m + spare_m, 9)  # no float noise


@dataclass(frozen=True)
class Payload:
    """What ``set_payload`` / ``set_target_payload`` tell the controller.

    Attributes:
        mass_kg: the mass on the flange (kg): the tool, plus a held object.
        cog_m: ``(x, y, z)`` its centre of gravity in the flange frame (m).
    """

    mass_kg: float
    cog_m: tuple[float, float, float]


@dataclass(frozen=True)
class Tool:
    """The suction tool on the flange (the configuration's ``tool`` section).

    Attributes:
        tcp_xyz_m: ``(x, y, z)`` of the cup tip (the TCP) in the flange frame (m); z > 0
            (the tip lies beyond the flange along the tool axis).
        tcp_rpy_deg: ``(roll, pitch, yaw)`` of the TCP frame in the flange frame
            (degrees, ``Rz(yaw) Ry(pitch) Rx(roll)``); its z axis is the cup's axis,
            tilted less than ``MAX_TILT_DEG`` from the flange's.
        mass_kg: the tool's mass (kg, 0 to ``MAX_PAYLOAD_KG``); 0: not configured, no
            payload is sent and the controller keeps the installation's payload.
        cog_m: ``(x, y, z)`` the tool's centre of gravity in the flange frame (m).
    """

    tcp_xyz_m: tuple[float, float, float] = (0.0, 0.0, TOOL_LENGTH)
    tcp_rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mass_kg: float = 0.0
    cog_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("tcp_xyz_m", "tcp_rpy_deg", "cog_m"):
            value = getattr(self, name)
            if len(value) != 3 or not all(math.isfinite(float(v)) for v in value):
                raise SettingError(name, f"expected 3 finite numbers, got {list(value)}")
            object.__setattr__(self, name, tuple(float(v) for v in value))
        for name in ("tcp_xyz_m", "cog_m"):
            norm = float(np.linalg.norm(getattr(self, name)))
            if norm > MAX_OFFSET_M:
                raise SettingError(name, f"{norm:.3f} m from the flange is more than "
                                         f"{MAX_OFFSET_M} m")
        if not self.tcp_xyz_m[2] > 0.0:
            raise SettingError("tcp_xyz_m", f"the cup tip must lie beyond the flange (z > 0), "
                                            f"got z {self.tcp_xyz_m[2]!r} m")
        tilt = self.tilt_deg
        if not tilt < MAX_TILT_DEG:
            raise SettingError("tcp_rpy_deg", f"the cup's axis is tilted {tilt:.1f} degrees "
                                              f"from the flange's z axis (at most "
                                              f"{MAX_TILT_DEG:g})")
        if not (math.isfinite(self.mass_kg) and 0.0 <= self.mass_kg <= MAX_PAYLOAD_KG):
            raise SettingError("mass_kg", f"expected 0 to {MAX_PAYLOAD_KG} kg (the UR5e's "
                                          f"rated payload), got {self.mass_kg!r}")

    @property
    def tilt_deg(self) -> float:
        """Angle (degrees) between the cup's axis (the TCP's z axis) and the flange's."""
        return float(np.degrees(np.arccos(np.clip(self.T_flange_tcp()[2, 2], -1.0, 1.0))))

    @property
    def length(self) -> float:
        """The TCP's distance (m) along the flange z axis (the tool length the reach and
        time models use)."""
        return self.tcp_xyz_m[2]

    def T_flange_tcp(self) -> np.ndarray:
        """``(4, 4)`` the cup tip (TCP) in the flange frame (m)."""
        T = np.eye(4)
        roll, pitch, yaw = np.radians(self.tcp_rpy_deg)
        T[:3, :3] = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix()
        T[:3, 3] = self.tcp_xyz_m
        return T

    @property
    def sends_payload(self) -> bool:
        """Whether programs set the payload (a tool mass is configured)."""
        return self.mass_kg > 0.0

    def payload(self, held_mass_kg: float | None = None) -> Payload:
        """The payload while holding an object of ``held_mass_kg`` (kg; ``None`` or 0:
        nothing held, or a held object of unknown mass): the tool's mass plus the
        object's, the centre of gravity their mass-weighted mean with the object's taken
        at the cup tip (it hangs below it: the real one lies a little lower along the
        cup's axis, which changes the moment the controller expects by its mass times
        half its height)."""
        tool_cog = np.asarray(self.cog_m)
        if not held_mass_kg:
            return Payload(self.mass_kg, tuple(float(v) for v in tool_cog))
        total = self.mass_kg + float(held_mass_kg)
        cog = (self.mass_kg * tool_cog + float(held_mass_kg) * np.asarray(self.tcp_xyz_m)) / total
        return Payload(total, tuple(float(v) for v in cog))


#: The nominal tool (today's fixed 0.10 m TCP straight down, no payload sent).
DEFAULT_TOOL = Tool()
