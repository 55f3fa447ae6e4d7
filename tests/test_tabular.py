"""Tests of dqn_lessons.tabular: value iteration, Q-learning and their helpers."""

from __future__ import annotations

import numpy as np
import pytest

from dqn_lessons.envs import make_cartpole, make_frozen_lake
from dqn_lessons.tabular import (
    CARTPOLE_BOUNDS,
    bellman_backup,
    count_visited_cells,
    discretise,
    evaluate_policy,
    greedy_policy,
    optimal_actions,
    policy_agreement,
    q_learning,
    random_policy_observations,
    terminal_states,
    transition_arrays,
    value_iteration,
)

# Two-state chain with a closed form. In state 0, action 0 ("stay") pays 1 and stays,
# action 1 ("go") pays 5 and ends the episode. State 1 is absorbing and terminal.
# V(0) = max(1 / (1 - γ), 5): staying forever is worth 1/(1-γ).
CHAIN = {
    0: {0: [(1.0, 0, 1.0, False)], 1: [(1.0, 1, 5.0, True)]},
    1: {0: [(1.0, 1, 0.0, True)], 1: [(1.0, 1, 0.0, True)]},
}


@pytest.fixture(scope="module")
def lake_p():
    return make_frozen_lake(is_slippery=False).unwrapped.P


@pytest.mark.parametrize("gamma, value, action", [(0.5, 5.0, 1), (0.9, 10.0, 0), (0.0, 5.0, 1)])
def test_value_iteration_closed_form(gamma, value, action):
    result = value_iteration(CHAIN, gamma, theta=1e-12)
    assert result.V[0] == pytest.approx(value, abs=1e-9)
    assert result.V[1] == 0.0
    assert result.policy[0] == action
    np.testing.assert_allclose(result.Q[0], [1.0 + gamma * result.V[0], 5.0], atol=1e-9)
    assert result.policy.dtype == np.int64


def test_value_iteration_stochastic_closed_form():
    # From 0: with probability q reach the goal (+1, done), else stay. V = q / (1 - γ(1 - q)).
    q, gamma = 0.25, 0.8
    P = {0: {0: [(q, 1, 1.0, True), (1 - q, 0, 0.0, False)]}, 1: {0: [(1.0, 1, 0.0, True)]}}
    result = value_iteration(P, gamma, theta=1e-13)
    assert result.V[0] == pytest.approx(q / (1 - gamma * (1 - q)), abs=1e-10)


def test_done_transition_does_not_bootstrap():
    # The done transition lands in a state with a large value; it must not be counted.
    P = {0: {0: [(1.0, 1, 0.0, True)]}, 1: {0: [(1.0, 1, 1.0, False)]}}
    arrays = transition_arrays(P)
    Q = bellman_backup(arrays, np.array([0.0, 100.0]), gamma=0.9)
    assert Q[0, 0] == 0.0
    assert Q[1, 0] == pytest.approx(1.0 + 90.0)


def test_transition_arrays_sum_repeated_outcomes():
    T, R, D = transition_arrays(make_frozen_lake(is_slippery=True).unwrapped.P)
    assert T.shape == (16, 4, 16) and R.shape == (16, 4) and D.shape == (16, 4, 16)
    np.testing.assert_allclose(T.sum(axis=2), 1.0)
    assert T[0, 0, 0] == pytest.approx(2 / 3)  # left from the corner: two of three slips stay
    assert R[14, 2] == pytest.approx(1 / 3)  # right next to the goal reaches it 1/3 of the time
    assert np.all(D <= T + 1e-12)


def test_frozen_lake_non_slippery_greedy_policy_reaches_goal(lake_p):
    env = make_frozen_lake(is_slippery=False)
    result = value_iteration(lake_p, gamma=0.9)
    assert np.all(evaluate_policy(env, result.policy, episodes=3, seed=0) == 1.0)
    # The goal is 6 moves away, so V(start) = γ^5 (the reward comes on the 6th move).
    assert result.V[0] == pytest.approx(0.9**5)


def test_deltas_decrease_and_end_below_theta():
    P = make_frozen_lake(is_slippery=True).unwrapped.P
    result = value_iteration(P, gamma=0.95, theta=1e-8)
    assert result.deltas.ndim == 1 and len(result.deltas) > 10
    assert result.deltas[-1] < 1e-8
    assert np.all(result.deltas[:-1] >= 1e-8)
    assert np.all(np.diff(result.deltas[5:]) <= 1e-15)  # monotone once the values have started


