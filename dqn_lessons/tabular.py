"""Tabular reinforcement learning: value iteration and Q-learning on small discrete MDPs.

Lessons 01 and 02 use this module. Both algorithms rest on the Bellman optimality equation,
which the paper writes (§II-A) as ``V(s_t) = max_a (R(a, s_t) + γ V(s_{t+1}))``:

* ``policy_evaluation`` computes the values of a *given* policy from the Bellman expectation
  equation (an average over the policy's actions in place of the max).
* ``value_iteration`` knows the model (gymnasium's toy-text table ``env.unwrapped.P``) and
  applies the Bellman backup to every state at once until the values stop changing.
* ``q_learning`` does not know the model; it samples transitions from the environment and
  moves one table entry at a time towards ``r + γ max_a' Q(s', a')`` (the paper's Q equation,
  ``td_update``).
* ``maximisation_bias`` runs Q-learning and double Q-learning on the small MDP of Sutton &
  Barto's §6.7 that isolates the maximisation bias of the max over noisy estimates.

A transition that ends the episode (``done`` in ``P``, ``terminated`` in ``env.step``) does not
bootstrap: nothing follows it. A time limit (``truncated``) is not such an end.

>>> from dqn_lessons.envs import make_frozen_lake
>>> env = make_frozen_lake(is_slippery=False)
>>> result = value_iteration(env.unwrapped.P, gamma=0.9)
>>> float(evaluate_policy(env, result.policy, episodes=3, seed=0).mean())
1.0
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import NamedTuple

import gymnasium as gym
import numpy as np

from dqn_lessons.seeding import SeedLike, as_generator, child_seed
from dqn_lessons.validation import check_int

__all__ = [
    "CARTPOLE_BOUNDS",
    "MaximisationBiasResult",
    "PolicyEvaluationResult",
    "QLearningResult",
    "TransitionArrays",
    "ValueIterationResult",
    "bellman_backup",
    "count_visited_cells",
    "discretise",
    "epsilon_greedy_probabilities",
    "evaluate_policy",
    "greedy_policy",
    "maximisation_bias",
    "optimal_actions",
    "policy_agreement",
    "policy_evaluation",
    "q_learning",
    "random_policy_observations",
    "td_update",
    "terminal_states",
    "transition_arrays",
    "uniform_policy",
    "value_iteration",
]

TransitionTable = Mapping[int, Mapping[int, Sequence[tuple[float, int, float, bool]]]]

_PROBABILITY_TOLERANCE = 1e-8


class TransitionArrays(NamedTuple):
    """A toy-text transition table as dense arrays (``S`` states, ``A`` actions).

    Attributes:
        T: ``float64[S, A, S]``, ``T[s, a, s2]`` = probability of moving from ``s`` to ``s2``
            under ``a``; each ``T[s, a]`` sums to 1.
        R: ``float64[S, A]``, the expected immediate reward ``Σ p · r`` of ``a`` in ``s``.
        D: ``float64[S, A, S]``, the part of ``T`` that comes from transitions marked done
            (episode over: no bootstrap). ``T - D`` is the part that continues.
    """

    T: np.ndarray
    R: np.ndarray
    D: np.ndarray


class ValueIterationResult(NamedTuple):
    """What ``value_iteration`` returns.

    Attributes:
        V: ``float64[S]``, the optimal state values.
        Q: ``float64[S, A]``, the optimal action values (one backup of ``V``).
        policy: ``int64[S]``, the greedy action ``argmax_a Q[s, a]`` (lowest index on ties).
        deltas: ``float64[n_sweeps]``, ``max_s |V_new(s) - V_old(s)|`` of every sweep.
    """

    V: np.ndarray
    Q: np.ndarray
    policy: np.ndarray
    deltas: np.ndarray


class PolicyEvaluationResult(NamedTuple):
    """What ``policy_evaluation`` returns.

    Attributes:
        V: ``float64[S]``, the state values ``V^π`` of the evaluated policy.
        Q: ``float64[S, A]``, its action values (one backup of ``V``).
        deltas: ``float64[n_sweeps]``, ``max_s |V_new(s) - V_old(s)|`` of every sweep.
    """

    V: np.ndarray
    Q: np.ndarray
    deltas: np.ndarray


class QLearningResult(NamedTuple):
    """What ``q_learning`` returns.

    Attributes:
        Q: ``float64[S, A]``, the learned action values.
        returns: ``float64[episodes]``, the undiscounted return of every training episode.
    """

    Q: np.ndarray
    returns: np.ndarray


class MaximisationBiasResult(NamedTuple):
    """What ``maximisation_bias`` returns (every curve is a mean over the runs).

    Attributes:
        left: ``float64[episodes]``, the fraction of runs that went *left* from A in each
            episode (the optimal policy goes right; ε-greedy still goes left ε/2 of the time).
        q_left: ``float64[episodes]``, the estimate ``Q(A, left)`` after each episode (for
            double Q-learning the mean of its two tables); its true value is
            ``γ · reward_mean``.
        Q_A: ``float64[runs, 2]``, every run's final ``Q(A, left)`` and ``Q(A, right)``.
    """

    left: np.ndarray
    q_left: np.ndarray
    Q_A: np.ndarray


def _check_unit_interval(name: str, value: float, *, low_open: bool = False) -> float:
    """Return ``value`` as a float if it lies in [0, 1] (or (0, 1]), else raise ValueError."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        value = float("nan")
    low_ok = value > 0.0 if low_open else value >= 0.0
    if not (np.isfinite(value) and low_ok and value <= 1.0):
        allowed = "(0, 1]" if low_open else "[0, 1]"
        raise ValueError(f"{name} must be a number in {allowed}, got {value!r}")
    return value


