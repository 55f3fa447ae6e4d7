"""Statistics over seeds: how sure can we be that one replay memory beats another?

The paper compares its memories with a single run each (its code fixes the seed of the
environment and of the random actions, 7, but not that of the network's initial weights or of
the ε draws, so a rerun gives a different score), and its two plain-DQN runs (236 and 265)
differ by as much as its best variant's gain. This module turns many runs per
configuration into estimates with confidence intervals, following Agarwal et al. (2021),
"Deep Reinforcement Learning at the Edge of the Statistical Precipice":

- :func:`mean_ci`: the mean of the run scores with a bootstrap confidence interval;
- :func:`iqm` / :func:`iqm_ci`: the interquartile mean, ``scipy.stats.trim_mean(x, 0.25)``:
  sort the n run scores, cut ``floor(n / 4)`` from each end and average the rest (for 10 runs:
  cut 2 + 2, average the middle 6; "the middle 50 %" only when 4 divides n), less sensitive
  to one lucky or unlucky seed than the mean;
- :func:`difference_ci`: variant mean − baseline mean, with a two-sample bootstrap interval;
- :func:`probability_of_improvement`: the chance that a random run of the variant scores higher
  than a random run of the baseline (ties count half), with a bootstrap interval;
- :func:`summarise` and :func:`format_table`: all of the above per configuration, as rows and as
  a Markdown table.

A *run score* is one number per run: the mean episode length over its scored episodes. Every
function here takes plain numbers (a 1-D array of run scores per configuration), so it does not
depend on how the runs were produced or stored.

**Bootstrap details.** Intervals come from :func:`scipy.stats.bootstrap` with the
bias-corrected and accelerated ("BCa") method (:func:`mean_ci` also offers the plain
``method="percentile"`` interval, the one lesson 08 has learners write by hand). When BCa
cannot be computed (all runs equal, or
every resample giving the same statistic, e.g. a probability of improvement of exactly 1), the
interval falls back to the "percentile" method; :attr:`Estimate.method` says which one was used.
Resampling is random, so every function takes a ``seed`` (an int, a ``numpy.random.Generator``
or None): the same inputs and the same int seed give the same interval. A confidence interval
needs at least two runs per sample; with fewer the interval functions raise ``ValueError``
(:func:`summarise` then reports the point estimate without an interval).

>>> scores = {"cl1": [236.0, 265.0, 250.0, 241.0], "norm8": [279.0, 240.0, 262.0, 255.0]}
>>> rows = summarise(scores, baseline="cl1", n_resamples=2000)
>>> [(row.config, row.n, round(row.mean, 2)) for row in rows]
[('cl1', 4, 248.0), ('norm8', 4, 259.0)]
>>> round(rows[1].difference, 2), round(rows[1].improvement, 4)
(11.0, 0.6875)
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy import stats as _scipy_stats

from dqn_lessons.seeding import SeedLike, as_generator
from dqn_lessons.validation import check_int, check_real

__all__ = [
    "Estimate",
    "Row",
    "difference_ci",
    "format_table",
    "iqm",
    "iqm_ci",
    "mean_ci",
    "probability_of_improvement",
    "summarise",
]


Interval = tuple[float, float]
"""A confidence interval ``(low, high)``."""


class Estimate(NamedTuple):
    """A point estimate with its bootstrap confidence interval.

    Attributes:
        estimate: the statistic on the data as given (not a bootstrap average).
        low: the lower bound of the confidence interval.
        high: the upper bound of the confidence interval.
        n: runs in the sample (for the two-sample statistics: runs of the variant).
        method: the bootstrap interval used, ``"BCa"`` or ``"percentile"`` (the fall back when
            BCa cannot be computed, see the module docstring).
    """

    estimate: float
    low: float
    high: float
    n: int
    method: str = "BCa"


@dataclass(frozen=True)
class Row:
    """One configuration's line of the results table (see :func:`summarise`).

    Intervals are ``(low, high)`` tuples, or None when a sample has fewer than two runs. The
    comparison fields are None on the baseline's own row and when there is no baseline.
    """

    config: str
    """The configuration's name, e.g. ``"norm8"``."""
    n: int
    """Runs (seeds) of this configuration."""
    mean: float
    """Mean of the run scores."""
    mean_ci: Interval | None
    """Bootstrap confidence interval of the mean."""
    iqm: float
    """Interquartile mean of the run scores (:func:`iqm`)."""
    iqm_ci: Interval | None
    """Bootstrap confidence interval of the IQM."""
    std: float | None
    """Sample standard deviation of the run scores (``ddof=1``): the run-to-run spread."""
    baseline: str | None
    """The configuration compared against, e.g. ``"cl1"``."""
    difference: float | None
    """Mean of this configuration − mean of the baseline."""
    difference_ci: Interval | None
    """Two-sample bootstrap confidence interval of :attr:`difference`."""
    improvement: float | None
    """Probability of improvement over the baseline (:func:`probability_of_improvement`)."""
    improvement_ci: Interval | None
    """Bootstrap confidence interval of :attr:`improvement`."""
    confidence: float
    """Confidence level of every interval in the row, e.g. 0.95."""
    scores: tuple[float, ...]
    """The run scores themselves (plots draw them as dots)."""


