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


def resamples_ignored(scores, confidence=0.95, n_resamples=10_000, seed=0):
    return bootstrap_mean_ci(scores, confidence, 10_000, seed)


def test_reference_bootstrap_passes(capsys):
    checks.check_bootstrap_ci(bootstrap_mean_ci)
    assert "all" in capsys.readouterr().out


def test_another_correct_bootstrap_passes():
    checks.check_bootstrap_ci(with_choice)


BOOTSTRAP_MISTAKES = [
    (without_replacement, "10 run scores", "WITHOUT replacement"),
    (percentiles_of_scores, "10 run scores", "resample MEANS"),
    (tail_not_halved, "10 run scores", "too narrow"),
    (fixed_95, "8 skewed run scores, 90 %", "that is the 95 % interval"),
    (normal_interval, "8 skewed run scores", "symmetric about the mean"),
    (resamples_ignored, "a single resample", "use the `n_resamples` argument"),
    (unseeded, "the same seed twice", "from the `seed` argument, once per call"),
    (seed_ignored, "another seed", "seed matters"),
    (one_run_accepted, "a single run", "Raise ValueError"),
]


@pytest.mark.parametrize(("wrong", "case", "hint"), BOOTSTRAP_MISTAKES)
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


def iqm_ceil(scores):
    x = np.sort(np.asarray(scores, dtype=float))
    cut = int(np.ceil(x.size / 4))
    return float(x[cut : x.size - cut].mean()) if x.size > 2 * cut else float(x.mean())


def iqm_one_end(scores):
    x = np.sort(np.asarray(scores, dtype=float))
    return float(x[x.size // 4 :].mean())


def test_reference_iqm_passes():
    checks.check_iqm(interquartile_mean)


IQM_MISTAKES = [
    (np.mean, "10 unsorted runs", "nothing was cut"),
    (iqm_not_sorted, "10 unsorted runs", "the runs arrive in seed order"),
    (iqm_by_percentile, "10 unsorted runs", "np.percentile"),
    (iqm_rounded, "7 runs", "not round"),
    (iqm_ceil, "10 unsorted runs", "not ceil"),
    (iqm_exact_half, "10 unsorted runs", "the middle 6"),
    (iqm_one_end, "10 unsorted runs", "cut from BOTH ends"),
    (np.median, "10 unsorted runs", "that is the median"),
]


@pytest.mark.parametrize(("wrong", "case", "hint"), IQM_MISTAKES)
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


def divided_by_runs(x, y):
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    wins = (x[:, None] > y[None, :]).sum() + 0.5 * (x[:, None] == y[None, :]).sum()
    return float(wins / x.size)


def means_compared(x, y):
    return float(np.mean(x) > np.mean(y))


def test_reference_improvement_passes():
    checks.check_probability_of_improvement(probability_of_improvement)


def paired_when_possible(x, y):
    return paired(x, y) if len(x) == len(y) else probability_of_improvement(x, y)


IMPROVEMENT_MISTAKES = [
    (ties_ignored, "identical samples", "ties count half"),
    (ties_as_wins, "identical samples", "half a win"),
    (swapped, "every run of x better", "swapped"),
    (paired, "every run of x worse: 2 runs against 3", "different lengths"),
    (paired_when_possible, "not paired by seed", "the seeds are not paired"),
    (divided_by_runs, "every run of x better", "number of PAIRS"),
    (means_compared, "identical samples", "compare runs, not means"),
]


@pytest.mark.parametrize(("wrong", "case", "hint"), IMPROVEMENT_MISTAKES)
def test_wrong_improvements_are_rejected(wrong, case, hint):
    with pytest.raises(CheckFailed) as failure:
        checks.check_probability_of_improvement(wrong)
    message = str(failure.value)
    assert case in message and hint in message, message


@pytest.mark.parametrize(
    "catalogue",
    [BOOTSTRAP_MISTAKES, IQM_MISTAKES, IMPROVEMENT_MISTAKES],
    ids=["08.1", "08.2", "08.3"],
)
def test_each_catalogued_mistake_has_its_own_hint(catalogue):
    hints = [hint for _, _, hint in catalogue]
    assert len(catalogue) >= 5 and len(set(hints)) == len(hints)
    for wrong, _, hint in catalogue:
        others = [h for h in hints if h != hint]
        check = {
            id(BOOTSTRAP_MISTAKES): checks.check_bootstrap_ci,
            id(IQM_MISTAKES): checks.check_iqm,
            id(IMPROVEMENT_MISTAKES): checks.check_probability_of_improvement,
        }[id(catalogue)]
        with pytest.raises(CheckFailed) as failure:
            check(wrong)
        message = str(failure.value)
        assert hint in message, (wrong.__name__, message)
        if catalogue is not IQM_MISTAKES:
            # 08.2 names every recipe that gives the same wrong value on the failing case (on
            # 7 runs, round, ceil, "exactly n/2" and the percentile recipe all keep the
            # middle 3), so only there may a message carry another mistake's hint as well
            assert not [h for h in others if h in message], (wrong.__name__, message)


def test_an_error_in_the_learners_code_shows_their_line():
    def broken(x, y):
        x = np.asarray(x)
        return float(np.mean(x[:, None] > np.asarray(y)[None, :, None].T))  # a shape error

    def raises_type_error(scores, confidence=0.95, n_resamples=10_000, seed=0):
        if len(scores) < 2:
            raise TypeError("one run")  # not the ValueError asked for
        return bootstrap_mean_ci(scores, confidence, n_resamples, seed)

    for check, function, line in (
        (checks.check_probability_of_improvement, broken, "return float(np.mean("),
        (checks.check_bootstrap_ci, raises_type_error, 'raise TypeError("one run")'),
        (checks.check_iqm, lambda scores: scores.no_such_method(), "no_such_method"),
    ):
        with pytest.raises(CheckFailed) as failure:
            check(function)
        assert "your function raised" in str(failure.value), str(failure.value)
        assert line in str(failure.value), str(failure.value)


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
