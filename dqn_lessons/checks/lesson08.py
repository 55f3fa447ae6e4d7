"""Checks for lesson 08 (reproducing the paper): a bootstrap interval, the IQM, P(improvement).

Each check runs the learner's function on several cases and compares it with
:mod:`dqn_lessons.stats`, the package's implementation:

- :func:`check_bootstrap_ci` (exercise 08.1): the percentile bootstrap interval of a mean,
  against ``mean_ci(..., method="percentile")`` within a Monte-Carlo tolerance;
- :func:`check_iqm` (exercise 08.2): the interquartile mean, against :func:`~dqn_lessons.stats.iqm`;
- :func:`check_probability_of_improvement` (exercise 08.3): P(X > Y) + ½ P(X = Y), against
  :func:`~dqn_lessons.stats.probability_of_improvement`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from dqn_lessons.checks import Checker, ExerciseNotDone, call, learner_line
from dqn_lessons.stats import _improvement, iqm, mean_ci

__all__ = ["check_bootstrap_ci", "check_iqm", "check_probability_of_improvement"]

# Run scores of the kind lesson 08 loads (mean steps per scored episode), fixed for the checks.
_TEN_RUNS = np.array([236.0, 265.0, 250.0, 241.0, 301.5, 212.25, 255.0, 248.5, 262.0, 231.75])
# A skewed sample: one or two lucky seeds far above the rest.
_SKEWED = np.array([180.0, 185.5, 190.0, 176.25, 182.0, 188.0, 410.0, 530.5])
_CHECK_SEED = 20_240_611  # the check's own resampling, independent of the learner's seed
_NOISE_SDS = 6.0  # a correct interval is rejected only beyond 6 standard deviations of noise


def _noise_tolerance(scores: np.ndarray, confidence: float, resamples: int) -> float:
    """How far a correct percentile interval drawn with ``resamples`` resamples (any seed, any
    correct way of drawing them) may fall from the check's (drawn with 4 × as many):
    ``_NOISE_SDS`` standard deviations of the difference, the larger of the two endpoints'.
    The standard deviations are measured here, over 16 seeds of the same bootstrap."""
    rng = np.random.default_rng(_CHECK_SEED + 1)
    tails = [100 * (1 - confidence) / 2, 100 * (1 + confidence) / 2]
    ends = []
    for _ in range(16):
        means = np.empty(resamples)
        for start in range(0, resamples, 25_000):  # in blocks: bounded memory
            rows = min(25_000, resamples - start)
            draws = rng.integers(0, scores.size, size=(rows, scores.size))
            means[start : start + rows] = scores[draws].mean(axis=1)
        ends.append(np.percentile(means, tails))
    sd = float(np.max(np.std(ends, axis=0, ddof=1)))
    return _NOISE_SDS * sd * math.sqrt(1 + 1 / 4) + 1e-9


def _pair(value) -> tuple[float, float] | None:
    """``value`` as two finite floats, or None."""
    try:
        low, high = (float(v) for v in value)
    except (TypeError, ValueError):
        return None
    if not (math.isfinite(low) and math.isfinite(high)):
        return None
    return low, high


def _bootstrap_hint(
    got: tuple[float, float],
    expected: tuple[float, float],
    scores,
    confidence: float,
    tolerance: float,
) -> str:
    """Name the likely mistake from the interval's width, place and symmetry."""
    width, want = got[1] - got[0], expected[1] - expected[0]
    raw = np.percentile(scores, [2.5, 97.5])
    if width < 0.05 * want:
        return (
            "your interval has (almost) no width: did you resample WITHOUT replacement "
            "(a permutation has the same mean every time)? Each resample draws n indices "
            "with replacement, so a run may appear twice or not at all."
        )
    if confidence != 0.95:
        at_95 = mean_ci(scores, 0.95, 40_000, _CHECK_SEED, method="percentile")
        if abs(got[0] - at_95.low) <= tolerance and abs(got[1] - at_95.high) <= tolerance:
            return (
                f"that is the 95 % interval, but this case asks for {confidence:.0%}: take the "
                "tails from the `confidence` argument, not a fixed 95 %"
            )
    mean = float(np.mean(scores))
    if math.isclose(mean - got[0], got[1] - mean, rel_tol=1e-3) and not math.isclose(
        mean - expected[0], expected[1] - mean, rel_tol=0.05
    ):
        return (
            "your interval is symmetric about the mean (a normal-theory mean ± z·s/√n?), "
            "but this sample is skewed: the percentile interval takes its two ends from the "
            "sorted resample means, so it is lopsided here"
        )
    if width > 1.8 * want and raw[1] - raw[0] > 1.8 * want:
        return (
            "your interval is as wide as the scores themselves: take the percentiles of the "
            "n_resamples resample MEANS, not of the scores (each resample is n draws, "
            "averaged)."
        )
    if width < 0.95 * want:
        return (
            "your interval is too narrow: the two percentiles are 100·(1 − confidence)/2 and "
            "100·(1 + confidence)/2 (2.5 and 97.5 for 95 %), not (1 − confidence) and "
            "confidence."
        )
    return (
        "resample n scores with replacement n_resamples times, average each resample, and "
        "take the two percentiles of those means that leave (1 − confidence)/2 in each tail"
    )


