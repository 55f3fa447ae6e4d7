"""Benchmark the replay memories of ``dqn_lessons.memory`` against the paper's code's approach.

Run from the repository root (``pip install -r benchmarks/requirements.txt`` first, for pandas)::

    python benchmarks/bench_memory.py           # full run, a few minutes
    python benchmarks/bench_memory.py --quick   # a fast run, fewer repeats and sizes

Times are medians over repeats of ``time.perf_counter`` loops. Absolute times depend on the
machine; compare the ratios, and use our ``ReplayMemory.sample`` as the same-run yardstick.

The "reference" classes below are re-implementations, written for this benchmark, of the
approach taken by the paper's public code (github: kaoulis/clusteredDQN): a ``deque`` of
transition tuples, ``pandas.cut`` bins on a DataFrame built from the whole memory for quantile
sampling, and a Python list of deques with per-centre Python loops for the clusters. They are
not part of the package and not used anywhere else.

``ClusterMemory.sample`` draws its batches by a function compiled with numba
(``dqn_lessons._cluster_kernel``); the "numpy path" rows time the same memories drawing by the
numpy lines of ``sample``, the same numbers without numba.

The paper's code has no prioritized replay, so ``PrioritizedMemory`` (a sum tree) is compared
with ``NaivePrioritizedMemory`` below: the same proportional sampling done the simple O(N)
way, a cumulative sum over all priorities and a binary search on every ``sample``.
"""

from __future__ import annotations

import argparse
import copy
import random
import statistics
import time
from collections import deque

import numpy as np
import pandas as pd

from dqn_lessons.memory import ClusterMemory, PrioritizedMemory, QuantileMemory, ReplayMemory

STATE_DIM = 4
MEMORY_SIZE = 2000
BATCH_SIZE = 64
N_CLUSTERS = 8
BINS_PER_FEATURE = BATCH_SIZE // STATE_DIM  # 16, as in the paper


# ----------------------------------------------------------------------------------------------
# reference: the paper's public code's approach
# ----------------------------------------------------------------------------------------------


def reference_batch(transitions: list[tuple]) -> tuple:
    """Turn a list of transition tuples into arrays, field by field (the code's last step)."""
    states = np.array([t[0][0] for t in transitions], dtype=np.float32)
    actions = np.array([t[1] for t in transitions], dtype=np.int8)
    rewards = np.array([t[2] for t in transitions], dtype=np.float32)
    next_states = np.array([t[3][0] for t in transitions], dtype=np.float32)
    dones = [t[4] for t in transitions]
    return states, actions, rewards, next_states, dones


class ReferenceMemory:
    """reference: the paper's public code's approach -- one deque of transition tuples.

    A transition is ``(state (1, d) array, action, reward, next_state (1, d) array, done)``.
    """

    def __init__(self, memory_size: int, batch_size: int) -> None:
        self.buffer: deque = deque(maxlen=memory_size)
        self.batch_size = batch_size

    def add(self, transition: tuple) -> None:
        self.buffer.append(transition)

    def sample_uniform(self) -> tuple:
        """np.random.choice without replacement, then gather the tuples."""
        index = np.random.choice(  # noqa: NPY002 (the code used the global generator)
            np.arange(len(self.buffer)), size=self.batch_size, replace=False
        )
        return reference_batch([self.buffer[i] for i in index])

    def sample_quantiles(self) -> tuple:
        """Per feature: ``pandas.cut`` into 16 equal-width bins, one random row from each bin;
        a feature whose binning raises (an empty bin) falls back to 16 uniform rows."""
        states = np.array([t[0][0] for t in self.buffer], dtype=np.float32)
        frame = pd.DataFrame(states, columns=[f"f{i}" for i in range(states.shape[1])])
        index: list[int] = []
        for column in list(frame.columns):
            try:
                bins = pd.cut(frame[column], BINS_PER_FEATURE)
                picked = frame.groupby(bins, observed=False).apply(pd.DataFrame.sample)
                index.extend(position for _, position in picked.index)
            except ValueError:
                index.extend(random.sample(range(len(self.buffer)), BINS_PER_FEATURE))
        return reference_batch([self.buffer[i] for i in index])


