"""The DQN agent: choosing actions and one learning step.

One learning step on a batch (s, a, r, s′, terminated) of the replay memory:

.. math::

    y = r + \\gamma\\,(1 - \\text{terminated})\\,\\max_{a'} Q_{\\bar\\theta}(s', a'),
    \\qquad L(\\theta) = \\frac{1}{B}\\sum_i \\big(Q_\\theta(s_i, a_i) - y_i\\big)^2

In the paper's setting there is no target network: :math:`\\bar\\theta = \\theta`, the online
network values s′ too, so Q(s) and Q(s′) come from a single forward pass over the stacked
batch (cheaper than two). With ``target_update > 0`` a separate target network, copied every
``target_update`` learning steps, values s′; ``double_dqn`` lets the online network choose a′
and the target network value it (van Hasselt et al., 2016).

Only ``terminated`` stops the bootstrap. A time-limit truncation is not an end of the task,
so its next state keeps its value (the paper's code stored it as done: a bug we don't copy).
"""

from __future__ import annotations

import copy
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import NamedTuple

import numpy as np
import torch
from torch import nn

from .config import LOSSES, DQNConfig
from .memory import Batch
from .networks import QNetwork
from .seeding import child_seed

__all__ = [
    "DQNAgent",
    "Rollout",
    "apply_gradient_step",
    "bootstrap_targets",
    "rollout",
    "target_network_values",
    "torch_threads",
    "td_loss",
]


@contextmanager
def torch_threads(n: int | None) -> Iterator[None]:
    """Run a block with ``n`` torch intra-op threads, restoring the previous setting after.

    A 4-64-64-2 network on a batch of 64 is too small to split across cores: on the course's
    2-core machine one thread is ≈ 1.5× faster than two (``benchmarks/bench_train_step.py``).
    ``None`` leaves torch's setting alone.
    """
    previous = torch.get_num_threads()
    if n is not None:
        torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def target_network_values(
    next_states: torch.Tensor, online: nn.Module, target: nn.Module, double_dqn: bool
) -> torch.Tensor:
    """max_a' Q(s', a') from a target network (Double DQN: the online network picks a').

    Works on any leading batch shape; actions are the last dimension. No gradient.
    """
    with torch.no_grad():
        q_next_target = target(next_states)
        if not double_dqn:
            return q_next_target.max(dim=-1).values
        best = online(next_states).argmax(dim=-1, keepdim=True)
        return q_next_target.gather(-1, best).squeeze(-1)


def bootstrap_targets(rewards, next_values, terminated, gamma: float):
    """The one-step target y = r + γ (1 − terminated) · next_values.

    ``next_values`` is the value of s′ (max_a′ Q(s′, a′), or a target network's estimate).
    Only ``terminated`` stops the bootstrap: a time-limit truncation is stored as
    ``terminated = 0`` and keeps its next state's value. Works on numpy arrays and torch
    tensors of any shape (float32 for the agent's (B,) batches).

    >>> bootstrap_targets(np.array([1.0, 0.0]), np.array([10.0, 10.0]), np.array([0.0, 1.0]), 0.9)
    array([10.,  0.])
    """
    return rewards + gamma * (1.0 - terminated) * next_values


def td_loss(td_errors: torch.Tensor, kind: str) -> torch.Tensor:
    """The elementwise loss of TD errors: ``"mse"`` δ², or ``"huber"`` (smooth L1, β = 1):
    ½δ² where |δ| < 1, else |δ| − ½ (Stable-Baselines3's DQN). The caller averages it.

    >>> td_loss(torch.tensor([0.5, -3.0]), "huber").tolist()
    [0.125, 2.5]
    """
    if kind == "mse":
        return td_errors**2
    if kind == "huber":
        return torch.nn.functional.smooth_l1_loss(
            td_errors, torch.zeros_like(td_errors), reduction="none", beta=1.0
        )
    raise ValueError(f"loss must be one of {LOSSES}, got {kind!r}")


def apply_gradient_step(learner, loss: torch.Tensor) -> None:
    """Backward, gradient clipping (if set), one optimiser step, the periodic target copy.

    ``learner`` has ``optimizer``, ``online``, ``target`` (or None), ``target_update``,
    ``learning_steps``, ``max_grad_norm`` (or None) and ``clip_gradients()`` — a
    :class:`DQNAgent` or the batched learner of ``train_many``.
    """
    learner.optimizer.zero_grad(set_to_none=True)
    loss.backward()
    if learner.max_grad_norm is not None:
        learner.clip_gradients()
    learner.optimizer.step()
    learner.learning_steps += 1
    if learner.target is not None and learner.learning_steps % learner.target_update == 0:
        learner.target.load_state_dict(learner.online.state_dict())


