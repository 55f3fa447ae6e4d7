"""Lesson 11's checks accept the reference solutions and reject the typical wrong answers, each
with its own hint."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dqn_lessons.checks import CheckFailed, ExerciseNotDone, exercise
from dqn_lessons.checks import lesson11 as checks
from dqn_lessons.stats import iqm, probability_of_improvement

# --------------------------------------------------------------------------- 11.1


def interquartile_mean(scores):
    """The reference solution, as in the notebook."""
    ordered = np.sort(np.asarray(scores, dtype=float))
    cut = len(ordered) // 4
    return float(ordered[cut : len(ordered) - cut].mean())


def iqm_by_loop(scores):
    """Also right: a loop over the sorted list, returning a numpy float."""
    ordered = sorted(scores)
    cut = len(ordered) // 4
    kept = ordered[cut : len(ordered) - cut]
    return np.float64(sum(kept) / len(kept))


def iqm_unsorted(scores):
    cut = len(scores) // 4
    return float(scores[cut : len(scores) - cut].mean())


def iqm_rounded(scores):
    ordered = np.sort(scores)
    cut = round(len(scores) / 4)
    return float(ordered[cut : len(ordered) - cut].mean())


def iqm_ceiled(scores):
    ordered = np.sort(scores)
    cut = math.ceil(len(scores) / 4)
    return float(ordered[cut : len(ordered) - cut].mean())


def iqm_plain_mean(scores):
    return float(np.mean(scores))


def iqm_median(scores):
    return float(np.median(scores))


def iqm_low_end_only(scores):
    return float(np.sort(scores)[len(scores) // 4 :].mean())


def iqm_quarter_in_total(scores):
    ordered = np.sort(scores)
    cut = len(scores) // 8
    return float(ordered[cut : len(ordered) - cut].mean())


def iqm_percentiles(scores):
    low, high = np.percentile(scores, [25, 75])
    return float(scores[(scores >= low) & (scores <= high)].mean())


def iqm_divided_by_n(scores):
    ordered = np.sort(scores)
    cut = len(scores) // 4
    return float(ordered[cut : len(ordered) - cut].sum() / len(scores))


def iqm_returns_the_runs(scores):
    ordered = np.sort(scores)
    cut = len(scores) // 4
    return ordered[cut : len(ordered) - cut]


def test_reference_iqm_passes(capsys):
    checks.check_interquartile_mean(interquartile_mean)
    out = capsys.readouterr().out
    assert "Exercise 11.1" in out and "all 8 checks passed" in out


def test_another_right_iqm_passes():
    checks.check_interquartile_mean(iqm_by_loop)


def test_the_reference_is_the_packages_iqm():
    """What the lesson says: stats.iqm trims floor(n / 4) from each end (2 of 10)."""
    rng = np.random.default_rng(11)
    for n in range(1, 30):
        scores = rng.normal(size=n)
        assert math.isclose(interquartile_mean(scores), iqm(scores), rel_tol=1e-12), n
    assert iqm(np.arange(10.0)) == np.arange(2.0, 8.0).mean()


IQM_MISTAKES = [
    (iqm_unsorted, "10 runs in seed order", "sort the scores first"),
    (iqm_rounded, "7 runs", "rounding to the nearest"),
    (iqm_ceiled, "10 runs in seed order", "never up"),
    (iqm_plain_mean, "10 runs in seed order", "trim before you average"),
    (iqm_median, "10 runs in seed order", "the middle one alone is the median"),
    (iqm_low_end_only, "10 runs in seed order", "trim both ends"),
    (iqm_quarter_in_total, "10 runs in seed order", "not a quarter of the runs in all"),
    (iqm_percentiles, "10 runs in seed order", "25th and 75th percentiles"),
    (iqm_divided_by_n, "10 runs in seed order", "divide by the number of runs LEFT"),
    (iqm_returns_the_runs, "10 runs in seed order", "return one number"),
]


@pytest.mark.parametrize(("wrong", "case", "hint"), IQM_MISTAKES)
def test_wrong_iqms_are_rejected(wrong, case, hint):
    with pytest.raises(CheckFailed) as failure:
        checks.check_interquartile_mean(wrong)
    message = str(failure.value)
    assert case in message and hint in message, message
    assert "expected" in message and "got" in message, message


def test_the_catalogue_of_the_check_is_the_tests():
    """Every hint of the check's catalogue is asserted above, by a mistake of its own."""
    hints = [hint for hint, _ in checks.IQM_MISTAKES]
    for hint in hints:
        assert sum(expected in hint for _, _, expected in IQM_MISTAKES) == 1, hint


# --------------------------------------------------------------------------- 11.2


def improvement_probability(variant, baseline):
    """The reference solution, as in the notebook."""
    x = np.asarray(variant, dtype=float)[:, None]
    y = np.asarray(baseline, dtype=float)[None, :]
    return float(((x > y) + 0.5 * (x == y)).mean())


