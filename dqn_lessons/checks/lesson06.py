"""Checks for lesson 06 (the cluster memory, paper §III-E, Fig. 4).

Three exercises build the paper's online clustering by hand:

* 06.1 :func:`check_transition_vector` -- the vector a distance is measured on: the whole
  flattened transition ``(s, a, r, s', done)``, or the state alone;
* 06.2 :func:`check_nearest_centre` -- the index of the nearest centre (Euclidean), ties to the
  lowest index, as :class:`~dqn_lessons.memory.ClusterMemory` decides them;
* 06.3 :func:`check_cluster_stream` -- a whole stream clustered with eviction, compared with
  :class:`~dqn_lessons.memory.ClusterMemory` (its ``cluster_sizes``, ``centres`` and which
  stored states each cluster holds, its ``labels``).

The expected answers come from the package wherever it has the algorithm: the nearest centre
and the clustering are run through a real ``ClusterMemory``. The vector of 06.1 is built inside
``ClusterMemory.add`` and has no public function, so its expected value is written out here, in
the same layout ``(s, a, r, s', done)``.
"""

from __future__ import annotations

import numpy as np

from dqn_lessons.checks import Checker, call
from dqn_lessons.memory import ClusterMemory

__all__ = ["check_transition_vector", "check_nearest_centre", "check_cluster_stream"]


# ----------------------------------------------------------------------------------------------
# Seeded test data
# ----------------------------------------------------------------------------------------------

_SCALES = np.array([0.5, 0.6, 0.05, 0.8])  # CartPole-like spreads: velocities widest


def _random_stream(rng: np.random.Generator, n: int, state_dim: int = 4) -> tuple:
    """``n`` CartPole-like transitions (float32 states, so they round-trip the memory exactly)."""
    scales = _SCALES[:state_dim] if state_dim <= 4 else np.ones(state_dim)
    states = (rng.normal(size=(n, state_dim)) * scales).astype(np.float32)
    next_states = (states + rng.normal(size=(n, state_dim)) * 0.1 * scales).astype(np.float32)
    actions = rng.integers(0, 2, size=n)
    terminated = rng.random(n) < 0.1
    rewards = np.where(terminated, 0.0, 1.0)
    return states, actions, rewards, next_states, terminated


def _vectors(stream: tuple, distance_on: str) -> np.ndarray:
    """(T, w) float64: each transition as ClusterMemory measures it."""
    states, actions, rewards, next_states, terminated = stream
    if distance_on == "state":
        return states.astype(np.float64)
    return np.column_stack(
        [
            states.astype(np.float64),
            actions,
            rewards,
            next_states.astype(np.float64),
            terminated,
        ]
    ).astype(np.float64)


def _package_memory(stream: tuple, n_clusters: int, capacity: int, distance_on: str):
    states, actions, rewards, next_states, terminated = stream
    memory = ClusterMemory(capacity, states.shape[1], n_clusters, distance_on=distance_on, seed=0)
    for i in range(len(actions)):
        memory.add(
            states[i], int(actions[i]), float(rewards[i]), next_states[i], bool(terminated[i])
        )
    return memory


def _describe_case(stream: tuple, n_clusters: int, capacity: int, distance_on: str) -> str:
    return (
        f"{len(stream[1])} transitions, n_clusters={n_clusters}, capacity={capacity}, "
        f"distance_on={distance_on!r}"
    )


# ----------------------------------------------------------------------------------------------
# 06.1 the vector a distance is measured on
# ----------------------------------------------------------------------------------------------


