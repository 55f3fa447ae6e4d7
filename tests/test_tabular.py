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
    epsilon_greedy_probabilities,
    evaluate_policy,
    greedy_policy,
    maximisation_bias,
    optimal_actions,
    policy_agreement,
    policy_evaluation,
    q_learning,
    random_policy_observations,
    td_update,
    terminal_states,
    transition_arrays,
    uniform_policy,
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


# --- policy evaluation (Bellman expectation equation) ---------------------------------------


@pytest.mark.parametrize("gamma", [0.0, 0.5, 0.9])
def test_policy_evaluation_closed_forms_on_the_chain(gamma):
    # Always "go": V(0) = 5. Always "stay": V(0) = 1 / (1 - γ). Coin: V = 0.5(1 + γV) + 2.5.
    assert policy_evaluation(CHAIN, np.array([1, 1]), gamma).V[0] == pytest.approx(5.0)
    stay = policy_evaluation(CHAIN, np.array([0, 0]), gamma, theta=1e-13).V[0]
    assert stay == pytest.approx(1.0 / (1.0 - gamma), abs=1e-9)
    coin = policy_evaluation(CHAIN, uniform_policy(2, 2), gamma, theta=1e-13)
    assert coin.V[0] == pytest.approx(3.0 / (1.0 - 0.5 * gamma), abs=1e-9)
    assert coin.V[1] == 0.0
    np.testing.assert_allclose(coin.Q[0], [1.0 + gamma * coin.V[0], 5.0], atol=1e-9)


def test_policy_evaluation_of_the_optimal_policy_is_v_star():
    P = make_frozen_lake(is_slippery=True).unwrapped.P
    optimal = value_iteration(P, 0.95)
    evaluated = policy_evaluation(P, optimal.policy, 0.95)
    np.testing.assert_allclose(evaluated.V, optimal.V, atol=1e-8)
    # Any other policy is worth at most V*, the uniform random one much less from the start.
    random_values = policy_evaluation(P, uniform_policy(16, 4), 0.95).V
    assert np.all(random_values <= optimal.V + 1e-9)
    assert random_values[0] < 0.2 * optimal.V[0]
    assert np.all(np.diff(evaluated.deltas[5:]) <= 1e-12)  # contraction: the changes shrink


def test_policy_evaluation_of_the_random_policy_matches_a_linear_solve():
    P = make_frozen_lake(is_slippery=True).unwrapped.P
    T, R, D = transition_arrays(P)
    pi = uniform_policy(16, 4)
    gamma = 0.9
    T_pi = np.einsum("sa,sat->st", pi, T - D)
    exact = np.linalg.solve(np.eye(16) - gamma * T_pi, (pi * R).sum(axis=1))
    np.testing.assert_allclose(policy_evaluation(P, pi, gamma).V, exact, atol=1e-8)


@pytest.mark.parametrize(
    "policy, match",
    [
        (np.array([0, 2]), "policy"),
        (np.array([0.0, 1.0]), "policy"),
        (np.array([0, 1, 0]), "policy"),
        (np.array([[0.5, 0.6], [1.0, 0.0]]), "sum to 1"),
        (np.array([[1.5, -0.5], [1.0, 0.0]]), "probabilities"),
        (np.array([[np.nan, 1.0], [1.0, 0.0]]), "probabilities"),
        (np.ones((2, 3)) / 3, "policy"),
    ],
)
def test_policy_evaluation_rejects_bad_policies(policy, match):
    with pytest.raises(ValueError, match=match):
        policy_evaluation(CHAIN, policy, 0.9)


def test_policy_evaluation_bad_parameters_and_divergence():
    with pytest.raises(ValueError, match="gamma"):
        policy_evaluation(CHAIN, np.array([0, 0]), 1.5)
    with pytest.raises(ValueError, match="theta"):
        policy_evaluation(CHAIN, np.array([0, 0]), 0.5, theta=0.0)
    with pytest.raises(ValueError, match="max_sweeps"):
        policy_evaluation(CHAIN, np.array([0, 0]), 0.5, max_sweeps=0)
    with pytest.raises(RuntimeError, match="did not converge"):
        policy_evaluation(CHAIN, np.array([0, 0]), 1.0, max_sweeps=500)
    with pytest.raises(ValueError, match="n_actions"):
        uniform_policy(3, 0)


# --- the pieces of Q-learning ---------------------------------------------------------------


def test_td_update_terminal_truncated_and_copy():
    Q = np.array([[0.5, 0.0], [0.2, 0.8], [3.0, 9.0]])
    before = Q.copy()
    ordinary = td_update(Q, 0, 0, 0.0, 1, False, alpha=0.1, gamma=0.9)
    assert ordinary[0, 0] == pytest.approx(0.5 + 0.1 * (0.72 - 0.5))
    np.testing.assert_array_equal(Q, before)  # a copy: the input is unchanged
    np.testing.assert_array_equal(np.delete(ordinary.ravel(), 0), np.delete(Q.ravel(), 0))
    terminal = td_update(Q, 0, 1, 1.0, 2, True, alpha=0.5, gamma=0.9)
    assert terminal[0, 1] == pytest.approx(0.5)  # target = r: the 9.0 of state 2 is ignored
    with pytest.raises(ValueError, match="alpha"):
        td_update(Q, 0, 0, 0.0, 1, False, alpha=0.0, gamma=0.9)
    with pytest.raises(ValueError, match="Q"):
        td_update(np.zeros(3), 0, 0, 0.0, 1, False, alpha=0.1, gamma=0.9)


