"""Checks of lesson 02 (tabular Q-learning).

The learner writes three functions:

* 02.1 ``td_update(Q, s, a, r, s_next, terminated, truncated, alpha, gamma)``: one Q-learning
  step on a copy of the table; only ``terminated`` stops the bootstrap;
* 02.2 ``epsilon_greedy(q_values, epsilon, rng)``: an action, uniform over all actions with
  probability ε, else uniform over the tied greedy actions;
* 02.3 ``q_learning_episode(env, Q, alpha, gamma, epsilon, rng)``: one whole episode (reset,
  then act, step, update until ``terminated or truncated``), returning ``(Q, episode_return)``.

How the episode loop is checked. The order in which a learner's loop draws its random numbers
is not fixed by the lesson (``rng.choice`` or ``rng.integers``, drawing for ties only or
always …), so the check never compares a random trajectory number by number. Instead:

* with ε = 0 and a table without ties, an episode on the non-slippery lake does not depend on
  any random draw at all: the check replays it with the package's ``td_update`` and compares
  the final table exactly (a walk to the goal ending in a *terminal* step, and a walk that hits
  FrozenLake's *time limit*, which must still bootstrap);
* where randomness matters (ties, ε), the check counts the actions the loop sends to the
  environment over hundreds of seeded steps and compares the frequencies with those of
  ``epsilon_greedy_probabilities``, with tolerances of four to six standard deviations: any
  correct loop passes, a loop using ``np.argmax`` on ties or the wrong ε rule does not;
* finally the loop must learn the non-slippery lake within 1000 seeded episodes.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np

from dqn_lessons.checks import Checker, call
from dqn_lessons.tabular import (
    epsilon_greedy_probabilities,
    evaluate_policy,
    greedy_policy,
    td_update,
)

__all__ = ["check_epsilon_greedy", "check_q_learning_episode", "check_td_update"]

_TRUNCATION_HINT = (
    "did you stop bootstrapping on a time-limit truncation? Only `terminated` (a hole, the "
    "goal) stops it: a truncated step still adds γ·max_a Q(s′, a), the state it reached has a value."
)
_TERMINAL_HINT = (
    "a terminated step has nothing after it: the target is r alone — did you forget the factor "
    "(1 − terminated)?"
)
_NEXT_STATE_HINT = (
    "the target uses max over Q(s′, ·) — the row of the NEXT state s_next, not Q(s, ·)."
)
_ARGMAX_HINT = (
    "np.argmax breaks ties towards the lowest index (action 0 every time on an all-zero row): "
    "choose uniformly among np.flatnonzero(q_values == q_values.max())."
)


def _same(got, expected) -> bool:
    try:
        got = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        return False
    return got.shape == np.shape(expected) and bool(np.allclose(got, expected, atol=1e-9))


# --- 02.1 --------------------------------------------------------------------------------------


def check_td_update(td_update_fn: Callable) -> None:
    """Check exercise 02.1, the TD update of one table entry.

    Cases (α = 0.1 or 0.5, γ = 0.9, on a 4×3 table whose rows have different maxima): an
    ordinary step, a terminal step into a state with large values (target r only), a
    time-limit truncation (still bootstraps), negative values, a self-loop ``s == s_next``,
    α = 1, and that the input table is left unchanged. Expected tables come from
    ``dqn_lessons.tabular.td_update``.

    Args:
        td_update_fn: the learner's ``td_update(Q, s, a, r, s_next, terminated, truncated,
            alpha, gamma) -> float[S, A]``.

    Raises:
        CheckFailed: naming the case, the expected and returned tables and a hint.
    """
    check = Checker("02.1", "the TD update")
    Q0 = np.array([[0.5, 0.1, -0.2], [0.3, 0.9, 0.0], [2.0, 1.5, 1.0], [-1.0, -2.0, -3.0]])
    cases = [
        # label, s, a, r, s_next, terminated, truncated, alpha
        ("ordinary step s=0, a=0, r=0, s′=1", 0, 0, 0.0, 1, False, False, 0.1),
        (
            "terminal step s=1, a=1, r=1, s′=2 (terminated: Q[2] must not count)",
            1,
            1,
            1.0,
            2,
            True,
            False,
            0.5,
        ),
        (
            "time-limit truncation s=0, a=2, r=0, s′=2 (truncated, not terminated)",
            0,
            2,
            0.0,
            2,
            False,
            True,
            0.5,
        ),
        ("negative values: s=0, a=1, r=-1, s′=3", 0, 1, -1.0, 3, False, False, 0.5),
        ("self-loop s = s′ = 2, a=2, r=0.5", 2, 2, 0.5, 2, False, False, 0.1),
        (
            "α = 1: the entry becomes the target, s=3, a=0, r=0, s′=1",
            3,
            0,
            0.0,
            1,
            False,
            False,
            1.0,
        ),
        (
            "terminated given as numpy.bool_(True), s=0, a=0, r=2, s′=2",
            0,
            0,
            2.0,
            2,
            np.bool_(True),
            False,
            0.5,
        ),
    ]
    gamma = 0.9
    for label, s, a, r, s_next, terminated, truncated, alpha in cases:
        given = Q0.copy()
        got = call(
            check, label, td_update_fn, given, s, a, r, s_next, terminated, truncated, alpha, gamma
        )
        expected = td_update(Q0, s, a, r, s_next, bool(terminated), alpha, gamma)
        wrong = [
            (
                td_update(Q0, s, a, r, s_next, bool(terminated or truncated), alpha, gamma),
                _TRUNCATION_HINT,
            ),
            (td_update(Q0, s, a, r, s_next, False, alpha, gamma), _TERMINAL_HINT),
        ]
        bad_next = Q0.copy()
        target = r + gamma * (1.0 - float(terminated)) * Q0[s].max()
        bad_next[s, a] += alpha * (target - Q0[s, a])
        wrong.append((bad_next, _NEXT_STATE_HINT))
        no_minus = Q0.copy()
        no_minus[s, a] += alpha * (r + gamma * (1.0 - float(terminated)) * Q0[s_next].max())
        wrong.append(
            (
                no_minus,
                "the step is α times the TD error (target − Q[s, a]), not α times the target.",
            )
        )
        hint = next(
            (h for value, h in wrong if _same(got, value) and not _same(value, expected)),
            "Q[s, a] += α (r + γ (1 − terminated) max Q[s_next] − Q[s, a]), on a copy.",
        )
        check.case(label, got, expected, hint=hint)
        check.ok(
            f"{label}: the input table is unchanged",
            np.array_equal(given, Q0),
            "your function changed the table it was given",
            hint="work on a copy: Q = Q.copy() before writing into it.",
        )
    check.done()


# --- 02.2 --------------------------------------------------------------------------------------


def _frequencies(check, label, fn, q_values, epsilon, seed, draws) -> np.ndarray:
    rng = np.random.default_rng(seed)
    counts = np.zeros(len(q_values))
    for _ in range(draws):
        action = call(check, label, fn, q_values.copy(), epsilon, rng)
        if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
            check.fail(
                label,
                f"expected an int action, got {action!r}",
                hint="return an integer action index, e.g. int(...).",
            )
        if not 0 <= action < len(q_values):
            check.fail(label, f"action {action} is not in 0..{len(q_values) - 1}")
        counts[int(action)] += 1
    return counts / draws


def check_epsilon_greedy(epsilon_greedy: Callable) -> None:
    """Check exercise 02.2, ε-greedy action selection with random tie-breaking.

    Each case draws 3000–4000 actions with a seeded ``numpy.random.Generator`` and compares
    the action frequencies with ``epsilon_greedy_probabilities`` (a tolerance of about five
    standard deviations: deterministic, and passed by any correct implementation). Cases:
    ε = 0 without ties (always the argmax), ε = 0 with a three-way tie, an all-equal negative
    row, ε = 1 (uniform over all actions, the greedy one included), ε = 0.2, and that the
    same seed gives the same actions (all randomness from ``rng``).

    Args:
        epsilon_greedy: the learner's ``epsilon_greedy(q_values, epsilon, rng) -> int``.

    Raises:
        CheckFailed: naming the case, the expected and observed frequencies and a hint.
    """
    check = Checker("02.2", "ε-greedy with random tie-breaking")
    cases = [
        ("ε = 0, no tie: q = [0.1, 0.7, 0.3, 0.2]", np.array([0.1, 0.7, 0.3, 0.2]), 0.0, 0.0),
        ("ε = 0, a three-way tie: q = [1, 1, 0, 1]", np.array([1.0, 1.0, 0.0, 1.0]), 0.0, 0.05),
        ("ε = 0, all equal and negative: q = [-0.5] * 4", np.full(4, -0.5), 0.0, 0.05),
        (
            "ε = 1: uniform over ALL actions, q = [5, 0, 0, 0]",
            np.array([5.0, 0.0, 0.0, 0.0]),
            1.0,
            0.05,
        ),
        ("ε = 0.2, no tie: q = [0, 0.5, 0.2, -1]", np.array([0.0, 0.5, 0.2, -1.0]), 0.2, 0.03),
    ]
    for k, (label, q_values, epsilon, tol) in enumerate(cases):
        got = _frequencies(check, label, epsilon_greedy, q_values, epsilon, 100 + k, 3000)
        expected = epsilon_greedy_probabilities(q_values, epsilon)
        greedy = q_values == q_values.max()
        if got[0] > 0.9 and expected[0] < 0.5:
            hint = _ARGMAX_HINT
        elif epsilon == 1.0 and got[greedy].sum() < 0.1:
            hint = (
                "explore over ALL actions (rng.integers(len(q_values))), the greedy one included."
            )
        elif epsilon > 0 and abs(got[greedy].sum() - (1 - epsilon)) < tol < abs(
            got[greedy].sum() - expected[greedy].sum()
        ):
            hint = (
                "the random action is uniform over ALL actions (the greedy one included), "
                "so the greedy action gets 1 − ε + ε/A."
            )
        elif epsilon > 0 and got[greedy].sum() < 0.5:
            hint = "explore when rng.random() < ε (probability ε), act greedily otherwise."
        else:
            hint = (
                "with probability ε a uniform action over all actions, otherwise uniform "
                "among the actions equal to the max."
            )
        if np.max(np.abs(got - expected)) > tol or np.any((expected == 0) & (got > 0)):
            check.fail(
                label,
                f"expected action frequencies about {np.round(expected, 3).tolist()}, "
                f"got {np.round(got, 3).tolist()} over 3000 draws",
                hint=hint,
            )
        check.passed.append(label)
    q_values = np.array([1.0, 1.0, 0.0, 1.0])
    first = [
        call(check, "reproducible", epsilon_greedy, q_values, 0.3, rng)
        for rng in [np.random.default_rng(5)]
        for _ in range(50)
    ]
    second = [
        call(check, "reproducible", epsilon_greedy, q_values, 0.3, rng)
        for rng in [np.random.default_rng(5)]
        for _ in range(50)
    ]
    check.ok(
        "the same seed gives the same 50 actions (all randomness from rng)",
        [int(a) for a in first] == [int(a) for a in second],
        "two Generators with the same seed gave different actions",
        hint="draw every random number from the rng argument (rng.random(), "
        "rng.integers()), never from np.random or random.",
    )
    check.done()


# --- 02.3 --------------------------------------------------------------------------------------


class _Watch(gym.Wrapper):
    """Records the actions sent to the env and refuses a step after the episode has ended."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.actions: list[int] = []
        self.ended = True

    def reset(self, **kwargs):
        self.ended = False
        return self.env.reset(**kwargs)

    def step(self, action):
        if self.ended:
            raise RuntimeError(
                "env.step() was called after the episode had ended (terminated or truncated) "
                "or before env.reset(): reset at the start, and stop the loop as soon as "
                "`terminated or truncated` — the time limit sets truncated."
            )
        self.actions.append(int(action))
        result = self.env.step(action)
        self.ended = bool(result[2] or result[3])
        return result


