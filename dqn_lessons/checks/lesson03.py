"""Checks for lesson 03 (DQN on the paper's CartPole).

Four exercises, each held against the package's one implementation:

* 03.1 the DQN target ``y = r + γ (1 − terminated) max_a′ Q_θ(s′, a′)``, without gradient —
  against :func:`dqn_lessons.agent.bootstrap_targets` and
  :func:`dqn_lessons.agent.target_network_values`;
* 03.2 one learning step (target, MSE over Q(s, a), Adam) — against :meth:`DQNAgent.learn`
  from the same weights on the same batches (loss and updated weights within 1e-6);
* 03.3 the training loop — behaviour on a watched environment, memory and agent (what is
  stored, when learning starts, the ε of each step, what is scored), then optionally whether
  it is :func:`dqn_lessons.train.train`'s run draw for draw;
* 03.4 the target-network / Double DQN target — against ``target_network_values``.

Every check is deterministic: its networks, batches and runs are seeded.
"""

from __future__ import annotations

import contextlib
import copy
import inspect
from dataclasses import replace

import gymnasium as gym
import numpy as np
import torch

from ..agent import DQNAgent, bootstrap_targets, target_network_values, torch_threads
from ..config import PAPER_CONFIGS
from ..envs import make_cartpole
from ..exploration import EpsilonGreedy
from ..memory import Batch
from ..networks import QNetwork
from ..train import train
from . import Checker, call, describe_step_difference

__all__ = [
    "check_dqn_target",
    "check_learn_step",
    "check_training_loop",
    "check_target_network_target",
    "LOOP_CHECK_CONFIG",
]

GAMMA = PAPER_CONFIGS["cl1"].gamma
STATE_DIM, N_ACTIONS = 4, 2

#: The short run of the training-loop check: a 40-step time limit so that random play reaches
#: it (truncations happen), a final reward of -1 (a terminal step pays something), learning
#: from 100 stored transitions with batches of 32, ε decaying by 1% per learning step to 0.2
#: (so that the floor is reached), and a memory that keeps all 700 transitions of the run.
LOOP_CHECK_CONFIG = replace(
    PAPER_CONFIGS["cl1"],
    seed=4,
    episodes=1000,
    max_steps=700,
    max_episode_steps=40,
    final_reward=-1.0,
    learning_starts=100,
    batch_size=32,
    epsilon_decay=0.01,
    epsilon_min=0.2,
    memory_size=1000,
)

_NO_GRAD_HINT = (
    "the target must be a constant: compute Q(s′, ·) under `with torch.no_grad():` (or call "
    "`.detach()`), so that no gradient flows through y (a semi-gradient method)"
)
_TERMINATED_HINT = (
    "after a terminal step nothing follows: its target is the reward alone, the next state's "
    "values must not count (a truncation, terminated = 0, still bootstraps)"
)
_NEXT_STATE_HINT = (
    "the bootstrap values the NEXT state: the best Q-value of s′ (the batch's next states), "
    "not of the state the step started in"
)


# ----------------------------------------------------------------------------------------------
# Shared test material: seeded networks and batches made of real CartPole transitions
# ----------------------------------------------------------------------------------------------


def _network(seed: int) -> QNetwork:
    return QNetwork(STATE_DIM, N_ACTIONS, (64, 64), generator=torch.Generator().manual_seed(seed))


def _rollout(seed: int, steps: int = 400, time_limit: int = 30) -> Batch:
    """Random-action transitions of a CartPole with a short time limit (both endings occur).

    Returns a Batch of all of them (time order) plus, in ``indices``, 0 = ordinary step,
    1 = terminal step, 2 = time-limit truncation.
    """
    rng = np.random.default_rng(seed)
    env = make_cartpole(max_episode_steps=time_limit)
    rows, kinds = [], []
    state, _ = env.reset(seed=seed)
    while len(rows) < steps:
        action = int(rng.integers(N_ACTIONS))
        next_state, reward, terminated, truncated, _ = env.step(action)
        rows.append((state, action, reward, next_state, float(terminated)))
        kinds.append(1 if terminated else 2 if truncated else 0)
        state = next_state
        if terminated or truncated:
            state, _ = env.reset()
    env.close()
    states, actions, rewards, next_states, terminated = zip(*rows, strict=True)
    return Batch(
        states=np.asarray(states, dtype=np.float32),
        actions=np.asarray(actions, dtype=np.int64),
        rewards=np.asarray(rewards, dtype=np.float32),
        next_states=np.asarray(next_states, dtype=np.float32),
        terminated=np.asarray(terminated, dtype=np.float32),
        indices=np.asarray(kinds, dtype=np.int64),
        weights=None,
    )


