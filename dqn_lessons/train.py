"""The training loop of the course: one agent, one environment (the paper's CartPole), one memory.

It reads like the algorithm of lesson 03 — act, step, store, sample, learn — and is the one
loop every lesson uses; the memory and the exploration schedule are chosen by the config. Each
step's per-seed parts live in :class:`SeedRun`, which the many-seed loops
(:func:`dqn_lessons.batched.train_many`, :func:`dqn_lessons.multiagent.train_shared`) run too,
so every loop follows the same rules in the same order.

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
* every memory is given the agent's current state when sampling (only the weighted cluster
  memories read it) and is told of each gradient step's TD errors (``memory.learned``: only
  prioritized replay uses them, as the sampled transitions' new priorities).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from tqdm.auto import tqdm

from .agent import DQNAgent, torch_threads
from .config import DQNConfig, run_score, scored_episodes
from .envs import make_env
from .exploration import (
    SCORING_MARGIN,
    EpsilonGreedy,
    LinearEpsilonGreedy,
    ModifiedEpsilonGreedy,
)
from .memory import Batch, ClusterMemory, Memory, PrioritizedMemory, QuantileMemory, ReplayMemory
from .seeding import as_generator, child_seed

__all__ = [
    "TrainResult",
    "Transitions",
    "EpisodeLog",
    "SeedRun",
    "run_score",
    "scored_episodes",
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
    def scored(self) -> np.ndarray:
        """The scores of the scored episodes (:func:`scored_episodes`)."""
        return scored_episodes(self.scores, self.scoring_started)

    @property
    def score(self) -> float:
        """The run's score (:func:`run_score`: over ``config.score_last_episodes`` if set)."""
        return run_score(self.scored, self.config.score_last_episodes)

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
        return SCORING_MARGIN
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