def transition_arrays(P: TransitionTable) -> TransitionArrays:
    """Convert gymnasium's toy-text table ``{s: {a: [(p, s2, r, done), ...]}}`` to arrays.

    Args:
        P: the table, e.g. ``env.unwrapped.P``. States must be ``0 .. S-1`` and every state
            must offer the same actions ``0 .. A-1``. Repeated ``(s2, done)`` entries add up.

    Returns:
        ``TransitionArrays(T, R, D)``; see its docstring for shapes.

    Raises:
        ValueError: (message naming ``P``) for missing states or actions, a next state out of
            range, a probability outside [0, 1], probabilities of a ``(s, a)`` not summing to
            1, or a non-finite reward.

    >>> P = {0: {0: [(0.5, 0, 0.0, False), (0.5, 1, 1.0, True)]}, 1: {0: [(1.0, 1, 0.0, True)]}}
    >>> T, R, D = transition_arrays(P)
    >>> T.shape, R.tolist(), D[0, 0].tolist()
    ((2, 1, 2), [[0.5], [0.0]], [0.0, 0.5])
    """
    if not isinstance(P, Mapping) or len(P) == 0:
        raise ValueError("P must be a non-empty dict {s: {a: [(p, s2, r, done), ...]}}")
    n_states = len(P)
    if sorted(P) != list(range(n_states)):
        raise ValueError(f"P must have the states 0..{n_states - 1} as keys, got {sorted(P)!r}")
    first = P[0]
    if not isinstance(first, Mapping) or len(first) == 0:
        raise ValueError("P[0] must be a non-empty dict {a: [(p, s2, r, done), ...]}")
    n_actions = len(first)
    actions = list(range(n_actions))
    T = np.zeros((n_states, n_actions, n_states))
    R = np.zeros((n_states, n_actions))
    D = np.zeros((n_states, n_actions, n_states))
    for s in range(n_states):
        if not isinstance(P[s], Mapping) or sorted(P[s]) != actions:
            raise ValueError(f"P[{s}] must have the actions 0..{n_actions - 1} as keys")
        for a in actions:
            outcomes = P[s][a]
            if len(outcomes) == 0:
                raise ValueError(f"P[{s}][{a}] must list at least one (p, s2, r, done) outcome")
            for outcome in outcomes:
                if len(outcome) != 4:
                    raise ValueError(
                        f"P[{s}][{a}] entries must be (p, s2, r, done), got {outcome!r}"
                    )
                p, s2, r, done = outcome
                p, r = float(p), float(r)
                if not 0.0 <= p <= 1.0:
                    raise ValueError(
                        f"P[{s}][{a}]: transition probabilities must be in [0, 1], got {p!r}"
                    )
                if int(s2) != s2 or not 0 <= s2 < n_states:
                    raise ValueError(
                        f"P[{s}][{a}]: next state must be an int in [0, {n_states - 1}], got {s2!r}"
                    )
                if not np.isfinite(r):
                    raise ValueError(f"P[{s}][{a}]: rewards must be finite, got {r!r}")
                T[s, a, int(s2)] += p
                R[s, a] += p * r
                if done:
                    D[s, a, int(s2)] += p
            total = T[s, a].sum()
            if abs(total - 1.0) > _PROBABILITY_TOLERANCE:
                raise ValueError(
                    f"P[{s}][{a}]: transition probabilities must sum to 1, got {total!r}"
                )
    return TransitionArrays(T, R, D)


def bellman_backup(arrays: TransitionArrays, V: np.ndarray, gamma: float) -> np.ndarray:
    """One Bellman backup: ``Q[s, a] = R[s, a] + γ Σ_s2 (T - D)[s, a, s2] V[s2]``.

    Args:
        arrays: the model from ``transition_arrays``.
        V: ``float[S]``, the current state values.
        gamma: the discount factor, in [0, 1].

    Returns:
        ``float64[S, A]``; ``Q.max(axis=1)`` is one sweep of value iteration.

    >>> arrays = transition_arrays({0: {0: [(1.0, 0, 1.0, False)]}})
    >>> bellman_backup(arrays, np.array([10.0]), gamma=0.5).tolist()
    [[6.0]]
    """
    gamma = _check_unit_interval("gamma", gamma)
    V = np.asarray(V, dtype=np.float64)
    if V.shape != arrays.R.shape[:1]:
        raise ValueError(f"V must have shape ({arrays.R.shape[0]},), got {V.shape}")
    return arrays.R + gamma * (arrays.T - arrays.D) @ V


