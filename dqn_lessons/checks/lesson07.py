"""Checks for lesson 07 (weighted sampling from the clusters, paper §III-F).

* 07.1 :func:`check_normalised_weights` -- ``(1 - d_c/D) / sum_j (1 - d_j/D)``, ``D = sum(d)``;
* 07.2 :func:`check_reciprocal_weights` -- ``(1/d_c) / sum_j (1/d_j)``, a zero distance takes
  the weight;
* 07.3 :func:`check_shares` -- ``k`` integers summing to the batch size, by largest remainder;
* 07.4 :func:`check_batch_shares` -- the three together on a memory's centres, as
  :class:`~dqn_lessons.memory.ClusterMemory` shares a batch (clusters not opened yet get 0).

Every expected value comes from the package: :func:`~dqn_lessons.memory.normalised_weights`,
:func:`~dqn_lessons.memory.reciprocal_weights`,
:func:`~dqn_lessons.memory.largest_remainder_shares` and ``ClusterMemory.cluster_weights``.
"""

from __future__ import annotations

import numpy as np

from dqn_lessons.checks import Checker, call
from dqn_lessons.memory import (
    ClusterMemory,
    largest_remainder_shares,
    normalised_weights,
    reciprocal_weights,
)

__all__ = [
    "check_normalised_weights",
    "check_reciprocal_weights",
    "check_shares",
    "check_batch_shares",
]


def _as_weights(check: Checker, label: str, got, k: int) -> np.ndarray:
    """The learner's weights as a (k,) float array, or a clear failure."""
    try:
        array = np.asarray(got, dtype=np.float64)
    except (TypeError, ValueError):
        check.fail(label, f"expected {k} weights (a 1-D array), got {got!r}")
    if array.shape != (k,):
        check.fail(
            label,
            f"expected {k} weights, shape ({k},), got shape {array.shape}",
            "return one weight per distance",
        )
    return array


def _weights_check(check: Checker, function, cases, expected_of, hints: dict) -> None:
    """Shared by 07.1 and 07.2: finite, summing to 1, and equal to the package's weights."""
    for label, distances in cases:
        d = np.asarray(distances, dtype=np.float64)
        expected = expected_of(d)
        with np.errstate(all="ignore"):  # the learner's NaN is reported below, not warned
            got = call(check, label, function, d.copy())
        got = _as_weights(check, label, got, d.size)
        if not np.isfinite(got).all():
            check.fail(
                label,
                f"distances {d.tolist()}: expected {expected.round(4).tolist()}, "
                f"got {got.tolist()} (NaN or inf)",
                hints["finite"],
            )
        total = got.sum()
        if not np.isclose(total, 1.0, atol=1e-9, rtol=0):
            check.fail(
                label,
                f"distances {d.tolist()}: the weights sum to {total:.6g}, not 1 "
                f"(got {got.round(4).tolist()}, expected {expected.round(4).tolist()})",
                hints["sum"],
            )
        check.case(label, got, expected, hint=hints.get(label, hints["formula"]), atol=1e-9)


# ----------------------------------------------------------------------------------------------
# 07.1 normalised weights
# ----------------------------------------------------------------------------------------------


def check_normalised_weights(normalised) -> None:
    """Check exercise 07.1: ``normalised(distances) -> weights``.

    ``distances`` is a (k,) float array >= 0; the answer ``(1 - d_c/D) / sum_j (1 - d_j/D)``
    with ``D = sum(d)``, compared with :func:`~dqn_lessons.memory.normalised_weights`.

    Cases: the lesson's distances [0.5, 1, 2, 4], seeded random distances (k = 4 and 8), two
    clusters, a zero distance, all distances equal, all distances zero (equal weights, not
    0/0) and one cluster (weight 1, not 0/0). Every answer must be finite and sum to 1.

    Raises:
        CheckFailed: naming the first case that differs, with a hint.
    """
    check = Checker("07.1", "normalised weights")
    rng = np.random.default_rng(7_1)
    cases = [
        ("the lesson's distances", [0.5, 1.0, 2.0, 4.0]),
        ("seeded random, k = 4", rng.uniform(0.1, 3.0, 4)),
        ("seeded random, k = 8", rng.uniform(0.1, 3.0, 8)),
        ("two clusters", [1.0, 3.0]),
        ("a zero distance", [0.0, 1.0, 3.0]),
        ("all distances equal", [2.0, 2.0, 2.0, 2.0]),
        ("all distances zero", [0.0, 0.0, 0.0]),
        ("one cluster", [2.5]),
    ]
    hints = {
        "formula": "w_c = (1 - d_c / D) / sum_j (1 - d_j / D) with D = sum(d): the NEAR centres "
        "weigh more (do not forget the `1 -`)",
        "sum": "divide (1 - d/D) by its sum (which is k - 1): the weights must add up to 1",
        "finite": "when D = sum(d) is 0 (all centres at distance 0) or k = 1, the formula is "
        "0/0: give every cluster 1/k (one cluster gets 1.0)",
    }
    _weights_check(check, normalised, cases, normalised_weights, hints)
    check.done()


