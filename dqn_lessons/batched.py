"""Many seeds at once: S independent DQN agents trained in lockstep in one process.

A 4-64-64-2 network is far too small to keep a CPU busy: one learning step on a batch of 64
costs ≈ 0.5 ms, mostly fixed overhead. Stacking the weights of S agents into ``(S, in, out)``
tensors turns S small matrix products into one batched product (``torch.baddbmm``), so the
overhead is paid once per step for all S agents instead of S times.

Nothing else is shared: each seed has its own environment, replay memory, ε schedule and
random generator, drawn in the same order as in :func:`dqn_lessons.train.train`, and its own
slice of the stacked weights. Adam is elementwise, so one Adam over the stacked tensors is S
independent Adams; the loss is the *sum* of the per-seed mean losses, so each slice's
gradient is its own seed's gradient. ``tests/test_batched.py`` checks one batched learning
step against S single-agent steps on the same data.

The lessons use the simple :func:`~dqn_lessons.train.train`; this module is for the many-seed
comparisons of lesson 08.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import torch
from torch import nn
from tqdm.auto import tqdm

from .agent import DQNAgent, apply_gradient_step, target_network_values, torch_threads
from .config import DQNConfig
from .envs import make_cartpole
from .seeding import as_generator, check_seeds, child_seed
from .train import EpisodeLog, TrainResult, build_exploration, build_memory

__all__ = ["BatchedQNetwork", "train_many"]


class BatchedQNetwork(nn.Module):
    """S MLPs with stacked weights: ``(S, N, state_dim) → (S, N, n_actions)``.

    Built from S :class:`~dqn_lessons.networks.QNetwork` s (their weights are copied), so each
    slice starts exactly where the corresponding single agent would.
    """

    def __init__(self, networks: Sequence[nn.Module]):
        super().__init__()
        per_net = [[m for m in net.modules() if isinstance(m, nn.Linear)] for net in networks]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for layer in zip(*per_net, strict=True):
            self.weights.append(nn.Parameter(torch.stack([lin.weight.detach().T for lin in layer])))
            self.biases.append(nn.Parameter(torch.stack([lin.bias.detach()[None] for lin in layer])))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        last = len(self.weights) - 1
        for i, (weight, bias) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = torch.baddbmm(bias, x, weight)
            if i < last:
                x = torch.relu(x)
        return x

    def copy_into(self, index: int, network: nn.Module) -> None:
        """Write slice ``index`` into a single ``QNetwork`` of the same shape."""
        linears = [m for m in network.modules() if isinstance(m, nn.Linear)]
        with torch.no_grad():
            for lin, weight, bias in zip(linears, self.weights, self.biases, strict=True):
                lin.weight.copy_(weight[index].T)
                lin.bias.copy_(bias[index, 0])


class _BatchedLearner:
    """The stacked online network, its Adam, an optional stacked target network."""

    def __init__(self, agents: Sequence[DQNAgent], config: DQNConfig):
        self.online = BatchedQNetwork([a.online for a in agents])
        self.optimizer = torch.optim.Adam(
            self.online.parameters(), lr=config.learning_rate, fused=True
        )
        self.gamma = float(config.gamma)
        self.target_update = int(config.target_update)
        self.double_dqn = bool(config.double_dqn)
        self.target = None
        if self.target_update:
            self.target = BatchedQNetwork([a.online for a in agents]).requires_grad_(False)
        self.learning_steps = 0

    def keep(self, slices: Sequence[int]) -> None:
        """Keep only ``slices`` of the stacked weights, with their Adam moments and target.

        Seeds that finished early stop costing compute: the remaining ones continue exactly
        as before (Adam is elementwise, so slicing its state changes nothing for them).
        """
        index = torch.as_tensor(list(slices), dtype=torch.long)
        old_state = {id(p): self.optimizer.state.get(p, {}) for p in self.online.parameters()}
        old_ids = [id(p) for p in self.online.parameters()]
        for network in (self.online, self.target):
            if network is None:
                continue
            for params in (network.weights, network.biases):
                for j in range(len(params)):
                    sliced = params[j].detach()[index].clone()
                    params[j] = nn.Parameter(sliced, requires_grad=network is self.online)
        self.optimizer = torch.optim.Adam(
            self.online.parameters(), lr=self.optimizer.defaults["lr"], fused=True
        )
        for old_id, param in zip(old_ids, self.online.parameters(), strict=True):
            state = old_state[old_id]
            if state:
                self.optimizer.state[param] = {
                    "step": state["step"].clone(),
                    "exp_avg": state["exp_avg"][index].clone(),
                    "exp_avg_sq": state["exp_avg_sq"][index].clone(),
                }

    def greedy(self, states: np.ndarray) -> np.ndarray:
        """(S, d) states → (S,) greedy actions."""
        with torch.inference_mode():
            return self.online(torch.from_numpy(states)[:, None]).argmax(dim=2)[:, 0].numpy()

    def learn(self, batches: Sequence) -> np.ndarray:
        """One gradient step for every seed, on one :class:`Batch` per seed.

        Returns the (S,) per-seed losses; the (S, B) TD errors are kept in
        ``last_td_errors`` (for prioritized replay, whose ``weights`` weight the errors).
        """
        states, actions, rewards, next_states, terminated = (
            np.stack(arrays) for arrays in list(zip(*batches, strict=True))[:5]
        )
        s, s2 = torch.from_numpy(states), torch.from_numpy(next_states)
        a = torch.from_numpy(actions).unsqueeze(2)
        r, not_done = torch.from_numpy(rewards), 1.0 - torch.from_numpy(terminated)
        # Unlike the single agent, Q(s') gets its own forward without autograd: with S
        # stacked networks the backward pass dominates, and a stacked (s, s') forward would
        # make it twice as long (benchmarks/bench_train_many.py).
        q = self.online(s)
        if self.target is None:
            with torch.no_grad():
                next_value = self.online(s2).max(dim=2).values
        else:
            next_value = target_network_values(s2, self.online, self.target, self.double_dqn)
        target = r + self.gamma * not_done * next_value
        td_errors = q.gather(2, a).squeeze(2) - target
        squared = td_errors**2
        if batches[0].weights is not None:
            squared = torch.from_numpy(np.stack([b.weights for b in batches])) * squared
        per_seed = torch.mean(squared, dim=1)
        loss = per_seed.sum()  # each slice's gradient is its own seed's gradient
        self.last_td_errors = td_errors.detach().numpy()
        apply_gradient_step(self, loss)
        return per_seed.detach().numpy()


class _Run:
    """Everything one seed owns, built in the same order as in ``train``."""

    def __init__(self, config: DQNConfig):
        self.config = config
        self.rng = as_generator(config.seed)
        self.env = make_cartpole(config.max_episode_steps, config.final_reward)
        state_dim = self.env.observation_space.shape[0]
        self.agent = DQNAgent(state_dim, int(self.env.action_space.n), config, self.rng)
        self.memory = build_memory(config, state_dim, self.rng)
        self.exploration = build_exploration(config)
        self.log = EpisodeLog(config)
        self.state, _ = self.env.reset(seed=child_seed(self.rng))
        self.steps = 0
        self.active = True
        self.seconds = 0.0
        self._new_episode()

    def _new_episode(self) -> None:
        self.log.begin_episode(self.exploration.base_epsilon)
        self.steps_in_episode, self.loss_sum, self.loss_count, self.epsilon = 0, 0.0, 0, 1.0

    def end_episode(self) -> None:
        self.exploration.end_episode(self.steps_in_episode)
        self.log.end_episode(self.steps_in_episode, self.epsilon, self.loss_sum, self.loss_count)
        self.state, _ = self.env.reset()
        self._new_episode()

    def result(self) -> TrainResult:
        self.env.close()
        return self.log.result(self.steps, self.seconds, self.agent, self.memory)


def train_many(
    config: DQNConfig, seeds: Sequence[int], progress: bool = True, threads: int | None = 1
) -> list[TrainResult]:
    """Train one agent per seed, in lockstep, with stacked networks.

    Each seed follows exactly the rules of :func:`~dqn_lessons.train.train` (same learning
    start, ε schedule, memory, budgets; ``config.seed`` is replaced by each seed). Results
    agree with single runs in distribution, not bit for bit: batched matrix products round
    differently, and a rare flipped argmax makes trajectories part.

    Args:
        config: the configuration shared by all seeds.
        seeds: distinct ints >= 0.
        progress: a ``tqdm.auto`` bar over environment steps.
        threads: torch threads during the run (None: leave torch's setting alone).

    Returns:
        One :class:`~dqn_lessons.train.TrainResult` per seed, in the order of ``seeds``;
        ``seconds`` is the wall time until that seed finished (shared by all seeds).

    >>> from dqn_lessons.config import PAPER_CONFIGS
    >>> tiny = replace(PAPER_CONFIGS["cl1"], episodes=3, learning_starts=64)
    >>> [len(r.scores) for r in train_many(tiny, seeds=[0, 1], progress=False)]
    [3, 3]
    """
    if not isinstance(config, DQNConfig):
        raise ValueError(f"config must be a DQNConfig, got {type(config).__name__}")
    seeds = check_seeds(seeds)
    with torch_threads(threads):
        return _train_many(config, seeds, progress)


def _train_many(config: DQNConfig, seeds: list[int], progress: bool) -> list[TrainResult]:
    runs = [_Run(replace(config, seed=seed)) for seed in seeds]
    learner = _BatchedLearner([run.agent for run in runs], config)
    n_actions = runs[0].agent.n_actions
    wants_state = config.memory == "cluster" and config.weighting != "uniform"
    prioritized = config.memory == "prioritized"
    max_steps = config.max_steps if config.max_steps is not None else np.inf
    start_time = time.perf_counter()
    total_steps = 0
    bar = tqdm(desc=f"{config.name} × {len(runs)} seeds", disable=not progress, unit="step")

    active = list(runs)  # active[i] owns slice i of the learner's stacked weights
    while active and total_steps < max_steps:
        learning = len(active[0].memory) >= config.learning_starts  # equal for all seeds
        states = np.stack([run.state for run in active])
        greedy = None
        next_states, dones = [], []
        for i, run in enumerate(active):
            # 1. act: ε-greedy, the same draws in the same order as DQNAgent.act
            if learning:
                run.epsilon = run.exploration.step(run.steps_in_episode)
            if run.rng.random() < run.epsilon:
                action = int(run.rng.integers(n_actions))
            else:
                if greedy is None:
                    greedy = learner.greedy(states)  # one forward for every seed
                action = int(greedy[i])
            # 2. step, 3. store (bootstrap stops only at termination)
            next_state, reward, terminated, truncated, _ = run.env.step(action)
            run.memory.add(run.state, action, reward, next_state, terminated)
            run.steps += 1
            run.steps_in_episode += 1
            next_states.append(next_state)
            dones.append(terminated or truncated)
        total_steps += 1
        # 4. sample and learn: one batched gradient step for every active seed
        if learning and total_steps % config.train_every == 0:
            batches = [
                run.memory.sample(config.batch_size, state=next_states[i] if wants_state else None)
                for i, run in enumerate(active)
            ]
            losses = learner.learn(batches)
            for i, (run, loss) in enumerate(zip(active, losses.tolist(), strict=True)):
                run.loss_sum += loss
                run.loss_count += 1
                if prioritized:
                    run.memory.update_priorities(batches[i].indices, learner.last_td_errors[i])
        # 5. episodes that ended; seeds that are done leave the stacked networks
        finished = []
        for i, run in enumerate(active):
            run.state = next_states[i]
            if dones[i]:
                run.end_episode()
                if run.log.finished:
                    finished.append(i)
        if finished:
            active = _retire(active, finished, learner, start_time)
        bar.update(1)
    # stopped by max_steps: the running episodes are not counted
    _retire(active, list(range(len(active))), learner, start_time)
    bar.close()
    return [run.result() for run in runs]


def _retire(active: list[_Run], finished: list[int], learner: _BatchedLearner, start_time):
    """Give finished seeds their final weights, drop their slices; return the still active."""
    for i in finished:
        learner.online.copy_into(i, active[i].agent.online)
        active[i].active = False
        active[i].seconds = time.perf_counter() - start_time
    keep = [i for i in range(len(active)) if i not in finished]
    if keep:
        learner.keep(keep)
    return [active[i] for i in keep]
