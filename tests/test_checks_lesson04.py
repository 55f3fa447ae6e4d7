"""Tests of dqn_lessons.checks.lesson04: the reference solutions pass, typical mistakes fail."""

from __future__ import annotations

import pytest

from dqn_lessons.checks import CheckFailed, ExerciseNotDone, exercise
from dqn_lessons.checks.lesson04 import check_code_rule, check_text_rule

# ------------------------------------------------------------------------------------------
# Exercise 04.1: the text rule
# ------------------------------------------------------------------------------------------


def text_rule(
    episode_lengths,
    start,
    minimum,
    maximum,
    decay,
    increment,
    prior_scores=(),
    *,
    compare=">",
    average_of="all",
    cap=True,
    reset=True,
    floor_at_base=True,
    decay_first=False,
    average_before_any=False,
    ignore_prior=False,
    count_current=False,
):
    """The reference (defaults) and its typical mistakes (switches)."""
    if ignore_prior:
        prior_scores = ()
    base = raised = start
    scores = list(prior_scores)
    epsilons = []
    for length in episode_lengths:
        for t in range(length):
            if decay_first:
                base = max(minimum, base * (1 - decay))
            if scores:
                average = {
                    "all": sum(scores) / len(scores),
                    "last": scores[-1],
                    "sequence": (
                        sum(scores[len(prior_scores) :]) / (len(scores) - len(prior_scores))
                        if len(scores) > len(prior_scores)
                        else sum(scores) / len(scores)
                    ),
                }[average_of]
            else:
                average = 0.0 if average_before_any else None
            steps = t + 1 if count_current else t
            above = average is not None and (
                steps >= average if compare == ">=" else steps > average
            )
            if above:  # without `reset`, the rise goes on from where the last one stopped
                raised = raised + increment
                if cap:
                    raised = min(maximum, raised)
            elif reset:
                raised = base
            if floor_at_base:
                epsilons.append(max(base, raised) if (reset or above) else base)
            else:
                epsilons.append(raised if above else base)
            if not decay_first:
                base = max(minimum, base * (1 - decay))
        scores.append(length)
        if reset:
            raised = base
    return epsilons


@exercise("04.1", "the text rule")
def text_rule_epsilons(episode_lengths, start, minimum, maximum, decay, increment, prior_scores=()):
    """The notebook's reference solution."""
    base = raised = start
    total, count = float(sum(prior_scores)), len(prior_scores)
    epsilons = []
    for length in episode_lengths:
        for t in range(length):
            if count and t > total / count:
                raised = min(maximum, raised + increment)
            else:
                raised = base
            epsilons.append(max(base, raised))
            base = max(minimum, base * (1 - decay))
        total, count = total + length, count + 1
        raised = base
    return epsilons


def test_text_rule_reference_passes(capsys):
    check_text_rule(text_rule_epsilons)
    assert "all 9 checks passed" in capsys.readouterr().out


def test_text_rule_switchable_reference_passes(capsys):
    check_text_rule(exercise("04.1", "the text rule")(text_rule))
    assert "all 9 checks passed" in capsys.readouterr().out


def test_text_rule_unfinished_is_not_done():
    @exercise("04.1", "the text rule")
    def unfinished(episode_lengths, start, minimum, maximum, decay, increment, prior_scores=()):
        raise NotImplementedError()

    with pytest.raises(ExerciseNotDone, match="04.1"):
        check_text_rule(unfinished)


TEXT_MISTAKES = {
    ">= instead of >": (
        dict(compare=">="),
        "steps so far equal to the average",
        "is not above it",
    ),
    "an average of 0 before any episode finished": (
        dict(average_before_any=True),
        "no episode finished yet",
        "no running average",
    ),
    "the last episode's score as the average": (
        dict(average_of="last"),
        "over ALL completed episodes",
        "not the last one alone",
    ),
    "the average without the prior episodes": (
        dict(average_of="sequence"),
        "over ALL completed episodes",
        "the prior ones",
    ),
    "no cap at the maximum": (dict(cap=False), "stops at the maximum", "never goes above"),
    "no return to the base at the episode's end": (
        dict(reset=False),
        "back to the base when the episode ends",
        "goes back to the base",
    ),
    "ε below the base while raised": (
        dict(floor_at_base=False),
        "base above the maximum",
        "never below the base",
    ),
    "the base decayed before it is used": (
        dict(decay_first=True),
        "the base decays",
        "THEN decay it",
    ),
    "prior_scores ignored": (
        dict(ignore_prior=True),
        "prior scores only",
        "already make a running average",
    ),
    "the current step counted (t + 1 > average)": (
        dict(count_current=True),
        "prior scores only",
        "counts the steps already taken in the episode",
    ),
}


