"""Outline noise of built shapes: traced and regularized outlines against the true footprints.

Usage::

    python benchmarks/outline_noise.py [CASES_OR_DIRS_OR_NAMES...] [--generate N COUNT SEED]
        [--families rect,L] [--out FILE.csv]

For each case the simulator renders the start arrangement (``--camera``: the D455 noise model,
seeded, the default of ``remp-app run``; or the ideal camera), the
footprint segmenter finds the masks without the case, and every mask's outline is traced
(:func:`perception.shape_model.outline`) and regularized
(:func:`perception.outline_fit.regularize`). Each outline is paired with the true object
whose placed footprint it overlaps most and compared with it: RMS and maximum boundary
distance (mm, :func:`perception.outline_fit.boundary_distances`), IoU, and the symmetry
decided (plain 0.95 threshold on the traced outline, and with the margin) against the true
outline's half-turn self-overlap. Prints the distribution; the noise constants of
:mod:`perception.outline_fit` are its 90th percentiles, rounded up.
"""
from __future__ import annotations

import argparse
import csv

import numpy as np
from shapely.geometry import Polygon

from app.bench.jobs import collect_cases
from perception.outline_fit import (FIT_SHARE, boundary_distances, decide_symmetry, fit_circle,
                                    fit_rectangle, regularize, self_overlap)
from perception.pipeline import perceive
from perception.shape_model import SYMMETRY_ORDERS, outline, symmetry_order
from planning.generator.random_cases import GeneratorParams, case_seed, generate_case
from planning.generator.shapes import FAMILIES
from planning.geometry import transform_vertices
from robot.registry import capture_arrangement
from robot.sim.depth_camera_noise import DepthCameraNoise

FIELDS = ["case", "object", "true_half_iou", "true_symmetry", "true_vertices",
          "traced_vertices", "traced_rms_mm",
          "traced_max_mm", "kind", "regular_vertices", "regular_rms_mm", "regular_max_mm",
          "traced_iou", "regular_iou", "rect_rms_mm", "rect_max_mm", "circle_rms_mm", "circle_max_mm", "true_round", "plain_symmetry", "symmetry", "reason"]


def _iou(a: Polygon, b: Polygon) -> float:
    u = a.union(b).area
    return float(a.intersection(b).area / u) if u > 0 else 0.0


def rows_for(case, seed: int = 0, camera: str = "d455") -> list[dict]:
    """One row per perceived object of ``case``'s start frame (module docstring), seen by
    the simulator's ``camera`` model (``d455`` or ``ideal``)."""
    frame, truth = capture_arrangement("sim", case, case.start, seed=seed,
                                       camera_noise=DepthCameraNoise(model=camera))
    result = perceive(frame, None, strict=False, workspace=case.workspace.bounds)
    hm = result.heightmap
    true_polys = [Polygon(transform_vertices(o.polygon, p))
                  for o, p in zip(case.objects, np.asarray(truth))]
    rows = []
    for ob in result.objects:
        traced = outline(ob.mask, hm, 0.002)
        if traced is None:
            continue
        k = int(np.argmax([_iou(traced, t) for t in true_polys]))
        true = true_polys[k]
        reg = regularize(traced)
        tr, tm = boundary_distances(traced, true)
        rr, rm = boundary_distances(reg.polygon, true)
        fr, fm = boundary_distances(fit_rectangle(traced), traced, FIT_SHARE)
        cr, cm = boundary_distances(fit_circle(traced), traced, FIT_SHARE)
        sym, reason = decide_symmetry(traced, reg, 0.95, SYMMETRY_ORDERS, ob.mask, hm.color)
        rows.append({
            "case": case.name, "object": case.objects[k].name,
            "true_half_iou": round(self_overlap(Polygon(case.objects[k].polygon), 180.0), 4),
            "true_symmetry": case.objects[k].symmetry,
            "true_vertices": len(case.objects[k].polygon),
            "traced_vertices": len(traced.exterior.coords) - 1,
            "traced_rms_mm": round(1000 * tr, 2), "traced_max_mm": round(1000 * tm, 2),
            "kind": reg.kind, "regular_vertices": len(reg.polygon.exterior.coords) - 1,
            "regular_rms_mm": round(1000 * rr, 2), "regular_max_mm": round(1000 * rm, 2),
            "traced_iou": round(_iou(traced, true), 4),
            "regular_iou": round(_iou(reg.polygon, true), 4),
            "rect_rms_mm": round(1000 * fr, 2), "rect_max_mm": round(1000 * fm, 2),
            "circle_rms_mm": round(1000 * cr, 2), "circle_max_mm": round(1000 * cm, 2),
            "true_round": round(self_overlap(Polygon(case.objects[k].polygon), 10.0), 4),
            "plain_symmetry": symmetry_order(np.asarray(traced.exterior.coords)[:-1], 0.95),
            "symmetry": sym, "reason": reason})
    return rows


