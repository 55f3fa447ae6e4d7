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
from dqn_lessons.exploration import DEMO_EPISODE_LENGTHS, epsilon_schedule

__all__ = ["check_text_rule", "check_code_rule"]


def _shifted(got: np.ndarray, expected: np.ndarray, g: int) -> str:
    """At the first differing step ``g``: is ``got`` one step "early", one step "late" or ""?"""
    if g + 1 < got.size and np.isclose(got[g], expected[g + 1], rtol=1e-9, atol=1e-12):
        return "early"
    if g + 1 < got.size and np.isclose(got[g + 1], expected[g], rtol=1e-9, atol=1e-12):
        return "late"
    return ""


def _compare(check: Checker, label: str, lengths, got, expected: np.ndarray, hint) -> None:
    """Pass ``label`` if ``got`` equals ``expected`` step by step; else name the first step.

    ``hint`` is a string, or a function ``(got, expected, step) -> str`` that tells typical
    mistakes apart from what came back (``step``: the first differing one).
    """
    try:
        got_array = np.asarray(got, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        check.fail(label, f"expected an array of {expected.size} ε values, got {got!r}", "")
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
        start = int(ends[episode - 1]) if episode else 0
        t = g - start
        lo, hi = max(start, g - 5), min(start + int(lengths[episode]), g + 6)
        check.fail(
            label,
            f"first difference at step {g} overall = episode {episode} (length "
            f"{int(lengths[episode])}), its step t = {t}: expected ε = {expected[g]:.6g}, got "
            f"{got_array[g]:.6g}.\n"
            f"  That episode's steps t = {lo - start}–{hi - start - 1}, expected: "
            f"{np.round(expected[lo:hi], 6).tolist()}\n"
            f"  {' ' * len(f'That episode steps t = {lo - start}–{hi - start - 1},')}  got:      "
            f"{np.round(got_array[lo:hi], 6).tolist()}",
            hint(got_array, expected, g) if callable(hint) else hint,
        )
    check.passed.append(label)


def _prior_hint(got: np.ndarray, expected: np.ndarray, g: int) -> str:
    """04.1's case with prior scores only: a rise one step early, or no rise at all?"""
    if _shifted(got, expected, g) == "early":
        return (
            "t counts the steps already taken in the episode (0 at its first step): with an "
            "average of 3.5 the first step that rises is the first t above 3.5"
        )
    return (
        "prior_scores are episodes completed before learning began: they already make a "
        "running average (their mean, 3.5 here), so ε may rise in the first episode"
    )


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
        "use the base for this step, THEN decay it (geometrically, not below the minimum): "
        "the ε of the very first step is `start` itself",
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
        "prior scores only (mean 3.5): the first episode can already rise",
        dict(
            episode_lengths=[8],
            start=0.01,
            minimum=0.01,
            maximum=0.2,
            decay=0.0,
            increment=0.02,
            prior_scores=[4, 3],
        ),
        _prior_hint,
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
        "ε rises only once the steps so far EXCEED the average; a step count equal to it "
        "is not above it (t counts the steps already taken: 0 at the episode's first step)",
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
        "the text caps the rise: the raised ε climbs by one increment per step but never goes "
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
        "ε is never below the base: the larger of the base and the raised value is used; "
        "while the base is above the maximum (early in training) a rise changes nothing",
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
        "all the parts together over a long run: the rise once past the average, the cap, the "
        "floor at the base, the reset at each episode's end and the base's decay after each step",
    ),
]


def check_text_rule(text_rule_epsilons) -> None:
    """Check exercise 04.1: the paper's text rule, step by step, against the package.

    The expected ε come from ``epsilon_schedule(..., mode="linear", rule="text")``, i.e. from
    ``ModifiedEpsilonGreedy(rule="text")``. Cases: the base's decay alone; no rise before any
    episode has finished; prior scores alone (a mean of 3.5: a rise in the first episode,
    neither missing nor a step early); a step count equal to the average (``>``, not ``>=``);
    the average over all completed episodes, prior ones included; the reset to the base at an
    episode's end; the cap at the maximum; a base above the maximum; the paper's values over
    the demo run.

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


def _threshold_hint(got: np.ndarray, expected: np.ndarray, g: int) -> str:
    """04.2's threshold case: did ε rise a step early (a tie), a step late, or otherwise?"""
    shift = _shifted(got, expected, g)
    if shift == "early":
        return (
            "the code's comparison is strict: a step count equal to its threshold does not rise yet"
        )
    if shift == "late":
        return (
            "the code counts the current step: its step counter is already 1 at an episode's "
            "first step"
        )
    return (
        "the code's threshold is not the plain mean of the finished episodes: it counts the "
        "current episode as if it ended now (its steps so far in the total, and one more "
        "episode in the count, plus the code's extra one)"
    )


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
        "until scoring has begun the code runs the plain schedule: the base for this step, "
        "then its decay; no rise however long the episode",
    ),
    (
        "scoring_margin = 0.05: an episode starting with base 0.04 <= 0.051 is scored "
        "(no decay; no rise either, ε is above the maximum 0.03)",
        dict(
            episode_lengths=[5],
            start=0.04,
            minimum=0.001,
            maximum=0.03,
            decay=0.1,
            increment=0.1,
            scoring_margin=0.05,
            prior_scores=(),
        ),
        "scoring begins once an episode starts with the base within `scoring_margin` of the "
        "minimum -- use the argument, not the code's default of 0.01",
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
        "the code's threshold over scored episodes, scored from the first episode",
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
        _threshold_hint,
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
        "the code decides whether scoring has begun once per episode, at its start; an "
        "episode that began before the base came within the margin stays unscored to its end",
    ),
    (
        "increment = 0.5: each rising step multiplies ε by 1.5",
        dict(
            episode_lengths=[4, 9],
            start=0.005,
            minimum=0.001,
            maximum=0.5,
            decay=0.0,
            increment=0.5,
            scoring_margin=0.01,
            prior_scores=(),
        ),
        "the rise's factor comes from the `increment` argument (1 + increment), not from the "
        "code's 1.1",
    ),
    (
        "ε × 1.25 while ε < 0.1: the last step may overshoot the maximum",
        dict(
            episode_lengths=[30, 30],
            start=0.005,
            minimum=0.001,
            maximum=0.1,
            decay=0.0,
            increment=0.25,
            scoring_margin=0.01,
            prior_scores=(),
        ),
        "the code multiplies while ε is below the maximum and does not clip: the last rise may "
        "end above the maximum (here at ≈ 0.114), and ε stays there",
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
        "all four parts of the code rule together over a long run: scoring decided at each "
        "episode's start, the threshold over scored episodes, the rise while below the maximum, "
        "ε and base to the minimum at a scored episode's end",
    ),
]


def check_code_rule(code_rule_epsilons) -> None:
    """Check exercise 04.2: the paper's public code's rule, step by step, against the package.

    The expected ε come from ``epsilon_schedule(..., mode="geometric", rule="code")``, i.e.
    from ``ModifiedEpsilonGreedy(rule="code")``. Cases: no rise before scoring; a
    ``scoring_margin`` other than 0.01; the reset to the minimum at a scored episode's end; the
    code's threshold ``i > total / (e + 1)`` (with a tie, and a first-step count); only scored
    episodes in the average; scoring decided at an episode's start; an ``increment`` other than
    0.1; the overshoot of the maximum; the paper's code values over the demo run.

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
