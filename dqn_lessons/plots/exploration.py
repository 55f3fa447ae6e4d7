"""Figures of lesson 04: the ε schedules, drawn by driving the real exploration classes.

Nothing here re-implements a schedule. :func:`epsilon_schedule` builds an
:class:`~dqn_lessons.exploration.EpsilonGreedy` or
:class:`~dqn_lessons.exploration.ModifiedEpsilonGreedy` and calls it exactly as the training
loop does -- ``step(steps_in_episode)`` once per step, ``end_episode(score)`` once per
episode -- over a given sequence of episode lengths, and records what it returns. So the
figure of the paper's Fig. 3 (:func:`plot_epsilon_schedule`) is a picture of the code that
trains the agent, and invalid parameters are refused by the classes themselves.

>>> trace = epsilon_schedule([3, 5], start=0.01, minimum=0.01, maximum=0.05, decay=0.0,
...                          increment=0.01)
>>> [float(round(e, 2)) for e in trace.epsilons]  # episode 2 passes the average (3) at its 4th step
[0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.02]
>>> trace.crossings.tolist()                 # global step index of each crossing (-1: none)
[-1, 7]
>>> plt.close("all")
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from dqn_lessons.exploration import EpsilonGreedy, ModifiedEpsilonGreedy

__all__ = [
    "DEMO_EPISODE_LENGTHS",
    "EpsilonTrace",
    "demo_episode_lengths",
    "epsilon_schedule",
    "modified_epsilon_view",
    "plot_epsilon_schedule",
]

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
    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError(f"episodes must be an int >= 1, got {episodes!r}")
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
    scoring_margin: float = 0.01,
) -> EpsilonTrace:
    """Drive an exploration schedule through episodes of the given lengths and record ε.

    Every step here is a *learning* step (the training loop only calls ``step`` once the
    memory holds ``learning_starts`` transitions; before that every action is random).

    Args:
        episode_lengths: ``(E,)`` ints >= 1, the length (= score) of each episode in turn.
        start, minimum, maximum, decay, increment, mode, rule, scoring_margin: the schedule's
            parameters, passed unchanged to
            :class:`~dqn_lessons.exploration.ModifiedEpsilonGreedy` (or, with
            ``modified=False``, ``start``, ``minimum`` and ``decay`` to
            :class:`~dqn_lessons.exploration.EpsilonGreedy`). ``rule="text"`` is the paper's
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
            base[position] = getattr(schedule, "base_epsilon", schedule.epsilon)
            epsilons[position] = schedule.step(t)
            position += 1
        schedule.end_episode(length)
    return EpsilonTrace(epsilons, base, episode, steps_in_episode, averages, crossings, starts)


