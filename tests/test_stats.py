"""Tests of dqn_lessons.stats: interval coverage, determinism, the comparisons and the table."""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy import stats as scipy_stats

from dqn_lessons.stats import (
    Estimate,
    Row,
    difference_ci,
    format_table,
    iqm,
    iqm_ci,
    mean_ci,
    probability_of_improvement,
    summarise,
)


def test_mean_ci_covers_the_true_mean_about_95_percent_of_the_time():
    rng = np.random.default_rng(1234)
    repetitions, hits = 200, 0
    for i in range(repetitions):
        sample = rng.normal(250.0, 40.0, size=20)
        estimate = mean_ci(sample, n_resamples=1000, seed=i)
        hits += estimate.low <= 250.0 <= estimate.high
    # BCa on n = 20 under-covers a little; 200 draws give a binomial sd of about 1.6 %.
    assert 0.86 <= hits / repetitions <= 0.99


def test_intervals_are_deterministic_for_a_fixed_seed():
    values = np.random.default_rng(0).normal(size=12)
    assert mean_ci(values, seed=3) == mean_ci(values, seed=3)
    assert iqm_ci(values, seed=3) == iqm_ci(values, seed=3)
    other = np.random.default_rng(1).normal(size=9)
    assert difference_ci(values, other, seed=3) == difference_ci(values, other, seed=3)
    assert probability_of_improvement(values, other, seed=3) == probability_of_improvement(
        values, other, seed=3
    )
    assert mean_ci(values, seed=3) != mean_ci(values, seed=4)
    # A generator is accepted too, and the same seeded generator gives the same interval.
    assert mean_ci(values, seed=np.random.default_rng(5)) == mean_ci(
        values, seed=np.random.default_rng(5)
    )


def test_mean_ci_estimate_and_fields():
    estimate = mean_ci([1.0, 2.0, 3.0, 4.0, 10.0])
    assert isinstance(estimate, Estimate)
    assert estimate.estimate == pytest.approx(4.0)
    assert estimate.n == 5
    assert estimate.low < estimate.estimate < estimate.high
    assert estimate.method == "BCa"
    wider = mean_ci([1.0, 2.0, 3.0, 4.0, 10.0], confidence=0.99)
    assert wider.low <= estimate.low and wider.high >= estimate.high


def test_degenerate_sample_falls_back_to_percentile_without_nan():
    estimate = mean_ci([7, 7, 7, 7])
    assert estimate.method == "percentile"
    assert (estimate.estimate, estimate.low, estimate.high) == (7.0, 7.0, 7.0)


def test_iqm_on_known_arrays():
    assert iqm([1, 2, 3, 4, 5, 6, 7, 100]) == pytest.approx(4.5)
    assert iqm(np.arange(12)) == pytest.approx(np.mean(np.arange(3, 9)))
    assert iqm([3.0, 5.0]) == pytest.approx(4.0)
    assert iqm([42]) == pytest.approx(42.0)
    values = np.random.default_rng(0).normal(size=17)
    assert iqm(values) == pytest.approx(scipy_stats.trim_mean(values, 0.25))
    estimate = iqm_ci([1, 2, 3, 4, 5, 6, 7, 100])
    assert estimate.estimate == pytest.approx(4.5)
    assert estimate.high < 100  # the outlier barely moves the IQM


def test_difference_of_separated_samples_excludes_zero():
    rng = np.random.default_rng(0)
    variant, baseline = rng.normal(300, 10, 10), rng.normal(200, 10, 8)
    estimate = difference_ci(variant, baseline)
    assert estimate.estimate == pytest.approx(variant.mean() - baseline.mean())
    assert 0 < estimate.low < estimate.estimate < estimate.high
    flipped = difference_ci(baseline, variant)
    assert flipped.high < 0


def test_difference_of_identical_distributions_includes_zero():
    rng = np.random.default_rng(7)
    variant, baseline = rng.normal(250, 30, 10), rng.normal(250, 30, 10)
    estimate = difference_ci(variant, baseline)
    assert estimate.low < 0 < estimate.high
    same = difference_ci(variant, variant)
    assert same.estimate == 0.0 and same.low < 0 < same.high


