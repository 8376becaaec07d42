"""Record the replay-test frames in ``tests/data/frames/`` from the PyBullet mirror.

This is a script, not a test. It builds six small cases by hand (seeded; shapes from
:mod:`planning.generator.shapes`), places each in :class:`robot.sim.backend.SimRobot` at its start
arrangement, takes one frame from the observe pose with ``SimRobot.capture()`` (848x480
D455-like RGB-D, camera 0.58 m above the workspace centre looking down) and saves, per
frame directory ``tests/data/frames/<name>/``:

- ``color.png``, ``depth.png`` (16-bit, millimetres), ``frame.json`` (``remp-frame/1``
  sidecar, see :mod:`perception.frame_io`) with a ``ground_truth`` block: the object names
  and their true poses from ``SimRobot.true_poses()`` after the arm moved to observe;
- ``case.yaml``: the case shown (``planning.case_io.save_case``); goal = start.

Frames: ``touching`` (objects in contact: split by colour and by a height step),
``nonconvex`` (L, T and star shapes), ``rotated`` (rectangles, a square and a convex
shape at awkward yaws), ``border`` (objects against every workspace edge and a corner),
``push_only`` (a large push-only slab with small objects around and against it),
``twins`` (identical uncoloured copies declared ``symmetry: 1``: identity and the
180-degree yaw ambiguity are resolved by the reference, here the case's start).

A start/goal pair for the image-defined task (``remp-app cases from-frames``) goes to
``tests/data/frame_pairs/rearrange/{start,goal}/`` with the true case (``case.yaml``,
start and goal differ) beside them: five objects (a push-only slab, a round one, a bar,
an L and a square), each moved and turned.

Usage (from the repository root)::

    python tests/perception/record_frames.py [--out tests/data/frames] [--only NAME ...]
"""
from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from perception.frame_io import GroundTruth, save_frame
from planning.case import PAPER_WORKSPACE, PICK_PLACE, PUSH, Case, ObjectSpec, Workspace
from planning.case_io import load_case, save_case
from planning.generator.shapes import centre_on_suction_point, sample_footprint

WS = Workspace(*PAPER_WORKSPACE)
GAP = 0.0005          # m between "touching" objects (the case loader rejects overlaps)
SEED = 20261214


def rect(w: float, d: float) -> np.ndarray:
    return np.array([[-w / 2, -d / 2], [w / 2, -d / 2], [w / 2, d / 2], [-w / 2, d / 2]])


def obj(name, polygon, height, color, symmetry=1, push_only=False) -> ObjectSpec:
    prims = (PUSH,) if push_only else (PICK_PLACE, PUSH)
    return ObjectSpec(name=name, primitives=prims, polygon=np.asarray(polygon, dtype=float),
                      height=height, symmetry=symmetry, color=color)


def placed(spec: ObjectSpec, pose) -> np.ndarray:
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return spec.polygon @ np.array([[c, s], [-s, c]]) + np.asarray(pose[:2])


def right_of(a: ObjectSpec, pa, b: ObjectSpec, yaw_b: float, y: float) -> list[float]:
    """Pose of ``b`` at yaw ``yaw_b`` whose leftmost point sits GAP right of ``a``'s rightmost
    point, at row ``y`` (axis-aligned contact for rectangles)."""
    xa = placed(a, pa)[:, 0].max()
    vb = placed(b, [0.0, 0.0, yaw_b])
    return [xa + GAP - vb[:, 0].min(), y - 0.0, yaw_b]


def against(spec: ObjectSpec, yaw: float, side: str, along: float) -> list[float]:
    """Pose that puts ``spec`` 1 mm inside workspace edge ``side`` (x0, x1, y0, y1)."""
    v = placed(spec, [0.0, 0.0, yaw])
    inset = 0.001
    if side == "x0":
        return [WS.x_min + inset - v[:, 0].min(), along, yaw]
    if side == "x1":
        return [WS.x_max - inset - v[:, 0].max(), along, yaw]
    if side == "y0":
        return [along, WS.y_min + inset - v[:, 1].min(), yaw]
    return [along, WS.y_max - inset - v[:, 1].max(), yaw]


def make_case(name: str, objects: list[ObjectSpec], poses: list) -> Case:
    start = np.array(poses, dtype=float)
    return Case(name=f"frame_{name}", workspace=WS, objects=tuple(objects), start=start,
                goal=start.copy(), meta={"made_by": "tests/perception/record_frames.py"})