def plot_epsilon_schedule(
    episode_lengths: Sequence[int] = DEMO_EPISODE_LENGTHS,
    *,
    start: float = 1.0,
    minimum: float = 0.001,
    maximum: float = 0.1,
    decay: float = 0.001,
    increment: float = 0.001,
    mode: str = "linear",
    prior_scores: Sequence[float] = (),
    log_scale: bool = True,
    rule: str = "text",
    scoring_margin: float = 0.01,
) -> Figure:
    """The paper's Fig. 3, drawn from the class: ε per step, episodes above and below average.

    Top panel: within each episode, the steps taken so far (a saw-tooth over the global step)
    against the running average score the schedule compares it with; red where the episode
    is above the average. Bottom panel: the ε the modified schedule returns at each step, the
    plain ε-greedy schedule with the same ``start``, ``minimum`` and ``decay`` (dashed) and
    ``maximum`` (dotted); a marker where each episode crosses its average.

    Args:
        episode_lengths, start, minimum, maximum, decay, increment, mode, prior_scores, rule,
            scoring_margin: as in :func:`epsilon_schedule`. With ``rule="code"`` the top
            panel's average is the one the code compares with: over the scored episodes only.
        log_scale: a logarithmic ε axis (ε spans 1 to 0.001 with the paper's values).

    Returns:
        The Figure (two Axes sharing the x axis: the learning step).

    Raises:
        ValueError: as :func:`epsilon_schedule`.
    """
    trace = epsilon_schedule(
        episode_lengths,
        start=start,
        minimum=minimum,
        maximum=maximum,
        decay=decay,
        increment=increment,
        mode=mode,
        prior_scores=prior_scores,
        rule=rule,
        scoring_margin=scoring_margin,
    )
    steps = np.arange(trace.epsilons.size)
    average_per_step = trace.averages[trace.episode]
    above = trace.steps_in_episode > average_per_step  # False where the average is nan

    fig, (ax_score, ax_eps) = plt.subplots(
        2, 1, figsize=(9.0, 6.0), sharex=True, layout="constrained", height_ratios=(1, 1.4)
    )
    ax_score.plot(steps, trace.steps_in_episode, color="0.55", lw=0.8, label="steps so far")
    ax_score.plot(
        steps,
        np.where(above, trace.steps_in_episode, np.nan),
        color="tab:red",
        lw=1.2,
        label="… above the running average",
    )
    ax_score.plot(steps, average_per_step, color="black", lw=1.5, label="running average score")
    ax_score.set_ylabel("steps in the episode")
    ax_score.set_title("Each episode's length against the running average of the scores")
    ax_score.legend(loc="upper left", fontsize="small")

    ax_eps.plot(steps, trace.base, color="0.4", lw=1.2, ls="--", label="plain ε-greedy (base)")
    ax_eps.plot(
        steps, trace.epsilons, color="tab:blue", lw=1.2, label=f"modified ε ({rule} rule, {mode})"
    )
    ax_eps.axhline(maximum, color="tab:red", lw=0.8, ls=":", label=f"maximum {maximum:g}")
    ax_eps.axhline(minimum, color="tab:green", lw=0.8, ls=":", label=f"minimum {minimum:g}")
    crossed = trace.crossings[trace.crossings >= 0]
    ax_eps.plot(
        crossed,
        trace.epsilons[crossed],
        "v",
        color="tab:red",
        ms=5,
        label="episode passes its average",
    )
    if log_scale and (trace.epsilons > 0).all() and minimum > 0:
        ax_eps.set_yscale("log")
    ax_eps.set_xlabel("learning step (episodes one after another)")
    ax_eps.set_ylabel("ε (probability of a random action)")
    ax_eps.set_title(
        f"ε per step, {rule} rule: decay {decay:g}, increment {increment:g} ({mode}), "
        f"range [{minimum:g}, {maximum:g}]"
    )
    ax_eps.legend(loc="lower left", fontsize="small")
    return fig


def modified_epsilon_view(
    minimum: float = 0.001,
    maximum: float = 0.1,
    decay: float = 0.001,
    increment: float = 0.001,
    mode: str = "linear",
    rule: str = "text",
) -> Figure:
    """Widget callback: :func:`plot_epsilon_schedule` over :data:`DEMO_EPISODE_LENGTHS`.

    Args:
        minimum, maximum, decay, increment, mode: the modified schedule's four parameters
            (the paper, §III-C) and the shape of its rise; ``start`` is 1.
        rule: ``"text"`` (the paper's text) or ``"code"`` (its public code).

    Returns:
        The Figure.

    Raises:
        ValueError: from :class:`~dqn_lessons.exploration.ModifiedEpsilonGreedy`, naming the
            bad parameter.

    >>> fig = modified_epsilon_view(mode="geometric", increment=0.1)
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['steps in the episode', 'ε (probability of a random action)']
    >>> plt.close(fig)
    """
    return plot_epsilon_schedule(
        DEMO_EPISODE_LENGTHS,
        minimum=minimum,
        maximum=maximum,
        decay=decay,
        increment=increment,
        mode=mode,
        rule=rule,
    )
