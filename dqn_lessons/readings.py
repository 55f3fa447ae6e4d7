"""What the verdicts say, in words: the paper's claims and the learning-rate follow-up.

The statistics decide (:mod:`dqn_lessons.verdicts`: one rule for every comparison); this
module turns a :class:`~dqn_lessons.verdicts.Verdicts` into the sentences the lessons and the
reports print, so no prose hard-codes a verdict:

- :func:`paper_claims` / :func:`format_claims`: the paper's four claims (lesson 08), each
  :data:`HOLDS`, :data:`DOES_NOT_HOLD`, :data:`CANNOT_TELL` or :data:`NOT_TESTED`;
- :func:`step_size_reading`: what lesson 10's learning-rate follow-up (:data:`FOLLOW_UP`) says,
  and :func:`fresh_follow_up_reading`: what its test on fresh seeds says.

The figures' modules re-export them under their old homes (``plots.reproduction``,
``plots.lesson10``).

>>> from dqn_lessons.verdicts import planned_verdicts
>>> verdicts = planned_verdicts({"cl1": [230.0, 240.0, 250.0, 245.0],
...                              "rec4": [180.0, 190.0, 185.0, 175.0]})
>>> claim = paper_claims(verdicts)[1]
>>> claim.number, claim.verdict
(2, 'holds')
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from .verdicts import Verdict, Verdicts, format_p

__all__ = [
    "CANNOT_TELL",
    "DOES_NOT_HOLD",
    "FOLLOW_UP",
    "HOLDS",
    "NOT_TESTED",
    "Claim",
    "format_claims",
    "fresh_follow_up_reading",
    "fresh_source",
    "paper_claims",
    "step_size_reading",
]

HOLDS = "holds"
"""Verdict: the seeds support the claim (every interval on the claim's side)."""
DOES_NOT_HOLD = "does not hold"
"""Verdict: the seeds contradict the claim (an interval clearly on the other side)."""
CANNOT_TELL = "cannot tell"
"""Verdict: an interval includes "no difference" (0, or 0.5 for the probability)."""
NOT_TESTED = "not tested"
"""Verdict: the results hold no runs of a configuration the claim is about."""


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims and what the seeds say about it.

    Attributes:
        number: 1–4, in the order of lesson 08.
        statement: the claim, e.g. ``"rec4 is below cl1"``.
        verdict: :data:`HOLDS`, :data:`DOES_NOT_HOLD`, :data:`CANNOT_TELL` or :data:`NOT_TESTED`.
        evidence: the numbers behind the verdict, one comparison per line.
        comparisons: the :class:`~dqn_lessons.verdicts.Verdict` objects it was made from.
    """

    number: int
    statement: str
    verdict: str
    evidence: str
    comparisons: tuple[Verdict, ...]

    def __str__(self) -> str:
        return f"({self.number}) {self.statement}: {self.verdict.upper()}\n{self.evidence}"


# Per claim: its comparisons (variant, baseline), the outcomes that support each, and those
# that contradict it. A "better" claim is contradicted by "no better" too: the seeds then rule
# out a gain as large as the margin.
_CLAIMS = (
    (
        1,
        "norm8 has the best average score",
        [(("norm8", "cl1"), {"better"}, {"worse", "no better"})]
        + [
            ((other, "norm8"), {"worse"}, {"better"})
            for other in ("modE", "quant", "rec4", "rec8", "norm4")
        ],
    ),
    (2, "rec4 is below cl1", [(("rec4", "cl1"), {"worse"}, {"better"})]),
    (
        3,
        "rec8, norm4 and norm8 beat cl1",
        [
            ((name, "cl1"), {"better"}, {"worse", "no better"})
            for name in ("rec8", "norm4", "norm8")
        ],
    ),
    (
        4,
        "modE and quant are no better than cl1",
        [((name, "cl1"), {"no better", "worse"}, {"better"}) for name in ("modE", "quant")],
    ),
)


def _reason(verdict: Verdict, supports: set[str], against: set[str]) -> str:
    if verdict.outcome in supports:
        return "supports the claim"
    if verdict.outcome in against:
        return "contradicts the claim"
    return "neither supports nor contradicts it"


def paper_claims(verdicts: Verdicts) -> list[Claim]:
    """The paper's four claims, each judged from the planned verdicts.

    1. norm8 has the best average score (norm8 better than cl1, every other Table 1 variant
       worse than norm8);
    2. rec4 is below cl1;
    3. rec8, norm4 and norm8 beat cl1;
    4. modE and quant are no better than cl1 (non-superiority: "no better" or "worse" backs it,
       "better" contradicts it).

    Every comparison's verdict comes from :func:`dqn_lessons.verdicts.planned_verdicts` (the
    one rule). A claim *holds* when every one of its comparisons supports it, *does not hold*
    when one contradicts it, and otherwise the seeds *cannot tell*; a claim with none of its
    comparisons decided is *not tested*, and one missing some can at best be "cannot tell".

    Args:
        verdicts: :func:`~dqn_lessons.verdicts.planned_verdicts` over every run loaded.

    Returns:
        Four :class:`Claim` objects, in the order above.

    Raises:
        ValueError: if ``verdicts`` is not a :class:`~dqn_lessons.verdicts.Verdicts`.

    >>> from dqn_lessons.verdicts import planned_verdicts
    >>> claims = paper_claims(planned_verdicts({"cl1": [230.0, 240.0, 250.0, 245.0],
    ...                                         "rec4": [180.0, 190.0, 185.0, 175.0]}))
    >>> [(claim.number, claim.verdict) for claim in claims]
    [(1, 'not tested'), (2, 'holds'), (3, 'not tested'), (4, 'not tested')]
    """
    if not isinstance(verdicts, Verdicts):
        raise ValueError(
            "verdicts must be dqn_lessons.verdicts.planned_verdicts(...) over the runs, "
            f"got {type(verdicts).__name__}"
        )
    claims = []
    for number, statement, comparisons in _CLAIMS:
        found, lines, missing = [], [], []
        support = against = 0
        for pair, supports, contradicts in comparisons:
            verdict = verdicts.of(*pair)
            if verdict is None:
                missing.append(f"{pair[0]} against {pair[1]}")
                continue
            found.append(verdict)
            support += verdict.outcome in supports
            against += verdict.outcome in contradicts
            lines.append(f"   - {verdict.sentence()}: {_reason(verdict, supports, contradicts)}")
        if missing:
            lines.append(f"   - not decided (no runs): {', '.join(missing)}")
        if not found:
            outcome = NOT_TESTED
        elif against:
            outcome = DOES_NOT_HOLD
        elif support == len(comparisons):
            outcome = HOLDS
        else:
            outcome = CANNOT_TELL
        claims.append(Claim(number, statement, outcome, "\n".join(lines), tuple(found)))
    return claims


def format_claims(claims: Sequence[Claim]) -> str:
    """The claims as Markdown: a bold verdict per claim, its numbers indented below.

    >>> from dqn_lessons.verdicts import planned_verdicts
    >>> verdicts = planned_verdicts({"cl1": [230.0, 240.0, 250.0], "rec4": [235.0, 245.0, 240.0]})
    >>> print(format_claims(paper_claims(verdicts)).splitlines()[0])
    1. norm8 has the best average score — **not tested**
    """
    claims = list(claims)
    if not claims or not all(isinstance(c, Claim) for c in claims):
        raise ValueError("claims must be a non-empty list of Claim (paper_claims)")
    return "\n".join(
        f"{c.number}. {c.statement} — **{c.verdict}**" + (f"\n{c.evidence}" if c.evidence else "")
        for c in claims
    )


# ---- lesson 10's learning-rate follow-up

FOLLOW_UP = {
    "rescue": ("lunarlander_per_lr4", "lunarlander_per"),
    "residual": ("lunarlander_per_lr4", "lunarlander_uniform_lr4"),
    "control": ("lunarlander_uniform_lr4", "lunarlander_uniform"),
    "fair": ("lunarlander_per_lr4", "lunarlander_uniform"),
}
"""The learning-rate follow-up's four questions: the pairs of its planned family."""


