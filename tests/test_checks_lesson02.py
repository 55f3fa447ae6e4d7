"""Tests of dqn_lessons.checks.lesson02: the reference solutions pass, typical mistakes fail."""

from __future__ import annotations

import numpy as np
import pytest

from dqn_lessons.checks import CheckFailed, ExerciseNotDone, exercise, lesson02

# --- reference solutions (the same code as in notebooks/02_q_learning.ipynb) ------------------


@exercise("02.1", "the TD update")
def td_update(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):
    target = r + gamma * (1.0 - terminated) * np.max(Q[s_next])
    Q = Q.copy()
    Q[s, a] += alpha * (target - Q[s, a])
    return Q


@exercise("02.2", "ε-greedy with random tie-breaking")
def epsilon_greedy(q_values, epsilon, rng):
    if rng.random() < epsilon:
        return int(rng.integers(len(q_values)))
    best = np.flatnonzero(q_values == q_values.max())
    return int(best[rng.integers(len(best))])


@exercise("02.3", "the Q-learning episode loop")
def q_learning_episode(env, Q, alpha, gamma, epsilon, rng):
    state, _ = env.reset()
    episode_return = 0.0
    while True:
        action = epsilon_greedy(Q[state], epsilon, rng)
        next_state, reward, terminated, truncated, _ = env.step(action)
        Q = td_update(Q, state, action, reward, next_state, terminated, truncated, alpha, gamma)
        episode_return += reward
        state = next_state
        if terminated or truncated:
            return Q, episode_return


def test_reference_solutions_pass(capsys):
    lesson02.check_td_update(td_update)
    lesson02.check_epsilon_greedy(epsilon_greedy)
    lesson02.check_q_learning_episode(q_learning_episode)
    assert capsys.readouterr().out.count("checks passed ✓") == 3


def test_other_correct_answers_pass_too():
    # rng.choice instead of rng.integers, an in-place loop with a for loop: other random draws.
    def epsilon_greedy_choice(q_values, epsilon, rng):
        greedy = rng.choice(np.flatnonzero(q_values == np.max(q_values)))
        explore = rng.choice(len(q_values))
        return int(explore if rng.random() < epsilon else greedy)

    def episode_in_place(env, Q, alpha, gamma, epsilon, rng):
        state, _ = env.reset()
        total, done = 0.0, False
        while not done:
            action = epsilon_greedy_choice(Q[state], epsilon, rng)
            state2, reward, terminated, truncated, _ = env.step(action)
            best_next = 0.0 if terminated else Q[state2].max()
            Q[state, action] += alpha * (reward + gamma * best_next - Q[state, action])
            total += reward
            state, done = state2, terminated or truncated
        return Q, total

    lesson02.check_epsilon_greedy(epsilon_greedy_choice)
    lesson02.check_q_learning_episode(episode_in_place)


@pytest.mark.parametrize("seed", range(6))
def test_statistical_cases_pass_for_other_random_streams(seed, monkeypatch):
    # The loop's check must not depend on the order of random draws: shift the stream.
    def shifted(env, Q, alpha, gamma, epsilon, rng):
        rng.random(seed + 1)
        return q_learning_episode(env, Q, alpha, gamma, epsilon, rng)

    lesson02.check_q_learning_episode(shifted)


def test_unfinished_functions_say_so():
    @exercise("02.1", "the TD update")
    def unfinished(*args):
        raise NotImplementedError()

    for check in (
        lesson02.check_td_update,
        lesson02.check_epsilon_greedy,
        lesson02.check_q_learning_episode,
    ):
        with pytest.raises(ExerciseNotDone, match="02.1"):
            check(unfinished)


# --- 02.1 typical wrong answers -----------------------------------------------------------------


def td_stops_on_truncation(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):
    done = terminated or truncated
    return td_update(Q, s, a, r, s_next, done, False, alpha, gamma)


def td_forgets_terminated(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):
    return td_update(Q, s, a, r, s_next, False, False, alpha, gamma)


def td_max_over_current_state(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):
    target = r + gamma * (1.0 - terminated) * np.max(Q[s])
    Q = Q.copy()
    Q[s, a] += alpha * (target - Q[s, a])
    return Q


def td_in_place(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):
    Q[s, a] += alpha * (r + gamma * (1.0 - terminated) * np.max(Q[s_next]) - Q[s, a])
    return Q


def td_step_along_target(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):
    Q = Q.copy()
    Q[s, a] += alpha * (r + gamma * (1.0 - terminated) * np.max(Q[s_next]))
    return Q