def case_touching() -> Case:
    a = obj("red_box", rect(0.10, 0.06), 0.05, (0.85, 0.2, 0.2), 2)
    b = obj("blue_box", rect(0.08, 0.08), 0.05, (0.2, 0.3, 0.85), 4)
    c = obj("orange_slab", rect(0.14, 0.09), 0.03, (0.9, 0.55, 0.15), 2, push_only=True)
    d = obj("orange_tower", rect(0.06, 0.05), 0.08, (0.92, 0.6, 0.2), 2)
    e = obj("green_hex", [[0.04 * np.cos(t), 0.04 * np.sin(t)]
                          for t in np.linspace(0, 2 * np.pi, 6, endpoint=False)],
            0.06, (0.25, 0.75, 0.3), 6)
    pa = [-0.20, -0.40, 0.0]
    pb = right_of(a, pa, b, 0.0, -0.40)
    pc = [-0.05, -0.62, 0.0]
    pd = right_of(c, pc, d, 0.0, -0.62)
    # Hexagon (yawed) touching the blue box from below (-y side) with a corner.
    pe = [pb[0], pb[1] - 0.04 - 0.04 - GAP, np.pi / 2]
    return make_case("touching", [a, b, c, d, e], [pa, pb, pc, pd, pe])


def case_nonconvex(rng: np.random.Generator) -> Case:
    l1 = obj("L_big", sample_footprint(rng, "L", 0.16), 0.05, (0.8, 0.3, 0.6))
    t1 = obj("T_shape", sample_footprint(rng, "T", 0.15), 0.045, (0.3, 0.6, 0.85))
    s1 = obj("star", sample_footprint(rng, "star", 0.14), 0.04, (0.9, 0.8, 0.2))
    l2 = obj("L_small", sample_footprint(rng, "L", 0.11), 0.06, (0.35, 0.8, 0.45))
    return make_case("nonconvex", [l1, t1, s1, l2],
                     [[-0.22, -0.38, 2.6], [0.05, -0.42, -0.9], [0.25, -0.62, 1.7],
                      [-0.12, -0.63, -2.2]])


def case_rotated(rng: np.random.Generator) -> Case:
    r1 = obj("rect_a", rect(0.12, 0.05), 0.05, (0.85, 0.25, 0.25), 2)
    r2 = obj("rect_b", rect(0.09, 0.04), 0.07, (0.25, 0.35, 0.9), 2)
    r3 = obj("rect_c", rect(0.15, 0.07), 0.035, (0.3, 0.8, 0.35), 2)
    sq = obj("square", rect(0.07, 0.07), 0.06, (0.9, 0.75, 0.2), 4)
    cv = obj("convex", sample_footprint(rng, "convex", 0.13), 0.045, (0.7, 0.35, 0.85), 1)
    return make_case("rotated", [r1, r2, r3, sq, cv],
                     [[-0.22, -0.40, 0.7854], [0.00, -0.37, -1.31], [0.25, -0.45, 2.93],
                      [-0.15, -0.63, 0.52], [0.12, -0.62, -2.45]])


def case_border(rng: np.random.Generator) -> Case:
    a = obj("west", rect(0.10, 0.06), 0.05, (0.85, 0.25, 0.25), 2)
    b = obj("east", sample_footprint(rng, "ellipse", 0.12), 0.06, (0.25, 0.35, 0.9), 2)
    c = obj("south", rect(0.13, 0.05), 0.04, (0.3, 0.8, 0.35), 2)
    d = obj("north", sample_footprint(rng, "convex", 0.12), 0.05, (0.9, 0.75, 0.2), 1)
    e = obj("corner", rect(0.07, 0.07), 0.065, (0.7, 0.35, 0.85), 4)
    pe = against(e, 0.3, "x1", 0.0)
    pe[1] = against(e, 0.3, "y1", 0.0)[1]
    return make_case("border", [a, b, c, d, e],
                     [against(a, 0.4, "x0", -0.50), against(b, -0.6, "x1", -0.60),
                      against(c, 0.1, "y0", -0.05), against(d, 2.0, "y1", -0.12), pe])


def case_push_only(rng: np.random.Generator) -> Case:
    slab = obj("slab", centre_on_suction_point(rect(0.26, 0.16)), 0.08, (0.55, 0.45, 0.35), 2,
               push_only=True)
    a = obj("cube", rect(0.06, 0.06), 0.05, (0.85, 0.25, 0.25), 4)
    b = obj("bar", rect(0.11, 0.035), 0.04, (0.25, 0.35, 0.9), 2)
    c = obj("blob", sample_footprint(rng, "convex", 0.09), 0.055, (0.3, 0.8, 0.35), 1)
    ps = [0.02, -0.50, 0.35]
    # The cube against the slab's +x face (along the slab's own axis).
    R = np.array([[np.cos(ps[2]), -np.sin(ps[2])], [np.sin(ps[2]), np.cos(ps[2])]])
    pa = [*(np.asarray(ps[:2]) + R @ [0.13 + 0.03 + GAP, 0.0]), ps[2]]
    return make_case("push_only", [slab, a, b, c],
                     [ps, pa, [-0.25, -0.35, -0.4], [-0.22, -0.66, 1.1]])