def _pct(rows, key, q):
    return float(np.percentile([r[key] for r in rows], q))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cases", nargs="*")
    ap.add_argument("--generate", nargs=3, type=int, metavar=("N", "COUNT", "SEED"))
    ap.add_argument("--families", default=None,
                    help="with --generate: comma-separated families (default: all)")
    ap.add_argument("--camera", choices=("d455", "ideal"), default="d455")
    ap.add_argument("--models", choices=("prism", "mixed"), default="prism",
                    help="with --generate: prisms of the shape families, or cylinders, boxes "
                    "and bowls")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    cases = collect_cases(args.cases) if args.cases else []
    if args.generate:
        n, count, seed = args.generate
        params = GeneratorParams(models=args.models)
        if args.families:
            chosen = args.families.split(",")
            params = GeneratorParams(models=args.models,
                                     family_weights=tuple(1.0 if f in chosen else 0.0
                                                          for f in FAMILIES))
        k = 0
        while count > 0 and k < 10 * count + 10:
            try:       # a case seed the generator cannot draw for is skipped
                cases.append(generate_case(n, case_seed(seed, k), name=f"gen_{n}_s{seed}_{k:03d}",
                                           params=params))
                count -= 1
            except RuntimeError as exc:
                print(f"case seed {k} skipped: {exc}")
            k += 1
    rows = []
    for case in cases:
        rows += rows_for(case, camera=args.camera)
    if args.out:
        with open(args.out, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=FIELDS)
            w.writeheader()
            w.writerows(rows)
    print(f"{len(rows)} objects of {len(cases)} cases")
    for key in ("traced_rms_mm", "traced_max_mm", "regular_rms_mm", "regular_max_mm",
                "traced_iou", "regular_iou"):
        print(f"  {key}: median {_pct(rows, key, 50):.3f}, p90 {_pct(rows, key, 90):.3f}, "
              f"p10 {_pct(rows, key, 10):.3f}")
    rects = [r for r in rows if r["true_half_iou"] >= 0.98 and r["true_vertices"] == 4]
    if rects:
        print(f"  true rectangles ({len(rects)}): traced outline from its fitted rectangle, RMS "
              f"median {_pct(rects, 'rect_rms_mm', 50):.2f} mm, p90 "
              f"{_pct(rects, 'rect_rms_mm', 90):.2f}; max median "
              f"{_pct(rects, 'rect_max_mm', 50):.2f} mm, p90 {_pct(rects, 'rect_max_mm', 90):.2f}")
    for label, sel in (("true circles (self-overlap turned 10 degrees >= 0.98)",
                        [r for r in rows if r["true_round"] >= 0.98]),
                       ("not round (< 0.95 turned 10 degrees)",
                        [r for r in rows if r["true_round"] < 0.95])):
        if sel:
            print(f"  {label} ({len(sel)}): traced outline from its fitted circle, RMS median "
                  f"{_pct(sel, 'circle_rms_mm', 50):.2f} mm, p10 {_pct(sel, 'circle_rms_mm', 10):.2f}, "
                  f"p90 {_pct(sel, 'circle_rms_mm', 90):.2f}; max median "
                  f"{_pct(sel, 'circle_max_mm', 50):.2f}, p90 {_pct(sel, 'circle_max_mm', 90):.2f}")
    kinds = {}
    for r in rows:
        kinds[r["kind"]] = kinds.get(r["kind"], 0) + 1
    print("  kinds:", kinds)
    for key, label in (("plain_symmetry", "plain 0.95 threshold"), ("symmetry", "with the margin")):
        false_sym = [r for r in rows if r["true_half_iou"] < 0.95 and r[key] % 2 == 0]
        missed = [r for r in rows if r["true_half_iou"] >= 0.95 and r[key] % 2 == 1]
        print(f"  {label}: half turn declared a symmetry, true outline under 0.95: "
              f"{len(false_sym)}; true outline at least 0.95, none declared: {len(missed)}")
        for r in false_sym:
            print(f"    {r['case']} {r['object']}: true {r['true_half_iou']}, {r['kind']}, "
                  f"{r['reason']}")

if __name__ == "__main__":
    main()