# --------------------------------------------------------------------------- validation


def _check_values(name: str, values, minimum: int = 1) -> np.ndarray:
    """``values`` as a finite 1-D float64 array of at least ``minimum`` numbers."""
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a 1-D sequence of numbers, got {values!r}") from None
    if array.ndim != 1:
        raise ValueError(f"{name} must be 1-D (one score per run), got shape {array.shape}")
    if array.size == 0:
        raise ValueError(f"{name} must not be empty")
    if not np.isfinite(array).all():
        bad = int((~np.isfinite(array)).sum())
        raise ValueError(f"{name} must be finite, got {bad} NaN or infinite value(s)")
    if array.size < minimum:
        raise ValueError(
            f"{name}: need at least {minimum} runs for a confidence interval, got {array.size}"
        )
    return array


def _check_confidence(confidence) -> float:
    return check_real("confidence", confidence, 0.0, 1.0, low_open=True, high_open=True)


def _check_resamples(n_resamples) -> int:
    return check_int("n_resamples", n_resamples, 1)


# --------------------------------------------------------------------------- statistics
# Each statistic is vectorised over resamples: scipy passes arrays whose last axis (``axis``)
# holds the runs.


def _mean(x: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(x, axis=axis)


def _iqm(x: np.ndarray, axis: int = -1) -> np.ndarray:
    return _scipy_stats.trim_mean(x, 0.25, axis=axis)


def _difference_of_means(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(x, axis=axis) - np.mean(y, axis=axis)


def _improvement(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    """P(X > Y) + ½ P(X = Y) over all pairs of one run of ``x`` and one of ``y``."""
    x = np.moveaxis(x, axis, -1)[..., :, None]
    y = np.moveaxis(y, axis, -1)[..., None, :]
    pairs = x.shape[-2] * y.shape[-1]
    wins = np.sum(x > y, axis=(-2, -1)) + 0.5 * np.sum(x == y, axis=(-2, -1))
    return wins / pairs  # counts first, so it equals Mann-Whitney U / (n m) exactly


def _bootstrap(
    samples: tuple[np.ndarray, ...],
    statistic: Callable[..., np.ndarray],
    confidence: float,
    n_resamples: int,
    seed: SeedLike,
    method: str = "BCa",
) -> Estimate:
    """The statistic on ``samples`` with a BCa interval (or a percentile one if BCa fails),
    or with a percentile interval when ``method="percentile"``."""
    confidence = _check_confidence(confidence)
    n_resamples = _check_resamples(n_resamples)
    if method not in ("BCa", "percentile"):
        raise ValueError(f"method must be 'BCa' or 'percentile', got {method!r}")
    rng = as_generator(seed)
    point = float(statistic(*samples, axis=-1))
    common = dict(vectorized=True, paired=False, confidence_level=confidence, axis=-1)
    # Pairwise statistics hold (resamples, n, m) booleans: bound the memory with batches.
    batch = 1000 if len(samples) > 1 else None
    with warnings.catch_warnings():
        # BCa's acceleration is 0/0 on degenerate data: scipy warns and returns NaN bounds,
        # which the fall back below replaces.
        warnings.simplefilter("ignore", _scipy_stats.DegenerateDataWarning)
        warnings.simplefilter("ignore", RuntimeWarning)
        result = _scipy_stats.bootstrap(
            samples,
            statistic,
            n_resamples=n_resamples,
            batch=batch,
            method=method,
            rng=rng,
            **common,
        )
        low, high = (float(b) for b in result.confidence_interval)
        if not (math.isfinite(low) and math.isfinite(high)):
            # Reuse the same bootstrap distribution (no new resamples) for the percentile CI.
            result = _scipy_stats.bootstrap(
                samples,
                statistic,
                n_resamples=0,
                method="percentile",
                bootstrap_result=result,
                rng=rng,
                **common,
            )
            method = "percentile"
            low, high = (float(b) for b in result.confidence_interval)
    if not (math.isfinite(low) and math.isfinite(high)):  # pragma: no cover - finite inputs
        raise ValueError("the bootstrap interval is not finite; check the inputs")
    return Estimate(point, low, high, int(samples[0].size), method)


def mean_ci(
    values,
    confidence: float = 0.95,
    n_resamples: int = 10_000,
    seed: SeedLike = 0,
    method: str = "BCa",
) -> Estimate:
    """The mean of run scores with a bootstrap confidence interval.

    The percentile interval (``method="percentile"``) resamples the n scores with replacement
    ``n_resamples`` times and takes the ``(1 - confidence) / 2`` and ``(1 + confidence) / 2``
    quantiles of the resample means; BCa (the default) shifts those two quantile levels to
    correct for the bias and skew of the resample means.

    Args:
        values: ``(n,)`` run scores, n >= 2, finite.
        confidence: the confidence level, in (0, 1).
        n_resamples: bootstrap resamples.
        seed: an int, a ``numpy.random.Generator`` or None (not reproducible).
        method: ``"BCa"`` or ``"percentile"``.

    Returns:
        An :class:`Estimate` of the mean.

    Raises:
        ValueError: for fewer than 2 runs, non-finite values, a confidence outside (0, 1),
            ``n_resamples`` < 1 or an unknown method (the message names the parameter).

    >>> est = mean_ci([236.0, 265.0, 250.0, 241.0])
    >>> est.estimate, est.n, est.low < 248.0 < est.high
    (248.0, 4, True)
    >>> mean_ci([5, 5, 5]).method, mean_ci([5, 5, 5])[:3]
    ('percentile', (5.0, 5.0, 5.0))
    >>> mean_ci([236.0])
    Traceback (most recent call last):
    ...
    ValueError: values: need at least 2 runs for a confidence interval, got 1
    """
    array = _check_values("values", values, minimum=2)
    return _bootstrap((array,), _mean, confidence, n_resamples, seed, method)


def iqm(values) -> float:
    """The interquartile mean: the mean of what is left after trimming a quarter from each end.

    It is ``scipy.stats.trim_mean(values, 0.25)``: the values are sorted and ``floor(n / 4)``
    are cut from each end, the rest averaged. That is exactly the middle 50 % only when 4
    divides n: of 10 runs it cuts 2 + 2 and averages the middle 6; with fewer than 4 runs
    nothing is cut and it equals the mean.

    Args:
        values: ``(n,)`` run scores, n >= 1, finite.

    Returns:
        The IQM, a float.

    Raises:
        ValueError: for empty or non-finite values.

    >>> iqm([1, 2, 3, 4, 5, 6, 7, 100])  # mean of 3, 4, 5, 6
    4.5
    >>> iqm([10, 20])
    15.0
    >>> iqm([1, 2, 3, 4, 5, 6, 7, 8, 9, 100])  # 10 runs: the mean of 3 .. 8, the middle 6
    5.5
    """
    array = _check_values("values", values)
    return float(_iqm(array))


def iqm_ci(
    values, confidence: float = 0.95, n_resamples: int = 10_000, seed: SeedLike = 0
) -> Estimate:
    """The interquartile mean of run scores with a bootstrap confidence interval.

    Args:
        values: ``(n,)`` run scores, n >= 2, finite.
        confidence: the confidence level, in (0, 1).
        n_resamples: bootstrap resamples.
        seed: an int, a ``numpy.random.Generator`` or None (not reproducible).

    Returns:
        An :class:`Estimate` of the IQM.

    Raises:
        ValueError: as :func:`mean_ci`.

    >>> est = iqm_ci([1, 2, 3, 4, 5, 6, 7, 100])
    >>> est.estimate, est.low <= 4.5 <= est.high
    (4.5, True)
    """
    array = _check_values("values", values, minimum=2)
    return _bootstrap((array,), _iqm, confidence, n_resamples, seed)


def difference_ci(
    variant, baseline, confidence: float = 0.95, n_resamples: int = 10_000, seed: SeedLike = 0
) -> Estimate:
    """Mean of ``variant`` − mean of ``baseline``, with a two-sample bootstrap interval.

    The runs of the two configurations are independent (different seeds, not pairs), so each
    bootstrap resample draws the variant's runs and the baseline's runs separately, each with
    its own size.

    Args:
        variant: ``(n,)`` run scores of the variant, n >= 2.
        baseline: ``(m,)`` run scores of the baseline, m >= 2.
        confidence: the confidence level, in (0, 1).
        n_resamples: bootstrap resamples.
        seed: an int, a ``numpy.random.Generator`` or None (not reproducible).

    Returns:
        An :class:`Estimate` of the difference; ``n`` is the variant's run count. An interval
        that excludes 0 says the difference is unlikely to be seed luck.

    Raises:
        ValueError: as :func:`mean_ci`, naming ``variant`` or ``baseline``.

    >>> est = difference_ci([300, 310, 305, 295], [200, 210, 205, 195])
    >>> est.estimate, est.low > 0
    (100.0, True)
    """
    x = _check_values("variant", variant, minimum=2)
    y = _check_values("baseline", baseline, minimum=2)
    return _bootstrap((x, y), _difference_of_means, confidence, n_resamples, seed)


def probability_of_improvement(
    variant, baseline, confidence: float = 0.95, n_resamples: int = 10_000, seed: SeedLike = 0
) -> Estimate:
    """P(X > Y) + ½ P(X = Y): how often a run of the variant beats a run of the baseline.

    ``X`` is a run score of the variant and ``Y`` one of the baseline, over all ``n × m``
    pairs; it equals the Mann–Whitney U statistic divided by ``n m``. 0.5 means no
    difference, 1 that every variant run beats every baseline run (Agarwal et al., 2021). The
    interval is a two-sample (unpaired) bootstrap, as in :func:`difference_ci`.

    Args:
        variant: ``(n,)`` run scores of the variant, n >= 2.
        baseline: ``(m,)`` run scores of the baseline, m >= 2.
        confidence: the confidence level, in (0, 1).
        n_resamples: bootstrap resamples.
        seed: an int, a ``numpy.random.Generator`` or None (not reproducible).

    Returns:
        An :class:`Estimate` of the probability, in [0, 1]; ``n`` is the variant's run count.

    Raises:
        ValueError: as :func:`mean_ci`, naming ``variant`` or ``baseline``.

    >>> probability_of_improvement([3, 4, 5], [1, 2]).estimate
    1.0
    >>> probability_of_improvement([1, 2, 3], [1, 2, 3]).estimate
    0.5
    >>> from scipy.stats import mannwhitneyu
    >>> x, y = [5, 1, 4, 4], [2, 4, 3]
    >>> bool(probability_of_improvement(x, y).estimate == mannwhitneyu(x, y).statistic / 12)
    True
    """
    x = _check_values("variant", variant, minimum=2)
    y = _check_values("baseline", baseline, minimum=2)
    return _bootstrap((x, y), _improvement, confidence, n_resamples, seed)


# --------------------------------------------------------------------------- tables


def _interval(estimate: Estimate) -> Interval:
    return (estimate.low, estimate.high)


def summarise(
    run_scores: Mapping[str, Sequence[float] | np.ndarray],
    baseline: str | None = "cl1",
    confidence: float = 0.95,
    n_resamples: int = 10_000,
    seed: SeedLike = 0,
) -> list[Row]:
    """One :class:`Row` per configuration: runs, mean, IQM, spread, and the gain over a baseline.

    Rows follow the order of ``run_scores``. A configuration with a single run gets its point
    estimates but no intervals (and no ``std``); a comparison needs both samples to have at
    least two runs for its interval.

    Args:
        run_scores: ``{config name: (n,) run scores}``, each run score the mean episode length
            over that run's scored episodes.
        baseline: the configuration every other one is compared with (the plain DQN ``"cl1"``
            by default), or None for no comparison.
        confidence: the confidence level of every interval, in (0, 1).
        n_resamples: bootstrap resamples per interval.
        seed: an int (each interval draws from a fresh generator seeded with it, so a
            configuration's row does not depend on the other configurations), a
            ``numpy.random.Generator`` (shared by all intervals, in row order) or None.

    Returns:
        A list of rows, for :func:`format_table` or the plots of :mod:`dqn_lessons.plots.paper`.

    Raises:
        ValueError: for an empty mapping, empty or non-finite scores (naming the
            configuration), a ``baseline`` not in ``run_scores``, or a bad ``confidence``,
            ``n_resamples`` or ``seed``.
    """
    if not isinstance(run_scores, Mapping) or not run_scores:
        raise ValueError(
            "run_scores must be a non-empty mapping {config name: run scores}, "
            f"got {run_scores!r}"
        )
    confidence = _check_confidence(confidence)
    n_resamples = _check_resamples(n_resamples)
    arrays = {
        str(name): _check_values(f"run_scores[{name!r}]", values)
        for name, values in run_scores.items()
    }
    if baseline is not None and baseline not in arrays:
        raise ValueError(
            f"baseline must be one of the configs in run_scores {sorted(arrays)} or None, "
            f"got {baseline!r}"
        )
    # An int seed is handed to every interval as is (fresh, equal streams); anything else
    # becomes one generator shared by all intervals.
    as_generator(seed)  # validates it
    stream = seed if isinstance(seed, (int, np.integer)) else as_generator(seed)

    def interval(function, *samples) -> Interval | None:
        if any(sample.size < 2 for sample in samples):
            return None
        return _interval(function(*samples, confidence, n_resamples, stream))

    reference = arrays[baseline] if baseline is not None else None
    rows = []
    for name, scores in arrays.items():
        compare = reference is not None and name != baseline
        rows.append(
            Row(
                config=name,
                n=int(scores.size),
                mean=float(scores.mean()),
                mean_ci=interval(mean_ci, scores),
                iqm=float(_iqm(scores)),
                iqm_ci=interval(iqm_ci, scores),
                std=float(scores.std(ddof=1)) if scores.size > 1 else None,
                baseline=baseline,
                difference=float(_difference_of_means(scores, reference)) if compare else None,
                difference_ci=interval(difference_ci, scores, reference) if compare else None,
                improvement=float(_improvement(scores, reference)) if compare else None,
                improvement_ci=(
                    interval(probability_of_improvement, scores, reference) if compare else None
                ),
                confidence=confidence,
                scores=tuple(float(s) for s in scores),
            )
        )
    return rows


COLLAPSED = "†"
"""Marks an interval that collapsed to a point in :func:`format_table` (see ``report``)."""

COLLAPSED_NOTE = (
    f"{COLLAPSED} The bootstrap interval collapsed to a point: every resample gave the same "
    "value, because every run scored the same or, for a comparison, the two samples do not "
    "overlap (for P(better): no run of one config beat any run of the other, or every run "
    "did). This is not certainty: with so few runs the bootstrap cannot resolve it; more "
    "seeds would give a real interval."
)
"""The footnote a report adds below a table holding :data:`COLLAPSED`."""


def _cell(value: float | None, ci: Interval | None, digits: int, signed: bool = False) -> str:
    if value is None:
        return "—"
    spec = f"{'+' if signed else ''}.{digits}f"
    text = format(value, spec)
    if ci is not None:
        text += f" [{format(ci[0], spec)}, {format(ci[1], spec)}]"
        if ci[0] == ci[1]:
            text += f" {COLLAPSED}"
    return text


def format_table(rows: Sequence[Row], digits: int = 1) -> str:
    """The rows of :func:`summarise` as a Markdown table (for the README and the CLI report).

    Scores, IQMs, spreads and differences are rounded to ``digits`` decimals, probabilities to
    two; an interval follows its estimate in brackets; "—" marks what does not apply (the
    baseline's comparison with itself, the spread of a single run); "†" marks an interval that
    collapsed to a point — every bootstrap resample gave the same value, which happens when the
    samples do not overlap at all (no run of one beat any run of the other). It is not
    certainty: with a handful of runs the interval simply cannot resolve the probability.

    Args:
        rows: rows of :func:`summarise`, all with the same confidence level.
        digits: decimals for scores (an int >= 0).

    Returns:
        The table, one line per row after the header, without a trailing newline.

    Raises:
        ValueError: for no rows, rows with different confidence levels or a bad ``digits``.

    >>> rows = summarise({"cl1": [230, 250, 240], "norm8": [260, 280, 270]}, n_resamples=500)
    >>> print(format_table(rows, digits=0))  # doctest: +NORMALIZE_WHITESPACE
    | config | runs | mean [95 % CI] | IQM [95 % CI] | std across runs | mean − cl1 [95 % CI] | P(better than cl1) [95 % CI] |
    | --- | ---: | ---: | ---: | ---: | ---: | ---: |
    | cl1 | 3 | 240 [230, 250] | 240 [230, 250] | 10 | — | — |
    | norm8 | 3 | 270 [260, 280] | 270 [260, 280] | 10 | +30 [+17, +43] | 1.00 [1.00, 1.00] † |
    """
    rows = list(rows)
    if not rows:
        raise ValueError("rows must not be empty")
    digits = check_int("digits", digits, 0)
    levels = {row.confidence for row in rows}
    if len(levels) > 1:
        raise ValueError(f"rows must share one confidence level, got {sorted(levels)}")
    level = f"{levels.pop() * 100:g} % CI"
    baselines = {row.baseline for row in rows} - {None}
    if len(baselines) > 1:
        raise ValueError(f"rows must share one baseline, got {sorted(baselines)}")
    baseline = baselines.pop() if baselines else None

    header = ["config", "runs", f"mean [{level}]", f"IQM [{level}]", "std across runs"]
    if baseline is not None:
        header += [f"mean − {baseline} [{level}]", f"P(better than {baseline}) [{level}]"]
    lines = [
        "| " + " | ".join(header) + " |",
        "| --- | " + " | ".join(["---:"] * (len(header) - 1)) + " |",
    ]
    for row in rows:
        cells = [
            row.config,
            str(row.n),
            _cell(row.mean, row.mean_ci, digits),
            _cell(row.iqm, row.iqm_ci, digits),
            _cell(row.std, None, digits),
        ]
        if baseline is not None:
            cells += [
                _cell(row.difference, row.difference_ci, digits, signed=True),
                _cell(row.improvement, row.improvement_ci, 2),
            ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)
