"""The one rule that turns run scores into a verdict: better, worse, no better, or cannot tell.

Every verdict the course prints — in a lesson, the README or a report — comes from
:func:`decide_family` (or :func:`decide`, a family of one). The rule was fixed before the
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
>>> verdicts = decide_family(scores, baseline="cl1", margin=20.0)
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

__all__ = [
    "ALPHA",
    "OUTCOMES",
    "PERMUTATIONS",
    "POWER",
    "Verdict",
    "decide",
    "decide_family",
    "detectable_difference",
    "holm",
    "permutation_p_value",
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
    if isinstance(n_resamples, bool) or not isinstance(n_resamples, (int, np.integer)):
        raise ValueError(f"n_resamples must be an int >= 1, got {n_resamples!r}")
    if n_resamples < 1:
        raise ValueError(f"n_resamples must be an int >= 1, got {n_resamples}")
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
    if isinstance(family_size, bool) or not isinstance(family_size, int) or family_size < 1:
        raise ValueError(f"family_size must be an int >= 1, got {family_size!r}")
    z = _scipy_stats.norm.ppf(1 - alpha / family_size / 2) + _scipy_stats.norm.ppf(power)
    return float(z * math.sqrt(std_variant**2 / n_variant + std_baseline**2 / n_baseline))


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
            f", Holm over {self.family_size}: {self.p_adjusted:.3f}" if self.family_size > 1 else ""
        )
        text = (
            f"{self.variant} − {self.baseline} = {self.difference:{spec}} "
            f"(BCa {fmt(self.ci_bca)}, percentile {fmt(self.ci_percentile)}; "
            f"{self.n_variant} vs {self.n_baseline} seeds); permutation p = {self.p_value:.3f}"
            f"{corrected} → {self.label()}"
        )
        if not self.intervals_agree:
            if self.outcome in ("better", "worse"):
                text += " (an interval includes 0: the test decides, the intervals do not)"
            else:
                text += " (an interval alone would exclude 0: not a verdict by this rule)"
        return text + f"; these seeds detect ±{self.detectable:.{digits}f} with 80 % power"


def decide_family(
    run_scores: Mapping[str, Sequence[float] | np.ndarray],
    baseline: str,
    variants: Sequence[str] | None = None,
    margin: float | None = None,
    alpha: float = ALPHA,
    n_resamples: int = 10_000,
    n_permutations: int = PERMUTATIONS,
    seed: int = 0,
) -> list[Verdict]:
    """Decide every variant of a family against ``baseline`` by the course's one rule.

    Args:
        run_scores: ``{config: (n,) run scores}``, at least two runs each.
        baseline: the configuration every variant is compared with.
        variants: the family, in order (default: every other configuration of
            ``run_scores``, in its order).
        margin: the non-superiority margin in score units (None: never "no better").
        alpha: the family-wise error rate, in (0, 1).
        n_resamples: bootstrap resamples per interval.
        n_permutations: relabellings per permutation test.
        seed: an int; every test and interval draws from a fresh generator seeded with it, so a
            comparison's numbers do not depend on the others in its family (only its adjusted
            p-value does).

    Returns:
        One :class:`Verdict` per variant, in order.

    Raises:
        ValueError: for a baseline or variant not in ``run_scores``, an empty family, a
            variant equal to the baseline, fewer than two runs, or a bad margin or alpha.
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
    if margin is not None and not (
        isinstance(margin, (int, float)) and not isinstance(margin, bool) and margin > 0
    ):
        raise ValueError(f"margin must be a number > 0 or None, got {margin!r}")
    if not (isinstance(alpha, float) and 0 < alpha < 1):
        raise ValueError(f"alpha must be a float in (0, 1), got {alpha!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be an int (one stream per comparison), got {seed!r}")
    y = _check_values(f"run_scores[{baseline!r}]", run_scores[baseline], minimum=2)
    samples = {
        name: _check_values(f"run_scores[{name!r}]", run_scores[name], minimum=2)
        for name in variants
    }
    p_values = [permutation_p_value(x, y, n_permutations, seed) for x in samples.values()]
    adjusted = holm(p_values)
    m = len(variants)
    verdicts = []
    for (name, x), p, p_adj in zip(samples.items(), p_values, adjusted, strict=True):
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


