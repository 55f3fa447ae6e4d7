"""Figures of lesson 04: the ε schedules, drawn by driving the real exploration classes.

Nothing here re-implements a schedule. :func:`~dqn_lessons.exploration.epsilon_schedule`
(defined beside the schedules, re-exported here) builds an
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

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from dqn_lessons.exploration import (  # re-exported: the schedule's trace lives beside it
    DEMO_EPISODE_LENGTHS,
    EpsilonTrace,
    demo_episode_lengths,
    epsilon_schedule,
)

__all__ = [
    "DEMO_EPISODE_LENGTHS",
    "EpsilonTrace",
    "demo_episode_lengths",
    "epsilon_schedule",
    "modified_epsilon_view",
    "plot_epsilon_schedule",
]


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
