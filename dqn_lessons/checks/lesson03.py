"""Checks for lesson 03 (DQN on the paper's CartPole).

Four exercises, each held against the package's one implementation:

* 03.1 the DQN target ``y = r + γ (1 − terminated) max_a′ Q_θ(s′, a′)``, without gradient —
  against :func:`dqn_lessons.agent.bootstrap_targets` and
  :func:`dqn_lessons.agent.target_network_values`;
* 03.2 one learning step (target, MSE over Q(s, a), Adam) — against :meth:`DQNAgent.learn`
  from the same weights on the same batches (loss and updated weights within 1e-6);
* 03.3 the training loop — against :func:`dqn_lessons.train.train` with the same config (the
  same scores, the same stored transitions);
* 03.4 the target-network / Double DQN target — against ``target_network_values``.

Every check is deterministic: its networks, batches and runs are seeded.
"""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import torch

from ..agent import DQNAgent, bootstrap_targets, target_network_values, torch_threads
from ..config import PAPER_CONFIGS
from ..envs import make_cartpole
from ..memory import Batch
from ..networks import QNetwork
from ..train import train
from . import Checker, call

__all__ = [
    "check_dqn_target",
    "check_learn_step",
    "check_training_loop",
    "check_target_network_target",
    "LOOP_CHECK_CONFIG",
]

GAMMA = PAPER_CONFIGS["cl1"].gamma
STATE_DIM, N_ACTIONS = 4, 2

#: The short run the training-loop check compares with ``train``: a 40-step time limit so that
#: random play reaches it (truncations happen), learning from 100 stored transitions, and a
#: memory that keeps all 700 transitions of the run (so they can be compared one by one).
LOOP_CHECK_CONFIG = replace(
    PAPER_CONFIGS["cl1"],
    seed=3,
    episodes=1000,
    max_steps=700,
    max_episode_steps=40,
    learning_starts=100,
    memory_size=1000,
)

