"""Faults and recoveries of a ``sim_runs.py --inject`` run against a clean one.

Usage::

    python benchmarks/fault_summary.py CLEAN/results.csv FAULTED/results.csv [FAULTED/runs]

Prints completion of both, the faults by kind and how many were recovered, injected
faults that no fault event names (a nudge nobody saw), and the mean extra actions per
fault: over the cases solved in both runs, (action attempts of the faulted run, failed
ones included, minus the actions of the clean run) / faults. With the faulted run's
``runs/`` directory it also checks every ``fault`` event is followed by its ``recovery``.
"""
from __future__ import annotations

import csv
import json
import sys
from collections import Counter
from pathlib import Path


def _rows(path: str) -> dict[str, dict]:
    with open(path, newline="") as fh:
        return {r["case"]: r for r in csv.DictReader(fh)}


def _unpaired_faults(runs: Path) -> list[str]:
    """``case: fault kind`` of every fault event without a recovery event after it."""
    missing = []
    for events_file in sorted(runs.glob("*/events.jsonl")):
        events = [json.loads(line) for line in events_file.read_text().splitlines()]
        for k, e in enumerate(events):
            if e["event"] == "fault":
                nxt = next((x for x in events[k + 1:] if x["event"] in ("recovery", "fault")), None)
                if nxt is None or nxt["event"] != "recovery" or nxt["kind"] != e["kind"]:
                    missing.append(f"{events_file.parent.name}: {e['kind']}")
    return missing


def main(argv: list[str]) -> None:
    clean, faulted = _rows(argv[0]), _rows(argv[1])
    solved = lambda rows: sum(r["solved"] == "True" for r in rows.values())  # noqa: E731
    print(f"clean:   {solved(clean)}/{len(clean)} solved")
    print(f"faulted: {solved(faulted)}/{len(faulted)} solved")
    kinds: Counter = Counter()
    for r in faulted.values():
        for item in r["faults_by_kind"].split():
            kind, n = item.split(":")
            kinds[kind] += int(n)
    faults = sum(int(r["faults"]) for r in faulted.values())
    recovered = sum(int(r["recovered"]) for r in faulted.values())
    injected = sum(int(r["injected"]) for r in faulted.values())
    detected = sum(int(r["injected_detected"]) for r in faulted.values())
    print(f"faults: {faults} ({', '.join(f'{k} {n}' for k, n in sorted(kinds.items()))}), "
          f"recovered {recovered}")
    print(f"injected: {injected}, named by a fault event: {detected}")
    both = [c for c in faulted if c in clean and faulted[c]["solved"] == "True"
            and clean[c]["solved"] == "True"]
    extra = sum(int(faulted[c]["attempts"]) - int(clean[c]["actions"]) for c in both)
    n_faults = sum(int(faulted[c]["faults"]) for c in both)
    if n_faults:
        print(f"extra actions per fault (cases solved in both, {len(both)}): "
              f"{extra} / {n_faults} = {extra / n_faults:.2f}")
    failed = [f"{c} ({r['stop_reason']}: {r['error'][:120]})" for c, r in faulted.items()
              if r["solved"] != "True"]
    for line in failed:
        print(f"not solved: {line}")
    if len(argv) > 2:
        missing = _unpaired_faults(Path(argv[2]))
        print(f"fault events without their recovery: {len(missing)}"
              + (f" ({', '.join(missing)})" if missing else ""))


if __name__ == "__main__":
    main(sys.argv[1:])
