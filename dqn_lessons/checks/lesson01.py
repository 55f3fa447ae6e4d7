"""Checks of lesson 01 (the Bellman equations, policy evaluation and value iteration).

The learner writes three functions on gymnasium's toy-text table
``P[s][a] = [(p, s2, r, done), ...]``:

* 01.1 ``backup_value(P, V, s, a, gamma)``: the one-step look-ahead
  ``Σ p · (r + γ (1 - done) V[s2])`` for one state and action;
* 01.2 ``iterative_policy_evaluation(P, pi, gamma, theta)``: sweeps of the Bellman
  *expectation* backup ``V(s) <- Σ_a π(a|s) backup_value(s, a)`` until the largest change is
  below ``theta``;
* 01.3 ``value_iteration_sweep(P, V, gamma)``: one sweep of the Bellman *optimality* backup
  ``V_new(s) = max_a backup_value(s, a)``, every new value computed from the old ``V``.

Each check compares with :mod:`dqn_lessons.tabular` (``bellman_backup``, ``policy_evaluation``),
on FrozenLake and on small hand-made tables with a closed form, including the edge cases of the
lesson: a transition marked ``done`` (no future value), repeated outcomes, γ = 0 and γ = 1.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dqn_lessons.checks import Checker, call
from dqn_lessons.envs import make_frozen_lake
from dqn_lessons.tabular import (
    bellman_backup,
    policy_evaluation,
    transition_arrays,
    uniform_policy,
    value_iteration,
)

__all__ = ["check_backup_value", "check_iterative_policy_evaluation", "check_value_iteration_sweep"]

# Hand-made tables with a closed form.
# CHAIN: in state 0, action 0 pays 1 and stays, action 1 pays 5 and ends; state 1 is terminal.
CHAIN = {
    0: {0: [(1.0, 0, 1.0, False)], 1: [(1.0, 1, 5.0, True)]},
    1: {0: [(1.0, 1, 0.0, True)], 1: [(1.0, 1, 0.0, True)]},
}
# MIXED: one action with a repeated outcome (two entries for the same next state add up).
MIXED = {
    0: {0: [(0.25, 1, 2.0, False), (0.25, 1, 2.0, False), (0.5, 0, -1.0, False)]},
    1: {0: [(1.0, 1, 0.0, True)]},
}
# LINE: 2 -> 1 -> 0 -> end (reward 1). From V = 0 one synchronous sweep gives [1, 0, 0];
# updating V in place, state by state, would already carry the reward back to states 1 and 2.
LINE = {
    0: {0: [(1.0, 0, 1.0, True)], 1: [(1.0, 0, 1.0, True)]},
    1: {0: [(1.0, 0, 0.0, False)], 1: [(1.0, 1, 0.0, False)]},
    2: {0: [(1.0, 1, 0.0, False)], 1: [(1.0, 2, 0.0, False)]},
}

_DONE_HINT = (
    "a transition marked done ends the episode: it adds its reward but no γ·V(s′) — "
    "multiply γ·V[s2] by (1 - done)."
)


def _slippery_lake():
    return make_frozen_lake(is_slippery=True).unwrapped.P


def _random_values(n_states: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.0, 1.0, n_states)


def _match(got, candidates: list[tuple[np.ndarray | float, str]], default: str) -> str:
    """The hint of the first known wrong answer that ``got`` equals, else ``default``."""
    try:
        got_array = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return default
    for value, hint in candidates:
        value = np.asarray(value, dtype=float)
        if got_array.shape == value.shape and np.allclose(got_array, value, atol=1e-6):
            return hint
    return default


def _backup_without_done(P, V, s, a, gamma) -> float:
    return sum(p * (r + gamma * V[s2]) for p, s2, r, _ in P[s][a])


def check_backup_value(backup_value: Callable) -> None:
    """Check exercise 01.1, the one-step look-ahead ``Q(s, a) = Σ p · (r + γ (1 - done) V[s2])``.

    Cases: the slippery lake's start (three outcomes, random V), the cell next to the goal
    (an outcome that is done with reward 1, while V[goal] is set to 5), a hole, a hand-made
    action with a repeated outcome and a negative reward, and γ = 0. Expected values come from
    ``dqn_lessons.tabular.bellman_backup``.

    Args:
        backup_value: the learner's function ``backup_value(P, V, s, a, gamma) -> float``.

    Raises:
        CheckFailed: naming the case, the expected and returned value and a hint.
    """
    check = Checker("01.1", "the one-step backup of V")
    lake = _slippery_lake()
    V = _random_values(16, seed=1)
    V[[5, 7, 11, 12, 15]] = 5.0  # terminal cells get a large value: a done outcome must ignore it
    cases = [
        ("start state 0, action 2 (right), slippery lake, random V, γ = 0.9", lake, V, 0, 2, 0.9),
        (
            "state 14, action 2 (right): one outcome reaches the goal (done, r = 1)",
            lake,
            V,
            14,
            2,
            0.9,
        ),
        ("state 5 (a hole): its only outcome is done, V[5] = 5", lake, V, 5, 1, 0.9),
        (
            "hand-made: a repeated outcome and a negative reward, γ = 0.5",
            MIXED,
            np.array([1.0, 4.0]),
            0,
            0,
            0.5,
        ),
        ("γ = 0: only the expected immediate reward is left", lake, V, 14, 1, 0.0),
    ]
    for label, P, values, s, a, gamma in cases:
        expected = float(bellman_backup(transition_arrays(P), values, gamma)[s, a])
        got = call(check, label, backup_value, P, values.copy(), s, a, gamma)
        wrong = [
            (_backup_without_done(P, values, s, a, gamma), _DONE_HINT),
            (
                sum(r + gamma * V2 for _, V2, r in ((p, values[s2], r) for p, s2, r, _ in P[s][a])),
                "weight every outcome by its probability p (the sum over outcomes is an average).",
            ),
            (
                sum(p * (r + gamma * (1 - done) * values[s]) for p, _, r, done in P[s][a]),
                "the future value is V of the next state s2 of each outcome, not V[s].",
            ),
            (
                sum(p * gamma * (r + (1 - done) * values[s2]) for p, s2, r, done in P[s][a]),
                "γ discounts only the future value V(s′), not the immediate reward r.",
            ),
        ]
        check.case(
            label,
            got,
            expected,
            hint=_match(got, wrong, "compute Σ over P[s][a] of p * (r + γ (1 - done) V[s2])."),
        )
    check.done()


def check_iterative_policy_evaluation(iterative_policy_evaluation: Callable) -> None:
    """Check exercise 01.2, iterative policy evaluation (the Bellman expectation equation).

    The learner's function is called as ``iterative_policy_evaluation(P, pi, gamma, theta)``
    with ``pi`` a ``float[S, A]`` table of probabilities ``π(a|s)`` and ``theta = 1e-10``, and
    must return ``V^π`` (``float[S]``). Cases: the two-state chain with a fair-coin policy
    (closed form 3 / (1 − γ/2)) and with "always stay" (1 / (1 − γ)), the uniform random policy
    on the slippery lake at γ = 0.9 and γ = 1, and a deterministic route on the non-slippery
    lake (γ^5 at the start). Expected values come from ``dqn_lessons.tabular.policy_evaluation``.

    Args:
        iterative_policy_evaluation: the learner's function.

    Raises:
        CheckFailed: naming the case, the expected and returned values and a hint.
    """
    check = Checker("01.2", "iterative policy evaluation")
    lake = _slippery_lake()
    still = make_frozen_lake(is_slippery=False).unwrapped.P
    route = np.zeros((16, 4))
    route[np.arange(16), [1, 0, 0, 0, 1, 0, 0, 0, 2, 1, 1, 0, 0, 2, 2, 0]] = 1.0  # 0 ↓↓→↓→→ goal
    stay = np.array([[1.0, 0.0], [1.0, 0.0]])
    cases = [
        (
            "chain, fair-coin policy π = [0.5, 0.5], γ = 0.5 (closed form V(0) = 4)",
            CHAIN,
            uniform_policy(2, 2),
            0.5,
        ),
        (
            "chain, deterministic policy 'always stay' (one-hot π), γ = 0.9 (V(0) = 10)",
            CHAIN,
            stay,
            0.9,
        ),
        ("uniform random policy on the slippery lake, γ = 0.9", lake, uniform_policy(16, 4), 0.9),
        (
            "deterministic route on the non-slippery lake, γ = 0.9 (V(start) = 0.9^5)",
            still,
            route,
            0.9,
        ),
        (
            "uniform random policy on the slippery lake, γ = 1 (V = probability of reaching the goal)",
            lake,
            uniform_policy(16, 4),
            1.0,
        ),
    ]
    for label, P, pi, gamma in cases:
        expected = policy_evaluation(P, pi, gamma, theta=1e-12).V
        got = call(check, label, iterative_policy_evaluation, P, pi.copy(), gamma, 1e-10)
        arrays = transition_arrays(P)
        n_actions = arrays.R.shape[1]
        one_sweep = np.sum(pi * bellman_backup(arrays, np.zeros(len(P)), gamma), axis=1)
        wrong = [
            (
                policy_evaluation(P, uniform_policy(len(P), n_actions), gamma, theta=1e-12).V,
                "weight each action's backup by the policy's probability π(a|s), not equally.",
            ),
            (
                one_sweep,
                "repeat the sweep until the largest change max_s |V_new − V| is below "
                "theta (one sweep is not enough).",
            ),
        ]
        if gamma < 1.0:  # V* exists: a max over actions is value iteration, not evaluation
            wrong.insert(
                0,
                (
                    value_iteration(P, gamma, theta=1e-12).V,
                    "this is V* (a max over actions): policy evaluation averages over "
                    "the policy's actions, Σ_a π(a|s) · backup.",
                ),
            )
        check.case(
            label,
            got,
            expected,
            atol=1e-6,
            hint=_match(
                got,
                wrong,
                "each sweep: V_new[s] = Σ_a pi[s, a] · "
                "backup_value(P, V, s, a, gamma); stop when max |V_new − V| < theta.",
            ),
        )
    check.done()


def check_value_iteration_sweep(value_iteration_sweep: Callable) -> None:
    """Check exercise 01.3, one sweep of value iteration (the Bellman optimality backup).

    ``value_iteration_sweep(P, V, gamma)`` must return ``V_new[s] = max_a backup(s, a)`` for
    every state, each computed from the *old* ``V`` (a synchronous sweep, as the package and
    the convergence proof do), without modifying ``V``. Cases: the first sweep from V = 0 on the
    slippery lake, a sweep from random values, γ = 0, and a three-state line where an in-place
    update would already carry the reward two states back. Expected values are
    ``bellman_backup(transition_arrays(P), V, gamma).max(axis=1)``.

    Args:
        value_iteration_sweep: the learner's function ``(P, V, gamma) -> float[S]``.

    Raises:
        CheckFailed: naming the case, the expected and returned values and a hint.
    """
    check = Checker("01.3", "one sweep of value iteration")
    lake = _slippery_lake()
    V = _random_values(16, seed=3)
    cases = [
        ("first sweep from V = 0, slippery lake, γ = 0.99", lake, np.zeros(16), 0.99),
        ("a sweep from random V, slippery lake, γ = 0.9", lake, V, 0.9),
        ("γ = 0 (the best expected immediate reward)", lake, V, 0.0),
        (
            "line 2 → 1 → 0 → end, from V = 0, γ = 0.9 (new values from the OLD V only)",
            LINE,
            np.zeros(3),
            0.9,
        ),
    ]
    for label, P, values, gamma in cases:
        arrays = transition_arrays(P)
        Q = bellman_backup(arrays, values, gamma)
        expected = Q.max(axis=1)
        given = values.copy()
        got = call(check, label, value_iteration_sweep, P, given, gamma)
        in_place = values.copy()
        for s in range(len(P)):
            in_place[s] = bellman_backup(arrays, in_place, gamma)[s].max()
        wrong = [
            (Q, "return one value per state, V_new = max over actions (shape (S,)), not Q."),
            (Q.mean(axis=1), "value iteration takes the max over actions, not the mean."),
            (Q.argmax(axis=1), "return the best value max_a, not the best action argmax_a."),
            (
                in_place,
                "compute every new value from the old V: fill a new array V_new and "
                "leave V untouched during the sweep (no in-place update).",
            ),
        ]
        check.case(
            label,
            got,
            expected,
            hint=_match(got, wrong, "V_new[s] = max over a of backup_value(P, V, s, a, gamma)."),
        )
        check.ok(
            f"{label}: V is left unchanged",
            np.array_equal(given, values),
            "your function changed the V it was given",
            hint="build a new array (e.g. np.zeros_like(V)) instead of writing into V.",
        )
    check.done()
