"""Perception on real RGB-D frames: the standard measures of unseen-object segmentation.

Usage::

    python benchmarks/real_frames.py DIR... [--segmenter footprint,height,sam] [--out OUT_DIR]

Each ``DIR`` holds dataset frames (``NNNNNN-color.png``, ``NNNNNN-depth.png``,
``camera_params.json``, :mod:`perception.dataset_frames`). Every frame is perceived
without a case (``perception.pipeline.perceive``, the table plane defining the frame) and
its result carried back to the image (:func:`perception.image_labels.image_labels`).

- Frames with a label image (``NNNNNN-label.png``, 16-bit ids, 0 = nothing; e.g.
  ``osd-learn``): overlap and boundary precision, recall and F-measure of masks matched
  one to one (:mod:`perception.segmentation_scores`), the share of true objects segmented
  with an F-measure of at least 0.75, and the count against the number of labels. A frame's
  category comes from the folder's ``index.json`` when it has one.
- Frames with a hand count (``HAND_COUNTS``, the counts of ``../shared/real-frames/README.md``:
  ``uoc``, ``gqcnn``): the count only.

Writes ``OUT_DIR/frames.csv`` (one row per frame and segmenter, flushed as it goes) and
``OUT_DIR/summary.md`` (per segmenter: in all, per category, per folder), and prints the
summary. Times are wall-clock seconds of ``perceive`` per frame (model loading excluded:
each segmenter is built once and warmed on the first frame).
"""
from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import cv2
import numpy as np

from perception.dataset_frames import COLOR_SUFFIX, load_image_pair
from perception.image_labels import image_labels
from perception.pipeline import perceive
from perception.segmentation_scores import Scores, score_labels
from perception.segmenters import create_segmenter
from planning.errors import RempError

#: Hand counts of separate footprints, (folder name, frame) -> (low, high), from
#: ``../shared/real-frames/README.md`` (gqcnn 000001: "8 or 9", 000002: "about 10").
HAND_COUNTS = {("uoc", "000000"): (10, 10), ("uoc", "000001"): (10, 10),
               ("uoc", "000002"): (7, 7), ("gqcnn", "000000"): (5, 5),
               ("gqcnn", "000001"): (8, 9), ("gqcnn", "000002"): (9, 11)}
COLUMNS = ["folder", "frame", "category", "segmenter", "count", "true_count", "count_error",
           "overlap_p", "overlap_r", "overlap_f", "boundary_p", "boundary_r", "boundary_f",
           "segmented_share", "time_s", "error"]


def frames_of(folder: Path) -> list[Path]:
    """The frame prefixes ``folder/NNNNNN`` of a dataset folder, sorted."""
    return sorted(p.with_name(p.name[: -len(COLOR_SUFFIX)]) for p in folder.glob(f"*{COLOR_SUFFIX}"))


def categories(folder: Path) -> dict[str, str]:
    """Frame name -> category, from the folder's ``index.json`` (none: empty)."""
    index = folder / "index.json"
    if not index.is_file():
        return {}
    frames = json.loads(index.read_text())["frames"]    # [{"frame", "category", ...}, ...]
    return {str(e["frame"]): str(e.get("category", "")) for e in frames}


