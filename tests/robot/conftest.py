"""Fixtures of the simulator tests: a connected SimRobot on the packaged demo case."""
from __future__ import annotations

import pytest

pytest.importorskip("pybullet")


@pytest.fixture
def demo_case():
    from planning.case_io import resolve_case
    return resolve_case("demo")


@pytest.fixture
def demo_robot(demo_case):
    from robot.sim.backend import SimRobot
    robot = SimRobot(demo_case)
    robot.connect()
    yield robot
    robot.close()
