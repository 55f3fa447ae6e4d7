"""Lesson 08's checks accept the reference solutions and reject the typical wrong answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dqn_lessons.checks import CheckFailed, ExerciseNotDone, exercise
from dqn_lessons.checks import lesson08 as checks

# --------------------------------------------------------------------------- 08.1


def bootstrap_mean_ci(scores, confidence=0.95, n_resamples=10_000, seed=0):
    """The reference solution, as in the notebook."""
    scores = np.asarray(scores, dtype=float)
    if scores.size < 2:
        raise ValueError(f"need at least 2 runs for a confidence interval, got {scores.size}")
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, scores.size, size=(n_resamples, scores.size))
    means = scores[picks].mean(axis=1)
    tail = 100 * (1 - confidence) / 2
    low, high = np.percentile(means, [tail, 100 - tail])
    return float(low), float(high)


def with_choice(scores, confidence=0.95, n_resamples=10_000, seed=0):
    """Another correct solution: other draws (rng.choice), the same interval up to noise."""
    scores = np.asarray(scores, dtype=float)
    if scores.size < 2:
        raise ValueError("need two runs")
    rng = np.random.default_rng(seed)
    means = np.array([rng.choice(scores, scores.size).mean() for _ in range(n_resamples)])
    return tuple(np.quantile(means, [(1 - confidence) / 2, (1 + confidence) / 2]))


def without_replacement(scores, confidence=0.95, n_resamples=10_000, seed=0):
    scores = np.asarray(scores, dtype=float)
    if scores.size < 2:
        raise ValueError("need two runs")
    rng = np.random.default_rng(seed)
    means = np.array([rng.permutation(scores).mean() for _ in range(n_resamples)])
    tail = 100 * (1 - confidence) / 2
    return tuple(np.percentile(means, [tail, 100 - tail]))


def percentiles_of_scores(scores, confidence=0.95, n_resamples=10_000, seed=0):
    scores = np.asarray(scores, dtype=float)
    if scores.size < 2:
        raise ValueError("need two runs")
    rng = np.random.default_rng(seed)
    draws = scores[rng.integers(0, scores.size, size=n_resamples)]  # one draw, not n
    tail = 100 * (1 - confidence) / 2
    return tuple(np.percentile(draws, [tail, 100 - tail]))


def tail_not_halved(scores, confidence=0.95, n_resamples=10_000, seed=0):
    scores = np.asarray(scores, dtype=float)
    if scores.size < 2:
        raise ValueError("need two runs")
    rng = np.random.default_rng(seed)
    means = scores[rng.integers(0, scores.size, size=(n_resamples, scores.size))].mean(axis=1)
    return tuple(np.percentile(means, [100 * (1 - confidence), 100 * confidence]))


def fixed_95(scores, confidence=0.95, n_resamples=10_000, seed=0):
    return bootstrap_mean_ci(scores, 0.95, n_resamples, seed)


def unseeded(scores, confidence=0.95, n_resamples=10_000, seed=0):
    return bootstrap_mean_ci(scores, confidence, n_resamples, seed=None)


def seed_ignored(scores, confidence=0.95, n_resamples=10_000, seed=0):
    return bootstrap_mean_ci(scores, confidence, n_resamples, seed=0)


def one_run_accepted(scores, confidence=0.95, n_resamples=10_000, seed=0):
    scores = np.asarray(scores, dtype=float)
    if scores.size == 1:
        return float(scores[0]), float(scores[0])
    return bootstrap_mean_ci(scores, confidence, n_resamples, seed)


def normal_interval(scores, confidence=0.95, n_resamples=10_000, seed=0):
    scores = np.asarray(scores, dtype=float)
    if scores.size < 2:
        raise ValueError("need two runs")
    half = (
        1.96 * scores.std() / math.sqrt(scores.size)
        if confidence == 0.95
        else (1.645 * scores.std() / math.sqrt(scores.size))
    )
    return scores.mean() - half, scores.mean() + half


def test_reference_bootstrap_passes(capsys):
    checks.check_bootstrap_ci(bootstrap_mean_ci)
    assert "all" in capsys.readouterr().out


def test_another_correct_bootstrap_passes():
    checks.check_bootstrap_ci(with_choice)


@pytest.mark.parametrize(
    ("wrong", "case", "hint"),
    [
        (without_replacement, "10 run scores", "WITHOUT replacement"),
        (percentiles_of_scores, "10 run scores", "resample MEANS"),
        (tail_not_halved, "10 run scores", "too narrow"),
        (fixed_95, "8 skewed run scores, 90 %", "confidence"),
        (unseeded, "the same seed twice", "default_rng(seed)"),
        (seed_ignored, "another seed", "seed matters"),
        (one_run_accepted, "a single run", "Raise ValueError"),
        (normal_interval, "8 skewed run scores", "percentile"),
    ],
)
def test_wrong_bootstraps_are_rejected(wrong, case, hint):
    with pytest.raises(CheckFailed) as failure:
        checks.check_bootstrap_ci(wrong)
    message = str(failure.value)
    assert case in message and hint in message, message


# --------------------------------------------------------------------------- 08.2


def interquartile_mean(scores):
    """The reference solution, as in the notebook."""
    x = np.sort(np.asarray(scores, dtype=float))
    cut = x.size // 4
    return float(x[cut : x.size - cut].mean())


def iqm_not_sorted(scores):
    x = np.asarray(scores, dtype=float)
    cut = x.size // 4
    return float(x[cut : x.size - cut].mean())


def iqm_by_percentile(scores):
    x = np.asarray(scores, dtype=float)
    q1, q3 = np.percentile(x, [25, 75])
    return float(x[(x >= q1) & (x <= q3)].mean())


def iqm_rounded(scores):
    x = np.sort(np.asarray(scores, dtype=float))
    cut = round(x.size / 4)
    return float(x[cut : x.size - cut].mean())


def iqm_exact_half(scores):
    x = np.sort(np.asarray(scores, dtype=float))
    half = max(1, x.size // 2)
    start = (x.size - half) // 2
    return float(x[start : start + half].mean())


def test_reference_iqm_passes():
    checks.check_iqm(interquartile_mean)


@pytest.mark.parametrize(
    ("wrong", "case", "hint"),
    [
        (np.mean, "10 unsorted runs", "nothing was cut"),
        (iqm_not_sorted, "10 unsorted runs", "sort"),
        (iqm_by_percentile, "10 unsorted runs", "np.percentile"),
        (iqm_rounded, "7 runs", "not round"),
        (iqm_exact_half, "10 unsorted runs", "the middle 6"),
    ],
)
def test_wrong_iqms_are_rejected(wrong, case, hint):
    with pytest.raises(CheckFailed) as failure:
        checks.check_iqm(wrong)
    message = str(failure.value)
    assert case in message and hint in message, message


# --------------------------------------------------------------------------- 08.3


def probability_of_improvement(x, y):
    """The reference solution, as in the notebook."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    wins = x[:, None] > y[None, :]
    ties = x[:, None] == y[None, :]
    return float((wins.sum() + 0.5 * ties.sum()) / (x.size * y.size))


