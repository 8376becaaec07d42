"""The multiprocessing start method every planner's worker processes use."""
from __future__ import annotations

import multiprocessing as mp


def worker_context():
    """``fork`` where the platform has it (workers inherit the loaded modules and start in
    milliseconds), else ``spawn``."""
    return mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