def test_gamma_one_converges_on_frozen_lake():
    result = value_iteration(make_frozen_lake(is_slippery=True).unwrapped.P, gamma=1.0, theta=1e-8)
    assert 0.5 < result.V[0] <= 1.0  # a success probability


def test_gamma_one_without_convergence_raises():
    loop = {0: {0: [(1.0, 0, 1.0, False)]}}
    with pytest.raises(RuntimeError, match="did not converge"):
        value_iteration(loop, gamma=1.0, max_sweeps=50)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"gamma": 1.5}, "gamma"),
        ({"gamma": -0.1}, "gamma"),
        ({"gamma": float("nan")}, "gamma"),
        ({"gamma": 0.9, "theta": 0.0}, "theta"),
        ({"gamma": 0.9, "theta": -1.0}, "theta"),
        ({"gamma": 0.9, "max_sweeps": 0}, "max_sweeps"),
    ],
)
def test_value_iteration_bad_parameters(kwargs, name):
    with pytest.raises(ValueError, match=name):
        value_iteration(CHAIN, **kwargs)


@pytest.mark.parametrize(
    "P, match",
    [
        ({0: {0: [(0.5, 0, 0.0, False)]}}, "sum to 1"),
        ({0: {0: [(1.5, 0, 0.0, False), (-0.5, 0, 0.0, False)]}}, r"\[0, 1\]"),
        ({0: {0: [(1.0, 3, 0.0, False)]}}, "next state"),
        ({0: {0: [(1.0, 0, float("inf"), False)]}}, "finite"),
        ({0: {0: []}}, "at least one"),
        ({1: {0: [(1.0, 1, 0.0, False)]}}, "states 0"),
        ({0: {0: [(1.0, 1, 0.0, True)]}, 1: {1: [(1.0, 1, 0.0, True)]}}, "actions"),
        ({}, "P"),
    ],
)
def test_bad_transition_tables(P, match):
    with pytest.raises(ValueError, match=match):
        value_iteration(P, gamma=0.9)
    with pytest.raises(ValueError, match="P"):
        transition_arrays(P)


def test_greedy_policy_optimal_actions_and_agreement():
    Q = np.array([[0.0, 2.0, 2.0], [1.0, 0.0, 0.0]])
    assert greedy_policy(Q).tolist() == [1, 0]
    mask = optimal_actions(Q)
    assert mask.tolist() == [[False, True, True], [True, False, False]]
    assert policy_agreement(np.array([2, 0]), mask) == 1.0
    assert policy_agreement(np.array([2, 0]), greedy_policy(Q)) == 0.5
    assert policy_agreement(np.array([2, 1]), np.array([2, 0]), states=np.array([True, False])) == 1
    with pytest.raises(ValueError, match="reference"):
        policy_agreement(np.array([0, 1]), np.array([0, 1, 2]))
    with pytest.raises(ValueError, match="Q"):
        greedy_policy(np.zeros(3))


def test_terminal_states_of_frozen_lake(lake_p):
    assert np.flatnonzero(terminal_states(lake_p)).tolist() == [5, 7, 11, 12, 15]


def test_q_learning_is_deterministic_given_a_seed():
    runs = [
        q_learning(make_frozen_lake(is_slippery=True), 200, 0.2, 0.95, 0.3, seed=123)
        for _ in range(2)
    ]
    np.testing.assert_array_equal(runs[0].Q, runs[1].Q)
    np.testing.assert_array_equal(runs[0].returns, runs[1].returns)
    other = q_learning(make_frozen_lake(is_slippery=True), 200, 0.2, 0.95, 0.3, seed=124)
    assert not np.array_equal(other.Q, runs[0].Q)


def test_q_learning_does_not_touch_global_rngs():
    import random

    # Reading the legacy global state is the point here: nothing may draw from it.
    numpy_state = np.random.get_state()[1].copy()  # noqa: NPY002
    python_state = random.getstate()
    q_learning(make_frozen_lake(), 20, 0.5, 0.9, 0.5, seed=0)
    np.testing.assert_array_equal(np.random.get_state()[1], numpy_state)  # noqa: NPY002
    assert random.getstate() == python_state


