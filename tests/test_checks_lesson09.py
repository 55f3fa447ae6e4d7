"""Lesson 09's checks accept the reference solutions and reject the typical wrong answers."""

from __future__ import annotations

import numpy as np
import pytest

from dqn_lessons.checks import CheckFailed, ExerciseNotDone, exercise
from dqn_lessons.checks import lesson09 as checks

# --------------------------------------------------------------------------- 09.1


def descend(nodes, u):
    """The reference solution, as in the notebook."""
    leaves = len(nodes) // 2
    node = 1
    while node < leaves:
        left = nodes[2 * node]
        if u < left:
            node = 2 * node
        else:
            u -= left
            node = 2 * node + 1
    return node - leaves


def left_on_equal(nodes, u):
    leaves = len(nodes) // 2
    node = 1
    while node < leaves:
        left = nodes[2 * node]
        if u <= left:
            node = 2 * node
        else:
            u -= left
            node = 2 * node + 1
    return node - leaves


def no_subtraction(nodes, u):
    leaves = len(nodes) // 2
    node = 1
    while node < leaves:
        node = 2 * node if u < nodes[2 * node] else 2 * node + 1
    return node - leaves


def returns_node(nodes, u):
    return descend(nodes, u) + len(nodes) // 2


def one_level_short(nodes, u):
    leaves = len(nodes) // 2
    node = 1
    while 2 * node < leaves:
        left = nodes[2 * node]
        if u < left:
            node = 2 * node
        else:
            u -= left
            node = 2 * node + 1
    return node - leaves // 2


def right_child_compared(nodes, u):
    leaves = len(nodes) // 2
    node = 1
    while node < leaves:
        if u < nodes[2 * node + 1]:
            node = 2 * node
        else:
            u -= nodes[2 * node + 1]
            node = 2 * node + 1
    return node - leaves


def subtracts_both_ways(nodes, u):
    leaves = len(nodes) // 2
    node = 1
    while node < leaves:
        left = nodes[2 * node]
        if u < left:
            u -= left
            node = 2 * node
        else:
            u -= left
            node = 2 * node + 1
    return node - leaves


def test_reference_descend_passes(capsys):
    checks.check_descend(descend)
    assert "all" in capsys.readouterr().out


DESCEND_MISTAKES = [
    (left_on_equal, "u = 1.0", "go RIGHT"),
    (no_subtraction, "u = 2.999", "subtract the left subtree's sum"),
    (returns_node, "u = 0.0", "not the node number"),
    (one_level_short, "values [1.0, 0.0, 2.0, 1.0]", "one level above the leaves"),
    (right_child_compared, "values [1.0, 0.0, 2.0, 1.0]", "not the right child's"),
    (subtracts_both_ways, "values [1.0, 0.0, 2.0, 1.0]", "only when you go right"),
]


@pytest.mark.parametrize(("wrong", "case", "hint"), DESCEND_MISTAKES)
def test_wrong_descents_are_rejected(wrong, case, hint):
    with pytest.raises(CheckFailed) as failure:
        checks.check_descend(wrong)
    message = str(failure.value)
    assert case in message and hint in message, message


# --------------------------------------------------------------------------- 09.2


def stratified_sample(nodes, batch_size, rng):
    """The reference solution, as in the notebook."""
    total = nodes[1]
    u = (np.arange(batch_size) + rng.random(batch_size)) * total / batch_size
    return np.array([descend(nodes, uj) for uj in u])


def per_segment_uniform(nodes, batch_size, rng):
    """Also right: rng.uniform per segment draws the same numbers in the same order."""
    segment = nodes[1] / batch_size
    return np.array(
        [descend(nodes, rng.uniform(j * segment, (j + 1) * segment)) for j in range(batch_size)]
    )


def not_stratified(nodes, batch_size, rng):
    u = rng.random(batch_size) * nodes[1]
    return np.array([descend(nodes, uj) for uj in u])


def segments_shifted(nodes, batch_size, rng):
    u = (np.arange(1, batch_size + 1) - rng.random(batch_size)) * nodes[1] / batch_size
    return np.array([descend(nodes, uj) for uj in u])


