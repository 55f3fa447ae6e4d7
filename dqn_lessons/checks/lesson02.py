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
    "a terminated step has nothing after it: its target is the reward alone, the values of "
    "the state it ended in do not count"
)
_NEXT_STATE_HINT = (
    "the target uses max over Q(s′, ·) — the row of the NEXT state s_next, not Q(s, ·)."
)
_ARGMAX_HINT = (
    "on a tie every tied greedy action must be equally likely; np.argmax (like list.index or "
    "max) always returns the same one, the lowest index (action 0 on an all-zero row)."
)
_GAMMA_HINT = "use the `gamma` argument as the discount, not a fixed number."
_ALPHA_HINT = (
    "α is the step size: Q[s, a] moves only the fraction α of the way from its old value "
    "towards the target, it is not replaced by the target."
)
_MEAN_HINT = (
    "the target bootstraps from the best action of the next state (its largest value), not "
    "from the mean of the next state's row."
)
_DISCOUNTED_REWARD_HINT = (
    "γ discounts only what comes after this step: the reward r of this step is not discounted."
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

    Cases (α = 0.1, 0.5 or 1, γ = 0.9 or 0.5, on a 4×3 table whose rows have different
    maxima): an ordinary step, a terminal step with reward 1 into a state with large values
    (target r only), a time-limit truncation (still bootstraps), negative values, a self-loop
    ``s == s_next``, α = 1, ``terminated`` as ``numpy.bool_``, γ = 0.5, and that the input
    table is left unchanged. Expected tables come from ``dqn_lessons.tabular.td_update``; a
    wrong table is reported by its first differing entry, with the hint of the typical mistake
    it matches (truncation as terminal, terminal ignored, the current row's max, the mean of the
    next row, α ignored, α times the target, a discounted reward, a fixed γ).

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
        ("γ = 0.5 (not 0.9): s=1, a=0, r=0.5, s′=2", 1, 0, 0.5, 2, False, False, 0.5),
    ]
    for label, s, a, r, s_next, terminated, truncated, alpha in cases:
        gamma = 0.5 if label.startswith("γ = 0.5") else 0.9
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
        continuing = 1.0 - float(terminated)
        replaced = Q0.copy()
        replaced[s, a] = r + gamma * continuing * Q0[s_next].max()
        wrong.append((replaced, _ALPHA_HINT))
        mean_next = Q0.copy()
        mean_next[s, a] += alpha * (r + gamma * continuing * Q0[s_next].mean() - Q0[s, a])
        wrong.append((mean_next, _MEAN_HINT))
        discounted = Q0.copy()
        discounted[s, a] += alpha * (gamma * (r + continuing * Q0[s_next].max()) - Q0[s, a])
        wrong.append((discounted, _DISCOUNTED_REWARD_HINT))
        wrong.append((td_update(Q0, s, a, r, s_next, bool(terminated), alpha, 0.9), _GAMMA_HINT))
        hint = next(
            (h for value, h in wrong if _same(got, value) and not _same(value, expected)),
            "move Q[s, a] a step α towards the target: the reward plus the discounted best "
            "value of the next state (nothing after a terminated step); change a copy only.",
        )
        check.case(label, got, expected, hint=hint, names=("s", "a"))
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
        share = got[greedy].sum()  # how often a greedy action came back
        if epsilon == 0 and got.max() > 0.9 and expected.max() < 0.5:
            hint = _ARGMAX_HINT
        elif epsilon == 0 and share < 0.9:
            hint = (
                "explore with probability ε (a uniform draw below ε), act greedily otherwise; "
                "with ε = 0 the action is always a greedy one."
            )
        elif epsilon > 0 and share > 1 - epsilon / 4:
            hint = (
                "ε is the probability of exploring, taken from the `epsilon` argument: with "
                "ε = 1 every action is random, whatever the values."
            )
        elif epsilon == 1.0 and share < 0.1:
            hint = "the exploring action is drawn over ALL actions, the greedy one included."
        elif epsilon > 0 and abs(share - (1 - epsilon)) < tol < abs(share - expected[greedy].sum()):
            hint = (
                "the random action is uniform over ALL actions (the greedy one included), "
                "so the greedy action gets 1 − ε + ε/A."
            )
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

    def __init__(self, env: gym.Env, step_reward: float = 0.0):
        super().__init__(env)
        self.step_reward = step_reward  # added to every reward: a lake with a cost per step
        self.actions: list[int] = []
        self.transitions: list[tuple] = []  # (s, a, r, s2, terminated, truncated)
        self.state = None
        self.ended = True

    def reset(self, **kwargs):
        self.ended = False
        result = self.env.reset(**kwargs)
        self.state = int(result[0])
        return result

    def step(self, action):
        if self.ended:
            raise RuntimeError(
                "env.step() was called after the episode had ended (terminated or truncated) "
                "or before env.reset(): reset at the start, and stop the loop as soon as "
                "`terminated or truncated` — the time limit sets truncated."
            )
        self.actions.append(int(action))
        result = self.env.step(action)
        if self.step_reward:
            result = (result[0], float(result[1]) + self.step_reward, *result[2:])
        s2, r, terminated, truncated = int(result[0]), float(result[1]), result[2], result[3]
        self.transitions.append((self.state, int(action), r, s2, bool(terminated), bool(truncated)))
        self.state = s2
        self.ended = bool(result[2] or result[3])
        return result