def _lake(max_steps: int, desc=None) -> _Watch:
    kwargs = {"desc": desc} if desc is not None else {}
    return _Watch(
        gym.make("FrozenLake-v1", is_slippery=False, max_episode_steps=max_steps, **kwargs)
    )


_NO_GOAL = ["SFFF", "FFFF", "FFFF", "FFFF"]  # no hole, no goal: every reward and target is 0


def _replay(Q: np.ndarray, steps, alpha: float, gamma: float, done_on_truncation=False):
    """The table after the package's td_update on each (s, a, r, s2, terminated, truncated)."""
    for s, a, r, s2, terminated, truncated in steps:
        Q = td_update(
            Q, s, a, r, s2, terminated or (done_on_truncation and truncated), alpha, gamma
        )
    return Q


def _run(check, label, fn, env, Q, alpha, gamma, epsilon, seed):
    result = call(
        check, label, fn, env, Q.copy(), alpha, gamma, epsilon, np.random.default_rng(seed)
    )
    if not isinstance(result, tuple) or len(result) != 2:
        check.fail(
            label,
            f"expected a tuple (Q, episode_return), got {type(result).__name__}",
            hint="end with `return Q, episode_return`.",
        )
    return np.asarray(result[0], dtype=float), result[1]


def check_q_learning_episode(q_learning_episode: Callable) -> None:
    """Check exercise 02.3, one episode of Q-learning (the loop of the lesson).

    See the module docstring for the design. Cases: a greedy walk to the goal (ε = 0, no ties:
    exact table, return 1, the terminal step does not bootstrap), a walk into FrozenLake's time
    limit (4 steps; the truncated step bootstraps), an all-zero table with ε = 0 on a lake
    without holes or goal (ties: all four actions about equally often), ε = 1 and ε = 0.2 with
    a table preferring "right", and learning the non-slippery lake within 1000 episodes.

    Args:
        q_learning_episode: the learner's ``q_learning_episode(env, Q, alpha, gamma, epsilon,
            rng) -> (Q, episode_return)``; it resets ``env`` itself.

    Raises:
        CheckFailed: naming the case, what was expected, what came back and a hint.
    """
    check = Checker("02.3", "the Q-learning episode loop")
    alpha, gamma = 0.5, 0.9

    # 1. A walk to the goal: ε = 0, no ties; nothing random happens.
    label = "greedy walk to the goal (non-slippery lake, ε = 0, no ties)"
    Q0 = np.random.default_rng(0).uniform(0.0, 0.1, (16, 4))
    path = [(0, 1, 4), (4, 1, 8), (8, 2, 9), (9, 1, 13), (13, 2, 14), (14, 2, 15)]
    for k, (s, a, _) in enumerate(path):
        Q0[s, a] = 0.3 + 0.1 * k  # rows with different maxima: max Q(s′) ≠ max Q(s)
    Q0[15] = 0.7  # the goal's row: a terminal step must not look at it
    env = _lake(100)
    Q, episode_return = _run(check, label, q_learning_episode, env, Q0, alpha, gamma, 0.0, 0)
    actions = [a for _, a, _ in path]
    if env.actions != actions:
        hint = (
            "after each step continue from the state you reached (state = next_state)."
            if env.actions[:1] == actions[:1]
            else "with ε = 0 the action is the greedy one of the current state's row Q[state]."
        )
        check.fail(
            label,
            f"expected the actions {actions} (down, down, right, down, right, "
            f"right), the env received {env.actions}",
            hint=hint,
        )
    steps = [(s, a, 1.0 if s2 == 15 else 0.0, s2, s2 == 15, False) for s, a, s2 in path]
    expected = _replay(Q0, steps, alpha, gamma)
    wrong_terminal = Q0.copy()
    for s, a, r, s2, _, _ in steps:
        wrong_terminal = td_update(wrong_terminal, s, a, r, s2, False, alpha, gamma)
    check.case(
        f"{label}: the table",
        Q,
        expected,
        hint=_TERMINAL_HINT
        if _same(Q, wrong_terminal)
        else "update with td_update(Q, state, action, reward, next_state, terminated, "
        "truncated, alpha, gamma) after every step and keep the returned table.",
    )
    check.case(
        f"{label}: the episode return",
        episode_return,
        1.0,
        hint="add up the rewards of the episode (the goal pays 1).",
    )

    # 2. The time limit: 4 steps bumping into the left wall, then truncated.
    label = "FrozenLake's time limit (4 steps of 'left' into the wall, ε = 0): truncated bootstraps"
    Q0 = np.full((16, 4), 0.2)
    Q0[0, 0] = 1.0
    env = _lake(4)
    Q, episode_return = _run(check, label, q_learning_episode, env, Q0, alpha, gamma, 0.0, 1)
    steps = [(0, 0, 0.0, 0, False, t == 3) for t in range(4)]
    expected = _replay(Q0, steps, alpha, gamma)
    as_terminal = _replay(Q0, steps, alpha, gamma, done_on_truncation=True)
    check.case(
        label,
        Q,
        expected,
        hint=_TRUNCATION_HINT
        if _same(Q, as_terminal)
        else "the agent stays in state 0 for 4 steps; each step bootstraps from Q[0].",
    )
    check.case(f"{label}: the episode return", episode_return, 0.0)
    check.ok(
        f"{label}: the loop stopped at the time limit",
        len(env.actions) == 4,
        f"the env received {len(env.actions)} actions, expected 4",
        hint="stop when `terminated or truncated`.",
    )

    # 3.–5. Randomness: count the actions over a 400-step episode on a lake with no goal.
    def frequencies(label, Q0, alpha_, gamma_, epsilon, seed):
        env = _lake(400, _NO_GOAL)
        env.reset(seed=seed)
        Q, _ = _run(check, label, q_learning_episode, env, Q0, alpha_, gamma_, epsilon, seed)
        if len(env.actions) != 400:
            check.fail(
                label,
                f"expected an episode of 400 steps (the time limit), got {len(env.actions)}",
                hint="stop only when `terminated or truncated`.",
            )
        return Q, np.bincount(env.actions, minlength=4) / 400

    label = "ties: an all-zero table, ε = 0 (all four actions equally likely)"
    Q, freq = frequencies(label, np.zeros((16, 4)), alpha, gamma, 0.0, 2)
    if np.max(np.abs(freq - 0.25)) > 0.1:
        check.fail(
            label,
            f"expected each action in about 25% of the 400 steps, got {np.round(freq, 3).tolist()}",
            hint=_ARGMAX_HINT
            if freq[0] > 0.9
            else "on a tie, choose uniformly among the greedy actions (epsilon_greedy).",
        )
    check.passed.append(label)
    check.case(f"{label}: the table stays 0 (no reward anywhere)", Q, np.zeros((16, 4)))

    prefer_right = np.zeros((16, 4))
    prefer_right[:, 2] = 1.0  # with γ = 1 and α = 0.01 "right" stays the unique greedy action
    for label, epsilon in [
        ("ε = 1 with a table preferring 'right': every action about 25%", 1.0),
        ("ε = 0.2 with a table preferring 'right': right in about 85% of steps", 0.2),
    ]:
        _, freq = frequencies(label, prefer_right, 0.01, 1.0, epsilon, 3)
        expected = epsilon_greedy_probabilities(prefer_right[0], epsilon)
        if np.max(np.abs(freq - expected)) > 0.08:
            check.fail(
                label,
                f"expected action frequencies about {expected.round(3).tolist()}, "
                f"got {np.round(freq, 3).tolist()}",
                hint="choose every action with epsilon_greedy(Q[state], epsilon, rng).",
            )
        check.passed.append(label)

    # 6. It learns: the greedy policy walks to the goal within 1000 episodes (checked every 100;
    # a random walk from a zero table reaches the goal in about 1.5% of episodes at first).
    label = "learning the non-slippery lake within 1000 episodes from a zero table (α=0.5, γ=0.9, ε=0.2)"
    env = _lake(100)
    env.reset(seed=4)
    rng = np.random.default_rng(4)
    Q = np.zeros((16, 4))
    success, episodes = 0.0, 0
    while episodes < 1000 and success < 1.0:
        for _ in range(100):
            result = call(check, label, q_learning_episode, env, Q, alpha, gamma, 0.2, rng)
            Q = np.asarray(result[0], dtype=float)
        episodes += 100
        success = evaluate_policy(env.env, greedy_policy(Q), episodes=1, seed=0)[0]
    check.ok(
        label,
        success == 1.0,
        "after 1000 episodes the greedy policy of the table still does not reach the goal",
        hint="pass the table returned by one episode into the next one.",
    )
    check.done()
