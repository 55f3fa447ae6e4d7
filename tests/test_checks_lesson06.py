"""The checks of lesson 06 accept the reference solutions and reject the typical wrong answers."""

from __future__ import annotations

import numpy as np
import pytest

from dqn_lessons.checks import CheckFailed, ExerciseNotDone, exercise, lesson06

# ----------------------------------------------------------------------------------------------
# Reference solutions (the same behaviour as notebooks/06_cluster_memory.ipynb)
# ----------------------------------------------------------------------------------------------


@exercise("06.1", "the transition as one vector")
def transition_vector(s, a, r, s_next, done, distance_on="transition"):
    s = np.asarray(s, dtype=float)
    if distance_on == "state":
        return s.copy()
    return np.concatenate([s, [a, r], np.asarray(s_next, dtype=float), [float(done)]])


@exercise("06.2", "the nearest centre")
def nearest_centre(x, centres):
    distances = np.sqrt(((np.asarray(centres) - np.asarray(x)) ** 2).sum(axis=1))
    return int(np.argmin(distances))


def make_cluster_stream(
    nearest=nearest_centre,
    size=lambda capacity, k: capacity // k,
    evict=lambda cluster: cluster.pop(0),
    open_first=True,
):
    """The reference 06.3, with the pieces a wrong answer changes made swappable."""

    @exercise("06.3", "online clustering with eviction")
    def cluster_stream(vectors, n_clusters, capacity):
        m = size(capacity, n_clusters)
        clusters = [[] for _ in range(n_clusters)]
        opened = 0
        for i, x in enumerate(vectors):
            if open_first and opened < n_clusters:
                clusters[opened].append(i)
                opened += 1
                continue
            if open_first:
                centres = np.array([vectors[cluster[0]] for cluster in clusters])
            else:  # the wrong answer: an empty cluster has a centre at the origin
                centres = np.array([vectors[c[0]] if c else np.zeros(len(x)) for c in clusters])
            c = nearest(x, centres)
            if len(clusters[c]) == m:
                evict(clusters[c])
            clusters[c].append(i)
        return clusters

    return cluster_stream


cluster_stream = make_cluster_stream()


# ----------------------------------------------------------------------------------------------
# The reference solutions pass; unfinished functions say so
# ----------------------------------------------------------------------------------------------


def test_reference_solutions_pass(capsys):
    lesson06.check_transition_vector(transition_vector)
    lesson06.check_nearest_centre(nearest_centre)
    lesson06.check_cluster_stream(cluster_stream)
    out = capsys.readouterr().out
    for number in ("06.1", "06.2", "06.3"):
        assert f"Exercise {number}" in out and "all" in out


@pytest.mark.parametrize(
    "check",
    [
        lesson06.check_transition_vector,
        lesson06.check_nearest_centre,
        lesson06.check_cluster_stream,
    ],
)
def test_unfinished_exercise_is_not_done(check):
    @exercise("06.x", "unfinished")
    def unfinished(*args, **kwargs):
        raise NotImplementedError()

    with pytest.raises(ExerciseNotDone, match="not done yet"):
        check(unfinished)


# ----------------------------------------------------------------------------------------------
# 06.1 wrong answers
# ----------------------------------------------------------------------------------------------


def _fails(check, function, *substrings):
    with pytest.raises(CheckFailed) as error:
        check(function)
    message = str(error.value)
    for substring in substrings:
        assert substring in message, message
    return message


def no_done(s, a, r, s_next, done, distance_on="transition"):
    return np.concatenate([np.asarray(s, float), [a, r], np.asarray(s_next, float)])


def done_ignored(s, a, r, s_next, done, distance_on="transition"):
    return np.concatenate([np.asarray(s, float), [a, r], np.asarray(s_next, float), [0.0]])


def paper_tuple_order(s, a, r, s_next, done, distance_on="transition"):  # (s, a, s', r, done)
    return np.concatenate([np.asarray(s, float), [a], np.asarray(s_next, float), [r, done]])


def reward_before_action(s, a, r, s_next, done, distance_on="transition"):
    return np.concatenate([np.asarray(s, float), [r, a], np.asarray(s_next, float), [done]])


def always_transition(s, a, r, s_next, done, distance_on="transition"):
    return transition_vector(s, a, r, s_next, done)


def state_by_default(s, a, r, s_next, done, distance_on="state"):
    return transition_vector(s, a, r, s_next, done, distance_on)


def the_state_itself(s, a, r, s_next, done, distance_on="transition"):
    if distance_on == "state":
        return np.asarray(s, dtype=float)  # no copy: the caller's array
    return transition_vector(s, a, r, s_next, done, distance_on)


VECTOR_MISTAKES = [
    (no_done, "CartPole step", "2 d + 3 entries"),
    (done_ignored, "terminal step", "done must be part of the vector"),
    (paper_tuple_order, "CartPole step", "not the order of the paper's tuple"),
    (reward_before_action, "CartPole step", "the action comes before the reward"),
    (always_transition, "distance_on='state'", "d entries: the state only"),
    (state_by_default, "left at its default", "the default of distance_on is 'transition'"),
    (the_state_itself, "not the state itself", "return a copy of the state"),
]


@pytest.mark.parametrize(
    "wrong, case, hint", VECTOR_MISTAKES, ids=lambda v: getattr(v, "__name__", "")
)
def test_transition_vector_rejects(wrong, case, hint):
    _fails(lesson06.check_transition_vector, exercise("06.1", "the vector")(wrong), case, hint)