def td_replaces_by_target(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):
    Q = Q.copy()
    Q[s, a] = r + gamma * (1.0 - terminated) * np.max(Q[s_next])
    return Q


def td_mean_of_next_row(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):
    Q = Q.copy()
    Q[s, a] += alpha * (r + gamma * (1.0 - terminated) * np.mean(Q[s_next]) - Q[s, a])
    return Q


def td_discounts_the_reward(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):
    Q = Q.copy()
    Q[s, a] += alpha * (gamma * (r + (1.0 - terminated) * np.max(Q[s_next])) - Q[s, a])
    return Q


def td_fixed_gamma(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):
    return td_update(Q, s, a, r, s_next, terminated, truncated, alpha, 0.9)


TD_MISTAKES = [
    (td_stops_on_truncation, "time-limit truncation", "Only `terminated`"),
    (td_forgets_terminated, "terminal step", "its target is the reward alone"),
    (td_max_over_current_state, "ordinary step", "NEXT state"),
    (td_in_place, "input table is unchanged", "work on a copy"),
    (td_step_along_target, "ordinary step", "TD error"),
    (td_replaces_by_target, "ordinary step", "α is the step size"),
    (td_mean_of_next_row, "ordinary step", "not from the mean"),
    (td_discounts_the_reward, "terminal step", "the reward r of this step is not discounted"),
    (td_fixed_gamma, "γ = 0.5", "the `gamma` argument"),
]


@pytest.mark.parametrize("wrong, case, hint", TD_MISTAKES)
def test_td_update_rejects(wrong, case, hint):
    with pytest.raises(CheckFailed, match="02.1") as info:
        lesson02.check_td_update(wrong)
    assert case in str(info.value) and hint in str(info.value), str(info.value)


def test_td_update_names_the_first_differing_entry_not_the_whole_table():
    with pytest.raises(CheckFailed) as info:
        lesson02.check_td_update(td_max_over_current_state)
    message = str(info.value)
    assert "first differing entry [s=0, a=0]: expected" in message, message
    assert "1 of 12 entries differ" in message, message
    assert "[[" not in message, message


def test_an_error_in_the_learners_code_names_the_learners_line():
    @exercise("02.1", "the TD update")
    def td_with_a_dict(Q, s, a, r, s_next, terminated, truncated, alpha, gamma):
        values = {state: Q[state] for state in range(1)}
        target = r + gamma * (1.0 - terminated) * np.max(values[s_next])
        return target

    with pytest.raises(CheckFailed) as info:
        lesson02.check_td_update(td_with_a_dict)
    message = str(info.value)
    assert "raised KeyError: 1" in message, message
    assert "of `td_with_a_dict`: target = r + gamma * (1.0 - terminated)" in message, message


# --- 02.2 typical wrong answers -----------------------------------------------------------------


def greedy_argmax(q_values, epsilon, rng):
    if rng.random() < epsilon:
        return int(rng.integers(len(q_values)))
    return int(np.argmax(q_values))


def explore_non_greedy_only(q_values, epsilon, rng):
    best = np.flatnonzero(q_values == q_values.max())
    if rng.random() < epsilon:
        others = np.flatnonzero(q_values != q_values.max())
        if len(others):
            return int(rng.choice(others))
    return int(rng.choice(best))


def inverted_epsilon(q_values, epsilon, rng):
    if rng.random() > epsilon:
        return int(rng.integers(len(q_values)))
    return int(rng.choice(np.flatnonzero(q_values == q_values.max())))


def global_rng(q_values, epsilon, rng):
    if np.random.random() < epsilon:  # noqa: NPY002 - the mistake under test
        return int(np.random.randint(len(q_values)))  # noqa: NPY002
    return int(np.random.choice(np.flatnonzero(q_values == q_values.max())))  # noqa: NPY002


def returns_array(q_values, epsilon, rng):
    return np.flatnonzero(q_values == q_values.max())


def ignores_epsilon(q_values, epsilon, rng):
    return epsilon_greedy(q_values, 0.0, rng)


GREEDY_MISTAKES = [
    (greedy_argmax, "three-way tie", "np.argmax"),
    (explore_non_greedy_only, "ε = 1", "ALL actions"),
    (inverted_epsilon, "ε = 0, no tie", "with ε = 0 the action is always a greedy one"),
    (global_rng, "same seed", "rng argument"),
    (returns_array, "ε = 0, no tie", "integer action"),
    (ignores_epsilon, "ε = 1", "taken from the `epsilon` argument"),
]