def test_probability_of_improvement_extremes_and_identity():
    dominated = probability_of_improvement([10, 11, 12], [1, 2, 3, 4])
    assert (dominated.estimate, dominated.low, dominated.high) == (1.0, 1.0, 1.0)
    assert probability_of_improvement([1, 2, 3, 4], [10, 11, 12]).estimate == 0.0
    values = np.random.default_rng(0).normal(size=10)
    identical = probability_of_improvement(values, values)
    assert identical.estimate == 0.5
    assert identical.low < 0.5 < identical.high
    assert probability_of_improvement([5, 5], [5, 5]).estimate == 0.5  # ties count half


def test_probability_of_improvement_equals_mann_whitney_u():
    rng = np.random.default_rng(3)
    x, y = rng.integers(0, 10, 9), rng.integers(0, 10, 7)
    u = scipy_stats.mannwhitneyu(x, y).statistic
    assert probability_of_improvement(x, y).estimate == pytest.approx(u / (9 * 7))


@pytest.mark.parametrize(
    ("call", "parameter"),
    [
        (lambda: mean_ci([]), "values"),
        (lambda: mean_ci([1.0]), "values: need at least 2 runs"),
        (lambda: mean_ci([1.0, np.nan]), "values"),
        (lambda: mean_ci([1.0, np.inf]), "values"),
        (lambda: mean_ci([[1.0, 2.0]]), "values"),
        (lambda: mean_ci(["a", "b"]), "values"),
        (lambda: mean_ci([1.0, 2.0], confidence=0.0), "confidence"),
        (lambda: mean_ci([1.0, 2.0], confidence=1.0), "confidence"),
        (lambda: mean_ci([1.0, 2.0], confidence=95), "confidence"),
        (lambda: mean_ci([1.0, 2.0], n_resamples=0), "n_resamples"),
        (lambda: mean_ci([1.0, 2.0], seed=-1), "seed"),
        (lambda: iqm([]), "values"),
        (lambda: iqm_ci([3.0]), "values"),
        (lambda: difference_ci([1.0], [1.0, 2.0]), "variant"),
        (lambda: difference_ci([1.0, 2.0], [np.nan, 2.0]), "baseline"),
        (lambda: probability_of_improvement([1.0, 2.0], []), "baseline"),
        (lambda: summarise({}), "run_scores"),
        (lambda: summarise({"cl1": [1.0, 2.0]}, baseline="dqn"), "baseline"),
        (lambda: summarise({"cl1": [1.0, 2.0], "norm8": []}), "run_scores\\['norm8'\\]"),
        (lambda: summarise({"cl1": [1.0, 2.0]}, confidence=2), "confidence"),
        (lambda: format_table([]), "rows"),
    ],
)
def test_bad_input_raises_value_error_naming_the_parameter(call, parameter):
    with pytest.raises(ValueError, match=parameter):
        call()


SCORES = {
    "cl1": [236.0, 265.0, 250.0, 241.0, 228.0],
    "rec4": [226.0, 231.0, 219.0, 240.0, 210.0],
    "norm8": [279.0, 290.0, 301.0, 284.0, 275.0],
    "single": [260.0],
}