def test_text_rule_catalogue_has_distinct_hints():
    hints = [hint for _, _, hint in TEXT_MISTAKES.values()]
    assert len(TEXT_MISTAKES) >= 5
    assert len(set(hints)) == len(hints)


@pytest.mark.parametrize("name", list(TEXT_MISTAKES))
def test_text_rule_rejects_typical_mistakes(name):
    switches, case, hint = TEXT_MISTAKES[name]

    @exercise("04.1", "the text rule")
    def wrong(episode_lengths, start, minimum, maximum, decay, increment, prior_scores=()):
        return text_rule(
            episode_lengths, start, minimum, maximum, decay, increment, prior_scores, **switches
        )

    with pytest.raises(CheckFailed) as error:
        check_text_rule(wrong)
    message = str(error.value)
    assert case in message, message
    assert hint in message, message


def test_text_rule_rejects_a_wrong_length():
    @exercise("04.1", "the text rule")
    def one_per_episode(
        episode_lengths, start, minimum, maximum, decay, increment, prior_scores=()
    ):
        return [start] * len(episode_lengths)

    with pytest.raises(CheckFailed, match="one ε per step"):
        check_text_rule(one_per_episode)


# ------------------------------------------------------------------------------------------
# Exercise 04.2: the code rule
# ------------------------------------------------------------------------------------------


def code_rule(
    episode_lengths,
    start,
    minimum,
    maximum,
    decay,
    increment=0.1,
    scoring_margin=0.01,
    prior_scores=(),
    *,
    score_gate=True,
    decide="start",
    count_current=True,
    threshold="code",
    clip=False,
    reset_to="minimum",
    average_of="scored",
    fixed_margin=False,
    fixed_factor=False,
    compare=">",
):
    """The reference (defaults) and its typical mistakes (switches)."""
    if fixed_margin:
        scoring_margin = 0.01
    if fixed_factor:
        increment = 0.1
    base = epsilon = start
    scored_total, scored = 0.0, 0
    all_total, all_count = float(sum(prior_scores)), len(prior_scores)
    scoring = base <= minimum + scoring_margin
    epsilons = []
    for length in episode_lengths:
        episode_start_base = base
        for t in range(length):
            if decide == "step":
                scoring = scoring or base <= minimum + scoring_margin
            if score_gate and not scoring:
                epsilon = base
                epsilons.append(epsilon)
                base = max(minimum, base * (1 - decay))
                continue
            i = t + 1 if count_current else t
            total, e = (scored_total, scored) if average_of == "scored" else (all_total, all_count)
            if threshold == "code":
                bar = (total + i) / (e + 2)
                above = i >= bar if compare == ">=" else i > bar
            else:  # the plain average of the completed episodes
                above = e > 0 and i > total / e
            if above and epsilon < maximum:
                epsilon *= 1 + increment
                if clip:
                    epsilon = min(maximum, epsilon)
            epsilons.append(epsilon)
            if not score_gate and not scoring:
                base = max(minimum, base * (1 - decay))
        all_total, all_count = all_total + length, all_count + 1
        if scoring or not score_gate:
            scored_total, scored = scored_total + length, scored + 1
            base = minimum if reset_to == "minimum" else episode_start_base
        epsilon = base
        if decide == "start":
            scoring = scoring or base <= minimum + scoring_margin
    return epsilons


@exercise("04.2", "the code rule")
def code_rule_epsilons(
    episode_lengths,
    start,
    minimum,
    maximum,
    decay,
    increment=0.1,
    scoring_margin=0.01,
    prior_scores=(),
):
    """The notebook's reference solution."""
    base = epsilon = start
    total, scored = 0.0, 0  # steps and number of the completed scored episodes
    scoring = base <= minimum + scoring_margin
    epsilons = []
    for _ in prior_scores:  # before learning: no steps, the base is still `start`
        epsilon = base
    for length in episode_lengths:
        for t in range(length):
            if not scoring:
                epsilon = base
                base = max(minimum, base * (1 - decay))
            else:
                i = t + 1
                if i > (total + i) / (scored + 2) and epsilon < maximum:
                    epsilon *= 1 + increment
            epsilons.append(epsilon)
        if scoring:
            total, scored = total + length, scored + 1
            base = minimum
        epsilon = base
        scoring = scoring or base <= minimum + scoring_margin
    return epsilons


