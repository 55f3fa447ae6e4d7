"""Figures and small demonstrations of lesson 05: per-feature bins and batch coverage.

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

:func:`batch_coverage` measures how much of a memory's distribution a batch reaches, and
:func:`quantile_bins_view` is the lesson's widget callback.

>>> values = np.array([0.0] * 95 + [1.0, 2.0, 3.0, 40.0, 100.0])  # 95 ties, a sparse tail
>>> equal_width_bins(values, 8).counts.tolist()            # 5 of 8 equal-width bins empty
[98, 0, 0, 1, 0, 0, 0, 1]
>>> qcut_bins(values, 8, duplicates="drop").duplicate_edges  # 8 of 9 quantile edges are 0
7
>>> rank_bin_counts(values, 8).tolist()                    # never empty
[13, 12, 13, 12, 13, 12, 13, 12]
>>> plt.close("all")
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from dqn_lessons.memory import QuantileMemory, ReplayMemory
from dqn_lessons.plots.training import CARTPOLE_FEATURES
from dqn_lessons.seeding import SeedLike, as_generator

__all__ = [
    "BinCounts",
    "DuplicateEdgesError",
    "batch_coverage",
    "equal_width_bins",
    "memory_from_states",
    "plot_batch_coverage",
    "qcut_bins",
    "quantile_bins_view",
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
    if isinstance(n_bins, (bool, np.bool_)) or not isinstance(n_bins, (int, np.integer)):
        raise ValueError(f"{name} must be an int >= 1, got {n_bins!r}")
    if n_bins < 1:
        raise ValueError(f"{name} must be an int >= 1, got {n_bins}")
    return int(n_bins)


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
    if not 0.0 <= tie_fraction <= 1.0:
        raise ValueError(f"tie_fraction must be in [0, 1], got {tie_fraction!r}")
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


def memory_from_states(
    states, kind: str = "quantile", binning: str = "rank", seed: SeedLike = None
):
    """A package memory holding ``states`` (for sampling experiments on recorded states).

    Each state is stored as a transition to itself with action 0 and reward 0; only the
    states matter to the samplers compared here.

    Args:
        states: ``(n, d)`` finite states (e.g. ``memory_states(result.memory)``).
        kind: ``"quantile"`` (:class:`~dqn_lessons.memory.QuantileMemory`) or ``"uniform"``
            (:class:`~dqn_lessons.memory.ReplayMemory`).
        binning: the quantile memory's ``"rank"`` or ``"width"`` bins.
        seed: the memory's seed.

    Returns:
        The memory, with ``len(memory) == n`` and capacity ``n``.

    >>> memory = memory_from_states(np.arange(8.0).reshape(4, 2), kind="uniform", seed=0)
    >>> len(memory), memory.sample(2).states.shape
    (4, (2, 2))
    """
    array = _check_states(states, "states").astype(np.float32)
    n, d = array.shape
    if kind == "quantile":
        memory = QuantileMemory(n, d, seed=seed, binning=binning)
    elif kind == "uniform":
        memory = ReplayMemory(n, d, seed=seed)
    else:
        raise ValueError(f"kind must be 'quantile' or 'uniform', got {kind!r}")
    for state in array:
        memory.add(state, 0, 0.0, state, False)
    return memory


def _draws_per_rank_bin(sorted_values: np.ndarray, batch: np.ndarray, n_bins: int) -> np.ndarray:
    """(n_bins,) int64: draws of ``batch`` in each rank bin (a tied value: its first bin)."""
    spans = _rank_bins(sorted_values, batch, n_bins)
    return np.bincount(spans[:, 0], minlength=n_bins).astype(np.int64)


def plot_batch_coverage(
    memory_values,
    uniform_batch,
    quantile_batch,
    n_bins: int,
    feature_names: Sequence[str] = CARTPOLE_FEATURES,
) -> Figure:
    """A uniform and a quantile batch over the memory's distribution, two panels per feature.

    Top row: the histogram of the stored values of each feature, thin lines at the memory's
    ``1/n_bins``-quantiles (the rank-bin edges) and the two batches as ticks below it; the
    title gives each batch's :func:`batch_coverage`. Bottom row: how many draws of each batch
    fall into each rank bin, lowest values left; a bin at 0 is a part of the distribution the
    batch never showed the network.

    Args:
        memory_values: ``(n, d)`` stored states.
        uniform_batch, quantile_batch: ``(b, d)`` the batches' states.
        n_bins: rank bins per feature for the coverage (an int >= 1).
        feature_names: ``d`` axis labels.

    Returns:
        The Figure (``2 d`` Axes: the ``d`` histograms, then the ``d`` draw counts).
    """
    memory = _check_states(memory_values, "memory_values")
    uniform = _check_states(uniform_batch, "uniform_batch")
    quantile = _check_states(quantile_batch, "quantile_batch")
    n_bins = _check_n_bins(n_bins)
    d = memory.shape[1]
    if len(feature_names) != d:
        raise ValueError(f"feature_names must name {d} features, got {len(feature_names)}")
    cov_uniform = batch_coverage(memory, uniform, n_bins)
    cov_quantile = batch_coverage(memory, quantile, n_bins)
    fig, axes = plt.subplots(2, d, figsize=(3.3 * d, 6.2), layout="constrained", squeeze=False)
    bin_index = np.arange(n_bins + 1) - 0.5
    for f in range(d):
        values = np.sort(memory[:, f])
        ax = axes[0, f]
        counts, edges = np.histogram(values, bins=60)
        ax.stairs(counts, edges, fill=True, color="0.75", label="stored states")
        top = max(1, counts.max())
        quantile_edges = np.quantile(values, np.linspace(0.0, 1.0, n_bins + 1))[1:-1]
        ax.vlines(quantile_edges, 0, top, color="0.35", lw=0.4, alpha=0.6)
        ax.plot(
            uniform[:, f],
            np.full(len(uniform), -0.07 * top),
            "|",
            color="tab:blue",
            ms=9,
            label="uniform batch",
        )
        ax.plot(
            quantile[:, f],
            np.full(len(quantile), -0.16 * top),
            "|",
            color="tab:orange",
            ms=9,
            label="quantile (rank-bin) batch",
        )
        ax.set_ylim(-0.22 * top, 1.05 * top)
        ax.set_xlabel(feature_names[f])
        ax.set_ylabel("stored transitions")
        ax.set_title(
            f"coverage: uniform {cov_uniform[f]:.0%}, quantile {cov_quantile[f]:.0%}",
            fontsize="medium",
        )
        ax = axes[1, f]
        ax.stairs(
            _draws_per_rank_bin(values, uniform[:, f], n_bins),
            bin_index,
            color="tab:blue",
            lw=1.5,
            label="uniform batch",
        )
        ax.stairs(
            _draws_per_rank_bin(values, quantile[:, f], n_bins),
            bin_index,
            color="tab:orange",
            lw=1.5,
            label="quantile batch",
        )
        ax.axhline(0, color="black", lw=0.6)
        ax.set_xlabel(f"rank bin of {feature_names[f]} (low → high)")
        ax.set_ylabel("draws in the batch")
    axes[0, 0].legend(loc="upper left", fontsize="x-small")
    axes[1, 0].legend(loc="upper left", fontsize="x-small")
    fig.suptitle(f"Which of the memory's {n_bins} rank bins per feature a batch reaches")
    return fig


def quantile_bins_view(memory_states, bins_per_feature: int = 16, seed: int = 0) -> Figure:
    """Widget callback: a uniform and a rank-bin batch of ``bins_per_feature × d`` draws.

    Builds a :class:`~dqn_lessons.memory.QuantileMemory` and a
    :class:`~dqn_lessons.memory.ReplayMemory` holding ``memory_states`` (the same seed),
    draws one batch from each and shows them with :func:`plot_batch_coverage`. The suptitle
    also counts the *empty* equal-width bins (the paper's code's binning) per feature.

    Args:
        memory_states: ``(n, d)`` stored states, ``n >= bins_per_feature × d``.
        bins_per_feature: bins per feature (the paper: 64 / 4 = 16), an int >= 1.
        seed: seed of both memories' sampling.

    Returns:
        The Figure.

    Raises:
        ValueError: naming ``bins_per_feature`` if it is not an int in [1, n // d].

    >>> states = np.random.default_rng(0).standard_t(2, size=(300, 4))
    >>> fig = quantile_bins_view(states, bins_per_feature=8)
    >>> [ax.get_xlabel() for ax in fig.axes][:2]
    ['cart position', 'cart velocity']
    >>> plt.close(fig)
    """
    states = _check_states(memory_states, "memory_states")
    n, d = states.shape
    if (
        isinstance(bins_per_feature, (bool, np.bool_))
        or not isinstance(bins_per_feature, (int, np.integer))
        or not 1 <= bins_per_feature <= n // d
    ):
        raise ValueError(
            f"bins_per_feature must be an int in [1, {n // d}] (the batch, bins_per_feature "
            f"× {d}, must fit in the {n} stored states), got {bins_per_feature!r}"
        )
    batch_size = int(bins_per_feature) * d
    quantile = memory_from_states(states, "quantile", seed=seed).sample(batch_size).states
    uniform = memory_from_states(states, "uniform", seed=seed).sample(batch_size).states
    names = CARTPOLE_FEATURES if d == len(CARTPOLE_FEATURES) else [f"feature {i}" for i in range(d)]
    fig = plot_batch_coverage(states, uniform, quantile, int(bins_per_feature), names)
    empty = [
        int((equal_width_bins(states[:, f], bins_per_feature).counts == 0).sum()) for f in range(d)
    ]
    fig.suptitle(
        f"{bins_per_feature} bins per feature, batch {batch_size}; empty equal-width bins per "
        f"feature: {empty}"
    )
    return fig