def check_bootstrap_ci(function: Callable) -> None:
    """Check exercise 08.1, ``bootstrap_mean_ci(scores, confidence, n_resamples, seed)``.

    The function must return the percentile bootstrap interval ``(low, high)`` of the mean of
    ``scores``. The expected interval is the package's
    ``dqn_lessons.stats.mean_ci(scores, confidence, method="percentile")`` drawn with the check's
    own seed and four times the resamples, so the two differ only by Monte-Carlo noise: they
    must agree within six standard deviations of that noise, measured over 16 seeds of the
    same bootstrap (a correct interval, drawn in any correct way, is practically never
    rejected; one at the wrong percentiles is). Cases: ten run scores at 95 % and 10 000
    resamples, a skewed sample at 90 % and 100 000 resamples (every argument changed from its
    default), a single resample (a zero-width interval: ``n_resamples`` is used), the same seed
    twice (identical intervals), two seeds (different draws), all-equal scores (a zero-width
    interval) and a single run (must raise ``ValueError``, as ``mean_ci`` does).

    Args:
        function: the learner's ``bootstrap_mean_ci``.

    Raises:
        CheckFailed: naming the case, the expected and returned intervals, and a hint.
    """
    check = Checker("08.1", "a bootstrap confidence interval by hand")
    for label, scores, confidence, resamples in (
        ("10 run scores, 95 %", _TEN_RUNS, 0.95, 10_000),
        # the upper end of a skewed sample's interval is noisy: more resamples
        ("8 skewed run scores, 90 %", _SKEWED, 0.90, 100_000),
    ):
        got = call(check, label, function, scores.copy(), confidence, resamples, 0)
        pair = _pair(got)
        if pair is None:
            check.fail(
                label,
                f"expected two finite numbers (low, high), got {got!r}",
                "return a tuple (low, high) of floats",
            )
        expected = mean_ci(scores, confidence, 4 * resamples, _CHECK_SEED, method="percentile")
        tolerance = _noise_tolerance(scores, confidence, resamples)
        close = (
            abs(pair[0] - expected.low) <= tolerance and abs(pair[1] - expected.high) <= tolerance
        )
        if not close:
            check.fail(
                label,
                f"expected about ({expected.low:.2f}, {expected.high:.2f}) (± {tolerance:.2f}, "
                f"Monte-Carlo noise), got ({pair[0]:.2f}, {pair[1]:.2f})",
                _bootstrap_hint(pair, (expected.low, expected.high), scores, confidence, tolerance),
            )
        check.passed.append(f"{label}: within ±{tolerance:.2f} of the package's interval")
        check.ok(
            f"{label}: low <= mean <= high",
            pair[0] <= float(scores.mean()) <= pair[1],
            f"the interval ({pair[0]:.2f}, {pair[1]:.2f}) does not contain the mean "
            f"{scores.mean():.2f}",
            "return (low, high) in that order",
        )

    label = "a single resample (n_resamples = 1): one mean, a zero-width interval"
    single = _pair(call(check, label, function, _TEN_RUNS.copy(), 0.95, 1, 7))
    check.ok(
        label,
        single is not None and math.isclose(single[0], single[1], rel_tol=0, abs_tol=1e-9),
        f"with one resample you returned {single}",
        "use the `n_resamples` argument: with one resample there is one resample mean, and "
        "both percentiles are that mean",
    )

    label = "the same seed twice gives the same interval"
    first = _pair(call(check, label, function, _TEN_RUNS.copy(), 0.95, 2_000, 3))
    second = _pair(call(check, label, function, _TEN_RUNS.copy(), 0.95, 2_000, 3))
    check.ok(
        label,
        first is not None and first == second,
        f"seed 3 gave {first} and then {second}",
        "make the generator from the `seed` argument, once per call; never the global "
        "np.random functions or a generator without a seed",
    )
    label = "another seed gives other draws"
    other = _pair(call(check, label, function, _TEN_RUNS.copy(), 0.95, 2_000, 4))
    check.ok(
        label,
        other is not None and other != first,
        f"seeds 3 and 4 gave the same interval {first}",
        "the resamples must come from a generator made from the `seed` argument, so the "
        "seed matters",
    )

    label = "all-equal scores [5, 5, 5, 5]"
    expected = mean_ci([5.0] * 4, method="percentile")
    check.case(
        label,
        _pair(call(check, label, function, np.full(4, 5.0), 0.95, 1_000, 0)),
        (expected.low, expected.high),
        "every resample of equal scores has the same mean: the interval is (5, 5)",
    )

    label = "a single run [236.0] raises ValueError"
    try:
        got = function(np.array([236.0]), 0.95, 1_000, 0)
    except ValueError:
        check.passed.append(label)
    except ExerciseNotDone:
        raise
    except Exception as error:  # noqa: BLE001 - report any other failure of the learner's code
        where = learner_line(error)
        check.fail(
            label,
            f"expected ValueError, your function raised {type(error).__name__}: {error}"
            + (f"\n  at {where}" if where else ""),
            "test the number of scores first and raise ValueError when there are fewer than "
            "two, before any resampling",
        )
    else:
        check.fail(
            label,
            f"expected ValueError, got {got!r}",
            "one run has no spread to resample: every resample repeats it and the "
            "'interval' has zero width, which would claim certainty from one seed (the "
            "paper's situation). Raise ValueError when there are fewer than two scores, as "
            "dqn_lessons.stats.mean_ci does.",
        )
    check.done()


