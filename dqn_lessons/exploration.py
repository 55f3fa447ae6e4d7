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

__all__ = ["EpsilonGreedy", "LinearEpsilonGreedy", "ModifiedEpsilonGreedy"]

MODES = ("linear", "geometric")
RULES = ("text", "code")


def _check_probability(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or not 0.0 <= value <= 1.0:
        raise ValueError(f"{name} must be a probability in [0, 1], got {value!r}")
    return value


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
        if isinstance(steps, bool) or not isinstance(steps, int) or steps < 1:
            raise ValueError(f"steps must be an int >= 1, got {steps!r}")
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
        scoring_margin: float = 0.01,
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
