"""PNG drawings of cases and plans."""
from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest

from app.render import DPI, figure_size, render_case, render_plan
from planning.actions import Action
from planning.case_io import load_case
from planning.generator.random_cases import generate_case_with_witness


def png_size(path: Path) -> tuple[int, int]:
    """``(width, height)`` in pixels from the PNG's IHDR chunk."""
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


@pytest.fixture(scope="module")
def generated():
    return generate_case_with_witness(5, 3)


def _check_png(path: Path, case, panels: int = 2) -> None:
    assert path.is_file() and path.stat().st_size > 10_000
    w_in, h_in = figure_size(case, panels)
    width, height = png_size(path)
    assert abs(width - w_in * DPI) <= 1 and abs(height - h_in * DPI) <= 1
    assert width / height == pytest.approx(w_in / h_in, rel=0.01)


def test_render_case_writes_png(tmp_path, generated):
    case, _ = generated
    out = render_case(case, tmp_path / "sub" / "case.png", title="a title")
    _check_png(out, case)


def test_render_case_with_a_state(tmp_path, generated):
    case, witness = generated
    state = witness[0].apply(case.start)
    _check_png(render_case(case, tmp_path / "state.png", state=state), case)


def test_render_plan_writes_png(tmp_path, generated):
    case, witness = generated
    _check_png(render_plan(case, witness, tmp_path / "plan.png"), case)


def test_render_plan_with_push_polyline_and_no_actions(tmp_path, generated):
    case, _ = generated
    i = next((k for k, o in enumerate(case.objects) if o.push_only), 0)
    s = case.start[i]
    push = Action.push(i, [s, [s[0], s[1], s[2] + 0.3], s + [0.01, 0.0, 0.3]])
    _check_png(render_plan(case, [push], tmp_path / "push.png"), case)
    _check_png(render_plan(case, [], tmp_path / "empty.png"), case)


def test_render_paper_case(tmp_path):
    paper = Path(__file__).resolve().parents[2] / "shared" / "cases" / "paper" / "case_8_1.txt"
    if paper.is_file():
        case = load_case(paper)          # objects without colours: the palette is used
    else:
        case = generate_case_with_witness(4, 0)[0]
    _check_png(render_case(case, tmp_path / "paper.png"), case)
    assert np.isfinite(figure_size(case, 2)).all()
