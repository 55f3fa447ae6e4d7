"""Figures of lesson 05: per-feature bins and batch coverage (the bins and the coverage are
computed in :mod:`dqn_lessons.binning`, beside the memories, and re-exported here).

The three ways to cut one feature into ``B`` bins (:func:`equal_width_bins`, :func:`qcut_bins`,
:func:`rank_bin_counts`) and why only the last never fails are described in
:mod:`dqn_lessons.binning`; the examples below show the difference.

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

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from dqn_lessons.binning import (  # re-exported: the bins are computed beside the memories
    BinCounts,
    DuplicateEdgesError,
    _check_n_bins,
    _check_states,
    _rank_bins,
    batch_coverage,
    equal_width_bins,
    qcut_bins,
    rank_bin_counts,
    tie_heavy_sample,
)
from dqn_lessons.memory import QuantileMemory, ReplayMemory
from dqn_lessons.plots.training import CARTPOLE_FEATURES
from dqn_lessons.seeding import SeedLike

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