def value_iteration(
    P: TransitionTable, gamma: float, theta: float = 1e-10, max_sweeps: int = 10_000
) -> ValueIterationResult:
    """Solve a known finite MDP by repeated Bellman optimality backups.

    Every sweep sets ``V(s) <- max_a Σ_{s2} p(s2|s,a) [r + γ (1 - done) V(s2)]`` for all
    states at once (synchronous sweeps, starting from ``V = 0``) and stops at the first sweep
    whose largest change is below ``theta``.

    Args:
        P: gymnasium toy-text table ``{s: {a: [(p, s2, r, done), ...]}}``.
        gamma: discount factor in [0, 1]. ``gamma == 1`` works when every policy's values stay
            bounded (e.g. FrozenLake, where rewards end the episode).
        theta: stopping threshold, > 0.
        max_sweeps: at most this many sweeps, >= 1.

    Returns:
        ``ValueIterationResult(V, Q, policy, deltas)`` (see its docstring for shapes).

    Raises:
        ValueError: for ``gamma`` outside [0, 1], ``theta <= 0``, ``max_sweeps < 1`` or a bad
            ``P`` (see ``transition_arrays``).
        RuntimeError: if the values have not converged after ``max_sweeps`` sweeps.

    Two states: ``0`` pays 1 and stays (forever), ``1`` pays 0 and ends. V(0) = 1 / (1 - γ).

    >>> P = {0: {0: [(1.0, 0, 1.0, False)], 1: [(1.0, 1, 0.0, False)]},
    ...      1: {0: [(1.0, 1, 0.0, True)], 1: [(1.0, 1, 0.0, True)]}}
    >>> result = value_iteration(P, gamma=0.5)
    >>> np.round(result.V, 6).tolist(), result.policy.tolist()
    ([2.0, 0.0], [0, 0])
    """
    gamma = _check_unit_interval("gamma", gamma)
    theta = _check_threshold(theta, max_sweeps)
    arrays = transition_arrays(P)
    V = np.zeros(arrays.R.shape[0])
    deltas = []
    for _ in range(int(max_sweeps)):
        V_new = bellman_backup(arrays, V, gamma).max(axis=1)
        delta = float(np.max(np.abs(V_new - V)))
        V = V_new
        deltas.append(delta)
        if not np.isfinite(delta):
            break
        if delta < theta:
            Q = bellman_backup(arrays, V, gamma)
            return ValueIterationResult(V, Q, greedy_policy(Q), np.asarray(deltas))
    raise RuntimeError(
        f"value iteration did not converge: the last sweep (of max_sweeps={max_sweeps}) still "
        f"changed V by {deltas[-1]:.3g} >= theta={theta:g}. With gamma={gamma:g} the values "
        "may be unbounded (gamma = 1 with a reward loop); lower gamma or raise max_sweeps."
    )


def _check_threshold(theta: float, max_sweeps: int) -> float:
    try:
        theta = float(theta)
    except (TypeError, ValueError):
        theta = float("nan")
    if not (np.isfinite(theta) and theta > 0.0):
        raise ValueError(f"theta must be a finite number > 0, got {theta!r}")
    check_int("max_sweeps", max_sweeps, 1)
    return theta


def uniform_policy(n_states: int, n_actions: int) -> np.ndarray:
    """The uniformly random policy ``π(a|s) = 1 / A`` as a probability table.

    Returns:
        ``float64[n_states, n_actions]``, every row sums to 1.

    >>> uniform_policy(2, 4).tolist()
    [[0.25, 0.25, 0.25, 0.25], [0.25, 0.25, 0.25, 0.25]]
    """
    for name, value in (("n_states", n_states), ("n_actions", n_actions)):
        check_int(name, value, 1)
    return np.full((int(n_states), int(n_actions)), 1.0 / int(n_actions))


def _policy_table(policy: np.ndarray, n_states: int, n_actions: int) -> np.ndarray:
    """A deterministic ``int[S]`` or stochastic ``float[S, A]`` policy as ``float64[S, A]``."""
    policy = np.asarray(policy)
    if policy.ndim == 1:
        if (
            policy.shape != (n_states,)
            or not np.issubdtype(policy.dtype, np.integer)
            or policy.min() < 0
            or policy.max() >= n_actions
        ):
            raise ValueError(
                f"policy must be ints in [0, {n_actions - 1}] of shape ({n_states},) or "
                f"probabilities of shape ({n_states}, {n_actions}), got {policy.dtype} "
                f"of shape {policy.shape}"
            )
        table = np.zeros((n_states, n_actions))
        table[np.arange(n_states), policy] = 1.0
        return table
    table = np.asarray(policy, dtype=np.float64)
    if table.shape != (n_states, n_actions):
        raise ValueError(
            f"policy must have shape ({n_states},) or ({n_states}, {n_actions}), got {table.shape}"
        )
    if not np.all(np.isfinite(table)) or table.min() < 0.0 or table.max() > 1.0:
        raise ValueError("policy probabilities must be finite numbers in [0, 1]")
    if not np.allclose(table.sum(axis=1), 1.0, atol=1e-8):
        raise ValueError("policy probabilities must sum to 1 in every state (row)")
    return table