def reference_flatten(transition: tuple) -> np.ndarray:
    """(s, a, r, s', done) as one flat numpy vector, built through Python lists."""
    state, action, reward, next_state, done = transition
    return np.array(
        np.squeeze(state).tolist() + [action] + [reward] + np.squeeze(next_state).tolist() + [done]
    )


class ReferenceClusterMemory:
    """reference: the paper's public code's approach -- a Python list of ``deque``s of tuples.

    ``materialise=True`` reads each cluster's centre the way the code does (the whole deque
    turned into an array, then its first element); ``materialise=False`` is a leaner variant
    that reads ``deque[0]`` directly, to show how much of the cost that step is.
    """

    def __init__(
        self, memory_size: int, batch_size: int, clusters: int, materialise: bool = True
    ) -> None:
        self.buffer: list[deque] = []
        self.memory_size = memory_size
        self.batch_size = batch_size
        self.clusters = clusters
        self.materialise = materialise

    def _centre(self, cluster: deque) -> tuple:
        if self.materialise:  # (dtype=object: current numpy refuses ragged arrays otherwise)
            return np.array([cluster[i] for i in range(len(cluster))], dtype=object).tolist()[0]
        return cluster[0]

    def add(self, transition: tuple) -> None:
        if len(self.buffer) < self.clusters:
            self.buffer.append(deque(maxlen=round(self.memory_size / self.clusters)))
        for cluster in self.buffer:
            if not cluster:  # the first transitions open the clusters
                cluster.append(transition)
                return
        vector = reference_flatten(transition)
        best_distance, best = float("inf"), 0
        for i, cluster in enumerate(self.buffer):  # one centre at a time, in Python
            distance = np.linalg.norm(vector - reference_flatten(self._centre(cluster)))
            if distance < best_distance:
                best, best_distance = i, distance
        self.buffer[best].append(transition)

    def weighted_sample(self, state: np.ndarray, weighting: str = "normalised") -> tuple:
        """Weights from per-cluster loops; shares floored (batches may come short).

        ``weighting="normalised"`` is the code's ``weighted_sample`` (three loops over the
        clusters: total distance, total weight, then each weight and its draws);
        ``"reciprocal"`` is its ``weighted_sampleV2``, ``w_c = (1 / d_c) / sum_c' (1 / d_c')``
        (two loops: the total of the reciprocals, then each weight and its draws).
        """
        current = np.squeeze(state)
        picked: list[tuple] = []
        if weighting == "normalised":
            total_distance = 0.0
            for cluster in self.buffer:
                total_distance += np.linalg.norm(current - np.squeeze(self._centre(cluster)[0]))
            total_weight = 0.0
            for cluster in self.buffer:
                distance = np.linalg.norm(current - np.squeeze(self._centre(cluster)[0]))
                total_weight += 1 - distance / total_distance
            for cluster in self.buffer:
                distance = np.linalg.norm(current - np.squeeze(self._centre(cluster)[0]))
                weight = (1 - distance / total_distance) / total_weight
                picked += random.sample(cluster, int(weight * self.batch_size))
        elif weighting == "reciprocal":
            total_reciprocal = 0.0
            for cluster in self.buffer:
                total_reciprocal += 1 / np.linalg.norm(
                    current - np.squeeze(self._centre(cluster)[0])
                )
            for cluster in self.buffer:
                distance = np.linalg.norm(current - np.squeeze(self._centre(cluster)[0]))
                weight = (1 / distance) / total_reciprocal
                picked += random.sample(cluster, int(weight * self.batch_size))
        else:
            raise ValueError(f"weighting must be 'normalised' or 'reciprocal', got {weighting!r}")
        return reference_batch(picked)