def case_twins() -> Case:
    """Identical uncoloured copies, declared without symmetry although their shapes have
    it: only the reference (the case's start) tells which copy is which and which of the
    two look-alike yaws is meant."""
    box = rect(0.10, 0.05)
    objs = [obj(f"twin{i}", box, 0.05, None, 1) for i in range(3)]
    objs.append(obj("twin_slab", rect(0.16, 0.10), 0.04, None, 1, push_only=True))
    return make_case("twins", objs, [[-0.2, -0.4, 2.8], [0.1, -0.45, -0.4],
                                     [-0.05, -0.65, -2.9], [0.25, -0.62, 1.9]])


def case_rearrange() -> Case:
    """Five objects, each moved and turned between start and goal (a frame pair)."""
    disc = [[0.04 * np.cos(t), 0.04 * np.sin(t)] for t in np.linspace(0, 2 * np.pi, 24,
                                                                       endpoint=False)]
    L = [[-0.03, -0.05], [0.05, -0.05], [0.05, -0.02], [0.0, -0.02], [0.0, 0.06],
         [-0.03, 0.06]]
    objs = [obj("slab", rect(0.20, 0.12), 0.06, (0.55, 0.45, 0.35), 2, push_only=True),
            obj("disc", disc, 0.07, (0.9, 0.75, 0.2), 24),
            obj("bar", rect(0.12, 0.04), 0.04, (0.25, 0.35, 0.9), 2),
            obj("ell", centre_on_suction_point(np.array(L, dtype=float)), 0.05,
                (0.3, 0.8, 0.35), 1),
            obj("square", rect(0.07, 0.07), 0.05, (0.85, 0.25, 0.25), 4)]
    start = np.array([[-0.20, -0.45, 0.2], [0.05, -0.40, 0.0], [0.25, -0.38, 0.4],
                      [0.22, -0.62, -1.0], [-0.05, -0.64, 0.3]])
    goal = np.array([[0.18, -0.58, -0.5], [-0.25, -0.62, 0.0], [-0.05, -0.35, -1.2],
                     [-0.22, -0.38, 2.0], [0.02, -0.55, 1.0]])
    return Case(name="rearrange", workspace=WS, objects=tuple(objs), start=start, goal=goal,
                meta={"made_by": "tests/perception/record_frames.py"})


def record_pair(case: Case, out: Path) -> Path:
    """``out/<case>/start``, ``out/<case>/goal`` frames (with ground truth) and the case."""
    from robot.registry import capture_arrangement

    directory = out / case.name
    directory.mkdir(parents=True, exist_ok=True)
    load_case(save_case(case, directory / "case.yaml"))
    for state, poses in (("start", case.start), ("goal", case.goal)):
        frame, truth = capture_arrangement("sim", case, poses)
        frame = dataclasses.replace(frame, name=f"{case.name}_{state}")
        save_frame(frame, directory / state,
                   GroundTruth(names=case.names, poses=truth, case="../case.yaml"))
    return directory


def build_cases() -> list[Case]:
    rng = np.random.default_rng(SEED)
    return [case_touching(), case_nonconvex(rng), case_rotated(rng), case_border(rng),
            case_push_only(rng), case_twins()]


def record(case: Case, out: Path) -> Path:
    from robot.registry import capture_arrangement

    directory = out / case.name.removeprefix("frame_")
    directory.mkdir(parents=True, exist_ok=True)
    case_path = save_case(case, directory / "case.yaml")
    load_case(case_path)                         # the written case passes every rule
    frame, truth = capture_arrangement("sim", case, case.start)
    frame = dataclasses.replace(frame, name=directory.name)
    save_frame(frame, directory, GroundTruth(names=case.names, poses=truth, case="case.yaml"))
    return directory


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "data" / "frames"))
    ap.add_argument("--only", nargs="*", default=None, help="frame names to record")
    ap.add_argument("--pairs-out", default=str(Path(__file__).resolve().parents[1] / "data"
                                               / "frame_pairs"))
    args = ap.parse_args(argv)
    if not args.only or "rearrange" in args.only:
        d = record_pair(case_rearrange(), Path(args.pairs_out))
        size = sum(p.stat().st_size for p in d.rglob("*") if p.is_file())
        print(f"{d}: {size / 1e3:.0f} kB")
    for case in build_cases():
        if args.only and case.name.removeprefix("frame_") not in args.only:
            continue
        d = record(case, Path(args.out))
        size = sum(p.stat().st_size for p in d.iterdir())
        print(f"{d}: {size / 1e3:.0f} kB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
