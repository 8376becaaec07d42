"""``remp-app run --inject``: faults on demand in a simulated cell, seeded.

Two forms:

- ``KIND@N[,KIND@N...]``: the fault ``KIND`` during the N-th action attempt of the run
  (1-based; a retry after a fault is an attempt of its own);
- ``random:P``: every attempt faults with probability ``P`` (0..1), the kind drawn
  uniformly from what the backend can inject.

Kinds: ``suction_miss``, ``drop``, ``nudge`` (``sim``), ``suction_miss``, ``drop``,
``nudge``, ``protective_stop``, ``disconnect`` (``ur5e-loopback``; its ``suction_miss``
and ``drop`` are found by the vacuum input when ``ur5e.vacuum_input`` is configured, by
the next observation otherwise); what each does is the backend's ``inject``
(:mod:`robot.sim.backend`, :mod:`robot.ur.loopback_world`). The decisions are
drawn from the run's seed and the case's name (so that every case of a benchmark meets
its own faults), and each fault's own choices (which object a nudge moves, where a drop
happens) from a generator seeded by those and the attempt, so a run is reproduced by its
command line.
"""
from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

from planning.errors import BadInputError
from planning.input_numbers import is_finite

#: Every fault kind some backend can inject.
KINDS = ("suction_miss", "drop", "nudge", "protective_stop", "disconnect")
#: Salt of the injection's random streams (kept apart from the planners' seeds).
SEED_SALT = 0x1FA17


@dataclass(frozen=True)
class InjectionSpec:
    """A parsed ``--inject`` value.

    Attributes:
        text: the value as given.
        at: ``attempt (1-based) -> kind`` of the ``KIND@N`` form.
        probability: ``P`` of the ``random:P`` form, else ``None``.
    """

    text: str
    at: dict
    probability: float | None = None


def parse_inject(text: str) -> InjectionSpec:
    """Parse ``--inject``; a malformed value is a :class:`BadInputError` naming it."""
    def bad(why: str) -> BadInputError:
        return BadInputError(f"{why} in {text!r} (expected KIND@N[,KIND@N...] or random:P; "
                             f"kinds: {', '.join(KINDS)})", field="--inject")

    text = text.strip()
    if text.startswith("random:"):
        try:
            p = float(text[len("random:"):])
        except ValueError:
            raise bad("P is not a number") from None
        if not is_finite(p) or not 0.0 <= p <= 1.0:
            raise bad("P must lie in 0..1")
        return InjectionSpec(text, {}, p)
    at: dict[int, str] = {}
    for item in text.split(","):
        kind, sep, number = item.strip().partition("@")
        if not sep:
            raise bad(f"{item.strip()!r} has no @N")
        if kind not in KINDS:
            raise bad(f"unknown fault kind {kind!r}")
        if not number.isdigit() or int(number) < 1:
            raise bad(f"N of {item.strip()!r} must be an action number >= 1")
        if int(number) in at:
            raise bad(f"two faults for action {number}")
        at[int(number)] = kind
    return InjectionSpec(text, at)


def check_kinds(spec: InjectionSpec, robot_name: str, kinds: tuple[str, ...]) -> None:
    """Raise :class:`BadInputError` naming ``--inject`` when backend ``robot_name``
    (injecting ``kinds``) cannot inject what ``spec`` asks for."""
    if not kinds:
        raise BadInputError(f"robot '{robot_name}' cannot inject faults (sim and "
                            "ur5e-loopback can)", field="--inject")
    for kind in spec.at.values():
        if kind not in kinds:
            raise BadInputError(f"robot '{robot_name}' cannot inject {kind!r} (it can: "
                                f"{', '.join(kinds)})", field="--inject")


class Injector:
    """Arms the faults of an :class:`InjectionSpec` on a backend, attempt by attempt.

    Args:
        spec: the parsed ``--inject``.
        robot: a backend with the :class:`robot.interface.FaultInjection` capability.
        seed: the run's seed.
        case_name: the case's name, mixed into the seed.

    Raises:
        BadInputError: the backend injects nothing, or not a kind the spec names.
    """

    def __init__(self, spec: InjectionSpec, robot, seed: int, case_name: str = ""):
        kinds = tuple(getattr(robot, "injectable", ()) or ())
        check_kinds(spec, robot.name, kinds)
        self.spec, self.robot, self.kinds = spec, robot, kinds
        self._seed = [int(seed), SEED_SALT, zlib.crc32(case_name.encode())]
        self._decide = np.random.default_rng(self._seed)

    def arm(self, attempt: int) -> str | None:
        """Decide the fault of attempt ``attempt`` (1-based) and arm it on the robot;
        the kind, or ``None``."""
        if self.spec.probability is not None:
            faults = self._decide.random() < self.spec.probability
            pick = int(self._decide.integers(len(self.kinds)))
            kind = self.kinds[pick] if faults else None
        else:
            kind = self.spec.at.get(int(attempt))
        if kind is not None:
            self.robot.inject(kind, np.random.default_rng([*self._seed, int(attempt)]))
        return kind
