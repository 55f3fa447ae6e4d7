import matplotlib

matplotlib.use("Agg")
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pytest

from dqn_lessons.memory import SumTree
from dqn_lessons.plots.beyond import (
    max_bias,
    plot_multiagent,
    plot_overestimation,
    plot_sampling_check,
    section_results,
    sumtree_frequencies,
)


def test_sumtree_frequencies_follow_the_values():
    tree = SumTree(5)
    tree.update_many(np.arange(5), np.array([2.0, 0.0, 1.0, 5.0, 2.0]))
    expected, observed = sumtree_frequencies(tree, draws=50_000, seed=1)
    np.testing.assert_allclose(expected, [0.2, 0.0, 0.1, 0.5, 0.2])
    np.testing.assert_allclose(observed, expected, atol=0.01)
    assert observed[1] == 0.0
    fig = plot_sampling_check(expected, observed, draws=50_000)
    assert fig.axes[0].get_ylabel() == "probability"
    plt.close(fig)


def test_sumtree_frequencies_bad_input():
    with pytest.raises(ValueError, match="total"):
        sumtree_frequencies(SumTree(3))
    with pytest.raises(ValueError, match="draws"):
        tree = SumTree(2)
        tree.update(0, 1.0)
        sumtree_frequencies(tree, draws=0)
    with pytest.raises(ValueError, match="expected and observed"):
        plot_sampling_check([0.5, 0.5], [1.0])


def test_max_bias_double_is_biased_with_correlated_errors_or_unequal_values():
    shared = max_bias((2, 8), correlation=0.8, trials=20_000, seed=0)
    assert (shared["double"] > 0.1).all() and (shared["double"] < shared["single"]).all()
    unequal = max_bias((2, 8), gap=0.3, trials=20_000, seed=0)
    assert (unequal["double"] < -0.05).all() and (unequal["single"] > 0).all()
    assert "reduces" in plot_overestimation(shared).axes[0].get_title()
    with pytest.raises(ValueError, match="correlation"):
        max_bias(correlation=1.5)
    with pytest.raises(ValueError, match="gap"):
        max_bias(gap=-1.0)


def test_max_bias_single_is_biased_double_is_not():
    bias = max_bias((1, 4, 16), trials=20_000, seed=0)
    assert abs(bias["single"][0]) < 0.03
    assert np.all(np.diff(bias["single"]) > 0) and bias["single"][-1] > 1.5
    np.testing.assert_allclose(bias["double"], 0.0, atol=0.03)
    fig = plot_overestimation(bias)
    assert fig.axes[0].get_xlabel() == "number of actions"
    plt.close(fig)
    with pytest.raises(ValueError, match="n_actions"):
        max_bias([0])
    with pytest.raises(ValueError, match="noise"):
        max_bias(noise=0.0)


def test_plot_multiagent():
    scores = {"private": np.array([10.0, np.nan]), "shared": np.array([20.0, 30.0])}
    coverage = {mode: np.full((2, 4), 0.5) for mode in scores}
    fig = plot_multiagent(scores, coverage)
    assert len(fig.axes) == 2
    plt.close(fig)
    with pytest.raises(ValueError, match="same modes"):
        plot_multiagent(scores, {"private": coverage["private"]})


def test_section_results_reads_shipped_runs_without_running(tmp_path):
    runs = {
        "a": [SimpleNamespace(seed=s) for s in range(5)],
        "b": [SimpleNamespace(seed=s) for s in (1, 3)],
    }
    chosen, source = section_results(runs, ["a", "b"], tmp_path)
    assert source == "shipped" and chosen["b"] == runs["b"]
    assert not list(tmp_path.iterdir())  # nothing was run
