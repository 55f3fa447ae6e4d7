"""Tests of dqn_lessons.plots.quantile: bin demonstrations, batch coverage, the widget."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from dqn_lessons.plots.quantile import (
    DuplicateEdgesError,
    batch_coverage,
    equal_width_bins,
    memory_from_states,
    plot_batch_coverage,
    qcut_bins,
    quantile_bins_view,
    rank_bin_counts,
    tie_heavy_sample,
)


def skewed_memory(n: int = 2000, seed: int = 0) -> np.ndarray:
    """Most states near 0, a heavy tail: like a memory after the agent learned to balance."""
    rng = np.random.default_rng(seed)
    return (rng.standard_t(df=1.5, size=(n, 4)) * 0.05).astype(np.float32)


def test_equal_width_bins_on_low_diversity_data_leave_empty_bins():
    values = tie_heavy_sample(2000, 0.8, seed=0)
    result = equal_width_bins(values, 16)
    assert (result.counts == 0).any()
    assert result.counts.sum() == values.size
    np.testing.assert_allclose(np.diff(result.edges), np.diff(result.edges)[0])


def test_equal_width_bins_match_right_closed_intervals():
    values = np.array([0.0, 1.0, 1.5, 2.0, 4.0])
    result = equal_width_bins(values, 4)  # edges 0, 1, 2, 3, 4
    assert result.counts.tolist() == [2, 2, 0, 1]


def test_constant_feature_falls_into_one_bin():
    result = equal_width_bins(np.full(50, 3.0), 8)
    assert (result.counts > 0).sum() == 1 and result.counts.sum() == 50


def test_qcut_raises_on_ties_and_drops_on_request():
    values = tie_heavy_sample(2000, 0.8, seed=0)
    with pytest.raises(DuplicateEdgesError, match="unique"):
        qcut_bins(values, 16)
    dropped = qcut_bins(values, 16, duplicates="drop")
    assert dropped.duplicate_edges > 0
    assert dropped.counts.size == 16 - dropped.duplicate_edges
    assert dropped.counts.sum() == values.size
    assert issubclass(DuplicateEdgesError, ValueError)


def test_qcut_on_distinct_values_gives_equal_counts():
    result = qcut_bins(np.arange(64.0), 16)
    assert result.duplicate_edges == 0 and result.counts.tolist() == [4] * 16


@pytest.mark.parametrize("tie_fraction", [0.0, 0.5, 0.95, 1.0])
@pytest.mark.parametrize("n_bins", [1, 7, 16, 64])
def test_rank_bins_are_never_empty(tie_fraction, n_bins):
    values = tie_heavy_sample(500, tie_fraction, seed=1)
    counts = rank_bin_counts(values, n_bins)
    assert counts.sum() == values.size and (counts > 0).all()
    assert counts.max() - counts.min() <= 1


def test_rank_bin_counts_match_the_rank_formula():
    n, n_bins = 37, 8
    ranks = np.arange(n)
    partition = np.bincount(ranks * n_bins // n, minlength=n_bins)
    assert rank_bin_counts(np.zeros(n), n_bins).tolist() == partition.tolist()
    # the memory's draw for bin j, floor((j + u) n / B), stays in bin j or the rank just below
    u = np.linspace(0.0, 1.0, 1001)[:-1]
    for j in range(n_bins):
        drawn = np.floor((j + u) * n / n_bins).astype(int)
        assert set(drawn * n_bins // n) <= {j - 1, j}
        assert (drawn * n_bins // n == j).mean() > 0.5


def test_quantile_batches_cover_at_least_as_much_as_uniform_on_a_skewed_memory():
    states = skewed_memory()
    quantile = memory_from_states(states, "quantile", seed=0)
    uniform = memory_from_states(states, "uniform", seed=0)
    cov_q = np.mean([batch_coverage(states, quantile.sample(64).states, 16) for _ in range(50)], 0)
    cov_u = np.mean([batch_coverage(states, uniform.sample(64).states, 16) for _ in range(50)], 0)
    assert (cov_q == 1.0).all()  # one draw per rank bin of each feature, always
    assert (cov_q >= cov_u).all() and (cov_u < 1.0).any()


def test_batch_coverage_values():
    memory = np.arange(100.0)
    assert batch_coverage(memory, [0.0], 10).tolist() == [0.1]
    assert batch_coverage(memory, memory, 10).tolist() == [1.0]
    ties = np.array([0.0] * 50 + list(range(1, 51)), dtype=float)
    assert batch_coverage(ties, [0.0], 10).tolist() == [0.5]  # the tie spans 5 of 10 bins


def test_width_memory_refills_on_low_diversity_states():
    values = tie_heavy_sample(1000, 0.8, seed=2)
    states = np.stack([values, -values, values * 2, values], axis=1)
    memory = memory_from_states(states, "quantile", binning="width", seed=0)
    memory.sample(64)
    assert memory.last_refills > 0


def test_plot_batch_coverage_axes_are_labelled():
    states = skewed_memory(500)
    fig = plot_batch_coverage(states, states[:64], states[64:128], 16)
    assert len(fig.axes) == 8
    for ax in fig.axes:
        assert ax.get_xlabel() and ax.get_ylabel()
    plt.close(fig)


def test_view_is_labelled():
    # how long a redraw takes: benchmarks/bench_views.py
    states = skewed_memory()
    fig = quantile_bins_view(states, bins_per_feature=16, seed=0)
    assert isinstance(fig, Figure)
    assert all(ax.get_xlabel() and ax.get_ylabel() for ax in fig.axes)
    plt.close(fig)


@pytest.mark.parametrize("bins", [0, 501, 2.5, True])
def test_view_rejects_bad_bins_per_feature(bins):
    with pytest.raises(ValueError, match="bins_per_feature"):
        quantile_bins_view(skewed_memory(2000), bins_per_feature=bins)


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda: equal_width_bins([], 4), "values"),
        (lambda: equal_width_bins([1.0, np.nan], 4), "values"),
        (lambda: equal_width_bins([1.0, 2.0], 0), "n_bins"),
        (lambda: qcut_bins([1.0, 2.0], 2, duplicates="keep"), "duplicates"),
        (lambda: batch_coverage(np.zeros((5, 2)), np.zeros((2, 3)), 2), "batch_values"),
        (lambda: memory_from_states(np.zeros((5, 2)), kind="cluster"), "kind"),
        (lambda: tie_heavy_sample(10, 1.5), "tie_fraction"),
    ],
)
def test_bad_input_names_the_parameter(call, name):
    with pytest.raises(ValueError, match=name):
        call()
