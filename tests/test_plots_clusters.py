"""Tests of dqn_lessons.plots.clusters: rebuilt transitions, labels, weights, batches, figures."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from dqn_lessons.envs import make_cartpole
from dqn_lessons.memory import ClusterMemory
from dqn_lessons.plots.clusters import (
    WEIGHTINGS,
    Transitions,
    batch_composition,
    cluster_labels,
    cluster_view,
    cluster_weights_at,
    fill_cluster_memory,
    normalised_entropy,
    plot_batch_composition,
    plot_cluster_sizes,
    plot_clusters,
    plot_weight_heatmaps,
    transitions_from_run,
    weight_grid,
    weighting_view,
)
from dqn_lessons.plots.training import memory_states

MAX_K = 16


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _rollout(episodes: int = 150, limit: int = 60, seed: int = 0) -> Transitions:
    """Random-action CartPole episodes, as a stream of transitions."""
    env = make_cartpole(max_episode_steps=limit)
    rng = np.random.default_rng(seed)
    rows = []
    for episode in range(episodes):
        state, _ = env.reset(seed=seed + episode)
        done = False
        while not done:
            action = int(rng.integers(2))
            next_state, reward, term, trunc, _ = env.step(action)
            rows.append((state, action, reward, next_state, term))
            state, done = next_state, term or trunc
    states, actions, rewards, next_states, terminated = zip(*rows, strict=True)
    return Transitions(
        np.array(states, np.float32),
        np.array(actions, np.int64),
        np.array(rewards, np.float32),
        np.array(next_states, np.float32),
        np.array(terminated, bool),
    )


@pytest.fixture(scope="module")
def stream() -> Transitions:
    return _rollout()


@pytest.fixture(scope="module")
def memory8(stream) -> ClusterMemory:
    return fill_cluster_memory(stream, n_clusters=8, capacity=400).memory


# --- recorded transitions ---------------------------------------------------------------------


def test_transitions_from_run_returns_the_recorded_stream():
    from dataclasses import replace

    from dqn_lessons.config import PAPER_CONFIGS
    from dqn_lessons.train import train

    result = train(
        replace(PAPER_CONFIGS["cl1"], episodes=3), progress=False, record_transitions=True
    )
    stream = transitions_from_run(result)
    assert len(stream.actions) == result.steps
    np.testing.assert_array_equal(
        stream.next_states[:-1][~stream.terminated[:-1]], stream.states[1:][~stream.terminated[:-1]]
    )
    assert stream.terminated.sum() == 3


def test_transitions_from_run_needs_recorded_transitions():
    class Result:
        transitions = None

    with pytest.raises(ValueError, match="record_transitions"):
        transitions_from_run(Result())


# --- filling and labels -----------------------------------------------------------------------


@pytest.mark.parametrize("k", [1, 3, 8, MAX_K])
@pytest.mark.parametrize("distance_on", ["transition", "state"])
def test_labels_agree_with_cluster_sizes(stream, k, distance_on):
    fill = fill_cluster_memory(stream, k, capacity=400, distance_on=distance_on)
    labels = cluster_labels(fill.memory)
    np.testing.assert_array_equal(np.bincount(labels, minlength=k), fill.memory.cluster_sizes)
    assert labels.shape == (len(fill.memory),) == (memory_states(fill.memory).shape[0],)
    np.testing.assert_array_equal(fill.sizes[-1], fill.memory.cluster_sizes)
    assert fill.added[-1] == len(stream.actions)
    assert (np.diff(fill.sizes.sum(axis=1)) >= 0).all()
    assert fill.sizes.max() <= fill.memory.cluster_capacity


def test_labels_match_the_nearest_centre_of_each_stored_state():
    """With distance on the state, and no eviction, each state joined the nearest centre."""
    rng = np.random.default_rng(1)
    points = rng.normal(size=(60, 2)).astype(np.float32)
    stream = Transitions(
        points, np.zeros(60, np.int64), np.ones(60, np.float32), points, np.zeros(60, bool)
    )
    memory = fill_cluster_memory(stream, 5, capacity=500, distance_on="state").memory
    centres = memory.centres
    stored = memory_states(memory)
    nearest = np.argmin(((stored[:, None] - centres[None]) ** 2).sum(axis=2), axis=1)
    np.testing.assert_array_equal(cluster_labels(memory), nearest)


# --- weights, heat maps and batches -----------------------------------------------------------


@pytest.mark.parametrize("weighting", WEIGHTINGS)
@pytest.mark.parametrize("k", [1, 2, 3, 7, MAX_K])
def test_composition_sums_to_the_batch_for_every_weighting_and_k(stream, weighting, k):
    memory = fill_cluster_memory(stream, k, capacity=400).memory
    for state in stream.states[::97]:
        counts = batch_composition(memory, 64, state, weighting)
        assert counts.shape == (k,) and counts.sum() == 64 and (counts >= 0).all()
        floored = batch_composition(memory, 64, state, weighting, rounding="floor")
        assert (floored <= counts).all() and 64 - floored.sum() < k


@pytest.mark.parametrize("weighting", WEIGHTINGS)
def test_composition_is_what_the_memory_samples(stream, weighting):
    fill = fill_cluster_memory(stream, 6, capacity=400, weighting=weighting)
    state = stream.next_states[-1]
    batch = fill.memory.sample(64, state=state)
    sampled = np.bincount(batch.indices // fill.memory.cluster_capacity, minlength=6)
    np.testing.assert_array_equal(batch_composition(fill.memory, 64, state), sampled)


def test_uniform_floor_loses_what_the_paper_code_lost(memory8):
    floored = batch_composition(memory8, 64, weighting="uniform", rounding="floor")
    assert floored.sum() == 8 * (64 // 8)
    memory3 = ClusterMemory(30, 1, 3, seed=0)
    for x in range(3):
        memory3.add([x], 0, 1.0, [x], False)
    assert batch_composition(memory3, 64, rounding="floor").sum() == 63
    assert batch_composition(memory3, 64).tolist() == [22, 21, 21]


@pytest.mark.parametrize("weighting", WEIGHTINGS)
def test_heat_maps_are_finite_weights(memory8, stream, weighting):
    heat = weight_grid(memory8, weighting, stream.states[0], features=(1, 3), grid=15)
    assert heat.weights.shape == (15, 15, 8)
    assert np.isfinite(heat.weights).all()
    assert (heat.weights >= 0).all() and (heat.weights <= 1 + 1e-12).all()
    np.testing.assert_allclose(heat.weights.sum(axis=2), 1.0)


def test_heat_map_point_matches_the_memory_weights(stream):
    for weighting in ("normalised", "reciprocal"):
        memory = fill_cluster_memory(stream, 4, capacity=400, weighting=weighting).memory
        state = stream.states[5]
        heat = weight_grid(
            memory,
            weighting,
            state,
            features=(1, 3),
            grid=2,
            extent=(state[1], state[1] + 1, state[3], state[3] + 1),
        )
        np.testing.assert_allclose(heat.weights[0, 0], memory.cluster_weights(state), atol=1e-6)


def test_reciprocal_weights_concentrate_more_than_normalised(stream):
    """The bias of §III-F: reciprocal weights crown the nearest centre, normalised stay near 1/k."""
    states = stream.states[::7]
    for k in (4, 8, MAX_K):
        memory = fill_cluster_memory(stream, k, capacity=400).memory
        normalised = cluster_weights_at(memory, states, "normalised")
        reciprocal = cluster_weights_at(memory, states, "reciprocal")
        assert reciprocal.max(axis=1).mean() > normalised.max(axis=1).mean()
        entropy_n = np.mean([normalised_entropy(w) for w in normalised])
        entropy_r = np.mean([normalised_entropy(w) for w in reciprocal])
        assert entropy_r < entropy_n
        # normalised weights never exceed 1 / (k - 1): close to uniform for large k
        assert normalised.max() <= 1 / (k - 1) + 1e-12
        assert entropy_n > 0.95


def test_a_state_on_a_centre_takes_the_reciprocal_batch(memory8):
    centre = memory8.centres[2]
    counts = batch_composition(memory8, 64, centre, "reciprocal")
    assert counts[2] == 64
    assert batch_composition(memory8, 64, centre, "normalised").max() < 64 / 7 + 1


# --- figures and widget callbacks -------------------------------------------------------------


def _assert_labelled(fig: Figure, k: int) -> None:
    assert isinstance(fig, Figure)
    axes = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert axes
    for ax in axes:
        assert ax.get_xlabel() and ax.get_ylabel()
        assert f"k = {k}" in ax.get_title()


@pytest.mark.parametrize("k", [1, MAX_K])
def test_cluster_view_is_a_labelled_figure(stream, k):
    fig = cluster_view(k, stream, capacity=400)
    _assert_labelled(fig, k)
    assert len(fig.axes) == 2


@pytest.mark.parametrize("k", [1, MAX_K])
@pytest.mark.parametrize("weighting", WEIGHTINGS)
def test_weighting_view_is_a_labelled_figure(stream, k, weighting):
    fig = weighting_view(k, weighting, stream, capacity=400, grid=11)
    _assert_labelled(fig, k)
    colourbars = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert len(colourbars) == 1 and colourbars[0].get_ylabel()


def test_plot_functions_return_labelled_figures(memory8, stream):
    fill = fill_cluster_memory(stream, 8, capacity=400)
    state = stream.next_states[-1]
    for fig in (
        plot_clusters(memory8),
        plot_clusters(memory8, features=(0, 1)),
        plot_cluster_sizes(fill.added, fill.sizes, fill.memory.cluster_capacity),
        plot_weight_heatmaps(memory8, state, grid=9),
        plot_weight_heatmaps(memory8, state, grid=9, cluster=0, weightings=("reciprocal",)),
        plot_batch_composition(memory8, 64, state),
    ):
        _assert_labelled(fig, 8)


# --- bad input --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda s, m: cluster_view(0, s), "n_clusters"),
        (lambda s, m: cluster_view(401, s, capacity=400), "n_clusters"),
        (lambda s, m: cluster_view(2, s, distance_on="action"), "distance_on"),
        (lambda s, m: cluster_view(2, "not a stream"), "transitions"),
        (lambda s, m: weighting_view(2, "softmax", s), "weighting"),
        (
            lambda s, m: weighting_view(2, "reciprocal", s, current_state=[0.0, 1.0]),
            "current_state",
        ),
        (lambda s, m: batch_composition(m, 0, s.states[0]), "batch_size"),
        (lambda s, m: batch_composition(m, 64, None, "normalised"), "state"),
        (lambda s, m: batch_composition(m, 64, s.states[0], rounding="up"), "rounding"),
        (lambda s, m: weight_grid(m, "normalised", s.states[0], features=(1, 1)), "features"),
        (lambda s, m: weight_grid(m, "normalised", s.states[0], features=(0, 4)), "features"),
        (lambda s, m: weight_grid(m, "normalised", s.states[0], grid=1), "grid"),
        (lambda s, m: plot_clusters(ClusterMemory(10, 4, 2)), "memory"),
        (lambda s, m: plot_weight_heatmaps(m, s.states[0], cluster=8), "cluster"),
        (lambda s, m: fill_cluster_memory(s, 2, record_every=0), "record_every"),
    ],
)
def test_bad_input_raises_value_error_naming_the_parameter(stream, memory8, call, name):
    with pytest.raises(ValueError, match=name):
        call(stream, memory8)
