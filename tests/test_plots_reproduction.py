"""Tests of dqn_lessons.plots.reproduction: claim verdicts, Table 1, costs and widget callbacks."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from dqn_lessons.config import PAPER_CONFIGS
from dqn_lessons.experiments import Run, quick_config
from dqn_lessons.plots.reproduction import (
    CANNOT_TELL,
    DOES_NOT_HOLD,
    HOLDS,
    NOT_TESTED,
    compare,
    compare_view,
    format_claims,
    format_costs,
    format_table1,
    grid_wall_time,
    live_config,
    live_score,
    locate_results,
    median_run,
    paper_claims,
    plot_live_run,
    run_costs,
    table1_rows,
)
from dqn_lessons.stats import summarise

RESAMPLES = 500


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def rows_for(levels: dict[str, float], spread: float = 3.0, n: int = 8, seed: int = 0):
    """Rows of summarise for configs whose run scores sit around ``levels``."""
    rng = np.random.default_rng(seed)
    scores = {name: level + spread * rng.standard_normal(n) for name, level in levels.items()}
    return summarise(scores, baseline="cl1", n_resamples=RESAMPLES)


def verdicts(rows) -> list[str]:
    return [claim.verdict for claim in paper_claims(rows, n_resamples=RESAMPLES)]


# --------------------------------------------------------------------------- claims


def test_every_claim_holds_when_the_paper_is_right_by_a_wide_margin():
    rows = rows_for(
        {
            "cl1": 240,
            "modE": 200,
            "quant": 210,
            "rec4": 200,
            "rec8": 270,
            "norm4": 265,
            "norm8": 320,
        }
    )
    assert verdicts(rows) == [HOLDS] * 4


def test_every_claim_fails_when_the_data_say_the_opposite():
    rows = rows_for(
        {
            "cl1": 240,
            "modE": 300,
            "quant": 290,
            "rec4": 300,
            "rec8": 200,
            "norm4": 260,
            "norm8": 150,
        }
    )
    assert verdicts(rows) == [DOES_NOT_HOLD] * 4


def test_equal_configs_cannot_tell():
    levels = dict.fromkeys(("cl1", "modE", "quant", "rec4", "rec8", "norm4", "norm8"), 240.0)
    rows = rows_for(levels, spread=40.0)
    claims = paper_claims(rows, n_resamples=RESAMPLES)
    assert [c.verdict for c in claims] == [CANNOT_TELL] * 4
    assert all("cannot tell" in c.evidence for c in claims)


def test_claim_three_mixes_a_clear_gain_and_an_unclear_one():
    rows = rows_for({"cl1": 240, "rec8": 300, "norm4": 241, "norm8": 300}, spread=20.0)
    claim = paper_claims(rows, n_resamples=RESAMPLES)[2]
    assert claim.verdict == CANNOT_TELL
    assert [c.outcome for c in claim.comparisons] == ["better", CANNOT_TELL, "better"]


def test_missing_configs_are_not_tested_or_at_best_unclear():
    rows = rows_for({"cl1": 240, "norm8": 320})
    best, rec4, beat, no_better = paper_claims(rows, n_resamples=RESAMPLES)
    assert rec4.verdict == NOT_TESTED and no_better.verdict == NOT_TESTED
    # norm8 clearly beats cl1, but rec8 and norm4 were never run: not established.
    assert beat.verdict == CANNOT_TELL and "no runs of norm4, rec8" in beat.evidence
    assert best.verdict == CANNOT_TELL
    assert "norm8 has the highest mean" in best.evidence


def test_evidence_prints_the_numbers():
    rows = rows_for({"cl1": 240, "rec4": 200})
    claim = paper_claims(rows, n_resamples=RESAMPLES)[1]
    (comparison,) = claim.comparisons
    assert f"{comparison.difference:+.1f}" in claim.evidence
    assert f"{comparison.improvement:.2f}" in claim.evidence
    assert comparison.difference_ci[1] < 0 and comparison.improvement_ci[1] < 0.5
    text = format_claims(paper_claims(rows, n_resamples=RESAMPLES))
    assert "2. rec4 is below cl1 — **holds**" in text


def test_single_runs_give_no_interval_and_cannot_tell():
    rows = summarise({"cl1": [236.0], "norm8": [279.0]}, n_resamples=RESAMPLES)
    best = paper_claims(rows, n_resamples=RESAMPLES)[0]
    assert best.comparisons[0].difference_ci is None
    assert best.comparisons[0].outcome == CANNOT_TELL
    assert "fewer than 2 runs" in best.evidence


def test_compare_is_reproducible_with_a_seed():
    a, b = [250, 260, 255, 270], [240, 245, 262, 250]
    assert compare("a", a, "b", b, n_resamples=300, seed=3) == compare(
        "a", a, "b", b, n_resamples=300, seed=3
    )


@pytest.mark.parametrize("bad", [[], "rows", [1, 2], None])
def test_paper_claims_rejects_bad_rows(bad):
    with pytest.raises(ValueError, match="rows"):
        paper_claims(bad)


def test_compare_names_the_bad_argument():
    with pytest.raises(ValueError, match="variant_scores"):
        compare("a", [np.nan, 1.0], "b", [1.0, 2.0])
    with pytest.raises(ValueError, match="other_scores"):
        compare("a", [1.0, 2.0], "b", [])


# --------------------------------------------------------------------------- Table 1


def test_table1_holds_the_differing_fields_and_the_paper_scores():
    rows = {row["config"]: row for row in table1_rows()}
    assert list(rows) == list(PAPER_CONFIGS)
    assert rows["norm8"]["n_clusters"] == 8 and rows["norm8"]["weighting"] == "normalised"
    assert rows["modE"]["exploration"] == "modified" and rows["quant"]["memory"] == "quantile"
    assert rows["norm8"]["paper score"] == "279" and rows["norm8"]["read from"] == "Fig. 5"
    assert rows["quant"]["read from"] == "Fig. 9"
    assert "gamma" not in rows["cl1"]  # shared by all: not a column
    table = format_table1()
    assert table.count("\n") == len(PAPER_CONFIGS) + 1


def test_table1_rejects_bad_configs():
    with pytest.raises(ValueError, match="configs"):
        table1_rows({})
    with pytest.raises(ValueError, match="configs"):
        table1_rows({"x": 3})


# --------------------------------------------------------------------------- runs and costs


def fake_run(name: str, seed: int, level: float, seconds: float = 10.0, created=None) -> Run:
    rng = np.random.default_rng(seed)
    scores = np.concatenate([rng.integers(10, 30, 20), rng.normal(level, 20, 60).astype(int)])
    return Run(
        name=name,
        seed=seed,
        config=replace(PAPER_CONFIGS.get(name, PAPER_CONFIGS["cl1"]), seed=seed),
        scores=scores,
        epsilons=np.zeros(scores.size),
        losses=np.zeros(scores.size),
        steps=int(scores.sum()),
        seconds=seconds,
        learning_started=5,
        scoring_started=20,
        complete=seed != 2,
        meta={"created": created},
    )


@pytest.fixture(scope="module")
def results():
    levels = {"cl1": 150.0, "rec4": 120.0, "norm8": 190.0}
    return {
        name: [fake_run(name, s, level, 10.0 + s, "2024-01-01T00:01:00Z") for s in range(3)]
        for name, level in levels.items()
    }


def test_run_costs_and_wall_time(results):
    costs = run_costs(results)
    assert [c.config for c in costs] == ["cl1", "rec4", "norm8"]
    assert costs[0].runs == 3 and costs[0].seconds == 12.0 and costs[0].incomplete == 1
    scores = np.array([run.score for run in results["cl1"]])
    assert costs[0].std_score == pytest.approx(scores.std(ddof=1))
    assert "| cl1 | 3 |" in format_costs(costs)
    assert grid_wall_time(results) == pytest.approx(12.0)
    with pytest.raises(ValueError, match="results"):
        run_costs({})


def test_median_run(results):
    runs = results["norm8"]
    chosen = median_run(runs)
    assert sorted(r.score for r in runs)[1] == chosen.score
    with pytest.raises(ValueError, match="runs"):
        median_run([])


# --------------------------------------------------------------------------- widgets


def test_compare_view_draws_both_figures_for_the_chosen_configs(results):
    scores = {n: [r.score for r in rs] for n, rs in results.items()}
    scored = {n: [r.scored for r in rs] for n, rs in results.items()}
    fig = compare_view(scores, scored, ["cl1", "norm8"], window=10)
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    for ax in fig.axes:
        assert ax.get_xlabel() and ax.get_ylabel() and ax.get_title()
    assert [t.get_text().split("\n")[0] for t in fig.axes[0].get_xticklabels()] == ["cl1", "norm8"]
    assert "not Fig. 6's curve" in fig.axes[1].get_title()
    default = compare_view(scores, scored, ["cl1"])  # the paper's curve: cumulative average
    assert "cumulative average" in default.axes[1].get_title()
    with pytest.raises(ValueError, match="configs"):
        compare_view(scores, scored, [])
    with pytest.raises(ValueError, match="configs"):
        compare_view(scores, scored, ["cl1", "modE"])


def test_plot_live_run_marks_the_live_score(results):
    scores = {n: [r.score for r in rs] for n, rs in results.items()}
    fig = plot_live_run(scores, 123.4, "live k=8 normalised, 3000 steps (short budget)")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "configuration" and "run score" in ax.get_ylabel()
    assert "3 seeds" in ax.get_title()
    assert any("123.4" in t.get_text() for t in ax.get_legend().get_texts())
    with pytest.raises(ValueError, match="score"):
        plot_live_run(scores, float("nan"), "live")
    with pytest.raises(ValueError, match="label"):
        plot_live_run(scores, 1.0, " ")
    with pytest.raises(ValueError, match="order"):
        plot_live_run(scores, 1.0, "live", order=["quant"])
    with pytest.raises(ValueError, match="reference"):
        plot_live_run(scores, 1.0, "live", reference="")
    quick = plot_live_run(scores, 1.0, "live", reference="quick-grid")
    assert "quick-grid runs" in quick.axes[0].get_title()


def test_live_config_and_its_bad_input():
    base = quick_config(PAPER_CONFIGS["cl1"])
    config = live_config(base, 4, "reciprocal", 2500, seed=7)
    assert (config.memory, config.n_clusters, config.weighting) == ("cluster", 4, "reciprocal")
    assert config.max_steps == 2500 and config.seed == 7
    assert config.score_below_epsilon == base.score_below_epsilon
    with pytest.raises(ValueError, match="n_clusters"):
        live_config(base, 0, "normalised", 2500)
    with pytest.raises(ValueError, match="n_clusters"):
        live_config(base, base.memory_size + 1, "normalised", 2500)
    with pytest.raises(ValueError, match="weighting"):
        live_config(base, 4, "inverse", 2500)
    with pytest.raises(ValueError, match="steps"):
        live_config(base, 4, "normalised", 0)
    with pytest.raises(ValueError, match="base"):
        live_config("cl1", 4, "normalised", 100)


def test_live_score_prefers_scored_episodes():
    class Result:
        scores = np.array([10, 20, 30, 40])
        scoring_started = 2

    assert live_score(Result()) == (35.0, "mean of 2 scored episodes")
    Result.scoring_started = -1
    assert live_score(Result())[0] == 25.0
    Result.scores = np.array([], dtype=int)
    with pytest.raises(ValueError, match="result"):
        live_score(Result())


def test_locate_results(tmp_path, monkeypatch):
    (tmp_path / "results" / "paper").mkdir(parents=True)
    monkeypatch.chdir(tmp_path)
    assert locate_results("results/paper") == (tmp_path / "results" / "paper").resolve()
    assert locate_results(tmp_path / "missing") is None
    with pytest.raises(ValueError, match="path"):
        locate_results("")
