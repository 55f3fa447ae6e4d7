"""Checks for lesson 04 (the modified ε-greedy schedule): the paper's text rule and its code's.

The learner writes each rule as a function that runs the schedule through a sequence of
episodes, exactly as the training loop drives it (``step`` once per learning step,
``end_episode(score)`` once per episode), and returns the ε of every step. The expected values
come from the package: :func:`dqn_lessons.plots.exploration.epsilon_schedule`, which drives the
real :class:`~dqn_lessons.exploration.ModifiedEpsilonGreedy` (``rule="text"`` or ``"code"``).
The cases are hand-built episode sequences, each aimed at one part of the rule, in an order
such that a typical mistake fails first at the case that names it.
"""

from __future__ import annotations

import numpy as np

from dqn_lessons.checks import Checker, call
from dqn_lessons.plots.exploration import DEMO_EPISODE_LENGTHS, epsilon_schedule

__all__ = ["check_text_rule", "check_code_rule"]


def _compare(check: Checker, label: str, lengths, got, expected: np.ndarray, hint: str) -> None:
    """Pass ``label`` if ``got`` equals ``expected`` step by step; else name the first step."""
    try:
        got_array = np.asarray(got, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        check.fail(label, f"expected an array of {expected.size} ε values, got {got!r}", hint)
    if got_array.size != expected.size:
        check.fail(
            label,
            f"expected one ε per step, {expected.size} in all (episodes of lengths "
            f"{list(lengths)}), got {got_array.size}",
            "append the ε of every step of every episode, in order (no ε for the prior "
            "episodes: they had no learning steps)",
        )
    wrong = ~np.isclose(got_array, expected, rtol=1e-9, atol=1e-12)
    if wrong.any():
        g = int(np.flatnonzero(wrong)[0])
        ends = np.cumsum(lengths)
        episode = int(np.searchsorted(ends, g, side="right"))
        t = g - (int(ends[episode - 1]) if episode else 0)
        start = g - t
        shown = slice(start, min(start + int(lengths[episode]), start + 12))
        check.fail(
            label,
            f"first difference in episode {episode} (length {int(lengths[episode])}) at its step "
            f"t = {t}: expected ε = {expected[g]:.6g}, got {got_array[g]:.6g}.\n"
            f"  That episode's first steps, expected: {np.round(expected[shown], 6).tolist()}\n"
            f"                               got:      {np.round(got_array[shown], 6).tolist()}",
            hint,
        )
    check.passed.append(label)


# ----------------------------------------------------------------------------------------------
# Exercise 04.1: the paper's text rule
# ----------------------------------------------------------------------------------------------

_TEXT_CASES = [
    (
        "the base decays, no rise possible (maximum = minimum = 0.2)",
        dict(
            episode_lengths=[5, 4],
            start=0.5,
            minimum=0.2,
            maximum=0.2,
            decay=0.1,
            increment=0.01,
            prior_scores=(),
        ),
        "use the base for this step, THEN decay it: base <- max(minimum, base * (1 - decay)) "
        "after every step (ε of the first step is `start`)",
    ),
    (
        "no episode finished yet: no average, so no rise in the first episode",
        dict(
            episode_lengths=[6, 6],
            start=0.01,
            minimum=0.01,
            maximum=0.2,
            decay=0.0,
            increment=0.01,
            prior_scores=(),
        ),
        "before any episode has finished there is no running average: ε must not rise in "
        "the first episode (an average of 0, or of an empty list treated as 0, rises at once); "
        "from the second episode on the average is the first one's score",
    ),
    (
        "steps so far equal to the average (4): the rise starts at t = 5, not 4",
        dict(
            episode_lengths=[8],
            start=0.01,
            minimum=0.01,
            maximum=0.2,
            decay=0.0,
            increment=0.01,
            prior_scores=[4],
        ),
        "ε rises only once the steps so far EXCEED the average: t > average, not t >= average "
        "(t counts the steps already taken: 0 at the episode's first step)",
    ),
    (
        "the running average is over ALL completed episodes (prior ones included)",
        dict(
            episode_lengths=[3, 9],
            start=0.01,
            minimum=0.01,
            maximum=0.5,
            decay=0.0,
            increment=0.01,
            prior_scores=[2, 10],
        ),
        "compare with the mean score of every completed episode so far -- the prior ones and "
        "all earlier episodes of this sequence, not the last one alone, and not the current "
        "episode's steps",
    ),
    (
        "back to the base when the episode ends (a long episode, then a short one)",
        dict(
            episode_lengths=[10, 2, 9],
            start=0.01,
            minimum=0.01,
            maximum=0.2,
            decay=0.0,
            increment=0.01,
            prior_scores=[3],
        ),
        "at an episode's end the raised ε goes back to the base: the next episode starts "
        "from the base and rises again from there only once it passes the (new) average",
    ),
    (
        "the rise stops at the maximum (0.05)",
        dict(
            episode_lengths=[30, 20],
            start=0.01,
            minimum=0.01,
            maximum=0.05,
            decay=0.0,
            increment=0.01,
            prior_scores=[2],
        ),
        "the text caps the rise: raised <- min(maximum, raised + increment); ε never goes "
        "above the maximum",
    ),
    (
        "the base above the maximum: ε stays at the base",
        dict(
            episode_lengths=[40, 40],
            start=0.5,
            minimum=0.001,
            maximum=0.1,
            decay=0.01,
            increment=0.01,
            prior_scores=[2],
        ),
        "ε is never below the base: ε_t = max(base_t, raised_t); while the base is above the "
        "maximum (early in training) a rise changes nothing",
    ),
    (
        "the paper's values over the demo run (base from 1.0, increment 0.001)",
        dict(
            episode_lengths=DEMO_EPISODE_LENGTHS.tolist(),
            start=1.0,
            minimum=0.001,
            maximum=0.1,
            decay=0.001,
            increment=0.001,
            prior_scores=[15, 22, 30],
        ),
        "per step: if an episode has finished and t > average: raised <- min(maximum, raised + "
        "increment), else raised <- base; ε_t = max(base, raised); then decay the base",
    ),
]


def check_text_rule(text_rule_epsilons) -> None:
    """Check exercise 04.1: the paper's text rule, step by step, against the package.

    The expected ε come from ``epsilon_schedule(..., mode="linear", rule="text")``, i.e. from
    ``ModifiedEpsilonGreedy(rule="text")``. Cases: the base's decay alone; no rise before any
    episode has finished; a step count equal to the average (``>``, not ``>=``); the average
    over all completed episodes, prior ones included; the reset to the base at an episode's end;
    the cap at the maximum; a base above the maximum; the paper's values over the demo run.

    Args:
        text_rule_epsilons: the learner's function ``(episode_lengths, start, minimum,
            maximum, decay, increment, prior_scores=()) -> (T,) ε per step``.

    Raises:
        CheckFailed: naming the case, the first step where ε differs and the likely mistake.
    """
    check = Checker("04.1", "the text rule")
    for label, kwargs, hint in _TEXT_CASES:
        got = call(check, label, text_rule_epsilons, **kwargs)
        expected = epsilon_schedule(
            kwargs["episode_lengths"],
            start=kwargs["start"],
            minimum=kwargs["minimum"],
            maximum=kwargs["maximum"],
            decay=kwargs["decay"],
            increment=kwargs["increment"],
            mode="linear",
            rule="text",
            prior_scores=kwargs["prior_scores"],
        ).epsilons
        _compare(check, label, kwargs["episode_lengths"], got, expected, hint)
    check.done()


# ----------------------------------------------------------------------------------------------
# Exercise 04.2: the paper's code rule
# ----------------------------------------------------------------------------------------------

_CODE_CASES = [
    (
        "before scoring (base 0.5 > 0.001 + 0.01): the plain decay, no rise",
        dict(
            episode_lengths=[5, 6],
            start=0.5,
            minimum=0.001,
            maximum=0.1,
            decay=0.1,
            increment=0.1,
            scoring_margin=0.01,
            prior_scores=[2],
        ),
        "until scoring has begun the code runs the plain schedule: ε = base for this step, "
        "then base <- max(minimum, base * (1 - decay)); no rise however long the episode",
    ),
    (
        "a scored episode ends: ε and the base go back to the minimum (0.001), not 0.008",
        dict(
            episode_lengths=[5, 1, 1],
            start=0.008,
            minimum=0.001,
            maximum=0.008,
            decay=0.001,
            increment=0.1,
            scoring_margin=0.01,
            prior_scores=(),
        ),
        "at the end of a scored episode the code sets ε to ε_min (not back to the base it "
        "started from), and the base stays at ε_min from then on",
    ),
    (
        "the code's threshold i > total / (e + 1), scored from the first episode",
        dict(
            episode_lengths=[4, 10, 6, 12, 3, 15],
            start=0.005,
            minimum=0.001,
            maximum=0.5,
            decay=0.0,
            increment=0.1,
            scoring_margin=0.01,
            prior_scores=(),
        ),
        "with i = t + 1 (the code counts the current step), total = the steps of the "
        "completed scored episodes + i, and e = the scored episodes including this one: ε "
        "rises when i > total / (e + 1) -- strictly greater",
    ),
    (
        "only scored episodes count: prior episodes and an unscored one first",
        dict(
            episode_lengths=[3, 10, 12, 8],
            start=0.02,
            minimum=0.001,
            maximum=0.5,
            decay=0.2,
            increment=0.1,
            scoring_margin=0.01,
            prior_scores=[30, 50],
        ),
        "total and e count the SCORED episodes only; episodes before scoring began (and the "
        "prior ones) are not part of the code's average",
    ),
    (
        "scoring begins at an episode's START (the base crosses 0.011 mid-episode)",
        dict(
            episode_lengths=[6, 5, 4],
            start=0.0125,
            minimum=0.001,
            maximum=0.1,
            decay=0.05,
            increment=0.1,
            scoring_margin=0.01,
            prior_scores=(),
        ),
        "the code decides whether scoring has begun once per episode, at its start (base <= "
        "minimum + scoring_margin); an episode that began before that stays unscored to its end",
    ),
    (
        "ε <- 1.1 ε while ε < 0.1: the last step may overshoot the maximum",
        dict(
            episode_lengths=[60, 60],
            start=0.005,
            minimum=0.001,
            maximum=0.1,
            decay=0.0,
            increment=0.1,
            scoring_margin=0.01,
            prior_scores=(),
        ),
        "the code multiplies while ε < maximum and does not clip: from 0.005, ×1.1 per step "
        "stops at 0.005 · 1.1^32 ≈ 0.105, above 0.1",
    ),
    (
        "the paper's code values over the demo run (base from 1.0, ×1.1)",
        dict(
            episode_lengths=DEMO_EPISODE_LENGTHS.tolist(),
            start=1.0,
            minimum=0.001,
            maximum=0.1,
            decay=0.001,
            increment=0.1,
            scoring_margin=0.01,
            prior_scores=(),
        ),
        "follow the four parts of the code rule: scoring decided at each episode's start, the "
        "threshold i > total / (e + 1) over scored episodes, ×(1 + increment) while ε < maximum, "
        "ε and base to the minimum at a scored episode's end",
    ),
]


def check_code_rule(code_rule_epsilons) -> None:
    """Check exercise 04.2: the paper's public code's rule, step by step, against the package.

    The expected ε come from ``epsilon_schedule(..., mode="geometric", rule="code")``, i.e.
    from ``ModifiedEpsilonGreedy(rule="code")``. Cases: no rise before scoring; the reset to
    the minimum at a scored episode's end; scoring decided at an episode's start; the code's
    threshold ``i > total / (e + 1)``; only scored episodes in the average; the overshoot of the
    maximum; the paper's code values over the demo run.

    Args:
        code_rule_epsilons: the learner's function ``(episode_lengths, start, minimum,
            maximum, decay, increment=0.1, scoring_margin=0.01, prior_scores=()) -> (T,)``.

    Raises:
        CheckFailed: naming the case, the first step where ε differs and the likely mistake.
    """
    check = Checker("04.2", "the code rule")
    for label, kwargs, hint in _CODE_CASES:
        got = call(check, label, code_rule_epsilons, **kwargs)
        expected = epsilon_schedule(
            kwargs["episode_lengths"],
            start=kwargs["start"],
            minimum=kwargs["minimum"],
            maximum=kwargs["maximum"],
            decay=kwargs["decay"],
            increment=kwargs["increment"],
            mode="geometric",
            rule="code",
            scoring_margin=kwargs["scoring_margin"],
            prior_scores=kwargs["prior_scores"],
        ).epsilons
        _compare(check, label, kwargs["episode_lengths"], got, expected, hint)
    check.done()