def policy_evaluation(
    P: TransitionTable,
    policy: np.ndarray,
    gamma: float,
    theta: float = 1e-10,
    max_sweeps: int = 100_000,
) -> PolicyEvaluationResult:
    """Compute the values of a given policy by iterating the Bellman expectation equation.

    Every sweep sets, for all states at once (starting from ``V = 0``)::

        V(s) <- Σ_a π(a|s) Σ_{s2} p(s2|s,a) [r + γ (1 - done) V(s2)]

    and the iteration stops at the first sweep whose largest change is below ``theta``. It is
    value iteration with the max over actions replaced by the policy's average.

    Args:
        P: gymnasium toy-text table ``{s: {a: [(p, s2, r, done), ...]}}``.
        policy: ``int[S]`` (one action per state) or ``float[S, A]`` probabilities ``π(a|s)``
            (rows sum to 1), e.g. ``uniform_policy(S, A)``.
        gamma: discount factor in [0, 1] (1 works when the policy's episodes end).
        theta: stopping threshold, > 0.
        max_sweeps: at most this many sweeps, >= 1.

    Returns:
        ``PolicyEvaluationResult(V, Q, deltas)``.

    Raises:
        ValueError: for a bad ``policy``, ``gamma``, ``theta``, ``max_sweeps`` or ``P``.
        RuntimeError: if the values have not converged after ``max_sweeps`` sweeps.

    In the two-state chain below, action 0 pays 1 and stays, action 1 pays 5 and ends. The
    policy that tosses a fair coin is worth ``V = 0.5 (1 + γ V) + 0.5 · 5``, i.e. 4 at γ = 0.5:

    >>> P = {0: {0: [(1.0, 0, 1.0, False)], 1: [(1.0, 1, 5.0, True)]},
    ...      1: {0: [(1.0, 1, 0.0, True)], 1: [(1.0, 1, 0.0, True)]}}
    >>> round(float(policy_evaluation(P, uniform_policy(2, 2), gamma=0.5).V[0]), 6)
    4.0
    """
    gamma = _check_unit_interval("gamma", gamma)
    theta = _check_threshold(theta, max_sweeps)
    arrays = transition_arrays(P)
    n_states, n_actions = arrays.R.shape
    pi = _policy_table(policy, n_states, n_actions)
    V = np.zeros(n_states)
    deltas = []
    for _ in range(int(max_sweeps)):
        V_new = np.sum(pi * bellman_backup(arrays, V, gamma), axis=1)
        delta = float(np.max(np.abs(V_new - V)))
        V = V_new
        deltas.append(delta)
        if not np.isfinite(delta):
            break
        if delta < theta:
            return PolicyEvaluationResult(V, bellman_backup(arrays, V, gamma), np.asarray(deltas))
    raise RuntimeError(
        f"policy evaluation did not converge: the last sweep (of max_sweeps={max_sweeps}) "
        f"still changed V by {deltas[-1]:.3g} >= theta={theta:g}. With gamma={gamma:g} the "
        "policy's values may be unbounded (a reward loop it never leaves); lower gamma."
    )


def greedy_policy(Q: np.ndarray) -> np.ndarray:
    """The greedy action of every state, ``argmax_a Q[s, a]`` (lowest index on ties).

    Args:
        Q: ``float[S, A]`` action values.

    Returns:
        ``int64[S]``.

    >>> greedy_policy(np.array([[0.0, 1.0], [2.0, 2.0]])).tolist()
    [1, 0]
    """
    Q = np.asarray(Q, dtype=np.float64)
    if Q.ndim != 2 or Q.shape[1] == 0:
        raise ValueError(f"Q must be a 2-D array (states, actions), got shape {Q.shape}")
    return np.argmax(Q, axis=1).astype(np.int64)


def optimal_actions(Q: np.ndarray, atol: float = 1e-6) -> np.ndarray:
    """Which actions are greedy in each state, allowing ties within ``atol``.

    A state may have several optimal actions (a FrozenLake corner where two moves are equally
    good); comparing policies by ``argmax`` alone would count those as disagreements.

    Args:
        Q: ``float[S, A]`` action values (e.g. value iteration's optimal Q).
        atol: actions within ``atol`` of the best count as optimal, >= 0.

    Returns:
        ``bool[S, A]``, at least one True per row.

    >>> optimal_actions(np.array([[1.0, 1.0, 0.0]])).tolist()
    [[True, True, False]]
    """
    Q = np.asarray(Q, dtype=np.float64)
    if Q.ndim != 2 or Q.shape[1] == 0:
        raise ValueError(f"Q must be a 2-D array (states, actions), got shape {Q.shape}")
    if not atol >= 0:
        raise ValueError(f"atol must be >= 0, got {atol!r}")
    return Q >= Q.max(axis=1, keepdims=True) - atol


def terminal_states(P: TransitionTable) -> np.ndarray:
    """Mark the states from which every action ends the episode at once (holes, goal).

    Their value is 0 and their action is irrelevant, so policy comparisons skip them.

    Args:
        P: gymnasium toy-text table.

    Returns:
        ``bool[S]``.

    >>> from dqn_lessons.envs import make_frozen_lake
    >>> np.flatnonzero(terminal_states(make_frozen_lake().unwrapped.P)).tolist()
    [5, 7, 11, 12, 15]
    """
    arrays = transition_arrays(P)
    return np.all(np.isclose(arrays.D.sum(axis=2), 1.0), axis=1)