def with_wrong_descent(nodes, batch_size, rng):
    u = (np.arange(batch_size) + rng.random(batch_size)) * nodes[1] / batch_size
    return np.array([left_on_equal(nodes, uj) for uj in u])


def one_shared_uniform(nodes, batch_size, rng):
    u = (np.arange(batch_size) + rng.random()) * nodes[1] / batch_size
    rng.random(batch_size - 1)  # the same number of draws: only the sharing is wrong
    return np.array([descend(nodes, uj) for uj in u])


def segment_starts(nodes, batch_size, rng):
    rng.random(batch_size)
    return np.array([descend(nodes, j * nodes[1] / batch_size) for j in range(batch_size)])


def root_from_node_0(nodes, batch_size, rng):
    u = (np.arange(batch_size) + rng.random(batch_size)) * nodes[0] / batch_size
    return np.array([descend(nodes, uj) for uj in u])


def test_reference_stratified_sample_passes():
    checks.check_stratified_sample(stratified_sample)


def test_per_segment_uniform_passes():
    checks.check_stratified_sample(per_segment_uniform)


SAMPLE_MISTAKES = [
    (not_stratified, "every uniform = 0.25", "one prefix sum per SEGMENT"),
    (segments_shifted, "every uniform = 0.25", "not subtracted from j + 1"),
    (with_wrong_descent, "every uniform = 0.0", "check exercise 09.1"),
    (one_shared_uniform, "default_rng(1)", "its OWN uniform"),
    (segment_starts, "every uniform = 0.999999", "a random offset inside its segment"),
    (root_from_node_0, "every uniform = 0.25", "node 0 of the heap array is unused"),
]


@pytest.mark.parametrize(("wrong", "case", "hint"), SAMPLE_MISTAKES)
def test_wrong_samples_are_rejected(wrong, case, hint):
    with pytest.raises(CheckFailed) as failure:
        checks.check_stratified_sample(wrong)
    message = str(failure.value)
    assert case in message and hint in message, message


# --------------------------------------------------------------------------- 09.3


def is_weights(priorities, indices, alpha, beta):
    """The reference solution, as in the notebook."""
    scaled = np.asarray(priorities, dtype=float) ** alpha
    probabilities = scaled / scaled.sum()
    w = (len(priorities) * probabilities[indices]) ** -beta
    return w / w.max()


def not_normalised(priorities, indices, alpha, beta):
    scaled = np.asarray(priorities, dtype=float) ** alpha
    return (len(priorities) * scaled[indices] / scaled.sum()) ** -beta


def memory_max(priorities, indices, alpha, beta):
    scaled = np.asarray(priorities, dtype=float) ** alpha
    w = (len(priorities) * scaled / scaled.sum()) ** -beta
    return w[indices] / w.max()


def alpha_forgotten(priorities, indices, alpha, beta):
    return is_weights(priorities, indices, 1.0, beta)


def plus_beta(priorities, indices, alpha, beta):
    return is_weights(priorities, indices, alpha, -beta)


def by_sum(priorities, indices, alpha, beta):
    w = not_normalised(priorities, indices, alpha, beta)
    return w / w.sum()


def every_stored_weight(priorities, indices, alpha, beta):
    scaled = np.asarray(priorities, dtype=float) ** alpha
    w = (len(priorities) * scaled / scaled.sum()) ** -beta
    return w / w.max()  # the weights of the memory, not of the batch


def beta_forgotten(priorities, indices, alpha, beta):
    return is_weights(priorities, indices, alpha, 1.0)


def test_reference_is_weights_pass():
    checks.check_is_weights(is_weights)


WEIGHT_MISTAKES = [
    (not_normalised, "alpha 0.6, beta 0.4", "largest weight of the BATCH"),
    (memory_max, "slot 0, the least likely, not drawn", "not in the whole memory"),
    (alpha_forgotten, "alpha 0.6, beta 0.4", "raised to alpha"),
    (plus_beta, "alpha 0.6, beta 0.4", "the exponent is −β"),
    (by_sum, "alpha 0.6, beta 0.4", "not by the sum"),
    (every_stored_weight, "alpha 0.6, beta 0.4", "one weight per sampled index"),
    (beta_forgotten, "alpha 0.6, beta 0.4", "how much of the correction"),
]


