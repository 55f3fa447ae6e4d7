"""dqn_lessons._cluster_kernel: the compiled ClusterMemory batch, bit for bit the numpy one.

``tests/test_memory_speed_equivalence.py`` holds both paths to stored digests on fixed streams;
the properties here compare them on memories hypothesis makes up, and check the kernel's own
pieces: numpy's summation order, the batches it leaves to numpy, the memories it does not take.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dqn_lessons import _cluster_kernel
from dqn_lessons._cluster_kernel import MAX_ITEMS, cluster_slots, compiled, pairwise_sum
from dqn_lessons.memory import DISTANCE_SCALINGS, DISTANCES_ON, WEIGHTINGS, ClusterMemory

PROPERTY = settings(max_examples=150, deadline=None)

finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


def test_the_course_environment_compiles_the_kernels():
    # environment.txt pins numba: without it every batch would take the slower numpy path.
    assert compiled() is not None
    assert _cluster_kernel.compiled_nearest_centre() is not None


def test_the_python_and_compiled_nearest_centres_agree_with_numpys_argmin():
    rng = np.random.default_rng(4)
    nearest = _cluster_kernel.compiled_nearest_centre()
    for _ in range(2000):
        k, width = int(rng.integers(1, 20)), int(rng.integers(1, 20))
        grid = rng.random() < 0.5  # many exact ties between distances
        centres = rng.integers(-2, 3, (k, width)) * 0.5 if grid else rng.normal(size=(k, width))
        vector = rng.integers(-2, 3, width) * 0.5 if grid else rng.normal(size=width)
        centres, vector = centres.astype(np.float64), vector.astype(np.float64)
        scale = rng.random(width) + 0.01
        for scaled in (False, True):
            difference = (centres - vector) / scale if scaled else centres - vector
            expected = int(np.argmin((difference**2).sum(axis=1)))
            assert _cluster_kernel.nearest_centre(centres, vector, scale, scaled) == expected
            assert nearest(centres, vector, scale, scaled) == expected


@PROPERTY
@given(values=st.lists(finite, min_size=0, max_size=MAX_ITEMS))
def test_pairwise_sum_adds_in_numpys_order(values):
    array = np.array(values, dtype=np.float64)
    expected = np.add.reduce(array) if values else np.float64(-0.0)
    python_sum = pairwise_sum(array, array.size)
    # the same bits (or both NaN: inf - inf on huge values), in Python and in the kernel
    for total in (python_sum, compiled().py_func.__globals__["pairwise_sum"](array, array.size)):
        same = np.float64(total).tobytes() == np.float64(expected).tobytes()
        assert same or (np.isnan(total) and np.isnan(expected)), (total, expected)


def test_pairwise_sum_matches_numpy_on_cancelling_values_of_every_length():
    rng = np.random.default_rng(0)
    for n in range(1, MAX_ITEMS + 1):
        values = rng.normal(size=n) * 10.0 ** rng.integers(-8, 9, size=n)
        assert pairwise_sum(values, n) == np.add.reduce(values), n


# Memories on a coarse grid: many exact ties between distances, weights and remainders.
grid_state = st.lists(st.sampled_from([-1.0, -0.5, 0.0, 0.5, 1.0, 2.0]), min_size=3, max_size=3)
any_state = st.one_of(
    grid_state,
    st.lists(st.floats(-1e6, 1e6, allow_nan=False, width=32), min_size=3, max_size=3),
)


@PROPERTY
@given(
    n_clusters=st.integers(1, 12),
    per_cluster=st.integers(1, 6),
    weighting=st.sampled_from(WEIGHTINGS),
    scaling=st.sampled_from(DISTANCE_SCALINGS),
    distance_on=st.sampled_from(DISTANCES_ON),
    added=st.lists(st.tuples(any_state, st.integers(0, 2), any_state), min_size=1, max_size=60),
    requests=st.lists(
        st.tuples(st.integers(1, 90), any_state, st.booleans(), st.integers(0, 60)),
        min_size=1,
        max_size=5,
    ),
    seed=st.integers(0, 2**32 - 1),
)
def test_compiled_batches_are_the_numpy_batches(
    n_clusters, per_cluster, weighting, scaling, distance_on, added, requests, seed
):
    compiled_memory = ClusterMemory(
        n_clusters * per_cluster,
        3,
        n_clusters,
        weighting=weighting,
        distance_on=distance_on,
        seed=seed,
        distance_scaling=scaling,
    )
    for state, action, next_state in added:
        compiled_memory.add(state, action, float(action) - 1.0, next_state, action == 2)
    numpy_memory = copy.deepcopy(compiled_memory)
    numpy_memory._fits_kernel = False
    stored = compiled_memory.states
    for batch_size, state, use_stored, which in requests:
        # the current state: one made up, or a stored one (a zero distance if it is a centre)
        current = stored[which % len(stored)] if use_stored else np.array(state, np.float32)
        for given_as in (current, current.astype(np.float64)):
            fast = compiled_memory.sample(batch_size, state=given_as)
            slow = numpy_memory.sample(batch_size, state=given_as)
            for fast_field, slow_field in zip(fast, slow, strict=True):
                if fast_field is None:
                    assert slow_field is None
                else:
                    assert fast_field.dtype == slow_field.dtype
                    np.testing.assert_array_equal(fast_field, slow_field)
    # and both generators drew the same numbers
    assert compiled_memory._rng.random() == numpy_memory._rng.random()


@pytest.mark.parametrize("weighting", ["normalised", "reciprocal"])
def test_the_kernel_leaves_non_finite_sums_to_numpy(weighting):
    # Distances that overflow float64 (a memory refuses such states before this point): the
    # compiled kernel returns no slots rather than shares computed from inf or NaN.
    centres = np.array([[1e300, 0.0], [-1e300, 0.0]])
    sizes_and_starts = np.array([[3, 3], [0, 3]], dtype=np.int64)
    code = getattr(_cluster_kernel, weighting.upper())
    arguments = (centres, np.array([-1e300, 1e300]), np.ones(2), False, code, sizes_and_starts)
    draws = np.full(8, 0.5)
    for function in (cluster_slots, compiled()):
        assert function(*arguments, draws).size == 0


def test_the_python_and_compiled_kernels_agree():
    rng = np.random.default_rng(3)
    for _ in range(300):
        k, d = int(rng.integers(1, 20)), int(rng.integers(1, 9))
        wide = rng.normal(size=(k, d + 5)) * 10.0 ** rng.integers(-3, 4)
        centres = wide[:, :d]  # a strided view, as the memory passes it
        sizes = rng.integers(1, 40, size=k)
        sizes_and_starts = np.stack([sizes, np.arange(k) * 40]).astype(np.int64)
        current = rng.normal(size=d)
        scale = rng.random(d + 5) + 0.1
        draws = rng.random(int(rng.integers(1, 100)))
        for code in (
            _cluster_kernel.UNIFORM,
            _cluster_kernel.NORMALISED,
            _cluster_kernel.RECIPROCAL,
        ):
            for scaled in (False, True):
                arguments = (centres, current, scale, scaled, code, sizes_and_starts, draws)
                np.testing.assert_array_equal(cluster_slots(*arguments), compiled()(*arguments))


def test_memories_beyond_the_kernels_size_take_the_numpy_path():
    wide = ClusterMemory(400, 2, MAX_ITEMS + 1, weighting="reciprocal", seed=0)
    assert not wide._fits_kernel
    assert ClusterMemory(400, 2, MAX_ITEMS, seed=0)._fits_kernel
    assert not ClusterMemory(400, MAX_ITEMS + 1, 2, seed=0)._fits_kernel
    # a transition's vector has 2 d + 3 features: d = 63 makes 129
    assert not ClusterMemory(400, 63, 2, seed=0)._fits_kernel
    assert ClusterMemory(400, 63, 2, distance_on="state", seed=0)._fits_kernel
    for i in range(300):
        wide.add([i, -i], 0, 0.0, [0.0, 0.0], False)
    assert wide.sample(64, state=np.array([3.0, -3.0], np.float32)).states.shape == (64, 2)