def check_transition_vector(transition_vector) -> None:
    """Check exercise 06.1: ``transition_vector(s, a, r, s_next, done, distance_on)``.

    The learner's function must return a 1-D float array: ``s``, then ``a``, ``r``, then ``s'``,
    then ``done`` as 0.0 / 1.0 (length ``2 d + 3``) for ``distance_on="transition"``, and a copy
    of ``s`` (length ``d``) for ``distance_on="state"`` -- the layout ``ClusterMemory.add``
    measures distances on.

    Cases: a CartPole transition, a terminal one with a non-zero reward (``done=True`` must
    become 1.0), a one-feature state, lists instead of arrays, ``distance_on="state"`` (a new
    array, not the caller's), and ``distance_on`` left at its default. A wrong vector gets the
    hint of the typical mistake it matches (done left out or 0, the paper's tuple order, the
    reward before the action).

    Raises:
        CheckFailed: naming the first case that differs, with a hint.
    """
    check = Checker("06.1", "the transition as one vector")
    s = np.array([0.02, -0.4, 0.03, 0.7])
    s_next = np.array([0.01, -0.6, 0.04, 1.0])
    cases = [
        ("CartPole step (s, a=1, r=1.0, s', done=False)", (s, 1, 1.0, s_next, False), "transition"),
        ("terminal step (done=True, a=0, r=-1.0)", (s, 0, -1.0, s_next, True), "transition"),
        ("one-feature state, given as lists", ([2.0], 1, 1.0, [2.5], False), "transition"),
        ("distance_on='state'", (s, 1, 1.0, s_next, True), "state"),
        ("distance_on left at its default (the whole transition)", (s, 0, 0.5, s_next, True), None),
    ]
    for label, (st, a, r, st2, done), distance_on in cases:
        st_, st2_ = np.asarray(st, float), np.asarray(st2, float)
        if distance_on == "state":
            expected = st_.copy()
        else:
            expected = np.concatenate([st_, [a, r], st2_, [float(done)]])
        keywords = {} if distance_on is None else {"distance_on": distance_on}
        given = np.array(st, dtype=float) if isinstance(st, np.ndarray) else st
        got = call(check, label, transition_vector, given, a, r, st2, done, **keywords)
        try:
            got_array = np.asarray(got, dtype=np.float64)
        except (TypeError, ValueError):
            check.fail(
                label,
                f"expected a 1-D array of numbers, got {got!r}",
                "return one flat numpy array of floats",
            )
        if got_array.shape != expected.shape:
            if distance_on is None and got_array.shape == st_.shape:
                hint = "the default of distance_on is 'transition': the whole (s, a, r, s', done)"
            else:
                hint = f"with distance_on={distance_on or 'transition'!r} the vector has " + (
                    "d entries: the state only"
                    if distance_on == "state"
                    else "2 d + 3 entries: s (d), a, r, s' (d), done"
                )
            check.fail(label, f"expected shape {expected.shape}, got shape {got_array.shape}", hint)
        wrong = [
            (
                np.concatenate([st_, [a, r], st2_, [0.0]]),
                "done must be part of the vector as 1.0 when the step is terminal, 0.0 otherwise",
            ),
            (
                np.concatenate([st_, [a], st2_, [r, float(done)]]),
                "the layout is ClusterMemory's, not the order of the paper's tuple: the reward "
                "comes right after the action, before the next state",
            ),
            (
                np.concatenate([st_, [r, a], st2_, [float(done)]]),
                "the action comes before the reward",
            ),
        ]
        hint = next(
            (h for value, h in wrong if _same(got_array, value) and not _same(value, expected)),
            "the layout is s, a, r, s', done (done as 1.0 or 0.0)",
        )
        check.case(label, got_array, expected, hint=hint)
        if distance_on == "state" and isinstance(given, np.ndarray):
            check.ok(
                f"{label}: a new array, not the state itself",
                not np.shares_memory(got_array, given),
                "the returned vector is the very array `s` that was passed in",
                "return a copy of the state: the caller may change `s` afterwards",
            )
    check.done()


def _same(got: np.ndarray, value: np.ndarray) -> bool:
    return got.shape == value.shape and bool(np.allclose(got, value))


# ----------------------------------------------------------------------------------------------
# 06.2 the nearest centre
# ----------------------------------------------------------------------------------------------


_TIE_HINT = (
    "equal distances go to the LOWEST index, as np.argmin (and ClusterMemory) decide: a loop "
    "that updates on `<=` picks the last one"
)
_MANHATTAN_HINT = (
    "the distance is Euclidean: square the differences (do not take their absolute values) "
    "-- here [1, 1] is sqrt(2) = 1.41 away, [1.5, 0] is 1.5"
)
_FIRST_FEATURE_HINT = "sum the squared differences over all the features, not only the first"


def _package_nearest(x: np.ndarray, centres: np.ndarray) -> int:
    """The cluster ClusterMemory puts ``x`` in, given centre vectors (via distance_on='state')."""
    k, width = centres.shape
    memory = ClusterMemory(capacity=2 * k, state_dim=width, n_clusters=k, distance_on="state")
    for centre in centres:  # the first k additions open one cluster each: these are the centres
        memory.add(centre, 0, 0.0, centre, False)
    memory.add(x, 0, 0.0, x, False)
    return int(np.flatnonzero(memory.cluster_sizes == 2)[0])


