"""Tests of dqn_lessons.plots.training: labelled figures, the right panels, correct helpers."""

from __future__ import annotations

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import matplotlib

matplotlib.use("Agg")

from dataclasses import replace
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.animation import FuncAnimation
from matplotlib.figure import Figure

from dqn_lessons.config import PAPER_CONFIGS
from dqn_lessons.memory import ClusterMemory, QuantileMemory, ReplayMemory
from dqn_lessons.plots.training import (
    CARTPOLE_FEATURES,
    animate_frames,
    cartpole_frames,
    episode_view,
    feature_coverage,
    frames_to_html,
    greedy_episode_length,
    memory_size_run_view,
    memory_size_view,
    memory_states,
    plot_epsilon,
    plot_memory_histograms,
    plot_scores,
    running_mean,
)
from dqn_lessons.train import train


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def assert_labelled(ax):
    assert ax.get_xlabel(), "x axis has no label"
    assert ax.get_ylabel(), "y axis has no label"


def fake_result(n: int = 30):
    rng = np.random.default_rng(0)
    losses = rng.uniform(0.1, 2.0, n)
    losses[:5] = np.nan  # before learning starts
    return SimpleNamespace(
        scores=rng.integers(8, 300, n).astype(np.int64),
        epsilons=np.geomspace(1.0, 0.001, n),
        losses=losses,
    )


class AlwaysLeft:
    """A stand-in agent: the animation helpers only need ``act``."""

    def act(self, state, epsilon):
        return 0


# --- running_mean --------------------------------------------------------------------------


def naive_running_mean(x, window):
    return np.array([np.mean(x[max(0, i - window + 1) : i + 1]) for i in range(len(x))])


@pytest.mark.parametrize("window", [1, 3, 10, 100])
def test_running_mean_matches_a_naive_loop(window):
    x = np.random.default_rng(window).normal(size=57)
    np.testing.assert_allclose(running_mean(x, window), naive_running_mean(x, window))


@pytest.mark.parametrize("window", [0, -2, 2.5, True, "3"])
def test_running_mean_rejects_bad_window(window):
    with pytest.raises(ValueError, match="window"):
        running_mean([1.0, 2.0], window)


def test_running_mean_rejects_2d_input():
    with pytest.raises(ValueError, match="1-D"):
        running_mean(np.zeros((2, 2)), 2)


# --- score and ε curves -----------------------------------------------------------------------


def test_plot_scores_draws_scores_and_running_average():
    scores = np.array([10, 20, 30, 40, 50])
    ax = plot_scores(scores, window=2, label="cl1")
    assert_labelled(ax)
    assert len(ax.lines) == 2
    np.testing.assert_allclose(ax.lines[0].get_ydata(), scores)
    np.testing.assert_allclose(ax.lines[1].get_ydata(), running_mean(scores, 2))
    assert all("cl1" in text.get_text() for text in ax.get_legend().get_texts())


def test_plot_scores_uses_given_axes():
    fig, ax = plt.subplots()
    assert plot_scores([1, 2, 3], ax=ax) is ax


def test_plot_epsilon_is_labelled_and_log_scaled():
    ax = plot_epsilon(np.geomspace(1.0, 0.001, 20))
    assert_labelled(ax)
    assert ax.get_yscale() == "log"


# --- memory inspection ------------------------------------------------------------------------


def test_memory_states_of_a_full_ring_buffer_are_the_newest():
    memory = ReplayMemory(capacity=4, state_dim=2, seed=0)
    for i in range(10):
        memory.add([i, -i], action=0, reward=1.0, next_state=[0, 0], terminated=False)
    states = memory_states(memory)
    assert states.shape == (4, 2) and states.dtype == np.float32
    assert sorted(states[:, 0].tolist()) == [6.0, 7.0, 8.0, 9.0]


def test_memory_states_of_quantile_and_cluster_memories():
    quantile = QuantileMemory(capacity=5, state_dim=1, seed=0)
    cluster = ClusterMemory(capacity=6, state_dim=1, n_clusters=2, distance_on="state", seed=0)
    for x in [0.0, 10.0, 1.0, 9.0]:
        quantile.add([x], action=0, reward=0.0, next_state=[x], terminated=False)
        cluster.add([x], action=0, reward=0.0, next_state=[x], terminated=False)
    assert sorted(memory_states(quantile).ravel().tolist()) == [0.0, 1.0, 9.0, 10.0]
    assert sorted(memory_states(cluster).ravel().tolist()) == [0.0, 1.0, 9.0, 10.0]


def test_feature_coverage():
    visited = np.array([[0.0, 0.0, 1.0], [10.0, 4.0, 1.0]])
    memory = np.array([[2.0, 0.0, 1.0], [4.0, 4.0, 1.0]])
    np.testing.assert_allclose(feature_coverage(memory, visited), [0.2, 1.0, 1.0])
    with pytest.raises(ValueError, match="features"):
        feature_coverage(memory[:, :2], visited)


def test_plot_memory_histograms_one_labelled_panel_per_feature():
    rng = np.random.default_rng(0)
    visited = rng.normal(size=(500, 4))
    fig = plot_memory_histograms(visited[-50:] * 0.1, visited, bins=20)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 4
    for ax, name in zip(fig.axes, CARTPOLE_FEATURES, strict=True):
        assert_labelled(ax)
        assert ax.get_xlabel() == name
        assert len(ax.patches) >= 2  # the visited outline and the memory bars
        assert ax.get_yscale() == "log"