def test_code_rule_reference_passes(capsys):
    check_code_rule(code_rule_epsilons)
    assert "all 9 checks passed" in capsys.readouterr().out


def test_code_rule_switchable_reference_passes(capsys):
    check_code_rule(exercise("04.2", "the code rule")(code_rule))
    assert "all 9 checks passed" in capsys.readouterr().out


def test_code_rule_unfinished_is_not_done():
    @exercise("04.2", "the code rule")
    def unfinished(
        episode_lengths,
        start,
        minimum,
        maximum,
        decay,
        increment=0.1,
        scoring_margin=0.01,
        prior_scores=(),
    ):
        raise NotImplementedError()

    with pytest.raises(ExerciseNotDone, match="04.2"):
        check_code_rule(unfinished)


CODE_MISTAKES = {
    "rising before scoring has begun": (
        dict(score_gate=False, threshold="average", average_of="all"),
        "before scoring",
        "no rise however long",
    ),
    "scoring decided at every step": (
        dict(decide="step"),
        "scoring begins at an episode's START",
        "once per episode",
    ),
    "i = t (the current step not counted)": (
        dict(count_current=False),
        "the code's threshold",
        "counts the current step",
    ),
    "the plain average of the scored episodes": (
        dict(threshold="average"),
        "the code's threshold",
        "not the plain mean",
    ),
    "the average over all episodes": (
        dict(average_of="all"),
        "only scored episodes count",
        "SCORED episodes only",
    ),
    "clipped at the maximum": (dict(clip=True), "may overshoot", "does not clip"),
    "back to the episode's starting base, not the minimum": (
        dict(reset_to="base"),
        "go back to the minimum",
        "not back to the base",
    ),
    "the code's 0.01 instead of scoring_margin": (
        dict(fixed_margin=True),
        "scoring_margin = 0.05",
        "use the argument",
    ),
    "the code's factor 1.1 instead of 1 + increment": (
        dict(fixed_factor=True),
        "increment = 0.5",
        "from the `increment` argument",
    ),
    ">= at the code's threshold": (
        dict(compare=">="),
        "the code's threshold",
        "comparison is strict",
    ),
}


def test_code_rule_catalogue_has_distinct_hints():
    hints = [hint for _, _, hint in CODE_MISTAKES.values()]
    assert len(CODE_MISTAKES) >= 5
    assert len(set(hints)) == len(hints)


@pytest.mark.parametrize("name", list(CODE_MISTAKES))
def test_code_rule_rejects_typical_mistakes(name):
    switches, case, hint = CODE_MISTAKES[name]

    @exercise("04.2", "the code rule")
    def wrong(
        episode_lengths,
        start,
        minimum,
        maximum,
        decay,
        increment=0.1,
        scoring_margin=0.01,
        prior_scores=(),
    ):
        return code_rule(
            episode_lengths,
            start,
            minimum,
            maximum,
            decay,
            increment,
            scoring_margin,
            prior_scores,
            **switches,
        )

    with pytest.raises(CheckFailed) as error:
        check_code_rule(wrong)
    message = str(error.value)
    assert case in message, message
    assert hint in message, message


def test_a_late_difference_shows_the_steps_around_it():
    """A mistake that first shows at step 125 of an episode: the message shows t = 120-130."""

    @exercise("04.1", "the text rule")
    def late(episode_lengths, start, minimum, maximum, decay, increment, prior_scores=()):
        epsilons = text_rule_epsilons(
            episode_lengths, start, minimum, maximum, decay, increment, prior_scores
        )
        if len(epsilons) > 200:
            epsilons[125] += 0.5
        return epsilons

    with pytest.raises(CheckFailed) as error:
        check_text_rule(late)
    message = str(error.value)
    assert "step 125 overall = episode 2 (length 72), its step t = 36" in message, message
    assert "t = 31–41" in message, message


def test_an_error_in_the_learners_code_shows_the_learners_line():
    @exercise("04.1", "the text rule")
    def raises(episode_lengths, start, minimum, maximum, decay, increment, prior_scores=()):
        scores = {}
        return [scores[length] for length in episode_lengths]

    with pytest.raises(CheckFailed) as error:
        check_text_rule(raises)
    message = str(error.value)
    assert "raised KeyError: 5" in message, message
    assert "of `<listcomp>`" in message or "of `raises`" in message, message
    assert "return [scores[length] for length in episode_lengths]" in message, message