def test_q_learning_learns_non_slippery_lake(lake_p):
    env = make_frozen_lake(is_slippery=False)
    gamma = 0.9
    learned = q_learning(env, 1500, alpha=0.5, gamma=gamma, epsilon=0.2, seed=0)
    policy = greedy_policy(learned.Q)
    assert np.all(evaluate_policy(env, policy, episodes=2, seed=1) == 1.0)
    assert learned.returns[-200:].mean() > 0.5
    # Along the greedy path from the start, every action is optimal for value iteration.
    optimal = optimal_actions(value_iteration(lake_p, gamma).Q)
    state, path = 0, []
    while state != 15:
        path.append(state)
        state = max(s2 for _, s2, _, _ in lake_p[state][int(policy[state])])  # deterministic
        assert len(path) < 16
    assert policy_agreement(policy, optimal, states=np.array(path)) == 1.0
    # A deterministic lake: the learned values on the path are close to the optimal ones.
    V_star = value_iteration(lake_p, gamma).V
    np.testing.assert_allclose(learned.Q.max(axis=1)[path], V_star[path], atol=0.05)


def test_q_learning_bootstraps_through_truncation_but_not_termination():
    # A 1-step time limit: every episode is truncated in state 1 or 4 (or terminated nowhere).
    import gymnasium as gym

    env = gym.make("FrozenLake-v1", is_slippery=False, max_episode_steps=1)
    result = q_learning(env, 50, alpha=1.0, gamma=0.5, epsilon=1.0, seed=0, q_init=1.0)
    # Right (2) from 0 lands in 1 whose untouched entries are 1.0: target = 0 + 0.5 * 1.
    assert result.Q[0, 2] == pytest.approx(0.5)
    # Falling in a hole terminates: the target is the reward 0 only.
    hole_env = make_frozen_lake(is_slippery=False)
    hole = q_learning(hole_env, 300, alpha=1.0, gamma=0.5, epsilon=1.0, seed=0, q_init=1.0)
    assert hole.Q[4, 2] == 0.0  # right from state 4 falls into hole 5


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"alpha": 0.0}, "alpha"),
        ({"alpha": 1.1}, "alpha"),
        ({"gamma": 2.0}, "gamma"),
        ({"epsilon": -0.5}, "epsilon"),
        ({"epsilon": 1.5}, "epsilon"),
        ({"episodes": 0}, "episodes"),
        ({"episodes": 2.5}, "episodes"),
        ({"q_init": float("nan")}, "q_init"),
        ({"seed": -1}, "seed"),
    ],
)
def test_q_learning_bad_parameters(kwargs, name):
    params = {"episodes": 5, "alpha": 0.1, "gamma": 0.9, "epsilon": 0.1} | kwargs
    with pytest.raises(ValueError, match=name):
        q_learning(make_frozen_lake(), **params)


def test_q_learning_rejects_continuous_env():
    with pytest.raises(ValueError, match="env"):
        q_learning(make_cartpole(), 1, 0.1, 0.9, 0.1, seed=0)


def test_discretise_and_count_cells():
    bounds = np.array([[0.0, 1.0], [0.0, 1.0]])
    cells = discretise(np.array([[0.0, 0.0], [0.99, 0.0], [0.0, 0.99], [5.0, -5.0]]), 4, bounds)
    assert cells.tolist() == [0, 12, 3, 12]  # out-of-range values are clipped
    assert count_visited_cells(np.array([[0.1, 0.1], [0.12, 0.1]]), 4, bounds) == 1
    with pytest.raises(ValueError, match="bins"):
        discretise(np.zeros((1, 2)), 0, bounds)
    with pytest.raises(ValueError, match="bounds"):
        discretise(np.zeros((1, 3)), 2, bounds)


def test_random_cartpole_visits_few_of_many_cells():
    observations = random_policy_observations(make_cartpole(), 2000, seed=0)
    assert observations.shape == (2000, 4)
    np.testing.assert_array_equal(
        observations, random_policy_observations(make_cartpole(), 2000, seed=0)
    )
    coarse = count_visited_cells(observations, 2, CARTPOLE_BOUNDS)
    fine = count_visited_cells(observations, 10, CARTPOLE_BOUNDS)
    assert coarse <= 16 and coarse < fine < 0.1 * 10**4
