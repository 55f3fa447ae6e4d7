"""The one verdict rule (dqn_lessons/verdicts.py)."""

from pathlib import Path

import numpy as np
import pytest
from scipy import stats as scipy_stats

from dqn_lessons.experiments import load_results
from dqn_lessons.verdicts import (
    FAMILIES,
    FRESH_SEEDS_FROM,
    OUTCOMES,
    Family,
    decide,
    decide_family,
    detectable_difference,
    family_summary,
    holm,
    permutation_p_value,
    planned_verdicts,
    seed_scores_of,
)

ROOT = Path(__file__).resolve().parents[1]


def test_holm_matches_the_step_down_definition():
    assert holm([0.01, 0.04, 0.03]) == [0.03, 0.06, 0.06]
    assert holm([0.5]) == [0.5]
    assert holm([0.2, 0.9]) == [0.4, 0.9]  # monotone, capped at 1
    assert holm([0.6, 0.7, 0.8]) == [1.0, 1.0, 1.0]


@pytest.mark.parametrize("bad", [[], [1.2], [-0.1], [float("nan")]])
def test_holm_rejects_what_is_not_a_list_of_p_values(bad):
    with pytest.raises(ValueError, match="p_values"):
        holm(bad)


def test_permutation_p_value_is_exact_for_small_samples():
    # 4 vs 4 fully separated: only the observed split and its mirror are as extreme: 2 of 70.
    assert permutation_p_value([10, 11, 12, 13], [1, 2, 3, 4]) == pytest.approx(2 / 70)
    assert permutation_p_value([1, 2, 3], [1, 2, 3]) == 1.0


def test_permutation_p_value_agrees_with_a_t_test_on_normal_data():
    rng = np.random.default_rng(3)
    x, y = rng.normal(10.0, 2.0, 30), rng.normal(9.0, 2.0, 30)
    t = scipy_stats.ttest_ind(x, y).pvalue
    assert permutation_p_value(x, y) == pytest.approx(t, abs=0.02)


def test_permutation_p_value_is_seeded():
    rng = np.random.default_rng(0)
    x, y = rng.normal(0, 1, 25), rng.normal(0.3, 1, 25)
    assert permutation_p_value(x, y, seed=4) == permutation_p_value(x, y, seed=4)


def test_detectable_difference_is_the_lessons_rule():
    # n = 15.7 σ² / Δ² at α = 0.05 and 80 % power
    sigma, delta = 40.0, 25.0
    n = 15.7 * sigma**2 / delta**2
    assert detectable_difference(sigma, n, sigma, n) == pytest.approx(delta, rel=0.01)
    # a family asks for more: Holm's first step is α / m
    assert detectable_difference(sigma, 10, sigma, 10, family_size=6) > detectable_difference(
        sigma, 10, sigma, 10
    )


SEPARATED = {
    "base": [100.0, 102.0, 98.0, 101.0, 99.0, 100.0, 103.0, 97.0],
    "up": [150.0, 152.0, 148.0, 151.0, 149.0, 150.0, 153.0, 147.0],
    "down": [50.0, 52.0, 48.0, 51.0, 49.0, 50.0, 53.0, 47.0],
    "same": [100.5, 101.5, 98.5, 100.0, 99.5, 100.0, 102.0, 98.0],
    "wide": [0.0, 200.0, 50.0, 150.0, 100.0, 20.0, 180.0, 100.0],
}


def test_decide_family_gives_each_outcome_where_it_belongs():
    verdicts = decide_family(SEPARATED, "base", ["up", "down", "same", "wide"], margin=10.0)
    outcomes = {v.variant: v.outcome for v in verdicts}
    assert outcomes == {"up": "better", "down": "worse", "same": "no better", "wide": "cannot tell"}
    assert all(v.family_size == 4 and v.outcome in OUTCOMES for v in verdicts)
    assert all(v.p_adjusted >= v.p_value for v in verdicts)


def test_without_a_margin_nothing_is_no_better():
    verdict = decide(SEPARATED["same"], SEPARATED["base"])
    assert verdict.outcome == "cannot tell"
    assert "no better" not in verdict.sentence()


def test_the_correction_can_turn_better_into_cannot_tell():
    rng = np.random.default_rng(11)
    base = rng.normal(0.0, 1.0, 12)
    variant = base + 0.9 + rng.normal(0.0, 0.3, 12)  # p ≈ 0.03 alone
    alone = decide(variant, base)
    many = decide_family(
        {"base": base, "v": variant, **{f"n{i}": rng.normal(0.0, 1.0, 12) for i in range(5)}},
        "base",
        margin=None,
    )
    assert alone.p_value < 0.05 and alone.outcome == "better"
    assert many[0].variant == "v" and many[0].p_adjusted > alone.p_value


