"""The one rule that turns run scores into a verdict: better, worse, no better, or cannot tell.

Every verdict the course prints — in a lesson, the README or a report — comes from
:func:`decide_pairs` (through :func:`planned_verdicts`, :func:`decide_family` or :func:`decide`,
a family of one), and each planned comparison belongs to one family of :data:`FAMILIES`. The rule was fixed before the
seeds that decide it ran (``results/paper/ANALYSIS_PLAN.md``):

1. **The test.** A two-sided permutation test of the difference in mean run scores (variant −
   baseline; independent samples: different seeds, not pairs). It assumes only that, with no
   difference, the labels "variant" and "baseline" could be swapped; its answer does not
   depend on an interval method.
2. **The family.** Comparisons made together (Table 1's six variants against cl1; a task's
   seven memories against uniform) are one family: Holm's step-down correction holds the chance
   of even one false "better" or "worse" in it to ``alpha`` (0.05).
3. **Better / worse.** The Holm-adjusted p-value is below ``alpha``; the sign of the difference
   says which.
4. **No better.** Not "better", and the upper end of the difference's 95 % interval is below
   the stated ``margin``, by *both* the BCa and the percentile bootstrap (the larger upper end
   counts): a non-superiority claim, "no better by more than the margin". Asking for a
   significant loss instead would call a variant that matches the baseline exactly "cannot
   tell" forever.
5. **Cannot tell.** Anything else.

Beside the outcome every :class:`Verdict` carries the support: both intervals, the raw and
adjusted p-values, whether the intervals agree with the test (an interval-only rule that would
have decided otherwise is flagged in :meth:`Verdict.sentence`), and the difference these seeds
could detect with 80 % power.

>>> scores = {"cl1": [236.0, 265.0, 250.0, 241.0, 255.0, 248.0],
...           "norm8": [279.0, 290.0, 300.0, 285.0, 295.0, 288.0],
...           "modE": [240.0, 251.0, 249.0, 262.0, 238.0, 247.0]}
>>> verdicts = decide_family(scores, baseline="cl1", margin=20.0)  # norm8 and modE vs cl1
>>> [(v.variant, v.outcome) for v in verdicts]
[('norm8', 'better'), ('modE', 'no better')]
>>> verdicts[0].family_size
2
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats as _scipy_stats

from .seeding import SeedLike, as_generator
from .stats import Interval, _bootstrap, _check_values, _difference_of_means, difference_ci
from .validation import check_int

__all__ = [
    "ALPHA",
    "OUTCOMES",
    "PERMUTATIONS",
    "POWER",
    "Verdict",
    "FAMILIES",
    "FOLLOW_UP_FAMILY",
    "format_p",
    "Family",
    "FreshCheck",
    "FRESH_SEEDS_FROM",
    "PAPER_FAMILIES",
    "TABLE1_MARGIN",
    "TASK_FAMILIES",
    "Verdicts",
    "decide",
    "decide_family",
    "decide_pairs",
    "detectable_difference",
    "family_summary",
    "fresh_seed_check",
    "holm",
    "permutation_p_value",
    "planned_verdicts",
    "seed_scores_of",
    "verdicts_of_rows",
]

ALPHA = 0.05
"""The family-wise error rate every verdict holds (two-sided)."""

POWER = 0.8
"""The power at which :func:`detectable_difference` states what seeds could detect."""

PERMUTATIONS = 20_000
"""Random relabellings of the permutation test (exact when fewer distinct ones exist)."""

OUTCOMES = ("better", "worse", "no better", "cannot tell")
"""Every outcome :func:`decide_family` can give."""


def permutation_p_value(
    variant, baseline, n_resamples: int = PERMUTATIONS, seed: SeedLike = 0
) -> float:
    """Two-sided permutation p-value of mean(variant) − mean(baseline).

    The runs are pooled and split again at random into groups of the two sizes; the p-value is
    the share of splits whose difference in means is at least as far from 0 as the observed
    one. scipy enumerates every split when there are at most ``n_resamples`` of them (exact),
    and otherwise draws ``n_resamples`` (then the p-value counts the observed split too, so it
    is never 0).

    >>> permutation_p_value([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])
    1.0
    >>> round(permutation_p_value([10.0, 11.0, 12.0, 13.0], [1.0, 2.0, 3.0, 4.0]), 4)  # 2 / 70
    0.0286
    """
    x = _check_values("variant", variant, minimum=2)
    y = _check_values("baseline", baseline, minimum=2)
    n_resamples = check_int("n_resamples", n_resamples, 1)
    result = _scipy_stats.permutation_test(
        (x, y),
        _difference_of_means,
        permutation_type="independent",
        vectorized=True,
        n_resamples=int(n_resamples),
        alternative="two-sided",
        axis=-1,
        rng=as_generator(seed),
    )
    return float(min(1.0, result.pvalue))


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the order given.

    Sort the m p-values ascending; the k-th smallest (k = 0, 1, …) is multiplied by m − k, and
    each adjusted value is at least the one before it (capped at 1). Rejecting every adjusted
    p-value below α holds the chance of any false rejection in the family to α.

    >>> holm([0.01, 0.04, 0.03])
    [0.03, 0.06, 0.06]
    """
    p = np.asarray(p_values, dtype=np.float64)
    if p.ndim != 1 or p.size == 0 or not np.isfinite(p).all() or (p < 0).any() or (p > 1).any():
        raise ValueError(
            f"p_values must be a non-empty list of numbers in [0, 1], got {p_values!r}"
        )
    m = p.size
    order = np.argsort(p, kind="stable")
    adjusted = np.empty(m)
    running = 0.0
    for k, index in enumerate(order):
        running = max(running, min(1.0, (m - k) * p[index]))
        adjusted[index] = running
    return [round(float(a), 12) for a in adjusted]


