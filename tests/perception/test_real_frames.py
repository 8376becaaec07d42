"""The default segmenter on real RGB-D frames of household objects (``../shared/real-frames``).

The frames come from a RealSense-class camera held obliquely over a table, without a
camera pose: the table plane defines the frame. What a user expects (the frames'
README): one footprint per object on the table top, bowls whole, occlusion shadows
unknown, nothing beyond the table. The hand counts are the README's.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from perception.frame_io import load_frame
from perception.pipeline import perceive
from perception.table_frame import TABLE_PLANE

REAL_DIR = Path(__file__).resolve().parents[3] / "shared" / "real-frames" / "uoc"
#: Hand counts of separate footprints on the table top (real-frames/README.md).
HAND_COUNTS = {"000000": 10, "000001": 10, "000002": 7}
#: The table top is z = 0 of the table frame: the median |z| of its points (m); a real
#: wooden table and the sensor's noise at about 1 m spread them by a few millimetres.
TABLE_FLATNESS = 0.003


@pytest.fixture(scope="module")
def real_dir() -> Path:
    if not all((REAL_DIR / f"{name}-depth.png").is_file() for name in HAND_COUNTS):
        pytest.skip("the real frames (../shared/real-frames/uoc) are not present")
    return REAL_DIR


@pytest.mark.parametrize("name", sorted(HAND_COUNTS))
def test_hand_count(real_dir, name):
    frame = load_frame(real_dir / name)
    assert frame.T_base_camera is None
    result = perceive(frame)
    assert result.reference_frame == TABLE_PLANE
    assert len(result.objects) == HAND_COUNTS[name], [o.name for o in result.objects]
    table = result.view.table
    for o in result.objects:
        assert table.inside_fraction(o.pose[None, :2]) == 1.0      # on the table
        assert 0.01 < o.height < 0.30
    doc = result.to_dict()
    assert doc["reference_frame"] == TABLE_PLANE and len(doc["T_frame_camera"]) == 4


def test_table_frame_puts_the_table_at_z0(real_dir):
    view = perceive(load_frame(real_dir / "000000")).view
    z = view.points[view.table.pixels][:, 2]
    assert np.median(np.abs(z)) < TABLE_FLATNESS
    # the camera is above the table, looking down at it
    T = view.T_frame_camera
    assert T[2, 3] > 0.3 and T[2, 2] < 0


def test_nothing_beyond_the_table(real_dir):
    """000001 has people's legs beyond the table's far edge: no object out there."""
    result = perceive(load_frame(real_dir / "000001"))
    far_edge = result.view.table.bounds[3]
    assert all(o.pose[1] < far_edge for o in result.objects)
    assert len(result.objects) == HAND_COUNTS["000001"]


def test_perceive_command_on_a_dataset_frame(real_dir, tmp_path, capsys):
    import json

    from app.cli import main
    out = tmp_path / "scene.json"
    assert main(["perceive", str(real_dir / "000002"), "--json", str(out),
                 "--out", str(tmp_path / "o.png")]) == 0
    doc = json.loads(out.read_text())
    assert doc["reference_frame"] == TABLE_PLANE and len(doc["objects"]) == HAND_COUNTS["000002"]
    assert "table frame" in capsys.readouterr().out
