"""The report of a results folder: the summary table and the paper's figures, as files.

``python -m dqn_lessons report DIR`` calls :func:`write_report`; lesson 08 draws the same
figures inline.
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

from .experiments import Results, median_run
from .plots import paper
from .stats import COLLAPSED, COLLAPSED_NOTE, format_table, summarise
from .verdicts import (
    FRESH_SEEDS_FROM,
    PAPER_FAMILIES,
    family_summary,
    fresh_seed_check,
    planned_verdicts,
    seed_scores_of,
)

__all__ = ["write_report", "FIGURES"]

PAPER_ORDER = ("cl1", "modE", "quant", "rec4", "rec8", "norm4", "norm8")
FIGURES = {
    "fig5_average_scores.png": "Fig. 5: average score per configuration, with 95 % CIs",
    "fig6_running_average.png": "Fig. 6: cumulative average score through the scored episodes",
    "fig7_8_overview.png": "Fig. 7/8: the median run of cl1 and of norm8, episode by episode",
    "fig9_modE_quant.png": "Fig. 9: modified ε-greedy and quantile sampling against cl1",
    "differences.png": "each variant minus cl1, and the probability of improvement",
}


def _order(results: Results) -> list[str]:
    known = [name for name in PAPER_ORDER if name in results]
    return known + sorted(name for name in results if name not in PAPER_ORDER)


def write_report(results: Results, out_dir: str | os.PathLike, baseline: str = "cl1") -> str:
    """Write ``table.md`` and the figures of :data:`FIGURES` (those the runs allow) to
    ``out_dir``; return the table. Lesson 11's runs (other tasks than CartPole) get
    :func:`dqn_lessons.tasks.write_tasks_report` instead (``baseline`` is then each task's
    uniform memory), and its learning-rate follow-up
    :func:`dqn_lessons.tasks.write_follow_up_report`.

    Raises:
        ValueError: if ``baseline`` has no runs, or a run has no scored episode.
    """
    if results and not any(
        run.config.scores_by_length for runs in results.values() for run in runs
    ):
        from .config import SLOW_PER_CONFIGS
        from .tasks import FOLLOW_UP_CONFIGS, write_follow_up_report, write_tasks_report

        names = set(results)
        if names & set(SLOW_PER_CONFIGS) and names <= set(FOLLOW_UP_CONFIGS):
            # lesson 11's learning-rate follow-up (alone, or with the grid's two on fresh seeds)
            return write_follow_up_report(results, out_dir)
        from .plots.tasks import plot_task_summary

        # lesson 11's runs: one table per task, and the summary figure
        return write_tasks_report(results, out_dir, plot_summary=plot_task_summary)
    if baseline not in results:
        raise ValueError(f"baseline {baseline!r} has no runs; configs: {', '.join(results)}")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    order = _order(results)
    paper_order = [name for name in order if name in PAPER_ORDER] or order
    scores = {name: results.scores()[name] for name in order}
    rows = summarise(scores, baseline=baseline)
    table = format_table(rows)
    runs = sum(len(r) for r in results.values())
    steps = sum(run.steps for rs in results.values() for run in rs)
    lines = [
        f"# Summary of {runs} runs ({steps / 1e6:.1f} M environment steps)",
        "",
        "Run score = mean episode length over the run's scored episodes; 95 % bootstrap CIs "
        "over seeds (BCa); IQM = interquartile mean of run scores; P(better) = probability "
        f"that a run of the config beats a run of {baseline}.",
        "",
        table,
        "",
    ]
    if COLLAPSED in table:
        lines.append(COLLAPSED_NOTE)
        lines.append("")
    incomplete = [f"{r.name}/{r.seed}" for rs in results.values() for r in rs if not r.complete]
    if incomplete:
        lines.append(f"Runs stopped by the step cap before 1000 scored episodes: {incomplete}")
        lines.append("")
    lines += verdict_lines(results)
    (out_dir / "table.md").write_text("\n".join(lines))

    with matplotlib.rc_context({"figure.dpi": 100}):
        figures = {
            "fig5_average_scores.png": paper.plot_average_scores(
                rows, paper_values=paper.PAPER_REPORTED["fig5"]
            ),
            # Fig. 6 stays readable with Table 1's configs (when present) only
            "fig6_running_average.png": paper.plot_running_average(
                {name: results.scored()[name] for name in paper_order},
                window=None,
                order=paper_order,
            ),
            "differences.png": paper.plot_differences(rows, baseline=baseline),
        }
        if {"cl1", "norm8"} <= results.keys():
            # the median run of each (a seed's luck shown as typical, not the best or worst)
            typical = [median_run(results[name]) for name in ("cl1", "norm8")]
            figures["fig7_8_overview.png"] = paper.plot_overviews(
                typical[0].scored,
                typical[1].scored,
                labels=tuple(f"{run.name}, seed {run.seed} (its median run)" for run in typical),
            )
        if {"cl1", "modE", "quant"} <= results.keys():
            figures["fig9_modE_quant.png"] = paper.plot_modE_quant(
                rows, paper_values=paper.PAPER_REPORTED["fig9"]
            )
        for name, figure in figures.items():
            figure.savefig(out_dir / name, bbox_inches="tight")
            matplotlib.pyplot.close(figure)
    return "\n".join(lines)


PLANNED_RUNS = {
    "cl1": 32,
    "norm4": 32,
    "norm8": 32,
    "rec8": 32,
    "cl1_3x64": 32,
    "norm8_3x64": 32,
    "quant_width": 10,
}
"""The runs the analysis plan commits to (results/paper/ANALYSIS_PLAN.md, "The runs"; the rows
it makes "if time allows" are not counted): until all are present, the verdicts are interim."""


def plan_status(results: Results) -> tuple[int, int]:
    """``(present, planned)``: how many of :data:`PLANNED_RUNS` are in ``results``.

    >>> plan_status(Results({"cl1": [None] * 40, "norm4": [None] * 10}))
    (42, 202)
    """
    present = sum(min(len(results.get(name, [])), n) for name, n in PLANNED_RUNS.items())
    return present, sum(PLANNED_RUNS.values())


def verdict_lines(results: Results) -> list[str]:
    """The report's verdicts: every planned CartPole family (:data:`PAPER_FAMILIES`) by the one
    rule over all seeds, then Table 1's family on the fresh seeds alone (the plan's check).
    While the plan's runs are incomplete (:func:`plan_status`) a line says the verdicts are
    interim: they read the runs present, and the plan decides on all of them."""
    seed_scores = seed_scores_of(results)
    lines = [
        "## Verdicts",
        "",
        "By the one rule of `dqn_lessons/verdicts.py` (results/paper/ANALYSIS_PLAN.md): a "
        "two-sided permutation test of the difference in means, Holm's correction within each "
        'family (α = 0.05), "no better" when the upper end of both 95 % intervals (BCa and '
        "percentile) is below the margin of 20 steps.",
        "",
    ]
    present, planned = plan_status(results)
    if present < planned:
        lines += [
            f"**Interim** — {present} of the plan's {planned} runs are present: these verdicts "
            "read the runs present, not the plan's, which are decided once every planned run "
            "has landed (the plan fixes the seed counts in advance and stops for nothing "
            "earlier). Read before then, a verdict is not a finding.",
            "",
        ]
    decided = planned_verdicts(seed_scores, families=PAPER_FAMILIES)
    for family, verdicts in decided.families.items():
        lines += [f"**{family}** — {family_summary(verdicts)}", ""]
        lines += [f"- {verdict.sentence()}" for verdict in verdicts]
        lines.append("")
    checks = fresh_seed_check(seed_scores, decided)
    if checks:
        summary = family_summary([check.fresh for check in checks])
        lines += [f"**Table 1 on the fresh seeds alone ({FRESH_SEEDS_FROM} on)** — {summary}", ""]
        for check in checks:
            mark = " — DIFFERS" if check.depends_on_seen_seeds else ""
            lines.append(f"- {check.fresh.sentence()}{mark}")
        lines.append("")
        depends = ", ".join(
            f"{c.fresh.variant} − {c.fresh.baseline} ({c.full.label()} on all seeds, "
            f"{c.fresh.label()} on the fresh ones)"
            for c in checks
            if c.depends_on_seen_seeds
        )
        lines += [
            "**Depends on the seen seeds** — "
            + (depends or "none: each fresh-seed verdict is the all-seeds one"),
            "",
        ]
    return lines
