"""Replay memories: where a DQN agent keeps its experiences and how it picks a training batch.

Every memory stores transitions ``(state, action, reward, next_state, terminated)`` in
preallocated numpy arrays (a ring buffer: when full, the newest transition overwrites the
oldest) and returns a :class:`Batch` of numpy arrays from ``sample``. They differ only in
*which* stored transitions a batch contains:

``ReplayMemory`` (lesson 03)
    Uniform sampling, as in the plain DQN of the paper (§III-A). Cheap, but when the memory
    fills with similar, low-diversity experiences (§III-A), rare states are almost never drawn.

``QuantileMemory`` (lesson 05)
    The paper's "quantiles sampling" (§III-D): the batch is split across the state features
    (64 / 4 features = 16 per feature); for each feature the memory is cut into that many bins
    and one transition is drawn from each bin, so every batch reaches both tails of every
    feature. The default ``binning="rank"`` uses equal-count bins over the *ranks* of the
    stored values, which never fails. ``binning="width"`` reproduces the paper's public code:
    equal-*width* bins, which come out empty on low-diversity memories (the failure the paper
    reports in §III-D); the empty bins are refilled uniformly and counted.
    ``binning="width_fallback"`` does what the code did then: a feature with an empty bin
    draws its whole share uniformly (config ``quant_width``).

``ClusterMemory`` (lessons 06-07)
    The paper's "clusters sampling" (§III-E, Fig. 4): ``n_clusters`` small ring buffers. The
    first transitions open one cluster each; every later transition joins the cluster whose
    *centre* -- its oldest stored transition -- is nearest by Euclidean distance. A full
    cluster drops its oldest transition and the next oldest becomes the centre. A batch takes an
    equal share from every cluster (``weighting="uniform"``) or shares weighted by how close each
    centre's state is to the agent's current state (§III-F): :func:`normalised_weights` or
    :func:`reciprocal_weights`.

``PrioritizedMemory`` (lesson 09)
    Proportional prioritized experience replay (Schaul et al., 2016), the baseline the paper
    discusses in its related work (§II-B): every transition has a priority ``p = |delta| + e``
    from its last TD error ``delta`` and is drawn with probability ``P(i) = p_i^alpha /
    sum_k p_k^alpha``, kept in a :class:`SumTree` so that drawing and updating cost
    O(log N). Importance-sampling weights undo the bias this puts into the gradient. Where
    the paper's memories spread a batch over the *state space* (coverage: rare states are
    drawn because they lie far from the common ones, whatever the network thinks of them),
    PER favours *surprise*: transitions the network currently predicts badly, wherever they
    lie. A rare state the network already fits well is seldom replayed, and, as the paper
    notes, a small memory may have evicted the rare valuable experiences before either
    criterion can pick them.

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
import operator
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from dqn_lessons import _cluster_kernel
from dqn_lessons.seeding import SeedLike, as_generator
from dqn_lessons.validation import check_choice, check_int, check_real, check_states

__all__ = [
    "Batch",
    "Memory",
    "feature_coverage",
    "memory_states",
    "ReplayMemory",
    "QuantileMemory",
    "ClusterMemory",
    "PrioritizedMemory",
    "SumTree",
    "normalised_weights",
    "reciprocal_weights",
    "largest_remainder_shares",
    "QUANTILE_BINNINGS",
    "DISTANCE_SCALINGS",
    "DISTANCES_ON",
    "MEMORIES",
    "WEIGHTINGS",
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
        weights: (B,) float32 importance-sampling weights (at most 1) from
            :class:`PrioritizedMemory`, by which each transition's loss is multiplied;
            None for the other memories.
    """

    states: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_states: np.ndarray
    terminated: np.ndarray
    indices: np.ndarray
    weights: np.ndarray | None = None


@runtime_checkable
class Memory(Protocol):
    """What every replay memory here is: the type of :func:`dqn_lessons.train.build_memory`'s
    result and of ``TrainResult.memory``.

    :class:`ReplayMemory`, :class:`QuantileMemory`, :class:`ClusterMemory` and
    :class:`PrioritizedMemory` all satisfy it (``isinstance(memory, Memory)`` checks the names);
    ``sample`` takes the agent's current ``state`` always; only the weighted cluster memories
    read it. ``learned(batch, td_errors)`` is told of every gradient step on a batch it gave:
    prioritized replay sets the batch's new priorities (:meth:`PrioritizedMemory.update_priorities`),
    the other memories ignore it (as Dopamine's replay buffers do), so no training loop
    needs to ask which memory it has.
    """

    capacity: int

    def __len__(self) -> int: ...

    @property
    def states(self) -> np.ndarray: ...

    def add(self, state, action, reward, next_state, terminated) -> None: ...

    def sample(self, batch_size: int, state=None) -> Batch: ...

    def learned(self, batch: Batch, td_errors) -> None: ...


# ----------------------------------------------------------------------------------------------
# Small shared helpers: validation and storage (composition, not inheritance).
# ----------------------------------------------------------------------------------------------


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
        self,
        slot: int,
        state: np.ndarray,
        action: int,
        reward: float,
        next_state: np.ndarray,
        terminated: float,
    ) -> None:
        self.states[slot] = state
        self.actions[slot] = action
        self.rewards[slot] = reward
        self.next_states[slot] = next_state
        self.terminated[slot] = terminated

    def gather(self, slots: np.ndarray) -> Batch:
        """One index per array: the transitions at ``slots`` ((B,) int64) as a Batch."""
        # ``take`` along axis 0 copies the same rows as ``states[slots]`` (also C-contiguous, also
        # raising on a slot out of range) for a fraction of fancy indexing's cost on 2-D arrays;
        # on 1-D arrays plain indexing is the cheaper of the two.
        return Batch(
            self.states.take(slots, 0),
            self.actions[slots],
            self.rewards[slots],
            self.next_states.take(slots, 0),
            self.terminated[slots],
            slots,
            None,
        )


