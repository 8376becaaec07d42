"""Backend registry: ``--robot NAME`` -> a :class:`robot.interface.Robot`, imported lazily."""
from __future__ import annotations

import importlib
from typing import Any

from planning.errors import BadInputError
from robot.interface import GroundTruth

#: backend name -> "module:factory"; the factory takes ``(case, **options)``.
BACKENDS: dict[str, str] = {
    "sim": "robot.sim.backend:SimRobot",
    "ur5e": "robot.ur.backend:create",
    "ur5e-loopback": "robot.ur.loopback_world:create",
}


def available() -> list[str]:
    """Names accepted by ``--robot``."""
    return sorted(BACKENDS)


def create_robot(name: str, case: Any, **options: Any):
    """Build the backend ``name`` for ``case`` (a :class:`planning.case.Case`).

    Options are backend-specific (``sim``: ``gui``, ``seed``, ``config``, ``start``;
    ``ur5e``: ``config`` for its ``ur5e`` settings).
    Raises :class:`BadInputError` naming ``--robot`` for an unknown backend.
    """
    if name not in BACKENDS:
        raise BadInputError(f"unknown robot {name!r}; choose one of {', '.join(available())}",
                            source="--robot")
    module_name, factory = BACKENDS[name].split(":")
    module = importlib.import_module(module_name)
    return getattr(module, factory)(case, **options)


def injectable_kinds(name: str) -> tuple[str, ...]:
    """The fault kinds backend ``name`` can inject (its module's ``INJECTABLE``; none for
    a real cell). Raises :class:`BadInputError` for an unknown backend."""
    if name not in BACKENDS:
        raise BadInputError(f"unknown robot {name!r}; choose one of {', '.join(available())}",
                            source="--robot")
    module = importlib.import_module(BACKENDS[name].split(":")[0])
    return tuple(getattr(module, "INJECTABLE", ()))


def capture_arrangement(name: str, case: Any, poses, **options: Any):
    """One RGB-D frame of ``case``'s objects placed at ``poses`` ``(n, 3)`` (backends that
    can place objects, e.g. ``sim``), and the backend's true poses when it has them.

    Returns ``(frame, true_poses or None)``; the backend is closed again.
    """

    robot = create_robot(name, case, start=poses, **options)
    try:
        robot.connect()
        frame = robot.capture()
        truth = robot.true_poses() if isinstance(robot, GroundTruth) else None
    finally:
        robot.close()
    return frame, truth
