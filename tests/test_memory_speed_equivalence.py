"""ClusterMemory.sample must stay bitwise identical while it is made faster.

Shipped experiment results are verified by re-running them exactly, so the same seed must give
the same batches: the same slots in the same order, the same float values, and the same draws
from the memory's random generator. Each stream below interleaves ``add`` and ``sample`` (and
``cluster_weights``) on one :class:`ClusterMemory` and feeds every output -- batch arrays as
bytes, dtypes and shapes, error messages, the generator's final state -- into one SHA-256 per
configuration, once with batches drawn by ``dqn_lessons._cluster_kernel`` (compiled) and once by
the numpy lines of ``ClusterMemory.sample``. ``GOLDEN`` holds the digests the code gave *before* ``sample`` and its helpers
were optimised; regenerate them only for an intended change of behaviour::

    python tests/test_memory_speed_equivalence.py   # prints GOLDEN for the current code

The streams are built to reach the corner cases: k in 1, 2, 4, 8, 16 with capacities not
divisible by k, every weighting, distance scaling and ``distance_on``, state_dim 1, 3 and 4,
states on a coarse grid (ties between centres, equal weights, ties in the largest remainders),
runs of one repeated state and current states equal to a stored state (zero distances), huge
and tiny magnitudes, batch sizes from 1 to larger than a cluster, samples before every cluster
is open, current states given as lists, float32 and float64 arrays, and invalid requests.
The other memories (which share the batch gathering and the batch-size check) have a digest of
their own; a memory copied or pickled halfway must continue the stream unchanged. The public
weight and share functions are compared in the same run with the numpy formulas they replaced
(:func:`reference_normalised` and the two below): a stored digest of them held on one processor
and not on another (on huge and tiny magnitudes, numpy's float sums on an AVX-512 and an AVX2
machine gave different bits for the old code too), so that check is made machine-free.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import pickle

import numpy as np
import pytest

from dqn_lessons.memory import (
    DISTANCE_SCALINGS,
    DISTANCES_ON,
    QUANTILE_BINNINGS,
    WEIGHTINGS,
    ClusterMemory,
    PrioritizedMemory,
    QuantileMemory,
    ReplayMemory,
    largest_remainder_shares,
    normalised_weights,
    reciprocal_weights,
)

CLUSTER_COUNTS = (1, 2, 4, 8, 16)
SEEDS = (0, 1, 2)
STEPS = 1000  # adds and samples per stream
BATCH_SIZES = (1, 2, 7, 64, 200)
CASES = list(itertools.product(CLUSTER_COUNTS, WEIGHTINGS, DISTANCE_SCALINGS, DISTANCES_ON))


def _feed(digest, value) -> None:
    """Hash an output exactly: arrays by dtype, shape and bytes; anything else by repr."""
    if isinstance(value, np.ndarray):
        digest.update(f"{value.dtype.str}{value.shape}".encode())
        digest.update(np.ascontiguousarray(value).tobytes())
    else:
        digest.update(repr(value).encode())


def _random_state(rng: np.random.Generator, state_dim: int, stored: list) -> np.ndarray:
    """A state that often ties with others or repeats a stored one exactly."""
    kind = rng.integers(6)
    if kind == 0 and stored:  # exactly a stored state: a zero distance if it is a centre
        return stored[int(rng.integers(len(stored)))]
    if kind <= 2:  # a coarse grid: many exact ties
        return (rng.integers(-2, 3, size=state_dim) * 0.5).astype(np.float32)
    if kind == 3:  # huge and tiny magnitudes side by side
        return (rng.normal(size=state_dim) * 10.0 ** rng.integers(-30, 30)).astype(np.float32)
    return rng.normal(size=state_dim).astype(np.float32)


def _as_given(rng: np.random.Generator, state: np.ndarray):
    """The current state as a caller might pass it: list, float32 or float64 array."""
    form = rng.integers(3)
    if form == 0:
        return state.tolist()
    return state if form == 1 else state.astype(np.float64)


def stream_digest(
    k: int,
    weighting: str,
    scaling: str,
    distance_on: str,
    seed: int,
    copier=None,
    compiled: bool = True,
) -> str:
    """The SHA-256 of everything one interleaved add / sample stream returns.

    With ``copier``, the memory is replaced by ``copier(memory)`` halfway through the stream.
    ``compiled=False`` makes the memory draw every batch by its numpy path instead of
    ``dqn_lessons._cluster_kernel``.
    """
    rng = np.random.default_rng([seed, k, WEIGHTINGS.index(weighting)])
    state_dim = (4, 1, 3)[seed % 3]
    # k * m + r with 0 < r < k: a capacity k does not divide (except for k = 1)
    capacity = k * int(rng.integers(1, 8)) + (int(rng.integers(1, k)) if k > 1 else 0)
    memory = ClusterMemory(
        capacity,
        state_dim,
        k,
        weighting=weighting,
        distance_on=distance_on,
        seed=seed,
        distance_scaling=scaling,
    )
    if not compiled:
        memory._fits_kernel = False
    digest = hashlib.sha256()
    stored: list[np.ndarray] = []
    repeat_left, repeated = 0, None
    for step in range(STEPS):
        if copier is not None and step == STEPS // 2:
            memory = copier(memory)
        if step == 0 or rng.random() < 0.35:  # step 0: sampling an empty memory raises
            batch_size = BATCH_SIZES[int(rng.integers(len(BATCH_SIZES)))]
            state = _as_given(rng, _random_state(rng, state_dim, stored))
            if rng.random() < 0.03:  # invalid requests must raise as before
                state = [np.nan] * state_dim if rng.random() < 0.5 else None
            if rng.random() < 0.02:
                batch_size = 0
            try:
                batch = memory.sample(batch_size, state=state)
            except ValueError as error:
                _feed(digest, str(error))
                continue
            for field in batch:
                _feed(digest, field)
            if rng.random() < 0.2:
                _feed(digest, memory.cluster_weights(state))
            continue
        if repeat_left == 0 and rng.random() < 0.05:  # a run of one repeated state
            repeat_left, repeated = int(rng.integers(3, 30)), _random_state(rng, state_dim, [])
        if repeat_left:
            repeat_left -= 1
            state, next_state = repeated, repeated
        else:
            state = _random_state(rng, state_dim, stored)
            next_state = _random_state(rng, state_dim, stored)
        memory.add(
            state,
            int(rng.integers(3)),
            float(rng.integers(-1, 2)),
            next_state,
            bool(rng.random() < 0.1),
        )
        stored.append(np.asarray(state, dtype=np.float32))
    _feed(digest, memory.cluster_sizes)
    _feed(digest, memory.centres)
    _feed(digest, repr(memory._rng.bit_generator.state))  # the generator consumed identically
    return digest.hexdigest()[:24]


def case_digest(
    k: int, weighting: str, scaling: str, distance_on: str, compiled: bool = True
) -> str:
    """One digest over every seed of a configuration."""
    digest = hashlib.sha256()
    for seed in SEEDS:
        stream = stream_digest(k, weighting, scaling, distance_on, seed, compiled=compiled)
        digest.update(stream.encode())
    return digest.hexdigest()[:24]


def reference_normalised(d: np.ndarray) -> np.ndarray:
    """normalised_weights as numpy computed it before it ran on Python lists (433360d)."""
    k = d.size
    total = d.sum()
    if k == 1 or total == 0.0:
        return np.full(k, 1.0 / k)
    if not np.isfinite(total):
        d = d / d.max()
        total = d.sum()
    return (total - d) / ((k - 1) * total)


def reference_reciprocal(d: np.ndarray) -> np.ndarray:
    """reciprocal_weights as numpy computed it before (433360d)."""
    nearest = d.min()
    if nearest == 0.0:
        zero = d == 0.0
        return zero / zero.sum()
    closeness = nearest / d
    return closeness / closeness.sum()


def reference_shares(weights: np.ndarray, total: int) -> np.ndarray:
    """largest_remainder_shares as numpy computed it before (433360d)."""
    w = weights / weights.sum()
    raw = w * total
    shares = raw.astype(np.int64)
    left_over = int(total - shares.sum())
    if left_over > 0:
        order = np.argsort(-(raw - shares), kind="stable")
        shares[order[:left_over]] += 1
    return shares


def helper_cases():
    """Random, tied, zero, huge and tiny distances: (k,) float64 arrays."""
    rng = np.random.default_rng(7)
    for _ in range(400):
        k = int(rng.integers(1, 20))
        distances = rng.choice([0.0, 0.5, 1.0, 2.0, 3.7], size=k) * 10.0 ** rng.integers(-5, 5)
        if rng.random() < 0.5:
            distances = rng.random(k) * 10.0 ** rng.integers(-300, 300)
        yield distances


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def other_memories_digest() -> str:
    """The other memories share the batch gathering and the batch-size check: their streams."""
    builders = [lambda seed: ReplayMemory(37, 3, seed=seed)]
    builders += [
        lambda seed, b=b: QuantileMemory(41, 3, seed=seed, binning=b) for b in QUANTILE_BINNINGS
    ]
    builders += [lambda seed: PrioritizedMemory(29, 3, beta_steps=50, seed=seed)]
    digest = hashlib.sha256()
    for build, seed in itertools.product(builders, SEEDS):
        rng = np.random.default_rng([seed, 99])
        memory = build(seed)
        for step in range(400):
            if step == 0 or rng.random() < 0.3:
                batch_size = BATCH_SIZES[int(rng.integers(len(BATCH_SIZES)))]
                try:
                    batch = memory.sample(batch_size, state=None)
                except ValueError as error:  # empty, or larger than a ring buffer holds
                    _feed(digest, str(error))
                    continue
                for field in batch:
                    _feed(digest, field if field is not None else "None")
                memory.learned(batch, rng.normal(size=batch_size))
                continue
            state = _random_state(rng, 3, [])
            memory.add(state, int(rng.integers(2)), 1.0, -state, bool(rng.random() < 0.1))
        _feed(digest, repr(memory._rng.bit_generator.state))
    return digest.hexdigest()[:24]


# The code's outputs before sample and its helpers were optimised.
GOLDEN: dict[str, str] = {
    "1-uniform-none-transition": "37c76fcd1ddd4c6d0a5b28fb",
    "1-uniform-none-state": "37c76fcd1ddd4c6d0a5b28fb",
    "1-uniform-standardised-transition": "37c76fcd1ddd4c6d0a5b28fb",
    "1-uniform-standardised-state": "37c76fcd1ddd4c6d0a5b28fb",
    "1-normalised-none-transition": "bef724bfc6ebcbf512bef1ea",
    "1-normalised-none-state": "bef724bfc6ebcbf512bef1ea",
    "1-normalised-standardised-transition": "bef724bfc6ebcbf512bef1ea",
    "1-normalised-standardised-state": "bef724bfc6ebcbf512bef1ea",
    "1-reciprocal-none-transition": "01efa0332cbbb777ce0fecb1",
    "1-reciprocal-none-state": "01efa0332cbbb777ce0fecb1",
    "1-reciprocal-standardised-transition": "01efa0332cbbb777ce0fecb1",
    "1-reciprocal-standardised-state": "01efa0332cbbb777ce0fecb1",
    "2-uniform-none-transition": "94f1eb1963e31e7354e1185a",
    "2-uniform-none-state": "7669af08da336f1a7b25e515",
    "2-uniform-standardised-transition": "5d19ff48417be9ba299715b0",
    "2-uniform-standardised-state": "ca48431f083cb9536e49e0fa",
    "2-normalised-none-transition": "bef71f6e2c7c7808b2f0afa1",
    "2-normalised-none-state": "e469fb21a2defb5688087176",
    "2-normalised-standardised-transition": "0c6db56e8230226410a28c0d",
    "2-normalised-standardised-state": "e708c11f439fb37ed3591ad4",
    "2-reciprocal-none-transition": "352c24259c7be42dfd98c1a6",
    "2-reciprocal-none-state": "0007f93e6f8cb4746bbcf88a",
    "2-reciprocal-standardised-transition": "4ba0e027179966a35d4ac43f",
    "2-reciprocal-standardised-state": "6fd6f16eecd837be5e98b99c",
    "4-uniform-none-transition": "e59ade710ff25b91838f9442",
    "4-uniform-none-state": "dea56649e6786869c4164a71",
    "4-uniform-standardised-transition": "fbf383aac21da87264c32dbc",
    "4-uniform-standardised-state": "159cb03010f65711751922ae",
    "4-normalised-none-transition": "ff6d7af235db2686c5d57694",
    "4-normalised-none-state": "4c1a624e0cc8230060334ece",
    "4-normalised-standardised-transition": "6f0489408d9ebdcff91edf0f",
    "4-normalised-standardised-state": "40bbdc42918d79272c2e3572",
    "4-reciprocal-none-transition": "3fdf07c9a29ee3daf2525987",
    "4-reciprocal-none-state": "8e01d4ff07c101c75d35bd12",
    "4-reciprocal-standardised-transition": "9df3da5c4e44bbfe21f0237e",
    "4-reciprocal-standardised-state": "90fea1a026899ce246387388",
    "8-uniform-none-transition": "bb07d9f097fadae3a6656a6f",
    "8-uniform-none-state": "06afff5628b4ca1187fa083f",
    "8-uniform-standardised-transition": "2818094b7014003d22b59f0b",
    "8-uniform-standardised-state": "938f0e19dfe815927fd49a6b",
    "8-normalised-none-transition": "f10665d5081b67a1775447e3",
    "8-normalised-none-state": "af780ea6b9f5060f92ec99be",
    "8-normalised-standardised-transition": "e7517adb06550554e9f96c4a",
    "8-normalised-standardised-state": "34c087a1cfb28fec8b6191be",
    "8-reciprocal-none-transition": "46158b02f2487d6ee512ce63",
    "8-reciprocal-none-state": "7141349804c61ecb841b8a4b",
    "8-reciprocal-standardised-transition": "38de0c6314774fce95c6d869",
    "8-reciprocal-standardised-state": "715b74d11a1d60507e392a70",
    "16-uniform-none-transition": "25fec14fa33bff92f512282e",
    "16-uniform-none-state": "dbec01a123437e1dcb8c054b",
    "16-uniform-standardised-transition": "c290675d558e406f1ca5fb38",
    "16-uniform-standardised-state": "08928316a858fb78b183d3bc",
    "16-normalised-none-transition": "216568593b928d1f37177c54",
    "16-normalised-none-state": "e1cc531494aec25e10741512",
    "16-normalised-standardised-transition": "a71b380018713128c86b5f83",
    "16-normalised-standardised-state": "391a0135f9a77c821df189a5",
    "16-reciprocal-none-transition": "c28fb15f7437cffbc6057ef8",
    "16-reciprocal-none-state": "31d7a5a01f243a0944947d07",
    "16-reciprocal-standardised-transition": "fad88db56e5bdecf2aef1942",
    "16-reciprocal-standardised-state": "6aece27257d6599ec1910239",
}
GOLDEN_OTHER_MEMORIES = "ae0190c7f846b77a8792d6e4"


@pytest.mark.parametrize("path", ["compiled", "numpy"])
@pytest.mark.parametrize("k, weighting, scaling, distance_on", CASES)
def test_cluster_sample_stream_is_bitwise_unchanged(k, weighting, scaling, distance_on, path):
    # Both ways of drawing a batch (dqn_lessons._cluster_kernel and the numpy lines of
    # ClusterMemory.sample) give the digests of the code before either was optimised.
    key = f"{k}-{weighting}-{scaling}-{distance_on}"
    digest = case_digest(k, weighting, scaling, distance_on, compiled=path == "compiled")
    assert digest == GOLDEN[key]


@pytest.mark.parametrize(
    "copier",
    [copy.deepcopy, lambda memory: pickle.loads(pickle.dumps(memory))],
    ids=["deepcopy", "pickle"],
)
@pytest.mark.parametrize("k, weighting", [(4, "reciprocal"), (16, "normalised")])
def test_a_copied_memory_continues_the_same_stream(copier, k, weighting):
    # The memory keeps views into its own arrays; a copy must rebuild them, not copy them.
    case = (k, weighting, "none", "transition")
    expected = stream_digest(*case, seed=0)
    assert stream_digest(*case, seed=0, copier=copier) == expected


def test_weight_and_share_helpers_are_bitwise_the_numpy_formulas():
    pairs = ((normalised_weights, reference_normalised), (reciprocal_weights, reference_reciprocal))
    for distances in helper_cases():
        for function, reference in pairs:
            weights, expected = function(distances), reference(distances)
            assert _same_bits(weights, expected), (function.__name__, distances)
            for total in (0, 1, 7, 64, 200):
                shares = largest_remainder_shares(weights, total)
                assert _same_bits(shares, reference_shares(expected, total)), (weights, total)


def test_the_other_memories_batches_are_bitwise_unchanged():
    assert other_memories_digest() == GOLDEN_OTHER_MEMORIES


if __name__ == "__main__":
    print("GOLDEN: dict[str, str] = {")
    for case in CASES:
        print(f'    "{"-".join(map(str, case))}": "{case_digest(*case)}",')
    print("}")
    print(f'GOLDEN_OTHER_MEMORIES = "{other_memories_digest()}"')