def _take(pool: Batch, rows: np.ndarray) -> Batch:
    rows = np.asarray(rows, dtype=np.int64)
    return Batch(
        states=pool.states[rows].copy(),
        actions=pool.actions[rows].copy(),
        rewards=pool.rewards[rows].copy(),
        next_states=pool.next_states[rows].copy(),
        terminated=pool.terminated[rows].copy(),
        indices=np.arange(len(rows), dtype=np.int64),
        weights=None,
    )


def _batches(seed: int) -> dict[str, Batch]:
    """Named batches: ordinary steps only; one terminal step; one truncation; a mixed 64."""
    pool = _rollout(seed)
    rng = np.random.default_rng(seed + 1)
    kinds = pool.indices
    ordinary = np.flatnonzero(kinds == 0)
    terminal = np.flatnonzero(kinds == 1)
    truncation = np.flatnonzero(kinds == 2)
    return {
        "8 ordinary steps (no episode ends)": _take(pool, rng.choice(ordinary, 8, replace=False)),
        "a terminal step (pole fell: r = 0, terminated = 1) among 3 ordinary ones": _take(
            pool, np.r_[rng.choice(ordinary, 3, replace=False), terminal[:1]]
        ),
        "a time-limit truncation (r = 1, terminated = 0: it must bootstrap) among 3 ordinary ones": _take(
            pool, np.r_[rng.choice(ordinary, 3, replace=False), truncation[:1]]
        ),
        "a batch of 64 mixed transitions (terminal steps and truncations included)": _take(
            pool, np.r_[terminal[:4], truncation[:4], rng.choice(ordinary, 56, replace=False)]
        ),
    }


def _tensors(batch: Batch):
    return (
        torch.from_numpy(batch.states),
        torch.from_numpy(batch.actions),
        torch.from_numpy(batch.rewards),
        torch.from_numpy(batch.next_states),
        torch.from_numpy(batch.terminated),
    )


def _as_vector(check: Checker, label: str, value, size: int) -> np.ndarray:
    """The learner's target as a (size,) float64 array, failing clearly on a wrong type/shape."""
    if isinstance(value, torch.Tensor):
        if value.requires_grad:
            check.fail(
                label,
                "the target you returned carries a gradient (requires_grad=True)",
                _NO_GRAD_HINT,
            )
        value = value.detach().numpy()
    array = np.asarray(value, dtype=np.float64)
    if array.shape != (size,):
        check.fail(
            label,
            f"expected a target of shape ({size},), one per transition, got shape {array.shape}",
            "take the max over the actions (one value per row) without keeping a trailing "
            "dimension of size 1",
        )
    return array


def _diagnose(got: np.ndarray, variants: dict[str, np.ndarray], default: str) -> str:
    """The hint of the first wrong variant ``got`` matches, else ``default``."""
    for hint, value in variants.items():
        if got.shape == value.shape and np.allclose(got, value, atol=1e-5, rtol=1e-5):
            return hint
    return default


# ----------------------------------------------------------------------------------------------
# 03.1 The DQN target
# ----------------------------------------------------------------------------------------------


def check_dqn_target(dqn_target) -> None:
    """Check exercise 03.1: ``dqn_target(online, batch, gamma)`` returns y, without gradient.

    The expected value is the package's ``bootstrap_targets(r, target_network_values(s′, online,
    online, False), terminated, γ)`` — the target of ``DQNAgent.learn`` without a target network.

    Cases: ordinary steps, a terminal step (y = r), a time-limit truncation (terminated = 0, so it
    bootstraps), a mixed batch of 64, and a second γ. The returned y must be a (B,) tensor or array
    that carries no gradient.

    Args:
        dqn_target: the learner's function ``(online, batch, gamma) -> (B,)``.

    Raises:
        CheckFailed: naming the case, the expected and returned targets and the likely mistake.
    """
    check = Checker("03.1", "the DQN target")
    online = _network(31)
    for gamma in (GAMMA, 0.5):
        for name, batch in _batches(31).items():
            if gamma != GAMMA and not name.startswith("a batch of 64"):
                continue
            label = f"{name}, γ = {gamma}"
            states, _, rewards, next_states, terminated = _tensors(batch)
            got = call(check, label, dqn_target, online, batch, gamma)
            got = _as_vector(check, label, got, len(batch.rewards))
            with torch.no_grad():
                next_max = target_network_values(next_states, online, online, False)
                state_max = online(states).max(dim=1).values
            expected = bootstrap_targets(rewards, next_max, terminated, gamma).numpy()
            hint = _diagnose(
                got,
                {
                    _TERMINATED_HINT: (rewards + gamma * next_max).numpy(),
                    _NEXT_STATE_HINT: bootstrap_targets(
                        rewards, state_max, terminated, gamma
                    ).numpy(),
                    "use the γ passed in (`gamma`), not a fixed 0.95": bootstrap_targets(
                        rewards, next_max, terminated, GAMMA
                    ).numpy(),
                },
                "the target is the reward plus γ times the best Q-value of the next state "
                "(nothing after a terminal step), one value per transition",
            )
            check.case(label, got, expected.astype(np.float64), hint=hint, atol=1e-5, rtol=1e-5)
    check.done()