def policy_agreement(
    policy: np.ndarray, reference: np.ndarray, states: np.ndarray | None = None
) -> float:
    """Fraction of states in which two policies choose an acceptable action.

    Args:
        policy: ``int[S]``, the actions to check.
        reference: either ``int[S]`` (another policy: the actions must be equal) or
            ``bool[S, A]`` (e.g. ``optimal_actions(Q_star)``: the action must be allowed).
        states: optional ``bool[S]`` mask or integer indices of the states to compare
            (e.g. ``~terminal_states(P)``); default all.

    Returns:
        A float in [0, 1].

    >>> policy_agreement(np.array([0, 1, 2]), np.array([0, 1, 0]))
    0.6666666666666666
    >>> policy_agreement(np.array([0, 1]), np.array([[True, True], [True, False]]))
    0.5
    """
    policy = np.asarray(policy)
    reference = np.asarray(reference)
    if policy.ndim != 1:
        raise ValueError(f"policy must be 1-D (states,), got shape {policy.shape}")
    if reference.shape[:1] != policy.shape or reference.ndim not in (1, 2):
        raise ValueError(
            f"reference must have shape ({len(policy)},) or ({len(policy)}, actions), "
            f"got {reference.shape}"
        )
    if reference.ndim == 1:
        agree = policy == reference
    else:
        if policy.min() < 0 or policy.max() >= reference.shape[1]:
            raise ValueError(f"policy actions must be in [0, {reference.shape[1] - 1}]")
        agree = reference[np.arange(len(policy)), policy].astype(bool)
    if states is not None:
        agree = agree[np.asarray(states)]
    if agree.size == 0:
        raise ValueError("states must select at least one state")
    return float(np.mean(agree))


def _check_discrete(env: gym.Env) -> tuple[int, int]:
    obs_space, act_space = env.observation_space, env.action_space
    if not isinstance(obs_space, gym.spaces.Discrete) or not isinstance(
        act_space, gym.spaces.Discrete
    ):
        raise ValueError(
            "env must have Discrete observation and action spaces (a table needs finite "
            f"states), got {obs_space} and {act_space}"
        )
    return int(obs_space.n), int(act_space.n)


def evaluate_policy(
    env: gym.Env,
    policy: np.ndarray,
    episodes: int = 100,
    seed: SeedLike = None,
    max_steps: int = 100_000,
) -> np.ndarray:
    """Run a fixed deterministic policy for some episodes and return their returns.

    Args:
        env: a gymnasium env with Discrete spaces (its time limit ends long episodes).
        policy: ``int[S]``, the action of every state.
        episodes: number of episodes, >= 1.
        seed: int, Generator or None; the env's first reset is seeded from it.
        max_steps: a guard for envs without a time limit: an episode stops after this many steps.

    Returns:
        ``float64[episodes]`` undiscounted returns (for FrozenLake: 1 if the goal was reached).

    >>> from dqn_lessons.envs import make_frozen_lake
    >>> evaluate_policy(make_frozen_lake(is_slippery=False), np.zeros(16, int), 2, seed=0)
    array([0., 0.])
    """
    n_states, n_actions = _check_discrete(env)
    policy = np.asarray(policy)
    if policy.shape != (n_states,) or policy.min() < 0 or policy.max() >= n_actions:
        raise ValueError(f"policy must be ints in [0, {n_actions - 1}] of shape ({n_states},)")
    check_int("episodes", episodes, 1)
    rng = as_generator(seed)
    returns = np.zeros(int(episodes))
    state, _ = env.reset(seed=child_seed(rng))
    for episode in range(int(episodes)):
        if episode > 0:
            state, _ = env.reset()
        for _ in range(int(max_steps)):
            state, reward, terminated, truncated, _ = env.step(int(policy[state]))
            returns[episode] += reward
            if terminated or truncated:
                break
    return returns


def td_update(
    Q: np.ndarray,
    s: int,
    a: int,
    r: float,
    s_next: int,
    terminated: bool,
    alpha: float,
    gamma: float,
) -> np.ndarray:
    """One Q-learning step on a copy of the table (the input is left unchanged).

    ``Q[s, a] += α (r + γ (1 - terminated) max_a' Q[s_next, a'] - Q[s, a])``. A time-limit
    truncation is *not* ``terminated``: pass ``terminated=False`` and the step bootstraps.

    Args:
        Q: ``float[S, A]`` action values.
        s, a: the state and the action taken.
        r: the reward received.
        s_next: the state reached.
        terminated: True if the episode ended there (hole, goal): no bootstrap.
        alpha: learning rate in (0, 1].
        gamma: discount factor in [0, 1].

    Returns:
        ``float64[S, A]``, the updated copy.

    >>> Q = np.array([[0.5, 0.0], [0.2, 0.8]])
    >>> td_update(Q, 0, 0, 0.0, 1, False, alpha=0.1, gamma=0.9)[0, 0].round(4)
    np.float64(0.522)
    >>> td_update(Q, 0, 0, 0.0, 1, True, alpha=0.1, gamma=0.9)[0, 0].round(4)
    np.float64(0.45)
    """
    alpha = _check_unit_interval("alpha", alpha, low_open=True)
    gamma = _check_unit_interval("gamma", gamma)
    Q = np.array(Q, dtype=np.float64)
    if Q.ndim != 2:
        raise ValueError(f"Q must be a 2-D array (states, actions), got shape {Q.shape}")
    _td_update_in_place(Q, int(s), int(a), float(r), int(s_next), bool(terminated), alpha, gamma)
    return Q


