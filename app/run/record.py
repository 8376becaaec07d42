"""The run directory of ``remp-app run --out RUN_DIR`` (``remp-run/1``, spec/outputs.md).

Layout::

    RUN_DIR/events.jsonl     one JSON object per line, appended and flushed per event
    RUN_DIR/summary.json     remp-run/1, written at the end (also after Ctrl-C or a fault)
    RUN_DIR/plans/step_KK.json   the remp-plan/1 plan made at step KK
    RUN_DIR/steps/step_KK.png    top-down picture of the state observed at step KK
    RUN_DIR/run.gif          the step pictures as an animation

Every event carries ``event`` (its kind), ``t_wall_s`` (seconds since the run began,
wall clock) and ``robot_time_s`` (the robot's clock so far, simulated seconds in sim).
Kinds: ``start``, ``observation``, ``plan``, ``action_started``, ``action_finished``,
``error``, ``stop``. A run killed at any moment leaves every completed event on disk.
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

FORMAT = "remp-run/1"


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    if isinstance(value, (np.floating,)):
        return round(float(value), 6)
    if isinstance(value, float):
        return round(value, 6)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.bool_,)):
        return bool(value)
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    return value


class RunRecorder:
    """Writes one run directory; every method flushes what it wrote before returning."""

    def __init__(self, run_dir: str | os.PathLike):
        self.dir = Path(run_dir)
        (self.dir / "plans").mkdir(parents=True, exist_ok=True)
        (self.dir / "steps").mkdir(parents=True, exist_ok=True)
        self._events = open(self.dir / "events.jsonl", "a", encoding="utf-8")
        self._t0 = time.monotonic()
        self.robot_time_s = 0.0
        self.step_images: list[Path] = []

    def event(self, name: str, /, **fields: Any) -> dict:
        """Append one event ``name`` (its ``event`` field) with ``fields`` and flush it
        to the OS."""
        record = {"event": name, "t_wall_s": time.monotonic() - self._t0,
                  "robot_time_s": self.robot_time_s, **fields}
        self._events.write(json.dumps(_jsonable(record)) + "\n")
        self._events.flush()
        os.fsync(self._events.fileno())
        return record

    def plan_path(self, step: int) -> Path:
        return self.dir / "plans" / f"step_{step:02d}.json"

    def step_image_path(self, step: int) -> Path:
        path = self.dir / "steps" / f"step_{step:02d}.png"
        self.step_images.append(path)
        return path

    def write_summary(self, summary: dict) -> Path:
        """Write ``summary.json`` atomically (a temporary file renamed into place)."""
        path = self.dir / "summary.json"
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(_jsonable({"format": FORMAT, **summary}), indent=2) + "\n")
        os.replace(tmp, path)
        return path

    def write_gif(self, frame_s: float = 0.8) -> Path | None:
        """Animate the step pictures (``frame_s`` seconds each) into ``run.gif``."""
        from PIL import Image

        images = [Image.open(p).convert("RGB") for p in self.step_images if p.exists()]
        if not images:
            return None
        path = self.dir / "run.gif"
        durations = [int(frame_s * 1000)] * (len(images) - 1) + [int(3 * frame_s * 1000)]
        images[0].save(path, save_all=True, append_images=images[1:], duration=durations,
                       loop=0)
        return path

    def close(self) -> None:
        if not self._events.closed:
            self._events.close()