_NO_GRAD_HINT = (
    "the target must be a constant: compute Q(s′, ·) under `with torch.no_grad():` (or call "
    "`.detach()`), so that no gradient flows through y (a semi-gradient method)"
)
_TERMINATED_HINT = (
    "did you forget the factor (1 − terminated)? After a terminal step nothing follows, so y = r"
)
_NEXT_STATE_HINT = (
    "the bootstrap values the NEXT state: max over Q(s′, ·) = network(batch.next_states), "
    "not network(batch.states)"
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
            "take the max over the actions (dim=1) and do not keep a trailing dimension "
            "(`.max(dim=1).values`, not `.max(dim=1, keepdim=True)`)",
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
                "y = r + γ (1 − terminated) max_a′ Q(s′, a′), one value per transition",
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
            "the loss is over Q(s, a) of the action TAKEN, "
            "`q.gather(1, actions.unsqueeze(1)).squeeze(1)`, not max_a Q(s, a)": float(
                torch.mean((q_s.max(1).values - y) ** 2)
            ),
            "the loss is the MEAN of the squared errors (`torch.mean`), not their sum": float(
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
        got = call(check, label, learn_step, learner.online, learner.optimizer, batch, config.gamma)
        if isinstance(got, torch.Tensor):
            if got.numel() != 1:
                check.fail(
                    label,
                    f"expected the loss as one number, got a tensor of shape {tuple(got.shape)}",
                    "return `loss.item()` (the mean over the batch)",
                )
            got = got.item()
        if not isinstance(got, (float, int, np.floating)):
            check.fail(
                label,
                f"expected the loss as a float, got {type(got).__name__}",
                "return `loss.item()` after the optimiser step",
            )
        hint = _diagnose(
            np.asarray([got]),
            {h: np.asarray([v]) for h, v in mistakes.items()},
            "loss = mean over the batch of (Q(s, a) − y)², y from exercise 03.1",
        )
        check.case(f"{label} — the loss", float(got), expected_loss, hint=hint)
        gap = _max_weight_gap(learner.online, reference.online)
        if step == 1:
            weight_hint = (
                "the loss was right but the update was not: " + _NO_GRAD_HINT + "; then "
                "`optimizer.zero_grad()`, `loss.backward()`, `optimizer.step()` — once each"
            )
        else:
            weight_hint = (
                "the first step was right, this one was not: did you call "
                "`optimizer.zero_grad()` before `loss.backward()`? Without it the gradients of "
                "the previous steps add up"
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
    "follow train's order exactly: rng = np.random.default_rng(config.seed); DQNAgent(…, rng) "
    "(draws the weights' seed); ReplayMemory(…, seed=rng); env.reset(seed=child_seed(rng)) once; "
    "then per step: ε = exploration.step(…) only once learning (len(memory) >= "
    "config.learning_starts, tested BEFORE storing), agent.act, env.step, memory.add, and if "
    "learning memory.sample + agent.learn; later resets take no seed"
)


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


def check_training_loop(run_dqn, config=None) -> None:
    """Check exercise 03.3: ``run_dqn(config)`` is the loop of ``train``, draw for draw.

    Runs the learner's loop and :func:`dqn_lessons.train.train` on the same short config
    (:data:`LOOP_CHECK_CONFIG` unless one is given: a 40-step time limit, so random play is
    truncated; a memory that keeps every transition) and compares the stored transitions one by
    one, then the scores exactly.

    Args:
        run_dqn: the learner's function ``(config) -> (scores, memory)``.
        config: the config of both runs (uniform memory, plain ε-greedy, ``train_every=1``,
            every episode scored; the memory must hold ``max_steps`` transitions).

    Raises:
        CheckFailed: naming the first transition or episode that differs and the likely mistake
            (a truncation stored as done, the seeds or the order of random draws, when learning
            starts, counting an unfinished episode).
    """
    config = LOOP_CHECK_CONFIG if config is None else config
    check = Checker("03.3", "the DQN training loop")
    label = f"a seeded run of {config.max_steps} steps (time limit {config.max_episode_steps})"
    with torch_threads(1):
        got = call(check, label, run_dqn, config)
    expected = train(config, progress=False)
    if not (isinstance(got, tuple) and len(got) == 2):
        check.fail(
            label,
            f"expected (scores, memory), got {type(got).__name__}",
            "end the function with `return np.array(scores), memory`",
        )
    scores, memory = got
    mine, theirs = _stored(memory), _stored(expected.memory)
    if mine is None:
        check.fail(
            label,
            f"the memory you returned is a {type(memory).__name__}",
            "use the package's ReplayMemory(config.memory_size, 4, seed=rng)",
        )
    n = min(len(mine["states"]), len(theirs["states"]))
    for t in range(n):
        differs = [key for key in theirs if not np.array_equal(mine[key][t], theirs[key][t])]
        if not differs:
            continue
        where = f"{label}: stored transition {t}"
        if differs == ["terminated"] and theirs["terminated"][t] == 0.0:
            check.fail(
                where,
                "you stored terminated = 1 where train stored 0: this step ended the episode by "
                "the time limit (truncated = True, terminated = False)",
                "store `terminated`, not `terminated or truncated`: a truncation must bootstrap",
            )
        hint = "the very first transition differs: " + _ORDER_HINT if t == 0 else _ORDER_HINT
        if config.learning_starts <= t <= config.learning_starts + 1:
            hint = (
                "the first learning step differs: learning begins when the memory holds "
                f"config.learning_starts transitions, tested before storing; {_ORDER_HINT}"
            )
        check.fail(where, f"differs from train's in {', '.join(differs)}", hint)
    check.ok(
        f"{label}: all {len(theirs['states'])} stored transitions equal train's",
        len(mine["states"]) == len(theirs["states"]),
        f"your memory holds {len(mine['states'])} transitions, train's {len(theirs['states'])}",
        "take exactly config.max_steps environment steps, storing every transition once",
    )
    scores = np.asarray(scores)
    hint = "append the score (the episode's length) once per finished episode"
    if len(scores) == len(expected.scores) + 1:
        hint = (
            "an episode cut short by config.max_steps is not a finished episode: do not "
            "append its score"
        )
    check.case(
        f"{label}: the scores",
        scores.astype(np.float64),
        expected.scores.astype(np.float64),
        hint=hint,
        atol=0,
        rtol=0,
    )
    check.done()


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
                    "with double=False the TARGET network values s′: max over "
                    "target(next_states), not online(next_states)"
                ] = y["online max"]
                variants[
                    "with double=False it is the plain target-network target, max_a′ "
                    "Q_θ⁻(s′, a′); you computed the Double DQN target"
                ] = y["double"]
            hint = _diagnose(got, variants, "see the two formulas above the exercise")
            check.case(label, got, expected.astype(np.float64), hint=hint, atol=1e-5, rtol=1e-5)
    check.done()
