"""Checks for lesson 05 (quantile sampling): equal-width bin counts and the rank-bin draw.

Both checks hold the learner's code against the package: :func:`check_equal_width_counts`
against :func:`dqn_lessons.plots.quantile.equal_width_bins` (the ``pandas.cut``-style bins of
the paper's public code), :func:`check_rank_bin_batch` against
:class:`dqn_lessons.memory.QuantileMemory` (``binning="rank"``).

The rank-bin draw is random, so the exercise takes its uniforms ``u`` as an argument, and the
check hands the *same* uniforms to the package's memory (in place of its generator, an object
that replays them). The comparison is then exact, whatever generator calls the learner would have made.
"""

from __future__ import annotations

import numpy as np

from dqn_lessons.binning import equal_width_bins, tie_heavy_sample
from dqn_lessons.checks import Checker, ExerciseNotDone, call
from dqn_lessons.memory import QuantileMemory

__all__ = ["check_equal_width_counts", "check_rank_bin_batch"]


# ----------------------------------------------------------------------------------------------
# Exercise 05.1: equal-width bin counts
# ----------------------------------------------------------------------------------------------

_RIGHT_CLOSED = (
    "pandas.cut's bins are right-closed, (e_j, e_j+1]: a value exactly on an inner edge "
    "belongs to the LOWER bin (np.histogram and np.digitize's default put it in the upper one); "
    "try np.searchsorted(edges, values, side='left') - 1"
)
_MINIMUM = (
    "the first bin also holds the minimum itself (pandas.cut widens its left edge a little): "
    "did a strict `>` on the first edge lose the smallest value(s)? every value must be counted"
)
_LENGTH = "n_bins bins need n_bins + 1 edges: np.linspace(min, max, n_bins + 1)"


def _equal_width_cases() -> list[tuple[str, np.ndarray, int]]:
    rng = np.random.default_rng(5)
    return [
        ("values on the inner edges: [0, 1, 2, 3, 4], 4 bins", np.arange(5.0), 4),
        ("the minimum repeated: [0, 0, 0, 5, 10], 2 bins", np.array([0.0, 0, 0, 5, 10]), 2),
        ("500 normal values, 16 bins", rng.normal(size=500), 16),
        (
            "one far outlier: 99 values in [0, 1) and 50.0, 8 bins",
            np.append(rng.random(99), 50.0),
            8,
        ),
        (
            "a tie-heavy feature (80 % zeros, long tails), 16 bins",
            tie_heavy_sample(400, 0.8, seed=2),
            16,
        ),
        ("two values only: 99 × -1 and one 1, 8 bins", np.append(np.full(99, -1.0), 1.0), 8),
        ("one bin: 30 normal values, n_bins = 1", rng.normal(size=30), 1),
    ]


def check_equal_width_counts(equal_width_counts) -> None:
    """Check exercise 05.1: counts of ``n_bins`` equal-width bins, as ``pandas.cut`` cuts them.

    Cases: values exactly on the inner edges (right-closed bins), a repeated minimum (the first
    bin holds it), normal values, a far outlier (empty bins), a tie-heavy feature, a two-valued
    feature, a single bin, and a constant feature (all values in one bin, whichever). The
    expected counts come from :func:`dqn_lessons.plots.quantile.equal_width_bins`.

    Args:
        equal_width_counts: the learner's function ``(values (n,) float64, n_bins int) ->
            (n_bins,) int counts``.

    Raises:
        CheckFailed: naming the case, the expected and returned counts and the likely mistake.
    """
    check = Checker("05.1", "equal-width bin counts")
    for label, values, n_bins in _equal_width_cases():
        got = call(check, label, equal_width_counts, values.copy(), n_bins)
        expected = equal_width_bins(values, n_bins).counts
        got_array = np.asarray(got)
        if got_array.shape != expected.shape:
            check.fail(label, f"expected {n_bins} counts, got shape {got_array.shape}", _LENGTH)
        if got_array.sum() != values.size:
            hint = (
                _MINIMUM
                if got_array.sum() < values.size
                else ("the counts add up to more than there are values: is a value counted twice?")
            )
            check.fail(
                label,
                f"the counts add up to {got_array.sum()}, but there are {values.size} values "
                f"(expected {expected.tolist()}, got {got_array.tolist()})",
                hint,
            )
        check.case(label, got_array, expected, hint=_RIGHT_CLOSED, atol=0, rtol=0)

    label = "a constant feature: 20 × 0.3, 4 bins"
    values = np.full(20, 0.3)
    hint = (
        "max == min: the width (max - min) / n_bins is 0, so the edges coincide (and a "
        "division by it gives nan); treat a constant feature apart (pandas widens the range "
        "by 0.1 % each side and puts every value in one middle bin)"
    )
    try:
        with np.errstate(all="ignore"):
            got = equal_width_counts(values.copy(), 4)
    except ExerciseNotDone:
        raise
    except Exception as error:  # the typical failure here: a division by the zero width
        check.fail(label, f"your function raised {type(error).__name__}: {error}", hint)
    try:
        got_array = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        got_array = np.full(1, np.nan)
    check.ok(
        label,
        got_array.shape == (4,)
        and np.isfinite(got_array).all()
        and got_array.sum() == 20
        and np.count_nonzero(got_array) == 1,
        f"expected all 20 values in one of the 4 bins (3 empty), got {got_array.tolist()}",
        hint,
    )
    check.done()