def check_nearest_centre(nearest_centre) -> None:
    """Check exercise 06.2: ``nearest_centre(x, centres) -> int``.

    ``x`` is one (w,) vector, ``centres`` a (k, w) array; the answer is the index of the centre
    at the smallest Euclidean distance. The expected index is the cluster a real
    ``ClusterMemory`` puts ``x`` in after its first k additions opened the clusters at
    ``centres``: its ``np.argmin`` gives a tie to the lowest index.

    Cases: seeded random vectors (k = 3 and 8), a single centre, a tie (cluster 0 must win), a
    case where the Manhattan distance and the Euclidean distance disagree, and one where the
    nearest centre is not the one with the nearest first feature. A wrong index gets the hint
    of the typical mistake that gives it (the farthest centre, the last of a tie, Manhattan, the
    first feature only, distances summed over the centres), when only one does.

    Raises:
        CheckFailed: naming the first case that differs, with a hint.
    """
    check = Checker("06.2", "the nearest centre")
    cases = [
        (
            "a single centre",
            np.array([3.0, 1.0]),
            np.array([[0.0, 0.0]]),
            "with one centre the answer is 0",
        ),
        (
            "a tie: x = [1, 1] is sqrt(2) from both centres [0, 0] and [2, 2]",
            np.array([1.0, 1.0]),
            np.array([[0.0, 0.0], [2.0, 2.0], [5.0, 5.0]]),
            _TIE_HINT,
        ),
        (
            "Euclidean, not Manhattan: x = [0, 0], centres [1.5, 0] and [1, 1]",
            np.array([0.0, 0.0]),
            np.array([[1.5, 0.0], [1.0, 1.0]]),
            _MANHATTAN_HINT,
        ),
        (
            "every feature counts: x = [0, 0, 0], centres [0.1, 5, 0] and [1, 0, 1]",
            np.zeros(3),
            np.array([[0.1, 5.0, 0.0], [1.0, 0.0, 1.0]]),
            _FIRST_FEATURE_HINT,
        ),
    ]
    rng = np.random.default_rng(6_2)
    for k in (3, 8):
        centres = rng.normal(size=(k, 11)).astype(np.float32).astype(np.float64)
        x = rng.normal(size=11).astype(np.float32).astype(np.float64)
        cases.append(
            (
                f"seeded random: {k} centres in 11 dimensions",
                x,
                centres,
                "the Euclidean distance: the square root of the sum of the squared "
                "differences over all entries",
            )
        )
    for label, x, centres, hint in cases:
        expected = _package_nearest(x, centres)
        got = call(check, label, nearest_centre, x.copy(), centres.copy())
        if isinstance(got, (bool, np.bool_)) or not isinstance(got, (int, np.integer)):
            check.fail(
                label,
                f"expected an int index, got {got!r}",
                "return the index (an int) of the nearest centre, not its distance",
            )
        if int(got) != expected:
            hint = _nearest_hint(int(got), expected, x, centres, hint)
        check.case(label, int(got), expected, hint=hint)
    check.done()


def _nearest_hint(got: int, expected: int, x, centres, hint: str) -> str:
    """The hint of the typical mistake whose answer ``got`` is, else the case's ``hint``."""
    differences = centres - x
    euclidean = np.sqrt((differences**2).sum(axis=1))
    ties = np.flatnonzero(np.isclose(euclidean, euclidean.min()))
    catalogue = [
        (int(np.argmin(np.abs(differences).sum(axis=1))), _MANHATTAN_HINT),
        (int(np.argmin(np.abs(differences[:, 0]))), _FIRST_FEATURE_HINT),
        (int(ties[-1]), _TIE_HINT),
        (
            int(np.argmin((differences**2).sum(axis=0))),
            "one distance per centre (k in all): sum each centre's squared differences over "
            "its features, not over the centres",
        ),
        (
            int(np.argmax(euclidean)),
            "that is the FARTHEST centre: the nearest has the smallest distance",
        ),
    ]
    matching = {h for answer, h in catalogue if got == answer != expected}
    if len(matching) > 1:  # the answer fits several mistakes: the case's own hint says which
        return hint
    for answer, wrong_hint in catalogue:
        if got == answer != expected:
            return wrong_hint
    return hint


# ----------------------------------------------------------------------------------------------
# 06.3 online clustering with eviction
# ----------------------------------------------------------------------------------------------