class NaivePrioritizedMemory:
    """reference for PrioritizedMemory: proportional sampling without a sum tree.

    Priorities ``p^alpha`` live in one numpy array; ``sample`` takes its cumulative sum (O(N))
    and binary-searches one stratified prefix sum per segment; ``update_priorities`` is a
    fancy assignment. Storage and weights as in ``PrioritizedMemory``.
    """

    def __init__(self, capacity: int, alpha: float = 0.6, beta: float = 0.4) -> None:
        self.capacity, self.alpha, self.beta = capacity, alpha, beta
        self.states = np.zeros((capacity, STATE_DIM), dtype=np.float32)
        self.actions = np.zeros(capacity, dtype=np.int64)
        self.rewards = np.zeros(capacity, dtype=np.float32)
        self.next_states = np.zeros((capacity, STATE_DIM), dtype=np.float32)
        self.terminated = np.zeros(capacity, dtype=np.float32)
        self.priorities = np.zeros(capacity)
        self.max_priority, self.next_slot, self.size = 1.0, 0, 0
        self.rng = np.random.default_rng(0)

    def add(self, state, action, reward, next_state, terminated) -> None:
        slot = self.next_slot
        self.states[slot], self.actions[slot], self.rewards[slot] = state, action, reward
        self.next_states[slot], self.terminated[slot] = next_state, terminated
        self.priorities[slot] = self.max_priority
        self.next_slot = (slot + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, state=None) -> tuple:
        cumulative = np.cumsum(self.priorities[: self.size])
        segment = cumulative[-1] / batch_size
        prefix_sums = (np.arange(batch_size) + self.rng.random(batch_size)) * segment
        slots = np.minimum(np.searchsorted(cumulative, prefix_sums, side="right"), self.size - 1)
        chosen = self.priorities[slots]
        weights = ((chosen.min() / chosen) ** self.beta).astype(np.float32)
        return (
            self.states[slots],
            self.actions[slots],
            self.rewards[slots],
            self.next_states[slots],
            self.terminated[slots],
            slots,
            weights,
        )

    def update_priorities(self, indices, td_errors) -> None:
        priorities = (np.abs(td_errors) + 1e-6) ** self.alpha
        self.priorities[indices] = priorities
        self.max_priority = max(self.max_priority, float(priorities.max()))


def prioritized_updater(memory, seed: int = 0):
    """A function that updates the priorities of one fresh batch's slots with random errors.

    The batches' slots and errors are drawn up front, so only ``update_priorities`` is timed.
    """
    rng = np.random.default_rng(seed)
    size = len(memory) if isinstance(memory, PrioritizedMemory) else memory.size
    slots = rng.integers(0, size, size=(64, BATCH_SIZE))
    errors = rng.normal(size=(64, BATCH_SIZE))
    position = iter(range(10**12))

    def update():
        i = next(position) % 64
        memory.update_priorities(slots[i], errors[i])

    return update


# ----------------------------------------------------------------------------------------------
# Timing helpers and data
# ----------------------------------------------------------------------------------------------


def median_time(function, repeats: int, number: int) -> float:
    """Median over ``repeats`` of the mean time of ``number`` calls, in seconds per call."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(number):
            function()
        times.append((time.perf_counter() - start) / number)
    return statistics.median(times)


def cartpole_like_transitions(n: int, seed: int = 0) -> list[tuple]:
    """n transitions shaped like CartPole's: a float32 state of 4 features, 2 actions."""
    rng = np.random.default_rng(seed)
    scale = np.array([2.4, 2.0, 0.2, 2.0], dtype=np.float32)
    states = (rng.uniform(-1, 1, size=(n + 1, STATE_DIM)) * scale).astype(np.float32)
    actions = rng.integers(0, 2, size=n)
    dones = rng.random(n) < 0.01
    return [
        (states[i], int(actions[i]), 0.0 if dones[i] else 1.0, states[i + 1], bool(dones[i]))
        for i in range(n)
    ]


def as_reference(transition: tuple) -> tuple:
    """The code stores states as (1, d) arrays."""
    s, a, r, s2, done = transition
    return (s.reshape(1, -1), a, r, s2.reshape(1, -1), done)


def filled(memory, transitions):
    for transition in transitions:
        memory.add(*transition)
    return memory