def test_epsilon_greedy_probabilities_share_ties():
    np.testing.assert_allclose(epsilon_greedy_probabilities(np.zeros(4), 0.0), [0.25] * 4)
    np.testing.assert_allclose(
        epsilon_greedy_probabilities(np.array([1.0, 3.0, 3.0]), 0.3), [0.1, 0.45, 0.45]
    )
    np.testing.assert_allclose(epsilon_greedy_probabilities(np.array([2.0, 1.0]), 1.0), [0.5, 0.5])
    with pytest.raises(ValueError, match="epsilon"):
        epsilon_greedy_probabilities(np.zeros(2), 1.5)
    with pytest.raises(ValueError, match="q_values"):
        epsilon_greedy_probabilities(np.array([np.nan, 0.0]), 0.1)


def test_q_learning_continues_from_an_initial_table():
    env = make_frozen_lake(is_slippery=False)
    first = q_learning(env, 400, 0.5, 0.9, 0.2, seed=0)
    table = first.Q.copy()
    more = q_learning(env, 20, 0.5, 0.9, 0.0, seed=1, initial_table=first.Q)
    np.testing.assert_array_equal(first.Q, table)  # copied, not modified
    assert np.all(more.returns == 1.0)  # the trained greedy policy walks to the goal at once
    fresh = q_learning(env, 20, 0.5, 0.9, 0.0, seed=1)
    assert fresh.returns.mean() < 1.0
    # Stages with a shared Generator continue one reproducible random stream.
    rng_a, rng_b = np.random.default_rng(7), np.random.default_rng(7)
    runs = []
    for rng in (rng_a, rng_b):
        Q = None
        for epsilon in (0.5, 0.1):
            Q = q_learning(env, 30, 0.5, 0.9, epsilon, seed=rng, initial_table=Q).Q
        runs.append(Q)
    np.testing.assert_array_equal(runs[0], runs[1])


@pytest.mark.parametrize(
    "table, match",
    [
        (np.zeros((16, 3)), "initial_table must have shape"),
        (np.zeros(16), "initial_table must have shape"),
        (np.full((16, 4), np.nan), "initial_table must hold finite"),
        (np.full((16, 4), np.inf), "initial_table must hold finite"),
        ([["a"] * 4] * 16, "initial_table"),
    ],
)
def test_q_learning_rejects_bad_initial_tables(table, match):
    with pytest.raises(ValueError, match=match):
        q_learning(make_frozen_lake(), 1, 0.1, 0.9, 0.1, seed=0, initial_table=table)


# --- maximisation bias (Sutton & Barto §6.7) ------------------------------------------------


def test_maximisation_bias_q_learning_prefers_left_double_does_not():
    q = maximisation_bias("q_learning", episodes=100, runs=400, seed=0)
    double = maximisation_bias("double_q_learning", episodes=100, runs=400, seed=0)
    assert q.left.shape == q.q_left.shape == (100,) and q.Q_A.shape == (400, 2)
    assert q.left[0] == pytest.approx(0.5, abs=0.1)  # all-zero table: a tie, broken at random
    assert q.left[10:40].mean() > 0.8  # far above the 5% of the optimal ε-greedy policy
    assert double.left[10:40].mean() < 0.45
    assert double.left[-20:].mean() < 0.15
    assert q.q_left[10:40].mean() > 0.0 > -0.1  # overestimated: its true value is -0.1
    assert double.q_left[10:40].mean() < q.q_left[10:40].mean()
    again = maximisation_bias("double_q_learning", episodes=100, runs=400, seed=0)
    np.testing.assert_array_equal(again.left, double.left)


def test_maximisation_bias_without_noise_has_no_bias():
    # With deterministic rewards no estimate of B is ever above its true value -0.1 once tried
    # (untried ones stay at 0): Q(A, left) never goes positive and left dies out.
    q = maximisation_bias("q_learning", episodes=60, runs=300, reward_std=0.0, seed=0)
    assert q.left[-20:].mean() < 0.1
    np.testing.assert_array_less(q.q_left[5:], 1e-12)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"method": "sarsa"}, "method"),
        ({"episodes": 0}, "episodes"),
        ({"runs": 1.5}, "runs"),
        ({"n_b_actions": 0}, "n_b_actions"),
        ({"alpha": 0.0}, "alpha"),
        ({"epsilon": 2.0}, "epsilon"),
        ({"reward_std": -1.0}, "reward_std"),
        ({"reward_mean": float("nan")}, "reward_mean"),
    ],
)
def test_maximisation_bias_bad_parameters(kwargs, name):
    with pytest.raises(ValueError, match=name):
        maximisation_bias(**({"episodes": 2, "runs": 2} | kwargs))
