import math

import numpy as np
import pytest

from dqn_lessons.validation import (
    check_choice,
    check_int,
    check_real,
    check_seed,
    check_seeds,
    check_states,
    is_int,
)


@pytest.mark.parametrize("value", [3, np.int64(3), np.int32(3)])
def test_check_int_accepts_ints_and_returns_a_python_int(value):
    out = check_int("n", value, 1, 5)
    assert out == 3 and type(out) is int


@pytest.mark.parametrize("value", [True, False, np.bool_(True), 3.0, "3", None, [3]])
def test_check_int_rejects_what_is_not_an_int_naming_the_parameter(value):
    with pytest.raises(ValueError, match=r"^n_clusters must be an int >= 1, got "):
        check_int("n_clusters", value, 1)


@pytest.mark.parametrize(
    ("value", "low", "high", "message"),
    [
        (0, 1, None, r"an int >= 1, got 0"),
        (9, 1, 8, r"an int in \[1, 8\], got 9"),
        (-1, 0, 8, "in"),
    ],
)
def test_check_int_range(value, low, high, message):
    with pytest.raises(ValueError, match=message):
        check_int("k", value, low, high)
    assert check_int("k", low, low, high) == low


def test_is_int():
    assert is_int(1) and is_int(np.uint8(1))
    assert not is_int(True) and not is_int(1.0) and not is_int(np.bool_(False))


@pytest.mark.parametrize("value", [0.5, 1, np.float32(0.5), 0.0, 1.0])
def test_check_real_accepts_numbers_in_range(value):
    out = check_real("gamma", value, 0.0, 1.0)
    assert type(out) is float and out == float(value)


@pytest.mark.parametrize("value", [True, "0.5", None, math.nan, math.inf, -0.1, 1.5])
def test_check_real_rejects_and_names_the_range(value):
    with pytest.raises(ValueError, match=r"^gamma must be a finite number in \[0.0, 1.0\], got "):
        check_real("gamma", value, 0.0, 1.0)


def test_check_real_open_ends_and_half_lines():
    with pytest.raises(ValueError, match=r"in \(0.0, 1.0\)"):
        check_real("decay", 1.0, 0.0, 1.0, low_open=True, high_open=True)
    with pytest.raises(ValueError, match=r"> 0.0"):
        check_real("learning_rate", 0.0, 0.0, low_open=True)
    with pytest.raises(ValueError, match=r"must be a finite number, got inf"):
        check_real("final_reward", math.inf)
    assert check_real("x", -1e9) == -1e9


def test_check_choice():
    assert check_choice("weighting", "uniform", ("uniform", "reciprocal")) == "uniform"
    with pytest.raises(ValueError, match=r"weighting must be one of \('uniform', 'reciprocal'\)"):
        check_choice("weighting", "softmax", ("uniform", "reciprocal"))
    with pytest.raises(ValueError, match="weighting"):
        check_choice("weighting", ["uniform"], frozenset({"uniform"}))  # unhashable


def test_check_seed_and_seeds():
    assert check_seed("seed", np.int64(4)) == 4
    with pytest.raises(ValueError, match="seed must be an int >= 0"):
        check_seed("seed", -1)
    assert check_seeds((np.int64(2), 0)) == [2, 0]
    for bad, message in (
        ([], "non-empty"),
        ([1, 1], "distinct"),
        ([0, -1], ">= 0"),
        ([True], ">= 0"),
        ("01", "non-empty sequence"),
        (3, "non-empty sequence"),
    ):
        with pytest.raises(ValueError, match=message):
            check_seeds(bad)


def test_check_states():
    assert check_states("s", [[1, 2]]).dtype == np.float64
    for bad in ([1.0, 2.0], np.zeros((0, 3))):
        with pytest.raises(ValueError, match=r"s must be a non-empty \(N, d\) array"):
            check_states("s", bad)