def filled_reference(memory, transitions):
    for transition in transitions:
        memory.add(as_reference(transition))
    return memory


def fmt(seconds: float) -> str:
    if seconds >= 1e-3:
        return f"{seconds * 1e3:8.2f} ms"
    return f"{seconds * 1e6:8.1f} us"


# ----------------------------------------------------------------------------------------------
# Tables
# ----------------------------------------------------------------------------------------------


def comparison_table(repeats: int, quick: bool) -> None:
    transitions = cartpole_like_transitions(3 * MEMORY_SIZE)
    fill, stream = transitions[:MEMORY_SIZE], transitions[MEMORY_SIZE:]
    current = fill[-1][0]
    random.seed(0)
    np.random.seed(0)  # noqa: NPY002 (the reference code draws from the global generators)

    uniform = filled(ReplayMemory(MEMORY_SIZE, STATE_DIM, seed=0), fill)
    rank = filled(QuantileMemory(MEMORY_SIZE, STATE_DIM, seed=0), fill)
    width = filled(QuantileMemory(MEMORY_SIZE, STATE_DIM, seed=0, binning="width"), fill)
    clusters = filled(
        ClusterMemory(MEMORY_SIZE, STATE_DIM, N_CLUSTERS, weighting="normalised", seed=0), fill
    )
    reciprocal_clusters = filled(
        ClusterMemory(MEMORY_SIZE, STATE_DIM, N_CLUSTERS, weighting="reciprocal", seed=0), fill
    )
    # the same memories drawing by ClusterMemory.sample's numpy lines, not the compiled kernel
    numpy_clusters, numpy_reciprocal = copy.deepcopy(clusters), copy.deepcopy(reciprocal_clusters)
    numpy_clusters._fits_kernel = numpy_reciprocal._fits_kernel = False
    reference = filled_reference(ReferenceMemory(MEMORY_SIZE, BATCH_SIZE), fill)
    reference_clusters = filled_reference(
        ReferenceClusterMemory(MEMORY_SIZE, BATCH_SIZE, N_CLUSTERS), fill
    )
    lean_clusters = filled_reference(
        ReferenceClusterMemory(MEMORY_SIZE, BATCH_SIZE, N_CLUSTERS, materialise=False), fill
    )
    prioritized = filled(PrioritizedMemory(MEMORY_SIZE, STATE_DIM, seed=0), fill)
    naive_prioritized = filled(NaivePrioritizedMemory(MEMORY_SIZE), fill)
    for memory in (prioritized, naive_prioritized):  # unequal priorities, as after learning
        errors = np.random.default_rng(1).normal(size=MEMORY_SIZE)
        memory.update_priorities(np.arange(MEMORY_SIZE), errors)

    def stream_adder(memory, reference_format):
        position = iter(range(10**12))

        def add():
            transition = stream[next(position) % len(stream)]
            if reference_format:
                memory.add(as_reference(transition))
            else:
                memory.add(*transition)

        return add

    fast, slow = (200, 5) if quick else (1000, 20)
    rows = [
        # (operation, ours, reference, goal, our calls, reference calls)
        (
            "uniform sample (yardstick)",
            lambda: uniform.sample(BATCH_SIZE),
            reference.sample_uniform,
            None,
            fast,
            slow * 5,
        ),
        (
            "quantile sample, rank bins",
            lambda: rank.sample(BATCH_SIZE),
            reference.sample_quantiles,
            100,
            fast,
            slow,
        ),
        (
            "quantile sample, width bins",
            lambda: width.sample(BATCH_SIZE),
            reference.sample_quantiles,
            100,
            fast,
            slow,
        ),
        (
            "cluster add (k=8)",
            stream_adder(clusters, False),
            stream_adder(reference_clusters, True),
            50,
            fast,
            slow * 5,
        ),
        (
            "cluster weighted sample (k=8)",
            lambda: clusters.sample(BATCH_SIZE, state=current),
            lambda: reference_clusters.weighted_sample(current.reshape(1, -1)),
            100,
            fast,
            slow * 5,
        ),
        (
            "cluster reciprocal sample (k=8)",
            lambda: reciprocal_clusters.sample(BATCH_SIZE, state=current),
            lambda: reference_clusters.weighted_sample(current.reshape(1, -1), "reciprocal"),
            100,
            fast,
            slow * 5,
        ),
        (
            "  numpy path: weighted sample",
            lambda: numpy_clusters.sample(BATCH_SIZE, state=current),
            lambda: reference_clusters.weighted_sample(current.reshape(1, -1)),
            None,
            fast,
            slow * 5,
        ),
        (
            "  numpy path: reciprocal sample",
            lambda: numpy_reciprocal.sample(BATCH_SIZE, state=current),
            lambda: reference_clusters.weighted_sample(current.reshape(1, -1), "reciprocal"),
            None,
            fast,
            slow * 5,
        ),
        (
            "  vs lean reference: add",
            stream_adder(clusters, False),
            stream_adder(lean_clusters, True),
            None,
            fast,
            slow * 5,
        ),
        (
            "  vs lean reference: weighted sample",
            lambda: clusters.sample(BATCH_SIZE, state=current),
            lambda: lean_clusters.weighted_sample(current.reshape(1, -1)),
            None,
            fast,
            slow * 5,
        ),
        # reference = NaivePrioritizedMemory (O(N) cumulative sum), not the paper's code
        (
            "prioritized add (vs naive PER)",
            stream_adder(prioritized, False),
            stream_adder(naive_prioritized, False),
            None,
            fast,
            fast,
        ),
        (
            "prioritized sample (vs naive PER)",
            lambda: prioritized.sample(BATCH_SIZE),
            lambda: naive_prioritized.sample(BATCH_SIZE),
            None,
            fast,
            fast,
        ),
        (
            "prioritized update_priorities (vs naive)",
            prioritized_updater(prioritized),
            prioritized_updater(naive_prioritized),
            None,
            fast,
            fast,
        ),
    ]
    yardstick = median_time(lambda: uniform.sample(BATCH_SIZE), repeats, fast)
    print(
        f"Memory {MEMORY_SIZE}, batch {BATCH_SIZE}, state_dim {STATE_DIM}, k={N_CLUSTERS}; "
        f"median of {repeats} repeats."
    )
    print(
        "reference = the paper's public code's approach, re-implemented in this file; for "
        "the prioritized rows, NaivePrioritizedMemory (O(N) cumsum + searchsorted).\n"
    )
    header = (
        f"{'operation':42s} {'ours':>11s} {'reference':>11s} {'ratio':>8s} "
        f"{'goal':>7s} {'ours/yardstick':>15s}"
    )
    print(header)
    print("-" * len(header))
    for name, ours, ref, goal, our_calls, ref_calls in rows:
        ours_time = median_time(ours, repeats, our_calls)
        ref_time = median_time(ref, repeats, ref_calls)
        ratio = ref_time / ours_time
        goal_text = "" if goal is None else (f">={goal}x " + ("ok" if ratio >= goal else "MISS"))
        ratio_text = f"{ratio:7.0f}x" if ratio >= 10 else f"{ratio:7.2f}x"  # < 1: ours slower
        print(
            f"{name:42s} {fmt(ours_time)} {fmt(ref_time)} {ratio_text} {goal_text:>7s} "
            f"{ours_time / yardstick:14.1f}x"
        )
    _, refills = width.sample(BATCH_SIZE), width.last_refills
    print(
        f"\n(width bins on this memory refilled {refills} of {BATCH_SIZE} draws; the "
        f"reference fell back to uniform for any feature with an empty bin.)"
    )