# ----------------------------------------------------------------------------------------------
# 07.2 reciprocal weights
# ----------------------------------------------------------------------------------------------


def check_reciprocal_weights(reciprocal) -> None:
    """Check exercise 07.2: ``reciprocal(distances) -> weights``.

    ``distances`` is a (k,) float array >= 0; the answer ``(1/d_c) / sum_j (1/d_j)``, compared
    with :func:`~dqn_lessons.memory.reciprocal_weights`: a centre at distance 0 takes all the
    weight (several at distance 0 share it equally), never NaN or inf.

    Cases: the lesson's distances, seeded random distances (k = 4 and 8), two clusters, all
    distances equal, one cluster, a zero distance, two zero distances, and one cluster at
    distance 0.

    Raises:
        CheckFailed: naming the first case that differs, with a hint.
    """
    check = Checker("07.2", "reciprocal weights")
    rng = np.random.default_rng(7_2)
    zero_hint = (
        "a centre at distance 0 takes ALL the weight (1/0 is infinite): if any "
        "distance is 0, give weight 1 shared equally by the zero distances, 0 to the "
        "others -- test for it before dividing"
    )
    cases = [
        ("the lesson's distances", [0.5, 1.0, 2.0, 4.0]),
        ("seeded random, k = 4", rng.uniform(0.1, 3.0, 4)),
        ("seeded random, k = 8", rng.uniform(0.1, 3.0, 8)),
        ("two clusters", [1.0, 3.0]),
        ("all distances equal", [2.0, 2.0, 2.0]),
        ("one cluster", [2.5]),
        ("a zero distance", [0.0, 1.0, 3.0]),
        ("two zero distances", [0.0, 2.0, 0.0, 1.0]),
        ("one cluster at distance 0", [0.0]),
    ]
    hints = {
        "formula": "w_c = (1 / d_c) / sum_j (1 / d_j): the reciprocal of each distance, divided "
        "by the sum of the reciprocals (the paper prints sum(d); only sum(1/d) makes "
        "the weights add up to 1)",
        "sum": "divide 1/d by the sum of the reciprocals, sum(1/d), not by sum(d): the weights "
        "must add up to 1",
        "finite": zero_hint,
        "a zero distance": zero_hint,
        "two zero distances": zero_hint,
        "one cluster at distance 0": zero_hint,
    }
    _weights_check(check, reciprocal, cases, reciprocal_weights, hints)
    check.done()


# ----------------------------------------------------------------------------------------------
# 07.3 largest-remainder shares
# ----------------------------------------------------------------------------------------------


