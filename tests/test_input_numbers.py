"""The one number check of every input reader (planning.input_numbers)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from planning.input_numbers import (NON_NEGATIVE, POSITIVE, NumberProblem, finite_number,
                                    integer_problem, is_finite, is_finite_number, is_number,
                                    number_problem)

HUGE = 10 ** 400   # an int YAML and JSON read, beyond a float's range


@pytest.mark.parametrize("value", [0, -3, 2.5, -0.0, 1e308, -1e308, 2 ** 63, np.float64(0.25)])
def test_finite_numbers_pass_as_floats(value):
    assert number_problem(value) is None
    assert is_finite_number(value)
    out = finite_number(value)
    assert type(out) is float and out == float(value)


@pytest.mark.parametrize("value", [True, False, None, "1", [], {}, (1,), np.int64(1)])
def test_non_numbers(value):
    assert not is_number(value)
    assert number_problem(value) == f"expected a finite number, got {value!r}"


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, HUGE, -HUGE])
def test_not_finite(value):
    assert is_number(value) and not is_finite(value) and not is_finite_number(value)
    assert number_problem(value) == f"expected a finite number, got {value!r}"
    assert number_problem(value, not_a_number="a {value!r}", not_finite="b {value!r}") \
        == f"b {value!r}"


def test_is_finite_never_overflows():
    assert is_finite(1e308) and is_finite(2 ** 1000)
    assert not is_finite(HUGE) and not is_finite(-HUGE)


@pytest.mark.parametrize("value, positive, non_negative", [
    (1, True, True), (1e-300, True, True), (0, False, True), (0.0, False, True),
    (-0.0, False, True), (-1e-300, False, False), (-2, False, False)])
def test_signs(value, positive, non_negative):
    assert (number_problem(value, POSITIVE) is None) is positive
    assert (number_problem(value, NON_NEGATIVE) is None) is non_negative


def test_default_sign_reasons_quote_the_value_as_given():
    assert number_problem(0, POSITIVE) == "must be positive, got 0"
    assert number_problem(0.0, POSITIVE) == "must be positive, got 0.0"
    assert number_problem(-1, NON_NEGATIVE) == "must be non-negative, got -1"


def test_reader_templates():
    # the case loader's wording: the float in the sign message, its own type/finite messages
    case = dict(not_a_number="expected a number, got {value!r}",
                not_finite="number is not finite: {value!r}",
                wrong_sign="must be positive (kg), got {number}")
    assert number_problem("x", POSITIVE, **case) == "expected a number, got 'x'"
    assert number_problem(math.nan, POSITIVE, **case) == "number is not finite: nan"
    assert number_problem(-1, POSITIVE, **case) == "must be positive (kg), got -1.0"
    # one message for every problem (the configuration's float fields)
    msg = "expected a non-negative number, got {value!r}"
    for bad in (True, math.inf, -1):
        assert number_problem(bad, NON_NEGATIVE, not_a_number=msg, wrong_sign=msg) \
            == msg.format(value=bad)


def test_the_check_precedes_the_sign():
    # a bool is refused as a non-number even where its value would have the wrong sign
    assert number_problem(False, POSITIVE) == "expected a finite number, got False"
    assert number_problem(-math.inf, NON_NEGATIVE) == "expected a finite number, got -inf"


def test_finite_number_raises_a_value_error():
    with pytest.raises(NumberProblem) as info:
        finite_number(HUGE)
    assert isinstance(info.value, ValueError)
    assert info.value.reason == str(info.value) == f"expected a finite number, got {HUGE!r}"
    with pytest.raises(NumberProblem, match="must be positive, got 0"):
        finite_number(0, POSITIVE)
    assert finite_number(3, NON_NEGATIVE) == 3.0


def test_unknown_sign_is_a_programming_error():
    with pytest.raises(ValueError, match="unknown sign"):
        number_problem(1.0, "negative")


@pytest.mark.parametrize("value, ok", [
    (0, True), (2 ** 31 - 1, True), (2 ** 31, False), (-1, False), (True, False),
    (2.0, False), ("3", False), (None, False), (HUGE, False)])
def test_integers(value, ok):
    assert (integer_problem(value, low=0, below=2 ** 31) is None) is ok


def test_integer_reasons():
    assert integer_problem(0, low=1, problem="must be a positive integer, got {value!r}") \
        == "must be a positive integer, got 0"
    assert integer_problem(1.5) == "expected an integer, got 1.5"
    assert integer_problem(-HUGE, low=0) is not None and integer_problem(HUGE) is None