def detectable_difference(
    std_variant: float,
    n_variant: int,
    std_baseline: float,
    n_baseline: int,
    family_size: int = 1,
    alpha: float = ALPHA,
    power: float = POWER,
) -> float:
    """The difference in means that these seeds would detect with ``power``.

    The normal approximation ``(z_{1 − α'/2} + z_power) · sqrt(s_v² / n_v + s_b² / n_b)`` with
    ``α' = alpha / family_size`` (Holm's first, strictest step). With equal spreads σ and sizes n
    it is the rule ``n = 15.7 σ² / Δ²`` for α = 0.05 and 80 % power that lesson 08 teaches.

    >>> round(detectable_difference(23.6, 10, 23.6, 10), 1)
    29.6
    >>> n = 15.7 * 30.0 ** 2 / 20.0 ** 2  # seeds a config to detect 20 with spread 30
    >>> round(detectable_difference(30.0, n, 30.0, n), 1)
    20.0
    """
    for name, value in (("std_variant", std_variant), ("std_baseline", std_baseline)):
        if not (
            isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value >= 0
        ):
            raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    for name, value in (("n_variant", n_variant), ("n_baseline", n_baseline)):
        if isinstance(value, bool) or not value >= 1:
            raise ValueError(f"{name} must be >= 1, got {value!r}")
    family_size = check_int("family_size", family_size, 1)
    z = _scipy_stats.norm.ppf(1 - alpha / family_size / 2) + _scipy_stats.norm.ppf(power)
    return float(z * math.sqrt(std_variant**2 / n_variant + std_baseline**2 / n_baseline))


def format_p(value: float) -> str:
    """``"p = 0.022"``, or ``"p < 0.001"`` below that (never a bare 0.000).

    >>> format_p(0.0221), format_p(0.0001)
    ('p = 0.022', 'p < 0.001')
    """
    return "p < 0.001" if value < 0.0005 else f"p = {value:.3f}"