def capacity_table(repeats: int, capacities: list[int]) -> None:
    print("\nScaling with capacity (batch 64, state_dim 4; clusters k=8, normalised weights)")
    header = f"{'memory':26s} " + " ".join(
        f"{'add ' + str(c):>11s} {'sample ' + str(c):>11s}" for c in capacities
    )
    print(header)
    print("-" * len(header))
    builders = {
        "ReplayMemory": lambda c: ReplayMemory(c, STATE_DIM, seed=0),
        "QuantileMemory rank": lambda c: QuantileMemory(c, STATE_DIM, seed=0),
        "QuantileMemory width": lambda c: QuantileMemory(c, STATE_DIM, seed=0, binning="width"),
        "ClusterMemory k=8": lambda c: ClusterMemory(
            c, STATE_DIM, N_CLUSTERS, weighting="normalised", seed=0
        ),
        "PrioritizedMemory": lambda c: PrioritizedMemory(c, STATE_DIM, seed=0),
        "naive PER (O(N) cumsum)": lambda c: NaivePrioritizedMemory(c),
    }
    transitions = cartpole_like_transitions(max(capacities) + 2000, seed=1)
    current = transitions[0][0]
    for name, build in builders.items():
        cells, update_cells = [], []
        for capacity in capacities:
            memory = filled(build(capacity), transitions[:capacity])
            if hasattr(memory, "update_priorities"):  # unequal priorities, as after learning
                errors = np.random.default_rng(1).normal(size=capacity)
                memory.update_priorities(np.arange(capacity), errors)
            extra = iter(transitions[capacity:] * 1000)
            add_time = median_time(lambda m=memory, e=extra: m.add(*next(e)), repeats, 200)
            sample_time = median_time(
                lambda m=memory: m.sample(BATCH_SIZE, state=current), repeats, 200
            )
            cells.append(f"{fmt(add_time)} {fmt(sample_time)}")
            if hasattr(memory, "update_priorities"):  # its time goes in the sample column
                update_time = median_time(prioritized_updater(memory), repeats, 200)
                update_cells.append(f"{'':11s} {fmt(update_time)}")
        print(f"{name:26s} " + " ".join(cells))
        if update_cells:
            print(f"{'  update_priorities (64)':26s} " + " ".join(update_cells))


