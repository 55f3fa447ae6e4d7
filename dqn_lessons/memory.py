"""Replay memories: where a DQN agent keeps its experiences and how it picks a training batch.

Every memory stores transitions ``(state, action, reward, next_state, terminated)`` in
preallocated numpy arrays (a ring buffer: when full, the newest transition overwrites the
oldest) and returns a :class:`Batch` of numpy arrays from ``sample``. They differ only in
*which* stored transitions a batch contains:

``ReplayMemory`` (lesson 03)
    Uniform sampling, as in the plain DQN of the paper (§III-A). Cheap, but when the memory
    fills with similar, low-diversity experiences (§III-C), rare states are almost never drawn.

``QuantileMemory`` (lesson 05)
    The paper's "quantiles sampling" (§III-D): the batch is split across the state features
    (64 / 4 features = 16 per feature); for each feature the memory is cut into that many bins
    and one transition is drawn from each bin, so every batch reaches both tails of every
    feature. The default ``binning="rank"`` uses equal-count bins over the *ranks* of the
    stored values, which never fails. ``binning="width"`` reproduces the paper's public code:
    equal-*width* bins, which come out empty on low-diversity memories (the failure the paper
    reports in §III-D); the empty bins are refilled uniformly and counted.

``ClusterMemory`` (lessons 06-07)
    The paper's "clusters sampling" (§III-E, Fig. 4): ``n_clusters`` small ring buffers. The
    first transitions open one cluster each; every later transition joins the cluster whose
    *centre* -- its oldest stored transition -- is nearest by Euclidean distance. A full
    cluster drops its oldest transition and the next oldest becomes the centre. A batch takes an
    equal share from every cluster (``weighting="uniform"``) or shares weighted by how close each
    centre's state is to the agent's current state (§III-F): :func:`normalised_weights` or
    :func:`reciprocal_weights`.

Every random choice comes from the memory's own ``numpy.random.Generator`` (``seed``), so the
same seed and the same additions give the same batches.

>>> memory = ReplayMemory(capacity=100, state_dim=4, seed=0)
>>> for step in range(10):
...     memory.add([0.1 * step] * 4, action=step % 2, reward=1.0, next_state=[0.0] * 4,
...                terminated=False)
>>> batch = memory.sample(8)
>>> batch.states.shape, batch.actions.dtype, batch.terminated.dtype
((8, 4), dtype('int64'), dtype('float32'))
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from dqn_lessons.seeding import SeedLike, as_generator

__all__ = [
    "Batch",
    "ReplayMemory",
    "QuantileMemory",
    "ClusterMemory",
    "normalised_weights",
    "reciprocal_weights",
    "largest_remainder_shares",
]


class Batch(NamedTuple):
    """A training batch, batch dimension first (``B`` transitions, ``d`` state features).

    Attributes:
        states: (B, d) float32, the states s.
        actions: (B,) int64, the actions taken in s.
        rewards: (B,) float32, the rewards received.
        next_states: (B, d) float32, the states s' reached.
        terminated: (B,) float32, 1.0 where s' is terminal (pole fell, cart left the track),
            else 0.0 -- so a target is ``r + gamma * (1 - terminated) * max_a Q(s', a)``.
            A time-limit truncation is *not* terminated: it is stored as 0.0 and bootstraps.
        indices: (B,) int64, the storage slots the transitions came from.
        weights: None here; importance-sampling weights for prioritized replay.
    """

    states: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_states: np.ndarray
    terminated: np.ndarray
    indices: np.ndarray
    weights: np.ndarray | None = None


# ----------------------------------------------------------------------------------------------
# Small shared helpers: validation and storage (composition, not inheritance).
# ----------------------------------------------------------------------------------------------


def _check_positive_int(value: object, name: str, upper: int | None = None) -> int:
    """Return ``value`` as an int in [1, upper], else raise a ValueError naming ``name``."""
    allowed = f"[1, {upper}]" if upper is not None else ">= 1"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an int {allowed}, got {value!r}")
    if value < 1 or (upper is not None and value > upper):
        raise ValueError(f"{name} must be an int {allowed}, got {value}")
    return int(value)


def _check_state(state: object, state_dim: int, name: str = "state") -> np.ndarray:
    """Return ``state`` as a finite (state_dim,) float32 array, else raise a ValueError."""
    try:
        array = np.asarray(state, dtype=np.float32)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a sequence of {state_dim} finite numbers") from error
    if array.shape != (state_dim,):
        raise ValueError(f"{name} must have shape ({state_dim},), got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ValueError(f"{name} must be finite (no NaN or inf), got {array}")
    return array


def _is_state(state: object, state_dim: int) -> bool:
    """True if ``state`` is a finite (state_dim,) array (a cheap check, never raising)."""
    if not isinstance(state, np.ndarray) or state.shape != (state_dim,):
        return False
    return state.dtype.kind == "f" and math.isfinite(sum(state.tolist()))


def _check_transition(
    state: object,
    action: object,
    reward: object,
    next_state: object,
    terminated: object,
    state_dim: int,
) -> tuple[np.ndarray, int, float, np.ndarray, float]:
    """Validate one transition cheaply and return it in storage types.

    This runs on every environment step, so the common case is kept cheap: one Python sum of
    the entries of s and s' tells whether any of them is NaN or inf (both propagate through a
    sum, and float32 values cannot overflow a float64 sum); only then do we look closer, to say
    which argument is wrong.

    Returns:
        ``(state, action, reward, next_state, terminated)`` as (d,) float32, int, float,
        (d,) float32 and 0.0 / 1.0.

    Raises:
        ValueError: naming the offending argument and what it must be.
    """
    try:
        s = np.asarray(state, dtype=np.float32)
        s_next = np.asarray(next_state, dtype=np.float32)
    except (TypeError, ValueError):
        s = s_next = None  # let _check_state say which one is wrong
    if s is None or s.shape != (state_dim,) or s_next.shape != (state_dim,):
        s = _check_state(state, state_dim, "state")
        s_next = _check_state(next_state, state_dim, "next_state")
    if not math.isfinite(sum(s.tolist()) + sum(s_next.tolist())):
        s = _check_state(s, state_dim, "state")
        s_next = _check_state(s_next, state_dim, "next_state")
    if (
        isinstance(action, (bool, np.bool_))
        or not isinstance(action, (int, np.integer))
        or action < 0
    ):
        raise ValueError(f"action must be a non-negative int, got {action!r}")
    try:
        r = float(reward)  # type: ignore[arg-type]
    except (TypeError, ValueError) as error:
        raise ValueError(f"reward must be a finite number, got {reward!r}") from error
    if not math.isfinite(r):
        raise ValueError(f"reward must be a finite number, got {reward!r}")
    if isinstance(terminated, (bool, np.bool_, int, np.integer, float)) and terminated in (0, 1):
        t = 1.0 if terminated else 0.0
    else:
        raise ValueError(f"terminated must be a bool (or 0 / 1), got {terminated!r}")
    return s, int(action), r, s_next, t


class _Storage:
    """Preallocated arrays for ``size`` transitions, written one slot at a time.

    Not a memory on its own: each memory owns one and decides which slot to write and which
    slots to read.
    """

    def __init__(self, size: int, state_dim: int) -> None:
        self.states = np.zeros((size, state_dim), dtype=np.float32)
        self.actions = np.zeros(size, dtype=np.int64)
        self.rewards = np.zeros(size, dtype=np.float32)
        self.next_states = np.zeros((size, state_dim), dtype=np.float32)
        self.terminated = np.zeros(size, dtype=np.float32)

    def write(
        self, slot: int, state: np.ndarray, action: int, reward: float,
        next_state: np.ndarray, terminated: float,
    ) -> None:
        self.states[slot] = state
        self.actions[slot] = action
        self.rewards[slot] = reward
        self.next_states[slot] = next_state
        self.terminated[slot] = terminated

    def gather(self, slots: np.ndarray) -> Batch:
        """One fancy index per array: the transitions at ``slots`` ((B,) int64) as a Batch."""
        return Batch(
            states=self.states[slots],
            actions=self.actions[slots],
            rewards=self.rewards[slots],
            next_states=self.next_states[slots],
            terminated=self.terminated[slots],
            indices=slots,
            weights=None,
        )


def _check_sample_request(batch_size: object, stored: int) -> int:
    """Validate a batch size and that the memory holds something to sample."""
    batch_size = _check_positive_int(batch_size, "batch_size")
    if stored == 0:
        raise ValueError("cannot sample from an empty memory: add transitions first")
    return batch_size


# ----------------------------------------------------------------------------------------------
# Uniform replay
# ----------------------------------------------------------------------------------------------


class ReplayMemory:
    """Uniform experience replay over a ring buffer (the plain DQN, paper §III-A).

    Args:
        capacity: the most transitions kept (an int >= 1); when full, each new transition
            overwrites the oldest.
        state_dim: the number of state features ``d`` (an int >= 1; 4 for CartPole).
        seed: an int, a ``numpy.random.Generator`` or None; all sampling draws from it.

    Example:
        >>> memory = ReplayMemory(capacity=3, state_dim=2, seed=1)
        >>> for i in range(5):
        ...     memory.add([i, i], action=0, reward=float(i), next_state=[i, i], terminated=False)
        >>> len(memory)  # the first two were overwritten
        3
        >>> set(memory.sample(3).rewards.tolist()) <= {2.0, 3.0, 4.0}
        True
    """

    def __init__(self, capacity: int, state_dim: int, seed: SeedLike = None) -> None:
        self.capacity = _check_positive_int(capacity, "capacity")
        self.state_dim = _check_positive_int(state_dim, "state_dim")
        self._rng = as_generator(seed)
        self._storage = _Storage(self.capacity, self.state_dim)
        self._next_slot = 0  # where the next transition goes
        self._size = 0

    def __len__(self) -> int:
        return self._size

    def add(self, state, action, reward, next_state, terminated) -> None:
        """Store one transition, overwriting the oldest when the memory is full.

        Args:
            state: (d,) the state s (any float array-like; stored as float32).
            action: a non-negative int.
            reward: a finite float.
            next_state: (d,) the state s'.
            terminated: True if s' is terminal (not for a time-limit truncation).

        Raises:
            ValueError: on a wrong shape, a non-finite value or a bad action.
        """
        transition = _check_transition(
            state, action, reward, next_state, terminated, self.state_dim
        )
        self._storage.write(self._next_slot, *transition)
        self._next_slot = (self._next_slot + 1) % self.capacity
        self._size = min(self._size + 1, self.capacity)

    def sample(self, batch_size: int, state=None) -> Batch:
        """Draw ``batch_size`` stored transitions uniformly, with replacement.

        Args:
            batch_size: an int in [1, len(memory)].
            state: ignored (the uniform memory does not look at the current state).

        Returns:
            A :class:`Batch` of ``batch_size`` transitions.

        Raises:
            ValueError: if ``batch_size`` < 1 or larger than the memory holds.
        """
        batch_size = _check_sample_request(batch_size, self._size)
        if batch_size > self._size:
            raise ValueError(
                f"batch_size must be in [1, {self._size}]: {batch_size} is larger than the "
                f"memory holds ({self._size} transitions)"
            )
        slots = self._rng.integers(0, self._size, size=batch_size)
        return self._storage.gather(slots)


# ----------------------------------------------------------------------------------------------
# Quantile (per-feature bin) sampling
# ----------------------------------------------------------------------------------------------


def _bins_per_feature(batch_size: int, state_dim: int) -> np.ndarray:
    """Split ``batch_size`` across ``state_dim`` features: (d,) int64, remainder to the first.

    >>> _bins_per_feature(64, 4).tolist()
    [16, 16, 16, 16]
    >>> _bins_per_feature(10, 4).tolist()
    [3, 3, 2, 2]
    """
    bins = np.full(state_dim, batch_size // state_dim, dtype=np.int64)
    bins[: batch_size % state_dim] += 1
    return bins


class QuantileMemory:
    """Per-feature bin sampling, the paper's "quantiles sampling" (§III-D).

    A batch of ``B`` transitions is split across the ``d`` state features: ``B // d`` bins per
    feature, the remainder going to the first features (64 / 4 = 16 bins for CartPole). For each
    feature the stored transitions are cut into that many bins and one transition is drawn from
    every bin, so each batch spans the whole stored range of every feature, tails included.

    ``binning="rank"`` (default) uses equal-*count* bins: with ``n`` stored transitions sorted
    by the feature and ``nb`` bins, bin ``j`` covers ranks ``[j n / nb, (j + 1) n / nb)`` and the
    draw is rank ``floor((j + u) n / nb)`` with ``u ~ U[0, 1)``. It never fails: constant
    features, ties and ``n < nb`` all still give a full batch.

    ``binning="width"`` follows the paper's public code (``pandas.cut``): ``nb`` equal-*width*
    intervals between the feature's minimum and maximum (right-closed, the first one including
    the minimum), one random transition from each non-empty interval. On a low-diversity
    memory many intervals are empty (all of them but one for a constant feature); their draws
    are refilled uniformly from the whole memory and counted in :attr:`last_refills` (this
    batch) and :attr:`refills` (since creation). (The paper's code went further: when any bin
    of a feature was empty, ``pandas`` raised and all of that feature's draws became uniform.)

    The memory keeps, for every feature, its stored values in sorted order (with the slot of
    each), updated incrementally in :meth:`add` (a binary search and a shift of the values
    between the evicted and the new value's places), so sampling needs no sort.

    Args:
        capacity: the most transitions kept (an int >= 1); a ring buffer.
        state_dim: the number of state features ``d`` (an int >= 1).
        seed: an int, a ``numpy.random.Generator`` or None.
        binning: ``"rank"`` or ``"width"``.

    Example:
        >>> memory = QuantileMemory(capacity=100, state_dim=2, seed=0)
        >>> for i in range(100):  # feature 0 mostly near 0, with one rare large value
        ...     x = 10.0 if i == 50 else 0.01 * i
        ...     memory.add([x, -x], action=0, reward=0.0, next_state=[x, -x], terminated=False)
        >>> batch = memory.sample(8)  # 4 rank bins per feature: both extremes are reachable
        >>> batch.states.shape
        (8, 2)
        >>> width = QuantileMemory(capacity=100, state_dim=2, seed=0, binning="width")
        >>> for i in range(100):
        ...     x = 10.0 if i == 50 else 0.01 * i
        ...     width.add([x, -x], action=0, reward=0.0, next_state=[x, -x], terminated=False)
        >>> _ = width.sample(8)
        >>> width.last_refills  # per feature, 2 of the 4 equal-width bins are empty
        4
    """

    def __init__(
        self, capacity: int, state_dim: int, seed: SeedLike = None, binning: str = "rank"
    ) -> None:
        if binning not in ("rank", "width"):
            raise ValueError(f"binning must be 'rank' or 'width', got {binning!r}")
        self.capacity = _check_positive_int(capacity, "capacity")
        self.state_dim = _check_positive_int(state_dim, "state_dim")
        self.binning = binning
        self._rng = as_generator(seed)
        self._storage = _Storage(self.capacity, self.state_dim)
        self._next_slot = 0
        self._size = 0
        # Row f: the stored values of feature f in ascending order, and the slot of each.
        self._sorted_values = np.zeros((self.state_dim, self.capacity), dtype=np.float32)
        self._sorted_slots = np.zeros((self.state_dim, self.capacity), dtype=np.int64)
        self.last_refills = 0
        self.refills = 0

    def __len__(self) -> int:
        return self._size

    @property
    def sorted_slots(self) -> np.ndarray:
        """(d, len) int64: row f lists the stored slots in ascending order of feature f (a copy)."""
        return self._sorted_slots[:, : self._size].copy()

    def add(self, state, action, reward, next_state, terminated) -> None:
        """Store one transition (see :meth:`ReplayMemory.add`) and update the sorted orders."""
        transition = _check_transition(
            state, action, reward, next_state, terminated, self.state_dim
        )
        slot = self._next_slot
        new_state = transition[0]
        evicting = self._size == self.capacity
        n = self._size
        for feature in range(self.state_dim):
            values = self._sorted_values[feature]
            slots = self._sorted_slots[feature]
            new_value = new_state[feature]
            if evicting:
                # Find the evicted slot among the values equal to its value (ties), then close
                # its gap and open one at the new value's place, shifting only what lies between.
                old_value = self._storage.states[slot, feature]
                lo, hi, new_pos = np.searchsorted(
                    values, (old_value, np.nextafter(old_value, np.float32(np.inf)), new_value)
                ).tolist()  # ``values`` is full here; hi is the end of the run of ties
                old_pos = lo + int(np.flatnonzero(slots[lo:hi] == slot)[0])
                if new_pos > old_pos:  # the new value goes after the removed one
                    new_pos -= 1
                    values[old_pos:new_pos] = values[old_pos + 1 : new_pos + 1]
                    slots[old_pos:new_pos] = slots[old_pos + 1 : new_pos + 1]
                else:
                    values[new_pos + 1 : old_pos + 1] = values[new_pos:old_pos]
                    slots[new_pos + 1 : old_pos + 1] = slots[new_pos:old_pos]
            else:  # not full yet: insert, shifting the larger values one place right
                new_pos = int(np.searchsorted(values[:n], new_value))
                values[new_pos + 1 : n + 1] = values[new_pos:n]
                slots[new_pos + 1 : n + 1] = slots[new_pos:n]
            values[new_pos] = new_value
            slots[new_pos] = slot
        self._storage.write(slot, *transition)
        self._next_slot = (slot + 1) % self.capacity
        self._size = min(self._size + 1, self.capacity)

    def sample(self, batch_size: int, state=None) -> Batch:
        """Draw one transition from each bin of each feature (``batch_size // d`` per feature).

        Args:
            batch_size: an int >= 1; always returned in full (draws are with replacement, so
                fewer stored transitions than bins is fine).
            state: ignored.

        Returns:
            A :class:`Batch` of ``batch_size`` transitions, grouped by feature: the first
            ``nb_0`` come from feature 0's bins in ascending order, and so on.

        Raises:
            ValueError: if ``batch_size`` < 1 or the memory is empty.
        """
        batch_size = _check_sample_request(batch_size, self._size)
        bins = _bins_per_feature(batch_size, self.state_dim)
        if self.binning == "rank":
            ranks = self._rank_bin_draws(bins)
            features = np.repeat(np.arange(self.state_dim), bins)
            self.last_refills = 0
        else:
            features, ranks = self._width_bin_draws(bins)
        slots = self._sorted_slots[features, ranks]
        return self._storage.gather(slots)

    def _rank_bin_draws(self, bins: np.ndarray) -> np.ndarray:
        """(B,) int64 ranks: for bin j of nb, rank floor((j + u) n / nb), all features at once."""
        n_bins = np.repeat(bins, bins)  # each draw's feature's bin count nb
        first_draw = np.repeat(np.cumsum(bins) - bins, bins)
        bin_index = np.arange(n_bins.size) - first_draw  # j = 0 .. nb-1 within each feature
        u = self._rng.random(n_bins.size)
        ranks = ((bin_index + u) * (self._size / n_bins)).astype(np.int64)  # floor, as >= 0
        return np.minimum(ranks, self._size - 1)  # guards against rounding up to n

    def _width_bin_draws(self, bins: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Equal-width bins per feature (like ``pandas.cut``); empty bins refilled uniformly.

        Returns:
            ``(features, ranks)``, two (B,) int64 arrays: the feature whose sorted order each
            draw indexes and the rank in it.
        """
        n = self._size
        features_out, ranks_out = [], []
        refills = 0
        for feature, nb in enumerate(bins.tolist()):
            if nb == 0:
                continue
            values = self._sorted_values[feature, :n]
            low, high = float(values[0]), float(values[-1])
            if low == high:  # a constant feature: every value falls into a single bin
                starts = np.zeros(1, dtype=np.int64)
                ends = np.full(1, n, dtype=np.int64)
            else:
                edges = np.linspace(low, high, nb + 1)
                # Right-closed bins (e_j, e_j+1]: ranks [searchsorted(e_j), searchsorted(e_j+1)).
                bounds = np.searchsorted(values, edges.astype(np.float32), side="right")
                bounds[0], bounds[-1] = 0, n  # the first bin includes the minimum
                starts, ends = bounds[:-1], bounds[1:]
            counts = ends - starts
            filled = counts > 0
            u = self._rng.random(int(filled.sum()))
            ranks = starts[filled] + (u * counts[filled]).astype(np.int64)
            features_out.append(np.full(ranks.size, feature, dtype=np.int64))
            ranks_out.append(ranks)
            refills += nb - ranks.size
        features = np.concatenate(features_out)
        ranks = np.concatenate(ranks_out)
        if refills:
            # Refill the empty bins' draws uniformly from the whole memory (any feature's
            # sorted order lists every stored slot, so rank r of feature 0 is a uniform slot).
            features = np.concatenate([features, np.zeros(refills, dtype=np.int64)])
            ranks = np.concatenate([ranks, self._rng.integers(0, n, size=refills)])
        self.last_refills = refills
        self.refills += refills
        return features, ranks


# ----------------------------------------------------------------------------------------------
# Cluster weights (paper §III-F) and integer shares
# ----------------------------------------------------------------------------------------------


def _check_distances(distances: object) -> np.ndarray:
    try:
        d = np.asarray(distances, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError("distances must be a 1-D array of finite numbers >= 0") from error
    if d.ndim != 1 or d.size == 0:
        raise ValueError(f"distances must be a non-empty 1-D array, got shape {d.shape}")
    if not np.isfinite(d).all() or (d < 0).any():
        raise ValueError(f"distances must be finite and >= 0, got {d}")
    return d


def normalised_weights(distances) -> np.ndarray:
    """The paper's "normalised reversed" weights (§III-F): near centres weigh more, gently.

    ``w_c = (1 - d_c / sum(d)) / sum_c' (1 - d_c' / sum(d))``. A single cluster gets weight 1;
    all-zero distances give equal weights. With ``k`` clusters no weight exceeds ``1 / (k - 1)``,
    so even the nearest centre's share stays moderate.

    Args:
        distances: (k,) finite, non-negative distances from the current state to each centre.

    Returns:
        (k,) float64 weights, non-negative, summing to 1.

    Raises:
        ValueError: if ``distances`` is not a non-empty 1-D array of finite numbers >= 0.

    Example:
        >>> normalised_weights([1.0, 3.0]).tolist()
        [0.75, 0.25]
        >>> normalised_weights([1.0, 1.0, 2.0]).tolist()
        [0.375, 0.375, 0.25]
        >>> normalised_weights([0.0, 0.0]).tolist(), normalised_weights([5.0]).tolist()
        ([0.5, 0.5], [1.0])
    """
    return _normalised_weights(_check_distances(distances))


def _normalised_weights(d: np.ndarray) -> np.ndarray:
    """:func:`normalised_weights` on distances already validated."""
    k = d.size
    total = d.sum()
    if k == 1 or total == 0.0:
        return np.full(k, 1.0 / k)
    if not math.isfinite(total):  # huge distances: rescale so that the sum cannot overflow
        d = d / d.max()
        total = d.sum()
    # Since sum_c (1 - d_c / total) = k - 1, the paper's formula is (total - d_c) / ((k-1) total).
    return (total - d) / ((k - 1) * total)


def reciprocal_weights(distances) -> np.ndarray:
    """The paper's reciprocal weights (§III-F): ``w_c = (1 / d_c) / sum_c' (1 / d_c')``.

    Strongly favours the nearest centre (the bias the paper discusses). A centre at distance 0
    takes all the weight (shared equally among all zero-distance centres), never NaN or inf.

    Args:
        distances: (k,) finite, non-negative distances from the current state to each centre.

    Returns:
        (k,) float64 weights, non-negative, summing to 1.

    Raises:
        ValueError: if ``distances`` is not a non-empty 1-D array of finite numbers >= 0.

    Example:
        >>> reciprocal_weights([1.0, 3.0]).tolist()
        [0.75, 0.25]
        >>> reciprocal_weights([1.0, 1.0, 2.0]).tolist()
        [0.4, 0.4, 0.2]
        >>> reciprocal_weights([0.0, 2.0, 0.0]).tolist()
        [0.5, 0.0, 0.5]
    """
    return _reciprocal_weights(_check_distances(distances))


def _reciprocal_weights(d: np.ndarray) -> np.ndarray:
    """:func:`reciprocal_weights` on distances already validated."""
    nearest = d.min()
    if nearest == 0.0:  # zero-distance centres share all the weight
        zero = d == 0.0
        return zero / zero.sum()
    closeness = nearest / d  # in (0, 1]: 1 / d_c scaled so that nothing overflows
    return closeness / closeness.sum()


def largest_remainder_shares(weights, total: int) -> np.ndarray:
    """Integer shares of ``total`` proportional to ``weights`` that sum exactly to ``total``.

    Each share is ``floor(w_c * total)``; the draws left over go, one each, to the largest
    fractional parts (ties to the lower index). The paper's code only floored, so its batches
    were often smaller than asked.

    Args:
        weights: (k,) non-negative weights with a positive sum (normalised here).
        total: the int to split (>= 0).

    Returns:
        (k,) int64 shares summing to ``total``.

    Example:
        >>> largest_remainder_shares([1, 1, 1], 64).tolist()
        [22, 21, 21]
        >>> largest_remainder_shares([0.5, 0.3, 0.2], 7).tolist()
        [4, 2, 1]
    """
    w = np.asarray(weights, dtype=np.float64)
    if w.ndim != 1 or w.size == 0 or not np.isfinite(w).all() or (w < 0).any() or w.sum() <= 0:
        raise ValueError(f"weights must be a non-empty 1-D array >= 0 with a positive sum, got {w}")
    if isinstance(total, (bool, np.bool_)) or not isinstance(total, (int, np.integer)) or total < 0:
        raise ValueError(f"total must be an int >= 0, got {total!r}")
    return _largest_remainder_shares(w / w.sum(), int(total))


def _largest_remainder_shares(weights: np.ndarray, total: int) -> np.ndarray:
    """:func:`largest_remainder_shares` for validated weights that sum to 1."""
    raw = weights * total
    shares = raw.astype(np.int64)  # floor, as raw >= 0
    left_over = int(total - shares.sum())
    if left_over > 0:
        order = np.argsort(-(raw - shares), kind="stable")
        shares[order[:left_over]] += 1
    return shares


# ----------------------------------------------------------------------------------------------
# Cluster memory (paper §III-E, §III-F)
# ----------------------------------------------------------------------------------------------

_WEIGHTINGS = ("uniform", "normalised", "reciprocal")
_DISTANCES_ON = ("transition", "state")


class ClusterMemory:
    """Online clustering into ``n_clusters`` small ring buffers (paper §III-E, Fig. 4).

    Each cluster holds at most ``capacity // n_clusters`` transitions (the memory's
    :attr:`capacity` is ``n_clusters`` times that). The first ``n_clusters`` transitions open one
    cluster each. Every later transition joins the cluster whose *centre* -- its oldest stored
    transition -- is nearest by Euclidean distance, measured over the whole flattened transition
    ``(s, a, r, s', terminated)`` (``distance_on="transition"``, as the paper and its code) or
    over the state alone (``distance_on="state"``). A full cluster evicts its oldest transition,
    and the next oldest becomes its centre, so clusters drift with the agent's experience.

    Sampling gives every non-empty cluster a share of the batch:

    * ``weighting="uniform"``: equal shares (§III-E: 64 / 4 clusters = 16 each);
    * ``"normalised"`` / ``"reciprocal"``: shares from :func:`normalised_weights` /
      :func:`reciprocal_weights` of the distances between the current ``state`` (required) and
      each centre's state (§III-F).

    The shares are rounded by :func:`largest_remainder_shares`, so a batch always has exactly
    ``batch_size`` transitions; within a cluster the draws are uniform with replacement.

    Args:
        capacity: the total memory size (an int >= n_clusters).
        state_dim: the number of state features ``d`` (an int >= 1).
        n_clusters: the number of clusters ``k``, an int in [1, capacity].
        weighting: ``"uniform"``, ``"normalised"`` or ``"reciprocal"``.
        distance_on: ``"transition"`` or ``"state"`` (what joining a cluster measures).
        seed: an int, a ``numpy.random.Generator`` or None.

    Example:
        >>> memory = ClusterMemory(capacity=8, state_dim=1, n_clusters=2, distance_on="state",
        ...                        weighting="reciprocal", seed=0)
        >>> for x in [0.0, 10.0, 1.0, 9.0, 0.5]:
        ...     memory.add([x], action=0, reward=0.0, next_state=[x], terminated=False)
        >>> memory.cluster_sizes.tolist(), memory.centres.ravel().tolist()
        ([3, 2], [0.0, 10.0])
        >>> batch = memory.sample(4, state=[0.0])  # the centre at distance 0 takes the batch
        >>> set(batch.states.ravel().tolist()) <= {0.0, 0.5, 1.0}
        True
        >>> memory.cluster_weights(state=[4.0]).round(3).tolist()  # 1/4 : 1/6
        [0.6, 0.4]
    """

    def __init__(
        self,
        capacity: int,
        state_dim: int,
        n_clusters: int,
        weighting: str = "uniform",
        distance_on: str = "transition",
        seed: SeedLike = None,
    ) -> None:
        capacity = _check_positive_int(capacity, "capacity")
        self.state_dim = _check_positive_int(state_dim, "state_dim")
        self.n_clusters = _check_positive_int(n_clusters, "n_clusters", upper=capacity)
        if weighting not in _WEIGHTINGS:
            raise ValueError(f"weighting must be one of {_WEIGHTINGS}, got {weighting!r}")
        if distance_on not in _DISTANCES_ON:
            raise ValueError(f"distance_on must be one of {_DISTANCES_ON}, got {distance_on!r}")
        self.weighting = weighting
        self.distance_on = distance_on
        self.cluster_capacity = capacity // self.n_clusters
        self.capacity = self.n_clusters * self.cluster_capacity
        self._rng = as_generator(seed)
        # Cluster c owns the slots c * cluster_capacity ... (c + 1) * cluster_capacity - 1.
        self._storage = _Storage(self.capacity, self.state_dim)
        self._sizes = np.zeros(self.n_clusters, dtype=np.int64)
        self._oldest = np.zeros(self.n_clusters, dtype=np.int64)  # position of each centre
        self._open = 0  # clusters opened so far; clusters 0 .. _open - 1 are non-empty
        # The flattened vector distances are measured on: (s, a, r, s', terminated) or s.
        width = 2 * self.state_dim + 3 if distance_on == "transition" else self.state_dim
        self._vectors = np.zeros((self.capacity, width), dtype=np.float64)  # one per slot
        self._centre_vectors = np.zeros((self.n_clusters, width), dtype=np.float64)  # cached

    def __len__(self) -> int:
        return int(self._sizes.sum())

    @property
    def cluster_sizes(self) -> np.ndarray:
        """(n_clusters,) int64: how many transitions each cluster holds (a copy)."""
        return self._sizes.copy()

    @property
    def centres(self) -> np.ndarray:
        """(n_clusters, d) float32: the state of each cluster's centre (its oldest transition).

        Rows of clusters not opened yet (fewer than ``n_clusters`` transitions added) are NaN,
        so a plot simply leaves them out.
        """
        centres = np.full((self.n_clusters, self.state_dim), np.nan, dtype=np.float32)
        opened = np.arange(self._open)
        centres[opened] = self._storage.states[self._centre_slots()]
        return centres

    def _centre_slots(self) -> np.ndarray:
        """(opened,) int64: the storage slot of every opened cluster's centre."""
        opened = np.arange(self._open)
        return opened * self.cluster_capacity + self._oldest[: self._open]

    def add(self, state, action, reward, next_state, terminated) -> None:
        """Store one transition in the cluster with the nearest centre (see class docstring).

        Raises:
            ValueError: on a wrong shape, a non-finite value or a bad action.
        """
        s, a, r, s_next, t = _check_transition(
            state, action, reward, next_state, terminated, self.state_dim
        )
        d = self.state_dim
        vector = np.empty(self._vectors.shape[1])  # what distances are measured on
        vector[:d] = s
        if self.distance_on == "transition":
            vector[d:] = (a, r, *s_next.tolist(), t)
        if self._open < self.n_clusters:  # the first transitions open one cluster each
            cluster = self._open
            self._open += 1
            self._centre_vectors[cluster] = vector
        else:  # distances to all k centres in one expression, then the nearest
            cluster = int(np.argmin(((self._centre_vectors - vector) ** 2).sum(axis=1)))
        size, m = int(self._sizes[cluster]), self.cluster_capacity
        if size < m:  # room left: append after the newest (no eviction yet, so oldest is 0)
            position = size
            self._sizes[cluster] = size + 1
        else:  # full: overwrite the oldest, and the next oldest becomes the centre
            position = int(self._oldest[cluster])
            self._oldest[cluster] = (position + 1) % m
        slot = cluster * m + position
        self._storage.write(slot, s, a, r, s_next, t)
        self._vectors[slot] = vector
        if size == m:  # the centre changed (for m == 1 it is the new transition itself)
            self._centre_vectors[cluster] = self._vectors[cluster * m + self._oldest[cluster]]

    def cluster_weights(self, state=None) -> np.ndarray:
        """(opened,) float64: the share of the batch each non-empty cluster gets.

        Args:
            state: (d,) the agent's current state; required unless ``weighting="uniform"``.

        Raises:
            ValueError: if the memory is empty, or ``state`` is missing, mis-shaped or
                non-finite for a distance weighting.
        """
        if self._open == 0:
            raise ValueError("cannot sample from an empty memory: add transitions first")
        if self.weighting == "uniform":
            return np.full(self._open, 1.0 / self._open)
        if state is None:
            raise ValueError(
                f"state (the current state, shape ({self.state_dim},)) is required for "
                f"weighting={self.weighting!r}"
            )
        current = state
        if not _is_state(current, self.state_dim):  # lists are converted, bad input raises
            current = _check_state(state, self.state_dim, "state")
        # Each cached centre vector starts with the centre's state (float64, exactly as stored).
        centre_states = self._centre_vectors[: self._open, : self.state_dim]
        distances = np.sqrt(((centre_states - current) ** 2).sum(axis=1))
        if self.weighting == "normalised":
            return _normalised_weights(distances)
        return _reciprocal_weights(distances)

    def sample(self, batch_size: int, state=None) -> Batch:
        """Draw exactly ``batch_size`` transitions, each cluster's share uniformly within it.

        Args:
            batch_size: an int >= 1 (draws are with replacement, so a share may exceed its
                cluster's size).
            state: (d,) the agent's current state; required for ``"normalised"`` and
                ``"reciprocal"`` weighting, ignored for ``"uniform"``.

        Returns:
            A :class:`Batch`, grouped by cluster (cluster 0's draws first).

        Raises:
            ValueError: if ``batch_size`` < 1, the memory is empty, or ``state`` is needed and
                missing or invalid.
        """
        batch_size = _check_sample_request(batch_size, self._open)
        shares = _largest_remainder_shares(self.cluster_weights(state), batch_size)
        clusters = np.repeat(np.arange(self._open), shares)
        # A cluster that is not full was never evicted, so it occupies positions 0 .. size-1;
        # a full one occupies them all: a uniform position below its size is a stored one.
        positions = (self._rng.random(batch_size) * self._sizes[clusters]).astype(np.int64)
        return self._storage.gather(clusters * self.cluster_capacity + positions)