def _check_sample_request(batch_size: object, stored: int, at_most_stored: bool = False) -> int:
    """Validate a batch size and that the memory holds something to sample.

    With ``at_most_stored`` (the uniform and prioritized ring buffers), a batch may not be
    larger than the number of ``stored`` transitions either.
    """
    # Every ``sample`` calls this: a plain valid int passes in Python alone, anything else gets
    # the full checks and their error messages.
    if (
        type(batch_size) is int
        and batch_size >= 1
        and stored
        and not (at_most_stored and batch_size > stored)
    ):
        return batch_size
    batch_size = check_int("batch_size", batch_size, 1)
    if stored == 0:
        raise ValueError("cannot sample from an empty memory: add transitions first")
    if at_most_stored and batch_size > stored:
        raise ValueError(
            f"batch_size must be in [1, {stored}]: {batch_size} is larger than the "
            f"memory holds ({stored} transitions)"
        )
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
        self.capacity = check_int("capacity", capacity, 1)
        self.state_dim = check_int("state_dim", state_dim, 1)
        self._rng = as_generator(seed)
        self._storage = _Storage(self.capacity, self.state_dim)
        self._next_slot = 0  # where the next transition goes
        self._size = 0

    def __len__(self) -> int:
        return self._size

    @property
    def states(self) -> np.ndarray:
        """(len, d) float32: the stored states s, in storage order (a copy)."""
        return self._storage.states[: self._size].copy()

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

    def learned(self, batch: Batch, td_errors) -> None:
        """A gradient step on ``batch``: ignored (the uniform memory uses no TD errors)."""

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
        batch_size = _check_sample_request(batch_size, self._size, at_most_stored=True)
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


MEMORIES = ("uniform", "quantile", "cluster", "prioritized")
"""The replay memories a config can ask for (``DQNConfig.memory``): :class:`ReplayMemory`,
:class:`QuantileMemory`, :class:`ClusterMemory`, :class:`PrioritizedMemory`
(:func:`dqn_lessons.train.build_memory` maps each name to its class)."""

