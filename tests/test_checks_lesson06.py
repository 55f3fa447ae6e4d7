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


def test_vector_without_done_is_rejected():
    def no_done(s, a, r, s_next, done, distance_on="transition"):
        return np.concatenate([np.asarray(s, float), [a, r], np.asarray(s_next, float)])

    _fails(lesson06.check_transition_vector, no_done, "CartPole step", "2 d + 3")


def test_vector_keeping_done_as_zero_is_rejected():
    def done_ignored(s, a, r, s_next, done, distance_on="transition"):
        return np.concatenate([np.asarray(s, float), [a, r], np.asarray(s_next, float), [0.0]])

    _fails(lesson06.check_transition_vector, done_ignored, "terminal step", "done as 1.0")


def test_vector_in_the_wrong_order_is_rejected():
    def paper_tuple_order(s, a, r, s_next, done, distance_on="transition"):  # (s, a, s', r, done)
        return np.concatenate([np.asarray(s, float), [a], np.asarray(s_next, float), [r, done]])

    _fails(lesson06.check_transition_vector, paper_tuple_order, "CartPole step", "order")


def test_vector_ignoring_distance_on_is_rejected():
    def always_transition(s, a, r, s_next, done, distance_on="transition"):
        return transition_vector(s, a, r, s_next, done)

    _fails(
        lesson06.check_transition_vector, always_transition, "distance_on='state'", "the state only"
    )


def test_vector_that_raises_is_reported():
    def scalars_concatenated(s, a, r, s_next, done, distance_on="transition"):
        return np.concatenate([s, a, r, s_next, done])  # a, r, done are scalars: ValueError

    _fails(
        lesson06.check_transition_vector, scalars_concatenated, "your function raised", "ValueError"
    )


# ----------------------------------------------------------------------------------------------
# 06.2 wrong answers
# ----------------------------------------------------------------------------------------------


def test_ties_to_the_last_index_are_rejected():
    def last_of_equals(x, centres):
        best, best_distance = 0, np.inf
        for c, centre in enumerate(centres):
            distance = np.linalg.norm(x - centre)
            if distance <= best_distance:
                best, best_distance = c, distance
        return best

    _fails(lesson06.check_nearest_centre, last_of_equals, "a tie", "LOWEST index")


def test_manhattan_distance_is_rejected():
    def manhattan(x, centres):
        return int(np.argmin(np.abs(centres - x).sum(axis=1)))

    _fails(lesson06.check_nearest_centre, manhattan, "Manhattan", "square the differences")


def test_farthest_centre_is_rejected():
    def farthest(x, centres):
        return int(np.argmax(np.linalg.norm(centres - x, axis=1)))

    _fails(lesson06.check_nearest_centre, farthest, "a tie", "expected 0, got 2")


def test_returning_the_distance_is_rejected():
    def distance_not_index(x, centres):
        return float(np.linalg.norm(centres - x, axis=1).min())

    _fails(lesson06.check_nearest_centre, distance_not_index, "expected an int index")


def test_first_feature_only_is_rejected():
    def first_feature(x, centres):
        return int(np.argmin(np.abs(centres[:, 0] - x[0])))

    _fails(lesson06.check_nearest_centre, first_feature, "every feature counts")


# ----------------------------------------------------------------------------------------------
# 06.3 wrong answers
# ----------------------------------------------------------------------------------------------


def test_reference_handles_every_case_quickly():
    # the learner's nearest_centre inside; the whole check runs in well under a second
    import time

    start = time.perf_counter()
    lesson06.check_cluster_stream(cluster_stream)
    assert time.perf_counter() - start < 2.0


def test_evicting_the_newest_is_rejected():
    _fails(
        lesson06.check_cluster_stream,
        make_cluster_stream(evict=lambda c: c.pop()),
        "toy stream",
        "drop the first one",
    )


def test_no_eviction_is_rejected():
    _fails(
        lesson06.check_cluster_stream,
        make_cluster_stream(size=lambda capacity, k: 10**9),
        "toy stream",
        "must drop its oldest",
    )


def test_rounded_cluster_size_is_rejected():
    wrong = make_cluster_stream(size=lambda capacity, k: round(capacity / k))
    _fails(
        lesson06.check_cluster_stream,
        wrong,
        "capacity 8 and 3 clusters",
        "capacity // n_clusters = 2",
        "not round",
    )


def test_ties_to_the_last_cluster_are_rejected():
    def last_of_equals(x, centres):
        distances = np.linalg.norm(centres - x, axis=1)
        return int(np.flatnonzero(distances == distances.min())[-1])

    wrong = make_cluster_stream(nearest=last_of_equals)
    _fails(lesson06.check_cluster_stream, wrong, "equals the first", "lowest index")


def test_empty_cluster_with_a_centre_at_the_origin_is_rejected():
    wrong = make_cluster_stream(open_first=False)
    _fails(lesson06.check_cluster_stream, wrong, "the lesson's toy stream")


def test_centre_that_is_the_newest_is_rejected():
    def newest_first(vectors, n_clusters, capacity):
        return [cluster[::-1] for cluster in cluster_stream(vectors, n_clusters, capacity)]

    _fails(lesson06.check_cluster_stream, newest_first, "the centre (first, oldest element)")


def test_fixed_centres_are_rejected():
    @exercise("06.3", "online clustering with eviction")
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

    _fails(lesson06.check_cluster_stream, fixed_centres, "CartPole-like")


def test_missing_empty_clusters_are_rejected():
    def only_opened(vectors, n_clusters, capacity):
        return [c for c in cluster_stream(vectors, n_clusters, capacity) if c]

    _fails(
        lesson06.check_cluster_stream,
        only_opened,
        "fewer transitions than clusters",
        "also for clusters still empty",
    )