@pytest.mark.parametrize("wrong, case, hint", GREEDY_MISTAKES)
def test_epsilon_greedy_rejects(wrong, case, hint):
    with pytest.raises(CheckFailed, match="02.2") as info:
        lesson02.check_epsilon_greedy(wrong)
    assert case in str(info.value) and hint in str(info.value), str(info.value)


def test_epsilon_greedy_rejects_non_greedy_exploration_at_small_epsilon():
    def explore_others(q_values, epsilon, rng):
        if epsilon == 1.0:  # pass the ε = 1 case, fail the ε = 0.2 one
            return int(rng.integers(len(q_values)))
        return explore_non_greedy_only(q_values, epsilon, rng)

    with pytest.raises(CheckFailed, match="ε = 0.2") as info:
        lesson02.check_epsilon_greedy(explore_others)
    assert "1 − ε + ε/A" in str(info.value)


# --- 02.3 typical wrong answers -----------------------------------------------------------------


def loop(
    *,
    done_on_truncation=False,
    stop_on_terminated_only=False,
    argmax=False,
    keep_state=False,
    reset=True,
    td=td_update,
    move_before_update=False,
    fixed_epsilon=None,
    last_reward_only=False,
):
    def q_learning_episode(env, Q, alpha, gamma, epsilon, rng):
        state, _ = env.reset() if reset else (0, {})
        episode_return = 0.0
        while True:
            eps = epsilon if fixed_epsilon is None else fixed_epsilon
            if argmax:
                action = greedy_argmax(Q[state], eps, rng)
            else:
                action = epsilon_greedy(Q[state], eps, rng)
            next_state, reward, terminated, truncated, _ = env.step(action)
            end = terminated or truncated if done_on_truncation else terminated
            if move_before_update:
                state = next_state
            Q = td(Q, state, action, reward, next_state, end, truncated, alpha, gamma)
            episode_return = reward if last_reward_only else episode_return + reward
            if not keep_state:
                state = next_state
            if terminated or (truncated and not stop_on_terminated_only):
                return Q, episode_return

    return q_learning_episode


LOOP_MISTAKES = [
    (loop(done_on_truncation=True), "time limit", "Only `terminated`"),
    (loop(stop_on_terminated_only=True), "time limit", "called after the episode had ended"),
    (loop(argmax=True), "ties", "np.argmax"),
    (loop(keep_state=True), "greedy walk", "continue from the state the env reached"),
    (loop(td=td_forgets_terminated), "greedy walk", "its target is the reward alone"),
    (loop(td=td_max_over_current_state), "greedy walk", "NEXT state"),
    (loop(reset=False), "greedy walk", "reset at the start"),
    (loop(move_before_update=True), "greedy walk", "the state the step STARTED in"),
    (loop(fixed_epsilon=0.1), "greedy walk", "pass the `epsilon` argument on"),
    (loop(last_reward_only=True), "slippery", "not only the last one"),
]


@pytest.mark.parametrize(
    "catalogue", [TD_MISTAKES, GREEDY_MISTAKES, LOOP_MISTAKES], ids=["02.1", "02.2", "02.3"]
)
def test_each_catalogued_mistake_has_its_own_hint(catalogue):
    hints = [hint for _, _, hint in catalogue]
    assert len(catalogue) >= 5 and len(set(hints)) == len(hints)


@pytest.mark.parametrize("wrong, case, hint", LOOP_MISTAKES)
def test_q_learning_episode_rejects(wrong, case, hint):
    with pytest.raises(CheckFailed, match="02.3") as info:
        lesson02.check_q_learning_episode(wrong)
    assert case in str(info.value) and hint in str(info.value), str(info.value)


def test_q_learning_episode_rejects_a_wrong_return_value():
    def no_return(env, Q, alpha, gamma, epsilon, rng):
        return q_learning_episode(env, Q, alpha, gamma, epsilon, rng)[0]

    with pytest.raises(CheckFailed, match="tuple"):
        lesson02.check_q_learning_episode(no_return)

    def return_of_last_step(env, Q, alpha, gamma, epsilon, rng):
        return q_learning_episode(env, Q, alpha, gamma, epsilon, rng)[0], 0.0

    with pytest.raises(CheckFailed, match="episode return"):
        lesson02.check_q_learning_episode(return_of_last_step)