def test_verdict_does_not_depend_on_the_interval_method_and_says_when_they_disagree():
    # The shipped norm4 and cl1 seeds 0-9: the percentile interval excludes 0, BCa does not; the
    # test decides, and the sentence says that an interval alone would have decided otherwise.
    results = load_results(ROOT / "results" / "paper")
    first_ten = {
        name: {seed: score for seed, score in by_seed.items() if seed < 10}
        for name, by_seed in seed_scores_of(results).items()
        if name in ("cl1", "norm4")
    }
    verdict = decide(list(first_ten["norm4"].values()), list(first_ten["cl1"].values()), 20.0)
    assert verdict.ci_percentile[0] > 0 > verdict.ci_bca[0]
    assert verdict.outcome == "cannot tell" and not verdict.intervals_agree
    assert "an interval alone would exclude 0" in verdict.sentence()


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"baseline": "nope"}, "baseline"),
        ({"baseline": "base", "variants": []}, "variants"),
        ({"baseline": "base", "variants": ["base"]}, "variants"),
        ({"baseline": "base", "margin": -1.0}, "margin"),
        ({"baseline": "base", "alpha": 1.5}, "alpha"),
        ({"baseline": "base", "seed": None}, "seed"),
    ],
)
def test_decide_family_names_the_bad_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        decide_family(SEPARATED, **kwargs)


def test_planned_verdicts_decides_the_planned_families_and_can_keep_only_fresh_seeds():
    rng = np.random.default_rng(0)
    seed_scores = {
        name: {seed: float(rng.normal(270, 30)) for seed in range(14)}
        for name in ("cl1", "modE", "norm8", "norm8_target", "unplanned")
    }
    decided = planned_verdicts(seed_scores)
    assert list(decided.families) == [
        "Table 1",
        "Table 1 against norm8",
        "lesson 09: target networks on norm8",
    ]
    assert [v.variant for v in decided.families["Table 1"]] == ["modE", "norm8"]
    assert decided.of("modE", "cl1").n_variant == 14 and decided.of("modE", "cl1").family_size == 2
    assert decided.of("unplanned", "cl1") is None
    fresh = planned_verdicts(seed_scores, fresh_only=True)
    assert fresh.of("modE", "cl1").n_variant == 14 - FRESH_SEEDS_FROM
    with pytest.raises(ValueError, match="fresh_only"):
        planned_verdicts({"cl1": [1.0, 2.0], "modE": [1.0, 2.0]}, fresh_only=True)


def test_a_familys_correction_runs_over_its_members_that_have_runs():
    rng = np.random.default_rng(5)
    scores = {name: rng.normal(270, 30, 10) for name in ("cl1", "modE", "quant", "rec4", "norm8")}
    everything = planned_verdicts(scores)
    assert everything.of("norm8", "cl1").family_size == 4  # Table 1's members with runs


def test_every_planned_comparison_belongs_to_one_family_only():
    seen = {}
    for family in FAMILIES:
        assert family.pairs, family.name
        for variant, baseline in family.pairs:
            key = frozenset((variant, baseline))  # a comparison and its reverse are one question
            assert key not in seen, f"{variant} vs {baseline} in {seen.get(key)} and {family.name}"
            seen[key] = family.name


def test_the_planned_configs_exist():
    from dqn_lessons.experiments import KNOWN_CONFIGS

    for family in FAMILIES:
        for pair in family.pairs:
            assert set(pair) <= set(KNOWN_CONFIGS), (family.name, pair)


@pytest.mark.parametrize(
    "pairs",
    [[], [("up", "up")], [("up", "base"), ("up", "base")], [("up", "missing")], [("up",)]],
)
def test_decide_pairs_rejects_a_bad_family(pairs):
    from dqn_lessons.verdicts import decide_pairs

    with pytest.raises(ValueError, match="pairs"):
        decide_pairs(SEPARATED, pairs)


def test_a_family_against_several_baselines_names_both_configs_of_every_comparison():
    a = np.arange(6.0)
    scores = {"a": a, "b": a + 50.0, "c": a[::-1] + 0.5}
    mixed = Family("mixed", (("b", "a"), ("c", "a"), ("b", "c")), None)
    line = family_summary(
        planned_verdicts(scores, families=(mixed,), n_resamples=500).families["mixed"]
    )
    assert line == "better: b vs a, b vs c; cannot tell: c vs a"
    single = Family("single", (("b", "a"), ("c", "a")), None)
    line = family_summary(
        planned_verdicts(scores, families=(single,), n_resamples=500).families["single"]
    )
    assert line == "better: b; cannot tell: c"