# ----------------------------------------------------------------------------------------------
# Exercise 05.2: the rank-bin draw
# ----------------------------------------------------------------------------------------------


class _ReplayedUniforms:
    """Stands in for a memory's generator: ``random(size)`` returns given uniforms, once.

    The package's :class:`QuantileMemory` draws its rank-bin uniforms with a single
    ``rng.random(d * B_f)`` per batch, feature 0's ``B_f`` first. Handing the memory this object
    as its generator makes it draw with exactly the uniforms the learner's function was given.
    It replaces the memory's private ``_rng`` after the memory is filled (``add`` draws nothing).
    """

    def __init__(self, uniforms: np.ndarray) -> None:
        self._uniforms = np.asarray(uniforms, dtype=np.float64).ravel()
        self._used = False

    def random(self, size=None):
        if self._used or size != self._uniforms.size:
            raise RuntimeError(
                "QuantileMemory drew its uniforms differently than this check expects "
                f"(size {size!r}, given {self._uniforms.size}); the check needs updating"
            )
        self._used = True
        return self._uniforms.copy()


def _package_batch(states: np.ndarray, batch_size: int, u: np.ndarray) -> np.ndarray:
    """(d * B_f, d) float32: the states of the package's rank-bin batch drawn with ``u``."""
    n, d = states.shape
    memory = QuantileMemory(n, d, seed=0)
    for state in states:
        memory.add(state, 0, 0.0, state, False)
    memory._rng = _ReplayedUniforms(u)  # the memory's only random call in sample(): the uniforms
    return memory.sample(batch_size).states


def _rank_bin_cases() -> list[tuple[str, np.ndarray, int, np.ndarray]]:
    """(label, states (n, d) float32-exact float64, batch_size, u (d, B_f))."""
    rng = np.random.default_rng(11)

    def states_of(array) -> np.ndarray:
        return np.asarray(array, dtype=np.float32).astype(np.float64)

    def uniforms(d, b):
        return rng.random((d, b))

    cases = []
    s = states_of(rng.normal(size=(64, 4)))
    cases.append(
        (
            "n = 64 distinct states, d = 4, batch 16 (B_f = 4: n divisible by B_f)",
            s,
            16,
            uniforms(4, 4),
        )
    )
    s = states_of(rng.normal(size=(10, 2)))
    cases.append(
        ("n = 10, d = 2, batch 8 (B_f = 4: n / B_f = 2.5, not an integer)", s, 8, uniforms(2, 4))
    )
    s = states_of(rng.normal(size=(10, 2)))
    cases.append(
        (
            "n = 10, d = 2, batch 8, every u = 0.999999 (the top of each bin)",
            s,
            8,
            np.full((2, 4), 0.999999),
        )
    )
    s = states_of(rng.normal(size=(10, 2)))
    cases.append(
        ("n = 10, d = 2, batch 8, every u = 0 (the bottom of each bin)", s, 8, np.zeros((2, 4)))
    )
    s = states_of(rng.normal(size=(16, 4)))
    cases.append(
        (
            "n = B_f = 16, d = 4, batch 64 (one rank per bin: the whole memory, sorted)",
            s,
            64,
            uniforms(4, 16),
        )
    )
    s = states_of(np.stack([tie_heavy_sample(200, 0.8, seed=4), np.full(200, 0.5)], axis=1))
    cases.append(
        (
            "ties: n = 200, feature 0 is 80 % zeros, feature 1 constant, batch 32",
            s,
            32,
            uniforms(2, 16),
        )
    )
    s = states_of(rng.normal(size=(5, 1)))
    cases.append(
        ("fewer stored than bins: n = 5, d = 1, batch 16 (ranks repeat)", s, 16, uniforms(1, 16))
    )
    s = states_of(rng.standard_t(df=1.5, size=(2000, 4)) * 0.05)
    cases.append(
        (
            "n = 2000 CartPole-like states, d = 4, batch 64 (the paper's 16 bins)",
            s,
            64,
            uniforms(4, 16),
        )
    )
    return cases


