"""Exploration schedules: how often the agent takes a random action.

``EpsilonGreedy`` is the usual schedule: ε starts at ``start`` and shrinks by the factor
``1 - decay`` at every learning step, down to a floor ``minimum``.

``ModifiedEpsilonGreedy`` is the paper's variant (§III-C, Fig. 3). The *base* ε decays exactly
as above, but inside an episode, once the episode has lasted longer than the running average of
the completed episodes' scores, ε *rises* toward ``maximum``: the agent is doing better than
usual, so it is in a part of the state space it rarely sees, and a little more exploration there
puts rarer experiences into the memory. The paper's text describes a linear rise; its public
code multiplies ε by 1.1 per step (``mode="geometric"``, ``increment=0.1``). ``end_episode``
records the score and returns ε to the base value.

Both follow the same protocol, called by the training loop:

* ``step(steps_in_episode)`` once per *learning* step (every environment step once learning has
  begun) — returns the ε to use for this step, then advances the schedule;
* ``end_episode(score)`` once per finished episode.

>>> schedule = EpsilonGreedy(start=1.0, minimum=0.5, decay=0.5)
>>> [schedule.step(t) for t in range(3)]
[1.0, 0.5, 0.5]
"""

from __future__ import annotations

import math

__all__ = ["EpsilonGreedy", "ModifiedEpsilonGreedy"]

MODES = ("linear", "geometric")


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


class ModifiedEpsilonGreedy(EpsilonGreedy):
    """The paper's modified ε-greedy (§III-C, Fig. 3).

    Args:
        start, minimum, decay: the base schedule, as in ``EpsilonGreedy``.
        maximum: the ceiling of the rise, in [minimum, 1].
        increment: per step above the average, ε ← ε + increment (``"linear"``, the paper's text)
            or ε ← ε·(1 + increment) (``"geometric"``, the paper's code with increment 0.1).
        mode: ``"linear"`` or ``"geometric"``.

    The rise never goes above ``maximum``, and ε is never below the base value: when the base
    is still above ``maximum`` (early in training), ε simply stays at the base. Before any
    episode has finished there is no average yet, so no rise.

    Attributes:
        epsilon: the ε of the latest step (the base value between episodes).
        base_epsilon: the decaying base value.
        average_score: mean score of the completed episodes (``nan`` before the first).

    >>> eps = ModifiedEpsilonGreedy(start=0.01, minimum=0.01, maximum=0.05, decay=0.0,
    ...                             increment=0.01)
    >>> eps.end_episode(2)            # the average score is now 2
    >>> [round(eps.step(t), 2) for t in range(1, 7)]
    [0.01, 0.01, 0.02, 0.03, 0.04, 0.05]
    >>> eps.end_episode(6); round(eps.epsilon, 2)
    0.01
    """

    def __init__(
        self,
        start: float = 1.0,
        minimum: float = 0.001,
        maximum: float = 0.1,
        decay: float = 0.001,
        increment: float = 0.001,
        mode: str = "linear",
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
        self.increment = increment
        self.mode = mode
        self._base = self.epsilon
        self._raised = self.epsilon
        self._score_sum = 0.0
        self._episodes = 0

    @property
    def base_epsilon(self) -> float:
        """The decaying base value, before any rise."""
        return self._base

    @property
    def average_score(self) -> float:
        return self._score_sum / self._episodes if self._episodes else math.nan

    def step(self, steps_in_episode: int) -> float:
        """Return the ε for this learning step, then decay the base.

        If ``steps_in_episode`` is above the average score, the rise advances first, so the
        first step past the average already explores a little more.
        """
        if self._episodes and steps_in_episode > self.average_score:
            if self.mode == "linear":
                self._raised = min(self.maximum, self._raised + self.increment)
            else:
                self._raised = min(self.maximum, self._raised * (1.0 + self.increment))
        else:
            self._raised = self._base  # below the average: follow the base schedule
        self.epsilon = max(self._base, self._raised)
        self._base = max(self.minimum, self._base * (1.0 - self.decay))
        return self.epsilon

    def end_episode(self, score: float) -> None:
        """Record the episode's score in the running average and return ε to the base."""
        score = float(score)
        if not math.isfinite(score):
            raise ValueError(f"score must be finite, got {score!r}")
        self._score_sum += score
        self._episodes += 1
        self._raised = self._base
        self.epsilon = self._base