def _td_update_in_place(
    Q: np.ndarray,
    s: int,
    a: int,
    r: float,
    s_next: int,
    terminated: bool,
    alpha: float,
    gamma: float,
) -> None:
    # Bootstrap on terminated only: a time limit does not make the next state worthless.
    target = r + gamma * (1.0 - float(terminated)) * Q[s_next].max()
    Q[s, a] += alpha * (target - Q[s, a])


def epsilon_greedy_probabilities(q_values: np.ndarray, epsilon: float) -> np.ndarray:
    """The probability of each action under ε-greedy with random tie-breaking.

    With probability ε the action is uniform over all ``A`` actions; otherwise it is uniform
    over the greedy actions (all those equal to the maximum). So each action gets ``ε / A``,
    and each of the ``k`` tied greedy actions gets ``(1 - ε) / k`` on top.

    Args:
        q_values: ``float[A]``, the action values of one state (finite).
        epsilon: exploration rate in [0, 1].

    Returns:
        ``float64[A]``, summing to 1.

    >>> epsilon_greedy_probabilities(np.array([1.0, 1.0, 0.0, 0.0]), 0.2).tolist()
    [0.45, 0.45, 0.05, 0.05]
    """
    epsilon = _check_unit_interval("epsilon", epsilon)
    q_values = np.asarray(q_values, dtype=np.float64)
    if q_values.ndim != 1 or q_values.size == 0 or not np.all(np.isfinite(q_values)):
        raise ValueError(
            f"q_values must be a non-empty 1-D array of finite numbers, got {q_values!r}"
        )
    greedy = q_values == q_values.max()
    return epsilon / q_values.size + (1.0 - epsilon) * greedy / greedy.sum()


