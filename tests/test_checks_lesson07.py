"""The checks of lesson 07 accept the reference solutions and reject the typical wrong answers."""

from __future__ import annotations

import numpy as np
import pytest

from dqn_lessons.checks import CheckFailed, ExerciseNotDone, exercise, lesson07

# ----------------------------------------------------------------------------------------------
# Reference solutions (the same behaviour as notebooks/07_weighted_cluster_sampling.ipynb)
# ----------------------------------------------------------------------------------------------


@exercise("07.1", "normalised weights")
def normalised(distances):
    d = np.asarray(distances, dtype=float)
    k, total = d.size, d.sum()
    if k == 1 or total == 0.0:
        return np.full(k, 1.0 / k)
    reversed_fraction = 1.0 - d / total
    return reversed_fraction / reversed_fraction.sum()


@exercise("07.2", "reciprocal weights")
def reciprocal(distances):
    d = np.asarray(distances, dtype=float)
    if (d == 0.0).any():
        zero = (d == 0.0).astype(float)
        return zero / zero.sum()
    inverse = 1.0 / d
    return inverse / inverse.sum()


@exercise("07.3", "largest-remainder shares")
def shares(weights, batch_size):
    w = np.asarray(weights, dtype=float)
    raw = w / w.sum() * batch_size
    counts = np.floor(raw).astype(int)
    left_over = batch_size - counts.sum()
    order = np.argsort(-(raw - counts), kind="stable")
    counts[order[:left_over]] += 1
    return counts


def make_batch_shares(weights_of=None, share=shares, skip_empty=True):
    @exercise("07.4", "a batch shared between the clusters")
    def batch_shares(centres, state, weighting, batch_size):
        centres = np.asarray(centres, dtype=float)
        opened = ~np.isnan(centres).any(axis=1) if skip_empty else np.ones(len(centres), bool)
        counts = np.zeros(len(centres), dtype=int)
        if weighting == "uniform":
            w = np.full(opened.sum(), 1.0 / opened.sum())
        else:
            d = np.sqrt(((centres[opened] - state) ** 2).sum(axis=1))
            formula = weights_of or (normalised if weighting == "normalised" else reciprocal)
            w = formula(d)
        counts[opened] = share(w, batch_size)
        return counts

    return batch_shares


batch_shares = make_batch_shares()


def _fails(check, function, *substrings):
    with pytest.raises(CheckFailed) as error:
        check(function)
    message = str(error.value)
    for substring in substrings:
        assert substring in message, message
    return message


def test_reference_solutions_pass(capsys):
    lesson07.check_normalised_weights(normalised)
    lesson07.check_reciprocal_weights(reciprocal)
    lesson07.check_shares(shares)
    lesson07.check_batch_shares(batch_shares)
    out = capsys.readouterr().out
    for number in ("07.1", "07.2", "07.3", "07.4"):
        assert f"Exercise {number}" in out


@pytest.mark.parametrize(
    "check",
    [
        lesson07.check_normalised_weights,
        lesson07.check_reciprocal_weights,
        lesson07.check_shares,
        lesson07.check_batch_shares,
    ],
)
def test_unfinished_exercise_is_not_done(check):
    @exercise("07.x", "unfinished")
    def unfinished(*args, **kwargs):
        raise NotImplementedError()

    with pytest.raises(ExerciseNotDone, match="not done yet"):
        check(unfinished)


def test_the_package_functions_pass_too():
    from dqn_lessons.memory import largest_remainder_shares, normalised_weights, reciprocal_weights

    lesson07.check_normalised_weights(normalised_weights)
    lesson07.check_reciprocal_weights(reciprocal_weights)
    lesson07.check_shares(largest_remainder_shares)


# ----------------------------------------------------------------------------------------------
# 07.1 normalised weights: wrong answers
# ----------------------------------------------------------------------------------------------


def test_normalised_weights_not_summing_to_one_are_rejected():
    def not_normalised(d):
        return 1.0 - d / d.sum()

    _fails(
        lesson07.check_normalised_weights,
        not_normalised,
        "the lesson's distances",
        "sum to 3",
        "not 1",
        "k - 1",
    )


def test_normalised_weights_not_reversed_are_rejected():
    def fractions(d):
        return d / d.sum()  # sums to 1, but the FAR centres weigh more

    _fails(lesson07.check_normalised_weights, fractions, "the lesson's distances", "1 -")


def test_normalised_weights_nan_on_one_cluster_are_rejected():
    def naive(d):
        reversed_fraction = 1.0 - d / d.sum()
        return reversed_fraction / reversed_fraction.sum()

    _fails(lesson07.check_normalised_weights, naive, "all distances zero", "NaN", "0/0")


def test_normalised_weights_nan_only_on_one_cluster_are_rejected():
    def only_zero_handled(d):
        if d.sum() == 0:
            return np.full(d.size, 1.0 / d.size)
        reversed_fraction = 1.0 - d / d.sum()
        return reversed_fraction / reversed_fraction.sum()

    _fails(lesson07.check_normalised_weights, only_zero_handled, "one cluster", "NaN")


def test_normalised_weights_with_the_wrong_length_are_rejected():
    def scalar(d):
        return 1.0

    _fails(lesson07.check_normalised_weights, scalar, "expected 4 weights")


# ----------------------------------------------------------------------------------------------
# 07.2 reciprocal weights: wrong answers
# ----------------------------------------------------------------------------------------------


def test_unnormalised_reciprocal_weights_are_rejected():
    def inverse_only(d):
        return 1.0 / d

    _fails(
        lesson07.check_reciprocal_weights,
        inverse_only,
        "the lesson's distances",
        "not 1",
        "sum(1/d)",
    )


