"""Several DQN agents in lockstep, with private replay memories or one memory they share.

The paper closes (§V, Fig. 10) by suggesting that its "dynamic memory structure could be also
expanded in a Multiagent system". Its text says little more, so lesson 09 tests one concrete
reading of the idea: **agents that pool their experience**. Each agent has its own
environment, random generator, ε schedule and network; they differ only in where their
transitions go and where their batches come from:

``memory="private"``
    every agent keeps its own memory of ``config.memory_size`` transitions, exactly as in
    :func:`dqn_lessons.train.train` (an agent trained here gives the same scores as ``train``
    with the same config and seed);
``memory="shared"``
    all agents write into one memory of ``n_agents × config.memory_size`` transitions (a
    :class:`~dqn_lessons.memory.ReplayMemory`, a :class:`~dqn_lessons.memory.ClusterMemory`,
    … whatever ``config.memory`` asks for) and each agent samples its own batches from it.

The agents take turns, one environment step each per round, in the order of ``seeds``: agent
0 acts, stores and learns, then agent 1, and so on. An agent whose budget is spent drops out;
the others go on. Learning begins for an agent once the memory it samples from holds
``learning_starts`` transitions per agent writing into it (``learning_starts`` for a private
memory, ``n_agents × learning_starts`` for the shared one), so both modes start learning after
the same number of environment steps.

Randomness: agent ``i`` draws everything from ``numpy.random.default_rng(seeds[i])`` in the
order :func:`~dqn_lessons.train.train` does; the shared memory draws from its own generator,
``numpy.random.default_rng(numpy.random.SeedSequence(seeds))`` (so it depends on the seeds
*and their order*). The same config and seeds give the same runs.

>>> from dataclasses import replace
>>> from dqn_lessons.config import PAPER_CONFIGS
>>> tiny = replace(PAPER_CONFIGS["cl1"], episodes=10**6, max_steps=300, learning_starts=64)
>>> results = train_shared(tiny, seeds=[0, 1], memory="shared", progress=False)
>>> [r.steps for r in results], results[0].memory is results[1].memory
([300, 300], True)
>>> len(results[0].memory), results[0].memory.capacity
(600, 4000)
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from tqdm.auto import tqdm

from .agent import torch_threads
from .config import DQNConfig, scored_episodes
from .memory import feature_coverage, memory_states
from .train import SeedRun, TrainResult, build_memory, make_run_env
from .validation import check_choice, check_seeds

__all__ = ["MEMORY_MODES", "agent_scores", "memory_coverage", "shared_memory_seed", "train_shared"]

MEMORY_MODES = ("private", "shared")
"""Where the agents' transitions go: one memory each, or one memory for all."""


def shared_memory_seed(seeds: Sequence[int]) -> np.random.Generator:
    """The generator of the shared memory: ``default_rng(SeedSequence(seeds))``.

    >>> a, b = shared_memory_seed([0, 1]), shared_memory_seed([0, 1])
    >>> int(a.integers(1000)) == int(b.integers(1000))
    True
    """
    return np.random.default_rng(np.random.SeedSequence(check_seeds(seeds)))


def train_shared(
    config: DQNConfig,
    seeds: Sequence[int],
    memory: str = "private",
    progress: bool = True,
    record_transitions: bool = False,
    threads: int | None = 1,
) -> list[TrainResult]:
    """Train one agent per seed in lockstep, with private memories or one shared memory.

    Args:
        config: the run of each agent (its ``seed`` is replaced by each of ``seeds``); its
            ``episodes``, ``max_steps`` and ``score_below_epsilon`` are each agent's budget.
        seeds: distinct ints >= 0, one agent each, in turn order.
        memory: ``"private"`` or ``"shared"`` (see the module docstring).
        progress: a ``tqdm.auto`` bar over the agents' scored episodes.
        record_transitions: keep every agent's transitions (``TrainResult.transitions``), for
            :func:`memory_coverage`.
        threads: torch threads during the run (see :func:`dqn_lessons.train.train`).

    Returns:
        One :class:`~dqn_lessons.train.TrainResult` per seed, in the order of ``seeds``. Its
        ``memory`` is the memory that agent sampled from: in shared mode the same object for
        every agent.

    Raises:
        ValueError: naming ``config``, ``seeds`` or ``memory`` for a bad value.
    """
    if not isinstance(config, DQNConfig):
        raise ValueError(f"config must be a DQNConfig, got {type(config).__name__}")
    check_choice("memory", memory, MEMORY_MODES)
    if not config.scores_by_length or config.gradient_steps != 1:
        raise ValueError(
            "config: train_shared runs the paper's CartPole with one gradient step per learning "
            f"step (env_id='CartPole-v1', gradient_steps=1), got env_id={config.env_id!r}, "
            f"gradient_steps={config.gradient_steps}"
        )
    seeds = check_seeds(seeds)
    with torch_threads(threads):
        return _train_shared(config, seeds, memory == "shared", progress, record_transitions)