def q_learning(
    env: gym.Env,
    episodes: int,
    alpha: float,
    gamma: float,
    epsilon: float,
    seed: SeedLike = None,
    q_init: float = 0.0,
    progress: bool = False,
    initial_table: np.ndarray | None = None,
) -> QLearningResult:
    """Tabular Q-learning with a constant ε-greedy behaviour policy.

    After every step ``(s, a, r, s')`` the table moves towards the TD target::

        Q(s, a) <- (1 - α) Q(s, a) + α [r + γ (1 - terminated) max_a' Q(s', a')]

    which is the paper's Q equation (§II-A) with the end of an episode made explicit. Only
    ``terminated`` stops the bootstrap; a ``truncated`` step (time limit) still bootstraps,
    because the state it reached has a value. With probability ε the action is uniform at
    random, otherwise greedy with ties broken at random (so an all-zero table explores too).

    Args:
        env: a gymnasium env with Discrete observation and action spaces.
        episodes: number of training episodes, >= 1.
        alpha: learning rate α in (0, 1].
        gamma: discount factor γ in [0, 1].
        epsilon: exploration rate ε in [0, 1].
        seed: int, Generator or None. All randomness comes from it: the env is reset once
            with a seed drawn from it, and the ε-greedy choices draw from it.
        q_init: the initial value of every table entry (finite); ignored when
            ``initial_table`` is given.
        progress: show a ``tqdm.auto`` progress bar over episodes.
        initial_table: ``float[S, A]`` to start from instead of a fresh table (e.g. the ``Q``
            of an earlier call, to train in stages with a changing ε); copied, not modified.

    Returns:
        ``QLearningResult(Q, returns)``: ``float64[S, A]`` and ``float64[episodes]``.

    Raises:
        ValueError: for parameters out of range (the message names the parameter) or an env
            without Discrete spaces.

    >>> from dqn_lessons.envs import make_frozen_lake
    >>> result = q_learning(make_frozen_lake(is_slippery=False), 300, 0.5, 0.9, 0.2, seed=0)
    >>> result.Q.shape, result.returns.shape
    ((16, 4), (300,))
    >>> more = q_learning(make_frozen_lake(is_slippery=False), 10, 0.5, 0.9, 0.0, seed=1,
    ...                   initial_table=result.Q)
    >>> float(more.returns.mean())
    1.0
    """
    n_states, n_actions = _check_discrete(env)
    check_int("episodes", episodes, 1)
    alpha = _check_unit_interval("alpha", alpha, low_open=True)
    gamma = _check_unit_interval("gamma", gamma)
    epsilon = _check_unit_interval("epsilon", epsilon)
    if not np.isfinite(q_init):
        raise ValueError(f"q_init must be a finite number, got {q_init!r}")
    if initial_table is None:
        Q = np.full((n_states, n_actions), float(q_init))
    else:
        try:
            Q = np.array(initial_table, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError("initial_table must be an array of numbers") from None
        if Q.shape != (n_states, n_actions):
            raise ValueError(
                f"initial_table must have shape ({n_states}, {n_actions}) (states, actions), "
                f"got {Q.shape}"
            )
        if not np.all(np.isfinite(Q)):
            raise ValueError("initial_table must hold finite values only (no NaN or inf)")
    rng = as_generator(seed)
    returns = np.zeros(int(episodes))
    loop = range(int(episodes))
    if progress:
        from tqdm.auto import tqdm

        loop = tqdm(loop, desc="Q-learning", unit="episode")
    state, _ = env.reset(seed=child_seed(rng))  # the only seeded reset: later resets continue
    for episode in loop:
        if episode > 0:
            state, _ = env.reset()
        done = False
        while not done:
            # ε-greedy: explore with probability ε, else a greedy action (random among ties).
            if rng.random() < epsilon:
                action = int(rng.integers(n_actions))
            else:
                best = np.flatnonzero(Q[state] == Q[state].max())
                action = int(best[0] if len(best) == 1 else best[rng.integers(len(best))])
            next_state, reward, terminated, truncated, _ = env.step(action)
            _td_update_in_place(
                Q, state, action, float(reward), next_state, bool(terminated), alpha, gamma
            )
            returns[episode] += reward
            state = next_state
            done = terminated or truncated
    return QLearningResult(Q, returns)


def _random_argmax(values: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """``argmax`` of every row of ``float[N, K]``, ties broken uniformly at random."""
    ties = values == values.max(axis=1, keepdims=True)
    return np.argmax(np.where(ties, rng.random(values.shape), -1.0), axis=1)


def _epsilon_greedy_rows(
    values: np.ndarray, epsilon: float, rng: np.random.Generator
) -> np.ndarray:
    """ε-greedy action of every row of ``float[N, K]`` (uniform with probability ε)."""
    explore = rng.random(values.shape[0]) < epsilon
    return np.where(
        explore, rng.integers(values.shape[1], size=values.shape[0]), _random_argmax(values, rng)
    )


def maximisation_bias(
    method: str = "q_learning",
    episodes: int = 300,
    runs: int = 1000,
    alpha: float = 0.1,
    gamma: float = 1.0,
    epsilon: float = 0.1,
    n_b_actions: int = 10,
    reward_mean: float = -0.1,
    reward_std: float = 1.0,
    seed: SeedLike = None,
) -> MaximisationBiasResult:
    """Q-learning or double Q-learning on the maximisation-bias MDP (Sutton & Barto, §6.7).

    The MDP: every episode starts in state A, which has two actions. *Right* ends the episode
    with reward 0. *Left* gives reward 0 and leads to state B, which has ``n_b_actions``
    actions; each ends the episode with a reward drawn from ``N(reward_mean, reward_std²)``.
    With ``reward_mean < 0`` going left is worse on average, so the optimal policy goes right.
    But Q-learning's target for ``(A, left)`` is ``γ max_b Q(B, b)``: the max over noisy
    estimates of equal true value is biased upwards (positive while the estimates are noisy),
    so Q-learning first prefers left. Double Q-learning keeps two tables, picks the argmax
    with one and evaluates it with the other (the table to update is chosen by a fair coin),
    which removes that bias.

    Both behave ε-greedily on their (summed) tables with random tie-breaking; the runs are
    independent and simulated together (vectorised over runs), all from one seed.

    Args:
        method: ``"q_learning"`` or ``"double_q_learning"``.
        episodes: episodes per run, >= 1.
        runs: independent runs averaged, >= 1.
        alpha: learning rate in (0, 1].
        gamma: discount factor in [0, 1].
        epsilon: exploration rate in [0, 1].
        n_b_actions: number of actions in B, >= 1.
        reward_mean, reward_std: the reward distribution of B's actions (finite, std >= 0).
        seed: int, Generator or None.

    Returns:
        ``MaximisationBiasResult(left, q_left, Q_A)``.

    Raises:
        ValueError: for an unknown ``method`` or a parameter out of range (named).

    Over episodes 11-50, Q-learning goes left in about 90% of 500 runs, double Q-learning in
    about 25% (and falling towards ε/2 = 5%):

    >>> q = maximisation_bias("q_learning", episodes=50, runs=500, seed=0)
    >>> double = maximisation_bias("double_q_learning", episodes=50, runs=500, seed=0)
    >>> bool(q.left[10:].mean() > 0.8 and double.left[10:].mean() < 0.35)
    True
    """
    if method not in ("q_learning", "double_q_learning"):
        raise ValueError(f"method must be 'q_learning' or 'double_q_learning', got {method!r}")
    for name, value in (("episodes", episodes), ("runs", runs), ("n_b_actions", n_b_actions)):
        check_int(name, value, 1)
    alpha = _check_unit_interval("alpha", alpha, low_open=True)
    gamma = _check_unit_interval("gamma", gamma)
    epsilon = _check_unit_interval("epsilon", epsilon)
    if not np.isfinite(reward_mean):
        raise ValueError(f"reward_mean must be a finite number, got {reward_mean!r}")
    if not (np.isfinite(reward_std) and reward_std >= 0):
        raise ValueError(f"reward_std must be a finite number >= 0, got {reward_std!r}")
    rng = as_generator(seed)
    runs, episodes = int(runs), int(episodes)
    tables = 2 if method == "double_q_learning" else 1
    QA = np.zeros((tables, runs, 2))  # action 0 = left (to B), 1 = right (ends, reward 0)
    QB = np.zeros((tables, runs, int(n_b_actions)))
    rows = np.arange(runs)
    left = np.zeros(episodes)
    q_left = np.zeros(episodes)
    for episode in range(episodes):
        # In A: act, then update Q(A, a) before acting in B (online, as in the loop of lesson 02).
        a = _epsilon_greedy_rows(QA.sum(axis=0), epsilon, rng)
        went_left = a == 0
        if tables == 1:
            update, other = np.zeros(runs, dtype=np.int64), np.zeros(runs, dtype=np.int64)
            next_value = QB[0].max(axis=1)
        else:
            update = (rng.random(runs) < 0.5).astype(np.int64)  # the coin: which table learns
            other = 1 - update
            best = _random_argmax(QB[update, rows], rng)  # chosen by the table that learns ...
            next_value = QB[other, rows, best]  # ... evaluated by the other one
        target = np.where(went_left, gamma * next_value, 0.0)
        QA[update, rows, a] += alpha * (target - QA[update, rows, a])
        # In B (only the runs that went left): act, get a noisy reward, the episode ends.
        b = _epsilon_greedy_rows(QB.sum(axis=0), epsilon, rng)
        reward = rng.normal(reward_mean, reward_std, size=runs)
        learner = (rng.random(runs) < 0.5).astype(np.int64) if tables == 2 else update
        r_, l_, b_ = rows[went_left], learner[went_left], b[went_left]
        QB[l_, r_, b_] += alpha * (reward[went_left] - QB[l_, r_, b_])
        left[episode] = went_left.mean()
        q_left[episode] = QA[:, :, 0].mean()
    return MaximisationBiasResult(left, q_left, QA.mean(axis=0))


CARTPOLE_BOUNDS = np.array([[-2.4, 2.4], [-3.0, 3.0], [-0.21, 0.21], [-3.5, 3.5]])
"""``float64[4, 2]``: the (low, high) range of each CartPole feature used to discretise it:
cart position, cart velocity, pole angle (rad), pole angular velocity. Values outside are
clipped into the first or last bin."""


def discretise(observations: np.ndarray, bins: int, bounds: np.ndarray) -> np.ndarray:
    """Map continuous observations to the index of their cell in an equal-width grid.

    Each feature ``j`` is cut into ``bins`` equal intervals over ``bounds[j]``; the cell index
    is the mixed-radix number of the per-feature bin indices, so there are ``bins ** d`` cells.

    Args:
        observations: ``float[N, d]``.
        bins: intervals per feature, >= 1.
        bounds: ``float[d, 2]`` (low, high) per feature, low < high.

    Returns:
        ``int64[N]`` cell indices in ``[0, bins ** d)``.

    >>> discretise(np.array([[0.1, 0.9], [0.9, 0.1]]), 2, np.array([[0.0, 1.0], [0.0, 1.0]]))
    array([1, 2])
    """
    observations = np.asarray(observations, dtype=np.float64)
    bounds = np.asarray(bounds, dtype=np.float64)
    check_int("bins", bins, 1)
    if observations.ndim != 2 or bounds.shape != (observations.shape[1], 2):
        raise ValueError(
            f"observations must be (N, d) and bounds (d, 2), got {observations.shape} "
            f"and {bounds.shape}"
        )
    if not np.all(bounds[:, 0] < bounds[:, 1]):
        raise ValueError("bounds must have low < high for every feature")
    if not np.all(np.isfinite(observations)):
        raise ValueError("observations must be finite")
    scaled = (observations - bounds[:, 0]) / (bounds[:, 1] - bounds[:, 0])
    per_feature = np.clip((scaled * bins).astype(np.int64), 0, int(bins) - 1)
    radix = int(bins) ** np.arange(observations.shape[1] - 1, -1, -1, dtype=np.int64)
    return per_feature @ radix


def count_visited_cells(observations: np.ndarray, bins: int, bounds: np.ndarray) -> int:
    """How many distinct grid cells (see ``discretise``) the observations fall into.

    >>> count_visited_cells(np.array([[0.1], [0.2], [0.9]]), 2, np.array([[0.0, 1.0]]))
    2
    """
    return int(np.unique(discretise(observations, bins, bounds)).size)


def random_policy_observations(env: gym.Env, steps: int, seed: SeedLike = None) -> np.ndarray:
    """Observations seen by a uniformly random policy over ``steps`` environment steps.

    Args:
        env: a gymnasium env with a Box observation space and a Discrete action space.
        steps: number of steps to collect, >= 1 (episodes restart as needed).
        seed: int, Generator or None; seeds the first reset and the random actions.

    Returns:
        ``float64[steps, obs_dim]``, the state in which each action was taken.

    >>> from dqn_lessons.envs import make_cartpole
    >>> random_policy_observations(make_cartpole(), 50, seed=0).shape
    (50, 4)
    """
    check_int("steps", steps, 1)
    if not isinstance(env.action_space, gym.spaces.Discrete):
        raise ValueError(f"env must have a Discrete action space, got {env.action_space}")
    rng = as_generator(seed)
    n_actions = int(env.action_space.n)
    obs, _ = env.reset(seed=child_seed(rng))
    observations = np.zeros((int(steps), int(np.prod(env.observation_space.shape))))
    for t in range(int(steps)):
        observations[t] = np.ravel(obs)
        obs, _, terminated, truncated, _ = env.step(int(rng.integers(n_actions)))
        if terminated or truncated:
            obs, _ = env.reset()
    return observations