def _lake(max_steps: int, desc=None, slippery: bool = False, step_reward: float = 0.0) -> _Watch:
    kwargs = {"desc": desc} if desc is not None else {}
    return _Watch(
        gym.make("FrozenLake-v1", is_slippery=slippery, max_episode_steps=max_steps, **kwargs),
        step_reward,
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
    limit (4 steps; the truncated step bootstraps), the slippery (stochastic) lake with a cost
    of -0.05 per step and ε = 0.3 (the table must be the package's update replayed over the
    transitions the env really produced, the return their sum), an all-zero table with ε = 0 on
    a lake without holes or goal (ties: all four actions about equally often), ε = 1 and
    ε = 0.2 with a table preferring "right", and learning the non-slippery lake within 1000
    episodes.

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
            "after each step continue from the state the env reached, not the one you started in."
            if len(env.actions) > 1 and set(env.actions) == {actions[0]}
            else "with ε = 0 every action is the greedy one of the current state's row: pass "
            "the `epsilon` argument on."
        )
        check.fail(
            label,
            f"expected the actions {actions} (down, down, right, down, right, "
            f"right), the env received {env.actions}",
            hint=hint,
        )
    steps = [(s, a, 1.0 if s2 == 15 else 0.0, s2, s2 == 15, False) for s, a, s2 in path]
    expected = _replay(Q0, steps, alpha, gamma)
    hint = (
        "after every step update the table with your TD update for the transition just "
        "taken, and go on with the table it returns."
    )
    for update, wrong_hint in [
        (lambda Q, s, a, r, s2, t: td_update(Q, s, a, r, s2, False, alpha, gamma), _TERMINAL_HINT),
        (lambda Q, s, a, r, s2, t: td_update(Q, s, a, r, s, t, alpha, gamma), _NEXT_STATE_HINT),
        (
            lambda Q, s, a, r, s2, t: td_update(Q, s2, a, r, s2, t, alpha, gamma),
            "update the entry of the state the step STARTED in: move on to the next state "
            "only after the update.",
        ),
    ]:
        wrong = Q0.copy()
        for s, a, r, s2, t, _ in steps:
            wrong = update(wrong, s, a, r, s2, t)
        if _same(Q, wrong):
            hint = wrong_hint
    check.case(f"{label}: the table", Q, expected, names=("s", "a"), hint=hint)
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
        names=("s", "a"),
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

    # 2b. A stochastic lake: the slippery lake moves where it likes (ε = 0.3 and a random table
    # as well). Whatever the order of the loop's draws, the table must be the package's
    # td_update replayed over the transitions the env really produced, terminal ones included.
    label = (
        "the slippery (stochastic) lake with a reward of -0.05 per step, ε = 0.3, α = 0.3, "
        "γ = 0.8: the table"
    )
    Q0 = np.random.default_rng(7).uniform(0.0, 0.5, (16, 4))
    Q0[[5, 7, 11, 12, 15]] = 0.9  # holes and goal: a terminal step must not look at them
    for seed in range(40):  # the first seeded episode that ends at the goal (reward 1)
        env = _lake(100, slippery=True, step_reward=-0.05)
        env.reset(seed=seed)
        Q, episode_return = _run(check, label, q_learning_episode, env, Q0, 0.3, 0.8, 0.3, seed)
        if env.transitions and env.transitions[-1][2] > 0 and len(env.transitions) > 3:
            break
    expected = _replay(Q0, env.transitions, 0.3, 0.8)
    moved = [(s, a, r, s2, t, u) for (s, a, r, s2, t, u) in env.transitions]
    check.case(
        label,
        Q,
        expected,
        names=("s", "a"),
        hint=_TERMINAL_HINT
        if _same(Q, _replay(Q0, [(s, a, r, s2, False, u) for s, a, r, s2, _, u in moved], 0.3, 0.8))
        else "update from the state each step really started in and the state the env "
        "reached (on a slippery lake not the one the action aimed at), with α and γ as given.",
    )
    check.case(
        f"{label.replace(': the table', '')}: the episode return",
        episode_return,
        sum(r for _, _, r, _, _, _ in env.transitions),
        hint="add up the rewards the env returned at every step of the episode, not only the "
        "last one.",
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
            if freq.max() > 0.9
            else "on a tie, choose uniformly among the greedy actions (your ε-greedy of 02.2).",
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
                hint="choose every action ε-greedily from the current state's row, with the "
                "`epsilon` argument (not a fixed ε): with ε = 1 every action is random.",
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
