"""Tests for dqn_lessons.memory: shared behaviour over every memory, then each memory alone."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dqn_lessons.memory import (
    Batch,
    ClusterMemory,
    PrioritizedMemory,
    QuantileMemory,
    ReplayMemory,
    SumTree,
    largest_remainder_shares,
    normalised_weights,
    reciprocal_weights,
)

STATE_DIM = 4
FEW = settings(max_examples=40, deadline=None)

# Every memory configuration, built as factory(capacity, seed).
FACTORIES = {
    "replay": lambda capacity, seed: ReplayMemory(capacity, STATE_DIM, seed=seed),
    "quantile_rank": lambda capacity, seed: QuantileMemory(capacity, STATE_DIM, seed=seed),
    "quantile_width": lambda capacity, seed: QuantileMemory(
        capacity, STATE_DIM, seed=seed, binning="width"
    ),
    "quantile_width_fallback": lambda capacity, seed: QuantileMemory(
        capacity, STATE_DIM, seed=seed, binning="width_fallback"
    ),
    "cluster_uniform": lambda capacity, seed: ClusterMemory(
        capacity, STATE_DIM, n_clusters=min(4, capacity), seed=seed
    ),
    "cluster_normalised": lambda capacity, seed: ClusterMemory(
        capacity, STATE_DIM, n_clusters=min(4, capacity), weighting="normalised", seed=seed
    ),
    "cluster_reciprocal": lambda capacity, seed: ClusterMemory(
        capacity, STATE_DIM, n_clusters=min(4, capacity), weighting="reciprocal", seed=seed
    ),
    "cluster_state_distance": lambda capacity, seed: ClusterMemory(
        capacity, STATE_DIM, n_clusters=min(3, capacity), distance_on="state", seed=seed
    ),
    "cluster_standardised": lambda capacity, seed: ClusterMemory(
        capacity,
        STATE_DIM,
        n_clusters=min(4, capacity),
        weighting="normalised",
        distance_scaling="standardised",
        seed=seed,
    ),
    "prioritized": lambda capacity, seed: PrioritizedMemory(
        capacity, STATE_DIM, beta_steps=5, seed=seed
    ),
}
# Ring buffers that refuse a batch larger than they hold.
AT_MOST_STORED = {"replay", "prioritized"}
ALL = pytest.mark.parametrize("kind", list(FACTORIES))
CURRENT_STATE = np.zeros(STATE_DIM, dtype=np.float32)


def fill(memory, n: int, seed: int = 0, start_id: int = 0) -> np.ndarray:
    """Add n random transitions whose reward is a unique id; return their states."""
    rng = np.random.default_rng(seed)
    states = rng.normal(size=(n, STATE_DIM)).astype(np.float32)
    for i, state in enumerate(states):
        memory.add(state, int(rng.integers(2)), float(start_id + i), -state, bool(i % 7 == 0))
    return states


def draw(memory, batch_size: int) -> Batch:
    return memory.sample(batch_size, state=CURRENT_STATE)


# ----------------------------------------------------------------------------------------------
# Shared behaviour
# ----------------------------------------------------------------------------------------------


@ALL
def test_batch_has_documented_shapes_and_dtypes(kind):
    memory = FACTORIES[kind](100, 0)
    fill(memory, 50)
    batch = draw(memory, 16)
    assert isinstance(batch, Batch)
    assert batch.states.shape == (16, STATE_DIM) and batch.states.dtype == np.float32
    assert batch.next_states.shape == (16, STATE_DIM) and batch.next_states.dtype == np.float32
    assert batch.actions.shape == (16,) and batch.actions.dtype == np.int64
    assert batch.rewards.shape == (16,) and batch.rewards.dtype == np.float32
    assert batch.terminated.shape == (16,) and batch.terminated.dtype == np.float32
    assert batch.indices.shape == (16,) and batch.indices.dtype == np.int64
    if kind == "prioritized":
        assert batch.weights.shape == (16,) and batch.weights.dtype == np.float32
    else:
        assert batch.weights is None
    assert set(np.unique(batch.terminated)) <= {0.0, 1.0}


@ALL
def test_a_batch_row_is_one_stored_transition(kind):
    memory = FACTORIES[kind](100, 0)
    fill(memory, 60)
    batch = draw(memory, 32)
    np.testing.assert_array_equal(batch.next_states, -batch.states)  # added as (s, -s)
    ids = batch.rewards.astype(int)
    np.testing.assert_array_equal(batch.terminated, (ids % 7 == 0).astype(np.float32))


@ALL
def test_terminated_is_stored_as_one(kind):
    memory = FACTORIES[kind](10, 0)
    for _ in range(3):
        memory.add(np.ones(STATE_DIM), 0, 0.0, np.ones(STATE_DIM), True)
    assert draw(memory, 2).terminated.tolist() == [1.0, 1.0]


@ALL
def test_same_seed_gives_same_batches(kind):
    batches = []
    for _ in range(2):
        memory = FACTORIES[kind](200, 123)
        fill(memory, 300)
        batches.append([draw(memory, 24) for _ in range(3)])
    for first, second in zip(*batches, strict=True):
        for a, b in zip(first[:6], second[:6], strict=True):
            np.testing.assert_array_equal(a, b)


@ALL
def test_sampling_an_empty_memory_raises(kind):
    with pytest.raises(ValueError, match="empty"):
        draw(FACTORIES[kind](10, 0), 1)


@ALL
@pytest.mark.parametrize("batch_size", [0, -3, 2.5, True, "8"])
def test_bad_batch_size_raises(kind, batch_size):
    memory = FACTORIES[kind](10, 0)
    fill(memory, 10)
    with pytest.raises(ValueError, match="batch_size"):
        draw(memory, batch_size)


BAD_TRANSITIONS = [
    ("state", dict(state=np.zeros(3))),
    ("state", dict(state=np.zeros((2, STATE_DIM)))),
    ("state", dict(state=[0.0, np.nan, 0.0, 0.0])),
    ("state", dict(state="abcd")),
    ("next_state", dict(next_state=[0.0, 0.0, np.inf, 0.0])),
    ("next_state", dict(next_state=np.zeros(5))),
    ("reward", dict(reward=np.nan)),
    ("reward", dict(reward=-np.inf)),
    ("reward", dict(reward="one")),
    ("action", dict(action=-1)),
    ("action", dict(action=1.0)),
    ("action", dict(action=True)),
    ("terminated", dict(terminated=2)),
    ("terminated", dict(terminated="yes")),
]


@ALL
@pytest.mark.parametrize("name, change", BAD_TRANSITIONS)
def test_bad_transition_raises_naming_the_argument(kind, name, change):
    memory = FACTORIES[kind](10, 0)
    transition = dict(
        state=np.zeros(STATE_DIM),
        action=0,
        reward=0.0,
        next_state=np.zeros(STATE_DIM),
        terminated=False,
    )
    transition.update(change)
    with pytest.raises(ValueError, match=name):
        memory.add(**transition)
    assert len(memory) == 0


@ALL
def test_huge_but_finite_states_and_numpy_types_are_accepted(kind):
    memory = FACTORIES[kind](10, 0)
    huge = np.full(STATE_DIM, 3e38, dtype=np.float32)  # a float32 sum of these overflows
    memory.add(huge, np.int64(1), np.float32(1.0), huge, np.bool_(False))
    memory.add(list(-huge.astype(float)), 0, 2, -huge, 0)
    assert len(memory) == 2
    assert np.isfinite(draw(memory, 2).states).all()


@pytest.mark.parametrize(
    "build, name",
    [
        (lambda: ReplayMemory(0, 4), "capacity"),
        (lambda: ReplayMemory(10, 0), "state_dim"),
        (lambda: ReplayMemory(10.0, 4), "capacity"),
        (lambda: QuantileMemory(-1, 4), "capacity"),
        (lambda: QuantileMemory(10, 4, binning="qcut"), "binning"),
        (lambda: ClusterMemory(10, 0, 2), "state_dim"),
        (lambda: ClusterMemory(10, 4, 0), "n_clusters"),
        (lambda: ClusterMemory(10, 4, 11), "n_clusters"),
        (lambda: ClusterMemory(10, 4, 2.0), "n_clusters"),
        (lambda: ClusterMemory(10, 4, 2, weighting="inverse"), "weighting"),
        (lambda: ClusterMemory(10, 4, 2, distance_on="action"), "distance_on"),
        (lambda: ClusterMemory(10, 4, 2, distance_scaling="zscore"), "distance_scaling"),
        (lambda: ReplayMemory(10, 4, seed=-1), "seed"),
        (lambda: PrioritizedMemory(0, 4), "capacity"),
        (lambda: PrioritizedMemory(10, 4.0), "state_dim"),
        (lambda: PrioritizedMemory(10, 4, seed="x"), "seed"),
    ],
)
def test_bad_constructor_arguments_raise(build, name):
    with pytest.raises(ValueError, match=name):
        build()


@ALL
@FEW
@given(
    capacity=st.integers(1, 40),
    n_added=st.integers(1, 120),
    batch_size=st.integers(1, 70),
    seed=st.integers(0, 1000),
)
def test_batches_hold_only_live_transitions_and_have_the_exact_size(
    kind, capacity, n_added, batch_size, seed
):
    memory = FACTORIES[kind](capacity, seed)
    fill(memory, n_added, seed=seed)
    assert 1 <= len(memory) <= memory.capacity <= capacity
    if kind in AT_MOST_STORED:
        batch_size = min(batch_size, len(memory))
    batch = draw(memory, batch_size)
    assert len(batch.rewards) == batch_size
    # Rewards are unique ids; only the last len(memory) ids are still stored (none evicted
    # for the uniform and quantile ring buffers; for clusters a subset of the recent ones).
    ids = batch.rewards.astype(int)
    assert (ids < n_added).all()
    if kind.startswith("cluster"):
        assert set(ids) <= set(stored_ids(memory))
    else:
        assert (ids >= n_added - len(memory)).all()


def stored_ids(memory: ClusterMemory) -> list[int]:
    m = memory.cluster_capacity
    sizes = memory.cluster_sizes
    slots = [c * m + p for c in range(memory.n_clusters) for p in range(sizes[c])]
    return memory._storage.rewards[slots].astype(int).tolist()


# ----------------------------------------------------------------------------------------------
# ReplayMemory
# ----------------------------------------------------------------------------------------------


def test_replay_ring_buffer_overwrites_the_oldest():
    memory = ReplayMemory(5, STATE_DIM, seed=0)
    fill(memory, 12)
    assert len(memory) == 5
    assert set(memory.sample(5).rewards.astype(int)) <= {7, 8, 9, 10, 11}
    seen = set()
    for _ in range(50):
        seen |= set(memory.sample(5).rewards.astype(int).tolist())
    assert seen == {7, 8, 9, 10, 11}


def test_replay_batch_larger_than_memory_raises():
    memory = ReplayMemory(100, STATE_DIM, seed=0)
    fill(memory, 10)
    with pytest.raises(ValueError, match=r"batch_size .*larger than the memory holds"):
        memory.sample(11)
    assert len(memory.sample(10).rewards) == 10


def test_replay_samples_with_replacement_as_docs_fidelity_says():
    # docs/fidelity.md ("Sampling"): a batch of 64 from a full memory of 2000 repeats a
    # transition with probability 1 - prod(1 - i/2000) over i < 64, about 0.64 ("two times in
    # three"); the paper's code samples without replacement and never repeats one.
    analytic = 1.0 - np.prod(1.0 - np.arange(64) / 2000)
    assert round(analytic, 2) == 0.64
    memory = ReplayMemory(2000, STATE_DIM, seed=0)
    fill(memory, 2000)
    repeats = [len(set(memory.sample(64).indices.tolist())) < 64 for _ in range(2000)]
    assert abs(np.mean(repeats) - analytic) < 0.04  # 2000 batches: sd about 0.011


def test_replay_indices_are_storage_slots():
    memory = ReplayMemory(8, STATE_DIM, seed=0)
    fill(memory, 20)
    batch = memory.sample(8)
    # Slot k holds the transition added last among those with id % 8 == k.
    assert ((batch.rewards.astype(int) % 8) == batch.indices).all()


# ----------------------------------------------------------------------------------------------
# QuantileMemory
# ----------------------------------------------------------------------------------------------


@FEW
@given(
    capacity=st.integers(1, 30),
    values=st.lists(st.integers(-3, 3), min_size=1, max_size=100),
    binning=st.sampled_from(["rank", "width", "width_fallback"]),
)
def test_quantile_incremental_order_equals_a_fresh_sort(capacity, values, binning):
    # Few distinct values, so ties (and evicting one of several equal values) are common.
    memory = QuantileMemory(capacity, 2, seed=0, binning=binning)
    for i, v in enumerate(values):
        memory.add([v, -0.5 * v + (i % 2)], 0, float(i), [0.0, 0.0], False)
        n = len(memory)
        stored = memory._storage.states[:n]
        order = memory._sorted_slots[:, :n]  # row f: the stored slots by ascending feature f
        assert order.shape == (2, n)
        for feature in range(2):
            assert sorted(order[feature].tolist()) == list(range(n))  # a permutation of slots
            np.testing.assert_array_equal(
                stored[order[feature], feature], np.sort(stored[:, feature])
            )
            np.testing.assert_array_equal(
                memory._sorted_values[feature, :n], np.sort(stored[:, feature])
            )


def test_quantile_splits_the_batch_across_features_in_rank_bins():
    n, batch_size = 64, 64  # 16 bins per feature, 4 ranks per bin
    memory = QuantileMemory(n, STATE_DIM, seed=0)
    states = fill(memory, n)
    batch = memory.sample(batch_size)
    ranks = np.argsort(np.argsort(states, axis=0), axis=0)  # rank of each stored value
    for feature in range(STATE_DIM):
        rows = slice(16 * feature, 16 * (feature + 1))
        drawn_ranks = ranks[batch.indices[rows], feature]
        np.testing.assert_array_equal(drawn_ranks // 4, np.arange(16))


def test_quantile_remainder_goes_to_the_first_features():
    memory = QuantileMemory(50, STATE_DIM, seed=0)
    fill(memory, 50)
    assert len(memory.sample(10).rewards) == 10  # bins 3, 3, 2, 2
    assert len(memory.sample(2).rewards) == 2  # more features than draws: 1, 1, 0, 0


@pytest.mark.parametrize("n_added", [1, 5, 200])
def test_quantile_rank_bins_never_fail_on_constant_features(n_added):
    memory = QuantileMemory(100, STATE_DIM, seed=0)
    for i in range(n_added):
        memory.add([1.0, 1.0, 1.0, float(i % 2)], 0, float(i), [0.0] * 4, False)
    batch = memory.sample(64)
    assert len(batch.rewards) == 64
    assert memory.last_refills == 0


def test_quantile_width_bins_refill_empty_bins_and_count_them():
    memory = QuantileMemory(100, STATE_DIM, seed=0, binning="width")
    for i in range(100):  # feature 0 constant, feature 1 two values, 2 and 3 spread evenly
        memory.add([0.5, float(i % 2), float(i), -float(i)], 0, float(i), [0.0] * 4, False)
    batch = memory.sample(64)
    assert len(batch.rewards) == 64
    # 16 bins: constant -> 15 empty; two values at the ends -> 14 empty; 100 evenly -> none.
    assert memory.last_refills == 15 + 14
    memory.sample(64)
    assert memory.refills == 2 * 29


def test_quantile_width_fallback_draws_a_feature_uniformly_when_one_of_its_bins_is_empty():
    """The paper's code: pandas raised on an empty bin and its except branch took
    random.sample(range(2000), 16) for that feature: 16 distinct uniform transitions."""
    memory = QuantileMemory(100, STATE_DIM, seed=0, binning="width_fallback")
    for i in range(100):  # feature 0 constant, feature 1 two values, 2 and 3 spread evenly
        memory.add([0.5, float(i % 2), float(i), -float(i)], 0, float(i), [0.0] * 4, False)
    edges = np.linspace(0.0, 99.0, 17)  # feature 2 holds 0..99 at slots 0..99, feature 3 -0..-99

    def width_bin(values):  # right-closed, the first bin including the minimum (pandas.cut)
        return np.clip(np.searchsorted(edges, values, side="left") - 1, 0, 15)

    spread = np.zeros(16, dtype=np.int64)
    for _ in range(50):
        batch = memory.sample(64)
        assert len(batch.rewards) == 64
        assert memory.last_refills == 16 + 16  # features 0 and 1 fall back entirely
        for feature in (0, 1):
            drawn = batch.indices[16 * feature : 16 * (feature + 1)]
            assert len(set(drawn.tolist())) == 16  # without replacement
            spread += np.bincount(width_bin(drawn.astype(float)), minlength=16)
        # features 2 and 3 have no empty bin: one draw from each of their 16 bins, in order
        np.testing.assert_array_equal(width_bin(batch.states[32:48, 2]), np.arange(16))
        np.testing.assert_array_equal(width_bin(-batch.states[48:64, 3])[::-1], np.arange(16))
    assert spread.min() > 0  # the fallen-back draws reach the whole memory


def test_quantile_width_fallback_equals_width_when_no_bin_is_empty():
    memories = [QuantileMemory(64, 2, seed=3, binning=b) for b in ("width", "width_fallback")]
    for memory in memories:
        for i in range(64):
            memory.add([float(i), float(i * 7 % 64)], 0, float(i), [0.0, 0.0], False)
    for _ in range(5):
        first, second = (memory.sample(32) for memory in memories)
        np.testing.assert_array_equal(first.indices, second.indices)
        assert memories[1].last_refills == 0


def test_quantile_width_bins_match_pandas_cut_edges():
    memory = QuantileMemory(10, 1, seed=0, binning="width")
    values = [0.0, 1.0, 2.0, 2.5, 10.0]  # 4 bins: [0, 2.5], (2.5, 5], (5, 7.5], (7.5, 10]
    for v in values:
        memory.add([v], 0, v, [v], False)
    rewards = set()
    for _ in range(100):
        batch = memory.sample(4)
        assert memory.last_refills == 2
        rewards |= set(batch.rewards[:2].tolist())  # the two non-empty bins come first
    assert rewards == set(values)


def test_quantile_batches_reach_both_tails_of_a_skewed_memory():
    """Rank bins of 5% reach below the 5th and above the 95th percentile of every feature in
    every batch; uniform batches of the same size often miss one of the eight tails."""
    rng = np.random.default_rng(1)
    n = 2000
    # Low diversity: most values in a narrow spike, a long skewed tail (like a balanced pole).
    states = (rng.lognormal(0.0, 1.5, size=(n, STATE_DIM)) * 0.01).astype(np.float32)
    states[: n // 2] *= 0.01
    quantile = QuantileMemory(n, STATE_DIM, seed=2)
    uniform = ReplayMemory(n, STATE_DIM, seed=2)
    for state in states:
        quantile.add(state, 0, 0.0, state, False)
        uniform.add(state, 0, 0.0, state, False)
    low = np.percentile(states, 5, axis=0)
    high = np.percentile(states, 95, axis=0)

    def covers_all_tails(batch: Batch) -> bool:
        return bool(((batch.states < low).any(0) & (batch.states > high).any(0)).all())

    batches, batch_size = 200, 80  # 80 / 4 features = 20 bins of 5% each
    quantile_rate = np.mean([covers_all_tails(quantile.sample(batch_size)) for _ in range(batches)])
    uniform_rate = np.mean([covers_all_tails(uniform.sample(batch_size)) for _ in range(batches)])
    assert quantile_rate >= 0.99
    assert uniform_rate <= 0.95


# ----------------------------------------------------------------------------------------------
# ClusterMemory
# ----------------------------------------------------------------------------------------------


class ReferenceClusters:
    """The paper's algorithm written plainly with deques, to check ClusterMemory against."""

    def __init__(self, capacity, n_clusters, distance_on):
        self.deques = [deque(maxlen=capacity // n_clusters) for _ in range(n_clusters)]
        self.opened = 0
        self.distance_on = distance_on

    def vector(self, t):
        s, a, r, s2, d = t
        if self.distance_on == "state":
            return np.asarray(s, dtype=np.float64)
        return np.concatenate([s, [a, r], s2, [d]]).astype(np.float64)

    def add(self, t):
        if self.opened < len(self.deques):
            self.deques[self.opened].append(t)
            self.opened += 1
            return
        squared = [((self.vector(q[0]) - self.vector(t)) ** 2).sum() for q in self.deques]
        self.deques[int(np.argmin(squared))].append(t)


@FEW
@given(
    capacity=st.integers(1, 24),
    n_clusters=st.integers(1, 6),
    points=st.lists(st.tuples(st.integers(-2, 2), st.integers(-2, 2)), min_size=1, max_size=60),
    distance_on=st.sampled_from(["transition", "state"]),
)
def test_cluster_membership_and_centres_follow_the_paper(capacity, n_clusters, points, distance_on):
    # Integer states: squared distances are exact, so ties resolve the same way (first cluster).
    n_clusters = min(n_clusters, capacity)
    memory = ClusterMemory(capacity, 2, n_clusters, distance_on=distance_on, seed=0)
    reference = ReferenceClusters(capacity, n_clusters, distance_on)
    for i, (x, y) in enumerate(points):
        transition = (
            np.array([x, y], np.float32),
            i % 2,
            float(i),
            np.array([y, x], np.float32),
            float(i % 3 == 0),
        )
        memory.add(*transition)
        reference.add(transition)
    m = memory.cluster_capacity
    assert memory.capacity == n_clusters * m <= capacity
    assert memory.cluster_sizes.tolist() == [len(q) for q in reference.deques]
    assert len(memory) == sum(len(q) for q in reference.deques) <= memory.capacity
    centres = memory.centres
    assert centres.shape == (n_clusters, 2) and centres.dtype == np.float32
    for c, q in enumerate(reference.deques):
        if q:  # the centre is the oldest member
            np.testing.assert_array_equal(centres[c], q[0][0])
            slots = c * m + np.arange(len(q))
            assert sorted(memory._storage.rewards[slots].astype(int)) == [t[2] for t in q]
        else:
            assert np.isnan(centres[c]).all()


def test_cluster_first_transitions_open_the_clusters():
    memory = ClusterMemory(12, 1, 3, distance_on="state", seed=0)
    memory.add([5.0], 0, 0.0, [5.0], False)
    assert memory.cluster_sizes.tolist() == [1, 0, 0]
    assert np.isnan(memory.centres[1:]).all()
    memory.add([5.0], 0, 0.0, [5.0], False)  # identical, yet it opens the next cluster
    memory.add([-5.0], 0, 0.0, [-5.0], False)
    memory.add([-4.0], 0, 0.0, [-4.0], False)  # now joins the nearest centre (-5)
    assert memory.cluster_sizes.tolist() == [1, 1, 2]
    assert memory.centres.ravel().tolist() == [5.0, 5.0, -5.0]


def test_cluster_full_cluster_evicts_its_oldest_and_the_next_becomes_centre():
    memory = ClusterMemory(4, 1, 2, distance_on="state", seed=0)  # 2 per cluster
    for x in [0.0, 100.0, 1.0, 2.0, 3.0]:
        memory.add([x], 0, x, [x], False)
    assert memory.cluster_sizes.tolist() == [2, 1]
    assert memory.centres.ravel().tolist() == [2.0, 100.0]  # 0 then 1 were evicted


def test_cluster_distance_on_transition_uses_action_and_reward():
    by_state = ClusterMemory(10, 1, 2, distance_on="state", seed=0)
    by_transition = ClusterMemory(10, 1, 2, distance_on="transition", seed=0)
    for memory in (by_state, by_transition):
        memory.add([0.0], 0, 0.0, [0.0], False)
        memory.add([1.0], 0, 50.0, [1.0], False)
        memory.add([0.1], 0, 49.0, [0.1], False)  # near centre 0 by state, 1 by reward
    assert by_state.cluster_sizes.tolist() == [2, 1]
    assert by_transition.cluster_sizes.tolist() == [1, 2]


@pytest.mark.parametrize("weighting", ["normalised", "reciprocal"])
@pytest.mark.parametrize("state", [None, [0.0, 0.0], [0.0, 0.0, np.nan, 0.0]])
def test_cluster_weighted_sampling_requires_a_valid_state(weighting, state):
    memory = ClusterMemory(20, STATE_DIM, 4, weighting=weighting, seed=0)
    fill(memory, 20)
    with pytest.raises(ValueError, match="state"):
        memory.sample(8, state=state)


@pytest.mark.parametrize("weighting", ["normalised", "reciprocal"])
def test_cluster_weighted_sampling_refuses_a_state_beyond_float32s_range(weighting):
    # Squared differences of such a state overflow float64: the weights would be NaN.
    memory = ClusterMemory(20, STATE_DIM, 4, weighting=weighting, seed=0)
    fill(memory, 20)
    huge = np.array([1e200, 0.0, 0.0, 0.0])
    for ask in (memory.sample, memory.cluster_weights):
        arguments = (8,) if ask == memory.sample else ()
        with pytest.raises(ValueError, match=r"state must hold numbers of magnitude at most"):
            ask(*arguments, state=huge)
    edge = np.full(STATE_DIM, np.finfo(np.float32).max, dtype=np.float64)
    assert np.isclose(memory.cluster_weights(edge).sum(), 1.0)


@pytest.mark.parametrize("weighting", ["uniform", "normalised", "reciprocal"])
@pytest.mark.parametrize("n_clusters", [1, 3, 7])
def test_cluster_batch_shares_follow_the_weights_exactly(weighting, n_clusters):
    memory = ClusterMemory(70, STATE_DIM, n_clusters, weighting=weighting, seed=0)
    fill(memory, 100)
    current = np.full(STATE_DIM, 0.3, dtype=np.float32)
    weights = memory.cluster_weights(current)
    assert weights.shape == (n_clusters,) and np.isclose(weights.sum(), 1.0)
    for batch_size in (1, 7, 64, 200):  # 200 > a cluster's 10-70 slots: with replacement
        batch = memory.sample(batch_size, state=current)
        counts = np.bincount(batch.indices // memory.cluster_capacity, minlength=n_clusters)
        assert counts.tolist() == largest_remainder_shares(weights, batch_size).tolist()


def test_cluster_uniform_shares_match_the_paper_example():
    memory = ClusterMemory(2000, STATE_DIM, 4, seed=0)
    fill(memory, 500)
    batch = memory.sample(64)
    counts = np.bincount(batch.indices // memory.cluster_capacity, minlength=4)
    assert counts.tolist() == [16, 16, 16, 16]


def test_cluster_empty_clusters_get_no_share():
    memory = ClusterMemory(40, STATE_DIM, 8, weighting="normalised", seed=0)
    fill(memory, 3)  # only 3 of 8 clusters opened
    batch = memory.sample(64, state=CURRENT_STATE)
    assert len(batch.rewards) == 64 and set(batch.rewards.astype(int)) <= {0, 1, 2}


def test_cluster_reciprocal_sends_the_batch_to_a_centre_at_the_current_state():
    memory = ClusterMemory(30, 2, 3, weighting="reciprocal", distance_on="state", seed=0)
    for x in [0.0, 5.0, 10.0]:
        memory.add([x, x], 0, x, [x, x], False)
    batch = memory.sample(16, state=[5.0, 5.0])
    assert batch.rewards.tolist() == [5.0] * 16
    normalised = ClusterMemory(30, 2, 3, weighting="normalised", distance_on="state", seed=0)
    for x in [0.0, 5.0, 10.0]:
        normalised.add([x, x], 0, x, [x, x], False)
    np.testing.assert_allclose(normalised.cluster_weights([5.0, 5.0]), [0.25, 0.5, 0.25])


# ClusterMemory(distance_scaling="standardised"): distances on features / their running std.

# Multiples of 1/8 below 125 in size, times a power of two: every sum numpy's mean makes is
# exact (a constant feature has std exactly 0, as in Welford's update), and the statistics are
# well conditioned, so the online and the two-pass results agree to ~1e-11. (Floats with a tiny
# spread around a large mean, e.g. a float64 reward 1 + 1e-16, are ill conditioned: there neither
# algorithm is accurate to 1e-9, so they would test numpy's rounding, not the memory.)
eighths = st.integers(-1000, 1000).map(lambda k: k / 8)
transitions_strategy = st.lists(
    st.tuples(
        st.lists(eighths, min_size=2, max_size=2),
        st.integers(0, 3),
        eighths,
        st.lists(eighths, min_size=2, max_size=2),
        st.booleans(),
    ),
    min_size=1,
    max_size=60,
)


def standardised(**kwargs) -> ClusterMemory:
    return ClusterMemory(distance_scaling="standardised", **kwargs)


def scale_of(vectors: np.ndarray) -> np.ndarray:
    """The documented scale: numpy's population std of each feature, 1.0 where it is 0."""
    std = np.asarray(vectors, dtype=np.float64).std(axis=0)
    return np.where(std == 0.0, 1.0, std)


@FEW
@given(
    transitions=transitions_strategy,
    distance_on=st.sampled_from(["transition", "state"]),
    power=st.integers(-20, 20),
)
def test_cluster_standardised_statistics_are_those_of_every_vector_added(
    transitions, distance_on, power
):
    # Capacity 6 in 3 clusters of 2: most of the 60 additions are evicted, and still count.
    memory = standardised(capacity=6, state_dim=2, n_clusters=3, distance_on=distance_on, seed=0)
    reference = ReferenceClusters(6, 3, distance_on)
    unit = 2.0**power
    added = []
    for s, a, r, s2, done in transitions:
        transition = (
            np.array(s, np.float32) * unit,
            a,
            r * unit,
            np.array(s2, np.float32) * unit,
            float(done),
        )
        memory.add(*transition)
        added.append(reference.vector(transition))
        vectors = np.array(added)
        mean, scale = memory.feature_mean, memory.feature_scale
        assert mean.dtype == scale.dtype == np.float64 and mean.shape == vectors.shape[1:]
        want = vectors.mean(axis=0)
        # a mean that cancels to 0 can only be compared with the size of the values
        assert (np.abs(mean - want) <= 1e-9 * np.abs(want) + 1e-12 * np.abs(vectors).max(0)).all()
        np.testing.assert_allclose(scale, scale_of(vectors), rtol=1e-9, atol=0)


def test_cluster_standardised_scale_is_one_for_zero_spread_and_a_copy():
    memory = standardised(capacity=8, state_dim=2, n_clusters=2, distance_on="state", seed=0)
    assert memory.feature_scale.tolist() == [1.0, 1.0]  # nothing added yet
    memory.add([3.0, 7.0], 0, 0.0, [3.0, 7.0], False)
    assert memory.feature_scale.tolist() == [1.0, 1.0]  # one vector: no spread yet
    assert memory.feature_mean.tolist() == [3.0, 7.0]
    for x in [1.0, 5.0, 4.0]:
        memory.add([x, 7.0], 0, 0.0, [x, 7.0], False)  # feature 1 stays constant
    scale = memory.feature_scale
    assert scale[1] == 1.0 and np.isclose(scale[0], np.std([3.0, 1.0, 5.0, 4.0]))
    weights = memory.cluster_weights()  # uniform
    assert np.isfinite(weights).all()
    scale[:] = 0.0  # a copy: the memory is not changed
    mean = memory.feature_mean
    mean[:] = np.nan
    assert memory.feature_scale[1] == 1.0 and np.isfinite(memory.feature_mean).all()


@settings(max_examples=100, deadline=None)
@given(
    points=st.lists(st.tuples(*[st.integers(-3, 3)] * 3), min_size=1, max_size=50),
    current=st.tuples(*[st.integers(-4, 4)] * 3),
    feature=st.integers(0, 2),
    power=st.integers(-3, 6),
    capacity=st.integers(1, 16),
    n_clusters=st.integers(1, 5),
    distance_on=st.sampled_from(["transition", "state"]),
    weighting=st.sampled_from(["uniform", "normalised", "reciprocal"]),
)
def test_cluster_standardised_ignores_the_unit_of_a_state_feature(
    points, current, feature, power, capacity, n_clusters, distance_on, weighting
):
    # The defining property: state feature `feature` multiplied by c (in s, s' and the current
    # state) changes no assignment and no weight. c is a power of two in [1/8, 64]: then the
    # float32 storage and every float64 step of the update and the distances scale exactly, so
    # the property holds bit for bit, exact ties included (integer points make many). A
    # general c rounds differently at the 1e-7 level and could flip such a tie; the test below
    # takes general c on points without ties.
    n_clusters = min(n_clusters, capacity)
    memories = []
    for c in (1.0, 2.0**power):
        unit = np.ones(3)
        unit[feature] = c
        memory = standardised(
            capacity=capacity,
            state_dim=3,
            n_clusters=n_clusters,
            weighting=weighting,
            distance_on=distance_on,
            seed=0,
        )
        for i, point in enumerate(points):
            s = np.array(point, np.float64)
            memory.add(s * unit, i % 2, float(i), np.roll(s, 1) * unit, i % 3 == 0)
        memories.append((memory, np.array(current, np.float64) * unit))
    (raw, raw_state), (scaled, scaled_state) = memories
    assert raw.labels.tolist() == scaled.labels.tolist()
    assert raw.cluster_sizes.tolist() == scaled.cluster_sizes.tolist()
    assert stored_ids(raw) == stored_ids(scaled)  # the same transitions in the same clusters
    # A feature constant in every state added has scale 1.0 (std 0), so a current state off
    # that constant is measured in raw units on it: the weights can change with c then. Joining
    # is unaffected: every added vector, centres included, has the same value there.
    if len({point[feature] for point in points}) > 1:
        np.testing.assert_allclose(
            raw.cluster_weights(raw_state), scaled.cluster_weights(scaled_state), rtol=1e-12
        )


@pytest.mark.parametrize("c", [0.1, 3.7, 100.0])
@pytest.mark.parametrize("distance_on", ["transition", "state"])
def test_cluster_standardised_ignores_a_general_unit_on_cartpole_like_states(c, distance_on):
    # Continuous random states: no two distances within rounding of each other, so a general
    # c (not a power of two) keeps every assignment too, and the weights up to rounding.
    runs = []
    for unit in (1.0, c):
        memory = standardised(
            capacity=120,
            state_dim=STATE_DIM,
            n_clusters=6,
            weighting="reciprocal",
            distance_on=distance_on,
            seed=0,
        )
        rng = np.random.default_rng(7)
        spread = np.array([0.5, 2.0, 0.05, 3.0])  # velocities spread the most, as on CartPole
        scale = np.array([1.0, unit, 1.0, 1.0])
        for i in range(400):
            s = rng.normal(size=STATE_DIM) * spread
            s2 = s + rng.normal(size=STATE_DIM) * spread * 0.1
            memory.add(s * scale, int(rng.integers(2)), float(i), s2 * scale, i % 50 == 49)
        runs.append((memory, np.array([0.2, 1.0, 0.0, -1.0]) * spread * scale))
    (raw, raw_state), (scaled, scaled_state) = runs
    assert stored_ids(raw) == stored_ids(scaled)
    assert raw.cluster_sizes.tolist() == scaled.cluster_sizes.tolist()
    np.testing.assert_allclose(
        raw.cluster_weights(raw_state), scaled.cluster_weights(scaled_state), rtol=1e-5
    )
    np.testing.assert_allclose(scaled.feature_scale[1] / raw.feature_scale[1], c, rtol=1e-5)


def test_cluster_standardised_stops_a_high_spread_feature_deciding():
    # Feature 1 (a velocity) spreads 50 times more than feature 0 (a position). The third state
    # is 1 away from centre A in position and 20 in velocity, 0 and 30 from centre B.
    centres, new = [[0.0, 0.0], [1.0, 50.0]], [1.0, 20.0]
    memories = {}
    for scaling in ("none", "standardised"):
        memory = ClusterMemory(
            8, 2, 2, weighting="reciprocal", distance_on="state", distance_scaling=scaling, seed=0
        )
        for s in [*centres, new]:
            memory.add(s, 0, 0.0, s, False)
        memories[scaling] = memory
    # Raw: 20.02 to A against 30 to B, the velocity decides.
    assert memories["none"].cluster_sizes.tolist() == [2, 1]
    # Standardised by the stds (0.47, 20.5) of the three states: 2.33 to A, 1.46 to B.
    scale = scale_of([*centres, new])
    np.testing.assert_allclose(memories["standardised"].feature_scale, scale, rtol=1e-12)
    distances = np.sqrt((((np.array(centres) - new) / scale) ** 2).sum(axis=1))
    assert distances[1] < distances[0]
    assert memories["standardised"].cluster_sizes.tolist() == [1, 2]
    # The weights from the current state (1, 20): raw favours A, standardised B.
    raw_weights = memories["none"].cluster_weights([1.0, 20.0])
    np.testing.assert_allclose(raw_weights, reciprocal_weights([np.hypot(1, 20), 30.0]))
    assert raw_weights[0] > raw_weights[1]
    np.testing.assert_allclose(
        memories["standardised"].cluster_weights([1.0, 20.0]), reciprocal_weights(distances)
    )


def test_cluster_standardised_measures_a_new_vector_with_the_scale_it_is_part_of():
    memory = standardised(capacity=8, state_dim=2, n_clusters=2, distance_on="state", seed=0)
    for s in [[0.0, 0.0], [1.0, 1.0], [0.1, 10.0]]:
        memory.add(s, 0, 0.0, s, False)
    # Measured with the spread of the first two states only (0.5, 0.5), (0.1, 10) would be
    # nearer (1, 1); once it counts in the spread, feature 1's std is 4.5 and (0, 0) is nearer.
    before = np.array([0.5, 0.5])
    squared = (((np.array([[0.0, 0.0], [1.0, 1.0]]) - [0.1, 10.0]) / before) ** 2).sum(axis=1)
    assert np.argmin(squared) == 1
    assert memory.cluster_sizes.tolist() == [2, 1]


@pytest.mark.parametrize("bad", ["zscore", "Standardised", None, 1])
def test_cluster_bad_distance_scaling_names_the_allowed_values(bad):
    message = rf"distance_scaling must be one of \('none', 'standardised'\), got {bad!r}"
    with pytest.raises(ValueError, match=message):
        ClusterMemory(10, STATE_DIM, 2, distance_scaling=bad)


@pytest.mark.parametrize("weighting", ["uniform", "normalised", "reciprocal"])
@pytest.mark.parametrize("distance_on", ["transition", "state"])
def test_cluster_explicit_none_scaling_is_the_default_memory(weighting, distance_on):
    memories = [
        ClusterMemory(60, STATE_DIM, 5, weighting=weighting, distance_on=distance_on, seed=3),
        ClusterMemory(
            60,
            STATE_DIM,
            5,
            weighting=weighting,
            distance_on=distance_on,
            seed=3,
            distance_scaling="none",
        ),
    ]
    assert [m.distance_scaling for m in memories] == ["none", "none"]
    for memory in memories:
        fill(memory, 250, seed=5)
    default, explicit = memories
    assert default.labels.tolist() == explicit.labels.tolist()
    assert stored_ids(default) == stored_ids(explicit)
    for name in ("states", "actions", "rewards", "next_states", "terminated"):
        a, b = getattr(default._storage, name), getattr(explicit._storage, name)
        assert a.tobytes() == b.tobytes()
    current = np.array([0.3, -1.0, 0.2, 0.5], np.float32)
    assert default.cluster_weights(current).tobytes() == explicit.cluster_weights(current).tobytes()
    for _ in range(3):
        for a, b in zip(default.sample(40, current), explicit.sample(40, current), strict=True):
            assert a is b is None or a.tobytes() == b.tobytes()
    width = 2 * STATE_DIM + 3 if distance_on == "transition" else STATE_DIM
    assert default.feature_scale.tolist() == [1.0] * width  # no scaling: the raw features
    assert default.feature_mean.tolist() == [0.0] * width


# ----------------------------------------------------------------------------------------------
# Weights and shares
# ----------------------------------------------------------------------------------------------

distances_strategy = st.lists(
    st.one_of(
        st.just(0.0),
        st.floats(min_value=0.0, max_value=1e300, allow_nan=False, allow_infinity=False),
        st.floats(min_value=0.0, max_value=1e-300),
    ),
    min_size=1,
    max_size=12,
)


@pytest.mark.parametrize("weights_of", [normalised_weights, reciprocal_weights])
@FEW
@given(distances=distances_strategy)
def test_weights_are_finite_non_negative_and_sum_to_one(weights_of, distances):
    weights = weights_of(distances)
    assert weights.shape == (len(distances),)
    assert np.isfinite(weights).all() and (weights >= 0).all()
    assert np.isclose(weights.sum(), 1.0)


@pytest.mark.parametrize("weights_of", [normalised_weights, reciprocal_weights])
@FEW
@given(distances=st.lists(st.floats(0.01, 100.0), min_size=2, max_size=8, unique=True))
def test_nearer_centres_never_weigh_less(weights_of, distances):
    weights = weights_of(distances)
    order = np.argsort(distances)
    assert (np.diff(weights[order]) <= 1e-12).all()


@FEW
@given(distances=st.lists(st.floats(0.01, 100.0), min_size=2, max_size=8))
def test_weights_match_the_papers_formulas(distances):
    d = np.asarray(distances)
    reversed_share = 1 - d / d.sum()
    np.testing.assert_allclose(normalised_weights(d), reversed_share / reversed_share.sum())
    np.testing.assert_allclose(reciprocal_weights(d), (1 / d) / (1 / d).sum())


@pytest.mark.parametrize("weights_of", [normalised_weights, reciprocal_weights])
def test_weights_edge_cases(weights_of):
    assert weights_of([3.0]).tolist() == [1.0]
    assert weights_of([0.0]).tolist() == [1.0]
    assert weights_of([0.0, 0.0, 0.0, 0.0]).tolist() == [0.25] * 4


def test_reciprocal_zero_distances_share_the_weight():
    assert reciprocal_weights([0.0, 1.0, 0.0, 2.0]).tolist() == [0.5, 0.0, 0.5, 0.0]


@pytest.mark.parametrize("weights_of", [normalised_weights, reciprocal_weights])
@pytest.mark.parametrize(
    "distances", [[], [[1.0, 2.0]], [1.0, -0.5], [1.0, np.nan], [np.inf, 1.0], "far", None]
)
def test_bad_distances_raise(weights_of, distances):
    with pytest.raises(ValueError, match="distances"):
        weights_of(distances)


@FEW
@given(
    weights=st.lists(st.floats(0.0, 1e6), min_size=1, max_size=10).filter(lambda w: sum(w) > 0),
    total=st.integers(0, 500),
)
def test_largest_remainder_shares_sum_exactly_and_stay_within_one(weights, total):
    shares = largest_remainder_shares(weights, total)
    assert shares.dtype == np.int64 and shares.sum() == total and (shares >= 0).all()
    exact = np.asarray(weights) / np.sum(weights) * total
    assert (np.abs(shares - exact) < 1 + 1e-9).all()


@pytest.mark.parametrize(
    "weights, total, name",
    [
        ([0.0, 0.0], 4, "weights"),
        ([1.0, -1.0], 4, "weights"),
        ([1.0], -1, "total"),
        ([1.0], 2.0, "total"),
    ],
)
def test_largest_remainder_shares_bad_input(weights, total, name):
    with pytest.raises(ValueError, match=name):
        largest_remainder_shares(weights, total)


# ----------------------------------------------------------------------------------------------
# SumTree and PrioritizedMemory
# ----------------------------------------------------------------------------------------------


def assert_sums_are_consistent(tree: SumTree) -> None:
    """Every internal node is exactly the sum of its two children; unused leaves are 0."""
    nodes = tree._nodes
    internal = np.arange(1, tree.leaves)
    np.testing.assert_array_equal(nodes[internal], nodes[2 * internal] + nodes[2 * internal + 1])
    assert (nodes[tree.leaves + tree.capacity :] == 0).all()


@FEW
@given(
    capacity=st.integers(1, 40),
    operations=st.lists(  # each: one update, or an update_many of 1-6 writes (duplicates too)
        st.lists(st.tuples(st.integers(0, 10**6), st.floats(0.0, 1e3)), min_size=1, max_size=6),
        max_size=25,
    ),
)
def test_sum_tree_total_is_the_sum_of_its_values(capacity, operations):
    tree = SumTree(capacity)
    expected = np.zeros(capacity)
    for writes in operations:
        indices = [index % capacity for index, _ in writes]
        values = [value for _, value in writes]
        if len(writes) == 1:
            tree.update(indices[0], values[0])
        else:
            tree.update_many(indices, values)
        for index, value in zip(indices, values, strict=True):  # in order: last write wins
            expected[index] = value
        np.testing.assert_array_equal(tree.values, expected)
        assert np.isclose(tree.total, expected.sum(), rtol=1e-12, atol=0)
        assert_sums_are_consistent(tree)
    assert tree.leaves >= capacity and tree.leaves & (tree.leaves - 1) == 0  # a power of two


@FEW
@given(
    values=st.lists(st.integers(0, 20), min_size=1, max_size=50).filter(lambda v: sum(v) > 0),
    fractions=st.lists(st.floats(0.0, 1.0, exclude_max=True), min_size=1, max_size=64),
)
def test_sum_tree_find_matches_searchsorted_on_the_cumulative_sum(values, fractions):
    # Integer values: every partial sum is exact, so the two methods must agree exactly,
    # including prefix sums that fall exactly on a boundary and zero values (empty ranges).
    tree = SumTree(len(values))
    tree.update_many(np.arange(len(values)), np.asarray(values, dtype=np.float64))
    cumulative = np.cumsum(values)
    boundaries = cumulative[cumulative < tree.total]  # (the total itself is past every range)
    prefix_sums = np.concatenate([np.asarray(fractions) * tree.total, boundaries])
    found = tree.find(prefix_sums)
    assert found.dtype == np.int64
    np.testing.assert_array_equal(found, np.searchsorted(cumulative, prefix_sums, side="right"))
    assert (np.asarray(values)[found] > 0).all()


def test_sum_tree_update_many_with_duplicate_indices_keeps_the_last_write():
    tree = SumTree(6)  # 8 leaves, 2 unused
    tree.update_many([2, 2, 5, 2, 0], [1.0, 2.0, 3.0, 4.0, 0.5])
    assert tree.values.tolist() == [0.5, 0.0, 4.0, 0.0, 0.0, 3.0]
    assert tree.total == 7.5
    assert_sums_are_consistent(tree)
    tree.update_many(np.array([5, 5]), np.array([0.0, 1.0]))
    assert tree.values.tolist() == [0.5, 0.0, 4.0, 0.0, 0.0, 1.0] and tree.total == 5.5
    assert_sums_are_consistent(tree)


def test_sum_tree_rounding_never_lands_on_an_empty_leaf():
    tree = SumTree(5)  # leaves 5 .. 7 exist in the array but hold 0
    tree.update_many([0, 1, 2], [0.1, 0.2, 0.3])  # inexact floats
    top = [np.nextafter(tree.total, 0.0), tree.total, tree.total * (1 + 1e-12), 10.0]
    assert tree.find(top).tolist() == [2, 2, 2, 2]
    tree.update(2, 0.0)  # a zero between, not only after, the non-zero values
    tree.update(3, 0.0)
    tree.update(4, 1.0)
    assert tree.find([0.35, 0.25]).tolist() == [4, 1]  # the zero leaves 2, 3 are skipped


def test_sum_tree_single_leaf():
    tree = SumTree(1)
    tree.update(0, 2.0)
    assert tree.total == 2.0 and tree.find([0.0, 1.9]).tolist() == [0, 0]


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda t: t.update(4, 1.0), "index"),
        (lambda t: t.update(-1, 1.0), "index"),
        (lambda t: t.update(0, -1.0), "value"),
        (lambda t: t.update(0, np.nan), "value"),
        (lambda t: t.update_many([0, 4], [1.0, 1.0]), "indices"),
        (lambda t: t.update_many([0.0], [1.0]), "indices"),
        (lambda t: t.update_many([0, 1], [1.0]), "values"),
        (lambda t: t.update_many([0], [np.inf]), "values"),
        (lambda t: t.find([-0.5]), "prefix_sums"),
        (lambda t: t.find([[0.5]]), "prefix_sums"),
        (lambda t: t.find([np.nan]), "prefix_sums"),
    ],
)
def test_sum_tree_bad_input_raises(call, name):
    with pytest.raises(ValueError, match=name):
        call(SumTree(4))


def prioritized(capacity=10, n=None, **kwargs) -> PrioritizedMemory:
    memory = PrioritizedMemory(capacity, STATE_DIM, **kwargs)
    fill(memory, capacity if n is None else n)
    return memory


def test_prioritized_sampling_frequencies_follow_the_priorities():
    alpha = 0.6
    memory = prioritized(10, alpha=alpha, seed=3)
    td_errors = np.array([0.0, 0.1, 0.5, 1.0, 2.0, 4.0, 0.2, 3.0, 0.05, 1.5])
    memory.update_priorities(np.arange(10), td_errors)
    p = (np.abs(td_errors) + memory.epsilon) ** alpha
    expected = p / p.sum()
    draws, batch_size = 4000, 10
    counts = np.zeros(10)
    for _ in range(draws):
        counts += np.bincount(memory.sample(batch_size).indices, minlength=10)
    n = draws * batch_size
    np.testing.assert_allclose(counts / n, expected, atol=0.005)
    # Pearson's chi-square over 10 cells (9 degrees of freedom): 27.9 is its 0.1% quantile.
    # (Stratified draws vary less than independent ones, so this is a lenient bound.)
    chi_square = ((counts - n * expected) ** 2 / (n * expected)).sum()
    assert chi_square < 27.9


def test_prioritized_stratified_batches_take_one_draw_per_segment():
    memory = prioritized(16, seed=0)  # all priorities 1: segment j is exactly slot j
    for _ in range(5):
        assert memory.sample(16).indices.tolist() == list(range(16))
    memory.update_priorities([15], [1e6])  # slot 15 now holds almost all of [0, total)
    assert (memory.sample(16).indices[1:] == 15).all()


def test_prioritized_weights_are_the_normalised_importance_sampling_weights():
    memory = prioritized(20, alpha=0.7, beta=0.5, seed=1)
    memory.update_priorities(np.arange(20), np.linspace(-3, 3, 20))
    probabilities = memory.priorities / memory.priorities.sum()
    for _ in range(20):
        batch = memory.sample(8)
        assert batch.weights.dtype == np.float32 and batch.weights.shape == (8,)
        assert (batch.weights > 0).all() and (batch.weights <= 1).all()
        assert batch.weights.max() == 1.0
        raw = (len(memory) * probabilities[batch.indices]) ** -0.5
        np.testing.assert_allclose(batch.weights, raw / raw.max(), rtol=1e-6)


def test_prioritized_equal_priorities_give_equal_weights():
    memory = prioritized(30, n=50, seed=2)
    assert memory.sample(30).weights.tolist() == [1.0] * 30
    memory.update_priorities(np.arange(30), np.full(30, -0.7))  # equal again (|delta|)
    assert memory.sample(12).weights.tolist() == [1.0] * 12


def test_prioritized_beta_anneals_linearly_to_one():
    memory = prioritized(10, alpha=1.0, beta=0.4, beta_steps=4, seed=0)
    memory.update_priorities(np.arange(10), np.arange(10.0))
    betas = []
    for _ in range(6):
        betas.append(memory.beta)
        batch = memory.sample(5)
        ratio = memory.priorities[batch.indices].min() / memory.priorities[batch.indices]
        np.testing.assert_allclose(batch.weights, ratio ** betas[-1], rtol=1e-6)
    np.testing.assert_allclose(betas, [0.4, 0.55, 0.7, 0.85, 1.0, 1.0])
    assert memory.beta == 1.0
    constant = prioritized(10, beta=0.3, seed=0)  # beta_steps=0: constant
    for _ in range(3):
        constant.sample(4)
    assert constant.beta == 0.3


def test_prioritized_new_transitions_get_the_max_priority():
    memory = PrioritizedMemory(10, STATE_DIM, alpha=0.5, seed=0)
    fill(memory, 3)
    assert memory.max_priority == 1.0 and memory.priorities.tolist() == [1.0] * 3
    memory.update_priorities([0, 1], [8.0, 0.0])
    high = (8.0 + memory.epsilon) ** 0.5
    assert memory.max_priority == high
    fill(memory, 1, start_id=3)
    assert memory.priorities[3] == high
    memory.update_priorities([0, 3], [0.0, 0.0])  # the largest *given so far* is kept
    fill(memory, 1, start_id=4)
    assert memory.priorities[4] == high


def test_prioritized_priorities_after_update():
    alpha, epsilon = 0.6, 1e-3
    memory = prioritized(8, alpha=alpha, epsilon=epsilon, seed=0)
    td_errors = np.array([-2.0, 0.0, 0.5, 3.0])
    memory.update_priorities(np.array([6, 1, 2, 4]), td_errors)
    expected = np.ones(8)
    expected[[6, 1, 2, 4]] = (np.abs(td_errors) + epsilon) ** alpha
    np.testing.assert_allclose(memory.priorities, expected, rtol=1e-12)
    assert np.isclose(memory._tree.total, expected.sum())
    memory.update_priorities([], [])  # nothing to do
    memory.update_priorities([5, 5], [1.0, 2.0])  # a repeated slot keeps its last error
    assert np.isclose(memory.priorities[5], (2.0 + epsilon) ** alpha)


def test_prioritized_alpha_zero_is_uniform():
    memory = prioritized(6, alpha=0.0, seed=0)
    memory.update_priorities(np.arange(6), [0.0, 1.0, 10.0, 100.0, 0.1, 5.0])
    assert memory.priorities.tolist() == [1.0] * 6


def test_prioritized_eviction_overwrites_the_priority():
    memory = prioritized(3, alpha=1.0, seed=0)
    memory.update_priorities([0, 1, 2], [4.0, 0.0, 0.0])  # slot 0 high, the others low
    memory.update_priorities([0], [0.0])
    fill(memory, 2, start_id=3)  # ids 3 and 4 overwrite slots 0 and 1 with the max priority
    max_priority = 4.0 + memory.epsilon
    np.testing.assert_allclose(memory.priorities, [max_priority, max_priority, memory.epsilon])
    assert len(memory) == 3
    assert memory._storage.rewards.tolist() == [3.0, 4.0, 2.0]
    assert set(memory.sample(3).rewards.astype(int)) <= {2, 3, 4}


def test_prioritized_same_seed_gives_same_batches_and_weights():
    runs = []
    for _ in range(2):
        memory = prioritized(50, n=80, beta_steps=3, seed=11)
        batches = []
        for step in range(4):
            batch = memory.sample(16)
            memory.update_priorities(batch.indices, np.sin(batch.rewards + step))
            batches.append(batch)
        runs.append(batches)
    for first, second in zip(*runs, strict=True):
        for a, b in zip(first, second, strict=True):
            np.testing.assert_array_equal(a, b)


@FEW
@given(
    capacity=st.integers(1, 30),
    n_added=st.integers(1, 80),
    errors=st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=30),
    seed=st.integers(0, 1000),
)
def test_prioritized_batches_hold_only_stored_slots_after_updates(capacity, n_added, errors, seed):
    memory = PrioritizedMemory(capacity, STATE_DIM, alpha=1.0, seed=seed)
    fill(memory, n_added, seed=seed)
    slots = np.arange(len(errors)) % len(memory)
    memory.update_priorities(slots, errors)
    assert_sums_are_consistent(memory._tree)
    batch = memory.sample(len(memory))
    assert (batch.indices < len(memory)).all() and (batch.indices >= 0).all()
    ids = batch.rewards.astype(int)
    assert ((ids >= n_added - len(memory)) & (ids < n_added)).all()
    assert np.isfinite(batch.weights).all() and batch.weights.max() == 1.0


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(alpha=-0.1), "alpha"),
        (dict(alpha=np.inf), "alpha"),
        (dict(alpha="0.6"), "alpha"),
        (dict(beta=-0.1), "beta"),
        (dict(beta=1.5), "beta"),
        (dict(beta=True), "beta"),
        (dict(epsilon=0.0), "epsilon"),
        (dict(epsilon=-1e-6), "epsilon"),
        (dict(epsilon=np.nan), "epsilon"),
        (dict(beta_steps=-1), "beta_steps"),
        (dict(beta_steps=10.0), "beta_steps"),
    ],
)
def test_prioritized_bad_constructor_arguments_raise(kwargs, name):
    with pytest.raises(ValueError, match=name):
        PrioritizedMemory(10, STATE_DIM, **kwargs)