# ----------------------------------------------------------------------------------------------
# 03.2 One learning step
# ----------------------------------------------------------------------------------------------


def _mistaken_losses(online, batch: Batch, gamma: float) -> dict[str, float]:
    """Losses a typical wrong learning step would report, from ``online``'s current weights."""
    states, actions, rewards, next_states, terminated = _tensors(batch)
    with torch.no_grad():
        q_s = online(states)
        next_max = online(next_states).max(dim=1).values
        q_sa = q_s.gather(1, actions.unsqueeze(1)).squeeze(1)
        y = bootstrap_targets(rewards, next_max, terminated, gamma)
        return {
            _TERMINATED_HINT: float(torch.mean((q_sa - (rewards + gamma * next_max)) ** 2)),
            _NEXT_STATE_HINT: float(
                torch.mean(
                    (q_sa - bootstrap_targets(rewards, q_s.max(1).values, terminated, gamma)) ** 2
                )
            ),
            "the loss is over Q(s, a) of the action TAKEN in each transition (pick that "
            "column of each row), not the largest Q-value of s": float(
                torch.mean((q_s.max(1).values - y) ** 2)
            ),
            "the loss is the MEAN of the squared errors over the batch, not their sum": float(
                torch.sum((q_sa - y) ** 2)
            ),
        }


def _max_weight_gap(a: torch.nn.Module, b: torch.nn.Module) -> float:
    return max(
        float((p - q).abs().max())
        for p, q in zip(a.state_dict().values(), b.state_dict().values(), strict=True)
    )


def check_learn_step(learn_step) -> None:
    """Check exercise 03.2: ``learn_step(online, optimizer, batch, gamma)`` is ``DQNAgent.learn``.

    Two copies of one seeded ``DQNAgent`` (the paper's cl1 settings, no target network) take the
    same four consecutive learning steps: the package's ``agent.learn(batch)`` on one, the
    learner's ``learn_step(agent.online, agent.optimizer, batch, gamma)`` on the other. After
    every step the returned loss and every updated weight must agree within 1e-6. The batches:
    ordinary steps, a terminal step, a time-limit truncation, a mixed batch of 64.

    Args:
        learn_step: the learner's function; returns the loss as a float.

    Raises:
        CheckFailed: naming the step, what differed (loss or weights) and the likely mistake
            (a missing (1 − terminated), Q(s, ·) for Q(s′, ·), a gradient through the target, a
            forgotten ``zero_grad``, a sum for the mean).
    """
    check = Checker("03.2", "one DQN learning step")
    config = replace(PAPER_CONFIGS["cl1"], seed=32)
    reference = DQNAgent(STATE_DIM, N_ACTIONS, config, np.random.default_rng(config.seed))
    learner = copy.deepcopy(reference)
    for step, (name, batch) in enumerate(_batches(32).items(), start=1):
        label = f"learning step {step}: {name}"
        mistakes = _mistaken_losses(reference.online, batch, config.gamma)
        expected_loss = reference.learn(batch)
        before = copy.deepcopy(learner.online)
        got = call(check, label, learn_step, learner.online, learner.optimizer, batch, config.gamma)
        if isinstance(got, torch.Tensor):
            if got.numel() != 1:
                check.fail(
                    label,
                    f"expected the loss as one number, got a tensor of shape {tuple(got.shape)}",
                    "return the loss as one plain number (the mean over the batch)",
                )
            got = got.item()
        if not isinstance(got, (float, int, np.floating)):
            check.fail(
                label,
                f"expected the loss as a float, got {type(got).__name__}",
                "return the loss as a plain Python float, after the optimiser step",
            )
        hint = _diagnose(
            np.asarray([got]),
            {h: np.asarray([v]) for h, v in mistakes.items()},
            "the loss is the mean squared difference between Q(s, a) of the actions taken "
            "and the targets of exercise 03.1",
        )
        check.case(f"{label} — the loss", float(got), expected_loss, hint=hint)
        gap = _max_weight_gap(learner.online, reference.online)
        if _max_weight_gap(learner.online, before) == 0.0:
            weight_hint = (
                "your weights did not change: after back-propagating the loss, let the "
                "optimiser take its step"
            )
        elif step == 1:
            weight_hint = (
                "the loss was right but the update was not: " + _NO_GRAD_HINT + "; then clear "
                "the old gradients, back-propagate the loss and take one optimiser step, once "
                "each"
            )
        else:
            weight_hint = (
                "the first step was right, this one was not: clear the gradients before "
                "back-propagating; otherwise the gradients of the previous steps add up"
            )
        check.ok(
            f"{label} — the updated weights",
            gap <= 1e-6,
            f"after the step your weights differ from DQNAgent.learn's by up to {gap:.3g} "
            "(tolerance 1e-6)",
            hint=weight_hint,
        )
    check.done()


