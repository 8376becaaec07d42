"""Does ``remp-app calibrate --robot ur5e-loopback`` find a camera mount it was not told?

For each seed: two calibrations through the command line, one with the loopback world's
camera on the nominal mount and one with ``loopback.camera_mount_offset`` (default: the
issue's 4, -3, 5 mm and 0.8, -0.6, 1.0 degrees); prints, per seed, each calibration's
error against its true mount and against the nominal mount, the board spread, the views
used, and the offset recovered by the pair (``inv(T_zero) @ T_offset`` against the
configured offset), in mm and degrees.

    python benchmarks/calibration_offset.py --seeds 0,1,2 --views 15 --camera ideal
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

from calibration.hand_eye import pose_error
from robot.ur.loopback import LoopbackSettings

OFFSET = {"xyz_m": [0.004, -0.003, 0.005], "rpy_deg": [0.8, -0.6, 1.0]}


def calibrate(work: Path, name: str, seed: int, views: int, camera: str, loopback: dict) -> dict:
    """One ``calibrate --robot ur5e-loopback`` run; the document it wrote."""
    config = work / f"{name}.yaml"
    config.write_text(yaml.safe_dump({"loopback": loopback, "sim_camera": {"model": camera}}))
    out = work / f"{name}-{seed}.yaml"
    subprocess.run([sys.executable, "-m", "app.cli", "calibrate", "--robot", "ur5e-loopback",
                    "--yes", "--views", str(views), "--seed", str(seed), "--config", str(config),
                    "--out", str(out)], check=True, capture_output=True)
    return yaml.safe_load(out.read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--views", type=int, default=15)
    parser.add_argument("--camera", default="ideal", help="sim_camera.model (ideal or d455)")
    args = parser.parse_args()
    T_offset = LoopbackSettings(camera_mount_offset=OFFSET).T_camera_offset()
    print("| seed | zero offset: vs true mm / deg | offset: vs true mm / deg | offset: vs "
          "nominal mm / deg | spread mm (zero, offset) | views used | recovered offset error "
          "mm / deg |")
    print("|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for seed in (int(s) for s in args.seeds.split(",")):
            zero = calibrate(work, "zero", seed, args.views, args.camera, {})
            off = calibrate(work, "offset", seed, args.views, args.camera,
                            {"camera_mount_offset": OFFSET})
            T_zero, T_off = (np.array(d["T_flange_camera"]) for d in (zero, off))
            mm, deg = pose_error(np.linalg.inv(T_zero) @ T_off, T_offset)
            z, o, n = zero["error_vs_true_mount"], off["error_vs_true_mount"], \
                off["error_vs_nominal_mount"]
            print(f"| {seed} | {z['mm']:.2f} / {z['deg']:.3f} | {o['mm']:.2f} / {o['deg']:.3f} | "
                  f"{n['mm']:.2f} / {n['deg']:.3f} | {zero['board_spread']['mm']:.2f}, "
                  f"{off['board_spread']['mm']:.2f} | {len(zero['views']['used'])}, "
                  f"{len(off['views']['used'])} of {args.views} | {mm:.2f} / {deg:.3f} |")


if __name__ == "__main__":
    main()
