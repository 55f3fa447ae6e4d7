"""Checks for lesson 09 (beyond the paper): prioritized replay through a sum tree, by hand.

Each check runs the learner's function on several cases against the package's
:class:`~dqn_lessons.memory.SumTree` and :class:`~dqn_lessons.memory.PrioritizedMemory`:

- :func:`check_descend` (exercise 09.1): one prefix sum walked down the tree, against
  ``SumTree.find`` — including prefix sums exactly on a boundary, where the package goes
  **right** (remaining ≥ left sum: each leaf's range is half-open, ``[start, start + value)``);
- :func:`check_stratified_sample` (exercise 09.2): one uniform prefix sum per segment, against
  the slots ``PrioritizedMemory.sample`` draws with the same generator;
- :func:`check_is_weights` (exercise 09.3): the importance-sampling weights
  ``(N P(i))^-β / max_j (N P(j))^-β`` with the maximum over the **batch**, as
  ``PrioritizedMemory.sample`` computes them.

The node array the learner works on is the package's own layout (see :class:`SumTree`):
``nodes[1]`` is the root, node ``n`` has children ``2n`` and ``2n + 1``, and value ``i`` is
``nodes[leaves + i]`` with ``leaves = len(nodes) // 2``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dqn_lessons.checks import Checker, call
from dqn_lessons.memory import PrioritizedMemory, SumTree

__all__ = ["check_descend", "check_is_weights", "check_stratified_sample"]


def _nodes(values) -> np.ndarray:
    """The heap array of a SumTree holding ``values`` (a copy of the package's own)."""
    values = np.asarray(values, dtype=np.float64)
    tree = SumTree(values.size)
    tree.update_many(np.arange(values.size), values)
    return tree._nodes.copy()


def _walk(
    nodes: np.ndarray,
    u: float,
    go_right_on_equal=True,
    subtract=True,
    subtract_going_left=False,
    compare_with_right=False,
    stop_one_level_early=False,
) -> int:
    """The descent, with the usual mistakes switchable (to name them in a hint)."""
    leaves = nodes.size // 2
    node = 1
    while (2 * node < leaves) if stop_one_level_early else (node < leaves):
        left = nodes[2 * node + 1] if compare_with_right else nodes[2 * node]
        right = u >= left if go_right_on_equal else u > left
        if right:
            if subtract:
                u -= left
            node = 2 * node + 1
        else:
            if subtract_going_left:
                u -= left
            node = 2 * node
    return node - (leaves // 2 if stop_one_level_early else leaves)


def _descend_hint(got, nodes: np.ndarray, u: float, expected: int) -> str:
    leaves = nodes.size // 2
    try:
        got = int(got)
    except (TypeError, ValueError):
        return "return the leaf's index as an int"
    if got == _walk(nodes, u, go_right_on_equal=False) != expected:
        return (
            "at remaining == left sum go RIGHT: the left subtree's range is [0, left sum), "
            "half-open, so a prefix sum equal to it belongs to the right subtree (the package "
            "tests remaining >= left sum)"
        )
    if got == _walk(nodes, u, subtract=False) != expected:
        return "when you go right, subtract the left subtree's sum from the remaining prefix sum"
    if got == expected + leaves:
        return "return the value's index (its position among the leaves), not the node number"
    if got == _walk(nodes, u, stop_one_level_early=True) != expected:
        return (
            "you stopped one level above the leaves: keep walking while the node is an inner "
            "node, i.e. until its number reaches `leaves`"
        )
    if got == _walk(nodes, u, compare_with_right=True) != expected:
        return "compare u with the LEFT child's sum (node 2n), not the right child's"
    if got == _walk(nodes, u, subtract_going_left=True) != expected:
        return (
            "subtract the left sum only when you go right: going left, u is already a prefix "
            "sum inside the left subtree"
        )
    return (
        "walk from the root (node 1) down to a leaf, at each inner node comparing what is "
        "left of u with the left child's sum; return the leaf's index among the values"
    )


def check_descend(function: Callable) -> None:
    """Check exercise 09.1, ``descend(nodes, u)``: the leaf whose range holds prefix sum ``u``.

    Expected values come from ``SumTree.find``. Cases: values ``[1, 0, 2, 1]`` at ``u = 0``,
    inside a range, exactly on the root's boundary (``u = 1``: the empty leaf 1 must be
    skipped) and on an inner boundary (``u = 3``); zero leaves in the middle (``[2, 0, 0, 3]``
    at ``u = 2``); five values padded to eight leaves, at the root's boundary and just below
    the total; a tree of a single value; and 60 random prefix sums in a tree of 13 random
    values.

    Args:
        function: the learner's ``descend(nodes, u) -> int``.

    Raises:
        CheckFailed: naming the values, the prefix sum, the expected and returned leaf, and the
            likely mistake (e.g. going left when ``u`` equals the left sum).
    """
    check = Checker("09.1", "descending the sum tree")
    cases = [
        ([1.0, 0.0, 2.0, 1.0], [0.0, 0.5, 1.0, 2.999, 3.0, 3.99]),
        ([2.0, 0.0, 0.0, 3.0], [2.0, 1.999]),
        ([1.0, 0.0, 3.0, 4.0, 2.0], [8.0, 9.99, 4.0, 0.99]),
        ([5.0], [0.0, 4.9]),
    ]
    for values, queries in cases:
        nodes = _nodes(values)
        tree = SumTree(len(values))
        tree.update_many(np.arange(len(values)), np.array(values))
        for u in queries:
            label = f"values {values}, u = {u}"
            expected = int(tree.find([u])[0])
            got = call(check, label, function, nodes.copy(), float(u))
            check.case(label, got, expected, _descend_hint(got, nodes, u, expected))
    rng = np.random.default_rng(9)
    values = np.round(rng.random(13) * 4, 1)
    values[[2, 7]] = 0.0
    nodes = _nodes(values)
    tree = SumTree(values.size)
    tree.update_many(np.arange(values.size), values)
    queries = np.concatenate([rng.random(50) * tree.total, np.cumsum(values)[:-1][:10]])
    expected = tree.find(queries)
    label = f"60 prefix sums (10 on range boundaries) in 13 values {values.tolist()}"
    got = np.array([call(check, label, function, nodes.copy(), float(u)) for u in queries])
    wrong = np.flatnonzero(got != expected)
    if wrong.size:
        u = float(queries[wrong[0]])
        check.fail(
            label,
            f"at u = {u:.6g} expected leaf {expected[wrong[0]]}, got "
            f"{got[wrong[0]]} ({wrong.size} of 60 wrong)",
            _descend_hint(got[wrong[0]], nodes, u, int(expected[wrong[0]])),
        )
    check.passed.append(label)
    check.done()


class _FixedDraws:
    """A stand-in generator whose uniforms in [0, 1) are all ``fraction`` (no randomness)."""

    def __init__(self, fraction: float) -> None:
        self.fraction = fraction

    def random(self, size=None):
        return np.full(size, self.fraction) if size is not None else self.fraction

    def uniform(self, low=0.0, high=1.0, size=None):
        low, high = np.asarray(low, float), np.asarray(high, float)
        value = low + (high - low) * self.fraction
        return np.broadcast_to(value, size).copy() if size is not None else value


def _stratified_hint(got, expected, nodes: np.ndarray, batch_size: int, uniforms) -> str:
    """Name the mistake whose slots ``got`` reproduces, given the draws ``uniforms`` (the
    B values ``rng.random(batch_size)`` of the case)."""
    got = np.asarray(got)
    if got.shape != expected.shape:
        return f"return one slot per segment: an array of shape ({batch_size},)"
    total, j, u = nodes[1], np.arange(batch_size), np.asarray(uniforms, dtype=float)

    def leaves_of(prefix_sums, **mistake) -> np.ndarray:
        return np.array([_walk(nodes, float(x), **mistake) for x in prefix_sums])

    recipes = {
        "draw one prefix sum per SEGMENT: the j-th lies in [j·total/B, (j + 1)·total/B), "
        "so it is j plus a uniform, scaled by total/B, not a uniform over the whole range": (
            leaves_of(u * total)
        ),
        "each segment needs its OWN uniform: draw batch_size of them in one call, not one "
        "shared by every segment": leaves_of((j + u[0]) * total / batch_size),
        "a prefix sum needs a random offset inside its segment: without the uniform every "
        "batch is the same": leaves_of(j * total / batch_size),
        "the offset inside segment j is added to j, not subtracted from j + 1 (segment 0 "
        "first, the uniforms in the order drawn)": leaves_of((j + 1 - u) * total / batch_size),
        "the total is the root's sum, node 1 (node 0 of the heap array is unused)": leaves_of(
            (j + u) * nodes[0] / batch_size
        ),
        "your prefix sums are right but the descent is not: at a prefix sum equal to the left "
        "sum go right (check exercise 09.1)": leaves_of(
            (j + u) * total / batch_size, go_right_on_equal=False
        ),
    }
    for hint, slots in recipes.items():
        if np.array_equal(got, slots) and not np.array_equal(slots, expected):
            return hint
    if np.unique(got).size == 1 and np.unique(expected).size > 1:
        return "every draw landed in the same place: draw one prefix sum per SEGMENT"
    return (
        "stratified: cut [0, total) into batch_size equal segments and draw one prefix sum in "
        "each (one call of rng.random for all of them, segment 0 first), then find each one's "
        "leaf with your descent; check exercise 09.1 first if it fails too"
    )


def check_stratified_sample(function: Callable) -> None:
    """Check exercise 09.2, ``stratified_sample(nodes, batch_size, rng) -> (B,) slots``.

    Cases: a generator whose uniforms are all 0.25 (a quarter into each segment), all 0.999999
    (each segment's end) and all 0 (every prefix sum on a segment's start, ``j · total / B``:
    boundaries, including empty leaves); then full ``PrioritizedMemory`` instances (α = 0.6
    and 1) sampled with a seeded generator, against which the learner's slots must match
    exactly when given a generator with the same seed (the package draws
    ``rng.random(batch_size)`` once per batch). A failure names the recipe whose slots the
    learner's reproduce (:func:`_stratified_hint`).

    Args:
        function: the learner's ``stratified_sample``.

    Raises:
        CheckFailed: naming the case, expected and returned slots, and a hint.
    """
    check = Checker("09.2", "stratified proportional sampling")
    values = [1.0, 1.0, 0.0, 2.0, 0.0, 4.0]  # total 8, cumulative 1, 2, 2, 4, 4, 8
    nodes = _nodes(values)
    tree = SumTree(len(values))
    tree.update_many(np.arange(len(values)), np.array(values))
    for fraction in (0.25, 0.999999, 0.0):
        label = f"values {values}, batch 4, every uniform = {fraction}"
        expected = tree.find((np.arange(4) + fraction) * tree.total / 4)
        got = call(check, label, function, nodes.copy(), 4, _FixedDraws(fraction))
        check.case(label, got, expected, _stratified_hint(got, expected, nodes, 4, [fraction] * 4))
    for alpha, batch_size, seed in ((0.6, 8, 1), (1.0, 5, 2), (0.6, 16, 3)):
        memory = PrioritizedMemory(capacity=20, state_dim=1, alpha=alpha, seed=seed)
        for x in range(20):
            memory.add([float(x)], 0, 0.0, [float(x)], False)
        td_errors = np.random.default_rng(seed).normal(0.0, 2.0, 20)
        memory.update_priorities(np.arange(20), td_errors)
        nodes = memory._tree._nodes.copy()
        expected = memory.sample(batch_size).indices
        label = (
            f"PrioritizedMemory(capacity=20, alpha={alpha}), batch {batch_size}, "
            f"rng = default_rng({seed})"
        )
        got = call(check, label, function, nodes, batch_size, np.random.default_rng(seed))
        uniforms = np.random.default_rng(seed).random(batch_size)
        check.case(
            label, got, expected, _stratified_hint(got, expected, nodes, batch_size, uniforms)
        )
    check.done()


def _weights(p: np.ndarray, indices: np.ndarray, alpha: float, beta: float, over=None):
    probabilities = p**alpha / np.sum(p**alpha)
    w = (p.size * probabilities) ** -beta
    normaliser = w[indices].max() if over is None else w.max()
    return w[indices] / normaliser


def _weights_hint(got, p, indices, alpha, beta) -> str:
    got = np.asarray(got, dtype=float)
    right = _weights(p, indices, alpha, beta)
    if got.shape != right.shape:
        return f"return one weight per sampled index: shape {right.shape}"
    probabilities = p**alpha / np.sum(p**alpha)
    raw = (p.size * probabilities[indices]) ** -beta
    guesses = {
        "divide by the largest weight of the BATCH, max_j w_j over the sampled j, so the "
        "largest weight in the batch is exactly 1": raw,
        "divide by the largest weight in the batch, not in the whole memory (the package "
        "normalises over the batch)": _weights(p, indices, alpha, beta, over="memory"),
        "P(i) uses the priorities raised to alpha: p_i^α / Σ_k p_k^α": _weights(
            p, indices, 1.0, beta
        ),
        "the exponent is −β: rare transitions (small P(i)) get the LARGEST weights": (
            (p.size * probabilities[indices]) ** beta
        )
        / ((p.size * probabilities[indices]) ** beta).max(),
        "normalise by the maximum, not by the sum": raw / raw.sum(),
        "raise N·P(i) to the power −β: β sets how much of the correction is applied": (
            (p.size * probabilities[indices]) ** -1.0
        )
        / ((p.size * probabilities[indices]) ** -1.0).max(),
    }
    for hint, guess in guesses.items():
        if (
            guess.shape == got.shape
            and np.allclose(got, guess, rtol=1e-5, atol=1e-9)
            and not (np.allclose(guess, right, rtol=1e-5, atol=1e-9))
        ):
            return hint
    return (
        "P(i) is p_i^α over the sum of p_k^α over all N stored transitions; a weight is "
        "(N·P(i))^−β, divided by the largest weight of the batch"
    )


def check_is_weights(function: Callable) -> None:
    """Check exercise 09.3, ``is_weights(priorities, indices, alpha, beta) -> (B,) weights``.

    ``priorities`` are the ``N`` stored ``p_i = |δ_i| + ε``; the weights are
    ``(N P(i))^-β`` over the batch's ``indices``, divided by their largest value **in the
    batch**, as ``PrioritizedMemory.sample`` returns them (compared at float32 precision).
    Cases: batches drawn by the package (α 0.6, β 0.4; α 1, β 1) where the memory's least
    likely transition is *not* in the batch (so dividing by the memory's maximum weight gives
    another answer), a batch with a repeated slot, α = 0 (uniform: all weights 1) and β = 0
    (no correction: all weights 1).

    Args:
        function: the learner's ``is_weights``.

    Raises:
        CheckFailed: naming the case, expected and returned weights, and the likely mistake.
    """
    check = Checker("09.3", "importance-sampling weights")
    for alpha, beta, seed in ((0.6, 0.4, 0), (1.0, 1.0, 5)):
        memory = PrioritizedMemory(capacity=6, state_dim=1, alpha=alpha, beta=beta, seed=seed)
        for x in range(6):
            memory.add([float(x)], 0, 0.0, [float(x)], False)
        td_errors = np.array([0.01, 0.5, -1.0, 3.0, 0.2, -2.0])
        memory.update_priorities(np.arange(6), td_errors)
        batch = memory.sample(4)
        if 0 in batch.indices:  # pragma: no cover - fixed by the seeds; guards the case's point
            raise RuntimeError("check_is_weights: the batch must leave out slot 0")
        p = np.abs(td_errors) + memory.epsilon
        label = (
            f"TD errors {td_errors.tolist()}, alpha {alpha}, beta {beta}, batch slots "
            f"{batch.indices.tolist()} (slot 0, the least likely, not drawn)"
        )
        got = call(check, label, function, p.copy(), batch.indices.copy(), alpha, beta)
        check.case(
            label,
            got,
            batch.weights.astype(np.float64),
            _weights_hint(got, p, batch.indices, alpha, beta),
            atol=1e-7,
            rtol=1e-5,
        )
    p = np.array([0.5, 2.0, 1.0, 4.0, 0.25])
    for label, indices, alpha, beta in (
        ("a repeated slot", np.array([3, 1, 3, 2]), 0.7, 0.5),
        ("alpha = 0 (uniform replay)", np.array([0, 3, 4]), 0.0, 0.6),
        ("beta = 0 (no correction)", np.array([1, 4, 0]), 0.6, 0.0),
    ):
        label = f"{label}: priorities {p.tolist()}, slots {indices.tolist()}"
        expected = _weights(p, indices, alpha, beta)
        got = call(check, label, function, p.copy(), indices.copy(), alpha, beta)
        check.case(
            label, got, expected, _weights_hint(got, p, indices, alpha, beta), atol=1e-9, rtol=1e-9
        )
    check.done()