# ----------------------------------------------------------------------------------------------
# 03.3 The training loop
# ----------------------------------------------------------------------------------------------

_ORDER_HINT = (
    "to be the same run as train, draw in train's order: one generator seeded with "
    "config.seed; the agent made before the memory, which shares the generator; one seeded "
    "reset, by child_seed, and later resets without a seed; ε from the schedule only while "
    "learning"
)
_WATCHED_HINT = (
    "build the environment with make_cartpole, the memory with ReplayMemory and the agent "
    "with DQNAgent, as the lesson does: the check watches what goes through them"
)


class _Record:
    """What the learner's loop did, as seen by the watched environment, memory and agent."""

    def __init__(self) -> None:
        self.transitions: list[tuple] = []  # (s, a, r, s2, terminated, truncated) per env step
        self.resets = 0
        self.adds: list[tuple] = []  # (s, a, r, s2, terminated, env steps so far)
        self.acts: list[tuple] = []  # (state, epsilon, env steps so far)
        self.samples: list[tuple] = []  # (batch_size, len(memory), env steps so far)
        self.learns: list[int] = []  # env steps so far at each agent.learn
        self.error: str = ""


def _watched_classes(record: _Record):
    """make_cartpole, ReplayMemory and DQNAgent that tell ``record`` what goes through them."""
    from .. import agent as agent_module
    from .. import envs as envs_module
    from .. import memory as memory_module

    real_make = envs_module.make_cartpole

    class _WatchedEnv(gym.Wrapper):
        def __init__(self, env):
            super().__init__(env)
            self._state, self._ended = None, True

        def reset(self, **kwargs):
            record.resets += 1
            state, info = self.env.reset(**kwargs)
            self._state, self._ended = np.array(state, copy=True), False
            return state, info

        def step(self, action):
            if self._ended:
                record.error = (
                    "env.step() was called after the episode had ended (terminated or "
                    "truncated) or before env.reset()"
                )
                raise RuntimeError(record.error + ": reset after every finished episode")
            state, reward, terminated, truncated, info = self.env.step(action)
            record.transitions.append(
                (
                    self._state,
                    int(action),
                    float(reward),
                    np.array(state, copy=True),
                    bool(terminated),
                    bool(truncated),
                )
            )
            self._state, self._ended = np.array(state, copy=True), bool(terminated or truncated)
            return state, reward, terminated, truncated, info

    def make_cartpole(*args, **kwargs):
        return _WatchedEnv(real_make(*args, **kwargs))

    class ReplayMemory(memory_module.ReplayMemory):
        def add(self, state, action, reward, next_state, terminated) -> None:
            record.adds.append(
                (
                    np.array(state, dtype=np.float32),
                    int(action),
                    float(reward),
                    np.array(next_state, dtype=np.float32),
                    float(terminated),
                    len(record.transitions),
                )
            )
            super().add(state, action, reward, next_state, terminated)

        def sample(self, batch_size, state=None):
            record.samples.append((int(batch_size), len(self), len(record.transitions)))
            return super().sample(batch_size, state)

    class DQNAgent(agent_module.DQNAgent):
        def act(self, state, epsilon):
            record.acts.append(
                (np.array(state, copy=True), float(epsilon), len(record.transitions))
            )
            return super().act(state, epsilon)

        def learn(self, batch):
            record.learns.append(len(record.transitions))
            return super().learn(batch)

    return {
        (envs_module, "make_cartpole"): make_cartpole,
        (memory_module, "ReplayMemory"): ReplayMemory,
        (agent_module, "DQNAgent"): DQNAgent,
    }


