"""The paper's published numbers (``app/data/paper_results.yaml``), checked on load.

Every row names its table and row in the paper; ``remp-app reproduce`` prints them beside
ours. Units: seconds, percent, actions (see the file's header).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources

import yaml

from planning.errors import BadInputError
from planning.input_numbers import NON_NEGATIVE, POSITIVE, number_problem

SCHEMA = "remp-paper-results/1"
#: The metric columns a row may give (the paper's Table I / II columns).
METRICS = ("robot_time_s", "completion_pct", "actions", "plan_time_s")


@dataclass(frozen=True)
class PaperRow:
    """One row of the paper's tables.

    Attributes:
        key: our name of the row (``pmmr-40``).
        table: the paper's table (``I``, ``II``).
        row: the paper's row name (``PMMR-40``).
        planner: our ``PLANNER:VARIANT`` that reproduces it.
        budget_s: the paper's budget (s; PMMR per step, HBFS total).
        budget_ours: the paper gives no budget for the row; ``budget_s`` is our choice.
        options: planner options of the row (an ablation's ``depth: 3``).
        metrics: the numbers the paper gives, by ``METRICS`` name; missing ones are absent.
    """

    key: str
    table: str
    row: str
    planner: str
    budget_s: float
    options: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)
    budget_ours: bool = False

    def source(self, column: str) -> str:
        """``Table I, row PMMR-40, column completion``."""
        return f"Table {self.table}, row {self.row}, column {column}"


@dataclass(frozen=True)
class PaperResults:
    """The whole file: the paper's title, its protocol, its rows by key."""

    paper: str
    protocol: dict
    columns: dict
    rows: dict[str, PaperRow]


def _number(value, sign: str, source: str, key: str, field: str) -> float:
    """``value`` as a float when it is a finite number of ``sign``
    (:mod:`planning.input_numbers`); else a BadInputError naming the row and field."""
    reason = f"must be a {sign} number, got " + "{value!r}"
    problem = number_problem(value, sign, not_a_number=reason, wrong_sign=reason)
    if problem is not None:
        raise BadInputError(problem, source=source, obj=key, field=field)
    return float(value)


def load_paper_results(text: str | None = None, source: str = "paper_results.yaml"
                       ) -> PaperResults:
    """Parse the packaged file (or ``text``); a BadInputError names the row and field."""
    if text is None:
        text = resources.files("app").joinpath("data/paper_results.yaml").read_text()
    doc = yaml.safe_load(text)
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise BadInputError(f"expected schema {SCHEMA}", source=source, field="schema")
    rows: dict[str, PaperRow] = {}
    for i, raw in enumerate(doc.get("rows") or []):
        where = f"rows[{i}]"
        for key in ("key", "table", "row", "planner", "budget_s"):
            if key not in raw:
                raise BadInputError("missing", source=source, obj=where, field=key)
        metrics = {}
        for m in METRICS:
            if m in raw:
                metrics[m] = _number(raw[m], NON_NEGATIVE, source, raw["key"], m)
        if raw["key"] in rows:
            raise BadInputError("key given twice", source=source, obj=raw["key"], field="key")
        rows[raw["key"]] = PaperRow(key=str(raw["key"]), table=str(raw["table"]),
                                    row=str(raw["row"]), planner=str(raw["planner"]),
                                    budget_s=_number(raw["budget_s"], POSITIVE, source,
                                                     raw["key"], "budget_s"),
                                    options=dict(raw.get("options") or {}), metrics=metrics,
                                    budget_ours=bool(raw.get("budget_ours", False)))
    return PaperResults(paper=str(doc.get("paper", "")), protocol=dict(doc.get("protocol") or {}),
                        columns=dict(doc.get("columns") or {}), rows=rows)