def ties_ignored(x, y):
    x, y = np.asarray(x), np.asarray(y)
    return float(np.mean(x[:, None] > y[None, :]))


def ties_as_wins(x, y):
    x, y = np.asarray(x), np.asarray(y)
    return float(np.mean(x[:, None] >= y[None, :]))


def swapped(x, y):
    return probability_of_improvement(y, x)


def paired(x, y):
    x, y = np.asarray(x), np.asarray(y)
    return float(np.mean(x > y) + 0.5 * np.mean(x == y))


def test_reference_improvement_passes():
    checks.check_probability_of_improvement(probability_of_improvement)


@pytest.mark.parametrize(
    ("wrong", "case", "hint"),
    [
        (ties_ignored, "identical samples", "ties count half"),
        (ties_as_wins, "identical samples", "half a win"),
        (swapped, "every run of x better", "swapped"),
        (paired, "every run of x worse: 2 runs against 3", "different lengths"),
    ],
)
def test_wrong_improvements_are_rejected(wrong, case, hint):
    with pytest.raises(CheckFailed) as failure:
        checks.check_probability_of_improvement(wrong)
    message = str(failure.value)
    assert case in message and hint in message, message


def test_paired_runs_are_rejected_on_equal_sizes_too():
    def paired_when_possible(x, y):
        return paired(x, y) if len(x) == len(y) else probability_of_improvement(x, y)

    with pytest.raises(CheckFailed) as failure:
        checks.check_probability_of_improvement(paired_when_possible)
    assert "not paired by seed" in str(failure.value) and "all n·m pairs" in str(failure.value)


# --------------------------------------------------------------------------- unfinished


@pytest.mark.parametrize(
    "check",
    [checks.check_bootstrap_ci, checks.check_iqm, checks.check_probability_of_improvement],
)
def test_unfinished_exercises_raise_exercise_not_done(check):
    @exercise("08.x", "unfinished")
    def unfinished(*args):
        raise NotImplementedError()

    with pytest.raises(ExerciseNotDone):
        check(unfinished)


@pytest.mark.parametrize("shift", range(12))
def test_a_correct_bootstrap_passes_with_any_seed_and_any_way_of_drawing(shift):
    """The Monte-Carlo tolerance is wide enough that a correct interval passes whatever its
    draws: another seed, or resamples drawn with ``rng.choice`` instead of ``rng.integers``
    (before, the skewed case's upper end failed a correct but unseeded answer now and then)."""

    def other_seed(scores, confidence=0.95, n_resamples=10_000, seed=0):
        return bootstrap_mean_ci(scores, confidence, n_resamples, seed + 1_000 * (shift + 1))

    def with_choice(scores, confidence=0.95, n_resamples=10_000, seed=0):
        scores = np.asarray(scores, dtype=float)
        if scores.size < 2:
            raise ValueError("scores: at least two runs")
        rng = np.random.default_rng([seed, shift])
        means = rng.choice(scores, size=(n_resamples, scores.size)).mean(axis=1)
        tails = [100 * (1 - confidence) / 2, 100 * (1 + confidence) / 2]
        low, high = np.percentile(means, tails)
        return float(low), float(high)

    checks.check_bootstrap_ci(other_seed)
    checks.check_bootstrap_ci(with_choice)
