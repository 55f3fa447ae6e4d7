"""Checks for lesson 10 (beyond CartPole): running feature statistics, standardised distances
and the Huber loss.

Each check runs the learner's function on several cases against the package:

- :func:`check_welford_update` (exercise 10.1): one step of Welford's online mean and spread,
  ``welford_update(count, mean, m2, x) -> (count, mean, m2)``, fed its own outputs over streams
  and compared with numpy's two-pass mean and ``n · var`` (the first vector, a feature that never
  changes, values far from 0 where the naive sum-of-squares formula cancels catastrophically) and
  with the statistics :class:`~dqn_lessons.memory.ClusterMemory` keeps for
  ``distance_scaling="standardised"``;
- :func:`check_standardised_nearest_centre` (exercise 10.2): the centre nearest to a vector once
  every feature is divided by its standard deviation ``sqrt(m2 / count)`` (1 where that is 0),
  against the cluster a ``ClusterMemory(..., distance_scaling="standardised")`` puts the vector in;
- :func:`check_huber` (exercise 10.3): the elementwise Huber loss of TD errors, against
  :func:`dqn_lessons.agent.td_loss` (``"huber"``: Stable-Baselines3's smooth L1 with β = 1).

A failure names the case, the expected and returned values, and the likely mistake.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dqn_lessons.checks import Checker, call
from dqn_lessons.memory import ClusterMemory

__all__ = ["check_huber", "check_standardised_nearest_centre", "check_welford_update"]


# ----------------------------------------------------------------------------------------------
# 10.1 Welford's online mean and spread
# ----------------------------------------------------------------------------------------------


def _welford(count, mean, m2, x):
    """The reference step (as ClusterMemory._update_feature_stats)."""
    count = count + 1
    delta = x - mean
    mean = mean + delta / count
    return count, mean, m2 + delta * (x - mean)


def _old_mean_twice(count, mean, m2, x):
    count = count + 1
    delta = x - mean
    return count, mean + delta / count, m2 + delta**2


def _naive(count, mean, m2, x):
    """The textbook one-pass formula: keep Σx² and subtract n·mean² at the end."""
    squares = m2 + count * mean**2 + x**2
    count = count + 1
    mean = mean + (x - mean) / count
    return count, mean, squares - count * mean**2


def _new_mean_twice(count, mean, m2, x):
    count = count + 1
    mean = mean + (x - mean) / count
    return count, mean, m2 + (x - mean) ** 2


def _variance_returned(count, mean, m2, x):
    count, mean, m2 = _welford(count, mean, m2, x)
    return count, mean, m2 / count


def _count_not_incremented(count, mean, m2, x):
    _, mean, m2 = _welford(count, mean, m2, x)
    return count, mean, m2


def _as_step(got):
    """``(count, mean, m2)`` as (int-like, float array, float array), or None if not that."""
    try:
        count, mean, m2 = got
        return float(count), np.asarray(mean, dtype=float), np.asarray(m2, dtype=float)
    except (TypeError, ValueError):
        return None


def _same_step(a, b, rtol=1e-7, atol=1e-9) -> bool:
    return (
        a is not None
        and b is not None
        and a[0] == b[0]
        and a[1].shape == b[1].shape
        and a[2].shape == b[2].shape
        and bool(np.allclose(a[1], b[1], rtol=rtol, atol=atol))
        and bool(np.allclose(a[2], b[2], rtol=rtol, atol=atol))
    )


def _welford_hint(count, mean, m2, x, got, function=None) -> str:
    """The likely mistake of one step (the learner's output from these inputs).

    With the learner's ``function``, a catalogued mistake must also match it on a second step,
    from a state with a count of 3 (two mistakes can agree on one step)."""
    step = _as_step(got)
    if step is None:
        return "return a tuple (count, mean, m2): an int and two arrays of x's shape"
    if step[1].shape != np.shape(x) or step[2].shape != np.shape(x):
        return f"mean and m2 keep one entry per feature: shape {np.shape(x)}"
    if count == 0 and not (np.isfinite(step[1]).all() and np.isfinite(step[2]).all()):
        return (
            "increment the count BEFORE dividing by it: after the first vector the mean is the "
            "vector itself (delta / 1) and m2 is 0"
        )
    wrong = {
        "return count + 1: one more vector has been seen": _count_not_incremented,
        "m2 grows by the product of two deviations of x: from the OLD mean and from the "
        "UPDATED one (squaring the deviation from the old mean counts it twice)": (_old_mean_twice),
        "squaring the deviation from the UPDATED mean undercounts: one of the two factors is "
        "x's deviation from the OLD mean (before this vector moved it)": _new_mean_twice,
        "return m2, the SUM of squared deviations from the mean; the variance is m2 / count, "
        "computed by whoever needs it": _variance_returned,
        "the sum of squares minus n · mean² cancels catastrophically when the mean is large "
        "compared with the spread (two huge, nearly equal numbers): grow m2 from the "
        "deviations of x from the mean instead (Welford's idea)": _naive,
    }
    probe = (3, np.full(np.shape(x), 1.0), np.full(np.shape(x), 2.0), np.full(np.shape(x), 2.5))
    probed = None
    if function is not None:
        try:
            probed = _as_step(function(probe[0], probe[1].copy(), probe[2].copy(), probe[3]))
        except Exception:  # the failing step said what was wrong; here we only look for a pattern
            probed = None
    for hint, variant in wrong.items():
        guess = _as_step(variant(count, mean.copy(), m2.copy(), x))
        right = _as_step(_welford(count, mean.copy(), m2.copy(), x))
        if _same_step(step, guess) and not _same_step(guess, right):
            if probed is None or _same_step(
                probed, _as_step(variant(probe[0], probe[1].copy(), probe[2].copy(), probe[3]))
            ):
                return hint
    return (
        "compare each of your three updates with the lesson's equations, in their order: the "
        "count first, then the mean (it moves part of the way towards x), then m2 (which needs "
        "the mean both before and after that move)"
    )


def _run_stream(check: Checker, label: str, function: Callable, stream: np.ndarray):
    """Feed ``stream`` (n, d) through the learner's function from an empty state; fail at the
    first step that differs from the reference update of the same inputs."""
    d = stream.shape[1]
    state = (0, np.zeros(d), np.zeros(d))
    for i, x in enumerate(stream):
        count, mean, m2 = state
        got = call(check, label, function, count, mean.copy(), m2.copy(), x.copy())
        step = _as_step(got)
        expected = _as_step(_welford(count, mean, m2, x))
        if not _same_step(step, expected):
            shown = got if step is None else (step[0], step[1], step[2])
            check.fail(
                label,
                f"step {i + 1} (count {count} -> {count + 1}, x = {np.round(x, 4).tolist()}): "
                f"expected (count, mean, m2) = ({count + 1}, {np.round(expected[1], 6).tolist()}, "
                f"{np.round(expected[2], 6).tolist()}), got {_short(shown)}",
                _welford_hint(count, mean, m2, x, got, function),
            )
        state = (int(step[0]), step[1], step[2])
    return state


def _short(value) -> str:
    if isinstance(value, tuple) and len(value) == 3:
        count, mean, m2 = value
        return (
            f"({count:g}, {np.round(np.asarray(mean, float), 6).tolist()}, "
            f"{np.round(np.asarray(m2, float), 6).tolist()})"
        )
    text = repr(value)
    return text if len(text) < 200 else text[:200] + " …"


def check_welford_update(function: Callable) -> None:
    """Check exercise 10.1, ``welford_update(count, mean, m2, x) -> (count, mean, m2)``.

    ``count`` is how many vectors were seen, ``mean`` their mean, ``m2`` the sum of squared
    deviations from it (each ``(d,)``); one call adds the vector ``x``. The learner's function
    is fed its own outputs, starting from ``(0, zeros, zeros)``, and each step is compared with
    the reference update of the same inputs; at the end, with numpy's two-pass ``mean`` and
    ``n · var``. Cases: the first vector (the mean becomes ``x``, m2 stays 0); 40 random
    vectors of 3 features in different units; a feature that never changes (m2 exactly 0,
    never negative); 300 vectors near 10⁹ with a spread of 1 (where the naive
    ``Σx² − n·mean²`` loses every digit); and a stream of transitions against the running
    statistics of a ``ClusterMemory(..., distance_scaling="standardised")`` (its
    ``feature_mean`` and, where the spread is not 0, its ``feature_scale = sqrt(m2 / count)``).

    Args:
        function: the learner's ``welford_update``.

    Raises:
        CheckFailed: naming the case and step, the expected and returned triple, and the likely
            mistake (the old or the new mean in both factors, returning the variance, the naive
            formula, …).
    """
    check = Checker("10.1", "Welford's running mean and spread")
    x = np.array([2.0, -1.0, 0.5])
    label = "the first vector [2.0, -1.0, 0.5] from (0, zeros, zeros)"
    with np.errstate(divide="ignore", invalid="ignore"):  # a division by the old count, 0
        got = call(check, label, function, 0, np.zeros(3), np.zeros(3), x.copy())
    if not _same_step(_as_step(got), _as_step((1, x, np.zeros(3)))):
        check.fail(
            label,
            f"expected (1, {x.tolist()}, [0.0, 0.0, 0.0]), got {_short(_as_step(got) or got)}",
            _welford_hint(0, np.zeros(3), np.zeros(3), x, got),
        )
    check.passed.append(label)

    rng = np.random.default_rng(10)
    cases = [
        ("40 vectors of 3 features in different units", rng.normal(size=(40, 3)) * [1, 50, 0.01]),
        (
            "a feature that never changes (0.1 in every vector)",
            np.column_stack([rng.normal(size=25), np.full(25, 0.1)]),
        ),
        (
            "300 vectors near 1e9 with a spread of 1 (large offset)",
            1e9 + rng.normal(size=(300, 2)) * [1.0, 0.5],
        ),
    ]
    for label, stream in cases:
        count, mean, m2 = _run_stream(check, label, function, stream)
        n = len(stream)
        check.case(f"{label}: count", count, n, "one more per vector")
        check.case(
            f"{label}: mean against numpy's",
            mean,
            stream.mean(axis=0),
            "the mean moves a 1/count share of the way from the old mean towards x",
            rtol=1e-9,
            atol=1e-9,
        )
        check.case(
            f"{label}: m2 against numpy's n · var",
            m2,
            n * stream.var(axis=0),
            "m2 is the running SUM of squared deviations from the mean (n · variance)",
            rtol=1e-6,
            atol=1e-9,
        )
        if "never changes" in label:
            check.ok(
                f"{label}: m2 of the constant feature is 0, not negative",
                abs(float(m2[1])) <= 1e-12,
                f"m2 of the constant feature is {float(m2[1]):.3g}, expected 0 (its deviations "
                "from the mean are all 0)",
                "update m2 with the deviations from the mean; a difference of two sums of squares "
                "can come out as a tiny negative number, and its square root is NaN",
            )

    memory = ClusterMemory(
        capacity=64,
        state_dim=2,
        n_clusters=2,
        distance_on="transition",
        distance_scaling="standardised",
        seed=0,
    )
    states = (rng.normal(size=(30, 2)) * [0.5, 0.05]).astype(np.float32)
    vectors = []
    for i, s in enumerate(states):
        s_next = (s * 0.9).astype(np.float32)
        action, reward, done = i % 3 == 0, -1.0, 0.0
        memory.add(s, int(action), reward, s_next, bool(done))
        vectors.append([*s.astype(float), float(action), reward, *s_next.astype(float), done])
    label = "30 transitions (s, a, r, s', done) against ClusterMemory's running statistics"
    count, mean, m2 = _run_stream(check, label, function, np.array(vectors))
    scale = np.sqrt(m2 / count)
    spread = scale > 0
    check.case(f"{label}: feature_mean", mean, memory.feature_mean, atol=1e-9, rtol=1e-9)
    check.case(
        f"{label}: feature_scale where the spread is not 0",
        scale[spread],
        memory.feature_scale[spread],
        atol=1e-9,
        rtol=1e-9,
    )
    check.done()


# ----------------------------------------------------------------------------------------------
# 10.2 The nearest centre in standardised units
# ----------------------------------------------------------------------------------------------


def _scale(count, m2) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        std = np.sqrt(np.asarray(m2, dtype=float) / count)
    return np.where(std > 0, std, 1.0)


def _nearest(centres, vector, scale) -> int:
    with np.errstate(divide="ignore", invalid="ignore"):
        return int(np.argmin((((centres - vector) / scale) ** 2).sum(axis=1)))


def _as_index(got) -> int | None:
    """``got`` as a centre index, or None if it is not a whole number."""
    if isinstance(got, (bool, np.bool_)):
        return None
    try:
        index = int(got)
    except (TypeError, ValueError):
        return None
    return index if index == got else None


_NEAREST_CASES = [
    (
        "feature 0 in thousandths: std [1000, 1], centres [[0, 0], [1000, 1]], vector [400, 0.9]",
        [[0.0, 0.0], [1000.0, 1.0]],
        [400.0, 0.9],
        10,
        [10 * 1000.0**2, 10 * 1.0],
    ),
    (
        "std [0.1, 1]: centres [[0, 0], [3, 1]], vector [0.5, 0.9]",
        [[0.0, 0.0], [3.0, 1.0]],
        [0.5, 0.9],
        10,
        [10 * 0.1**2, 10 * 1.0],
    ),
    (
        "std [2, 1]: centres [[0, 0], [4, 1]], vector [2.4, 0.2]",
        [[0.0, 0.0], [4.0, 1.0]],
        [2.4, 0.2],
        5,
        [5 * 4.0, 5 * 1.0],
    ),
    (
        "feature 1 constant so far (m2 = [8, 0]): centres [[0, 5], [2, 5]], vector [1.5, 5]",
        [[0.0, 5.0], [2.0, 5.0]],
        [1.5, 5.0],
        8,
        [8.0, 0.0],
    ),
    (
        "count = 1 (m2 all 0, every scale 1): centres [[0, 0, 0], [1, 1, 1], [3, 0, 0]], "
        "vector [2.1, 0, 0]",
        [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [3.0, 0.0, 0.0]],
        [2.1, 0.0, 0.0],
        1,
        [0.0, 0.0, 0.0],
    ),
    (
        "a tie (std [2, 1]): vector [1, 0] is 0.5 from centres [0, 0] and [2, 0], not [5, 0]",
        [[0.0, 0.0], [2.0, 0.0], [5.0, 0.0]],
        [1.0, 0.0],
        4,
        [16.0, 4.0],
    ),
]
"""The hand-made cases of 10.2: (label, centres, vector, count, m2). Together they tell the
typical wrong answers apart (each gives a different pattern of answers over them)."""


def _nearest_variants(centres, vector, count, m2) -> list[tuple[str, int]]:
    """The typical wrong answers' centres for one case, each with its hint."""
    m2 = np.asarray(m2, dtype=float)
    scale = _scale(count, m2)
    squared = (((centres - vector) / scale) ** 2).sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return [
            (
                "where a feature's standard deviation is 0 (constant so far: 0 / 0 is NaN), "
                "divide by 1 instead",
                _nearest(centres, vector, np.sqrt(m2 / count)),
            ),
            (
                "divide by the standard deviation, not by the variance: the variance squares the units "
                "once more, so a wide feature is shrunk too much and a narrow one blown up",
                _nearest(centres, vector, np.where(m2 > 0, m2 / count, 1.0)),
            ),
            (
                "divide each feature's difference by its scale before squaring (raw distances "
                "let the widest feature decide)",
                _nearest(centres, vector, 1.0),
            ),
            (
                "DIVIDE by the scale; multiplying makes the widest feature count even more",
                _nearest(centres, vector, 1.0 / scale),
            ),
            (
                "the nearest centre has the SMALLEST distance (argmin, not argmax)",
                int(np.argmax((((centres - vector) / scale) ** 2).sum(axis=1))),
            ),
            (
                "on a tie the LOWEST index wins, as np.argmin (and ClusterMemory) decide: a "
                "loop that updates on `<=` keeps the last",
                int(np.flatnonzero(np.isclose(squared, squared.min()))[-1]),
            ),
        ]


def _nearest_hint(function, got) -> str:
    """The likely mistake: the wrong answer that gives the learner's centre on every
    hand-made case (they tell the typical mistakes apart)."""
    if _as_index(got) is None:
        return "return the index of the nearest centre (an int), not its distance or centre"
    answers, variants = [], []
    for _, centres, vector, count, m2 in _NEAREST_CASES:
        centres, vector = np.array(centres), np.array(vector)
        try:
            with np.errstate(divide="ignore", invalid="ignore"):
                answers.append(_as_index(function(centres, vector, count, np.array(m2, float))))
        except Exception:  # the case that failed said how; here we only look for a pattern
            answers.append(None)
        variants.append(_nearest_variants(centres, vector, count, m2))
    right = [_nearest(np.array(c), np.array(v), _scale(n, m)) for _, c, v, n, m in _NEAREST_CASES]
    for k, (hint, _) in enumerate(variants[0]):
        pattern = [case[k][1] for case in variants]
        if pattern == answers and pattern != right:
            return hint
    return (
        "divide each feature's difference by that feature's population standard deviation "
        "(from m2 and count; 1 where it is 0), then take the centre with the smallest sum of "
        "squares, the lowest index on a tie"
    )


def _nearest_case(check: Checker, label: str, function, centres, vector, count, m2, expected):
    with np.errstate(divide="ignore", invalid="ignore"):  # the learner's 0 / 0, if any
        got = call(
            check, label, function, centres.copy(), vector.copy(), count, np.array(m2, float)
        )
    if _as_index(got) != expected:
        check.fail(label, f"expected centre {expected}, got {got!r}", _nearest_hint(function, got))
    check.passed.append(label)


def check_standardised_nearest_centre(function: Callable) -> None:
    """Check exercise 10.2, ``standardised_nearest_centre(centres, vector, count, m2) -> int``.

    ``centres`` is ``(k, d)``, ``vector`` ``(d,)``, and ``count`` / ``m2`` the running statistics
    of every vector seen (exercise 10.1's, ``vector`` included). Each feature's difference is
    divided by its population standard deviation ``sqrt(m2 / count)``, or by 1 where that is 0,
    and the centre with the smallest sum of squares wins (ties: the lowest index, as
    ``np.argmin``). Cases: features in units 1000 apart (raw and standardised distances pick
    different centres); standard deviations 2 and 1 (dividing by the variance picks the other
    centre); a feature constant so far (m2 = 0); the first vector after one (count = 1, all
    scales 1); a three-way case with a tie (the lowest index wins); and 150 states with spreads 1, 100, 0.01 and one feature always 0, each added to
    a ``ClusterMemory(capacity=800, n_clusters=4, distance_on="state",
    distance_scaling="standardised")``, whose choice of cluster the learner's must match.

    Args:
        function: the learner's ``standardised_nearest_centre``.

    Raises:
        CheckFailed: naming the case, the expected and returned centre, and the likely mistake
            (raw distances, the variance, no rule for a zero spread, argmax, the last of a
            tie).
    """
    check = Checker("10.2", "the nearest centre in standardised units")
    for label, centres, vector, count, m2 in _NEAREST_CASES:
        centres, vector = np.array(centres), np.array(vector)
        expected = _nearest(centres, vector, _scale(count, m2))
        _nearest_case(check, label, function, centres, vector, count, m2, expected)

    rng = np.random.default_rng(1010)
    spreads = np.array([1.0, 100.0, 0.01, 0.0])
    states = (rng.normal(size=(150, 4)) * spreads).astype(np.float32)
    memory = ClusterMemory(
        capacity=800,
        state_dim=4,
        n_clusters=4,
        distance_on="state",
        distance_scaling="standardised",
        seed=0,
    )
    count, mean, m2 = 0, np.zeros(4), np.zeros(4)
    label = (
        "150 states with spreads [1, 100, 0.01, 0] against "
        "ClusterMemory(distance_scaling='standardised')"
    )
    wrong = []
    for i, s in enumerate(states):
        vector = s.astype(np.float64)
        count, mean, m2 = _welford(count, mean, m2, vector)
        centres = memory.centres[: min(i, 4)].astype(np.float64)
        before = memory.cluster_sizes
        memory.add(s, 0, 0.0, s, False)
        if i < 4:
            continue  # the first four open one cluster each
        expected = int(np.argmax(memory.cluster_sizes - before))
        if not np.allclose(memory.feature_scale, _scale(count, m2), rtol=1e-12, atol=0):
            raise RuntimeError("check_standardised_nearest_centre: the package's scale differs")
        with np.errstate(divide="ignore", invalid="ignore"):
            got = call(check, label, function, centres.copy(), vector.copy(), count, m2.copy())
        if _as_index(got) != expected:
            wrong.append((i, got, expected, centres, vector, count, m2.copy()))
    if wrong:
        i, got, expected, centres, vector, count, m2 = wrong[0]
        check.fail(
            label,
            f"state {i} ({np.round(vector, 4).tolist()}) joined centre {expected} in the "
            f"memory, yours says {got!r} ({len(wrong)} of {len(states) - 4} differ)",
            _nearest_hint(function, got),
        )
    check.passed.append(label)
    check.done()


# ----------------------------------------------------------------------------------------------
# 10.3 The Huber loss
# ----------------------------------------------------------------------------------------------


def _huber(x: np.ndarray) -> np.ndarray:
    """The package's loss (torch's smooth L1, β = 1), as a float64 numpy array."""
    import torch

    from dqn_lessons.agent import td_loss

    return td_loss(torch.as_tensor(np.asarray(x, dtype=np.float64)), "huber").numpy()


_HUBER_PROBE = np.array(
    [-10.0, -3.0, -1.5, -1.0, -0.5, -0.2, 0.0, 0.25, 0.75, 0.9, 1.0, 1.5, 2.5, 10.0]
)
"""TD errors in every region (tiny, near the switch point, large; both signs): the typical
wrong answers all give different losses on it."""


_HUBER_HINT = (
    "Huber is quadratic (half the square) for TD errors smaller than 1 in size, and linear "
    "beyond, shifted so that the two pieces meet at |δ| = 1 with the same value and slope"
)


def _huber_hint(function, got, x: np.ndarray) -> str:
    try:
        got = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return "return a numpy array of losses, one per TD error"
    if got.shape != x.shape:
        if got.size == 1:
            return (
                "return one loss per TD error (the same shape as td_errors); the caller "
                "averages them"
            )
        return f"return an array of td_errors' shape {x.shape}"
    x = _HUBER_PROBE
    right = _huber(x)
    try:
        got = np.asarray(function(x.copy()), dtype=float)
    except Exception:  # the failing case said what was wrong; here we only look for a pattern
        return _HUBER_HINT
    if got.shape != x.shape:
        return "return one loss per TD error, of td_errors' shape"
    a = np.abs(x)
    switch = (
        "switch from the quadratic to the linear branch at |δ| = 1 (smooth L1 with β = 1, as "
        "SB3's DQN): at any other point the two pieces do not meet"
    )
    guesses = [
        ("below |δ| = 1 the loss is quadratic: near 0 it must be flat, not a V", a - 0.5),
        (
            "below |δ| = 1 the loss is quadratic (the size of the error everywhere is the L1 loss)",
            a,
        ),
        (
            "the loss is quadratic only below |δ| = 1; above, it grows linearly (that is what "
            "keeps a huge TD error from making a huge gradient)",
            0.5 * x**2,
        ),
        (
            "that is the squared error: Huber is only half of a square, and only for small errors",
            x**2,
        ),
        (
            "the quadratic branch is HALF the square (then the two pieces meet at |δ| = 1 with "
            "the same value and slope)",
            np.where(a < 1, x**2, a - 0.5),
        ),
        (
            "both branches are twice too large: halve each of them",
            np.where(a < 1, x**2, 2 * a - 1),
        ),
        (
            "shift the linear branch down by a half, so the two pieces meet at |δ| = 1 with the "
            "same value",
            np.where(a < 1, 0.5 * x**2, a),
        ),
        (
            "compare |δ| with 1, not δ: a large NEGATIVE error is large too",
            np.where(x < 1, 0.5 * x**2, x - 0.5),
        ),
        (
            "the linear branch grows with the SIZE of the error: a loss is never negative",
            np.where(a < 1, 0.5 * x**2, x - 0.5),
        ),
        (switch, np.where(a < 0.5, 0.5 * x**2, a - 0.5)),
        (switch, np.where(a < 2.0, 0.5 * x**2, a - 0.5)),
    ]
    for hint, guess in guesses:
        if np.allclose(got, guess, rtol=1e-6, atol=1e-9) and not np.allclose(
            guess, right, rtol=1e-6, atol=1e-9
        ):
            return hint
    return _HUBER_HINT


def check_huber(function: Callable) -> None:
    """Check exercise 10.3, ``huber(td_errors) -> losses``, elementwise, against
    ``td_loss(..., "huber")``: ``½δ²`` where ``|δ| < 1``, else ``|δ| − ½``.

    Cases: small errors of both signs and 0; the switch point (±1 and just either side of it);
    large errors of both signs (up to 100); a 2-D batch of 32 random errors.

    Args:
        function: the learner's ``huber`` (numpy array in, numpy array of the same shape out).

    Raises:
        CheckFailed: naming the case, the expected and returned losses, and the likely mistake
            (no ½, no −½, the wrong switch point, δ for |δ|, the squared or absolute error).
    """
    check = Checker("10.3", "the Huber loss")
    rng = np.random.default_rng(3)
    cases = [
        ("small errors [-0.5, 0, 0.25, 0.9]", np.array([-0.5, 0.0, 0.25, 0.9])),
        ("the switch point [-1, 1, 0.999, 1.001, -1.5]", np.array([-1.0, 1.0, 0.999, 1.001, -1.5])),
        ("large errors [-3, 2.5, -10, 100]", np.array([-3.0, 2.5, -10.0, 100.0])),
        ("a (4, 8) batch of errors with spread 2", rng.normal(0.0, 2.0, size=(4, 8))),
    ]
    for label, x in cases:
        got = call(check, label, function, x.copy())
        try:
            shown = np.asarray(got, dtype=float)
        except (TypeError, ValueError):
            shown = got
        check.case(label, shown, _huber(x), _huber_hint(function, got, x), rtol=1e-9, atol=1e-12)
    check.done()