QUANTILE_BINNINGS = ("rank", "width", "width_fallback")
"""How :class:`QuantileMemory` cuts a feature into bins: equal-count ranks (the course's),
equal width with empty bins refilled, or equal width with the paper's code's fall back."""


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
    batch) and :attr:`refills` (since creation).

    ``binning="width_fallback"`` is what the paper's code did with the same bins: when any
    interval of a feature is empty, ``pandas`` raised and the code's ``except`` drew all of that
    feature's ``nb`` transitions uniformly instead (distinct transitions, as
    ``random.sample``); a feature whose intervals are all non-empty gets one draw from each.
    Every draw of a feature that fell back counts in :attr:`last_refills`.

    The memory keeps, for every feature, its stored values in sorted order (with the slot of
    each), updated incrementally in :meth:`add` (a binary search and a shift of the values
    between the evicted and the new value's places), so sampling needs no sort.

    Args:
        capacity: the most transitions kept (an int >= 1); a ring buffer.
        state_dim: the number of state features ``d`` (an int >= 1).
        seed: an int, a ``numpy.random.Generator`` or None.
        binning: ``"rank"``, ``"width"`` or ``"width_fallback"`` (:data:`QUANTILE_BINNINGS`).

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
        check_choice("binning", binning, QUANTILE_BINNINGS)
        self.capacity = check_int("capacity", capacity, 1)
        self.state_dim = check_int("state_dim", state_dim, 1)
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
    def states(self) -> np.ndarray:
        """(len, d) float32: the stored states s, in storage order (a copy)."""
        return self._storage.states[: self._size].copy()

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

    def learned(self, batch: Batch, td_errors) -> None:
        """A gradient step on ``batch``: ignored (the quantile memory uses no TD errors)."""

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
        elif self.binning == "width":
            features, ranks = self._width_bin_draws(bins)
        else:
            features, ranks = self._width_bin_draws(bins, fall_back=True)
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

    def _width_bin_draws(
        self, bins: np.ndarray, fall_back: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """Equal-width bins per feature (like ``pandas.cut``); empty bins refilled uniformly.

        With ``fall_back``, a feature with any empty bin instead takes all its draws uniformly
        and without replacement (the paper's code); they are returned as ranks of that feature.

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
            if fall_back and (counts.size < nb or not filled.all()):  # constant: 1 of nb full
                # Any rank of a feature's sorted order is a stored slot, so distinct uniform
                # ranks are distinct uniform transitions.
                ranks = self._rng.choice(n, size=nb, replace=n < nb)
                features_out.append(np.full(nb, feature, dtype=np.int64))
                ranks_out.append(ranks.astype(np.int64))
                refills += nb
                continue
            u = self._rng.random(int(filled.sum()))
            ranks = starts[filled] + (u * counts[filled]).astype(np.int64)
            features_out.append(np.full(ranks.size, feature, dtype=np.int64))
            ranks_out.append(ranks)
            refills += nb - ranks.size
        features = np.concatenate(features_out)
        ranks = np.concatenate(ranks_out)
        if refills and not fall_back:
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
    return np.array(_normalised_weights(_check_distances(distances)))


def _normalised_weights(d: np.ndarray) -> list[float]:
    """:func:`normalised_weights` on validated (k,) float64 distances, as a list of k floats.

    A list, because :meth:`ClusterMemory.sample` turns the weights straight into shares on k
    numbers, where Python arithmetic costs less than numpy's per-call overhead.
    """
    k = d.size
    # np.add.reduce is what d.sum() calls: the same pairwise summation order
    total = float(np.add.reduce(d))
    if k == 1 or total == 0.0:
        return [1.0 / k] * k
    if not math.isfinite(total):  # huge distances: rescale so that the sum cannot overflow
        d = d / d.max()
        total = float(np.add.reduce(d))
    # Since sum_c (1 - d_c / total) = k - 1, the paper's formula is (total - d_c) / ((k-1) total).
    # Per entry one IEEE subtraction and one division, as numpy's (total - d) / denominator.
    denominator = (k - 1) * total
    return [(total - x) / denominator for x in d.tolist()]


def reciprocal_weights(distances) -> np.ndarray:
    """The reciprocal weights (§III-F) as the paper's code computes them:
    ``w_c = (1 / d_c) / sum_c' (1 / d_c')``.

    The text's formula divides ``1 / d_c`` by ``sum_c' d_c'`` instead, which does not sum to 1;
    the code normalises by the sum of the reciprocals, and so does the course.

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
    return np.array(_reciprocal_weights(_check_distances(distances)))


def _reciprocal_weights(d: np.ndarray) -> list[float]:
    """:func:`reciprocal_weights` on validated (k,) float64 distances, as a list of k floats."""
    values = d.tolist()
    nearest = min(values)  # the minimum is exact, whatever the order of comparisons
    if nearest == 0.0:  # zero-distance centres share all the weight
        share = 1.0 / values.count(0.0)  # what numpy's (d == 0) / (d == 0).sum() gives them
        return [share if x == 0.0 else 0.0 for x in values]
    closeness = nearest / d  # in (0, 1]: 1 / d_c scaled so that nothing overflows
    # The sum stays numpy's (pairwise order); the k divisions are the same in Python.
    total = float(np.add.reduce(closeness))
    return [c / total for c in closeness.tolist()]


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
    total = check_int("total", total, 0)
    return np.array(_largest_remainder_shares((w / w.sum()).tolist(), total), dtype=np.int64)


def _largest_remainder_shares(weights: list[float], total: int) -> list[int]:
    """:func:`largest_remainder_shares` for validated weights that sum to 1, on lists.

    Python on k numbers, each step exactly what a numpy version computes: ``w * total`` is
    one IEEE product, ``int`` truncates like ``astype(np.int64)`` (the floor, as it is >= 0),
    ``r - s`` is the same subtraction, and ``sorted`` is stable like
    ``np.argsort(kind="stable")``, so ties go to the lower index.
    """
    raw = [w * total for w in weights]
    shares = list(map(int, raw))
    left_over = total - sum(shares)
    if left_over > 0:
        remainders = list(map(operator.sub, raw, shares))
        # Largest first; ``reverse=True`` keeps equal keys in index order (the sort stays
        # stable), exactly as an ascending stable argsort of the negated remainders.
        for c in sorted(range(len(raw)), key=remainders.__getitem__, reverse=True)[:left_over]:
            shares[c] += 1
    return shares


# ----------------------------------------------------------------------------------------------
# Cluster memory (paper §III-E, §III-F)
# ----------------------------------------------------------------------------------------------

WEIGHTINGS = ("uniform", "normalised", "reciprocal")
"""How a :class:`ClusterMemory` shares a batch among its clusters (``weighting``)."""
DISTANCES_ON = ("transition", "state")
"""What a :class:`ClusterMemory` measures a new transition's distance on (``distance_on``)."""
DISTANCE_SCALINGS = ("none", "standardised")
"""Raw or standardised features for a :class:`ClusterMemory`'s distances (``distance_scaling``)."""

_KERNEL_WEIGHTINGS = {
    "uniform": _cluster_kernel.UNIFORM,
    "normalised": _cluster_kernel.NORMALISED,
    "reciprocal": _cluster_kernel.RECIPROCAL,
}
_FLOAT32_MAX = float(np.finfo(np.float32).max)
_NO_STATE = np.zeros(0)  # what the kernel gets for a uniform weighting, which reads no state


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
    :meth:`sample` spells these steps out in numpy; with numba installed it runs them as one
    compiled function instead (``dqn_lessons._cluster_kernel``), which gives the same batches
    bit for bit, about three times faster; :meth:`add` finds the nearest centre the same way.

    Raw Euclidean distances let the features with the largest spread decide (on CartPole the
    velocities). ``distance_scaling="standardised"`` divides every feature by its running
    standard deviation before measuring -- the simplest form of the paper's suggestion to
    rescale the dimensions -- so that multiplying a feature by a constant changes nothing. The
    statistics (Welford's online algorithm, float64, O(width) per ``add``) cover *every* vector
    distances are measured on that was ever added -- the flattened transition or the state,
    per ``distance_on`` -- evicted ones included: a running estimate of the feature spread of
    the agent's experience, not of the current contents. Each ``add`` first updates them with
    the new vector, then measures its distances ``sqrt(sum(((centre - vector) / scale) ** 2))``
    with ``scale`` the population standard deviation (ddof=0) of each feature, or 1.0 where
    that is 0 (after one add, or a constant feature) -- never a division by zero. The distance
    weightings use the same scale on the state features (a state feature constant so far is
    thus measured from the current state in its raw units). See :attr:`feature_mean` and
    :attr:`feature_scale`. The default, ``"none"``, measures raw distances, as the paper does.

    Args:
        capacity: the total memory size (an int >= n_clusters).
        state_dim: the number of state features ``d`` (an int >= 1).
        n_clusters: the number of clusters ``k``, an int in [1, capacity].
        weighting: ``"uniform"``, ``"normalised"`` or ``"reciprocal"``.
        distance_on: ``"transition"`` or ``"state"`` (what joining a cluster measures).
        seed: an int, a ``numpy.random.Generator`` or None.
        distance_scaling: ``"none"`` (raw Euclidean distances, the paper) or
            ``"standardised"`` (each feature divided by its running standard deviation).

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

        Feature 0 in thousandths: raw distances follow it, standardised ones do not care.

        >>> def sizes(scaling, unit):
        ...     memory = ClusterMemory(capacity=4, state_dim=2, n_clusters=2,
        ...                            distance_on="state", distance_scaling=scaling)
        ...     for x, y in [(0.0, 0.0), (1.0, 1.0), (0.4, 1.0)]:
        ...         memory.add([x * unit, y], 0, 0.0, [x * unit, y], False)
        ...     return memory.cluster_sizes.tolist()
        >>> sizes("none", 1.0), sizes("none", 1000.0)  # (0.4, 1) joins (1, 1), then (0, 0)
        ([1, 2], [2, 1])
        >>> sizes("standardised", 1.0), sizes("standardised", 1000.0)
        ([1, 2], [1, 2])
    """

    def __init__(
        self,
        capacity: int,
        state_dim: int,
        n_clusters: int,
        weighting: str = "uniform",
        distance_on: str = "transition",
        seed: SeedLike = None,
        distance_scaling: str = "none",
    ) -> None:
        capacity = check_int("capacity", capacity, 1)
        self.state_dim = check_int("state_dim", state_dim, 1)
        self.n_clusters = check_int("n_clusters", n_clusters, 1, capacity)
        check_choice("weighting", weighting, WEIGHTINGS)
        check_choice("distance_on", distance_on, DISTANCES_ON)
        check_choice("distance_scaling", distance_scaling, DISTANCE_SCALINGS)
        self.weighting = weighting
        self.distance_on = distance_on
        self.distance_scaling = distance_scaling
        self.cluster_capacity = capacity // self.n_clusters
        # dqn_lessons._cluster_kernel sums at most 128 numbers (clusters, or a vector's features)
        width = 2 * self.state_dim + 3 if distance_on == "transition" else self.state_dim
        self._fits_kernel = max(self.n_clusters, width) <= _cluster_kernel.MAX_ITEMS
        self.capacity = self.n_clusters * self.cluster_capacity
        self._rng = as_generator(seed)
        # Cluster c owns the slots c * cluster_capacity ... (c + 1) * cluster_capacity - 1.
        self._storage = _Storage(self.capacity, self.state_dim)
        # Row 0: each cluster's size (``_sizes``, a view); row 1: its first slot. One array, so
        # that sample repeats both for every draw in a single np.repeat.
        self._sizes_and_starts = np.zeros((2, self.n_clusters), dtype=np.int64)
        self._sizes_and_starts[1] = np.arange(self.n_clusters) * self.cluster_capacity
        self._oldest = np.zeros(self.n_clusters, dtype=np.int64)  # position of each centre
        self._open = 0  # clusters opened so far; clusters 0 .. _open - 1 are non-empty
        # The flattened vector distances are measured on: (s, a, r, s', terminated) or s (width).
        self._vectors = np.zeros((self.capacity, width), dtype=np.float64)  # one per slot
        self._centre_vectors = np.zeros((self.n_clusters, width), dtype=np.float64)  # cached
        # Running statistics of every vector added (Welford), kept for "standardised" only.
        self._count = 0
        self._mean = np.zeros(width, dtype=np.float64)
        self._m2 = np.zeros(width, dtype=np.float64)  # sum of squared deviations from the mean
        self._scale = np.ones(width, dtype=np.float64)  # what distances divide by
        self._make_views()

    def _make_views(self) -> None:
        """Views into the arrays above, renewed only when a cluster opens, so that sampling
        does not slice them every time: the sizes, the opened clusters' centre states (the
        first state_dim entries of their vectors), and their sizes and starts."""
        self._sizes = self._sizes_and_starts[0]
        self._open_centre_states = self._centre_vectors[: self._open, : self.state_dim]
        self._open_sizes_and_starts = self._sizes_and_starts[:, : self._open]

    def __getstate__(self) -> dict:
        # A pickled or deep-copied view comes back as an independent array, which add would
        # no longer update: leave the views out and make them anew in __setstate__.
        state = self.__dict__.copy()
        for view in ("_sizes", "_open_centre_states", "_open_sizes_and_starts"):
            del state[view]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._make_views()

    def __len__(self) -> int:
        return int(self._sizes.sum())

    @property
    def stored_slots(self) -> np.ndarray:
        """(len,) int64: the storage slots in use, cluster by cluster (cluster 0's first)."""
        m = self.cluster_capacity
        return np.concatenate([c * m + np.arange(n) for c, n in enumerate(self._sizes.tolist())])

    @property
    def states(self) -> np.ndarray:
        """(len, d) float32: the stored states s, cluster by cluster (a copy)."""
        return self._storage.states[self.stored_slots]

    @property
    def labels(self) -> np.ndarray:
        """(len,) int64: the cluster of each stored transition, in the order of ``states``."""
        return np.repeat(np.arange(self.n_clusters), self._sizes)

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

    @property
    def feature_mean(self) -> np.ndarray:
        """(width,) float64: the running mean of every vector distances were measured on.

        ``width`` is ``2 * state_dim + 3`` for ``distance_on="transition"`` (the features of
        ``(s, a, r, s', terminated)``) and ``state_dim`` for ``"state"``. With
        ``distance_scaling="none"`` no statistics are kept and this is all zeros: together with
        :attr:`feature_scale` (all ones) it describes the identity, the raw features. A copy.
        """
        return self._mean.copy()

    @property
    def feature_scale(self) -> np.ndarray:
        """(width,) float64: what each feature is divided by before distances are measured.

        With ``distance_scaling="standardised"``, the population standard deviation (ddof=0)
        of each feature over every vector added so far, or 1.0 where that is 0 (nothing or one
        vector added, a constant feature) or not finite (values so huge that their squares
        overflow float64). With ``"none"``, all ones. The first ``state_dim`` entries scale the
        distances of the ``"normalised"`` and ``"reciprocal"`` weightings. A copy.
        """
        return self._scale.copy()

    def _update_feature_stats(self, vector: np.ndarray) -> None:
        """Welford's online update of the mean and spread with one more ``vector``."""
        self._count += 1
        delta = vector - self._mean
        self._mean += delta / self._count
        self._m2 += delta * (vector - self._mean)
        std = np.sqrt(self._m2 / self._count)
        # NaN compares False: a non-finite spread falls back to 1.0 as well as a zero one.
        self._scale = np.where((std > 0.0) & (std < math.inf), std, 1.0)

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
        standardised = self.distance_scaling == "standardised"
        if standardised:  # the new vector counts in the scale it is measured with
            self._update_feature_stats(vector)
        if self._open < self.n_clusters:  # the first transitions open one cluster each
            cluster = self._open
            self._open += 1
            self._centre_vectors[cluster] = vector
            self._make_views()
        elif self._fits_kernel and (nearest := _cluster_kernel.compiled_nearest_centre()):
            # the same as the numpy lines below, in one compiled call
            cluster = nearest(self._centre_vectors, vector, self._scale, standardised)
        elif not standardised:  # distances to all k centres in one expression, then the nearest
            cluster = int(np.argmin(((self._centre_vectors - vector) ** 2).sum(axis=1)))
        else:  # the same on standardised features
            scaled = (self._centre_vectors - vector) / self._scale
            cluster = int(np.argmin((scaled**2).sum(axis=1)))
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
        return np.array(self._weights(state))

    def _weights(self, state) -> list[float]:
        """:meth:`cluster_weights` as a list of floats, which :meth:`sample` uses directly."""
        if self._open == 0:
            raise ValueError("cannot sample from an empty memory: add transitions first")
        if self.weighting == "uniform":
            return [1.0 / self._open] * self._open
        current = self._checked_state(state)
        # Each cached centre vector starts with the centre's state (float64, exactly as stored).
        # ``x ** 2`` is np.square and ``x.sum(axis=1)`` is np.add.reduce: calling them directly
        # skips a little dispatch and computes the very same numbers.
        if self.distance_scaling == "none":
            difference = self._open_centre_states - current
        else:  # the state part of the scale the vectors are standardised with
            difference = (self._open_centre_states - current) / self._scale[: self.state_dim]
        squared = np.add.reduce(np.square(difference, out=difference), 1)  # axis 1
        distances = np.sqrt(squared, out=squared)
        if self.weighting == "normalised":
            return _normalised_weights(distances)
        return _reciprocal_weights(distances)

    def _checked_state(self, state) -> np.ndarray:
        """``state`` as a finite (d,) float array (lists are converted), else a ValueError."""
        if state is None:
            raise ValueError(
                f"state (the current state, shape ({self.state_dim},)) is required for "
                f"weighting={self.weighting!r}"
            )
        if not _is_state(state, self.state_dim):
            return _check_state(state, self.state_dim, "state")
        # A float64 state beyond float32's range (the memory's) could overflow a distance.
        if state.dtype != np.float32 and not (np.abs(state) <= _FLOAT32_MAX).all():
            raise ValueError(
                f"state must hold numbers of magnitude at most {_FLOAT32_MAX:.6g} (float32's "
                f"range, in which the memory stores states), got {state}"
            )
        return state

    def learned(self, batch: Batch, td_errors) -> None:
        """A gradient step on ``batch``: ignored (the cluster memory uses no TD errors)."""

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
                missing, invalid or beyond float32's range.
        """
        batch_size = _check_sample_request(batch_size, self._open)
        kernel = _cluster_kernel.compiled() if self._fits_kernel else None
        if kernel is not None:  # the same numbers as the lines below, in one compiled call
            uniform = self.weighting == "uniform"
            current = _NO_STATE if uniform else self._checked_state(state)
            if current.dtype == np.float32 or current.dtype == np.float64:
                draws = self._rng.random(batch_size)
                slots = kernel(
                    self._open_centre_states,
                    np.asarray(current, dtype=np.float64),  # (float32 -> float64)
                    self._scale,
                    self.distance_scaling == "standardised",
                    _KERNEL_WEIGHTINGS[self.weighting],
                    self._open_sizes_and_starts,
                    draws,
                )
                if slots.size:
                    return self._storage.gather(slots)
                # The kernel leaves a batch to numpy where a sum of distances is not finite,
                # which states in float32's range cannot cause; if it did, numpy would decide.
                shares = _largest_remainder_shares(self._weights(current), batch_size)
                return self._storage.gather(self._slots(shares, draws))
        shares = _largest_remainder_shares(self._weights(state), batch_size)
        return self._storage.gather(self._slots(shares, self._rng.random(batch_size)))

    def _slots(self, shares: list[int], draws: np.ndarray) -> np.ndarray:
        """(B,) int64: a uniform stored slot of each draw's cluster, ``shares[c]`` for cluster c.

        ``draws`` are B uniform numbers in [0, 1), consumed in place.
        """
        # Each draw's cluster's size and first slot: shares[c] copies of cluster c's column.
        per_draw = np.repeat(self._open_sizes_and_starts, shares, axis=1)
        sizes, starts = per_draw[0], per_draw[1]  # (indexing rows is cheaper than unpacking)
        # A cluster that is not full was never evicted, so it occupies positions 0 .. size-1;
        # a full one occupies them all: a uniform position below its size is a stored one.
        draws *= sizes  # in place: the same products as draws * sizes
        slots = draws.astype(np.int64)  # the floor, as draws >= 0
        slots += starts
        return slots


# ----------------------------------------------------------------------------------------------
# Prioritized experience replay (Schaul et al., 2016; the paper's related work, §II-B)
# ----------------------------------------------------------------------------------------------


class SumTree:
    """A binary tree over preallocated arrays in which every node holds the sum of its leaves.

    The ``capacity`` values sit in the leaves of a complete binary tree of ``leaves`` leaves
    (the next power of two), stored heap-style in one float64 array of ``2 * leaves`` nodes:
    node 1 is the root, node ``n`` has children ``2n`` and ``2n + 1``, and value ``i`` is node
    ``leaves + i`` (node 0 is unused; leaves past ``capacity`` stay 0). Changing a value
    recomputes the sums on its path to the root, O(log N); so does finding the value whose
    cumulative range ``[v_0 + ... + v_{i-1}, v_0 + ... + v_i)`` contains a prefix sum, by
    walking down from the root: go left if the prefix sum is below the left child's sum, else
    subtract that sum and go right.

    In numpy every level of the walk costs a few calls over the whole batch, so at the paper's
    memory of 2000 a plain ``np.cumsum`` over all values plus ``np.searchsorted`` (O(N), but
    two calls) is as fast; the tree wins from about 10 000 values on, and by far at 100 000
    (``benchmarks/bench_memory.py`` measures both).

    Args:
        capacity: the number of values (an int >= 1).

    Example:
        >>> tree = SumTree(4)
        >>> tree.update_many([0, 1, 2, 3], [1.0, 0.0, 2.0, 1.0])  # cumulative: 1, 1, 3, 4
        >>> tree.total
        4.0
        >>> tree.find([0.0, 0.99, 1.0, 2.5, 3.0]).tolist()  # value 1 is 0: its range is empty
        [0, 0, 2, 2, 3]
        >>> tree.update(1, 5.0)
        >>> tree.total, tree.values.tolist()
        (9.0, [1.0, 5.0, 2.0, 1.0])
    """

    def __init__(self, capacity: int) -> None:
        self.capacity = check_int("capacity", capacity, 1)
        self.leaves = 1 << (self.capacity - 1).bit_length()  # the next power of two
        self.depth = self.leaves.bit_length() - 1  # levels below the root: leaves = 2**depth
        self._nodes = np.zeros(2 * self.leaves, dtype=np.float64)
        # Views, not copies: the children of node n are nodes 2n and 2n + 1, so
        # _left_sums[n] and _right_sums[n] are the sums of node n's left and right subtrees.
        self._left_sums = self._nodes[0::2]
        self._right_sums = self._nodes[1::2]

    @property
    def total(self) -> float:
        """The sum of all values (the root)."""
        return float(self._nodes[1])

    @property
    def values(self) -> np.ndarray:
        """(capacity,) float64: the values, a copy."""
        return self._nodes[self.leaves : self.leaves + self.capacity].copy()

    def update(self, index: int, value: float) -> None:
        """Set value ``index`` to ``value`` (finite, >= 0) and recompute the sums above it.

        A scalar loop over the ``depth`` levels: it runs on every ``add``, where a few numpy
        scalar operations cost less than building index arrays.
        """
        if not 0 <= index < self.capacity:
            raise ValueError(f"index must be in [0, {self.capacity - 1}], got {index}")
        if not value >= 0.0 or not math.isfinite(value):
            raise ValueError(f"value must be a finite number >= 0, got {value!r}")
        nodes = self._nodes
        node = self.leaves + int(index)
        nodes[node] = value
        node //= 2
        while node >= 1:  # each parent = left child + right child, up to the root
            nodes[node] = nodes[2 * node] + nodes[2 * node + 1]
            node //= 2

    def update_many(self, indices, values) -> None:
        """Set several values at once; for a repeated index the last write wins.

        The leaves are written first, then the parents of every changed leaf are recomputed
        one level at a time, each level from the finished level below it, so the cost is
        O(B log N) in ``depth`` numpy operations over arrays of B nodes. (Leaves that share
        a parent make it appear several times in a level; it gets the same sum each time.)

        Args:
            indices: (B,) ints in [0, capacity).
            values: (B,) finite floats >= 0.

        Raises:
            ValueError: on mismatched shapes, an index out of range or a bad value.
        """
        indices = np.asarray(indices)
        values = np.asarray(values, dtype=np.float64)
        if indices.ndim != 1 or indices.dtype.kind not in "iu":
            raise ValueError(f"indices must be a 1-D array of ints, got {indices!r}")
        if values.shape != indices.shape:
            raise ValueError(
                f"values must have the shape of indices {indices.shape}, got {values.shape}"
            )
        if indices.size == 0:
            return
        if indices.min() < 0 or indices.max() >= self.capacity:
            raise ValueError(f"indices must be in [0, {self.capacity - 1}], got {indices}")
        if not (np.isfinite(values).all() and (values >= 0).all()):
            raise ValueError(f"values must be finite numbers >= 0, got {values}")
        self._update_many(indices, values)

    def _update_many(self, indices: np.ndarray, values: np.ndarray) -> None:
        """:meth:`update_many` on validated, non-empty (B,) int and float64 arrays."""
        # Last write wins: the first occurrence of each index in the reversed order.
        unique, first_in_reversed = np.unique(indices[::-1], return_index=True)
        nodes = self.leaves + unique
        self._nodes[nodes] = values[::-1][first_in_reversed]
        for _ in range(self.depth):  # level by level, from the leaves' parents to the root
            nodes >>= 1  # the parents (n // 2)
            self._nodes[nodes] = self._left_sums[nodes] + self._right_sums[nodes]

    def get(self, indices: np.ndarray) -> np.ndarray:
        """(B,) float64: the values at ``indices`` ((B,) ints in [0, capacity), unchecked)."""
        return self._nodes[self.leaves + indices]

    def find(self, prefix_sums) -> np.ndarray:
        """For each prefix sum, the index whose cumulative range contains it.

        All queries walk down the tree together, one level per step, in a handful of numpy
        operations over the B queries per level. A query never ends on a zero value while the
        total is positive: float rounding (a prefix sum at or just past the end of a subtree's
        range, or past the total) can make the walk end on an empty leaf just after the range;
        such a query is moved to the nearest non-zero value before it.

        Args:
            prefix_sums: (B,) finite floats >= 0, normally in [0, total).

        Returns:
            (B,) int64 indices in [0, capacity): for prefix sums below the total the same as
            ``np.searchsorted(np.cumsum(values), prefix_sums, side="right")`` (up to float
            rounding), at or past the total the last non-zero value.

        Raises:
            ValueError: if ``prefix_sums`` is not 1-D, or has a negative or non-finite entry.
        """
        remaining = np.asarray(prefix_sums, dtype=np.float64)
        if remaining.ndim != 1 or not (np.isfinite(remaining).all() and (remaining >= 0).all()):
            raise ValueError(
                f"prefix_sums must be a 1-D array of finite numbers >= 0, got {prefix_sums!r}"
            )
        return self._find(remaining.copy())

    def _find(self, remaining: np.ndarray) -> np.ndarray:
        """:meth:`find` on validated (B,) float64 prefix sums, which it overwrites."""
        node = np.ones(remaining.size, dtype=np.int64)  # every query starts at the root
        for _ in range(self.depth):
            left_sum = self._left_sums[node]
            go_right = remaining >= left_sum  # past the left subtree's range: skip it
            np.subtract(remaining, left_sum, out=remaining, where=go_right)
            node += node  # the left child 2n ...
            node += go_right  # ... or the right child 2n + 1
        landed_on_zero = self._nodes[node] == 0.0
        if landed_on_zero.any() and self._nodes[1] > 0.0:  # rare: rounding (see above)
            non_zero = np.flatnonzero(self._nodes[self.leaves :])
            before = np.searchsorted(non_zero, node[landed_on_zero] - self.leaves) - 1
            node[landed_on_zero] = self.leaves + non_zero[np.maximum(before, 0)]
        return node - self.leaves


class PrioritizedMemory:
    """Proportional prioritized experience replay over a ring buffer (Schaul et al., 2016).

    The paper's related work (§II-B): transition ``i`` has a priority ``p_i = |delta_i| + e``
    from its latest TD error ``delta_i`` and is drawn with probability
    ``P(i) = p_i^alpha / sum_k p_k^alpha`` (``alpha = 0`` is uniform replay). The memory keeps
    ``p_i^alpha`` in a :class:`SumTree` -- in this class "priority" means that stored value --
    so sampling and updating cost O(log N) per transition instead of O(N).

    * :meth:`add` writes the ring buffer like :class:`ReplayMemory`; a new transition gets
      the largest priority given so far (1.0 before any update), which makes it likely (not
      certain: sampling stays random) to be replayed soon, before its TD error is known.
    * :meth:`sample` is stratified: ``[0, total)`` is cut into ``batch_size`` equal segments
      and one prefix sum is drawn uniformly in each, then looked up in the tree. The batch's
      ``weights`` are the importance-sampling weights ``w_i = (N P(i))^-beta`` divided by the
      batch's largest one (so they are at most 1, and exactly 1 for the least likely
      transition drawn), which correct the bias of non-uniform replay: multiply each
      transition's loss by its weight. ``beta`` grows linearly to 1 over ``beta_steps`` calls
      of ``sample`` (full correction at the end of training); ``beta_steps=0`` keeps it fixed.
    * :meth:`update_priorities` sets ``(|delta| + epsilon)^alpha`` for the sampled slots after
      the learning step has computed their TD errors. (A slot overwritten by :meth:`add`
      between ``sample`` and ``update_priorities`` gets the old transition's priority.)

    Args:
        capacity: the most transitions kept (an int >= 1); a ring buffer.
        state_dim: the number of state features ``d`` (an int >= 1).
        alpha: how strongly priorities skew sampling, a number >= 0 (0: uniform).
        beta: the initial importance-sampling exponent, in [0, 1].
        beta_steps: the number of ``sample`` calls over which beta rises linearly to 1, an
            int >= 0 (0: beta stays constant).
        epsilon: the small ``e`` > 0 added to ``|delta|``, so no transition becomes unreachable.
        seed: an int, a ``numpy.random.Generator`` or None; all sampling draws from it.

    Example:
        >>> memory = PrioritizedMemory(capacity=4, state_dim=1, alpha=1.0, seed=0)
        >>> for x in range(4):
        ...     memory.add([x], action=0, reward=float(x), next_state=[x], terminated=False)
        >>> memory.priorities.tolist()  # new transitions get the largest priority: 1.0 so far
        [1.0, 1.0, 1.0, 1.0]
        >>> memory.update_priorities([0, 1, 2, 3], td_errors=[0.0, 0.5, -0.5, 3.0])
        >>> memory.priorities.round(3).tolist()  # (|delta| + epsilon)^alpha
        [0.0, 0.5, 0.5, 3.0]
        >>> batch = memory.sample(4)  # one draw in each quarter of the total 4.0
        >>> batch.indices.tolist()  # slot 3 holds [1, 4): the last three quarters
        [2, 3, 3, 3]
        >>> batch.weights.astype(float).round(3).tolist()  # (0.5 / 3.0)^beta, beta = 0.4
        [1.0, 0.488, 0.488, 0.488]
        >>> memory.add([4.0], action=1, reward=4.0, next_state=[4.0], terminated=True)
        >>> memory.priorities.round(3).tolist()  # slot 0 overwritten, with the max priority
        [3.0, 0.5, 0.5, 3.0]
    """

    def __init__(
        self,
        capacity: int,
        state_dim: int,
        alpha: float = 0.6,
        beta: float = 0.4,
        beta_steps: int = 0,
        epsilon: float = 1e-6,
        seed: SeedLike = None,
    ) -> None:
        self.capacity = check_int("capacity", capacity, 1)
        self.state_dim = check_int("state_dim", state_dim, 1)
        self.alpha = check_real("alpha", alpha, 0.0)
        self.initial_beta = check_real("beta", beta, 0.0, 1.0)
        self.beta_steps = check_int("beta_steps", beta_steps, 0)
        self.epsilon = check_real("epsilon", epsilon, 0.0, low_open=True)
        self._rng = as_generator(seed)
        self._storage = _Storage(self.capacity, self.state_dim)
        self._tree = SumTree(self.capacity)
        self._next_slot = 0
        self._size = 0
        self._samples_drawn = 0  # calls of sample so far, for the beta schedule
        self.max_priority = 1.0  # the largest priority given so far: a new transition's

    def __len__(self) -> int:
        return self._size

    @property
    def states(self) -> np.ndarray:
        """(len, d) float32: the stored states s, in storage order (a copy)."""
        return self._storage.states[: self._size].copy()

    @property
    def beta(self) -> float:
        """The importance-sampling exponent the next :meth:`sample` uses (1.0 once annealed)."""
        if self.beta_steps == 0:
            return self.initial_beta
        if self._samples_drawn >= self.beta_steps:
            return 1.0
        fraction = self._samples_drawn / self.beta_steps
        return self.initial_beta + fraction * (1.0 - self.initial_beta)

    @property
    def priorities(self) -> np.ndarray:
        """(len,) float64: the stored ``p_i^alpha`` of slots 0 .. len - 1 (a copy)."""
        return self._tree.values[: self._size]

    def add(self, state, action, reward, next_state, terminated) -> None:
        """Store one transition with the largest priority so far (see :meth:`ReplayMemory.add`).

        Raises:
            ValueError: on a wrong shape, a non-finite value or a bad action.
        """
        transition = _check_transition(
            state, action, reward, next_state, terminated, self.state_dim
        )
        slot = self._next_slot
        self._storage.write(slot, *transition)
        self._tree.update(slot, self.max_priority)  # also replaces an evicted one's priority
        self._next_slot = (slot + 1) % self.capacity
        self._size = min(self._size + 1, self.capacity)

    def sample(self, batch_size: int, state=None) -> Batch:
        """Draw ``batch_size`` transitions with probability ``P(i)``, one per segment.

        Args:
            batch_size: an int in [1, len(memory)].
            state: ignored (priorities do not depend on the current state).

        Returns:
            A :class:`Batch` whose ``indices`` ((B,) int64) are the storage slots to pass to
            :meth:`update_priorities`, and whose ``weights`` ((B,) float32, in (0, 1], the
            largest exactly 1) are the normalised importance-sampling weights at this call's
            :attr:`beta`.

        Raises:
            ValueError: if ``batch_size`` < 1 or larger than the memory holds.
        """
        batch_size = _check_sample_request(batch_size, self._size, at_most_stored=True)
        total = self._tree.total
        # Stratified: segment j is [j, j + 1) * total / B; one uniform prefix sum in each.
        prefix_sums = (np.arange(batch_size) + self._rng.random(batch_size)) * (total / batch_size)
        # The tree never returns an empty leaf while the total is positive; clamping to the
        # stored slots is a second guard, against rounding in the prefix sums.
        slots = np.minimum(self._tree._find(prefix_sums), self._size - 1)
        beta = self.beta
        self._samples_drawn += 1
        # w_i / max_j w_j = (N P_i)^-beta / (N P_min)^-beta = (p_min / p_i)^beta: N and the
        # total cancel, and nothing overflows however small the probabilities are.
        priorities = self._tree.get(slots)
        weights = (priorities.min() / priorities) ** beta
        batch = self._storage.gather(slots)
        return batch._replace(weights=weights.astype(np.float32))

    def learned(self, batch: Batch, td_errors) -> None:
        """Told of a gradient step on ``batch``: its transitions' new TD errors become their
        priorities (:meth:`update_priorities` of ``batch.indices``)."""
        self.update_priorities(batch.indices, td_errors)

    def update_priorities(self, indices, td_errors) -> None:
        """Set the priorities of ``indices`` to ``(|td_error| + epsilon)^alpha``.

        Args:
            indices: (B,) ints, storage slots in [0, len(memory)) -- a batch's ``indices``.
                A slot repeated in ``indices`` keeps the last of its TD errors.
            td_errors: (B,) finite floats, the TD errors ``delta`` of those transitions.

        Raises:
            ValueError: naming ``indices`` or ``td_errors`` on a wrong shape, a length
                mismatch, a slot outside the stored ones, a non-finite TD error, or a
                priority that overflows or underflows float64.
        """
        slots = np.asarray(indices)
        if slots.ndim != 1 or not (slots.dtype.kind in "iu" or slots.size == 0):
            raise ValueError(
                f"indices must be a 1-D array of ints (storage slots), got {indices!r}"
            )
        if slots.size and (slots.min() < 0 or slots.max() >= self._size):
            raise ValueError(f"indices must be stored slots in [0, {self._size - 1}], got {slots}")
        try:
            errors = np.asarray(td_errors, dtype=np.float64)
        except (TypeError, ValueError) as error:
            raise ValueError("td_errors must be a 1-D array of finite numbers") from error
        if errors.shape != slots.shape:
            raise ValueError(
                f"td_errors must have the shape of indices {slots.shape}, got {errors.shape}"
            )
        if not np.isfinite(errors).all():
            raise ValueError(f"td_errors must be finite (no NaN or inf), got {errors}")
        if slots.size == 0:
            return
        with np.errstate(over="ignore", under="ignore"):  # checked just below
            priorities = (np.abs(errors) + self.epsilon) ** self.alpha
        if not (np.isfinite(priorities).all() and (priorities > 0).all()):
            raise ValueError(
                f"td_errors give priorities (|delta| + {self.epsilon})^{self.alpha} that "
                f"overflow or underflow float64: {errors}"
            )
        self._tree._update_many(slots.astype(np.int64), priorities)
        self.max_priority = max(self.max_priority, float(priorities.max()))


# ----------------------------------------------------------------------------------------------
# What a memory holds, against what the agent saw (lessons 03 and 09; the multi-agent runs)
# ----------------------------------------------------------------------------------------------


def memory_states(memory) -> np.ndarray:
    """The states ``s`` stored in a replay memory right now, one row per transition.

    Every memory of this module has a ``states`` property; this checks the argument and
    returns it. Order is storage order, not time order.

    Args:
        memory: a :class:`Memory`.

    Returns:
        ``(len(memory), d)`` float32, a copy.

    >>> memory = ReplayMemory(capacity=2, state_dim=1, seed=0)
    >>> for x in [1.0, 2.0, 3.0]:
    ...     memory.add([x], action=0, reward=1.0, next_state=[x], terminated=False)
    >>> sorted(memory_states(memory).ravel().tolist())
    [2.0, 3.0]
    """
    if not isinstance(getattr(type(memory), "states", None), property):
        raise ValueError(f"memory must be a dqn_lessons memory, got {type(memory).__name__}")
    return np.asarray(memory.states, dtype=np.float32)


def feature_coverage(memory_states, visited_states) -> np.ndarray:
    """Per feature, the share of the visited range that the memory's range spans.

    ``(max(memory) - min(memory)) / (max(visited) - min(visited))`` for each feature: 1 means
    the memory still holds the extremes the agent has seen, a small number means it has
    forgotten them (a feature that never varied counts as fully covered).

    Args:
        memory_states: ``(M, d)`` states stored in the memory.
        visited_states: ``(N, d)`` every state visited during the run.

    Returns:
        ``(d,)`` float64 in [0, 1] (if the memory's states were visited).

    >>> feature_coverage([[0.0, 5.0], [1.0, 5.0]], [[-1.0, 5.0], [3.0, 5.0]]).tolist()
    [0.25, 1.0]
    """
    memory = check_states("memory_states", memory_states)
    visited = check_states("visited_states", visited_states)
    if memory.shape[1] != visited.shape[1]:
        raise ValueError(
            f"memory_states and visited_states must have the same number of features, got "
            f"{memory.shape[1]} and {visited.shape[1]}"
        )
    visited_range = np.ptp(visited, axis=0)
    memory_range = np.ptp(memory, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        coverage = np.where(visited_range > 0, memory_range / visited_range, 1.0)
    return coverage