def test_vector_that_raises_is_reported():
    def scalars_concatenated(s, a, r, s_next, done, distance_on="transition"):
        return np.concatenate([s, a, r, s_next, done])  # a, r, done are scalars: ValueError

    _fails(
        lesson06.check_transition_vector,
        scalars_concatenated,
        "your function raised",
        "ValueError",
        "of `scalars_concatenated`: return np.concatenate([s, a, r, s_next, done])",
    )


# ----------------------------------------------------------------------------------------------
# 06.2 wrong answers
# ----------------------------------------------------------------------------------------------


def last_of_equals(x, centres):
    best, best_distance = 0, np.inf
    for c, centre in enumerate(centres):
        distance = np.linalg.norm(x - centre)
        if distance <= best_distance:
            best, best_distance = c, distance
    return best


def manhattan(x, centres):
    return int(np.argmin(np.abs(centres - x).sum(axis=1)))


def farthest(x, centres):
    return int(np.argmax(np.linalg.norm(centres - x, axis=1)))


def distance_not_index(x, centres):
    return float(np.linalg.norm(centres - x, axis=1).min())


def first_feature(x, centres):
    return int(np.argmin(np.abs(centres[:, 0] - x[0])))


def summed_over_centres(x, centres):
    return int(np.argmin(((centres - x) ** 2).sum(axis=0)))


NEAREST_MISTAKES = [
    (last_of_equals, "a tie", "LOWEST index"),
    (manhattan, "Manhattan", "square the differences"),
    (farthest, "a tie", "FARTHEST centre"),
    (distance_not_index, "a single centre", "not its distance"),
    (first_feature, "every feature counts", "not only the first"),
    (summed_over_centres, "a single centre", "one distance per centre"),
]


@pytest.mark.parametrize(
    "wrong, case, hint", NEAREST_MISTAKES, ids=lambda v: getattr(v, "__name__", "")
)
def test_nearest_centre_rejects(wrong, case, hint):
    _fails(lesson06.check_nearest_centre, exercise("06.2", "nearest")(wrong), case, hint)


# ----------------------------------------------------------------------------------------------
# 06.3 wrong answers
# ----------------------------------------------------------------------------------------------


def test_reference_handles_every_case():
    # the learner's nearest_centre inside (its time: benchmarks/bench_views.py)
    lesson06.check_cluster_stream(cluster_stream)


def ties_to_the_last(x, centres):
    distances = np.linalg.norm(centres - x, axis=1)
    return int(np.flatnonzero(distances == distances.min())[-1])


def newest_first(vectors, n_clusters, capacity):
    return [cluster[::-1] for cluster in cluster_stream(vectors, n_clusters, capacity)]


def fixed_centres(vectors, n_clusters, capacity):
    m = capacity // n_clusters
    clusters = [[] for _ in range(n_clusters)]
    first = []  # the centres never move: the first transition of each cluster
    for i, x in enumerate(vectors):
        if len(first) < n_clusters:
            clusters[len(first)].append(i)
            first.append(i)
            continue
        c = nearest_centre(x, vectors[first])
        if len(clusters[c]) == m:
            clusters[c].pop(0)
        clusters[c].append(i)
    return clusters


def only_opened(vectors, n_clusters, capacity):
    return [c for c in cluster_stream(vectors, n_clusters, capacity) if c]


STREAM_MISTAKES = [
    (make_cluster_stream(evict=lambda c: c.pop()), "toy stream", "not the newest"),
    (make_cluster_stream(size=lambda capacity, k: 10**9), "toy stream", "must drop its oldest"),
    (
        make_cluster_stream(size=lambda capacity, k: round(capacity / k)),
        "capacity 8 and 3 clusters",
        "not round(capacity / n_clusters)",
    ),
    (make_cluster_stream(nearest=ties_to_the_last), "equals the first", "lowest index"),
    (make_cluster_stream(open_first=False), "toy stream", "not a centre at the origin"),
    (newest_first, "the centre (first, oldest element)", "keep each list oldest first"),
    (fixed_centres, "CartPole-like", "the centres move"),
    (only_opened, "fewer transitions than clusters", "also for clusters still empty"),
]


@pytest.mark.parametrize("wrong, case, hint", STREAM_MISTAKES)
def test_cluster_stream_rejects(wrong, case, hint):
    _fails(lesson06.check_cluster_stream, exercise("06.3", "stream")(wrong), case, hint)


@pytest.mark.parametrize(
    "catalogue", [VECTOR_MISTAKES, NEAREST_MISTAKES, STREAM_MISTAKES], ids=["06.1", "06.2", "06.3"]
)
def test_each_catalogued_mistake_has_its_own_hint(catalogue):
    hints = [hint for _, _, hint in catalogue]
    assert len(catalogue) >= 5 and len(set(hints)) == len(hints)


def test_a_cluster_with_other_members_names_one_not_all():
    def swapped_members(vectors, n_clusters, capacity):  # same sizes and centres, not members
        clusters = cluster_stream(vectors, n_clusters, capacity)
        clusters[0][-1], clusters[1][-1] = clusters[1][-1], clusters[0][-1]
        return clusters

    message = _fails(lesson06.check_cluster_stream, swapped_members, "other members")
    assert "it should hold the state" in message and "members differ" in message, message
