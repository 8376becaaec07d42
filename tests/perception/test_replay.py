"""Replay: perception on the recorded sim frames in ``tests/data/frames`` (see
``record_frames.py``) finds every object, with the right name, within named tolerances."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from perception.depth_noise import add_depth_noise
from perception.frame_io import load_frame, load_ground_truth
from perception.pipeline import perceive, poses_for_case
from perception.pose_fit import equivalent_pose
from planning.case import yaw_error
from planning.case_io import load_case

FRAMES_DIR = Path(__file__).resolve().parents[1] / "data" / "frames"
FRAMES = sorted(p.name for p in FRAMES_DIR.iterdir() if (p / "frame.json").is_file())

#: Clean recorded frames: position error per axis (m) and yaw error modulo symmetry (deg).
CLEAN_POS_TOL = 0.004
CLEAN_YAW_TOL_DEG = 3.0
#: With seeded depth noise and missing pixels (NOISE_*).
NOISY_POS_TOL = 0.006
NOISY_YAW_TOL_DEG = 5.0
NOISE_SIGMA = 0.0015     # m, Gaussian depth noise
NOISE_DROP = 0.05        # fraction of pixels without depth
#: Share of depth-edge pixels turned into mixed ("flying") returns in the flying test.
FLYING_FRACTION = 0.35
#: Heights are only used for matching; the sim's objects read about 1 mm tall.
HEIGHT_TOL = 0.004


def test_frames_are_recorded():
    assert set(FRAMES) >= {"touching", "nonconvex", "rotated", "border", "push_only", "twins"}
    for name in FRAMES:
        size = sum(p.stat().st_size for p in (FRAMES_DIR / name).iterdir())
        assert size <= 1_000_000


def _load(name):
    d = FRAMES_DIR / name
    gt = load_ground_truth(d)
    case = load_case(gt.case)
    assert gt.names == case.names
    return load_frame(d), case, gt


def errors(state, case, truth):
    """Per-object ``(max |dx|, |dy| in m, yaw error in degrees modulo symmetry)``."""
    out = []
    for j, obj in enumerate(case.objects):
        same = equivalent_pose(state[j], obj.polygon, obj.symmetry, truth[j, 2])
        out.append((float(np.max(np.abs(same[:2] - truth[j, :2]))),
                    float(np.degrees(yaw_error(state[j, 2], truth[j, 2], obj.symmetry)))))
    return out


def _check(frame, case, gt, pos_tol, yaw_tol):
    res = perceive(frame, case)
    assert [o.name for o in res.objects] == list(case.names)
    assert res.complete
    state = poses_for_case(res, case)
    for obj, (dp, dyaw), ob in zip(case.objects, errors(state, case, gt.poses), res.objects):
        assert dp <= pos_tol, f"{obj.name}: {dp * 1000:.1f} mm"
        assert dyaw <= yaw_tol, f"{obj.name}: {dyaw:.1f} deg"
        assert abs(ob.height - obj.height) <= HEIGHT_TOL, obj.name
    return res


@pytest.mark.parametrize("name", FRAMES)
def test_clean_frame(name):
    frame, case, gt = _load(name)
    res = _check(frame, case, gt, CLEAN_POS_TOL, CLEAN_YAW_TOL_DEG)
    assert all(o.score > 0.85 for o in res.objects)


@pytest.mark.parametrize("name", FRAMES)
def test_noisy_frame(name):
    frame, case, gt = _load(name)
    seed = FRAMES.index(name) + 100
    noisy = add_depth_noise(frame, seed=seed, sigma=NOISE_SIGMA, drop=NOISE_DROP)
    _check(noisy, case, gt, NOISY_POS_TOL, NOISY_YAW_TOL_DEG)


@pytest.mark.parametrize("name", FRAMES)
def test_flying_pixels_and_noise(name):
    from perception.depth_noise import add_flying_pixels
    frame, case, gt = _load(name)
    seed = FRAMES.index(name) + 200
    bad = add_depth_noise(add_flying_pixels(frame, seed=seed, fraction=FLYING_FRACTION), seed=seed,
                          sigma=NOISE_SIGMA, drop=NOISE_DROP)
    _check(bad, case, gt, NOISY_POS_TOL, NOISY_YAW_TOL_DEG)