@dataclass(frozen=True)
class Verdict:
    """One comparison decided by :func:`decide_family`, with what supports it."""

    variant: str
    """The configuration judged, e.g. ``"norm8"``."""
    baseline: str
    """The configuration it is compared with, e.g. ``"cl1"``."""
    n_variant: int
    """Runs (seeds) of the variant."""
    n_baseline: int
    """Runs (seeds) of the baseline."""
    difference: float
    """mean(variant) − mean(baseline)."""
    ci_bca: Interval
    """95 % BCa bootstrap interval of the difference."""
    ci_percentile: Interval
    """95 % percentile bootstrap interval of the difference."""
    p_value: float
    """Two-sided permutation p-value of the difference (:func:`permutation_p_value`)."""
    p_adjusted: float
    """The p-value after Holm's correction over the family."""
    family_size: int
    """Comparisons in the family the correction is over."""
    margin: float | None
    """The non-superiority margin (score units), or None when "no better" is not asked."""
    detectable: float
    """The difference these seeds detect with 80 % power (:func:`detectable_difference`)."""
    outcome: str
    """One of :data:`OUTCOMES`."""
    alpha: float = ALPHA
    """The family-wise error rate."""

    @property
    def intervals_agree(self) -> bool:
        """True when an interval-only rule ("the 95 % interval excludes 0"), by either method,
        would say what the test says: both exclude 0 on the verdict's side for better/worse,
        neither excludes 0 otherwise."""
        excludes = [low > 0 or high < 0 for low, high in (self.ci_bca, self.ci_percentile)]
        if self.outcome in ("better", "worse"):
            side = 1 if self.outcome == "better" else -1
            return all(
                (low > 0) if side > 0 else (high < 0)
                for low, high in (self.ci_bca, self.ci_percentile)
            )
        return not any(excludes)

    @property
    def upper(self) -> float:
        """The larger upper end of the two intervals (what "no better" is judged by)."""
        return max(self.ci_bca[1], self.ci_percentile[1])

    def label(self) -> str:
        """The outcome in a few words: "better", "no better by more than 20", …"""
        if self.outcome == "no better":
            return f"no better by more than {self.margin:g}"
        return self.outcome

    def sentence(self, digits: int = 1) -> str:
        """The verdict with its test, intervals, correction and power, in one line."""
        spec = f"+.{digits}f"
        fmt = lambda ci: f"[{ci[0]:{spec}}, {ci[1]:{spec}}]"  # noqa: E731
        corrected = (
            f", Holm over {self.family_size}: {format_p(self.p_adjusted)}"
            if self.family_size > 1
            else ""
        )
        text = (
            f"{self.variant} − {self.baseline} = {self.difference:{spec}} "
            f"(BCa {fmt(self.ci_bca)}, percentile {fmt(self.ci_percentile)}; "
            f"{self.n_variant} vs {self.n_baseline} seeds); permutation {format_p(self.p_value)}"
            f"{corrected} → {self.label()}"
        )
        if not self.intervals_agree:
            if self.outcome in ("better", "worse"):
                text += " (an interval includes 0: the test decides, the intervals do not)"
            else:
                text += " (an interval alone would exclude 0: not a verdict by this rule)"
        return text + f"; these seeds detect ±{self.detectable:.{digits}f} with 80 % power"


