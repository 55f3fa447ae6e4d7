"""A compiled :meth:`ClusterMemory.sample <dqn_lessons.memory.ClusterMemory.sample>` and the
nearest-centre search of ``ClusterMemory.add``: the same numbers, bit for bit, in one call each.

``ClusterMemory.sample`` turns the agent's state into a batch in five steps: the distance from
the state to every centre, the clusters' weights, each cluster's integer share of the batch
(largest remainders), one uniform position per draw, and the gathering of the rows. Written in
numpy (``memory.py``, the version to read), each step is a handful of calls on arrays of k = 8
numbers, and numpy's fixed cost per call, about a microsecond, is most of the time: about
40 µs a batch. :func:`cluster_slots` does the first four steps in one function compiled by
numba, so a batch costs the gathering and a few microseconds
(``python benchmarks/bench_memory.py``).

It must not change a single shipped number, so it repeats numpy's arithmetic operation for
operation: the same IEEE subtractions, divisions, products and square roots, and every sum
added in numpy's order. ``np.add.reduce`` sums fewer than 8 numbers from left to right and 8
to 128 numbers in 8 interleaved partial sums, added at the end in pairs
(:func:`pairwise_sum`; numpy's own code, which ``tests/test_cluster_kernel.py`` checks against
the installed numpy); the kernel covers up to 128 clusters and 128 features, the memory takes
its numpy path beyond. ``tests/test_memory_speed_equivalence.py`` holds both paths to the
digests of the code before either was optimised, and ``tests/test_cluster_kernel.py`` compares
them on memories hypothesis makes up.

:func:`nearest_centre` does the same for ``ClusterMemory.add``: the squared distances from a new
transition to the k centres and the nearest of them, in one compiled call instead of four numpy
calls.

:func:`cluster_slots` and :func:`nearest_centre` are plain Python, to read and to test;
:func:`compiled` and :func:`compiled_nearest_centre` return them compiled.
Without numba (``pip install numba``; ``environment.txt`` pins it) they return None and the
memory takes its numpy path: the same numbers, more slowly.
"""

from __future__ import annotations

import functools
import math
import types

import numpy as np

__all__ = [
    "MAX_ITEMS",
    "NORMALISED",
    "RECIPROCAL",
    "UNIFORM",
    "cluster_slots",
    "compiled",
    "compiled_nearest_centre",
    "nearest_centre",
    "pairwise_sum",
    "squared_distance",
]

MAX_ITEMS = 128
"""The most numbers a kernel adds in one sum (clusters, or a vector's features): numpy's block."""

UNIFORM, NORMALISED, RECIPROCAL = 0, 1, 2
"""``weighting`` codes of :func:`cluster_slots` (the names of ``memory.WEIGHTINGS``)."""


def pairwise_sum(values: np.ndarray, n: int) -> float:
    """The sum of ``values[:n]`` (float64, ``n <= 128``) in the order ``np.add.reduce`` adds them.

    Fewer than 8 numbers: from left to right, starting from -0.0. From 8 to 128: eight running
    sums ``r_j = v_j + v_(j+8) + v_(j+16) + ...`` over the whole blocks of eight, added as
    ``((r_0 + r_1) + (r_2 + r_3)) + ((r_4 + r_5) + (r_6 + r_7))``, then the last ``n % 8``
    numbers one by one. (numpy splits longer arrays in halves; the kernel does not need them.)

    The order matters: float addition is not associative, and from left to right these nine
    numbers add up to 6.0 (the exact sum is 7):

    >>> import numpy as np
    >>> values = np.array([1e16, 1.0, -1e16, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
    >>> float(np.add.reduce(values)), float(pairwise_sum(values, 9)), sum(values.tolist())
    (5.0, 5.0, 6.0)
    """
    if n < 8:
        total = -0.0
        for i in range(n):
            total += values[i]
        return total
    r0, r1, r2, r3 = values[0], values[1], values[2], values[3]
    r4, r5, r6, r7 = values[4], values[5], values[6], values[7]
    whole = n - n % 8
    for i in range(8, whole, 8):
        r0 += values[i]
        r1 += values[i + 1]
        r2 += values[i + 2]
        r3 += values[i + 3]
        r4 += values[i + 4]
        r5 += values[i + 5]
        r6 += values[i + 6]
        r7 += values[i + 7]
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for i in range(whole, n):
        total += values[i]
    return total