def test_summarise_rows():
    rows = summarise(SCORES, baseline="cl1", n_resamples=2000)
    assert [row.config for row in rows] == list(SCORES)
    assert all(isinstance(row, Row) for row in rows)
    by_name = {row.config: row for row in rows}
    cl1, norm8, single = by_name["cl1"], by_name["norm8"], by_name["single"]
    assert cl1.n == 5 and cl1.mean == pytest.approx(np.mean(SCORES["cl1"]))
    assert cl1.std == pytest.approx(np.std(SCORES["cl1"], ddof=1))
    assert cl1.difference is None and cl1.improvement is None and cl1.baseline == "cl1"
    assert cl1.mean_ci == mean_ci(SCORES["cl1"], n_resamples=2000)[1:3]
    assert norm8.difference == pytest.approx(np.mean(SCORES["norm8"]) - cl1.mean)
    assert norm8.difference_ci[0] > 0 and norm8.improvement == 1.0
    assert by_name["rec4"].difference < 0
    # One run: point estimates, no intervals, no spread, no NaN anywhere.
    assert single.n == 1 and single.mean == 260.0 and single.mean_ci is None
    assert single.iqm_ci is None and single.std is None and single.difference_ci is None
    assert single.difference == pytest.approx(260.0 - cl1.mean)
    assert single.scores == (260.0,)
    # An int seed makes a row independent of the other configs.
    alone = summarise({"cl1": SCORES["cl1"], "norm8": SCORES["norm8"]}, n_resamples=2000)
    assert alone[1] == norm8


def test_summarise_without_baseline_has_no_comparisons():
    rows = summarise(SCORES, baseline=None, n_resamples=500)
    assert all(row.difference is None and row.improvement is None for row in rows)
    table = format_table(rows)
    assert "P(better" not in table.splitlines()[0]


def _parse(cell: str) -> tuple[float | None, tuple[float, float] | None]:
    match = re.fullmatch(r"([+-]?[\d.]+)(?: \[([+-]?[\d.]+), ([+-]?[\d.]+)\](?: †)?)?", cell)
    if cell == "—":
        return None, None
    assert match, cell
    value, low, high = match.groups()
    return float(value), (float(low), float(high)) if low is not None else None


def test_format_table_round_trips_the_rows():
    rows = summarise(SCORES, baseline="cl1", n_resamples=2000)
    table = format_table(rows, digits=1)
    lines = table.splitlines()
    assert lines[0].startswith("| config | runs | mean [95 % CI]")
    assert "mean − cl1 [95 % CI]" in lines[0] and "P(better than cl1)" in lines[0]
    assert set(lines[1].replace("|", "").split()) <= {"---", "---:"}
    assert len(lines) == 2 + len(rows)
    for line, row in zip(lines[2:], rows, strict=True):
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        assert cells[0] == row.config and int(cells[1]) == row.n
        for cell, value, ci, digits in [
            (cells[2], row.mean, row.mean_ci, 1),
            (cells[3], row.iqm, row.iqm_ci, 1),
            (cells[4], row.std, None, 1),
            (cells[5], row.difference, row.difference_ci, 1),
            (cells[6], row.improvement, row.improvement_ci, 2),
        ]:
            parsed, parsed_ci = _parse(cell)
            if value is None:
                assert parsed is None
                continue
            assert parsed == pytest.approx(value, abs=0.5 * 10**-digits)
            if ci is None:
                assert parsed_ci is None
            else:
                assert parsed_ci == pytest.approx(ci, abs=0.5 * 10**-digits)


def test_format_table_digits_and_mixed_levels():
    rows = summarise({"cl1": [1.0, 2.0], "norm8": [3.0, 4.0]}, n_resamples=200)
    assert "| 1.50 [" in format_table(rows, digits=2)
    other = summarise({"cl1": [1.0, 2.0]}, confidence=0.9, n_resamples=200)
    with pytest.raises(ValueError, match="confidence"):
        format_table(rows + other)
    with pytest.raises(ValueError, match="digits"):
        format_table(rows, digits=-1)


def test_a_collapsed_interval_is_marked():
    from dqn_lessons.stats import COLLAPSED

    rows = summarise({"cl1": [230, 250, 240], "norm8": [260, 280, 270]}, n_resamples=500)
    table = format_table(rows)
    norm8 = next(line for line in table.splitlines() if line.startswith("| norm8"))
    assert norm8.endswith(f"1.00 [1.00, 1.00] {COLLAPSED} |")
    overlapping = summarise({"cl1": [230, 250, 240], "x": [235, 260, 238]}, n_resamples=500)
    assert COLLAPSED not in format_table(overlapping)