def cluster_count_table(repeats: int, counts: list[int], with_reference: bool) -> None:
    print(
        f"\nScaling with the number of clusters k (memory {MEMORY_SIZE}, batch {BATCH_SIZE}, "
        f"normalised weights)"
    )
    header = f"{'k':>4s} {'add':>11s} {'sample':>11s}"
    if with_reference:
        header += f" {'ref add':>11s} {'ref sample':>11s}"
    print(header)
    print("-" * len(header))
    transitions = cartpole_like_transitions(2 * MEMORY_SIZE, seed=2)
    fill, stream = transitions[:MEMORY_SIZE], transitions[MEMORY_SIZE:]
    current = fill[-1][0]
    for k in counts:
        memory = filled(
            ClusterMemory(MEMORY_SIZE, STATE_DIM, k, weighting="normalised", seed=0), fill
        )
        extra = iter(stream * 1000)
        line = (
            f"{k:4d} {fmt(median_time(lambda m=memory, e=extra: m.add(*next(e)), repeats, 300))}"
            f" {fmt(median_time(lambda m=memory: m.sample(BATCH_SIZE, state=current), repeats, 300))}"
        )
        if with_reference:
            reference = filled_reference(ReferenceClusterMemory(MEMORY_SIZE, BATCH_SIZE, k), fill)
            ref_extra = iter(stream * 1000)
            ref_add = median_time(
                lambda r=reference, e=ref_extra: r.add(as_reference(next(e))), repeats, 20
            )
            if k == 1:  # the code's normalised weights are 0 / 0 = NaN for one cluster
                ref_sample_text = f"{'NaN weight':>11s}"
            else:
                ref_sample_text = fmt(
                    median_time(
                        lambda r=reference: r.weighted_sample(current.reshape(1, -1)), repeats, 20
                    )
                )
            line += f" {fmt(ref_add)} {ref_sample_text}"
        print(line)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats and sizes")
    args = parser.parse_args()
    repeats = 3 if args.quick else 7
    comparison_table(repeats, args.quick)
    capacity_table(repeats, [2_000, 10_000] if args.quick else [2_000, 10_000, 100_000])
    cluster_count_table(repeats, [1, 2, 4, 8, 16, 32, 64], with_reference=not args.quick)


if __name__ == "__main__":
    main()