def _train_shared(
    config: DQNConfig, seeds: list[int], shared: bool, progress: bool, record: bool
) -> list[TrainResult]:
    n_agents = len(seeds)
    shared_memory = None
    if shared:  # n_agents times the room, drawing from a generator of its own
        probe = make_run_env(config)
        state_dim = probe.observation_space.shape[0]
        probe.close()
        pooled = replace(config, memory_size=n_agents * config.memory_size)
        shared_memory = build_memory(pooled, state_dim, shared_memory_seed(seeds))

    # each agent is the SeedRun train() would build for its seed (with the shared memory, if any)
    learn_after = config.learning_starts * (n_agents if shared else 1)
    agents = [
        SeedRun(replace(config, seed=seed), shared_memory, learn_after, record_transitions=record)
        for seed in seeds
    ]
    max_steps = config.max_steps if config.max_steps is not None else np.inf
    bar = tqdm(
        total=n_agents * config.episodes,
        desc=f"{config.name} ({'shared' if shared else 'private'})",
        disable=not progress,
        unit="episode",
    )

    def active(run: SeedRun) -> bool:
        return not run.finished and run.steps < max_steps

    while any(active(a) for a in agents):
        for a in agents:  # one environment step per agent per round, in seed order
            if not active(a):
                continue
            started = time.perf_counter()
            # 1. act, 2. step its own environment, 3. store (its own memory or the shared one)
            a.store(a.act(lambda a=a: a.agent.greedy(a.state)))
            # 4. sample this agent's own batch and learn
            if a.learns_now():
                for _ in range(config.gradient_steps):
                    batch = a.sample()
                    a.learned(batch, a.agent.learn(batch), a.agent.last_td_errors)
            # 5. the next state; at an episode's end, its score is logged
            a.advance()
            a.seconds += time.perf_counter() - started
        bar.update(sum(a.log.scored for a in agents) - bar.n)
    bar.close()
    return [a.result() for a in agents]


def agent_scores(results: Sequence[TrainResult]) -> np.ndarray:
    """(n_agents,) float64: each agent's score, the mean of its scored episodes (NaN if none).

    >>> from types import SimpleNamespace
    >>> runs = [SimpleNamespace(scores=np.array([5, 10, 20]), scoring_started=1),
    ...         SimpleNamespace(scores=np.array([3]), scoring_started=-1)]
    >>> agent_scores(runs).tolist()
    [15.0, nan]
    """
    scores = []
    for result in results:
        scored = scored_episodes(result.scores, result.scoring_started)
        scores.append(float(np.mean(scored)) if len(scored) else np.nan)
    return np.array(scores, dtype=np.float64)


def memory_coverage(results: Sequence[TrainResult]) -> np.ndarray:
    """(n_agents, d) float64: how much of the agents' joint experience each memory still spans.

    For each agent, :func:`~dqn_lessons.plots.training.feature_coverage` of the states in the
    memory it samples from (at the end of the run) against the states visited by *all*
    agents: 1 means the memory still holds the extremes any agent has seen, per feature. In
    shared mode every row is the same memory.

    Raises:
        ValueError: if the runs were made without ``record_transitions=True``.
    """
    if not results or any(r.transitions is None for r in results):
        raise ValueError(
            "results must come from train_shared(..., record_transitions=True) "
            "(the visited states are needed)"
        )
    visited = np.concatenate([r.visited_states for r in results])
    return np.stack([feature_coverage(memory_states(r.memory), visited) for r in results])