@pytest.mark.parametrize(("wrong", "case", "hint"), WEIGHT_MISTAKES)
def test_wrong_weights_are_rejected(wrong, case, hint):
    with pytest.raises(CheckFailed) as failure:
        checks.check_is_weights(wrong)
    message = str(failure.value)
    assert case in message and hint in message, message


@pytest.mark.parametrize(
    ("catalogue", "check"),
    [
        (DESCEND_MISTAKES, checks.check_descend),
        (SAMPLE_MISTAKES, checks.check_stratified_sample),
        (WEIGHT_MISTAKES, checks.check_is_weights),
    ],
    ids=["09.1", "09.2", "09.3"],
)
def test_each_catalogued_mistake_has_its_own_hint(catalogue, check):
    hints = [hint for _, _, hint in catalogue]
    assert len(catalogue) >= 5 and len(set(hints)) == len(hints)
    for wrong, _, hint in catalogue:
        with pytest.raises(CheckFailed) as failure:
            check(wrong)
        message = str(failure.value)
        assert hint in message, (wrong.__name__, message)
        assert not [h for h in hints if h != hint and h in message], (wrong.__name__, message)


def test_an_error_in_the_learners_code_shows_their_line():
    def broken_descend(nodes, u):
        return int(nodes[len(nodes)])  # an index past the end

    def broken_sample(nodes, batch_size, rng):
        return np.array([descend(nodes, u) for u in rng.random(batch_size) * nodes[1]]).reshape(3)

    def broken_weights(priorities, indices, alpha, beta):
        return priorities[indices] ** alpha @ np.ones(3)

    for check, function, line in (
        (checks.check_descend, broken_descend, "nodes[len(nodes)]"),
        (checks.check_stratified_sample, broken_sample, ".reshape(3)"),
        (checks.check_is_weights, broken_weights, "@ np.ones(3)"),
    ):
        with pytest.raises(CheckFailed) as failure:
            check(function)
        assert "your function raised" in str(failure.value), str(failure.value)
        assert line in str(failure.value), str(failure.value)


def test_constant_factors_cancel_in_the_weights():
    """Why "P(i) over the batch's priorities" or "N = the batch size" are not mistakes: the
    division by the batch maximum cancels any factor common to the batch."""

    def batch_normalised(priorities, indices, alpha, beta):
        scaled = np.asarray(priorities, dtype=float)[indices] ** alpha
        w = (len(indices) * scaled / scaled.sum()) ** -beta
        return w / w.max()

    checks.check_is_weights(batch_normalised)


def test_the_package_divides_by_the_batch_maximum():
    """What the lesson says about PrioritizedMemory: weights are normalised over the batch."""
    from dqn_lessons.memory import PrioritizedMemory

    memory = PrioritizedMemory(capacity=6, state_dim=1, alpha=0.6, beta=0.4, seed=0)
    for x in range(6):
        memory.add([float(x)], 0, 0.0, [float(x)], False)
    td = np.array([0.01, 0.5, -1.0, 3.0, 0.2, -2.0])
    memory.update_priorities(np.arange(6), td)
    batch = memory.sample(4)
    assert 0 not in batch.indices and batch.weights.max() == 1.0
    p = np.abs(td) + memory.epsilon
    np.testing.assert_allclose(batch.weights, is_weights(p, batch.indices, 0.6, 0.4), rtol=1e-5)
    assert not np.allclose(batch.weights, memory_max(p, batch.indices, 0.6, 0.4), rtol=1e-3)


# --------------------------------------------------------------------------- unfinished


@pytest.mark.parametrize(
    "check", [checks.check_descend, checks.check_stratified_sample, checks.check_is_weights]
)
def test_unfinished_exercises_raise_exercise_not_done(check):
    @exercise("09.x", "unfinished")
    def unfinished(*args):
        raise NotImplementedError()

    with pytest.raises(ExerciseNotDone):
        check(unfinished)