def _plain_ranks(n: int, u: np.ndarray) -> np.ndarray:
    """(d, B_f) int64: floor((j + u) n / B_f), the draws' ranks before mapping to slots."""
    b = u.shape[1]
    return np.minimum(((np.arange(b) + u) * (n / b)).astype(np.int64), n - 1)


def _diagnose(states: np.ndarray, u: np.ndarray, got: np.ndarray) -> str:
    """A hint naming the likely mistake behind a wrong batch ``got`` ((d * B_f,) slots)."""
    n, d = states.shape
    b = u.shape[1]
    order = np.argsort(states, axis=0, kind="stable").T  # (d, n): row f sorts feature f

    def slots_of(ranks: np.ndarray) -> np.ndarray:
        return np.take_along_axis(order, ranks, axis=1).ravel()

    ranks = _plain_ranks(n, u)
    if np.array_equal(got, ranks.ravel()):
        return (
            "you returned the RANKS; map them to slots through feature f's sort order: "
            "order = np.argsort(states[:, f]); slots = order[ranks]"
        )
    if d > 1 and np.array_equal(got, slots_of(_plain_ranks(n, u.T.reshape(d, b)))):
        return "u has one row per feature: feature f's B_f uniforms are u[f], not u[:, f]"
    per_feature = got.reshape(d, b)
    values = np.take_along_axis(states, per_feature.T, axis=0).T  # (d, B_f): feature f's draws
    if (np.diff(values, axis=1) <= 0).all() and b > 1 and (np.diff(values, axis=1) < 0).any():
        return "ranks count from the SMALLEST value: sort ascending (np.argsort, not reversed)"
    width = n // b
    if width > 0 and n % b:
        narrow = (np.arange(b) * width + np.floor(u * width)).astype(np.int64)
        if np.array_equal(got, slots_of(narrow)):
            return (
                f"bins of the integer width n // B_f = {width} leave the top n % B_f ranks "
                "unreachable: use r_j = floor((j + u_j) * n / B_f) with the true ratio n / B_f"
            )
    return (
        "bin j of feature f is drawn at rank r_j = floor((j + u[f, j]) * n / B_f) (floor, "
        "not round or ceil) in feature f's ascending order; the batch lists feature 0's B_f "
        "draws first, bins in ascending order, then feature 1's, and so on"
    )


def check_rank_bin_batch(rank_bin_batch) -> None:
    """Check exercise 05.2: one draw per rank bin per feature, against ``QuantileMemory``.

    Each case gives the learner's function and the package's ``QuantileMemory`` the same states
    and the same uniforms ``u``; the value of feature ``f`` at each of the learner's draws must
    equal the package's draw for that bin (values, not slots: among tied values any slot is a
    correct draw). Cases: ``n`` divisible by ``B_f`` and not (n / B_f = 2.5), ``u`` at the
    bottom and the top of the bins (floor, not round), ``n = B_f`` (the whole memory, sorted),
    ties and a constant feature, fewer stored states than bins, and the paper's 2000 × 4 with
    16 bins per feature.

    Args:
        rank_bin_batch: the learner's function ``(states (n, d) float64, batch_size int,
            u (d, B_f) float64) -> (d * B_f,) int slots``.

    Raises:
        CheckFailed: naming the case, the expected and returned draws and the likely mistake.
    """
    check = Checker("05.2", "the rank-bin draw")
    for label, states, batch_size, u in _rank_bin_cases():
        n, d = states.shape
        b = batch_size // d
        got = call(check, label, rank_bin_batch, states.copy(), batch_size, u.copy())
        got_array = np.asarray(got)
        if got_array.shape != (d * b,):
            check.fail(
                label,
                f"expected {d * b} slots (d = {d} features × B_f = {b} bins), got shape "
                f"{got_array.shape}",
                "B_f = batch_size // d bins per feature, one draw per bin; return one flat "
                "array of slots, feature 0's first",
            )
        if got_array.dtype.kind not in "iu" or got_array.min() < 0 or got_array.max() >= n:
            check.fail(
                label,
                f"slots must be ints in [0, {n - 1}] (rows of states), got {got_array.tolist()}",
                "floor, not round: floor((j + u) * n / B_f) is at most n - 1 because u < 1; "
                "convert with .astype(int)",
            )
        expected = _package_batch(states, batch_size, u)  # (d * B_f, d) float32
        features = np.repeat(np.arange(d), b)
        got_values = states[got_array, features]
        expected_values = expected[np.arange(d * b), features].astype(np.float64)
        check.case(
            label + ": feature f's value at each draw",
            got_values,
            expected_values,
            hint=_diagnose(states, u, got_array),
            atol=0,
            rtol=0,
        )
    check.done()
