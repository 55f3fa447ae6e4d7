"""Per-feature bins of a replay memory and a batch's coverage of them (lesson 05; computed
here, beside the memories; :mod:`dqn_lessons.plots.quantile` draws them).

Three ways to cut one feature of a replay memory into ``B`` bins (the paper's "quantiles
sampling", §III-D, draws one transition from each):

* :func:`equal_width_bins` -- ``B`` intervals of equal width between the minimum and the
  maximum, like ``pandas.cut`` (which the paper's public code used). A few extreme values
  stretch the range, so on a low-diversity memory most intervals hold nothing.
* :func:`qcut_bins` -- edges at the quantiles ``0, 1/B, ..., 1``, like ``pandas.qcut``. On
  data with many equal values (ties) several quantiles coincide, the edges are not unique,
  and ``qcut`` raises (or, asked to, drops bins). Implemented here in numpy: pandas is not a
  dependency of this package.
* :func:`rank_bin_counts` -- equal-*count* bins over the ranks (the sorted positions) of the
  stored values, as :class:`~dqn_lessons.memory.QuantileMemory` ``(binning="rank")`` uses.
  With ``n >= B`` values every bin holds ``n // B`` or ``n // B + 1`` of them, ties or not.

:func:`batch_coverage` measures how much of a memory's distribution a batch reaches;
:func:`tie_heavy_sample` makes the low-diversity feature the lesson cuts.

>>> values = np.array([0.0] * 95 + [1.0, 2.0, 3.0, 40.0, 100.0])  # 95 ties, a sparse tail
>>> equal_width_bins(values, 8).counts.tolist()            # 5 of 8 equal-width bins empty
[98, 0, 0, 1, 0, 0, 0, 1]
>>> qcut_bins(values, 8, duplicates="drop").duplicate_edges  # 8 of 9 quantile edges are 0
7
>>> rank_bin_counts(values, 8).tolist()                    # never empty
[13, 12, 13, 12, 13, 12, 13, 12]
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from dqn_lessons.seeding import SeedLike, as_generator
from dqn_lessons.validation import check_int, check_real

__all__ = [
    "BinCounts",
    "DuplicateEdgesError",
    "batch_coverage",
    "equal_width_bins",
    "qcut_bins",
    "rank_bin_counts",
    "tie_heavy_sample",
]


class DuplicateEdgesError(ValueError):
    """Quantile edges that coincide: what ``pandas.qcut`` raises as "Bin edges must be unique"."""


class BinCounts(NamedTuple):
    """Bins of one feature.

    Attributes:
        edges: ``(B' + 1,)`` float64 bin edges, ascending (``B'`` bins after any dropping).
        counts: ``(B',)`` int64, how many values fall into each bin.
        duplicate_edges: how many of the ``B + 1`` requested edges coincided with another
            (always 0 for equal-width bins of a non-constant feature).
    """

    edges: np.ndarray
    counts: np.ndarray
    duplicate_edges: int


def _check_values(values, name: str = "values") -> np.ndarray:
    try:
        array = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a 1-D array of finite numbers") from error
    if array.ndim != 1 or array.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D array, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return array


def _check_states(states, name: str) -> np.ndarray:
    try:
        array = np.asarray(states, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be an (n, d) array of finite numbers") from error
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2 or array.shape[0] == 0 or array.shape[1] == 0:
        raise ValueError(f"{name} must be a non-empty (n, d) array, got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} must be finite (no NaN or inf)")
    return array


def _check_n_bins(n_bins, name: str = "n_bins") -> int:
    return check_int(name, n_bins, 1)


def _counts(values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Right-closed bins (e_j, e_j+1], the first one also holding its left edge (pandas.cut)."""
    bins = np.searchsorted(edges, values, side="left") - 1
    bins = np.clip(bins, 0, edges.size - 2)  # the minimum itself goes into the first bin
    return np.bincount(bins, minlength=edges.size - 1).astype(np.int64)


def equal_width_bins(values, n_bins: int) -> BinCounts:
    """Cut ``values`` into ``n_bins`` intervals of equal width (``pandas.cut``-style).

    The edges are ``linspace(min, max, n_bins + 1)``; bins are right-closed, the first also
    holding the minimum. A constant feature gets pandas' treatment: its range is widened by
    0.1 % on each side, so all values land in one middle bin.

    Args:
        values: ``(n,)`` finite numbers (one feature of the stored states).
        n_bins: an int >= 1.

    Returns:
        :class:`BinCounts`; ``(counts == 0).sum()`` is the number of empty bins.

    Raises:
        ValueError: if ``values`` is empty or not finite, or ``n_bins`` < 1.

    >>> equal_width_bins([0.0, 0.1, 0.2, 10.0], 4).counts.tolist()
    [3, 0, 0, 1]
    """
    values = _check_values(values)
    n_bins = _check_n_bins(n_bins)
    low, high = float(values.min()), float(values.max())
    if low == high:
        pad = 0.001 * abs(low) if low != 0 else 0.001
        low, high = low - pad, high + pad
    edges = np.linspace(low, high, n_bins + 1)
    return BinCounts(edges, _counts(values, edges), 0)


def qcut_bins(values, n_bins: int, duplicates: str = "raise") -> BinCounts:
    """Cut ``values`` at their quantiles 0, 1/n_bins, ..., 1 (``pandas.qcut``-style).

    The edges are ``np.quantile(values, linspace(0, 1, n_bins + 1))`` (linear interpolation,
    as pandas). Where many values are equal, several quantiles fall on the same value and
    the edges are no longer unique: ``duplicates="raise"`` raises
    :class:`DuplicateEdgesError` (pandas' default), ``"drop"`` keeps the unique edges, so
    fewer bins than asked (and bins of very unequal counts).

    Args:
        values: ``(n,)`` finite numbers.
        n_bins: an int >= 1.
        duplicates: ``"raise"`` or ``"drop"``.

    Returns:
        :class:`BinCounts` with ``duplicate_edges`` the number of requested edges that
        coincided.

    Raises:
        DuplicateEdgesError: (a ``ValueError``) with ``duplicates="raise"`` when edges
            coincide.
        ValueError: for bad ``values``, ``n_bins`` or ``duplicates``.

    >>> qcut_bins([1.0, 2.0, 3.0, 4.0], 2).counts.tolist()
    [2, 2]
    >>> try:
    ...     qcut_bins([0.0, 0.0, 0.0, 1.0], 4)
    ... except DuplicateEdgesError as error:
    ...     print(error)
    Bin edges must be unique: 2 of the 5 quantile edges coincide with another (edges 0, 0, 0, 0.25, 1); pass duplicates='drop' to merge them
    """
    values = _check_values(values)
    n_bins = _check_n_bins(n_bins)
    if duplicates not in ("raise", "drop"):
        raise ValueError(f"duplicates must be 'raise' or 'drop', got {duplicates!r}")
    edges = np.quantile(values, np.linspace(0.0, 1.0, n_bins + 1))
    unique = np.unique(edges)
    duplicate = edges.size - unique.size
    if duplicate and duplicates == "raise":
        shown = ", ".join(f"{edge:.3g}" for edge in edges.tolist())
        raise DuplicateEdgesError(
            f"Bin edges must be unique: {duplicate} of the {edges.size} quantile edges "
            f"coincide with another (edges {shown}); pass duplicates='drop' to merge them"
        )
    if unique.size == 1:  # all values equal: one bin holding everything
        return BinCounts(unique.repeat(2), np.array([values.size], dtype=np.int64), duplicate)
    return BinCounts(unique, _counts(values, unique), duplicate)


def rank_bin_counts(values, n_bins: int) -> np.ndarray:
    """How many values each equal-count rank bin holds (the package's ``binning="rank"``).

    Rank ``r`` (0 = the smallest value) belongs to bin ``floor(r B / n)``, so bin ``j`` holds
    ranks ``ceil(j n / B)`` to ``ceil((j + 1) n / B) - 1``. The memory's draw for bin ``j``,
    rank ``floor((j + u) n / B)`` with ``u`` in [0, 1), lands in these ranks (or, when ``j n / B``
    is not an integer, on the one rank just below, shared with bin ``j - 1``). Ties do not
    matter: equal values simply have consecutive ranks.

    Args:
        values: ``(n,)`` finite numbers.
        n_bins: an int >= 1.

    Returns:
        ``(n_bins,)`` int64 counts, summing to ``n``; none is 0 when ``n >= n_bins``.

    >>> rank_bin_counts([5.0, 5.0, 5.0, 5.0, 5.0], 2).tolist()
    [3, 2]
    """
    n = _check_values(values).size
    n_bins = _check_n_bins(n_bins)
    bounds = -((-np.arange(n_bins + 1) * n) // n_bins)  # ceil(j n / B), in integers
    return np.diff(bounds).astype(np.int64)


def tie_heavy_sample(n: int = 2000, tie_fraction: float = 0.8, seed: SeedLike = 0) -> np.ndarray:
    """A constructed low-diversity feature: most values exactly 0, the rest a long tail.

    Like a memory that an agent filled while balancing in one spot (values stored at low
    precision, so many are equal), plus a few rare, far-away experiences.

    Args:
        n: how many values (an int >= 1).
        tie_fraction: the share of values equal to 0, in [0, 1].
        seed: an int, a ``numpy.random.Generator`` or None.

    Returns:
        ``(n,)`` float64, shuffled.

    >>> x = tie_heavy_sample(100, 0.5, seed=1)
    >>> int((x == 0).sum())
    50
    """
    n = _check_n_bins(n, "n")
    tie_fraction = check_real("tie_fraction", tie_fraction, 0.0, 1.0)
    rng = as_generator(seed)
    ties = round(tie_fraction * n)
    tail = 0.1 * rng.standard_t(df=1.5, size=n - ties)  # heavy tails: rare, far values
    values = np.concatenate([np.zeros(ties), tail])
    rng.shuffle(values)
    return values


def _rank_bins(sorted_values: np.ndarray, values: np.ndarray, n_bins: int) -> np.ndarray:
    """(k, 2) int64: the first and last rank bin each value's run of equal stored values spans."""
    n = sorted_values.size
    lo = np.searchsorted(sorted_values, values, side="left")
    hi = np.searchsorted(sorted_values, values, side="right") - 1
    hi = np.maximum(hi, lo)  # a value not stored: the rank it would take
    lo, hi = np.minimum(lo, n - 1), np.minimum(hi, n - 1)
    return np.stack([(lo * n_bins) // n, (hi * n_bins) // n], axis=1)


def batch_coverage(memory_values, batch_values, n_bins: int) -> np.ndarray:
    """Per feature, the fraction of the memory's ``n_bins`` rank bins a batch touches.

    The memory's values of a feature, sorted, are cut into ``n_bins`` equal-count bins (bin
    of rank ``r``: ``floor(r n_bins / n)``): each bin is ``1 / n_bins`` of the memory's
    distribution, from the lowest values to the highest. A batch value touches the bin of its
    rank; a value repeated in the memory (ties) touches every bin its run of equal values
    spans. Coverage 1 means the batch has a value in every ``1/n_bins``-quantile range of the
    feature; a uniform batch of ``b`` draws covers about ``1 - (1 - 1/n_bins)^b``.

    Args:
        memory_values: ``(n, d)`` (or ``(n,)``) the stored states.
        batch_values: ``(b, d)`` (or ``(b,)``) a batch's states.
        n_bins: an int >= 1.

    Returns:
        ``(d,)`` float64 in [0, 1].

    Raises:
        ValueError: for empty or non-finite arrays, a feature-count mismatch or ``n_bins`` < 1.

    >>> memory = np.arange(10.0)
    >>> batch_coverage(memory, [0.0, 9.0], 5).tolist()   # the lowest and the highest fifth
    [0.4]
    """
    memory = _check_states(memory_values, "memory_values")
    batch = _check_states(batch_values, "batch_values")
    n_bins = _check_n_bins(n_bins)
    if batch.shape[1] != memory.shape[1]:
        raise ValueError(
            f"batch_values must have {memory.shape[1]} features like memory_values, got "
            f"{batch.shape[1]}"
        )
    coverage = np.empty(memory.shape[1])
    for feature in range(memory.shape[1]):
        spans = _rank_bins(np.sort(memory[:, feature]), batch[:, feature], n_bins)
        touched = np.zeros(n_bins + 1, dtype=np.int64)  # a difference array over the bins
        np.add.at(touched, spans[:, 0], 1)
        np.add.at(touched, spans[:, 1] + 1, -1)
        coverage[feature] = (np.cumsum(touched)[:n_bins] > 0).mean()
    return coverage
