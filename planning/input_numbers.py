"""Numbers read from files users hand us: finite, and within a float's range.

The one number check of every reader of user input: cases and plans
(:mod:`planning.case_io`, :mod:`planning.plan_io`), frames
(:mod:`perception.frame_files`), the configuration (:mod:`app.config`) and URScript
programs (:mod:`robot.ur.envelope`). A number is an ``int`` or a ``float`` (what YAML,
JSON and ``ast.literal_eval`` read), never a ``bool``; it must be finite, and an integer
beyond a float's range (about 1.8e308) counts as not finite instead of raising
``OverflowError``.

:func:`number_problem` and :func:`integer_problem` return the one-line reason a value
is not the number asked for (``None`` when it is), worded with the reader's own message
templates where readers word it differently; the reader raises its own error type with
it, naming its file, object and field. :func:`finite_number` returns the float or
raises the reason as a :class:`NumberProblem` (a ``ValueError``).
This module lives in ``planning``, the bottom layer, so that every layer may use it.
"""
from __future__ import annotations

import math
from typing import Any

#: ``sign`` of :func:`number_problem`: the number must be > 0.
POSITIVE = "positive"
#: ``sign`` of :func:`number_problem`: the number must be >= 0 (``-0.0`` passes).
NON_NEGATIVE = "non-negative"

#: The default reason for a value that is not a finite number.
NOT_A_FINITE_NUMBER = "expected a finite number, got {value!r}"
#: The default reasons for a number of the wrong sign.
WRONG_SIGN = {POSITIVE: "must be positive, got {value!r}",
              NON_NEGATIVE: "must be non-negative, got {value!r}"}
#: The default reason for a value that is not an integer in range.
NOT_AN_INTEGER = "expected an integer, got {value!r}"


class NumberProblem(ValueError):
    """A value that is not the number asked for.

    Attributes:
        reason: the one-line message (the reader's template, filled in), without the
            file, object or field, which the reader's own error adds.
    """

    def __init__(self, reason: str):
        self.reason = reason
        super().__init__(reason)


def is_finite(value) -> bool:
    """``math.isfinite(value)``, except that an integer beyond a float's range (which
    YAML and JSON read as a Python int, and ``math.isfinite`` cannot convert) counts as
    not finite instead of raising ``OverflowError``."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def is_number(value: Any) -> bool:
    """True for an ``int`` or a ``float`` (subclasses included, e.g. ``numpy.float64``)
    that is not a ``bool``; finite or not."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def is_finite_number(value: Any) -> bool:
    """True for a number (:func:`is_number`) that is finite and within a float's range."""
    return is_number(value) and is_finite(value)


def number_problem(value: Any, sign: str | None = None, *,
                   not_a_number: str = NOT_A_FINITE_NUMBER, not_finite: str | None = None,
                   wrong_sign: str | None = None) -> str | None:
    """Why ``value`` is not a finite number (:func:`is_finite_number`) of the asked
    ``sign``, as one line; ``None`` when it is one (then ``float(value)`` is its value).

    Args:
        value: what the file held (units are the caller's).
        sign: ``None`` (any sign), :data:`POSITIVE` (> 0) or :data:`NON_NEGATIVE` (>= 0).
        not_a_number: the reason for a value that is not an int or float, or is a bool;
            a ``str.format`` template of ``value`` (e.g. ``"... got {value!r}"``).
        not_finite: the reason for NaN, an infinity or an integer beyond a float's range
            (template of ``value``); default ``not_a_number``.
        wrong_sign: the reason for a finite number of the wrong sign; a template of
            ``value`` (as given) and ``number`` (``float(value)``); default
            :data:`WRONG_SIGN` of ``sign``.
    """
    if sign is not None and sign not in WRONG_SIGN:
        raise ValueError(f"unknown sign {sign!r} (expected {POSITIVE!r} or {NON_NEGATIVE!r})")
    if not is_number(value):
        return not_a_number.format(value=value)
    if not is_finite(value):
        return (not_finite or not_a_number).format(value=value)
    number = float(value)
    if sign is not None and not (number > 0.0 if sign == POSITIVE else number >= 0.0):
        return (wrong_sign or WRONG_SIGN[sign]).format(value=value, number=number)
    return None


def finite_number(value: Any, sign: str | None = None, **reasons: str) -> float:
    """``float(value)`` when :func:`number_problem` finds no problem (same ``sign`` and
    reason templates ``reasons``); else a :class:`NumberProblem` with its reason."""
    problem = number_problem(value, sign, **reasons)
    if problem is not None:
        raise NumberProblem(problem)
    return float(value)


def integer_problem(value: Any, low: int | None = None, below: int | None = None, *,
                    problem: str = NOT_AN_INTEGER) -> str | None:
    """``problem`` (a template of ``value``) unless ``value`` is an ``int`` (not a
    ``bool``, not a float such as ``2.0``) with ``low <= value < below`` (a bound
    ``None``: unbounded); ``None`` when it is one."""
    if isinstance(value, bool) or not isinstance(value, int) \
            or (low is not None and value < low) or (below is not None and value >= below):
        return problem.format(value=value)
    return None