def test_plot_memory_histograms_checks_its_inputs():
    visited = np.zeros((10, 4))
    with pytest.raises(ValueError, match="feature_names"):
        plot_memory_histograms(visited, visited, feature_names=("a", "b"))
    with pytest.raises(ValueError, match="axes"):
        _, axes = plt.subplots(1, 2)
        plot_memory_histograms(visited, visited, axes=axes)
    with pytest.raises(ValueError, match="bins"):
        plot_memory_histograms(visited, visited, bins=0)


def test_memory_size_view_shows_the_last_transitions():
    visited = np.arange(400, dtype=np.float32).reshape(100, 4)
    fig = memory_size_view(visited, memory_size=10, at_step=50)
    assert len(fig.axes) == 4
    for ax in fig.axes:
        assert_labelled(ax)
    # a memory of 10 at step 50 spans 9 of the 49 steps visited so far
    assert "18%" in fig.axes[0].get_title()
    with pytest.raises(ValueError, match="memory_size"):
        memory_size_view(visited, memory_size=0)
    with pytest.raises(ValueError, match="at_step"):
        memory_size_view(visited, memory_size=10, at_step=0)
    with pytest.raises(ValueError, match="at_step"):
        memory_size_view(visited, memory_size=10, at_step=101)
    # before the memory is full it holds everything visited so far
    early = memory_size_view(visited, memory_size=10, at_step=5)
    assert "holding 5" in early._suptitle.get_text() and "100%" in early.axes[0].get_title()


def test_memory_size_run_view_trains_with_that_memory_size():
    tiny = replace(PAPER_CONFIGS["cl1"], episodes=100, max_steps=300)
    fig = memory_size_run_view(tiny, memory_size=100, window=2, progress=False)
    assert len(fig.axes) == 5  # scores on top, four histograms below
    for ax in fig.axes:
        assert_labelled(ax)
    assert "memory 100" in fig.axes[0].get_legend().get_texts()[0].get_text()
    assert "(100)" in fig.axes[1].get_legend().get_texts()[1].get_text()
    with pytest.raises(ValueError, match="memory_size"):
        memory_size_run_view(tiny, memory_size=10, progress=False)


# --- episode slider -------------------------------------------------------------------------


def test_episode_view_has_three_labelled_panels_and_a_marker():
    result = fake_result()
    fig = episode_view(result, 12, window=5)
    assert len(fig.axes) == 3
    for ax in fig.axes:
        assert ax.get_ylabel()
    assert fig.axes[-1].get_xlabel() == "episode"
    marker = fig.axes[0].lines[-1]
    assert marker.get_xdata()[0] == 12 and marker.get_ydata()[0] == result.scores[12]
    assert len(fig.axes[0].lines[0].get_xdata()) == 13  # the curve stops at the episode
    assert "episode 12" in fig._suptitle.get_text()


def test_episode_view_before_learning_says_so():
    fig = episode_view(fake_result(), 0)
    assert "not learning yet" in fig._suptitle.get_text()


@pytest.mark.parametrize("episode", [-1, 30, 2.0, None])
def test_episode_view_rejects_bad_episode(episode):
    with pytest.raises(ValueError, match="episode"):
        episode_view(fake_result(30), episode)


# --- the agent playing ------------------------------------------------------------------------


def test_cartpole_frames_are_few_rgb_uint8_images():
    frames = cartpole_frames(AlwaysLeft(), seed=0, max_steps=100, max_frames=5, shrink=4)
    assert 2 <= len(frames) <= 5
    for frame in frames:
        assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frames[0].shape == (100, 150, 3)  # 400 x 600 rendered, every 4th pixel kept


def test_cartpole_frames_of_a_tiny_trained_agent():
    tiny = replace(PAPER_CONFIGS["cl1"], episodes=3, learning_starts=64)
    agent = train(tiny, progress=False).agent
    frames = cartpole_frames(agent, seed=1, max_steps=50, max_frames=10)
    assert 2 <= len(frames) <= 10 and frames[0].shape == (200, 300, 3)
    assert 1 <= greedy_episode_length(agent, seed=1, max_steps=50) <= 50


def test_cartpole_frames_rejects_bad_arguments():
    with pytest.raises(ValueError, match="max_frames"):
        cartpole_frames(AlwaysLeft(), max_frames=1)
    with pytest.raises(ValueError, match="max_steps"):
        cartpole_frames(AlwaysLeft(), max_steps=0)


def test_animate_frames_and_html():
    frames = [np.full((20, 30, 3), i * 40, dtype=np.uint8) for i in range(3)]
    animation = animate_frames(frames, fps=10)
    assert isinstance(animation, FuncAnimation)
    assert "<script" in animation.to_jshtml()
    plt.close(animation._fig)
    html = frames_to_html(frames, fps=10)
    assert "<script" in html and "img" in html
    assert not plt.get_fignums()  # the player's figure was closed
    with pytest.raises(ValueError, match="frames"):
        animate_frames([])