class DQNAgent:
    """A Q-network, its optimiser and (optionally) a target network.

    Args:
        state_dim: observation size.
        n_actions: number of discrete actions.
        config: uses ``hidden_sizes``, ``init``, ``learning_rate``, ``gamma``,
            ``target_update``, ``double_dqn``, ``loss`` and ``max_grad_norm``.
        rng: the run's generator; seeds the initial weights and the random actions.

    >>> from dqn_lessons.config import DQNConfig
    >>> agent = DQNAgent(4, 2, DQNConfig(), np.random.default_rng(0))
    >>> agent.act(np.zeros(4, dtype=np.float32), epsilon=0.0) in (0, 1)
    True
    """

    def __init__(self, state_dim: int, n_actions: int, config: DQNConfig, rng: np.random.Generator):
        self.n_actions = int(n_actions)
        self.gamma = float(config.gamma)
        self.rng = rng
        generator = torch.Generator().manual_seed(child_seed(rng))
        self.online = QNetwork(state_dim, n_actions, config.hidden_sizes, config.init, generator)
        # fused=True: one kernel for the whole Adam update (the fastest on CPU for a small net).
        self.optimizer = torch.optim.Adam(
            self.online.parameters(), lr=config.learning_rate, fused=True
        )
        self.target_update = int(config.target_update)
        self.double_dqn = bool(config.double_dqn)
        self.target: nn.Module | None = None
        if self.target_update:
            self.target = copy.deepcopy(self.online).requires_grad_(False)
        self.learning_steps = 0
        self.last_td_errors: np.ndarray | None = None
        self.loss = config.loss
        self.max_grad_norm = config.max_grad_norm

    def clip_gradients(self) -> None:
        """Scale the gradient to L2 norm ``max_grad_norm`` if it is longer (as SB3's DQN)."""
        torch.nn.utils.clip_grad_norm_(self.online.parameters(), self.max_grad_norm)

    def q_values(self, states: np.ndarray) -> np.ndarray:
        """Q-values of a batch ``(B, state_dim)`` (or one state) as a numpy array."""
        with torch.inference_mode():
            return self.online(torch.as_tensor(states, dtype=torch.float32)).numpy()

    def act(self, state: np.ndarray, epsilon: float) -> int:
        """ε-greedy action: random with probability ``epsilon``, else argmax_a Q(state, a)."""
        return self.choose(epsilon, lambda: self.greedy(state))

    def greedy(self, state: np.ndarray) -> int:
        """argmax_a Q(state, a) (the first of tied actions)."""
        with torch.inference_mode():
            return int(self.online(torch.from_numpy(state)).argmax())

    def choose(self, epsilon: float, greedy: Callable[[], int]) -> int:
        """The ε-greedy draw: with probability ``epsilon`` a uniformly random action, else
        ``greedy()``. Every loop draws through this method (one ``rng.random()``, then one
        ``rng.integers`` when exploring), so a seed's draws do not depend on the loop."""
        if self.rng.random() < epsilon:
            return int(self.rng.integers(self.n_actions))
        return int(greedy())

    def learn(self, batch: Batch) -> float:
        """One gradient step on ``batch``; returns the loss (the mean squared TD error, or the
        mean Huber loss with ``config.loss="huber"``).

        With importance-sampling ``batch.weights`` (prioritized replay) the per-transition
        losses are weighted. The errors Q(s, a) − y (= −δ in the lessons' notation δ = y − Q(s, a); only
        their size matters) are kept in ``last_td_errors`` ((B,) float32) for
        ``PrioritizedMemory.update_priorities``.
        """
        states = torch.from_numpy(batch.states)
        next_states = torch.from_numpy(batch.next_states)
        actions = torch.from_numpy(batch.actions).unsqueeze(1)
        rewards = torch.from_numpy(batch.rewards)
        terminated = torch.from_numpy(batch.terminated)

        if self.target is None:
            # One forward for Q(s) and Q(s'): the target network *is* the online network.
            q_all = self.online(torch.cat((states, next_states)))
            q, q_next = q_all[: len(states)], q_all[len(states) :].detach()
            next_value = q_next.max(dim=1).values
        else:
            q = self.online(states)
            next_value = target_network_values(
                next_states, self.online, self.target, self.double_dqn
            )
        target = bootstrap_targets(rewards, next_value, terminated, self.gamma)
        td_errors = q.gather(1, actions).squeeze(1) - target
        if batch.weights is None:
            loss = torch.mean(td_loss(td_errors, self.loss))
        else:  # prioritized replay: importance-sampling weights correct the biased sampling
            loss = torch.mean(torch.from_numpy(batch.weights) * td_loss(td_errors, self.loss))
        self.last_td_errors = td_errors.detach().numpy()
        apply_gradient_step(self, loss)
        return float(loss.detach())


class Rollout(NamedTuple):
    """One episode played by :func:`rollout`.

    Attributes:
        frames: the ``env.render()`` images taken (empty unless ``render_every`` was given).
        total_return: the sum of the episode's rewards (float).
        steps: the episode's length (int).
        terminated: True if the episode ended by termination, False if by its time limit.
    """

    frames: list
    total_return: float
    steps: int
    terminated: bool


def rollout(
    agent, env, seed: int, render_every: int | None = None, epsilon: float = 0.0
) -> Rollout:
    """Play one episode of ``env`` with ``agent.act(state, epsilon)`` (ε = 0: greedy), then
    close ``env``.

    The episode starts from ``env.reset(seed=seed)``; with ``render_every`` the first frame,
    every ``render_every``-th step's and the last are rendered (``env`` then needs
    ``render_mode="rgb_array"``). One torch thread: a single state's forward is far too small
    to split, and on busy cores a second thread only adds waiting (many times slower per step).
    The figures of lessons 03 and 10 replay an agent through this one function.

    >>> from dqn_lessons.config import DQNConfig
    >>> from dqn_lessons.envs import make_cartpole
    >>> agent = DQNAgent(4, 2, DQNConfig(), np.random.default_rng(0))
    >>> played = rollout(agent, make_cartpole(max_episode_steps=20), seed=1)
    >>> 1 <= played.steps <= 20, played.frames
    (True, [])
    """
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    frames: list[np.ndarray] = []
    total, steps, terminated, truncated = 0.0, 0, False, False
    try:
        with torch_threads(1):
            state, _ = env.reset(seed=int(seed))
            if render_every:
                frames.append(env.render())
            while not (terminated or truncated):
                state, reward, terminated, truncated, _ = env.step(agent.act(state, epsilon))
                total += float(reward)
                steps += 1
                if render_every and (steps % render_every == 0 or terminated or truncated):
                    frames.append(env.render())
    finally:
        env.close()
    return Rollout(frames, total, steps, bool(terminated))
