"""The training loop of the course: one agent, one environment (the paper's CartPole), one memory.

It reads like the algorithm of lesson 03 — act, step, store, sample, learn — and is the one
loop every lesson uses; the memory and the exploration schedule are chosen by the config.

Rules (the paper's public code, github.com/kaoulis/clusteredDQN, ``ModEorQuantsAgent.py``):

* until the memory holds ``learning_starts`` transitions every action is random and nothing
  is learned; from then on, every environment step is a learning step: ε comes from the
  schedule (which decays per learning step) and every ``train_every`` environment steps the
  agent takes ``gradient_steps`` gradient steps, each on a fresh batch (the paper: 1 and 1;
  lesson 10's tuned settings: e.g. 4 and 4);
* the score of an episode is its length (steps) on the paper's CartPole, its return on lesson
  10's tasks (``DQNConfig.scores_by_length``); training stops after ``episodes`` completed
  episodes or ``max_steps`` environment steps, whichever comes first, and an episode cut short
  by ``max_steps`` is not counted; with ``score_below_epsilon`` set, only episodes that begin
  once the base ε is that low count toward ``episodes`` (lesson 08's protocol);
* the weighted cluster memories are given the agent's current state when sampling;
  prioritized replay gets the batch's new TD errors as priorities after each gradient step.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from tqdm.auto import tqdm

from .agent import DQNAgent, torch_threads
from .config import DQNConfig
from .envs import make_env
from .exploration import EpsilonGreedy, LinearEpsilonGreedy, ModifiedEpsilonGreedy
from .memory import ClusterMemory, Memory, PrioritizedMemory, QuantileMemory, ReplayMemory
from .seeding import as_generator, child_seed

__all__ = [
    "TrainResult",
    "Transitions",
    "EpisodeLog",
    "train",
    "build_memory",
    "build_exploration",
    "stack_transitions",
    "make_run_env",
]


class Transitions(NamedTuple):
    """Every transition of a run, in time order (``N`` steps, ``d`` state features).

    Attributes:
        states: (N, d) float32, s — the states the agent acted in.
        actions: (N,) int64, a.
        rewards: (N,) float32, r.
        next_states: (N, d) float32, s'.
        terminated: (N,) bool, True where s' ended the episode (not for a time-limit cut).
    """

    states: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_states: np.ndarray
    terminated: np.ndarray


@dataclass
class TrainResult:
    """What a training run returns.

    Attributes:
        config: the run's configuration.
        scores: ``(episodes,)`` the score of each completed episode: its length (int64) on
            the paper's CartPole, its return (float64) elsewhere (``config.scores_by_length``).
        epsilons: ``(episodes,)`` float64, the ε of each episode's last step (1.0 before
            learning starts).
        losses: ``(episodes,)`` float64, the mean loss of the episode's learning steps
            (``nan`` for episodes that ended before learning started).
        steps: environment steps taken in all (including a final, uncounted episode).
        seconds: wall-clock time of the run.
        learning_started: index of the first episode with a learning step (``-1`` if never).
        scoring_started: index of the first scored episode (0 unless the config sets
            ``score_below_epsilon``; ``-1`` if scoring never began).
        agent: the trained agent (its network can be evaluated or shown playing).
        memory: the replay memory at the end of the run (a :class:`~dqn_lessons.memory.Memory`).
        transitions: every transition of the run (:class:`Transitions`), if
            ``record_transitions=True`` was passed, else ``None``.
    """

    config: DQNConfig
    scores: np.ndarray
    epsilons: np.ndarray
    losses: np.ndarray
    steps: int
    seconds: float
    learning_started: int
    scoring_started: int
    agent: DQNAgent = field(repr=False)
    memory: Memory = field(repr=False)
    transitions: Transitions | None = field(default=None, repr=False)

    @property
    def visited_states(self) -> np.ndarray | None:
        """``(steps, d)`` float32: every state the agent acted in (None if not recorded)."""
        return None if self.transitions is None else self.transitions.states


def build_memory(config: DQNConfig, state_dim: int, rng: np.random.Generator) -> Memory:
    """The replay memory the config asks for (one of :data:`~dqn_lessons.memory.MEMORIES`),
    drawing from ``rng``."""
    if config.memory == "uniform":
        return ReplayMemory(config.memory_size, state_dim, seed=rng)
    if config.memory == "prioritized":
        return PrioritizedMemory(
            config.memory_size,
            state_dim,
            alpha=config.per_alpha,
            beta=config.per_beta,
            beta_steps=config.per_beta_steps,
            seed=rng,
        )
    if config.memory == "quantile":
        return QuantileMemory(
            config.memory_size, state_dim, seed=rng, binning=config.quantile_binning
        )
    return ClusterMemory(
        config.memory_size,
        state_dim,
        n_clusters=config.n_clusters,
        weighting=config.weighting,
        distance_on=config.distance_on,
        distance_scaling=config.distance_scaling,
        seed=rng,
    )


def build_exploration(config: DQNConfig) -> EpsilonGreedy:
    """The ε schedule the config asks for."""
    if config.exploration == "modified":
        return ModifiedEpsilonGreedy(
            start=config.epsilon_start,
            minimum=config.epsilon_min,
            maximum=config.epsilon_max,
            decay=config.epsilon_decay,
            increment=config.epsilon_increment,
            mode=config.epsilon_mode,
            rule=config.epsilon_rule,
            scoring_margin=_scoring_margin(config),
        )
    if config.exploration == "linear":
        return LinearEpsilonGreedy(
            start=config.epsilon_start, minimum=config.epsilon_min, steps=config.epsilon_decay_steps
        )
    return EpsilonGreedy(
        start=config.epsilon_start, minimum=config.epsilon_min, decay=config.epsilon_decay
    )


def make_run_env(config: DQNConfig):
    """The environment a config trains on (the paper's CartPole unless ``env_id`` says otherwise)."""
    return make_env(config.env_id, config.max_episode_steps, config.final_reward)


def _scoring_margin(config: DQNConfig) -> float:
    """The code rule's margin: scoring begins at ε ≤ ε_min + margin (the protocol's, if set)."""
    if config.score_below_epsilon is None:
        return 0.01
    return max(0.0, config.score_below_epsilon - config.epsilon_min)


def train(
    config: DQNConfig,
    progress: bool = True,
    record_transitions: bool = False,
    threads: int | None = 1,
) -> TrainResult:
    """Train one DQN agent on the config's task (the paper's CartPole unless ``env_id`` says
    otherwise).

    Args:
        config: the run (``PAPER_CONFIGS[name]`` or a ``dataclasses.replace`` of one).
        progress: show a ``tqdm.auto`` progress bar over episodes.
        record_transitions: keep every transition (lesson 03 compares the memory with all
            visited states; lessons 06-07 replay a run into cluster memories).
        threads: torch threads during the run (1 is fastest for this small network; the
            previous setting is restored afterwards; None leaves it alone).

    Returns:
        A :class:`TrainResult`. The same config (and seed) gives the same scores.

    >>> from dataclasses import replace
    >>> from dqn_lessons.config import PAPER_CONFIGS
    >>> tiny = replace(PAPER_CONFIGS["cl1"], episodes=5, learning_starts=64)
    >>> result = train(tiny, progress=False)
    >>> len(result.scores), bool((result.scores >= 1).all())
    (5, True)
    """
    if not isinstance(config, DQNConfig):
        raise ValueError(f"config must be a DQNConfig, got {type(config).__name__}")
    with torch_threads(threads):
        return _train(config, progress, record_transitions)


class EpisodeLog:
    """The per-episode records of a run, and its stopping rule.

    Shared by :func:`train` and :func:`dqn_lessons.batched.train_many`, so that both count
    episodes the same way: an episode is *scored* if it begins once the base ε is at or below
    ``config.score_below_epsilon`` (every episode, if that is None); the run is finished after
    ``config.episodes`` scored episodes.
    """

    def __init__(self, config: DQNConfig):
        self.config = config
        self.scores: list[float] = []
        self.epsilons: list[float] = []
        self.losses: list[float] = []
        self.learning_started = -1
        self.scoring_started = 0 if config.score_below_epsilon is None else -1

    def begin_episode(self, base_epsilon: float) -> None:
        """Call when an episode begins, with the schedule's base ε at that moment."""
        threshold = self.config.score_below_epsilon
        if self.scoring_started < 0 and base_epsilon <= threshold:
            self.scoring_started = len(self.scores)

    def end_episode(self, score: float, epsilon: float, loss_sum: float, loss_count: int) -> None:
        """Record a finished episode: its score, last ε and mean loss."""
        if loss_count and self.learning_started < 0:
            self.learning_started = len(self.scores)
        self.scores.append(score)
        self.epsilons.append(epsilon)
        self.losses.append(loss_sum / loss_count if loss_count else np.nan)

    @property
    def scored(self) -> int:
        """How many scored episodes have finished."""
        return 0 if self.scoring_started < 0 else len(self.scores) - self.scoring_started

    @property
    def finished(self) -> bool:
        return self.scored >= self.config.episodes

    def result(self, steps: int, seconds: float, agent, memory, transitions=None) -> TrainResult:
        return TrainResult(
            config=self.config,
            scores=np.asarray(
                self.scores, dtype=np.int64 if self.config.scores_by_length else np.float64
            ),
            epsilons=np.asarray(self.epsilons, dtype=np.float64),
            losses=np.asarray(self.losses, dtype=np.float64),
            steps=steps,
            seconds=seconds,
            learning_started=self.learning_started,
            scoring_started=self.scoring_started,
            agent=agent,
            memory=memory,
            transitions=transitions,
        )


def _train(config: DQNConfig, progress: bool, record_transitions: bool) -> TrainResult:
    rng = as_generator(config.seed)
    env = make_run_env(config)
    state_dim = env.observation_space.shape[0]
    agent = DQNAgent(state_dim, int(env.action_space.n), config, rng)
    memory = build_memory(config, state_dim, rng)
    exploration = build_exploration(config)
    wants_state = config.memory == "cluster" and config.weighting != "uniform"
    prioritized = config.memory == "prioritized"
    max_steps = config.max_steps if config.max_steps is not None else np.inf

    log = EpisodeLog(config)
    recorded: list[tuple] = []
    total_steps = 0
    start_time = time.perf_counter()
    bar = tqdm(total=config.episodes, desc=config.name, disable=not progress, unit="episode")

    state, _ = env.reset(seed=child_seed(rng))
    while not log.finished and total_steps < max_steps:
        log.begin_episode(exploration.base_epsilon)
        steps_in_episode, episode_return, loss_sum, loss_count, epsilon = 0, 0.0, 0.0, 0, 1.0
        done = False
        while not done and total_steps < max_steps:
            learning = len(memory) >= config.learning_starts
            # 1. act: ε-greedy (purely random until learning starts)
            if learning:
                epsilon = exploration.step(steps_in_episode)
            action = agent.act(state, epsilon)
            # 2. step the environment
            next_state, reward, terminated, truncated, _ = env.step(action)
            if record_transitions:
                recorded.append((state, action, reward, next_state, terminated))
            # 3. store: only a real termination stops the bootstrap, never the time limit
            memory.add(state, action, reward, next_state, terminated)
            total_steps += 1
            steps_in_episode += 1
            episode_return += float(reward)
            # 4. sample and learn (the paper: one gradient step at every step)
            if learning and total_steps % config.train_every == 0:
                for _ in range(config.gradient_steps):
                    batch = memory.sample(
                        config.batch_size, state=next_state if wants_state else None
                    )
                    loss_sum += agent.learn(batch)
                    loss_count += 1
                    if prioritized:  # the new TD errors become the sampled transitions' priorities
                        memory.update_priorities(batch.indices, agent.last_td_errors)
            state = next_state
            done = terminated or truncated
        if not done:
            break  # cut short by max_steps: not a real episode, not counted
        # 5. the episode is over
        score = steps_in_episode if config.scores_by_length else episode_return
        exploration.end_episode(score)
        log.end_episode(score, epsilon, loss_sum, loss_count)
        state, _ = env.reset()
        bar.update(log.scored - bar.n)  # the bar counts scored episodes
        if progress and len(log.scores) % 10 == 0:
            bar.set_postfix(avg100=f"{np.mean(log.scores[-100:]):.0f}", eps=f"{epsilon:.3f}")
    bar.close()
    env.close()
    transitions = stack_transitions(recorded, state_dim) if record_transitions else None
    return log.result(total_steps, time.perf_counter() - start_time, agent, memory, transitions)


def stack_transitions(recorded: list[tuple], state_dim: int) -> Transitions:
    """``[(s, a, r, s', terminated), ...]`` in time order → :class:`Transitions` (arrays)."""
    columns = zip(*recorded, strict=True) if recorded else ([],) * 5
    states, actions, rewards, next_states, terminated = columns
    return Transitions(
        states=np.asarray(states, dtype=np.float32).reshape(-1, state_dim),
        actions=np.asarray(actions, dtype=np.int64),
        rewards=np.asarray(rewards, dtype=np.float32),
        next_states=np.asarray(next_states, dtype=np.float32).reshape(-1, state_dim),
        terminated=np.asarray(terminated, dtype=bool),
    )