def decide_pairs(
    run_scores: Mapping[str, Sequence[float] | np.ndarray],
    pairs: Sequence[tuple[str, str]],
    margin: float | None = None,
    alpha: float = ALPHA,
    n_resamples: int = 10_000,
    n_permutations: int = PERMUTATIONS,
    seed: int = 0,
) -> list[Verdict]:
    """Decide a family of comparisons by the course's one rule (the module docstring).

    This is the function every verdict of the course comes from.

    Args:
        run_scores: ``{config: (n,) run scores}``, at least two runs each.
        pairs: the family: ``(variant, baseline)`` pairs, in order, each pair once.
        margin: the non-superiority margin in score units (None: never "no better").
        alpha: the family-wise error rate, in (0, 1).
        n_resamples: bootstrap resamples per interval.
        n_permutations: relabellings per permutation test.
        seed: an int; every test and interval draws from a fresh generator seeded with it, so a
            comparison's numbers do not depend on the others in its family (only its adjusted
            p-value does).

    Returns:
        One :class:`Verdict` per pair, in order.

    Raises:
        ValueError: for a config not in ``run_scores``, an empty family, a pair of a config
            with itself or a repeated pair, fewer than two runs, or a bad margin, alpha or seed.
    """
    if not isinstance(run_scores, Mapping):
        raise ValueError(f"run_scores must be a mapping {{config: run scores}}, got {run_scores!r}")
    pairs = [tuple(pair) for pair in pairs]
    if not pairs:
        raise ValueError("pairs must hold at least one (variant, baseline) pair")
    for pair in pairs:
        if len(pair) != 2 or pair[0] == pair[1] or any(name not in run_scores for name in pair):
            raise ValueError(
                f"pairs must be (variant, baseline) of two different configs of run_scores "
                f"{sorted(run_scores)}, got {pair!r}"
            )
    if len(set(pairs)) != len(pairs):
        raise ValueError(f"pairs must not repeat a comparison, got {pairs}")
    if margin is not None and not (
        isinstance(margin, (int, float)) and not isinstance(margin, bool) and margin > 0
    ):
        raise ValueError(f"margin must be a number > 0 or None, got {margin!r}")
    if not (isinstance(alpha, float) and 0 < alpha < 1):
        raise ValueError(f"alpha must be a float in (0, 1), got {alpha!r}")
    seed = check_int("seed", seed)  # one stream per comparison
    names = {name for pair in pairs for name in pair}
    samples = {
        name: _check_values(f"run_scores[{name!r}]", run_scores[name], minimum=2)
        for name in sorted(names)
    }
    p_values = [permutation_p_value(samples[v], samples[b], n_permutations, seed) for v, b in pairs]
    adjusted = holm(p_values)
    m = len(pairs)
    verdicts = []
    for (name, baseline), p, p_adj in zip(pairs, p_values, adjusted, strict=True):
        x, y = samples[name], samples[baseline]
        bca = difference_ci(x, y, n_resamples=n_resamples, seed=seed)
        percentile = _percentile_difference(x, y, n_resamples, seed)
        difference = float(x.mean() - y.mean())
        upper = max(bca.high, percentile[1])
        if p_adj < alpha:
            outcome = "better" if difference > 0 else "worse"
        elif margin is not None and upper < margin:
            outcome = "no better"
        else:
            outcome = "cannot tell"
        verdicts.append(
            Verdict(
                variant=name,
                baseline=baseline,
                n_variant=int(x.size),
                n_baseline=int(y.size),
                difference=difference,
                ci_bca=(bca.low, bca.high),
                ci_percentile=percentile,
                p_value=p,
                p_adjusted=p_adj,
                family_size=m,
                margin=None if margin is None else float(margin),
                detectable=detectable_difference(
                    float(x.std(ddof=1)), int(x.size), float(y.std(ddof=1)), int(y.size), m, alpha
                ),
                outcome=outcome,
                alpha=alpha,
            )
        )
    return verdicts


def decide_family(
    run_scores: Mapping[str, Sequence[float] | np.ndarray],
    baseline: str,
    variants: Sequence[str] | None = None,
    margin: float | None = None,
    **options,
) -> list[Verdict]:
    """Every variant against one ``baseline``: :func:`decide_pairs` of ``(variant, baseline)``.

    ``variants`` defaults to every other configuration of ``run_scores``, in its order;
    ``options`` are those of :func:`decide_pairs`.
    """
    if not isinstance(run_scores, Mapping) or baseline not in run_scores:
        raise ValueError(f"baseline must be a config of run_scores, got {baseline!r}")
    if variants is None:
        variants = [name for name in run_scores if name != baseline]
    variants = list(variants)
    if not variants:
        raise ValueError("variants must name at least one config besides the baseline")
    for name in variants:
        if name not in run_scores or name == baseline:
            raise ValueError(
                f"variants must be configs of run_scores other than {baseline!r}, got {name!r}"
            )
    return decide_pairs(run_scores, [(name, baseline) for name in variants], margin, **options)


