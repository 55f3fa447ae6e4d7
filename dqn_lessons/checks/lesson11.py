"""Checks for lesson 11 (reading the grid of lesson 10's tasks): the interquartile mean and the
probability of improvement, the two statistics the tables print beside each mean.

- :func:`check_interquartile_mean` (exercise 11.1): ``interquartile_mean(scores) -> float``,
  the mean after ``floor(n / 4)`` runs are trimmed from each end, against
  :func:`dqn_lessons.stats.iqm` (``scipy.stats.trim_mean(scores, 0.25)``) on unsorted runs of
  many lengths (a quarter of n whole and not, too few to trim), with ties, outliers and negative
  scores;
- :func:`check_improvement_probability` (exercise 11.2): ``improvement_probability(variant,
  baseline) -> float``, P(X > Y) + ½ P(X = Y) over all n m pairs, against Mann–Whitney's
  U / (n m) on runs of different lengths, with ties, a variant that wins or loses every pair and
  identical runs.

A failure names the case, the expected and returned value, and the likely mistake: the learner's
function is run on every case, and the typical wrong answer that gives the learner's values on
all of them names its hint (each mistake of the catalogue has its own).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable

import numpy as np

from dqn_lessons.checks import Checker, call
from dqn_lessons.stats import iqm

__all__ = ["check_improvement_probability", "check_interquartile_mean"]


def _as_number(got) -> float | None:
    """``got`` as a float, or None when it is not one number (an array of several, a string)."""
    if isinstance(got, (bool, np.bool_, str)):
        return None
    try:
        array = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return None
    return float(array) if array.size == 1 else None


def _same(a: float | None, b: float | None) -> bool:
    if a is None or b is None:
        return False
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)


def _quietly(function: Callable, *args) -> float | None:
    """The learner's or a variant's value on one case, None when it raises or is not a number
    (an empty mean's NaN stays NaN)."""
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        try:
            return _as_number(function(*(np.array(a, dtype=float) for a in args)))
        except Exception:  # the failing case says how it failed; here we look for a pattern
            return None


def _catalogue_hint(function, cases, right, mistakes, fallback: str) -> str:
    """The hint of the catalogued mistake whose values equal the learner's on every case."""
    answers = [_quietly(function, *args) for _, *args in cases]
    truth = [_quietly(right, *args) for _, *args in cases]
    for hint, variant in mistakes:
        pattern = [_quietly(variant, *args) for _, *args in cases]
        if all(map(_same, pattern, answers)) and not all(map(_same, pattern, truth)):
            return hint
    return fallback


def _run_cases(check: Checker, function, cases, right, mistakes, fallback, what: str) -> None:
    for label, *args in cases:
        got = call(check, label, function, *(np.array(a, dtype=float) for a in args))
        value = _as_number(got)
        expected = _quietly(right, *args)
        if value is None:
            shown = repr(got) if len(repr(got)) < 120 else repr(got)[:120] + " …"
            check.fail(
                label,
                f"expected one number ({what} {expected:.6g}), got {shown}",
                f"return one number, a float: {what}",
            )
        if not _same(value, expected):
            check.fail(
                label,
                f"expected {what} {expected:.6g}, got {value:.6g}",
                _catalogue_hint(function, cases, right, mistakes, fallback),
            )
        check.passed.append(label)


# ----------------------------------------------------------------------------------------------
# 11.1 The interquartile mean
# ----------------------------------------------------------------------------------------------


def _iqm(scores) -> float:
    return iqm(scores)


def _trimmed(scores, cut: int) -> np.ndarray:
    ordered = np.sort(scores)
    return ordered[cut : len(ordered) - cut]


IQM_CASES = [
    # (label, scores): unsorted; the lengths tell floor, round and ceil of n / 4 apart
    (
        "10 runs in seed order, one collapsed: [112.9, -614.9, 52.8, 146.6, 106.8, 147.4, -79.9, "
        "126.3, 75.2, 47.9]",
        [112.9, -614.9, 52.8, 146.6, 106.8, 147.4, -79.9, 126.3, 75.2, 47.9],
    ),
    ("8 runs (a quarter is 2): [5, 1, 7, 3, 8, 2, 6, 4]", [5, 1, 7, 3, 8, 2, 6, 4]),
    ("7 runs (a quarter is 1.75): [30, -2, 11, 4, 100, 9, 5]", [30, -2, 11, 4, 100, 9, 5]),
    (
        "13 runs (a quarter is 3.25): [9, 1, 12, 5, 13, 3, 7, 11, 2, 8, 10, 4, 6]",
        [9, 1, 12, 5, 13, 3, 7, 11, 2, 8, 10, 4, 6],
    ),
    ("6 runs (a quarter is 1.5): [-3, 40, -1, 6, 0, 2]", [-3, 40, -1, 6, 0, 2]),
    ("3 runs (too few to trim): [-200, -120, -130]", [-200, -120, -130]),
    ("1 run: [-85.4]", [-85.4]),
    (
        "9 negative scores with ties: [-90, -85, -85, -85, -200, -84, -85, -60, -88]",
        [-90, -85, -85, -85, -200, -84, -85, -60, -88],
    ),
]


def _iqm_mistakes() -> list[tuple[str, Callable]]:
    def unsorted(s):
        cut = len(s) // 4
        return float(s[cut : len(s) - cut].mean())

    def rounded(s):
        return float(_trimmed(s, round(len(s) / 4)).mean())

    def ceiled(s):
        return float(_trimmed(s, math.ceil(len(s) / 4)).mean())

    def plain_mean(s):
        return float(s.mean())

    def median(s):
        return float(np.median(s))

    def low_end_only(s):
        return float(np.sort(s)[len(s) // 4 :].mean())

    def quarter_in_total(s):
        return float(_trimmed(s, len(s) // 8).mean())

    def percentile_window(s):
        low, high = np.percentile(s, [25, 75])
        return float(s[(s >= low) & (s <= high)].mean())

    def divided_by_n(s):
        return float(_trimmed(s, len(s) // 4).sum() / len(s))

    return [
        (
            "sort the scores first: trimming by position in the order given drops whichever runs "
            "came first and last, not the lowest and the highest",
            unsorted,
        ),
        (
            "the number trimmed from each end is n / 4 rounded DOWN: rounding to the nearest "
            "trims one too many when the quarter's fraction is a half or more (7 runs: 1, not 2)",
            rounded,
        ),
        (
            "the number trimmed from each end is n / 4 rounded down, never up (of 10 runs 2 "
            "from each end, not 3)",
            ceiled,
        ),
        (
            "trim before you average: the plain mean keeps the lowest and highest runs, so one "
            "collapsed run still pulls it",
            plain_mean,
        ),
        (
            "average ALL the runs left after trimming; the middle one alone is the median",
            median,
        ),
        ("trim both ends, the highest runs as well as the lowest", low_end_only),
        (
            "trim n / 4 (rounded down) from EACH end, not a quarter of the runs in all",
            quarter_in_total,
        ),
        (
            "trim a number of runs: the values between the 25th and 75th percentiles are another "
            "set (of 10 runs, 4 rather than 6)",
            percentile_window,
        ),
        (
            "divide by the number of runs LEFT after trimming, not by all n: it is their mean",
            divided_by_n,
        ),
    ]


IQM_MISTAKES = _iqm_mistakes()
"""(hint, typical wrong answer) of exercise 11.1: each gives its own pattern over IQM_CASES."""

_IQM_FALLBACK = (
    "order the scores, drop a quarter of n (rounded down) from each end, and average the rest; "
    "with fewer than 4 runs nothing is dropped"
)


def check_interquartile_mean(function: Callable) -> None:
    """Check exercise 11.1, ``interquartile_mean(scores) -> float``.

    The IQM of run scores in any order: sorted, ``floor(n / 4)`` trimmed from each end, the rest
    averaged (:func:`dqn_lessons.stats.iqm`). Cases: 10 runs with one collapsed run, 8 (a whole
    quarter), 7, 13 and 6 (a quarter with a fraction: rounding down, to the nearest and up
    differ), 3 and 1 (nothing trimmed), and 9 negative scores with ties; none sorted.

    Args:
        function: the learner's ``interquartile_mean`` (a float array in, a float out).

    Raises:
        CheckFailed: naming the case, the expected and returned IQM, and the likely mistake
            (no sorting, the wrong rounding, the plain mean, the median, one end only, the
            percentile window, the wrong divisor).
    """
    check = Checker("11.1", "the interquartile mean")
    _run_cases(check, function, IQM_CASES, _iqm, IQM_MISTAKES, _IQM_FALLBACK, "the IQM")
    check.done()


# ----------------------------------------------------------------------------------------------
# 11.2 The probability of improvement
# ----------------------------------------------------------------------------------------------


def _improvement(variant, baseline) -> float:
    """Mann–Whitney's U of (variant, baseline) over n m: P(X > Y) + ½ P(X = Y)."""
    from scipy.stats import mannwhitneyu

    variant, baseline = np.asarray(variant, float), np.asarray(baseline, float)
    return float(mannwhitneyu(variant, baseline).statistic / (len(variant) * len(baseline)))


IMPROVEMENT_CASES = [
    # (label, variant, baseline)
    ("3 against 2 runs, every variant run wins: [3, 4, 5] vs [1, 2]", [3, 4, 5], [1, 2]),
    ("identical runs: [1, 2, 3] vs [1, 2, 3]", [1, 2, 3], [1, 2, 3]),
    ("4 against 3 runs with ties between them: [5, 1, 4, 4] vs [2, 4, 3]", [5, 1, 4, 4], [2, 4, 3]),
    ("2 against 3 runs, every variant run loses: [1, 2] vs [7, 5, 6]", [1, 2], [7, 5, 6]),
    (
        "5 against 8 runs, unsorted, ties: [-85, -90, -84, -85, -88] vs "
        "[-86, -85, -83, -89, -84, -87, -85, -91]",
        [-85, -90, -84, -85, -88],
        [-86, -85, -83, -89, -84, -87, -85, -91],
    ),
    (
        "6 against 4 runs, one collapsed: [120, 95, -615, 140, 110, 101] vs [100, 130, 90, 125]",
        [120, 95, -615, 140, 110, 101],
        [100, 130, 90, 125],
    ),
]


MEANS_HINT = "compare runs pair by pair and count; comparing the two means gives only 0, ½ or 1"


def _improvement_mistakes() -> list[tuple[str, Callable]]:
    def pairs(x, y):
        return x[:, None], y[None, :]

    def ties_lose(x, y):
        a, b = pairs(x, y)
        return float((a > b).mean())

    def ties_win(x, y):
        a, b = pairs(x, y)
        return float((a >= b).mean())

    def swapped(x, y):
        a, b = pairs(y, x)
        return float(((a > b) + 0.5 * (a == b)).mean())

    def by_seed(x, y):
        k = min(len(x), len(y))
        a, b = x[:k], y[:k]
        return float(((a > b) + 0.5 * (a == b)).mean())

    def means(x, y):
        return 1.0 if x.mean() > y.mean() else 0.5 if x.mean() == y.mean() else 0.0

    def means_strict(x, y):
        return float(x.mean() > y.mean())

    def not_divided(x, y):
        a, b = pairs(x, y)
        return float(((a > b) + 0.5 * (a == b)).sum())

    def by_n_plus_m(x, y):
        a, b = pairs(x, y)
        return float(((a > b) + 0.5 * (a == b)).sum() / (len(x) + len(y)))

    def by_n(x, y):
        a, b = pairs(x, y)
        return float(((a > b) + 0.5 * (a == b)).sum() / len(x))

    def against_median(x, y):
        m = np.median(y)
        return float(((x > m) + 0.5 * (x == m)).mean())

    return [
        ("a tie counts one HALF, not nothing (identical runs give ½, not 0)", ties_lose),
        ("a tie counts one half, not a whole win (identical runs give ½, not 1)", ties_win),
        (
            "the first argument is the variant: count how often ITS run beats the baseline's "
            "(you counted the baseline's wins)",
            swapped,
        ),
        (
            "every run of the variant meets EVERY run of the baseline (n m pairs), not only the "
            "baseline run of the same index: the runs are not paired",
            by_seed,
        ),
        (MEANS_HINT, means),
        (MEANS_HINT, means_strict),
        ("return a share, not a count: divide the wins by the number of pairs", not_divided),
        ("the number of pairs is n × m, not n + m", by_n_plus_m),
        (
            "divide by the number of pairs n × m, not by n: each variant run meets m baseline runs",
            by_n,
        ),
        (
            "compare with every baseline run, not with one summary of them (the median)",
            against_median,
        ),
    ]


IMPROVEMENT_MISTAKES = _improvement_mistakes()
"""(hint, typical wrong answer) of exercise 11.2: each gives its own pattern over the cases."""

_IMPROVEMENT_FALLBACK = (
    "over all n × m pairs of one variant run and one baseline run, count 1 for each pair the "
    "variant's run wins and ½ for each tie, then divide by the number of pairs"
)


def check_improvement_probability(function: Callable) -> None:
    """Check exercise 11.2, ``improvement_probability(variant, baseline) -> float``.

    P(X > Y) + ½ P(X = Y) over all n m pairs of a variant run X and a baseline run Y, against
    Mann–Whitney's U / (n m). Cases: a variant that wins every pair (3 against 2 runs), identical
    runs (½), ties between the arrays (4 against 3), a variant that loses every pair (2 against
    3), 5 against 8 unsorted runs with ties, and a variant with one collapsed run (6 against 4).

    Args:
        function: the learner's ``improvement_probability`` (two float arrays in, a float out).

    Raises:
        CheckFailed: naming the case, the expected and returned probability, and the likely
            mistake (ties as losses or wins, the arguments swapped, runs paired by index, the
            means compared, a count, the wrong number of pairs, the baseline's median).
    """
    check = Checker("11.2", "the probability of improvement")
    _run_cases(
        check,
        function,
        IMPROVEMENT_CASES,
        _improvement,
        IMPROVEMENT_MISTAKES,
        _IMPROVEMENT_FALLBACK,
        "P(X > Y)",
    )
    check.done()
