"""Exploration schedules: how often the agent takes a random action.

``EpsilonGreedy`` is the usual schedule: ε starts at ``start`` and shrinks by the factor
``1 - decay`` at every learning step, down to a floor ``minimum``.

``ModifiedEpsilonGreedy`` is the paper's variant (§III-C, Fig. 3). The *base* ε decays exactly
as above, but inside an episode, once the episode has lasted longer than the running average
score, ε *rises* toward ``maximum``: the agent is doing better than usual, so it is in a part of
the state space it rarely sees, and a little more exploration there puts rarer experiences into
the memory. The paper's text and its public code (kaoulis/clusteredDQN, ``ModEorQuantsAgent.py``)
describe two different rules, and the class implements both (``rule=``):

* ``"text"`` — what the text says: the rise may happen at any time once an episode passes the
  average of *all* completed episodes, it is linear (``mode="linear"``) and capped at
  ``maximum``, and ε returns to the decaying base when the episode ends. The text gives no
  increment: the default 0.001 is this course's choice.
* ``"code"`` — what the code does: ε may rise only once scoring has begun (at an episode's start
  the base ε is ≤ ``minimum + scoring_margin``; from then on the base no longer decays); the
  average is over the *scored* episodes only, computed as the code does (see
  :meth:`ModifiedEpsilonGreedy.step`); ε ← ε·1.1 while ε < ``maximum`` (``mode="geometric"``,
  ``increment=0.1``), so it may overshoot ``maximum`` by one step; and at the end of a scored
  episode ε goes back to ``minimum``.

``LinearEpsilonGreedy`` is the schedule of Stable-Baselines3's DQN and the RL Baselines3 Zoo's
tuned settings (lesson 10): ε falls in a straight line from ``start`` to ``minimum`` over
``steps`` learning steps, then stays there.

All follow the same protocol, called by the training loop:

* ``step(steps_in_episode)`` once per *learning* step (every environment step once learning has
  begun) — returns the ε to use for this step, then advances the schedule;
* ``end_episode(score)`` once per finished episode.

>>> schedule = EpsilonGreedy(start=1.0, minimum=0.5, decay=0.5)
>>> [schedule.step(t) for t in range(3)]
[1.0, 0.5, 0.5]
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from .validation import check_int, check_real

__all__ = [
    "DEMO_EPISODE_LENGTHS",
    "EXPLORATIONS",
    "EpsilonGreedy",
    "EpsilonTrace",
    "LinearEpsilonGreedy",
    "ModifiedEpsilonGreedy",
    "SCORING_MARGIN",
    "demo_episode_lengths",
    "epsilon_schedule",
]

EXPLORATIONS = ("epsilon", "modified", "linear")
"""The schedules a config can ask for (``DQNConfig.exploration``): :class:`EpsilonGreedy`,
:class:`ModifiedEpsilonGreedy`, :class:`LinearEpsilonGreedy`."""
MODES = ("linear", "geometric")
"""How :class:`ModifiedEpsilonGreedy` rises (``mode``; ``DQNConfig.epsilon_mode``)."""
RULES = ("text", "code")
"""When :class:`ModifiedEpsilonGreedy` rises and where it returns (``rule``;
``DQNConfig.epsilon_rule``)."""


def _check_probability(name: str, value: float) -> float:
    return check_real(name, value, 0.0, 1.0)


SCORING_MARGIN = 0.01
"""The paper code's margin: scoring (lesson 08's protocol) and the code rule's rise begin at
the first episode that starts with base ε ≤ ε_min + this."""


class EpsilonGreedy:
    """Multiplicative ε decay to a floor.

    Args:
        start: ε before the first learning step, in [0, 1].
        minimum: the floor, in [0, start].
        decay: per learning step, ε ← max(minimum, ε·(1 − decay)); in [0, 1).

    Attributes:
        epsilon: the ε the next ``step`` call returns.

    >>> eps = EpsilonGreedy(start=1.0, minimum=0.001, decay=0.001)
    >>> for t in range(1000):
    ...     _ = eps.step(t)
    >>> round(eps.epsilon, 4)  # 0.999 ** 1000
    0.3677
    """

    def __init__(self, start: float = 1.0, minimum: float = 0.001, decay: float = 0.001):
        self.start = _check_probability("start", start)
        self.minimum = _check_probability("minimum", minimum)
        decay = float(decay)
        if not math.isfinite(decay) or not 0.0 <= decay < 1.0:
            raise ValueError(f"decay must be in [0, 1), got {decay!r}")
        if self.minimum > self.start:
            raise ValueError(f"minimum must be <= start ({self.start}), got {self.minimum}")
        self.decay = decay
        self.epsilon = self.start

    @property
    def base_epsilon(self) -> float:
        """The decaying value without any rise (for the plain schedule: ``epsilon``)."""
        return self.epsilon

    def _decay_base(self) -> None:
        self.epsilon = max(self.minimum, self.epsilon * (1.0 - self.decay))

    def step(self, steps_in_episode: int) -> float:
        """Return the ε for this learning step, then decay it.

        Args:
            steps_in_episode: steps taken so far in the current episode (unused here; the
                modified schedule needs it).
        """
        epsilon = self.epsilon
        self._decay_base()
        return epsilon

    def end_episode(self, score: float) -> None:
        """Nothing to do for the plain schedule (kept for a common protocol)."""


class LinearEpsilonGreedy(EpsilonGreedy):
    """ε falls linearly from ``start`` to ``minimum`` over ``steps`` learning steps, then stays.

    After ``t`` learning steps ε = start + min(1, t / steps) · (minimum − start): SB3's
    ``get_linear_fn``, with ``steps`` = ``exploration_fraction`` × the run's step budget.

    Args:
        start: ε at the first learning step, in [0, 1].
        minimum: the final ε, in [0, start].
        steps: learning steps the fall takes, an int >= 1.

    >>> eps = LinearEpsilonGreedy(start=1.0, minimum=0.1, steps=4)
    >>> [round(eps.step(t), 3) for t in range(6)]
    [1.0, 0.775, 0.55, 0.325, 0.1, 0.1]
    """

    def __init__(self, start: float = 1.0, minimum: float = 0.05, steps: int = 10_000):
        super().__init__(start=start, minimum=minimum, decay=0.0)
        check_int("steps", steps, 1)
        self.steps = steps
        self.taken = 0

    def _decay_base(self) -> None:
        self.taken += 1
        fraction = min(1.0, self.taken / self.steps)
        self.epsilon = self.start + fraction * (self.minimum - self.start)


class ModifiedEpsilonGreedy(EpsilonGreedy):
    """The paper's modified ε-greedy (§III-C, Fig. 3), as its text or as its code has it.

    Args:
        start, minimum, decay: the base schedule, as in ``EpsilonGreedy``.
        maximum: the ceiling of the rise, in [minimum, 1].
        increment: per step above the average, ε ← ε + increment (``"linear"``) or
            ε ← ε·(1 + increment) (``"geometric"``; the paper's code: 0.1).
        mode: ``"linear"`` or ``"geometric"``.
        rule: ``"text"`` (the paper's text) or ``"code"`` (its public code); see the module
            docstring for the four ways they differ.
        scoring_margin: ``rule="code"`` only: scoring (and with it the rise) begins at the
            first episode that starts with base ε ≤ ``minimum + scoring_margin`` (the code: 0.01).

    Text rule: the rise never goes above ``maximum``, and ε is never below the base: while the
    base is still above ``maximum`` (early in training) ε simply stays at the base. Before any
    episode has finished there is no average yet, so no rise.

    Attributes:
        epsilon: the ε of the latest step (between episodes: the value the next episode
            starts from).
        base_epsilon: the decaying base value.
        average_score: mean score of the completed episodes the rule averages over (text:
            all; code: the scored ones); ``nan`` before the first.
        scoring: ``rule="code"``: whether scoring has begun (always False for the text rule).

    The text rule, with the average at 2 after one episode:

    >>> eps = ModifiedEpsilonGreedy(start=0.01, minimum=0.01, maximum=0.05, decay=0.0,
    ...                             increment=0.01)
    >>> eps.end_episode(2)
    >>> [round(eps.step(t), 2) for t in range(1, 7)]
    [0.01, 0.01, 0.02, 0.03, 0.04, 0.05]
    >>> eps.end_episode(6); round(eps.epsilon, 2)
    0.01

    The code rule: the base (0.011) is already low enough, so the first episode is scored; in
    it the code's average is (steps so far) / 2, which the step count passes at once; ×1.1 per
    step until ε ≥ 0.015 (one step may overshoot), then ε goes back to the minimum:

    >>> eps = ModifiedEpsilonGreedy(start=0.011, minimum=0.001, maximum=0.015, decay=0.001,
    ...                             increment=0.1, mode="geometric", rule="code")
    >>> [round(eps.step(t), 5) for t in range(5)]
    [0.0121, 0.01331, 0.01464, 0.01611, 0.01611]
    >>> eps.end_episode(5); eps.epsilon, eps.scoring
    (0.001, True)
    """

    def __init__(
        self,
        start: float = 1.0,
        minimum: float = 0.001,
        maximum: float = 0.1,
        decay: float = 0.001,
        increment: float = 0.001,
        mode: str = "linear",
        rule: str = "text",
        scoring_margin: float = SCORING_MARGIN,
    ):
        super().__init__(start=start, minimum=minimum, decay=decay)
        self.maximum = _check_probability("maximum", maximum)
        if self.maximum < self.minimum:
            raise ValueError(f"maximum must be >= minimum ({self.minimum}), got {self.maximum}")
        increment = float(increment)
        if not math.isfinite(increment) or increment < 0:
            raise ValueError(f"increment must be a finite number >= 0, got {increment!r}")
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if rule not in RULES:
            raise ValueError(f"rule must be one of {RULES}, got {rule!r}")
        self.scoring_margin = _check_probability("scoring_margin", scoring_margin)
        self.increment = increment
        self.mode = mode
        self.rule = rule
        self._base = self.epsilon
        self._raised = self.epsilon
        self._score_sum = 0.0
        self._episodes = 0
        self.scoring = False
        self._begin_episode()

    @property
    def base_epsilon(self) -> float:
        """The decaying base value, before any rise."""
        return self._base

    @property
    def average_score(self) -> float:
        return self._score_sum / self._episodes if self._episodes else math.nan

    def _rise(self, epsilon: float) -> float:
        if self.mode == "linear":
            return epsilon + self.increment
        return epsilon * (1.0 + self.increment)

    def _begin_episode(self) -> None:
        # The code decides at the start of each episode whether scoring has begun.
        if self.rule == "code" and not self.scoring:
            self.scoring = self._base <= self.minimum + self.scoring_margin

    def step(self, steps_in_episode: int) -> float:
        """Return the ε for this learning step, then advance the schedule.

        Args:
            steps_in_episode: steps already taken in this episode (0 at its first step).

        Text rule: if ``steps_in_episode`` is above the average score, the rise advances
        first, so the first step past the average already explores a little more; the base
        decays after every step.

        Code rule: before scoring, exactly the plain schedule. Once scoring, the base stays
        put and, with ``i = steps_in_episode + 1`` (the code counts the current step), ε
        rises while ``i > total / (e + 1)`` and ε < ``maximum`` — where ``total`` is the steps
        of all scored episodes *including this one so far* and ``e`` the scored episodes
        *including this one*, as in the code (``i > total / (e + 1)``). Late in a run this is
        the average of the scored episodes.
        """
        if self.rule == "code":
            if not self.scoring:
                self.epsilon = self._base
                self._base = max(self.minimum, self._base * (1.0 - self.decay))
                return self.epsilon
            i = steps_in_episode + 1
            total = self._score_sum + i
            begun = self._episodes + 1
            if i > total / (begun + 1) and self.epsilon < self.maximum:
                self.epsilon = self._rise(self.epsilon)  # no cap: may overshoot once
            return self.epsilon
        if self._episodes and steps_in_episode > self.average_score:
            self._raised = min(self.maximum, self._rise(self._raised))
        else:
            self._raised = self._base  # below the average: follow the base schedule
        self.epsilon = max(self._base, self._raised)
        self._base = max(self.minimum, self._base * (1.0 - self.decay))
        return self.epsilon

    def end_episode(self, score: float) -> None:
        """Record the episode's score; ε goes back to the base (text) or, once scoring, to
        the minimum (code)."""
        score = float(score)
        if not math.isfinite(score):
            raise ValueError(f"score must be finite, got {score!r}")
        if self.rule == "code":
            if self.scoring:
                self._score_sum += score
                self._episodes += 1
                self._base = self.minimum
            self.epsilon = self._base
            self._begin_episode()
            return
        self._score_sum += score
        self._episodes += 1
        self._raised = self._base
        self.epsilon = self._base


# ----------------------------------------------------------------------------------------------
# A schedule driven through made-up episodes (lesson 04's figures and check)
# ----------------------------------------------------------------------------------------------

MAX_TRACE_STEPS = 2_000_000
"""Longest trace :func:`epsilon_schedule` accepts (a Python loop: about 1 s per million steps)."""


def demo_episode_lengths(episodes: int = 40, seed: int = 3) -> np.ndarray:
    """A made-up but plausible run: episodes that get longer, with some failures in between.

    Used by the widget so that every redraw shows the same episodes. About 14 000 steps in all
    with the defaults, enough for the paper's base ε (decay 0.001) to reach its minimum.

    Args:
        episodes: how many episodes (an int >= 1).
        seed: seed of the made-up lengths.

    Returns:
        ``(episodes,)`` int64 lengths, each >= 10.

    >>> demo_episode_lengths(5).shape
    (5,)
    """
    episodes = check_int("episodes", episodes, 1)
    rng = np.random.default_rng(seed)
    trend = 30.0 + 15.0 * np.arange(episodes)  # the agent improves ...
    noise = rng.lognormal(mean=0.0, sigma=0.45, size=episodes)
    failures = rng.random(episodes) < 0.25  # ... but a quarter of the episodes fail early
    lengths = np.where(failures, 0.25, 1.0) * trend * noise
    return np.maximum(10, lengths.round()).astype(np.int64)


DEMO_EPISODE_LENGTHS = demo_episode_lengths()
"""The episode lengths behind :func:`modified_epsilon_view` (``demo_episode_lengths()``)."""


class EpsilonTrace(NamedTuple):
    """What :func:`epsilon_schedule` recorded (``T`` steps over ``E`` episodes).

    Attributes:
        epsilons: ``(T,)`` float64, the ε returned by ``step`` at every step.
        base: ``(T,)`` float64, the plain decaying ε at every step (the modified schedule's
            ``base_epsilon`` before the step; equal to ``epsilons`` for the plain schedule).
        episode: ``(T,)`` int64, the episode each step belongs to.
        steps_in_episode: ``(T,)`` int64, the argument passed to ``step`` (0 at an episode's
            first step).
        averages: ``(E,)`` float64, the running average score the schedule held when each
            episode began (``nan`` before the first completed episode, and for the plain
            schedule, which keeps none).
        crossings: ``(E,)`` int64, the global step index of the first step at which the
            episode had lasted longer than that average (-1 if it never did).
        episode_starts: ``(E,)`` int64, the global step index of each episode's first step.
    """

    epsilons: np.ndarray
    base: np.ndarray
    episode: np.ndarray
    steps_in_episode: np.ndarray
    averages: np.ndarray
    crossings: np.ndarray
    episode_starts: np.ndarray


def _check_lengths(episode_lengths) -> np.ndarray:
    try:
        lengths = np.asarray(episode_lengths)
    except (TypeError, ValueError) as error:  # ragged input
        raise ValueError("episode_lengths must be a 1-D sequence of ints >= 1") from error
    if lengths.ndim != 1 or lengths.size == 0:
        raise ValueError(
            f"episode_lengths must be a non-empty 1-D sequence of ints >= 1, got shape "
            f"{lengths.shape}"
        )
    if lengths.dtype.kind not in "iu" and not (
        lengths.dtype.kind == "f" and np.isfinite(lengths).all() and (lengths % 1 == 0).all()
    ):
        raise ValueError(f"episode_lengths must hold ints >= 1, got {lengths.tolist()!r}")
    lengths = lengths.astype(np.int64)
    if (lengths < 1).any():
        raise ValueError(f"episode_lengths must hold ints >= 1, got min {int(lengths.min())}")
    if lengths.sum() > MAX_TRACE_STEPS:
        raise ValueError(
            f"episode_lengths must sum to at most {MAX_TRACE_STEPS:,} steps, got "
            f"{int(lengths.sum()):,}"
        )
    return lengths


def epsilon_schedule(
    episode_lengths: Sequence[int],
    *,
    start: float = 1.0,
    minimum: float = 0.001,
    maximum: float = 0.1,
    decay: float = 0.001,
    increment: float = 0.001,
    mode: str = "linear",
    modified: bool = True,
    prior_scores: Sequence[float] = (),
    rule: str = "text",
    scoring_margin: float = SCORING_MARGIN,
) -> EpsilonTrace:
    """Drive an exploration schedule through episodes of the given lengths and record ε.

    Every step here is a *learning* step (the training loop only calls ``step`` once the
    memory holds ``learning_starts`` transitions; before that every action is random).

    Args:
        episode_lengths: ``(E,)`` ints >= 1, the length (= score) of each episode in turn.
        start, minimum, maximum, decay, increment, mode, rule, scoring_margin: the schedule's
            parameters, passed unchanged to
            :class:`ModifiedEpsilonGreedy` (or, with
            ``modified=False``, ``start``, ``minimum`` and ``decay`` to
            :class:`EpsilonGreedy`). ``rule="text"`` is the paper's
            text, ``rule="code"`` its public code.
        modified: the paper's modified schedule (True) or the plain one.
        prior_scores: scores of episodes completed before the trace (given to
            ``end_episode`` first), so the running average does not start empty -- like the
            random-play episodes before learning begins, which call ``end_episode`` but no
            ``step``.

    Returns:
        An :class:`EpsilonTrace`.

    Raises:
        ValueError: from the schedule's class for a bad parameter (naming it), or for bad
            ``episode_lengths`` / ``prior_scores``.

    >>> trace = epsilon_schedule([2, 2], start=1.0, minimum=0.25, decay=0.5, modified=False)
    >>> trace.epsilons.tolist(), trace.episode.tolist()
    ([1.0, 0.5, 0.25, 0.25], [0, 0, 1, 1])
    """
    lengths = _check_lengths(episode_lengths)
    if modified:
        schedule = ModifiedEpsilonGreedy(
            start=start,
            minimum=minimum,
            maximum=maximum,
            decay=decay,
            increment=increment,
            mode=mode,
            rule=rule,
            scoring_margin=scoring_margin,
        )
    else:
        schedule = EpsilonGreedy(start=start, minimum=minimum, decay=decay)
    code_rule = modified and rule == "code"
    for score in np.atleast_1d(np.asarray(prior_scores, dtype=np.float64)).tolist():
        schedule.end_episode(score)  # the class validates each score (finite)

    total = int(lengths.sum())
    epsilons = np.empty(total)
    base = np.empty(total)
    episode = np.repeat(np.arange(lengths.size), lengths)
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
    steps_in_episode = np.arange(total) - np.repeat(starts, lengths)
    averages = np.full(lengths.size, np.nan)
    crossings = np.full(lengths.size, -1, dtype=np.int64)

    position = 0
    scored_steps = 0.0  # code rule: the steps of the scored episodes completed so far
    scored_episodes = 0
    for e, length in enumerate(lengths.tolist()):
        average = getattr(schedule, "average_score", math.nan)
        averages[e] = average
        if code_rule:
            if schedule.scoring:
                # The code's test i > total / (e + 1), with i = t + 1 and total including the
                # i steps so far, holds exactly when t >= floor(scored_steps / (scored + 1)).
                first = math.floor(scored_steps / (scored_episodes + 1))
                if first <= length - 1:
                    crossings[e] = position + first
                scored_steps += length
                scored_episodes += 1
        elif not math.isnan(average) and length - 1 > average:  # step(t) rises once t > average
            crossings[e] = position + max(0, math.floor(average) + 1)
        for t in range(length):
            base[position] = schedule.base_epsilon
            epsilons[position] = schedule.step(t)
            position += 1
        schedule.end_episode(length)
    return EpsilonTrace(epsilons, base, episode, steps_in_episode, averages, crossings, starts)