def test_the_papers_misprinted_denominator_is_rejected():
    def divided_by_sum_of_distances(d):
        return (1.0 / d) / d.sum()

    _fails(
        lesson07.check_reciprocal_weights,
        divided_by_sum_of_distances,
        "the lesson's distances",
        "not by sum(d)",
    )


def test_reciprocal_weights_nan_on_a_zero_distance_are_rejected():
    def naive(d):
        inverse = 1.0 / d
        return inverse / inverse.sum()  # inf / inf = NaN

    _fails(
        lesson07.check_reciprocal_weights,
        naive,
        "a zero distance",
        "NaN or inf",
        "takes ALL the weight",
    )


def test_reciprocal_weights_inf_on_a_zero_distance_are_rejected():
    def inf_kept(d):
        inverse = 1.0 / d
        finite = np.isfinite(inverse)
        return np.where(finite, inverse / inverse[finite].sum(), inverse)

    _fails(lesson07.check_reciprocal_weights, inf_kept, "a zero distance", "NaN or inf")


def test_one_zero_distance_taking_everything_is_rejected():
    def first_zero_only(d):
        if (d == 0).any():
            w = np.zeros(d.size)
            w[np.argmin(d)] = 1.0
            return w
        return reciprocal(d)

    _fails(
        lesson07.check_reciprocal_weights, first_zero_only, "two zero distances", "shared equally"
    )


def test_reciprocal_weights_favouring_far_centres_are_rejected():
    def proportional(d):
        return d / d.sum()

    _fails(lesson07.check_reciprocal_weights, proportional, "the lesson's distances")


# ----------------------------------------------------------------------------------------------
# 07.3 shares: wrong answers
# ----------------------------------------------------------------------------------------------


def test_floored_shares_are_rejected():
    def floored(weights, batch_size):
        w = np.asarray(weights, dtype=float)
        return np.floor(w / w.sum() * batch_size).astype(int)

    _fails(
        lesson07.check_shares,
        floored,
        "3 equal weights",
        "sum to 63",
        "not B = 64",
        "floored shares lose",
    )


def test_rounded_shares_are_rejected():
    def rounded(weights, batch_size):
        w = np.asarray(weights, dtype=float)
        return np.round(w / w.sum() * batch_size).astype(int)

    _fails(lesson07.check_shares, rounded, "3 equal weights", "sum to 63", "rounding each share")


def test_rounded_shares_that_hand_out_too_many_are_rejected():
    def rounded_unless_short(weights, batch_size):  # passes 3 x 21.33, fails 6 x 10.67
        w = np.asarray(weights, dtype=float)
        counts = np.round(w / w.sum() * batch_size).astype(int)
        if counts.sum() < batch_size:
            counts[0] += batch_size - counts.sum()
        return counts

    _fails(lesson07.check_shares, rounded_unless_short, "6 equal weights", "sum to 66", "too many")


def test_ties_to_the_highest_index_are_rejected():
    def reversed_ties(weights, batch_size):
        w = np.asarray(weights, dtype=float)
        raw = w / w.sum() * batch_size
        counts = np.floor(raw).astype(int)
        order = np.argsort(raw - counts)[::-1]
        counts[order[: batch_size - counts.sum()]] += 1
        return counts

    _fails(lesson07.check_shares, reversed_ties, "3 equal weights", "LOWEST index")


def test_left_over_to_the_largest_weight_is_rejected():
    def to_largest_weight(weights, batch_size):
        w = np.asarray(weights, dtype=float)
        counts = np.floor(w / w.sum() * batch_size).astype(int)
        counts[np.argmax(w)] += batch_size - counts.sum()
        return counts

    _fails(lesson07.check_shares, to_largest_weight, "the largest remainder is not", "FRACTIONAL")


def test_unnormalised_weights_are_rejected():
    def not_normalised(weights, batch_size):
        raw = np.asarray(weights, dtype=float) * batch_size  # assumes sum(weights) == 1
        counts = np.floor(raw).astype(int)
        left_over = max(0, batch_size - counts.sum())
        counts[np.argsort(-(raw - counts), kind="stable")[:left_over]] += 1
        return counts

    _fails(
        lesson07.check_shares,
        not_normalised,
        "do not sum to 1",
        "sum to 50",
        "normalise the weights first",
    )


def test_float_shares_with_fractions_are_rejected():
    def fractional(weights, batch_size):
        w = np.asarray(weights, dtype=float)
        return w / w.sum() * batch_size

    _fails(lesson07.check_shares, fractional, "3 equal weights", "integers")


# ----------------------------------------------------------------------------------------------
# 07.4 batch shares: wrong answers
# ----------------------------------------------------------------------------------------------


def test_empty_clusters_in_the_weights_are_rejected():
    _fails(lesson07.check_batch_shares, make_batch_shares(skip_empty=False), "2 of 4 clusters")


def test_floored_batch_shares_are_rejected():
    def floored(weights, batch_size):
        return np.floor(np.asarray(weights) * batch_size).astype(int)

    _fails(lesson07.check_batch_shares, make_batch_shares(share=floored), "5 clusters, uniform")


def test_swapped_weightings_are_rejected():
    @exercise("07.4", "a batch shared between the clusters")
    def swapped(centres, state, weighting, batch_size):
        other = {"normalised": "reciprocal", "reciprocal": "normalised"}.get(weighting, weighting)
        return batch_shares(centres, state, other, batch_size)

    _fails(lesson07.check_batch_shares, swapped, "5 clusters, normalised")


def test_distances_over_centres_squared_are_rejected():
    def squared(d):
        return reciprocal(d**2)

    _fails(
        lesson07.check_batch_shares, make_batch_shares(weights_of=squared), "5 clusters, normalised"
    )
