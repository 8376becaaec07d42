"""Accuracy of the eye-in-hand calibration against the number of views and the noise.

For each setting and seed: camera poses from :func:`calibration.poses.camera_poses` around
a ChArUco board on the table, the flange poses that put the simulator's nominal camera
mount there, and either exact board images (``--source images``: OpenCV detection and PnP
on :func:`calibration.charuco.render_view` renders) or the exact target poses perturbed
by Gaussian noise (``--source noise``). Prints, per setting, the median and worst error
of the solved mount (mm, degrees) and the median ground-truth-free spread (mm).

    python benchmarks/hand_eye_accuracy.py --views 4,8,15 --seeds 20
"""
from __future__ import annotations

import argparse

import numpy as np

from calibration.charuco import CharucoTarget, TargetView, detect_target, render_view
from calibration.hand_eye import CalibrationError, perturb, pose_error, solve_hand_eye
from calibration.poses import board_on_table, camera_poses, synthetic_views
from perception.frame import D455_848x480
from planning.arm.mounts import T_flange_camera

BOARD_CENTRE = (0.0, -0.45)


def one_run(views: int, seed: int, source: str, sigma_mm: float, sigma_deg: float):
    board = CharucoTarget()
    T_bt = board_on_table(board.size_m, BOARD_CENTRE)
    rng = np.random.default_rng(seed)
    cams = camera_poses(np.array([*BOARD_CENTRE, 0.0]), rng, views)
    X = T_flange_camera()
    G, C = synthetic_views(cams, X, T_bt)
    if source == "images":
        seen = [detect_target(render_view(board, c, D455_848x480), D455_848x480, board) for c in C]
    else:
        seen = [TargetView(perturb(c, rng, sigma_mm, sigma_deg), 24, 0.3) for c in C]
    result = solve_hand_eye(G, seen)
    return (*pose_error(result.T_flange_camera, X), result.spread_mm)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--views", default="4,8,15", help="comma-separated view counts")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--source", choices=("images", "noise"), default="images")
    ap.add_argument("--sigma-mm", type=float, default=1.0)
    ap.add_argument("--sigma-deg", type=float, default=0.3)
    args = ap.parse_args()
    print("| views | source | error mm median / worst | error deg median / worst | spread mm median | failed |")
    print("|---|---|---|---|---|---|")
    for n in (int(v) for v in args.views.split(",")):
        rows, failed = [], 0
        for seed in range(args.seeds):
            try:
                rows.append(one_run(n, seed, args.source, args.sigma_mm, args.sigma_deg))
            except CalibrationError:
                failed += 1
        a = np.array(rows) if rows else np.zeros((0, 3))
        label = args.source if args.source == "images" else \
            f"noise {args.sigma_mm} mm / {args.sigma_deg} deg"
        if len(a):
            print(f"| {n} | {label} | {np.median(a[:, 0]):.2f} / {a[:, 0].max():.2f} | "
                  f"{np.median(a[:, 1]):.3f} / {a[:, 1].max():.3f} | {np.median(a[:, 2]):.2f} | "
                  f"{failed} |")
        else:
            print(f"| {n} | {label} | - | - | - | {failed} |")


if __name__ == "__main__":
    main()