@contextlib.contextmanager
def _watching(function, record: _Record):
    """While the learner's ``function`` runs, its names make_cartpole, ReplayMemory and
    DQNAgent (and the package modules' own) are the watched ones; restored afterwards."""
    replacements = _watched_classes(record)
    namespace = getattr(inspect.unwrap(function), "__globals__", {})
    saved = []
    for module, name in replacements:
        original = getattr(module, name)
        saved.append((vars(module), name, original))
        if namespace.get(name) is original:
            saved.append((namespace, name, original))
    try:
        for (module, name), watched in replacements.items():
            original = getattr(module, name)
            setattr(module, name, watched)
            if namespace.get(name) is original:
                namespace[name] = watched
        yield
    finally:
        for space, name, original in saved:
            space[name] = original


def _stored(memory) -> dict[str, np.ndarray] | None:
    storage = getattr(memory, "_storage", None)
    size = len(memory) if hasattr(memory, "__len__") else 0
    if storage is None:
        return None
    return {
        "states": storage.states[:size],
        "actions": storage.actions[:size],
        "rewards": storage.rewards[:size],
        "next_states": storage.next_states[:size],
        "terminated": storage.terminated[:size],
    }


def _check_env(check: Checker, label: str, record: _Record, config) -> None:
    """The environment has the config's settings: its time limit and its final reward."""
    run, longest = 0, 0
    for *_, reward, _, terminated, truncated in record.transitions:
        run += 1
        longest = max(longest, run)
        if terminated and reward != config.final_reward:
            check.fail(
                f"{label}: the environment",
                f"a terminal step paid {reward:g}, config.final_reward is {config.final_reward:g}",
                "make the environment with the config's time limit and final reward",
            )
        if terminated or truncated:
            run = 0
    check.ok(
        f"{label}: the environment has config.max_episode_steps = {config.max_episode_steps}",
        longest <= config.max_episode_steps,
        f"an episode lasted {longest} steps",
        "make the environment with the config's time limit (config.max_episode_steps)",
    )


def _check_stored(check: Checker, label: str, record: _Record) -> None:
    """What is stored: each environment step once, in order, as (s, a, r, s′, terminated)."""
    steps, adds = record.transitions, record.adds
    for t, (step, add) in enumerate(zip(steps, adds, strict=False)):
        s, a, r, s2, terminated, truncated = step
        stored_s, stored_a, stored_r, stored_s2, stored_t, _ = add
        where = f"{label}: stored transition {t}"
        if not np.array_equal(stored_s, np.float32(s)):
            previous = steps[t - 1][0] if t else None
            hint = (
                "store the state the step started from, and continue from the state the env "
                "returned: the state you stored is the one of the step before"
                if previous is not None and np.array_equal(stored_s, np.float32(previous))
                else "store the state the action was taken in (the one given to agent.act)"
            )
            check.fail(where, "the stored state is not the state this step started from", hint)
        if not np.array_equal(stored_s2, np.float32(s2)):
            check.fail(
                where,
                "the stored next state is not the state env.step returned",
                "the transition's next state is what env.step returned for this action",
            )
        if stored_a != a or stored_r != np.float32(r):
            check.fail(
                where,
                f"stored (action {stored_a}, reward {stored_r:g}), the env saw (action {a}, "
                f"reward {r:g})",
                "store the action you sent to env.step and the reward it returned",
            )
        if stored_t != float(terminated):
            if truncated and not terminated:
                check.fail(
                    where,
                    "you stored terminated = 1 for a step that ended the episode by the time "
                    "limit (truncated = True, terminated = False)",
                    "store `terminated`, not `terminated or truncated`: a truncation must "
                    "bootstrap",
                )
            check.fail(
                where,
                f"stored terminated = {stored_t:g}, the env returned terminated = {terminated}",
                "store the `terminated` flag env.step returned",
            )
    check.ok(
        f"{label}: what is stored — every one of the {len(steps)} steps once, as "
        "(s, a, r, s′, terminated)",
        len(adds) == len(steps),
        f"the env took {len(steps)} steps, the memory was given {len(adds)} transitions",
        "store every transition once, right after its env.step",
    )