class SeedRun:
    """One seed's run: everything it owns, and the parts of a training step that are its own.

    :func:`train`, :func:`dqn_lessons.batched.train_many` and
    :func:`dqn_lessons.multiagent.train_shared` all run their seeds through this class, so
    they build a run in the same order (its generator → environment → agent → memory → ε
    schedule → first reset) and take each step in the same order:

    1. :meth:`act` — ε-greedy (purely random until learning starts), the ε draw first;
    2. and 3. :meth:`store` — step the environment and store the transition;
    4. :meth:`learns_now`, :meth:`sample` and :meth:`learned` — the gradient steps;
    5. :meth:`advance` — move on, and log the episode when it is over.

    What differs between the loops is injected: who computes the greedy action and the
    gradient step (this run's own network, or stacked networks), and which memory the run
    writes into and samples from (its own, or one memory shared by several agents).

    Args:
        config: the run (its ``seed`` seeds everything the run draws).
        memory: a memory to use instead of building one (a shared memory); it must not draw
            from this run's generator.
        learn_after: transitions the memory must hold before learning starts (default
            ``config.learning_starts``; a memory shared by n agents: n times that).
        record_transitions: keep every transition (:attr:`recorded`).
    """

    def __init__(
        self,
        config: DQNConfig,
        memory=None,
        learn_after: int | None = None,
        record_transitions: bool = False,
    ):
        self.config = config
        self.rng = as_generator(config.seed)
        self.env = make_run_env(config)
        self.state_dim = self.env.observation_space.shape[0]
        self.agent = DQNAgent(self.state_dim, int(self.env.action_space.n), config, self.rng)
        self.memory = build_memory(config, self.state_dim, self.rng) if memory is None else memory
        self.exploration = build_exploration(config)
        self.log = EpisodeLog(config)
        self.learn_after = config.learning_starts if learn_after is None else int(learn_after)
        self.recorded: list[tuple] | None = [] if record_transitions else None
        self.state, _ = self.env.reset(seed=child_seed(self.rng))
        self.steps = 0
        self.seconds = 0.0
        self.learning = False
        self._episode_open = False
        self._new_episode()

    def _new_episode(self) -> None:
        self.steps_in_episode, self.episode_return = 0, 0.0
        self.loss_sum, self.loss_count, self.epsilon = 0.0, 0, 1.0
        self._episode_open = False  # the episode begins with its first action

    @property
    def finished(self) -> bool:
        """The run has its ``config.episodes`` scored episodes."""
        return self.log.finished

    def act(self, greedy: Callable[[], int]) -> int:
        """1. The action for :attr:`state`: random until the memory holds ``learn_after``
        transitions, then ε-greedy with the schedule's ε. ``greedy()`` gives the greedy
        action; it is called only when the ε draw says exploit."""
        if not self._episode_open:
            self.log.begin_episode(self.exploration.base_epsilon)
            self._episode_open = True
        self.learning = len(self.memory) >= self.learn_after
        if self.learning:
            self.epsilon = self.exploration.step(self.steps_in_episode)
        return self.agent.choose(self.epsilon, greedy)

    def store(self, action: int) -> None:
        """2. Step the environment with ``action``; 3. store the transition. Only a real
        termination stops the bootstrap, never the time limit."""
        next_state, reward, terminated, truncated, _ = self.env.step(action)
        if self.recorded is not None:
            self.recorded.append((self.state, action, reward, next_state, terminated))
        self.memory.add(self.state, action, reward, next_state, terminated)
        self.steps += 1
        self.steps_in_episode += 1
        self.episode_return += float(reward)
        self.next_state = next_state
        self.done = bool(terminated or truncated)

    def learns_now(self) -> bool:
        """4. Whether this step has gradient steps: learning has started (at :meth:`act`) and
        the step is a multiple of ``config.train_every``."""
        return self.learning and self.steps % self.config.train_every == 0

    def sample(self) -> Batch:
        """A batch from the run's memory (a weighted cluster memory uses the current state)."""
        return self.memory.sample(self.config.batch_size, state=self.next_state)

    def learned(self, batch: Batch, loss: float, td_errors: np.ndarray) -> None:
        """Record one gradient step on ``batch``; the memory learns of its new TD errors
        (prioritized replay's new priorities; a no-op for the other memories)."""
        self.loss_sum += loss
        self.loss_count += 1
        self.memory.learned(batch, td_errors)

    def advance(self) -> bool:
        """5. Move to the next state; if the episode is over, log it (score, last ε, mean
        loss), update the ε schedule and reset. Returns whether an episode ended."""
        self.state = self.next_state
        if not self.done:
            return False
        score = self.steps_in_episode if self.config.scores_by_length else self.episode_return
        self.exploration.end_episode(score)
        self.log.end_episode(score, self.epsilon, self.loss_sum, self.loss_count)
        self.state, _ = self.env.reset()
        self._new_episode()
        return True

    def result(self, seconds: float | None = None) -> TrainResult:
        """The run's :class:`TrainResult` (closes its environment). An episode cut short by a
        step budget is not in it."""
        self.env.close()
        transitions = (
            stack_transitions(self.recorded, self.state_dim) if self.recorded is not None else None
        )
        return self.log.result(
            self.steps,
            self.seconds if seconds is None else seconds,
            self.agent,
            self.memory,
            transitions,
        )


def _train(config: DQNConfig, progress: bool, record_transitions: bool) -> TrainResult:
    run = SeedRun(config, record_transitions=record_transitions)
    agent = run.agent
    max_steps = config.max_steps if config.max_steps is not None else np.inf
    start_time = time.perf_counter()
    bar = tqdm(total=config.episodes, desc=config.name, disable=not progress, unit="episode")
    while not run.finished and run.steps < max_steps:
        # 1. act, 2. step the environment, 3. store the transition
        run.store(run.act(lambda: agent.greedy(run.state)))
        # 4. sample and learn (the paper: one gradient step at every step)
        if run.learns_now():
            for _ in range(config.gradient_steps):
                batch = run.sample()
                run.learned(batch, agent.learn(batch), agent.last_td_errors)
        # 5. the next state; at an episode's end, its score is logged
        if run.advance():
            bar.update(run.log.scored - bar.n)  # the bar counts scored episodes
            if progress and len(run.log.scores) % 10 == 0:
                bar.set_postfix(
                    avg100=f"{np.mean(run.log.scores[-100:]):.0f}",
                    eps=f"{run.log.epsilons[-1]:.3f}",
                )
    bar.close()
    # stopped by max_steps: the running episode is not counted
    return run.result(time.perf_counter() - start_time)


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
