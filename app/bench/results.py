"""``results.csv`` of ``remp-app bench`` and ``reproduce``: one :class:`~app.bench.jobs.Row`
per line under the header :data:`~app.bench.jobs.COLUMNS`.

:func:`start_results` writes the header and the rows kept from an earlier run
atomically, :class:`ResultsAppender` then appends and flushes the new rows one by one
(a kill loses at most the row in flight), and :func:`read_finished_rows` reads the
complete rows back (``--resume``).
"""
from __future__ import annotations

import csv
import os
from pathlib import Path

from app.bench.jobs import COLUMNS, COLUMNS_BEFORE_PROOF, Row
from planning.errors import BadInputError

#: How a results.csv cell turns back into a :class:`Row` field.
_PARSE = {"n_objects": int, "trial": int, "seed": int, "actions": int, "lower_bound": int,
          "cost": float, "robot_time_s": float, "plan_time_s": float, "max_step_time_s": float,
          "solved": lambda v: v == "True", "valid": lambda v: v == "True",
          "budget_s": lambda v: None if v == "" else float(v), "best_bound": int,
          "proven": lambda v: v == "True"}


def read_finished_rows(path: Path) -> list[Row]:
    """The complete rows of an existing ``results.csv`` (``--resume``).

    A row cut short by a kill (too few cells, a cell that does not parse) ends the read:
    it and anything after it count as not run. Raises :class:`BadInputError` naming the
    file when it is missing or its header is not this version's ``COLUMNS``."""
    if not path.is_file():
        raise BadInputError("no results.csv to resume from", source=str(path.parent),
                            field="--resume")
    rows: list[Row] = []
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header not in (COLUMNS, COLUMNS_BEFORE_PROOF):
            raise BadInputError(f"header {header} is not this version's {COLUMNS}",
                                source=str(path), field="header")
        for cells in reader:
            if len(cells) != len(header):
                break
            raw = dict(zip(header, cells))
            try:
                row = Row(**{k: _PARSE.get(k, str)(v) for k, v in raw.items()})
            except ValueError:
                break
            if header == COLUMNS_BEFORE_PROOF:
                row.proven = row.solved and row.actions <= row.best_bound
            rows.append(row)
    return rows


def start_results(path: Path, rows: list[Row]) -> None:
    """Write the header and the kept ``rows`` to ``path`` atomically (a temporary file
    renamed over it): a kill while resuming loses nothing already finished, and a row
    cut short by an earlier kill is dropped."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow(row.as_csv())
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


class ResultsAppender:
    """``results.csv`` open for appending (after :func:`start_results`): :meth:`write`
    adds one row and flushes it. A context manager that closes the file."""

    def __init__(self, path: Path):
        self._fh = open(path, "a", newline="")
        self._writer = csv.DictWriter(self._fh, fieldnames=COLUMNS)

    def write(self, row: Row) -> None:
        self._writer.writerow(row.as_csv())
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> "ResultsAppender":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