def decide(
    variant,
    baseline,
    margin: float | None = None,
    names: tuple[str, str] = ("variant", "baseline"),
    seed: int = 0,
) -> Verdict:
    """One comparison on its own (a family of one): :func:`decide_family` with two samples.

    >>> decide([300.0, 310.0, 305.0, 295.0], [200.0, 210.0, 205.0, 195.0]).outcome
    'better'
    """
    return decide_family(
        {names[0]: variant, names[1]: baseline}, baseline=names[1], margin=margin, seed=seed
    )[0]


def _percentile_difference(x: np.ndarray, y: np.ndarray, n_resamples: int, seed: int) -> Interval:
    """The 95 % percentile bootstrap interval of mean(x) − mean(y)."""
    estimate = _bootstrap((x, y), _difference_of_means, 0.95, n_resamples, seed, "percentile")
    return (estimate.low, estimate.high)


# ----------------------------------------------------------------------------------------------
# The analysis plan of the paper's comparison (results/paper/ANALYSIS_PLAN.md), as code
# ----------------------------------------------------------------------------------------------

TABLE1_MARGIN = 20.0
"""The non-superiority margin of every CartPole comparison, in steps of mean episode length:
about 7 % of cl1's mean run score over the first 10 seeds (274.0), and under half the gain the
paper reports for norm8 over its plain DQN (279 − 236 = 43). A variant whose gain is surely
smaller than this is "no better"."""

PAPER_FAMILIES: dict[str, tuple[str, tuple[str, ...]]] = {
    "Table 1": ("cl1", ("modE", "quant", "rec4", "rec8", "norm4", "norm8")),
    "the paper code's network": ("cl1_3x64", ("norm8_3x64",)),
    "the text's ε rule and the code's bins": ("cl1", ("modE_text", "quant_width")),
    "lesson 09 against cl1": ("cl1", ("per", "cl1_target", "cl1_double")),
    "lesson 09 against norm8": ("norm8", ("norm8_target", "norm8_double")),
}
"""Each family: its baseline and its variants. Holm's correction runs within a family."""

FRESH_SEEDS_FROM = 10
"""Seeds 0–9 of the Table 1 configurations were seen before this plan was written; seeds from
this one on were not. :func:`paper_verdicts` with ``fresh_only=True`` decides on them alone."""


def paper_verdicts(
    seed_scores: Mapping[str, Mapping[int, float]],
    fresh_only: bool = False,
    margin: float = TABLE1_MARGIN,
) -> dict[str, list[Verdict]]:
    """The verdicts of :data:`PAPER_FAMILIES` over the runs present.

    Args:
        seed_scores: ``{config: {seed: run score}}`` (:func:`seed_scores_of` makes it from a
            results folder). A family is decided over the configs that have at least two runs;
            a variant with fewer is left out of it (and of its correction).
        fresh_only: decide on the seeds from :data:`FRESH_SEEDS_FROM` on only (the
            confirmation of the plan).
        margin: the non-superiority margin.

    Returns:
        ``{family name: [Verdict, ...]}``, families with a baseline and at least one variant.
    """
    if not isinstance(seed_scores, Mapping):
        raise ValueError(
            f"seed_scores must be a mapping {{config: {{seed: score}}}}, got {seed_scores!r}"
        )
    kept = {
        name: [
            score
            for seed, score in sorted(by_seed.items())
            if not fresh_only or seed >= FRESH_SEEDS_FROM
        ]
        for name, by_seed in seed_scores.items()
    }
    kept = {name: scores for name, scores in kept.items() if len(scores) >= 2}
    decided = {}
    for family, (baseline, variants) in PAPER_FAMILIES.items():
        present = [name for name in variants if name in kept]
        if baseline in kept and present:
            decided[family] = decide_family(kept, baseline, present, margin=margin)
    return decided


def seed_scores_of(results) -> dict[str, dict[int, float]]:
    """``{config: {seed: run score}}`` of a :class:`dqn_lessons.experiments.Results`."""
    return {name: {run.seed: run.score for run in runs} for name, runs in results.items()}