def _check_learning(check: Checker, label: str, record: _Record, config) -> None:
    """When learning starts, how often, on what batch, with what ε."""
    steps = len(record.transitions)
    starts = config.learning_starts
    expected_learns = max(0, steps - starts)
    learns = record.learns
    if not learns and expected_learns:
        check.fail(
            f"{label}: learning",
            "agent.learn was never called",
            "once the memory holds config.learning_starts transitions, every step samples a "
            "batch from the memory and learns from it",
        )
    if learns:
        first = learns[0]  # env steps taken when the first learn happened: starts or starts + 1
        if first < starts:
            check.fail(
                f"{label}: when learning starts",
                f"the first agent.learn came after {first} env steps, with the memory holding "
                f"fewer than config.learning_starts = {starts} transitions",
                "learn only once the memory holds config.learning_starts transitions",
            )
        if first > starts + 1:
            check.fail(
                f"{label}: when learning starts",
                f"the first agent.learn came after {first} env steps; learning begins at step "
                f"{starts + 1}, when the memory holds config.learning_starts = {starts} "
                "transitions",
                "learning has begun as soon as the memory holds config.learning_starts "
                "transitions (tested before storing): not one step later",
            )
    check.ok(
        f"{label}: when learning starts — one learning step per env step from step "
        f"{starts + 1} on ({expected_learns} in all)",
        len(learns) == expected_learns,
        f"agent.learn was called {len(learns)} times, expected {expected_learns}",
        "exactly one agent.learn per env step once learning has begun",
    )
    sizes = {size for size, _, _ in record.samples}
    check.ok(
        f"{label}: each learning step samples config.batch_size = {config.batch_size} "
        "transitions from the memory",
        len(record.samples) == len(learns) and sizes <= {config.batch_size},
        f"memory.sample was called {len(record.samples)} times with batch sizes "
        f"{sorted(sizes)}, for {len(learns)} learning steps",
        "each learning step: memory.sample(config.batch_size), then agent.learn on that batch",
    )
    acts = record.acts
    if len(acts) != steps:
        check.fail(
            f"{label}: acting",
            f"agent.act was called {len(acts)} times for {steps} env steps",
            "choose every action with agent.act(state, ε), once per step",
        )
    for t, ((state, _, _), step) in enumerate(zip(acts, record.transitions, strict=True)):
        if not np.array_equal(np.float32(state), np.float32(step[0])):
            check.fail(
                f"{label}: acting at step {t}",
                "agent.act was given another state than the one the env was in",
                "act on the current state: the one the last env.step (or reset) returned",
            )
    exploration = EpsilonGreedy(config.epsilon_start, config.epsilon_min, config.epsilon_decay)
    expected = np.array(
        [1.0 if t < starts else exploration.step(0) for t in range(steps)], dtype=np.float64
    )
    got = np.array([epsilon for _, epsilon, _ in acts], dtype=np.float64)
    if not np.allclose(got, expected, rtol=1e-12, atol=0):
        before = not np.allclose(got[:starts], 1.0)
        hint = (
            "before learning has begun every action is random: ε = 1, and the schedule is not "
            "touched (it starts with the first learning step)"
            if before
            else "from the first learning step, ε is the schedule's value for that step, one "
            "schedule step per learning step, with the config's start, minimum and decay"
        )
        check.fail(
            f"{label}: the ε of each step",
            describe_step_difference(got, expected, rtol=1e-12, atol=0),
            hint,
        )
    check.passed.append(f"{label}: the ε of each step (1 before learning, then the schedule)")