def check_shares(shares) -> None:
    """Check exercise 07.3: ``shares(weights, batch_size) -> counts``.

    ``weights`` is a (k,) array >= 0 with a positive sum, ``batch_size`` an int B; the answer is
    (k,) integers summing to exactly B: every cluster gets ``floor(w_c B)`` (weights normalised
    first), and the draws left over go one each to the largest fractional parts, ties to the
    lower index -- compared with :func:`~dqn_lessons.memory.largest_remainder_shares`.

    Cases: 4 equal weights of 64 (16 each), 3 equal weights of 64 (22, 21, 21: the tie goes to
    cluster 0), weights that do not sum to 1, a case where the largest remainder is not the
    largest weight, a case where rounding each share would give 66, one cluster, a cluster with
    weight 0, and seeded random weights for k = 8.

    Raises:
        CheckFailed: naming the first case that differs, with a hint.
    """
    check = Checker("07.3", "largest-remainder shares")
    rng = np.random.default_rng(7_3)
    cases = [
        ("4 equal weights, B = 64", [0.25] * 4, 64, "64 / 4 = 16 each, with nothing left over"),
        (
            "3 equal weights, B = 64",
            [1 / 3] * 3,
            64,
            "21.33 each: the floors sum to 63, the 1 left over goes to the largest remainder; "
            "equal remainders go to the LOWEST index (a stable sort of -remainder, "
            "np.argsort(-r, kind='stable'); np.argsort(r)[::-1] gives ties to the highest)",
        ),
        (
            "weights that do not sum to 1: [1, 2, 2], B = 10",
            [1.0, 2.0, 2.0],
            10,
            "normalise the weights first (w / w.sum()): the shares are w_c / sum(w) * B",
        ),
        (
            "the largest remainder is not the largest weight: [0.42, 0.38, 0.2], B = 10",
            [0.42, 0.38, 0.2],
            10,
            "4.2, 3.8, 2.0: the floors 4, 3, 2 leave 1, which goes to the largest FRACTIONAL "
            "part (0.8, cluster 1), not to the largest weight",
        ),
        (
            "rounding each share would give 66: 6 equal weights, B = 64",
            [1 / 6] * 6,
            64,
            "10.67 each: np.round gives 11 x 6 = 66; take the floors (10 x 6 = 60) and hand out "
            "the 4 left over to the 4 largest remainders (ties to the lowest index)",
        ),
        ("one cluster, B = 64", [1.0], 64, "one cluster takes the whole batch"),
        (
            "a cluster with weight 0: [0.5, 0, 0.5], B = 5",
            [0.5, 0.0, 0.5],
            5,
            "2.5, 0, 2.5: the 1 left over goes to the largest remainder, the tie to cluster 0; "
            "a weight of 0 gets 0",
        ),
        (
            "seeded random weights, k = 8, B = 64",
            rng.dirichlet(np.ones(8)),
            64,
            "floor every w_c B, then one more for each of the largest remainders",
        ),
    ]
    for label, weights, batch_size, hint in cases:
        w = np.asarray(weights, dtype=np.float64)
        expected = largest_remainder_shares(w, batch_size)
        got = call(check, label, shares, w.copy(), batch_size)
        try:
            got_array = np.asarray(got)
            integral = got_array.dtype.kind in "iu" or (
                got_array.dtype.kind == "f" and np.array_equal(got_array, np.round(got_array))
            )
        except (TypeError, ValueError):
            integral = False
        if not integral or got_array.shape != expected.shape:
            check.fail(
                label,
                f"expected {w.size} integers, got {got!r}",
                "return an int array (e.g. np.floor(...).astype(int)), one per cluster",
            )
        total = int(got_array.sum())
        if total != batch_size:
            lost = (
                "floored shares lose the fractional parts (and rounding each share to "
                "nearest can lose some too)"
                if total < batch_size
                else "rounding every share up or to nearest can hand out too many"
            )
            check.fail(
                label,
                f"weights {np.round(w, 4).tolist()}: the shares "
                f"{got_array.astype(int).tolist()} sum to {total}, not B = {batch_size} "
                f"(expected {expected.tolist()})",
                f"{lost}: after the floors, give the {batch_size} - sum(floors) draws "
                "left over one each to the largest remainders. " + hint,
            )
        check.case(label, got_array.astype(np.int64), expected, hint=hint)
    check.done()


# ----------------------------------------------------------------------------------------------
# 07.4 a batch shared between the clusters of a memory
# ----------------------------------------------------------------------------------------------


def _memory(centres: np.ndarray, n_clusters: int, weighting: str) -> ClusterMemory:
    """A memory whose opened clusters are centred on ``centres`` (fewer rows: some not opened)."""
    memory = ClusterMemory(
        capacity=4 * n_clusters,
        state_dim=centres.shape[1],
        n_clusters=n_clusters,
        weighting=weighting,
        distance_on="state",
        seed=0,
    )
    for centre in centres:
        memory.add(centre, 0, 1.0, centre, False)
    return memory