def _iqm_hint(got: float, values: np.ndarray) -> str:
    """Name the likely mistake of an IQM by comparing with the usual wrong recipes."""
    x = np.sort(values)
    n = x.size
    candidates = {
        "nothing was cut (that is the mean): cut floor(n/4) runs from EACH end": values.mean(),
        "sort the values before cutting: the runs arrive in seed order, not by score": values[
            n // 4 : n - n // 4
        ].mean(),
        "cut from BOTH ends: you dropped the lowest floor(n/4) runs only": x[n // 4 :].mean(),
        "that is the median (one or two middle values): the IQM averages all n − 2k values "
        "left after the cut": float(np.median(x)),
    }
    cut = round(n / 4)
    if cut != n // 4 and n - 2 * cut > 0:
        candidates["cut floor(n/4) values (rounded down), not round(n/4)"] = x[cut : n - cut].mean()
    cut = math.ceil(n / 4)
    if cut != n // 4 and n - 2 * cut > 0:
        candidates["cut floor(n/4) values (rounded down), not ceil(n/4) (rounded up)"] = x[
            cut : n - cut
        ].mean()
    half = n // 2
    start = (n - half) // 2
    if half and half != n - 2 * (n // 4):
        candidates[
            "keep n - 2·floor(n/4) values, not exactly n/2 (of 10 runs: the middle 6, not 5)"
        ] = x[start : start + half].mean()
    q1, q3 = np.percentile(x, [25, 75])
    inside = x[(x >= q1) & (x <= q3)]
    if inside.size:
        candidates[
            "trim_mean cuts a COUNT, floor(n/4) values from each end, not the values outside "
            "np.percentile(x, [25, 75])"
        ] = inside.mean()
    right = iqm(values)
    matches = [
        hint
        for hint, value in candidates.items()
        if math.isclose(float(got), float(value), rel_tol=1e-9, abs_tol=1e-9)
        and not math.isclose(float(value), right, rel_tol=1e-9, abs_tol=1e-9)
    ]
    if matches:
        return "; or: ".join(matches)
    return "sort, cut k = floor(n/4) values from each end, average the n − 2k left"


def check_iqm(function: Callable) -> None:
    """Check exercise 08.2, ``interquartile_mean(scores)``.

    It must equal ``scipy.stats.trim_mean(scores, 0.25)`` (the package's
    :func:`dqn_lessons.stats.iqm`): sort, cut ``floor(n / 4)`` values from each end, average the
    rest. Cases: 10 unsorted runs (cut 2 + 2, the middle 6), 8, 7 and 6 runs (where
    ``round(n/4)`` and ``ceil(n/4)`` differ from the floor), ties, negative values, 3 runs and
    1 run (nothing cut: the mean).

    Args:
        function: the learner's ``interquartile_mean``.

    Raises:
        CheckFailed: naming the case, expected and returned value, and the likely mistake.
    """
    check = Checker("08.2", "the interquartile mean")
    cases = (
        (
            "10 unsorted runs (cut 2 + 2, average 6)",
            [265.0, 236.0, 410.0, 241.0, 250.0, 120.0, 262.0, 231.0, 255.0, 248.0],
        ),
        ("8 runs (cut 2 + 2)", [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 100.0]),
        ("7 runs (cut 1 + 1)", [9.0, 1.0, 8.0, 2.0, 7.0, 3.0, 50.0]),
        ("6 runs (cut 1 + 1; round(1.5) would cut 2)", [10.0, 40.0, 20.0, 30.0, 0.0, 90.0]),
        ("5 runs with ties", [3.0, 3.0, 3.0, 1.0, 9.0]),
        ("4 negative values", [-4.0, -1.0, -2.0, -30.0]),
        ("3 runs (nothing cut)", [236.0, 265.0, 279.0]),
        ("1 run", [236.0]),
    )
    for label, values in cases:
        values = np.array(values)
        got = call(check, label, function, values.copy())
        expected = iqm(values)
        try:
            hint = _iqm_hint(float(got), values)
        except (TypeError, ValueError):
            hint = "return one float"
        check.case(f"{label}: {values.tolist()}", got, expected, hint, atol=1e-9, rtol=1e-9)
    check.done()


def _improvement_hint(got: float, x: np.ndarray, y: np.ndarray, expected: float) -> str:
    wins = float(np.mean(x[:, None] > y[None, :]))
    ties = float(np.mean(x[:, None] == y[None, :]))
    if math.isclose(got, wins) and ties:
        return "ties count half: add 0.5 · P(X = Y)"
    if math.isclose(got, wins + ties) and ties:
        return "a tie is half a win, not a whole one (> for wins, == for ties, not >=)"
    if math.isclose(got, 1.0 - expected):
        return "the direction is swapped: count the pairs where the run of x (the variant) wins"
    if x.size == y.size and math.isclose(got, float(np.mean(x > y) + 0.5 * np.mean(x == y))):
        return (
            "compare every run of x with every run of y (all n·m pairs), not x[i] with y[i]: "
            "the seeds are not paired"
        )
    share = wins + 0.5 * ties
    if math.isclose(got, share * y.size) or math.isclose(got, share * x.size):
        if max(x.size, y.size) > 1:
            return (
                "divide the count of wins (and half ties) by the number of PAIRS, n·m, not by "
                "the number of runs of one configuration"
            )
    if got in (0.0, 1.0) and not math.isclose(got, expected) and (x.size > 1 or y.size > 1):
        return (
            "compare runs, not means: the probability of improvement is the share of the "
            "n·m pairs of single runs that the variant wins, a number between 0 and 1"
        )
    return "average 1[x_i > y_j] + 0.5·1[x_i = y_j] over all n·m pairs (i, j)"


def check_probability_of_improvement(function: Callable) -> None:
    """Check exercise 08.3, ``probability_of_improvement(x, y)``.

    It must return P(X > Y) + ½ P(X = Y) over all ``n × m`` pairs of a run of ``x`` and a
    run of ``y``, as :func:`dqn_lessons.stats.probability_of_improvement`. Cases: every run
    better, every run worse, identical samples (0.5), ties, unequal sizes (3 against 5, where
    pairing runs elementwise is impossible), equal sizes where elementwise pairing gives another
    answer, one run each.

    Args:
        function: the learner's ``probability_of_improvement``.

    Raises:
        CheckFailed: naming the case, expected and returned value, and the likely mistake.
    """
    check = Checker("08.3", "the probability of improvement")
    cases = (
        ("every run of x better", [300.0, 310.0, 305.0], [200.0, 210.0, 205.0]),
        ("every run of x worse", [200.0, 210.0], [300.0, 310.0, 305.0]),
        ("identical samples", [236.0, 265.0, 250.0], [236.0, 265.0, 250.0]),
        ("ties between the samples", [5.0, 1.0, 4.0, 4.0], [2.0, 4.0, 3.0]),
        ("3 runs against 5", [279.0, 240.0, 262.0], [236.0, 265.0, 250.0, 241.0, 270.0]),
        ("4 against 4, not paired by seed", [1.0, 2.0, 3.0, 10.0], [4.0, 0.0, 5.0, 6.0]),
        ("one run each, a tie", [250.0], [250.0]),
    )
    for label, x, y in cases:
        x, y = np.array(x), np.array(y)
        try:
            got = function(x.copy(), y.copy())
        except ExerciseNotDone:
            raise
        except Exception as error:  # noqa: BLE001 - the learner's code raised: say why
            where = learner_line(error)
            check.fail(
                f"{label}: {x.size} runs against {y.size}",
                f"your function raised {type(error).__name__}: {error}"
                + (f"\n  at {where}" if where else ""),
                "x and y may have different lengths (different seed counts): compare all "
                "n·m pairs, a table with one row per run of x and one column per run of y",
            )
        expected = float(_improvement(x, y))
        try:
            hint = _improvement_hint(float(got), x, y, expected)
        except (TypeError, ValueError):
            hint = "return one float in [0, 1]"
        check.case(
            f"{label}: x = {x.tolist()}, y = {y.tolist()}",
            got,
            expected,
            hint,
            atol=1e-9,
            rtol=1e-9,
        )
    check.done()