@pytest.mark.parametrize(
    "indices, td_errors, name",
    [
        ([0, 12], [1.0, 1.0], "indices"),  # slots 12 .. 19 are not filled yet
        ([0, 20], [1.0, 1.0], "indices"),  # beyond the capacity
        ([-1], [1.0], "indices"),
        ([0.0, 1.0], [1.0, 1.0], "indices"),
        ([[0, 1]], [[1.0, 1.0]], "indices"),
        ([True, False], [1.0, 1.0], "indices"),
        ([0, 1], [1.0], "td_errors"),
        ([0, 1], [[1.0, 1.0]], "td_errors"),
        ([0, 1], [1.0, np.nan], "td_errors"),
        ([0, 1], [np.inf, 1.0], "td_errors"),
        ([0, 1], ["a", "b"], "td_errors"),
        ([0], [1e300], "td_errors"),  # (1e300)^4 overflows float64
    ],
)
def test_prioritized_bad_update_raises(indices, td_errors, name):
    memory = PrioritizedMemory(20, STATE_DIM, alpha=4.0, seed=0)
    fill(memory, 12)
    before = memory.priorities
    with pytest.raises(ValueError, match=name):
        memory.update_priorities(indices, td_errors)
    np.testing.assert_array_equal(memory.priorities, before)  # nothing half-written


def test_prioritized_batch_larger_than_memory_raises():
    memory = prioritized(100, n=10, seed=0)
    with pytest.raises(ValueError, match=r"batch_size .*larger than the memory holds"):
        memory.sample(11)
    assert len(memory.sample(10).rewards) == 10


@pytest.mark.parametrize("kind", sorted(FACTORIES))
def test_states_are_the_stored_states(kind):
    memory = FACTORIES[kind](12, 0)
    added = []
    for i in range(30):
        state = np.full(STATE_DIM, float(i), dtype=np.float32)
        memory.add(state, 0, float(i), state, False)
        added.append(float(i))
    states = memory.states
    assert states.shape == (len(memory), STATE_DIM) and states.dtype == np.float32
    # every stored state was added, none twice, and the newest one is always kept
    values = states[:, 0].tolist()
    assert set(values) <= set(added) and len(set(values)) == len(values)
    assert 29.0 in values
    if isinstance(memory, ClusterMemory):
        assert np.bincount(memory.labels, minlength=memory.n_clusters).tolist() == (
            memory.cluster_sizes.tolist()
        )
    else:  # a ring buffer keeps exactly the newest `capacity`
        assert sorted(values) == added[-memory.capacity :]
