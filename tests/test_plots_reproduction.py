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
from dqn_lessons.verdicts import planned_verdicts

RESAMPLES = 500


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def scores_for(levels: dict[str, float], spread: float = 3.0, n: int = 8, seed: int = 0):
    """Run scores for configs whose runs sit around ``levels``."""
    rng = np.random.default_rng(seed)
    return {name: level + spread * rng.standard_normal(n) for name, level in levels.items()}


def claims_for(scores) -> list:
    return paper_claims(planned_verdicts(scores, n_resamples=RESAMPLES))


def verdicts(scores) -> list[str]:
    return [claim.verdict for claim in claims_for(scores)]


TABLE1 = ("cl1", "modE", "quant", "rec4", "rec8", "norm4", "norm8")

# --------------------------------------------------------------------------- claims


def test_every_claim_holds_when_the_paper_is_right_by_a_wide_margin():
    levels = [240, 200, 210, 200, 270, 265, 320]
    assert verdicts(scores_for(dict(zip(TABLE1, levels, strict=True)))) == [HOLDS] * 4


def test_every_claim_fails_when_the_data_say_the_opposite():
    levels = [240, 300, 290, 300, 200, 260, 150]
    assert verdicts(scores_for(dict(zip(TABLE1, levels, strict=True)))) == [DOES_NOT_HOLD] * 4


def test_equal_configs_cannot_tell_with_wide_spreads():
    claims = claims_for(scores_for(dict.fromkeys(TABLE1, 240.0), spread=40.0))
    assert [c.verdict for c in claims] == [CANNOT_TELL] * 4
    assert all("neither supports nor contradicts it" in c.evidence for c in claims)


def test_equal_configs_with_narrow_spreads_hold_claim_four_and_contradict_claim_three():
    claims = claims_for(scores_for(dict.fromkeys(TABLE1, 240.0), spread=3.0, n=10))
    assert claims[3].verdict == HOLDS  # modE and quant: no better by more than the margin
    assert claims[2].verdict == DOES_NOT_HOLD  # "beat cl1": a gain of 20 is ruled out
    assert "no better by more than 20" in claims[3].evidence


def test_claim_three_mixes_a_clear_gain_and_an_unclear_one():
    claim = claims_for(scores_for({"cl1": 240, "rec8": 300, "norm4": 255, "norm8": 300}, 20.0))[2]
    assert claim.verdict == CANNOT_TELL
    assert [c.outcome for c in claim.comparisons] == ["better", CANNOT_TELL, "better"]


def test_missing_configs_are_not_tested_or_at_best_unclear():
    best, rec4, beat, no_better = claims_for(scores_for({"cl1": 240, "norm8": 320}))
    assert rec4.verdict == NOT_TESTED and no_better.verdict == NOT_TESTED
    # norm8 clearly beats cl1, but rec8 and norm4 were never run: not established.
    assert beat.verdict == CANNOT_TELL and "rec8 against cl1, norm4 against cl1" in beat.evidence
    assert best.verdict == CANNOT_TELL


def test_evidence_prints_the_verdicts_sentences():
    verdicts_ = planned_verdicts(scores_for({"cl1": 240, "rec4": 200}), n_resamples=RESAMPLES)
    claim = paper_claims(verdicts_)[1]
    (comparison,) = claim.comparisons
    assert comparison.sentence() in claim.evidence
    assert comparison.outcome == "worse"
    text = format_claims(paper_claims(verdicts_))
    assert "2. rec4 is below cl1 — **holds**" in text


@pytest.mark.parametrize("bad", [[], "rows", {}, None])
def test_paper_claims_wants_planned_verdicts(bad):
    with pytest.raises(ValueError, match="verdicts"):
        paper_claims(bad)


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