def step_size_reading(
    verdicts: Verdicts, fresh: Verdicts | None = None, fresh_source: str | None = None
) -> str:
    """What the learning-rate follow-up says, as a paragraph (Markdown) built from its verdicts.

    The four comparisons of the follow-up's planned family (:data:`FOLLOW_UP`), decided by the
    course's one rule with Holm over the four: prioritized replay at a quarter of the rate
    against itself at the Zoo's rate (did the smaller step help?), against the uniform memory at
    the same quarter rate (is prioritisation itself still worse?), that uniform memory against
    the grid's (the control: what the smaller step does anyway), and prioritized replay at its
    rate against uniform replay at the Zoo's (each memory at the step suited to it).

    Args:
        verdicts: :func:`~dqn_lessons.verdicts.planned_verdicts` over runs holding the four
            configs (two runs or more each).
        fresh: the same four decided on fresh seeds, run after the follow-up to test it
            (``results/slow_per_fresh``); their sentence (:func:`fresh_follow_up_reading`)
            then takes the place of the one that says fresh seeds would test it.
        fresh_source: what ``fresh`` was decided on, in words (:func:`fresh_source`);
            required with ``fresh``.

    Raises:
        ValueError: if one of the four comparisons was not decided (in ``verdicts`` or
            ``fresh``), or only one of ``fresh`` and ``fresh_source`` is given.
    """
    decided = _follow_up_verdicts(verdicts, "verdicts")
    if (fresh is None) != (fresh_source is None):
        raise ValueError("fresh and fresh_source must be given together")
    side = {
        key: {"better": "gain", "worse": "loss"}.get(v.outcome, "cannot tell")
        for key, v in decided.items()
    }

    def interval(key: str) -> str:
        v = decided[key]
        return (
            f"{v.difference:+.1f} [{v.ci_bca[0]:+.1f}, {v.ci_bca[1]:+.1f}] "
            f"(Holm-adjusted {format_p(v.p_adjusted)})"
        )

    verb = {"gain": "**raised**", "loss": "**lowered**", "cannot tell": "changed"}
    text = (
        f"A quarter of the learning rate {verb[side['rescue']]} prioritized replay's mean score "
        f"by {interval('rescue')}"
    )
    text += "." if side["rescue"] != "cannot tell" else ": the seeds cannot tell."
    text += {
        "gain": " At that same rate prioritized replay scores **higher** than uniform replay, ",
        "loss": " At that same rate prioritized replay is **still worse** than uniform replay, ",
        "cannot tell": " At that same rate the seeds **cannot tell** prioritized and uniform "
        "replay apart, ",
    }[side["residual"]]
    text += f"{interval('residual')}; and the smaller rate itself {verb[side['control']]} the "
    text += f"uniform memory's mean by {interval('control')} (the control)."
    if side["rescue"] == "gain" and side["residual"] != "loss":
        text += (
            " On these seeds, then, prioritized replay's loss is no longer seen at the smaller "
            "step: what one "
            "alternative rate, chosen after the grid's result and run on the grid's seeds, can "
            "support is that the loss is consistent with a step too large for prioritized "
            "replay — not that the step is its only cause. "
        )
        if fresh is None:
            text += "Fresh seeds (`--first-seed 10`) would test it. "
        text += {
            "gain": "Each memory at the step suited to it — prioritized replay at a quarter of "
            "the rate, uniform replay at the Zoo's — prioritized replay scores higher: ",
            "cannot tell": "Each memory at the step suited to it — prioritized replay at a "
            "quarter of the rate, uniform replay at the Zoo's — the seeds cannot tell them "
            "apart: ",
            "loss": "Each memory at the step suited to it — prioritized replay at a quarter of "
            "the rate, uniform replay at the Zoo's — uniform replay is still better: ",
        }[side["fair"]]
        text += f"{interval('fair')}."
    elif side["rescue"] == "gain":
        text += (
            " The smaller step helps but does not close the gap: on these seeds the step size "
            "explains part of prioritized replay's loss, not all of it."
        )
    elif side["residual"] == "loss":
        text += (
            " The step size does not explain prioritized replay's loss: at a quarter of the "
            "rate it is still worse than uniform replay."
        )
    else:
        text += (
            " Neither comparison is decisive: these seeds cannot tell how much of prioritized "
            "replay's loss is its step size."
        )
    if fresh is not None:  # the test comes last: every sentence before it is on the seen seeds
        text += " " + fresh_follow_up_reading(fresh, fresh_source, verdicts)
    return text


