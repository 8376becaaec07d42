"""Shared test fixtures: a small valid case, the paper's cases (skipped when absent); and
the lower-bound check on every plan the suite makes (``bound_check.py``)."""
from __future__ import annotations

import copy
from pathlib import Path

import pytest
from bound_check import install_bound_check

#: The paper's benchmark cases, next to the checkout (never copied into the repo).
PAPER_DIR = Path(__file__).resolve().parents[2] / "shared" / "cases" / "paper"


def small_case_dict() -> dict:
    """A valid 3-object remp-case/1 mapping: two boxes to swap past a push-only slab."""
    return copy.deepcopy({
        "format": "remp-case/1",
        "name": "small",
        "workspace": {"x": [0.0, 0.6], "y": [0.0, 0.4]},
        "objects": [
            {"name": "a", "primitives": ["pick_place"],
             "polygon": [[-0.03, -0.03], [0.03, -0.03], [0.03, 0.03], [-0.03, 0.03]],
             "start": [0.1, 0.1, 0.0], "goal": [0.3, 0.1, 0.0]},
            {"name": "b", "primitives": ["pick_place"],
             "polygon": [[-0.03, -0.03], [0.03, -0.03], [0.03, 0.03], [-0.03, 0.03]],
             "start": [0.3, 0.1, 0.0], "goal": [0.1, 0.1, 0.0]},
            {"name": "slab", "primitives": ["push"],
             "polygon": [[-0.06, -0.04], [0.06, -0.04], [0.06, 0.04], [-0.06, 0.04]],
             "height": 0.04,
             "start": [0.45, 0.3, 0.0], "goal": [0.2, 0.3, 0.5]},
        ],
    })


@pytest.fixture
def case_dict() -> dict:
    return small_case_dict()


@pytest.fixture
def small_case():
    from planning.case_io import case_from_dict
    return case_from_dict(small_case_dict(), "small.yaml")


@pytest.fixture(scope="session")
def paper_dir() -> Path:
    if not PAPER_DIR.is_dir() or not any(PAPER_DIR.glob("*.txt")):
        pytest.skip("the paper's cases (../shared/cases/paper) are not present")
    return PAPER_DIR


# every plan a test makes is checked against the sound lower bound (bound_check.py)
install_bound_check()