def check_batch_shares(batch_shares) -> None:
    """Check exercise 07.4: ``batch_shares(centres, state, weighting, batch_size) -> counts``.

    ``centres`` is a memory's (k, d) ``ClusterMemory.centres`` (NaN rows for clusters not
    opened yet), ``state`` the (d,) current state, ``weighting`` one of ``"uniform"``,
    ``"normalised"``, ``"reciprocal"``. The answer is (k,) ints summing to ``batch_size``: the
    opened clusters share the batch by the weights of the Euclidean distances between ``state``
    and their centres (``"uniform"``: equal), rounded by largest remainder; a cluster not opened
    yet gets 0 and takes no part in the weights. Expected: ``ClusterMemory.cluster_weights``
    (the weights of the opened clusters only) through
    :func:`~dqn_lessons.memory.largest_remainder_shares`, 0 for the others.

    Cases: seeded CartPole-like centres with each weighting, the current state on a centre
    (reciprocal: that cluster takes the whole batch), a memory with 2 of 4 clusters opened, and a
    memory with one cluster opened.

    Raises:
        CheckFailed: naming the first case that differs, with a hint.
    """
    check = Checker("07.4", "a batch shared between the clusters")
    rng = np.random.default_rng(7_4)
    scales = np.array([0.5, 0.6, 0.05, 0.8])
    centres = (rng.normal(size=(5, 4)) * scales).astype(np.float32)
    state = (rng.normal(size=4) * scales).astype(np.float32).astype(np.float64)
    cases = [
        (
            "5 clusters, uniform",
            centres,
            5,
            state,
            "uniform",
            "uniform: every opened cluster the same weight, 64 / 5 = 12.8",
        ),
        (
            "5 clusters, normalised",
            centres,
            5,
            state,
            "normalised",
            "normalised weights of the distances from `state` to each centre",
        ),
        (
            "5 clusters, reciprocal",
            centres,
            5,
            state,
            "reciprocal",
            "reciprocal weights of the distances from `state` to each centre",
        ),
        (
            "the current state on centre 2, reciprocal",
            centres,
            5,
            centres[2].astype(np.float64),
            "reciprocal",
            "distance 0 to centre 2: its cluster takes the whole batch",
        ),
        (
            "2 of 4 clusters opened (rows 2, 3 are NaN), normalised",
            centres[:2],
            4,
            state,
            "normalised",
            "a cluster not opened yet (a NaN centre) gets 0 and no weight: compute "
            "the weights over the opened clusters only (np.isnan(centres).any(axis=1))",
        ),
        (
            "2 of 4 clusters opened, uniform",
            centres[:2],
            4,
            state,
            "uniform",
            "uniform over the OPENED clusters: 32 and 32, 0 for the empty ones",
        ),
        (
            "1 of 3 clusters opened, reciprocal",
            centres[:1],
            3,
            state,
            "reciprocal",
            "one opened cluster takes the whole batch",
        ),
    ]
    batch_size = 64
    for label, opened, n_clusters, current, weighting, hint in cases:
        memory = _memory(opened, n_clusters, weighting)
        weights = memory.cluster_weights(current)
        expected = np.zeros(n_clusters, dtype=np.int64)
        expected[: weights.size] = largest_remainder_shares(weights, batch_size)
        with np.errstate(all="ignore"):
            got = call(
                check, label, batch_shares, memory.centres, current.copy(), weighting, batch_size
            )
        try:
            got_array = np.asarray(got, dtype=np.float64)
        except (TypeError, ValueError):
            check.fail(
                label,
                f"expected {n_clusters} integers, got {got!r}",
                "return one count per cluster",
            )
        if got_array.shape != (n_clusters,):
            check.fail(
                label,
                f"expected {n_clusters} counts, got shape {got_array.shape}",
                "return one count per cluster, 0 for a cluster not opened yet",
            )
        if not np.isfinite(got_array).all():
            check.fail(label, f"expected {expected.tolist()}, got {got_array.tolist()}", hint)
        check.case(label, got_array, expected, hint=hint)
    check.done()