def _follow_up_verdicts(verdicts: Verdicts, name: str) -> dict[str, Verdict]:
    """The four comparisons of :data:`FOLLOW_UP` in ``verdicts``, by their keys."""
    decided = {key: verdicts.of(*pair) for key, pair in FOLLOW_UP.items()}
    missing = [FOLLOW_UP[key] for key, verdict in decided.items() if verdict is None]
    if missing:
        raise ValueError(f"{name} must hold the follow-up's comparisons, missing {missing}")
    return decided


def fresh_source(seeds: str) -> str:
    """The words for the shipped test of the follow-up (``results/slow_per_fresh``, its
    PLAN.md) on ``seeds`` (``"seeds 10–19"``), as :func:`fresh_follow_up_reading` takes them.

    >>> fresh_source("seeds 10–19")
    'fresh seeds 10–19, run for this test with all four configs under a plan committed before they ran (`results/slow_per_fresh`)'
    """
    return (
        f"fresh {seeds}, run for this test with all four configs under a plan committed before "
        "they ran (`results/slow_per_fresh`)"
    )


def fresh_follow_up_reading(fresh: Verdicts, source: str, seen: Verdicts) -> str:
    """The follow-up's test on fresh seeds, in words: is the smaller rate's gain for
    prioritized replay seen again, and what the other three comparisons say there.

    Args:
        fresh: :func:`~dqn_lessons.verdicts.planned_verdicts` over the four configs on seeds
            that neither the grid nor the follow-up had used (results/slow_per_fresh/PLAN.md).
        source: what those runs are, in words: :func:`fresh_source` for the shipped ones.
        seen: the same four on the seen seeds (what :func:`step_size_reading` read): the
            sentence speaks of "the gain" only where those seeds found one.

    Raises:
        ValueError: if one of the four comparisons was not decided (in ``fresh`` or ``seen``).
    """
    decided = _follow_up_verdicts(fresh, "fresh")
    seen_gain = _follow_up_verdicts(seen, "seen")["rescue"].outcome == "better"

    def said(key: str) -> str:
        v = decided[key]
        return (
            f"{v.difference:+.1f} [{v.ci_bca[0]:+.1f}, {v.ci_bca[1]:+.1f}] "
            f"(Holm-adjusted {format_p(v.p_adjusted)}), {v.outcome}"
        )

    rescue = decided["rescue"]
    text = (
        f"On {source}, prioritized replay at a quarter of the rate against the Zoo's: "
        f"{said('rescue')}. "
    )
    power = f"these detect only ±{rescue.detectable:.1f} with 80 % power"
    if seen_gain:
        text += {
            "better": "The gain is **seen again**, on seeds that played no part in choosing "
            "the rate.",
            "worse": "There the smaller rate **lowered** its score: the gain rests on the seen "
            "seeds.",
            "cannot tell": "The fresh seeds **do not confirm** the gain, so it rests on the seen "
            f"seeds ({power}).",
        }[rescue.outcome]
    else:  # the seen seeds found no gain: there is none to confirm
        text += {
            "better": "There the smaller rate **raised** its score, which the seen seeds had "
            "not shown.",
            "worse": "There the smaller rate **lowered** its score.",
            "cannot tell": f"The fresh seeds **cannot tell** the two rates apart ({power}).",
        }[rescue.outcome]
    text += (
        f" There, prioritized against uniform replay at the smaller rate: {said('residual')}; "
        f"the control, uniform replay at the smaller rate against the Zoo's: {said('control')}; "
        f"each memory at its own step: {said('fair')}."
    )
    return text