def squared_distance(centres, c, point, scale, scaled, squares) -> float:
    """``sum(((centres[c] - point) [/ scale]) ** 2)`` as numpy computes it, row by row.

    ``squares`` is a scratch array of ``len(point)`` float64, overwritten.
    """
    d = point.shape[0]
    for j in range(d):
        difference = centres[c, j] - point[j]
        if scaled:
            difference = difference / scale[j]
        squares[j] = difference * difference
    return pairwise_sum(squares, d)


def cluster_slots(centres, current, scale, scaled, weighting, sizes_and_starts, draws):
    """The storage slots of one :meth:`ClusterMemory.sample` batch, or an empty array where the
    numpy path must decide: where the distances' sum, or the reciprocals', is not finite (a
    float64 state so huge that a squared difference overflows).

    Args:
        centres: (opened, d) float64, the opened clusters' centre states (``opened <= 128``).
        current: (d,) float64, the agent's current state, finite (``d <= 128``).
        scale: (>= d,) float64, what each feature's difference is divided by if ``scaled``.
        scaled: bool, ``distance_scaling == "standardised"``.
        weighting: :data:`UNIFORM`, :data:`NORMALISED` or :data:`RECIPROCAL`.
        sizes_and_starts: (2, opened) int64, each cluster's size and first slot.
        draws: (B,) float64 in [0, 1), the memory generator's ``random(B)``.

    Returns:
        (B,) int64 slots, grouped by cluster (cluster 0's first), or an empty array.
    """
    k, d = centres.shape
    batch = draws.shape[0]
    weights = np.empty(k)
    if weighting == UNIFORM:
        for c in range(k):
            weights[c] = 1.0 / k
    else:
        # Step 1: distances. numpy: (centres - current) [/ scale], squared, summed per row.
        distances = np.empty(k)
        squares = np.empty(d)
        for c in range(k):
            distances[c] = math.sqrt(squared_distance(centres, c, current, scale, scaled, squares))
        # Step 2: weights, as memory._normalised_weights and memory._reciprocal_weights.
        if weighting == NORMALISED:
            total = pairwise_sum(distances, k)
            if k == 1 or total == 0.0:
                for c in range(k):
                    weights[c] = 1.0 / k
            elif not math.isfinite(total):  # numpy rescales first: leave this batch to it
                return np.empty(0, dtype=np.int64)
            else:
                denominator = (k - 1) * total
                for c in range(k):
                    weights[c] = (total - distances[c]) / denominator
        else:
            nearest = distances[0]
            for c in range(1, k):
                nearest = min(nearest, distances[c])
            if nearest == 0.0:  # the zero-distance centres share all the weight
                zeros = 0
                for c in range(k):
                    if distances[c] == 0.0:
                        zeros += 1
                share = 1.0 / zeros
                for c in range(k):
                    weights[c] = share if distances[c] == 0.0 else 0.0
            else:
                closeness = np.empty(k)
                for c in range(k):
                    closeness[c] = nearest / distances[c]
                total = pairwise_sum(closeness, k)
                if not math.isfinite(total):  # every distance inf (inf / inf): numpy decides
                    return np.empty(0, dtype=np.int64)
                for c in range(k):
                    weights[c] = closeness[c] / total
    # Step 3: shares, as memory._largest_remainder_shares: floors, then one more draw each for
    # the largest fractional parts, ties to the lower index.
    shares = np.empty(k, dtype=np.int64)
    remainders = np.empty(k)
    given = 0
    for c in range(k):
        raw = weights[c] * batch
        shares[c] = np.int64(raw)
        remainders[c] = raw - shares[c]
        given += shares[c]
    taken = np.zeros(k, dtype=np.bool_)
    for _ in range(batch - given):
        best = -1
        for c in range(k):
            if not taken[c] and (best < 0 or remainders[c] > remainders[best]):
                best = c
        taken[best] = True
        shares[best] += 1
    # Step 4: one uniform position per draw, cluster 0's draws first: floor(u * size) + start.
    slots = np.empty(batch, dtype=np.int64)
    i = 0
    for c in range(k):
        size, start = sizes_and_starts[0, c], sizes_and_starts[1, c]
        for _ in range(shares[c]):
            slots[i] = np.int64(draws[i] * size) + start
            i += 1
    return slots