def run(folders: list[Path], segmenters: list[str], out: Path) -> list[dict]:
    """Perceive every frame with every segmenter; rows of ``COLUMNS`` (also streamed to
    ``out/frames.csv``)."""
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    with (out / "frames.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS, extrasaction="ignore")
        writer.writeheader()
        for name in segmenters:
            segmenter = create_segmenter(name)
            warmed = False
            for folder in folders:
                cats = categories(folder)
                for prefix in frames_of(folder):
                    row = measure_frame(folder, prefix, segmenter, name, cats, warm=not warmed)
                    warmed = True
                    rows.append(row)
                    writer.writerow(row)
                    fh.flush()
                    print(f"{name:9s} {folder.name}/{prefix.name}: count {row['count']} "
                          f"(true {row['true_count']}) F {row['overlap_f']} "
                          f"{row['time_s']} s {row['error']}", flush=True)
    return rows


def measure_frame(folder: Path, prefix: Path, segmenter, name: str, cats: dict,
                  warm: bool) -> dict:
    """One frame with one segmenter: a row of ``COLUMNS``."""
    frame = load_image_pair(prefix)
    row = {c: "" for c in COLUMNS}
    row.update(folder=folder.name, frame=prefix.name, category=cats.get(prefix.name, ""),
               segmenter=name)
    label_path = prefix.with_name(prefix.name + "-label.png")
    true = cv2.imread(str(label_path), cv2.IMREAD_UNCHANGED) if label_path.is_file() else None
    hand = HAND_COUNTS.get((folder.name, prefix.name))
    try:
        if warm:
            perceive(frame, None, segmenter=segmenter, strict=False)
        t0 = time.perf_counter()
        result = perceive(frame, None, segmenter=segmenter, strict=False)
        row["time_s"] = round(time.perf_counter() - t0, 3)
        count = len(result.objects) + len(result.unmatched)
    except RempError as exc:
        row["error"] = exc.one_line() if hasattr(exc, "one_line") else str(exc)
        result, count = None, 0
    row["count"] = count
    if true is not None:
        n_true = len([k for k in np.unique(true) if k])
        row["true_count"] = n_true
        row["count_error"] = count - n_true
        pred = image_labels(result) if result is not None else np.zeros_like(true)
        scores = score_labels(pred, true)
        p, r, f, bp, br, bf = scores.prf()
        row.update(overlap_p=round(p, 4), overlap_r=round(r, 4), overlap_f=round(f, 4),
                   boundary_p=round(bp, 4), boundary_r=round(br, 4), boundary_f=round(bf, 4),
                   segmented_share=round(scores.segmented / max(1, scores.objects), 4))
        row["_scores"] = scores
    elif hand is not None:
        lo, hi = hand
        row["true_count"] = f"{lo}" if lo == hi else f"{lo}-{hi}"
        row["count_error"] = 0 if lo <= count <= hi else (count - lo if count < lo else count - hi)
    return row


def summary_markdown(rows: list[dict], command: str) -> str:
    """Per segmenter: frames, count exact and within 1, overlap and boundary P/R/F over the
    labelled frames (from summed pixels), objects segmented, mean time; in all, per folder
    and per category."""
    lines = ["# Real-frame perception", "", f"Command: `{command}`", "",
             "| segmenter | group | frames | count exact | within 1 | overlap P / R / F | "
             "boundary P / R / F | objects F>=0.75 | objects found / true | s per frame |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name in dict.fromkeys(r["segmenter"] for r in rows):
        mine = [r for r in rows if r["segmenter"] == name]
        groups = [("all", mine)]
        groups += [(f"folder {f}", [r for r in mine if r["folder"] == f])
                   for f in dict.fromkeys(r["folder"] for r in mine)]
        groups += [(f"category {c}", [r for r in mine if r["category"] == c])
                   for c in dict.fromkeys(r["category"] for r in mine) if c]
        groups += [("osd not stacked", [r for r in mine if r["category"]
                                         and r["category"] != "stacked boxes"])]
        for label, group in groups:
            if not group:
                continue
            counted = [r for r in group if r["count_error"] != ""]
            exact = sum(1 for r in counted if r["count_error"] == 0)
            within = sum(1 for r in counted if abs(int(r["count_error"])) <= 1)
            total = Scores()
            labelled = [r for r in group if "_scores" in r]
            for r in labelled:
                total.add(r["_scores"])
            p, rr, f, bp, br, bf = total.prf()
            found = sum(int(r["count"]) for r in labelled)
            times = [float(r["time_s"]) for r in group if r["time_s"] != ""]
            prf = (f"{p:.3f} / {rr:.3f} / {f:.3f}", f"{bp:.3f} / {br:.3f} / {bf:.3f}",
                   f"{total.segmented} / {total.objects}", f"{found} / {total.objects}") \
                if labelled else ("", "", "", "")
            lines.append(f"| {name} | {label} | {len(group)} | {exact} | {within} | {prf[0]} | "
                         f"{prf[1]} | {prf[2]} | {prf[3]} | "
                         f"{np.mean(times) if times else float('nan'):.2f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python benchmarks/real_frames.py",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", type=Path, help="dataset folders of frames")
    ap.add_argument("--segmenter", default="footprint,height,sam",
                    help="comma-separated segmenters (default: footprint,height,sam)")
    ap.add_argument("--out", type=Path, default=Path("bench-out/real_frames"))
    args = ap.parse_args(argv)
    missing = [str(f) for f in args.folders if not f.is_dir()]
    if missing:
        ap.error(f"no such folder: {', '.join(missing)}")
    rows = run(args.folders, args.segmenter.split(","), args.out)
    text = summary_markdown(rows, "python benchmarks/real_frames.py "
                            + " ".join(argv if argv is not None else []))
    (args.out / "summary.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    import sys

    raise SystemExit(main(sys.argv[1:]))