def decide(
    variant,
    baseline,
    margin: float | None = None,
    names: tuple[str, str] = ("variant", "baseline"),
    seed: int = 0,
) -> Verdict:
    """One comparison on its own (a family of one).

    >>> decide([300.0, 310.0, 305.0, 295.0], [200.0, 210.0, 205.0, 195.0]).outcome
    'better'
    """
    return decide_pairs({names[0]: variant, names[1]: baseline}, [names], margin, seed=seed)[0]


def _percentile_difference(x: np.ndarray, y: np.ndarray, n_resamples: int, seed: int) -> Interval:
    """The 95 % percentile bootstrap interval of mean(x) − mean(y)."""
    estimate = _bootstrap((x, y), _difference_of_means, 0.95, n_resamples, seed, "percentile")
    return (estimate.low, estimate.high)


# ----------------------------------------------------------------------------------------------
# The planned families (results/paper/ANALYSIS_PLAN.md), as code
# ----------------------------------------------------------------------------------------------

TABLE1_MARGIN = 20.0
"""The non-superiority margin of every CartPole comparison, in steps of mean episode length:
about 7 % of cl1's mean run score over the first 10 seeds (274.0), and under half the gain the
paper reports for norm8 over its plain DQN (279 − 236 = 43). A variant whose gain is surely
smaller than this is "no better"."""


@dataclass(frozen=True)
class Family:
    """Comparisons decided together: Holm's correction runs over the pairs of one family."""

    name: str
    """What the family asks, e.g. ``"Table 1"``."""
    pairs: tuple[tuple[str, str], ...]
    """``(variant, baseline)`` pairs."""
    margin: float | None = TABLE1_MARGIN
    """The non-superiority margin (None: "no better" is not asked)."""


def _against(baseline: str, variants: Sequence[str]) -> tuple[tuple[str, str], ...]:
    return tuple((variant, baseline) for variant in variants)


_TABLE1_VARIANTS = ("modE", "quant", "rec4", "rec8", "norm4", "norm8")

PAPER_FAMILIES: tuple[Family, ...] = (
    Family("Table 1", _against("cl1", _TABLE1_VARIANTS)),
    # the paper's claim 1, "norm8 is best": the other variants against norm8 (norm8 against cl1
    # is Table 1's comparison: one comparison, one family, one verdict)
    Family("Table 1 against norm8", _against("norm8", _TABLE1_VARIANTS[:-1])),
    Family("the paper code's network", _against("cl1_3x64", ("norm8_3x64",))),
    Family("the text's ε rule and the code's bins", _against("cl1", ("modE_text", "quant_width"))),
    Family("lesson 09: prioritized replay", _against("cl1", ("per",))),
    Family("lesson 09: target networks on cl1", _against("cl1", ("cl1_target", "cl1_double"))),
    Family(
        "lesson 09: target networks on norm8", _against("norm8", ("norm8_target", "norm8_double"))
    ),
)
"""The CartPole families of the analysis plan (lessons 08 and 09, the README, ``report``)."""

TASKS = ("acrobot", "mountaincar", "lunarlander")
_TASK_MEMORIES = ("quant", "norm4", "norm8", "rec4", "rec8", "norm8_std", "per")

FOLLOW_UP_FAMILY = Family(
    "LunarLander's learning-rate follow-up",
    (
        ("lunarlander_per_lr4", "lunarlander_per"),
        ("lunarlander_per_lr4", "lunarlander_uniform_lr4"),
        ("lunarlander_uniform_lr4", "lunarlander_uniform"),
        ("lunarlander_per_lr4", "lunarlander_uniform"),
    ),
    None,
)
"""The follow-up's four questions: did a quarter of the rate help prioritized replay, is it
still worse than uniform at that rate, what the rate does to uniform (the control), and each
memory at its own rate."""

