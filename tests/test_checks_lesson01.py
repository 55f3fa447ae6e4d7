"""Tests of dqn_lessons.checks.lesson01: the reference solutions pass, typical mistakes fail."""

from __future__ import annotations

import numpy as np
import pytest

from dqn_lessons.checks import CheckFailed, ExerciseNotDone, exercise, lesson01

# --- reference solutions (the same code as in notebooks/01_bellman_value_iteration.ipynb) ----


@exercise("01.1", "the one-step backup of V")
def backup_value(P, V, s, a, gamma):
    return sum(p * (r + gamma * (1.0 - done) * V[s2]) for p, s2, r, done in P[s][a])


@exercise("01.2", "iterative policy evaluation")
def iterative_policy_evaluation(P, pi, gamma, theta):
    V = np.zeros(len(P))
    while True:
        V_new = np.array([sum(pi[s, a] * backup_value(P, V, s, a, gamma) for a in P[s]) for s in P])
        delta = np.max(np.abs(V_new - V))
        V = V_new
        if delta < theta:
            return V


@exercise("01.3", "one sweep of value iteration")
def value_iteration_sweep(P, V, gamma):
    return np.array([max(backup_value(P, V, s, a, gamma) for a in P[s]) for s in P])


def test_reference_solutions_pass(capsys):
    lesson01.check_backup_value(backup_value)
    lesson01.check_iterative_policy_evaluation(iterative_policy_evaluation)
    lesson01.check_value_iteration_sweep(value_iteration_sweep)
    out = capsys.readouterr().out
    assert out.count("checks passed ✓") == 3


def test_in_place_policy_evaluation_is_accepted_too():
    # Gauss–Seidel sweeps converge to the same V^π: a correct answer, not a mistake.
    def gauss_seidel(P, pi, gamma, theta):
        V = np.zeros(len(P))
        while True:
            delta = 0.0
            for s in P:
                new = sum(pi[s, a] * backup_value(P, V, s, a, gamma) for a in P[s])
                delta = max(delta, abs(new - V[s]))
                V[s] = new
            if delta < theta:
                return V

    lesson01.check_iterative_policy_evaluation(gauss_seidel)


def test_unfinished_functions_say_so():
    @exercise("01.1", "the one-step backup of V")
    def unfinished(*args):
        raise NotImplementedError()

    for check in (
        lesson01.check_backup_value,
        lesson01.check_iterative_policy_evaluation,
        lesson01.check_value_iteration_sweep,
    ):
        with pytest.raises(ExerciseNotDone, match="01.1"):
            check(unfinished)
    # A later exercise built on an unfinished one names the unfinished one.
    with pytest.raises(ExerciseNotDone, match="01.1"):
        lesson01.check_value_iteration_sweep(
            lambda P, V, gamma: np.array([unfinished(P, V, s, 0, gamma) for s in P])
        )


# --- 01.1 typical wrong answers ---------------------------------------------------------------


def backup_ignoring_done(P, V, s, a, gamma):
    return sum(p * (r + gamma * V[s2]) for p, s2, r, _ in P[s][a])


def backup_without_probabilities(P, V, s, a, gamma):
    return sum(r + gamma * (1.0 - done) * V[s2] for _, s2, r, done in P[s][a])


def backup_with_current_state(P, V, s, a, gamma):
    return sum(p * (r + gamma * (1.0 - done) * V[s]) for p, _, r, done in P[s][a])


def backup_discounting_reward(P, V, s, a, gamma):
    return sum(p * gamma * (r + (1.0 - done) * V[s2]) for p, s2, r, done in P[s][a])


def backup_raising(P, V, s, a, gamma):
    return P[s][a][0][7]


@pytest.mark.parametrize(
    "wrong, case, hint",
    [
        (backup_ignoring_done, "state 14", "done"),
        (backup_without_probabilities, "start state 0", "probability p"),
        (backup_with_current_state, "start state 0", "next state s2"),
        (backup_discounting_reward, "start state 0", "discounts only the future"),
        (backup_raising, "start state 0", "raised IndexError"),
    ],
)
def test_backup_rejects(wrong, case, hint):
    with pytest.raises(CheckFailed, match="01.1") as info:
        lesson01.check_backup_value(wrong)
    assert case in str(info.value) and hint in str(info.value)


# --- 01.2 typical wrong answers ---------------------------------------------------------------


def evaluation_with_max(P, pi, gamma, theta):
    V = np.zeros(len(P))
    while True:
        V_new = np.array([max(backup_value(P, V, s, a, gamma) for a in P[s]) for s in P])
        delta = np.max(np.abs(V_new - V))
        V = V_new
        if delta < theta:
            return V


def evaluation_unweighted(P, pi, gamma, theta):
    V = np.zeros(len(P))
    while True:
        V_new = np.array([np.mean([backup_value(P, V, s, a, gamma) for a in P[s]]) for s in P])
        delta = np.max(np.abs(V_new - V))
        V = V_new
        if delta < theta:
            return V


def evaluation_one_sweep(P, pi, gamma, theta):
    V = np.zeros(len(P))
    return np.array([sum(pi[s, a] * backup_value(P, V, s, a, gamma) for a in P[s]) for s in P])


def evaluation_loose(P, pi, gamma, theta):
    return iterative_policy_evaluation(P, pi, gamma, 1e-2)


@pytest.mark.parametrize(
    "wrong, case, hint",
    [
        (evaluation_with_max, "fair-coin", "this is V*"),
        (evaluation_unweighted, "always stay", "probability π(a|s)"),
        (evaluation_one_sweep, "fair-coin", "one sweep is not enough"),
        (evaluation_loose, "fair-coin", "stop when"),
    ],
)
def test_policy_evaluation_rejects(wrong, case, hint):
    with pytest.raises(CheckFailed, match="01.2") as info:
        lesson01.check_iterative_policy_evaluation(wrong)
    assert case in str(info.value) and hint in str(info.value)


# --- 01.3 typical wrong answers ---------------------------------------------------------------


def sweep_mean(P, V, gamma):
    return np.array([np.mean([backup_value(P, V, s, a, gamma) for a in P[s]]) for s in P])


def sweep_in_place(P, V, gamma):
    for s in P:
        V[s] = max(backup_value(P, V, s, a, gamma) for a in P[s])
    return V


def sweep_in_place_on_a_copy(P, V, gamma):
    return sweep_in_place(P, V.copy(), gamma)


def sweep_returning_q(P, V, gamma):
    return np.array([[backup_value(P, V, s, a, gamma) for a in P[s]] for s in P])


def sweep_argmax(P, V, gamma):
    return np.array([np.argmax([backup_value(P, V, s, a, gamma) for a in P[s]]) for s in P])


@pytest.mark.parametrize(
    "wrong, case, hint",
    [
        (sweep_mean, "first sweep", "not the mean"),
        (sweep_in_place, "V is left unchanged", "build a new array"),
        (sweep_in_place_on_a_copy, "a sweep from random V", "from the old V"),
        (sweep_returning_q, "first sweep", "not Q"),
        (sweep_argmax, "first sweep", "not the best action"),
    ],
)
def test_sweep_rejects(wrong, case, hint):
    with pytest.raises(CheckFailed, match="01.3") as info:
        lesson01.check_value_iteration_sweep(wrong)
    assert case in str(info.value) and hint in str(info.value)