def nearest_centre(centres, vector, scale, scaled):
    """The cluster a new transition joins: the index of the centre nearest to ``vector``.

    As :meth:`ClusterMemory.add <dqn_lessons.memory.ClusterMemory.add>`'s numpy line
    ``argmin((((centres - vector) [/ scale]) ** 2).sum(axis=1))``: the same squared distances
    (no square root, as there), the first of equal ones.

    Args:
        centres: (k, width) float64, every cluster's centre vector (``k, width <= 128``).
        vector: (width,) float64, the new transition's vector.
        scale: (width,) float64, what each feature's difference is divided by if ``scaled``.
        scaled: bool, ``distance_scaling == "standardised"``.
    """
    k, width = centres.shape
    squares = np.empty(width)
    best, best_distance = 0, 0.0
    for c in range(k):
        distance = squared_distance(centres, c, vector, scale, scaled, squares)
        if c == 0 or distance < best_distance:
            best, best_distance = c, distance
    return best


@functools.cache
def compiled_nearest_centre():
    """:func:`nearest_centre` compiled by numba, or None (see :func:`compiled`)."""
    return _compile(nearest_centre, "int64(float64[:, ::1], float64[::1], float64[::1], boolean)")


@functools.cache
def compiled():
    """:func:`cluster_slots` compiled by numba, or None if numba is not installed.

    Compiled on the first call in a process (importing numba takes about a second, so the
    memory module does not pay it unless a cluster batch is drawn) and kept in numba's cache,
    so a machine compiles it once. One signature: arrays of any layout, as the memory's views
    are, and the state as float64, which is what numpy computes the distances in.
    """
    signature = (
        "int64[::1](float64[:, :], float64[::1], float64[::1], boolean, int64, int64[:, :], "
        "float64[::1])"
    )
    return _compile(cluster_slots, signature)


@functools.cache
def _compiled_helpers() -> dict:
    """The helpers the kernels call by name, compiled: pairwise_sum, then squared_distance."""
    total = _jit(pairwise_sum, "float64(float64[::1], int64)")
    distance = _jit(
        squared_distance,
        "float64(float64[:, :], int64, float64[::1], float64[::1], boolean, float64[::1])",
        {"pairwise_sum": total},
    )
    return {"pairwise_sum": total, "squared_distance": distance}


def _compile(function, signature: str):
    """``function`` compiled for ``signature`` (cached on disk by numba), or None without numba."""
    try:
        import numba  # noqa: F401 (only whether it is there)
    except ImportError:  # pragma: no cover - the course's environment has numba
        return None
    return _jit(function, signature, _compiled_helpers())


def _jit(function, signature: str, helpers: dict | None = None):
    """numba's compilation of ``function``, with the names in ``helpers`` bound to them: the
    kernels call their helpers by name, and compiled code can only call compiled helpers."""
    import numba

    namespace = {**globals(), **(helpers or {})}
    copy = types.FunctionType(function.__code__, namespace, function.__name__)
    return numba.njit(signature, cache=True)(copy)
