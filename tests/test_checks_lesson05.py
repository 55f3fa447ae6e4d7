"""Tests of dqn_lessons.checks.lesson05: the reference solutions pass, typical mistakes fail."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dqn_lessons.checks import CheckFailed, ExerciseNotDone, exercise
from dqn_lessons.checks.lesson05 import check_equal_width_counts, check_rank_bin_batch

# ------------------------------------------------------------------------------------------
# Exercise 05.1: equal-width bin counts
# ------------------------------------------------------------------------------------------


@exercise("05.1", "equal-width bin counts")
def equal_width_counts(values, n_bins):
    """The notebook's reference solution."""
    low, high = values.min(), values.max()
    counts = np.zeros(n_bins, dtype=int)
    if low == high:
        counts[n_bins // 2] = values.size
        return counts
    edges = np.linspace(low, high, n_bins + 1)
    bins = np.searchsorted(edges, values, side="left") - 1
    bins = np.clip(bins, 0, n_bins - 1)
    return np.bincount(bins, minlength=n_bins)


def test_equal_width_reference_passes(capsys):
    check_equal_width_counts(equal_width_counts)
    assert "all 8 checks passed" in capsys.readouterr().out


def test_equal_width_unfinished_is_not_done():
    @exercise("05.1", "equal-width bin counts")
    def unfinished(values, n_bins):
        raise NotImplementedError()

    with pytest.raises(ExerciseNotDone, match="05.1"):
        check_equal_width_counts(unfinished)


def histogram_left_closed(values, n_bins):
    return np.histogram(values, bins=n_bins)[0]


def strict_first_edge(values, n_bins):
    low, high = values.min(), values.max()
    counts = np.zeros(n_bins, dtype=int)
    if low == high:
        counts[0] = values.size
        return counts
    edges = np.linspace(low, high, n_bins + 1)
    for j in range(n_bins):
        counts[j] = ((values > edges[j]) & (values <= edges[j + 1])).sum()
    return counts


def no_constant_case(values, n_bins):
    low, high = values.min(), values.max()
    counts = np.zeros(n_bins, dtype=int)
    for position in (values - low) / (high - low) * n_bins:  # nan when high == low
        counts[min(max(math.ceil(position) - 1, 0), n_bins - 1)] += 1
    return counts


def n_bins_edges(values, n_bins):
    edges = np.linspace(values.min(), values.max(), n_bins)
    bins = np.clip(np.searchsorted(edges, values, side="left") - 1, 0, n_bins - 2)
    return np.bincount(bins, minlength=n_bins - 1)


@pytest.mark.parametrize(
    ("wrong", "case", "hint"),
    [
        (histogram_left_closed, "values on the inner edges", "right-closed"),
        (strict_first_edge, "values on the inner edges", "the first bin also holds the minimum"),
        (no_constant_case, "a constant feature", "max == min"),
        (n_bins_edges, "values on the inner edges", "n_bins + 1 edges"),
    ],
)
def test_equal_width_rejects_typical_mistakes(wrong, case, hint):
    with np.errstate(all="ignore"):
        with pytest.raises(CheckFailed) as error:
            check_equal_width_counts(exercise("05.1", "equal-width bin counts")(wrong))
    message = str(error.value)
    assert case in message and hint in message


# ------------------------------------------------------------------------------------------
# Exercise 05.2: the rank-bin draw
# ------------------------------------------------------------------------------------------


@exercise("05.2", "the rank-bin draw")
def rank_bin_batch(states, batch_size, u):
    """The notebook's reference solution."""
    n, d = states.shape
    n_bins = batch_size // d
    j = np.arange(n_bins)
    slots = []
    for f in range(d):
        order = np.argsort(states[:, f], kind="stable")
        ranks = np.floor((j + u[f]) * n / n_bins).astype(int)
        slots.append(order[ranks])
    return np.concatenate(slots)


def test_rank_bin_reference_passes(capsys):
    check_rank_bin_batch(rank_bin_batch)
    assert "all 8 checks passed" in capsys.readouterr().out


def test_rank_bin_unfinished_is_not_done():
    @exercise("05.2", "the rank-bin draw")
    def unfinished(states, batch_size, u):
        raise NotImplementedError()

    with pytest.raises(ExerciseNotDone, match="05.2"):
        check_rank_bin_batch(unfinished)


def variant(ranks=None, order=None, u_row=None, returns="slots", bins=None):
    """The reference with one step replaced by a typical mistake."""

    def wrong(states, batch_size, u):
        n, d = states.shape
        n_bins = bins(batch_size, d) if bins else batch_size // d
        j = np.arange(n_bins)
        out = []
        for f in range(d):
            sort = order(states[:, f]) if order else np.argsort(states[:, f], kind="stable")
            uf = u_row(u, f) if u_row else u[f]
            r = ranks(j, uf, n, n_bins) if ranks else np.floor((j + uf) * n / n_bins).astype(int)
            out.append(r if returns == "ranks" else sort[r])
        return np.concatenate(out)

    return wrong


WRONG_RANK_BIN = {
    "round instead of floor": (
        variant(ranks=lambda j, u, n, b: np.round((j + u) * n / b).astype(int)),
        "n = 64",
        "not round",
    ),
    "ceil instead of floor": (
        variant(ranks=lambda j, u, n, b: np.minimum(np.ceil((j + u) * n / b), n - 1).astype(int)),
        "n = 64",
        "not round or ceil",
    ),
    "integer bin width n // B_f": (
        variant(ranks=lambda j, u, n, b: (j * (n // b) + np.floor(u * (n // b))).astype(int)),
        "n / B_f = 2.5",
        "integer width",
    ),
    "ranks returned, not slots": (variant(returns="ranks"), "n = 64", "RANKS"),
    "sorted descending": (
        variant(order=lambda column: np.argsort(-column, kind="stable")),
        "n = 64",
        "SMALLEST",
    ),
    "u read by column": (
        variant(u_row=lambda u, f: u.T.reshape(u.shape)[f]),
        "n = 64",
        "u[f]",
    ),
    "a uniform rank, bins ignored": (
        variant(ranks=lambda j, u, n, b: np.floor(u * n).astype(int)),
        "n = 64",
        "floor((j + u[f, j]) * n / B_f)",
    ),
    "B_f = batch_size (not divided by d)": (
        variant(bins=lambda batch, d: batch, u_row=lambda u, f: np.resize(u[f], 4 * u.shape[1])),
        "n = 64",
        "B_f = batch_size // d",
    ),
}


@pytest.mark.parametrize("name", list(WRONG_RANK_BIN))
def test_rank_bin_rejects_typical_mistakes(name):
    wrong, case, hint = WRONG_RANK_BIN[name]
    with pytest.raises(CheckFailed) as error:
        check_rank_bin_batch(exercise("05.2", "the rank-bin draw")(wrong))
    message = str(error.value)
    assert case in message, message
    assert hint in message, message


def test_rank_bin_accepts_any_slot_among_ties(capsys):
    """Ties: a solution that sorts ties differently from the package (newest first) passes."""

    @exercise("05.2", "the rank-bin draw")
    def reversed_ties(states, batch_size, u):
        n, d = states.shape
        b = batch_size // d
        out = []
        for f in range(d):
            order = np.lexsort((-np.arange(n), states[:, f]))  # ties: the last slot first
            out.append(order[np.floor((np.arange(b) + u[f]) * n / b).astype(int)])
        return np.concatenate(out)

    check_rank_bin_batch(reversed_ties)
    assert "all 8 checks passed" in capsys.readouterr().out