def _sorted_rows(rows: np.ndarray, width: int) -> np.ndarray:
    """The (n, width) rows in lexicographic order (a multiset that ignores storage order)."""
    rows = np.asarray(rows, dtype=np.float64).reshape(-1, width)
    return rows[np.lexsort(rows.T[::-1])] if len(rows) else rows


def _simulate(vectors: np.ndarray, n_clusters: int, capacity: int, mistake: str) -> list:
    """The clusters a typical wrong answer of 06.3 returns (``mistake`` names which)."""
    size = {"rounded": round(capacity / n_clusters), "no eviction": len(vectors) + 1}
    m = size.get(mistake, capacity // n_clusters)
    clusters: list[list[int]] = [[] for _ in range(n_clusters)]
    first: list[int] = []  # the first member each cluster ever had
    for i, x in enumerate(vectors):
        if mistake != "origin" and len(first) < n_clusters:
            clusters[len(first)].append(i)
            first.append(i)
            continue
        if mistake == "origin":
            centres = [vectors[c[0]] if c else np.zeros_like(x) for c in clusters]
        elif mistake == "fixed centres":
            centres = [vectors[f] for f in first]
        else:
            centres = [vectors[c[0]] for c in clusters]
        distances = np.sqrt(((np.asarray(centres) - x) ** 2).sum(axis=1))
        ties = np.flatnonzero(distances == distances.min())
        c = int(ties[-1] if mistake == "ties to the last" else ties[0])
        if len(clusters[c]) >= m:
            clusters[c].pop(-1 if mistake == "evict the newest" else 0)
        clusters[c].append(i)
    if mistake == "newest first":
        clusters = [cluster[::-1] for cluster in clusters]
    return clusters


_CLUSTER_MISTAKES = {
    "evict the newest": "a full cluster drops its OLDEST member (the first of its list), not "
    "the newest",
    "no eviction": "a full cluster must drop its oldest before taking the new one: no cluster "
    "holds more than capacity // n_clusters",
    "rounded": "size the clusters as ClusterMemory does, capacity // n_clusters (rounded down), "
    "not round(capacity / n_clusters) as the paper's code did",
    "ties to the last": "a tie goes to the lowest index, as np.argmin and ClusterMemory decide",
    "origin": "an empty cluster takes the next transition whatever the distances: it has no "
    "centre yet (not a centre at the origin), so the first n_clusters transitions open one "
    "cluster each",
    "fixed centres": "the centre is the oldest transition STILL in the cluster: after an "
    "eviction the next oldest becomes the centre, so the centres move",
    "newest first": "keep each list oldest first (its first index is the centre): append new "
    "indices at the end",
}


def _diagnose(got: list, vectors: np.ndarray, n_clusters: int, capacity: int) -> str:
    """The hint of the catalogued mistake whose clusters ``got`` equals, or ""."""
    right = _simulate(vectors, n_clusters, capacity, "")
    for mistake, hint in _CLUSTER_MISTAKES.items():
        wrong = _simulate(vectors, n_clusters, capacity, mistake)
        if got == wrong != right:
            return hint
    return ""


def _compare_clusters(
    check: Checker,
    label: str,
    got,
    stream: tuple,
    n_clusters: int,
    capacity: int,
    distance_on: str,
    hint: str,
) -> None:
    """Compare the learner's clusters (lists of stream indices) with a real ClusterMemory."""
    setting = f"[{_describe_case(stream, n_clusters, capacity, distance_on)}] "
    _compare(check, label, setting, got, stream, n_clusters, capacity, distance_on, hint)


def _compare(
    check: Checker,
    label: str,
    setting: str,
    got,
    stream: tuple,
    n_clusters: int,
    capacity: int,
    distance_on: str,
    hint: str,
) -> None:
    """:func:`_compare_clusters`; ``setting`` (the case's parameters) starts every failure."""
    states = stream[0]
    memory = _package_memory(stream, n_clusters, capacity, distance_on)
    m = memory.cluster_capacity
    try:
        clusters = [list(int(i) for i in cluster) for cluster in got]
    except TypeError:
        check.fail(
            label,
            setting + f"expected a list of {n_clusters} lists of stream indices, got {got!r}",
            "return `clusters`: one list per cluster, oldest index first",
        )
    diagnosed = _diagnose(clusters, _vectors(stream, distance_on), n_clusters, capacity)
    if diagnosed:  # a catalogued mistake: its own hint, whichever comparison shows it first
        hint = diagnosed
    if len(clusters) != n_clusters:
        check.fail(
            label,
            setting + f"expected {n_clusters} clusters (lists), got {len(clusters)}",
            "return one list per cluster, also for clusters still empty ([])",
        )
    if any(i < 0 or i >= len(states) for cluster in clusters for i in cluster):
        check.fail(
            label, setting + "an index is outside the stream", "store stream indices 0 .. T-1"
        )
    sizes = [len(cluster) for cluster in clusters]
    expected_sizes = memory.cluster_sizes.tolist()
    if sizes != expected_sizes:
        extra = ""
        if max(sizes) > m and max(sizes) <= -(-capacity // n_clusters):
            extra = (
                f"each cluster holds at most capacity // n_clusters = {m} transitions "
                "(ClusterMemory.cluster_capacity), not round(capacity / n_clusters). "
            )
        elif max(sizes) > m:
            extra = (
                f"a cluster holds {max(sizes)} > capacity // n_clusters = {m}: a full "
                "cluster must drop its oldest before taking the new one. "
            )
        check.fail(
            label,
            setting + f"cluster sizes: expected {expected_sizes} (ClusterMemory."
            f"cluster_sizes), got {sizes}",
            hint if diagnosed else extra + hint,
        )
    expected_centres = memory.centres
    for c, cluster in enumerate(clusters):
        if not cluster:
            continue
        got_centre = states[cluster[0]]
        if not np.array_equal(got_centre, expected_centres[c]):
            check.fail(
                label,
                setting + f"the centre (first, oldest element) of cluster {c}: expected the "
                f"state {np.round(expected_centres[c].astype(float), 4).tolist()} "
                f"(ClusterMemory.centres), got {np.round(got_centre.astype(float), 4).tolist()} "
                f"(stream index {cluster[0]})",
                hint
                if diagnosed
                else "keep each cluster oldest first: append the new index at the end, and on "
                "eviction drop the first one, so the next oldest becomes the centre. " + hint,
            )
    labels = memory.labels
    stored = memory.states
    for c, cluster in enumerate(clusters):
        width = states.shape[1]
        expected_rows = _sorted_rows(stored[labels == c], width)
        got_rows = _sorted_rows(states[cluster], width)
        if expected_rows.shape != got_rows.shape or not np.array_equal(expected_rows, got_rows):
            check.fail(
                label,
                setting + f"cluster {c} holds different transitions than ClusterMemory (same "
                f"size, but other members): {_member_difference(expected_rows, got_rows)}",
                hint
                if diagnosed
                else "a full cluster drops its OLDEST member (the first of its list), not the "
                "newest; " + hint,
            )
    check.passed.append(f"{label}: sizes {sizes}, centres and members as ClusterMemory")


def _member_difference(expected_rows: np.ndarray, got_rows: np.ndarray) -> str:
    """The first state ClusterMemory's cluster holds and the learner's lacks, and vice versa."""
    expected_set = {tuple(row) for row in expected_rows}
    got_set = {tuple(row) for row in got_rows}
    missing = [row for row in expected_rows if tuple(row) not in got_set]
    extra = [row for row in got_rows if tuple(row) not in expected_set]
    parts = []
    if missing:
        parts.append(f"it should hold the state {np.round(missing[0], 4).tolist()}")
    if extra:
        parts.append(f"yours holds {np.round(extra[0], 4).tolist()} instead")
    return ", ".join(parts) + f" ({len(missing)} of {len(expected_rows)} members differ)"


def check_cluster_stream(cluster_stream) -> None:
    """Check exercise 06.3: ``cluster_stream(vectors, n_clusters, capacity) -> clusters``.

    ``vectors`` is a (T, w) array of transitions in arrival order (as built by 06.1); the
    answer is a list of ``n_clusters`` lists of stream indices, each oldest first (its first
    element the centre), ``[]`` for a cluster not opened yet. Every case is replayed into a real
    ``ClusterMemory(capacity, d, n_clusters, distance_on=...)`` and compared: the cluster sizes
    (``cluster_sizes``), the centres' states (``centres``) and the states each cluster holds
    (``states`` grouped by ``labels``).

    Cases: the lesson's toy stream (eviction of a centre), seeded CartPole-like streams over
    the whole transition and over the state only, fewer transitions than clusters (clusters
    left empty), a second transition identical to the first (it must still open cluster 1), a
    tie (cluster 0 wins), clusters of one transition, one cluster (a ring buffer), and a
    capacity that ``n_clusters`` does not divide (each cluster holds ``capacity // n_clusters``).
    When the answer equals what a catalogued mistake returns (the newest evicted, no eviction,
    rounded sizes, ties to the last, empty clusters centred at the origin, centres that never
    move, lists newest first), the hint names that mistake.

    Raises:
        CheckFailed: naming the first case that differs, what ClusterMemory holds, what came
        back, and a hint.
    """
    check = Checker("06.3", "online clustering with eviction")
    rng = np.random.default_rng(6_3)

    def stream_of(rows):
        s, a, r, s2, t = zip(*rows, strict=True)
        return (
            np.array(s, np.float32).reshape(len(rows), -1),
            np.array(a),
            np.array(r, float),
            np.array(s2, np.float32).reshape(len(rows), -1),
            np.array(t, bool),
        )

    toy = stream_of(
        [
            (0.0, 0, 1.0, 0.1, 0),
            (2.0, 1, 1.0, 2.2, 0),
            (0.1, 0, 1.0, 0.2, 0),
            (2.2, 1, 0.0, 2.5, 1),
            (0.2, 1, 1.0, 0.1, 0),
            (0.1, 0, 1.0, 0.0, 0),
        ]
    )
    identical = stream_of(
        [(0.5, 0, 1.0, 0.5, 0), (0.5, 0, 1.0, 0.5, 0), (0.6, 0, 1.0, 0.6, 0), (3.0, 1, 1.0, 3.0, 0)]
    )
    # (1, ·, ·, 1, ·) is at squared distance 2 from both (0, ..., 0) and (2, ..., 2).
    tie = stream_of(
        [(0.0, 0, 0.0, 0.0, 0), (2.0, 0, 0.0, 2.0, 0), (1.0, 0, 0.0, 1.0, 0), (1.0, 0, 0.0, 1.0, 0)]
    )
    cases = [
        (
            "the lesson's toy stream",
            toy,
            2,
            4,
            "transition",
            "cluster 0 is full at step 4 and evicts its centre",
        ),
        (
            "seeded CartPole-like stream over the whole transition",
            _random_stream(rng, 60),
            3,
            12,
            "transition",
            "the distance is Euclidean over (s, a, r, s', done)",
        ),
        (
            "seeded CartPole-like stream, distance on the state only",
            _random_stream(rng, 60),
            4,
            20,
            "state",
            "the vectors are the states: nothing changes in the clustering itself",
        ),
        (
            "fewer transitions than clusters (clusters 2 and 3 stay empty)",
            _random_stream(rng, 2),
            4,
            8,
            "transition",
            "the first n_clusters transitions open clusters 0, 1, 2, ... in order; a cluster "
            "not opened yet is an empty list",
        ),
        (
            "the second transition equals the first (distance 0)",
            identical,
            2,
            4,
            "transition",
            "an empty cluster takes the next transition, whatever the distances: the first "
            "n_clusters transitions open one cluster each (an empty cluster has no centre, "
            "not a centre at 0); the later ties between the two equal centres go to the lowest "
            "index, cluster 0",
        ),
        (
            "a tie: the third transition is equally far from both centres",
            tie,
            2,
            6,
            "transition",
            "a tie goes to the lowest index, as np.argmin and ClusterMemory decide",
        ),
        (
            "clusters of one transition (capacity = n_clusters)",
            _random_stream(rng, 12),
            3,
            3,
            "transition",
            "with room for one, every join evicts: the centre is the newest",
        ),
        (
            "one cluster: a ring buffer",
            _random_stream(rng, 15),
            1,
            5,
            "transition",
            "with one cluster every transition joins cluster 0, which keeps the last 5",
        ),
        (
            "capacity 8 and 3 clusters: each holds 8 // 3 = 2",
            _random_stream(rng, 30),
            3,
            8,
            "transition",
            "size the clusters as ClusterMemory does: capacity // n_clusters (the paper's code "
            "used round(2000 / k))",
        ),
    ]
    for label, stream, n_clusters, capacity, distance_on, hint in cases:
        vectors = _vectors(stream, distance_on)
        got = call(check, label, cluster_stream, vectors.copy(), n_clusters, capacity)
        _compare_clusters(check, label, got, stream, n_clusters, capacity, distance_on, hint)
    check.done()