def _check_scores(check: Checker, label: str, record: _Record, scores) -> None:
    """What is scored: the length of every episode that ended, not the one cut short."""
    lengths, run = [], 0
    for *_, terminated, truncated in record.transitions:
        run += 1
        if terminated or truncated:
            lengths.append(run)
            run = 0
    expected = np.array(lengths, dtype=np.float64)
    try:
        got = np.asarray(scores, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        check.fail(f"{label}: the scores", f"expected an array of scores, got {scores!r}")
    hint = "append the score (the episode's length) once per finished episode"
    if got.size == expected.size + 1 and np.array_equal(got[:-1], expected):
        hint = (
            "an episode cut short by config.max_steps is not a finished episode: do not "
            "append its score"
        )
    elif got.size == expected.size and np.array_equal(got, np.cumsum(expected)):
        hint = "a score is the length of ONE episode: count its steps from 0 at each reset"
    if got.shape != expected.shape:
        check.fail(
            f"{label}: what is scored",
            f"expected {expected.size} scores (one per episode that ended), got {got.size}",
            hint,
        )
    if not np.array_equal(got, expected):
        check.fail(
            f"{label}: what is scored",
            describe_step_difference(got, expected, atol=0, rtol=0, name="episode"),
            hint,
        )
    check.passed.append(
        f"{label}: what is scored — the length of each of the {got.size} episodes that ended"
    )


def check_training_loop(run_dqn, config=None) -> None:
    """Check exercise 03.3: ``run_dqn(config)`` behaves as the loop of ``train``.

    The learner's loop runs with a watched environment, memory and agent (``make_cartpole``,
    ``ReplayMemory`` and ``DQNAgent`` record what goes through them), on :data:`LOOP_CHECK_CONFIG`
    unless a config is given, then on a copy that stops after 5 episodes. Any correct loop
    passes, whatever the order of its random draws:

    * what is stored: every env step once, in order, as ``(s, a, r, s′, terminated)`` — a
      time-limit truncation stored as not terminated, the terminal reward as the env paid it;
    * when learning starts: one ``memory.sample(config.batch_size)`` and one ``agent.learn``
      per step from the step at which the memory holds ``config.learning_starts`` transitions
      (tested before storing); ε = 1 before, then the ``EpsilonGreedy`` schedule, one step per
      learning step; every action from ``agent.act`` on the current state;
    * what is scored: the length of each episode that ended (by either flag), not the one
      ``max_steps`` cut short; the run stops after ``config.episodes`` episodes or
      ``config.max_steps`` steps.

    Then, as an optional extra line that never fails the check, whether the run is also
    ``train(config)``'s draw for draw (the same stored transitions and scores).

    Args:
        run_dqn: the learner's function ``(config) -> (scores, memory)``.
        config: the config of the runs (uniform memory, plain ε-greedy, ``train_every=1``,
            every episode scored; the memory must hold ``max_steps`` transitions).

    Raises:
        CheckFailed: naming the run, the first transition, step or episode that differs and
            the likely mistake (a truncation stored as done, the state not advanced, when
            learning starts, ε before learning, counting an unfinished episode, …).
    """
    config = LOOP_CHECK_CONFIG if config is None else config
    check = Checker("03.3", "the DQN training loop")
    runs = [
        (
            f"a run of {config.max_steps} steps (time limit {config.max_episode_steps}, final "
            f"reward {config.final_reward:g})",
            config,
        ),
        ("a run stopped after 5 episodes", replace(config, episodes=5, seed=config.seed + 1)),
    ]
    first_got = None
    for label, run_config in runs:
        record = _Record()
        with _watching(run_dqn, record), torch_threads(1):
            got = call(check, label, run_dqn, run_config)
        if first_got is None:
            first_got = got
        if not (isinstance(got, tuple) and len(got) == 2):
            check.fail(
                label,
                f"expected (scores, memory), got {type(got).__name__}",
                "return the scores (an array) and the memory, in that order",
            )
        if not record.transitions:
            check.fail(label, "the watched environment took no step", _WATCHED_HINT)
        if record.adds == [] or record.acts == []:
            check.fail(label, "the watched memory or agent saw nothing", _WATCHED_HINT)
        n_episodes = sum(1 for *_, term, trunc in record.transitions if term or trunc)
        if run_config.episodes < 1000:
            check.ok(
                f"{label}: the run stops after config.episodes = {run_config.episodes} episodes",
                n_episodes == run_config.episodes,
                f"the env saw {n_episodes} episodes end",
                "stop once config.episodes episodes have finished (or config.max_steps steps)",
            )
        else:
            check.ok(
                f"{label}: the run stops after config.max_steps = {run_config.max_steps} steps",
                len(record.transitions) == run_config.max_steps,
                f"the env took {len(record.transitions)} steps",
                "take exactly config.max_steps env steps (the episodes are not all finished)",
            )
        _check_env(check, label, record, run_config)
        _check_stored(check, label, record)
        _check_learning(check, label, record, run_config)
        _check_scores(check, label, record, got[0])
    _same_as_train(check, first_got, config)
    check.done()


def _same_as_train(check: Checker, got, config) -> None:
    """The optional line: is the first run also train's, draw for draw?"""
    expected = train(config, progress=False)
    mine, theirs = _stored(got[1]), _stored(expected.memory)
    text = "(optional) draw for draw the same run as train(config)"
    if mine is None:
        check.note(f"{text}: not compared, the memory returned is not a ReplayMemory")
        return
    n = min(len(mine["states"]), len(theirs["states"]))
    for t in range(n):
        if any(not np.array_equal(mine[key][t], theirs[key][t]) for key in theirs):
            check.note(
                f"{text}: no, the stored transitions first differ at {t} — fine for this "
                f"exercise; {_ORDER_HINT}"
            )
            return
    scores = np.asarray(got[0], dtype=np.float64)
    if len(mine["states"]) != len(theirs["states"]) or not np.array_equal(
        scores, expected.scores.astype(np.float64)
    ):
        check.note(f"{text}: no, the scores differ — {_ORDER_HINT}")
        return
    check.passed.append(text)


# ----------------------------------------------------------------------------------------------
# 03.4 The target-network and Double DQN targets
# ----------------------------------------------------------------------------------------------


def check_target_network_target(target_network_target) -> None:
    """Check exercise 03.4: ``target_network_target(online, target, batch, gamma, double)``.

    With ``double=False``: y = r + γ (1 − terminated) max_a′ Q_θ⁻(s′, a′); with ``double=True``:
    y = r + γ (1 − terminated) Q_θ⁻(s′, argmax_a′ Q_θ(s′, a′)). Expected values come from
    :func:`dqn_lessons.agent.target_network_values` (what ``DQNAgent.learn`` uses). Two different
    seeded networks play θ and θ⁻, so that they disagree on a′ for part of the batch. Cases: a
    terminal step, a time-limit truncation, a mixed batch of 64, both targets each.

    Args:
        target_network_target: the learner's function ``-> (B,)`` tensor or array, no gradient.

    Raises:
        CheckFailed: naming the case and the likely mistake (the roles of θ and θ⁻ swapped or
            mixed up, a missing (1 − terminated), Q(s, ·) for Q(s′, ·), a gradient).
    """
    check = Checker("03.4", "the target-network and Double DQN targets")
    online, target = _network(41), _network(42)
    batches = _batches(41)
    for double in (False, True):
        kind = "Double DQN" if double else "target network"
        for name, batch in batches.items():
            if name.startswith("8 ordinary"):
                continue
            label = f"{kind} (double={double}): {name}"
            states, _, rewards, next_states, terminated = _tensors(batch)
            got = call(check, label, target_network_target, online, target, batch, GAMMA, double)
            got = _as_vector(check, label, got, len(batch.rewards))
            with torch.no_grad():
                values = {
                    "target max": target(next_states).max(1).values,
                    "online max": online(next_states).max(1).values,
                    "double": target_network_values(next_states, online, target, True),
                    "reversed double": target_network_values(next_states, target, online, True),
                    "target max over s": target(states).max(1).values,
                }
            expected = bootstrap_targets(
                rewards, values["double" if double else "target max"], terminated, GAMMA
            ).numpy()

            y = {
                key: bootstrap_targets(rewards, value, terminated, GAMMA).numpy()
                for key, value in values.items()
            }
            chosen = "double" if double else "target max"
            variants = {
                _TERMINATED_HINT: (rewards + GAMMA * values[chosen]).numpy(),
                _NEXT_STATE_HINT: y["target max over s"],
            }
            if double:
                variants[
                    "with double=True the ONLINE network picks a′ = argmax Q_θ(s′, ·) and "
                    "the TARGET network values it; you took the target network's own max "
                    "(that is double=False)"
                ] = y["target max"]
                variants[
                    "the roles are swapped: the online network (θ) picks a′, the target "
                    "network (θ⁻) values it, Q_θ⁻(s′, a′)"
                ] = y["reversed double"]
            else:
                variants[
                    "with double=False the TARGET network values s′: the best Q-value of the "
                    "target network θ⁻, not of the online network"
                ] = y["online max"]
                variants[
                    "with double=False it is the plain target-network target, max_a′ "
                    "Q_θ⁻(s′, a′); you computed the Double DQN target"
                ] = y["double"]
            hint = _diagnose(got, variants, "see the two formulas above the exercise")
            check.case(label, got, expected.astype(np.float64), hint=hint, atol=1e-5, rtol=1e-5)
    check.done()