TASK_FAMILIES: tuple[Family, ...] = (
    *(
        Family(task, _against(f"{task}_uniform", [f"{task}_{m}" for m in _TASK_MEMORIES]), None)
        for task in TASKS
    ),
    Family(
        "standardised against raw distances",
        tuple((f"{task}_norm8_std", f"{task}_norm8") for task in TASKS),
        None,
    ),
    FOLLOW_UP_FAMILY,
)
"""Lesson 11's families: each task's seven memories against its uniform memory, norm8 with
standardised distances against norm8 on each task, and the follow-up's four questions."""

FAMILIES: tuple[Family, ...] = PAPER_FAMILIES + TASK_FAMILIES
"""Every planned family. A comparison belongs to one family only (tested), so it has one
verdict wherever it is printed."""

FRESH_SEEDS_FROM = 10
"""Seeds 0–9 of the Table 1 configurations were seen before the plan was written; seeds from
this one on were not. :func:`planned_verdicts` with ``fresh_only=True`` decides on them alone."""


class Verdicts(dict):
    """``{(variant, baseline): Verdict}`` of :func:`planned_verdicts`, with ``families``:
    ``{family name: [Verdict, ...]}`` in the plan's order."""

    def __init__(self, *args, families: dict[str, list[Verdict]] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.families = families or {}

    def of(self, variant: str, baseline: str) -> Verdict | None:
        """The verdict of ``variant`` against ``baseline``, or None if it was not decided."""
        return self.get((variant, baseline))


def planned_verdicts(
    run_scores: Mapping[str, Mapping[int, float] | Sequence[float] | np.ndarray],
    families: Sequence[Family] = FAMILIES,
    fresh_only: bool = False,
    seed: int = 0,
    n_resamples: int = 10_000,
) -> Verdicts:
    """The verdicts of the planned ``families`` over the runs present.

    Pass *every* run loaded, not only those a cell shows: a family's correction runs over its
    members that have runs, so a verdict does not depend on which of them a cell displays.

    Args:
        run_scores: ``{config: run scores}``, each an array or ``{seed: run score}`` (needed
            for ``fresh_only``). A pair is decided when both of its configs have at least two
            runs; a family is corrected over its decided pairs.
        families: the families (default: all of :data:`FAMILIES`).
        fresh_only: decide on the seeds from :data:`FRESH_SEEDS_FROM` on only.
        seed: the seed of every test and interval.
        n_resamples: bootstrap resamples per interval.

    Returns:
        A :class:`Verdicts` mapping.

    Raises:
        ValueError: for ``fresh_only`` without seeds, or bad scores.
    """
    if not isinstance(run_scores, Mapping):
        raise ValueError(f"run_scores must be a mapping {{config: scores}}, got {run_scores!r}")
    kept = {}
    for name, scores in run_scores.items():
        if isinstance(scores, Mapping):
            values = [
                s for k, s in sorted(scores.items()) if not fresh_only or k >= FRESH_SEEDS_FROM
            ]
        elif fresh_only:
            raise ValueError(f"fresh_only needs {{seed: score}} for each config, got {name!r}")
        else:
            values = list(np.asarray(scores, dtype=np.float64))
        if len(values) >= 2:
            kept[name] = values
    decided: dict[str, list[Verdict]] = {}
    index = {}
    for family in families:
        pairs = [pair for pair in family.pairs if pair[0] in kept and pair[1] in kept]
        if pairs:
            decided[family.name] = decide_pairs(
                kept, pairs, family.margin, seed=seed, n_resamples=n_resamples
            )
            index.update({(v.variant, v.baseline): v for v in decided[family.name]})
    return Verdicts(index, families=decided)


@dataclass(frozen=True)
class FreshCheck:
    """One Table 1 comparison decided on the fresh seeds alone, beside its all-seeds verdict."""

    fresh: Verdict
    full: Verdict | None

    @property
    def depends_on_seen_seeds(self) -> bool:
        """True when the two verdicts differ: the plan then reports the comparison as resting
        on the seeds it had seen (0 to ``FRESH_SEEDS_FROM - 1``), not as a finding."""
        return self.full is not None and self.full.outcome != self.fresh.outcome


def fresh_seed_check(
    run_scores: Mapping[str, Mapping[int, float]],
    decided: Verdicts,
    seed: int = 0,
    n_resamples: int = 10_000,
) -> list[FreshCheck]:
    """The analysis plan's check of its interim look: Table 1's family decided on the seeds
    from :data:`FRESH_SEEDS_FROM` on, each beside its verdict in ``decided`` (all seeds).

    Configurations with fewer than two fresh seeds are left out; ``[]`` when no pair of
    Table 1 has them (e.g. the quick grid's few seeds).

    >>> scores = {"cl1": {k: 200.0 + k % 5 for k in range(14)},
    ...           "norm4": {k: (260.0 if k < 10 else 200.0) + k % 5 for k in range(14)}}
    >>> decided = planned_verdicts(scores, families=PAPER_FAMILIES[:1], n_resamples=200)
    >>> [(c.full.outcome, c.fresh.outcome, c.depends_on_seen_seeds)
    ...  for c in fresh_seed_check(scores, decided, n_resamples=200)]
    [('better', 'no better', True)]
    """
    fresh_scores = {
        name: by_seed
        for name, by_seed in run_scores.items()
        if sum(k >= FRESH_SEEDS_FROM for k in by_seed) >= 2
    }
    fresh = planned_verdicts(
        fresh_scores,
        families=PAPER_FAMILIES[:1],
        fresh_only=True,
        seed=seed,
        n_resamples=n_resamples,
    )
    return [
        FreshCheck(verdict, decided.of(verdict.variant, verdict.baseline))
        for verdict in fresh.families.get("Table 1", [])
    ]


def seed_scores_of(results) -> dict[str, dict[int, float]]:
    """``{config: {seed: run score}}`` of a :class:`dqn_lessons.experiments.Results`."""
    return {name: {run.seed: run.score for run in runs} for name, runs in results.items()}


def verdicts_of_rows(rows) -> Verdicts:
    """The verdicts of every comparison in rows of :func:`dqn_lessons.stats.summarise`.

    Planned comparisons are decided in their families (over the rows' configs: give it every
    config's row, as :func:`planned_verdicts` says); the rows' other comparisons with their
    baseline form one more family, ``"unplanned"``, without a margin.

    >>> from dqn_lessons.stats import summarise
    >>> rows = summarise({"cl1": [230.0, 240.0, 250.0, 245.0],
    ...                   "rec4": [180.0, 190.0, 185.0, 175.0]}, n_resamples=500)
    >>> verdicts_of_rows(rows).of("rec4", "cl1").outcome
    'worse'
    """
    rows = list(rows)
    scores = {row.config: list(row.scores) for row in rows}
    decided = planned_verdicts(scores)
    rest = [
        (row.config, row.baseline)
        for row in rows
        if row.baseline is not None
        and row.config != row.baseline
        and (row.config, row.baseline) not in decided
        and row.n >= 2
        and len(scores.get(row.baseline, ())) >= 2
    ]
    if rest:
        family = decide_pairs(scores, rest)
        decided.families["unplanned"] = family
        decided.update({(v.variant, v.baseline): v for v in family})
    return decided


def family_summary(verdicts: Sequence[Verdict]) -> str:
    """One line: which variants of a family got which outcome, in :data:`OUTCOMES` order.

    >>> v = decide_family({"cl1": [1.0, 2.0, 3.0, 4.0], "a": [9.0, 10.0, 11.0, 12.0]}, "cl1")
    >>> family_summary(v)
    'better: a'
    """
    # against one baseline a variant's name says it all; where the baselines differ within a
    # family, every comparison is named by both of its configs
    one_baseline = len({v.baseline for v in verdicts}) == 1
    parts = []
    for outcome in OUTCOMES:
        names = [
            v.variant if one_baseline else f"{v.variant} vs {v.baseline}"
            for v in verdicts
            if v.outcome == outcome
        ]
        if names:
            parts.append(f"{outcome}: {', '.join(names)}")
    return "; ".join(parts)