def improvement_by_loops(variant, baseline):
    """Also right: two loops and a count."""
    wins = 0.0
    for x in variant:
        for y in baseline:
            wins += 1.0 if x > y else 0.5 if x == y else 0.0
    return wins / (len(variant) * len(baseline))


def ties_lose(variant, baseline):
    return float((variant[:, None] > baseline[None, :]).mean())


def ties_win(variant, baseline):
    return float((variant[:, None] >= baseline[None, :]).mean())


def swapped(variant, baseline):
    return improvement_probability(baseline, variant)


def paired_by_seed(variant, baseline):
    k = min(len(variant), len(baseline))
    x, y = variant[:k], baseline[:k]
    return float(((x > y) + 0.5 * (x == y)).mean())


def means_compared(variant, baseline):
    return float(variant.mean() > baseline.mean())


def a_count(variant, baseline):
    return improvement_probability(variant, baseline) * len(variant) * len(baseline)


def over_n_plus_m(variant, baseline):
    return a_count(variant, baseline) / (len(variant) + len(baseline))


def over_n(variant, baseline):
    return a_count(variant, baseline) / len(variant)


def against_the_median(variant, baseline):
    m = np.median(baseline)
    return float(((variant > m) + 0.5 * (variant == m)).mean())


def test_reference_improvement_passes(capsys):
    checks.check_improvement_probability(improvement_probability)
    out = capsys.readouterr().out
    assert "Exercise 11.2" in out and "all 6 checks passed" in out


def test_another_right_improvement_passes():
    checks.check_improvement_probability(improvement_by_loops)


def test_the_reference_is_the_packages_probability():
    rng = np.random.default_rng(12)
    for n, m in [(10, 10), (3, 7), (8, 2)]:
        x, y = rng.integers(0, 5, size=n), rng.integers(0, 5, size=m)
        estimate = probability_of_improvement(x, y, n_resamples=200).estimate
        assert math.isclose(improvement_probability(x, y), estimate, rel_tol=1e-12)


IMPROVEMENT_MISTAKES = [
    (ties_lose, "identical runs", "not nothing"),
    (ties_win, "identical runs", "not a whole win"),
    (swapped, "every variant run wins", "you counted the baseline's wins"),
    (paired_by_seed, "4 against 3 runs", "the runs are not paired"),
    (means_compared, "identical runs", "comparing the two means"),
    (a_count, "3 against 2 runs", "return a share, not a count"),
    (over_n_plus_m, "3 against 2 runs", "not n + m"),
    (over_n, "3 against 2 runs", "each variant run meets m baseline runs"),
    (against_the_median, "4 against 3 runs", "the median"),
]


@pytest.mark.parametrize(("wrong", "case", "hint"), IMPROVEMENT_MISTAKES)
def test_wrong_improvements_are_rejected(wrong, case, hint):
    with pytest.raises(CheckFailed) as failure:
        checks.check_improvement_probability(wrong)
    message = str(failure.value)
    assert case in message and hint in message, message


def test_the_improvement_catalogue_of_the_check_is_the_tests():
    for hint, _ in checks.IMPROVEMENT_MISTAKES:
        assert sum(expected in hint for _, _, expected in IMPROVEMENT_MISTAKES) == 1, hint


# --------------------------------------------------------------------------- both


@pytest.mark.parametrize("catalogue", [IQM_MISTAKES, IMPROVEMENT_MISTAKES], ids=["11.1", "11.2"])
def test_each_catalogued_mistake_has_its_own_hint(catalogue):
    hints = [hint for _, _, hint in catalogue]
    assert len(catalogue) >= 5 and len(set(hints)) == len(hints)


@pytest.mark.parametrize(
    ("check", "odd"),
    [
        (checks.check_interquartile_mean, lambda s: float(np.cos(s).sum())),
        (checks.check_improvement_probability, lambda x, y: 0.123),
    ],
    ids=["11.1", "11.2"],
)
def test_no_hint_is_the_solution_line(check, odd):
    """A wrong answer no catalogue knows gets the general hint, in words, not the solution."""
    with pytest.raises(CheckFailed) as failure:
        check(odd)
    hint = str(failure.value).split("Hint:")[1]
    for code in ("np.sort", "// 4", "[:, None]", ".mean()", "len(ordered)", "(x == y)"):
        assert code not in hint, hint


def test_an_error_in_the_learners_code_shows_its_line():
    def broken(scores):
        return scores.nosuchmethod()

    with pytest.raises(CheckFailed, match="AttributeError.*\n.*line .* of `broken`"):
        checks.check_interquartile_mean(broken)


@pytest.mark.parametrize(
    "check", [checks.check_interquartile_mean, checks.check_improvement_probability]
)
def test_unfinished_exercises_raise_exercise_not_done(check):
    @exercise("11.x", "unfinished")
    def unfinished(*args):
        raise NotImplementedError()

    with pytest.raises(ExerciseNotDone):
        check(unfinished)
