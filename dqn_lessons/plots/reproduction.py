"""Lesson 08's helpers: Table 1 as data, the paper's claims tested over seeds, and the widgets.

The paper (*Experience Diversity in Deep Q Networks*) compares its replay memories with a
single run each (its code seeds the environment and the random actions with 7, not the
network's initial weights or the ε draws). Lesson 08 re-runs its seven configurations over many seeds
(:mod:`dqn_lessons.experiments`) and asks which of its claims survive. This module holds the
parts of that lesson that are code rather than prose:

- :func:`table1_rows` / :func:`format_table1`: the paper's Table 1 built from
  :data:`~dqn_lessons.config.PAPER_CONFIGS` (the fields that differ) and the scores the paper
  reported (:data:`~dqn_lessons.plots.paper.PAPER_REPORTED`);
- :func:`paper_claims` / :func:`format_claims`: the paper's four claims, each with a verdict
  (:data:`HOLDS`, :data:`DOES_NOT_HOLD`, :data:`CANNOT_TELL` or :data:`NOT_TESTED`) computed
  from the planned verdicts of :mod:`dqn_lessons.verdicts`, so the lesson's prose never
  hard-codes one (defined in :mod:`dqn_lessons.readings`, re-exported here);
- :func:`run_costs` / :func:`format_costs` / :func:`grid_wall_time`: wall time and run-to-run
  spread per configuration, from the runs' metadata;
- widget callbacks, plain functions of the widget values: :func:`compare_view` (the config
  picker: Fig. 5 and Fig. 6 for the chosen configs), :func:`live_config` and
  :func:`plot_live_run` (a short live cluster-memory run set beside the shipped runs);
- :func:`locate_results`: find the shipped results folder from a notebook or elsewhere.

**How a verdict is decided.** Every comparison is decided by the course's one rule,
:func:`dqn_lessons.verdicts.decide_pairs` (a permutation test of the difference in means, Holm
within its planned family, "no better" against a 20-step margin by both interval methods); a
claim combines the verdicts of its comparisons.

>>> from dqn_lessons.verdicts import planned_verdicts
>>> verdicts = planned_verdicts({"cl1": [230.0, 240.0, 250.0, 245.0],
...                              "rec4": [180.0, 190.0, 185.0, 175.0]})
>>> claim = paper_claims(verdicts)[1]
>>> claim.number, claim.verdict
(2, 'holds')
"""

from __future__ import annotations

import calendar
import dataclasses
import math
import os
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from dqn_lessons.config import PAPER_CONFIGS, DQNConfig, scored_episodes
from dqn_lessons.experiments import median_run  # re-exported: it picks a run, it draws nothing
from dqn_lessons.memory import WEIGHTINGS
from dqn_lessons.plots.paper import (
    CONFIG_COLOURS,
    PAPER_REPORTED,
    plot_average_scores,
    plot_running_average,
)
from dqn_lessons.readings import (  # re-exported: the prose verdicts live beside the statistics
    CANNOT_TELL,
    DOES_NOT_HOLD,
    HOLDS,
    NOT_TESTED,
    Claim,
    format_claims,
    paper_claims,
)
from dqn_lessons.validation import check_choice, check_int, check_seed

__all__ = [
    "CANNOT_TELL",
    "DOES_NOT_HOLD",
    "HOLDS",
    "NOT_TESTED",
    "PAPER_ORDER",
    "Claim",
    "Cost",
    "compare_view",
    "format_claims",
    "format_costs",
    "format_table1",
    "grid_wall_time",
    "live_config",
    "live_score",
    "locate_results",
    "median_run",
    "paper_claims",
    "plot_live_run",
    "run_costs",
    "table1_rows",
]

PAPER_ORDER = ("cl1", "modE", "quant", "rec4", "rec8", "norm4", "norm8")
"""The paper's configurations in the order of its Table 1."""

_SOURCE = {"fig5": "Fig. 5", "fig9": "Fig. 9"}


# --------------------------------------------------------------------------- Table 1


def table1_rows(
    configs: Mapping[str, DQNConfig] = PAPER_CONFIGS,
    reported: Mapping[str, Mapping[str, float]] = PAPER_REPORTED,
) -> list[dict]:
    """Table 1 as data: per config, the fields that differ between configs and the paper's score.

    Args:
        configs: ``{name: DQNConfig}``, by default the paper's seven.
        reported: ``{figure key: {config: reported average score}}`` (``PAPER_REPORTED``).

    Returns:
        One dict per config, in ``configs`` order: ``"config"``, then each field whose value
        is not the same in all configs (the name excepted), then ``"paper score"`` and
        ``"read from"`` (one entry per figure that reports the config, e.g. cl1 in both
        Fig. 5 and Fig. 9; None where the paper reports none).

    Raises:
        ValueError: for an empty ``configs`` or a value that is not a DQNConfig.

    >>> rows = table1_rows()
    >>> [k for k in rows[0] if k not in ("config", "paper score", "read from")]
    ['memory', 'n_clusters', 'weighting', 'exploration', 'epsilon_increment', 'epsilon_mode', 'epsilon_rule']
    >>> rows[0]["paper score"], rows[0]["read from"]
    ('236 / 265', 'Fig. 5 / Fig. 9')
    """
    if not isinstance(configs, Mapping) or not configs:
        raise ValueError("configs must be a non-empty mapping {name: DQNConfig}")
    for name, config in configs.items():
        if not isinstance(config, DQNConfig):
            raise ValueError(f"configs[{name!r}] must be a DQNConfig, got {type(config).__name__}")
    varying = [
        f.name
        for f in dataclasses.fields(DQNConfig)
        if f.name != "name" and len({getattr(c, f.name) for c in configs.values()}) > 1
    ]
    rows = []
    for name, config in configs.items():
        row = {"config": name}
        row.update({field: getattr(config, field) for field in varying})
        found = [
            (f"{values[name]:.0f}", _SOURCE.get(key, key))
            for key, values in reported.items()
            if name in values
        ]
        row["paper score"] = " / ".join(score for score, _ in found) or None
        row["read from"] = " / ".join(source for _, source in found) or None
        rows.append(row)
    return rows


def format_table1(rows: Sequence[dict] | None = None) -> str:
    """:func:`table1_rows` (by default of the paper's configs) as a Markdown table.

    >>> print(format_table1().splitlines()[2])
    | cl1 | uniform | 1 | uniform | epsilon | 0.001 | linear | text | 236 / 265 | Fig. 5 / Fig. 9 |
    """
    rows = table1_rows() if rows is None else list(rows)
    if not rows:
        raise ValueError("rows must not be empty")
    header = list(rows[0])
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    for row in rows:
        cells = ["—" if row.get(key) is None else str(row[key]) for key in header]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


# --------------------------------------------------------------------------- claims


def _check_scores(name: str, values) -> np.ndarray:
    array = np.asarray(values, dtype=np.float64)
    if array.ndim != 1 or array.size == 0 or not np.isfinite(array).all():
        raise ValueError(f"{name} must be a non-empty 1-D sequence of finite run scores")
    return array


# --------------------------------------------------------------------------- costs


@dataclass(frozen=True)
class Cost:
    """Wall time and spread of one configuration's runs (from the result files).

    Attributes:
        config: the config's name.
        runs: runs loaded.
        mean_score: mean of the run scores; std_score: their sample std (None for one run).
        mean_steps: mean environment steps per run.
        seconds: wall time of the config's runs: the longest ``Run.seconds`` (seeds trained
            together in lockstep share one clock, so their times are not summed).
        incomplete: runs stopped by the step cap.
    """

    config: str
    runs: int
    mean_score: float
    std_score: float | None
    mean_steps: float
    seconds: float
    incomplete: int


def _check_results(results) -> Mapping:
    if not isinstance(results, Mapping) or not results:
        raise ValueError("results must be a non-empty mapping {config: [Run, ...]} (load_results)")
    for name, runs in results.items():
        if not runs:
            raise ValueError(f"results[{name!r}] holds no runs")
    return results


def run_costs(results) -> list[Cost]:
    """One :class:`Cost` per config of ``results`` (``load_results``), in the paper's order.

    Raises:
        ValueError: for empty results or a config without runs.
    """
    results = _check_results(results)
    names = [n for n in PAPER_ORDER if n in results] + sorted(
        n for n in results if n not in PAPER_ORDER
    )
    costs = []
    for name in names:
        runs = results[name]
        scores = np.array([run.score for run in runs])
        costs.append(
            Cost(
                config=name,
                runs=len(runs),
                mean_score=float(scores.mean()),
                std_score=float(scores.std(ddof=1)) if scores.size > 1 else None,
                mean_steps=float(np.mean([run.steps for run in runs])),
                seconds=float(max(run.seconds for run in runs)),
                incomplete=sum(not run.complete for run in runs),
            )
        )
    return costs


def format_costs(costs: Sequence[Cost]) -> str:
    """The costs as a Markdown table."""
    costs = list(costs)
    if not costs:
        raise ValueError("costs must not be empty")
    lines = [
        "| config | runs | mean score | std across runs | std / mean | steps per run | "
        "wall time (s) | µs per seed-step | stopped by step cap |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for c in costs:
        std = "—" if c.std_score is None else f"{c.std_score:.1f}"
        ratio = "—" if c.std_score is None else f"{c.std_score / c.mean_score:.2f}"
        per_step = 1e6 * c.seconds / max(1.0, c.mean_steps * c.runs)
        lines.append(
            f"| {c.config} | {c.runs} | {c.mean_score:.1f} | {std} | {ratio} | "
            f"{c.mean_steps:,.0f} | {c.seconds:,.0f} | {per_step:.0f} | {c.incomplete} |"
        )
    return "\n".join(lines)


def _timestamp(text) -> float | None:
    if not isinstance(text, str):
        return None
    try:
        return float(calendar.timegm(time.strptime(text, "%Y-%m-%dT%H:%M:%SZ")))
    except ValueError:
        return None


def grid_wall_time(results) -> float | None:
    """Seconds from the first run's start to the last run's end, from the files' metadata.

    A run's start is its ``created`` time minus its ``seconds``. None when no run records a
    readable ``created`` time.

    Raises:
        ValueError: for empty results.
    """
    results = _check_results(results)
    starts, ends = [], []
    for runs in results.values():
        for run in runs:
            end = _timestamp(run.meta.get("created"))
            if end is not None:
                starts.append(end - run.seconds)
                ends.append(end)
    if not ends:
        return None
    return float(max(ends) - min(starts))


# --------------------------------------------------------------------------- widgets


def compare_view(
    run_scores: Mapping[str, Sequence[float]],
    run_scored: Mapping[str, Sequence[np.ndarray]],
    configs: Sequence[str],
    window: int | None = None,
    paper_values: Mapping[str, float] | None = None,
    n_resamples: int = 2000,
) -> Figure:
    """The config picker's callback: Fig. 5 (left) and Fig. 6 (right) for ``configs`` only.

    Args:
        run_scores: ``{config: (n,) run scores}`` (``Results.scores()``).
        run_scored: ``{config: [scored-episode arrays]}`` (``Results.scored()``).
        configs: the chosen configs (at least one), drawn in this order.
        window: None (default) for the paper's Fig. 6 curve, the cumulative average so far;
            an int for a trailing mean over that many scored episodes instead.
        paper_values: the paper's values to mark on the bars (default: Fig. 5's and Fig. 9's,
            where Fig. 9's plain-DQN value gives way to Fig. 5's).
        n_resamples: bootstrap resamples for the bars' CIs (2000 keeps it well under a second).

    Returns:
        The Figure, two Axes.

    Raises:
        ValueError: for no configs, or a config not in ``run_scores`` or ``run_scored``.
    """
    if isinstance(configs, str):
        configs = [configs]
    configs = list(configs)
    if not configs:
        raise ValueError("configs must name at least one config (pick one in the list)")
    unknown = [c for c in configs if c not in run_scores or c not in run_scored]
    if unknown:
        raise ValueError(f"configs: no runs of {unknown}; known: {list(run_scores)}")
    if paper_values is None:
        paper_values = {**PAPER_REPORTED["fig9"], **PAPER_REPORTED["fig5"]}
    fig, (left, right) = plt.subplots(1, 2, figsize=(13.0, 4.8), layout="constrained")
    plot_average_scores(
        {c: run_scores[c] for c in configs},
        paper_values=paper_values,
        ax=left,
        n_resamples=n_resamples,
        title="Fig. 5: mean run score, 95 % CI",
    )
    plot_running_average(
        {c: run_scored[c] for c in configs},
        window=window,
        ax=right,
        title=(
            "Fig. 6: cumulative average, mean over seeds, 95 % band"
            if window is None
            else f"trailing mean of {window} episodes (not Fig. 6's curve), 95 % band"
        ),
    )
    return fig


def live_config(
    base: DQNConfig, n_clusters: int, weighting: str, steps: int, seed: int = 0
) -> DQNConfig:
    """The config of the live run: ``base`` with a cluster memory of ``n_clusters`` clusters.

    Args:
        base: the protocol config to start from (``protocol_config`` or ``quick_config`` of a
            paper config).
        n_clusters: clusters, in [1, ``base.memory_size``].
        weighting: one of ``"uniform"``, ``"normalised"``, ``"reciprocal"``.
        steps: the run's budget in environment steps (>= 1); it replaces ``base.max_steps``.
        seed: the run's seed (>= 0).

    Returns:
        The DQNConfig, named e.g. ``"live k=8 normalised"``.

    Raises:
        ValueError: naming the bad parameter.

    >>> from dqn_lessons.experiments import quick_config
    >>> cfg = live_config(quick_config(PAPER_CONFIGS["cl1"]), 8, "normalised", 3000)
    >>> cfg.name, cfg.memory, cfg.n_clusters, cfg.max_steps
    ('live k=8 normalised', 'cluster', 8, 3000)
    """
    if not isinstance(base, DQNConfig):
        raise ValueError(f"base must be a DQNConfig, got {type(base).__name__}")
    n_clusters = check_int("n_clusters", n_clusters, 1, base.memory_size)
    steps = check_int("steps", steps, 1)
    seed = check_seed("seed", seed)
    check_choice("weighting", weighting, WEIGHTINGS)
    return replace(
        base,
        name=f"live k={n_clusters} {weighting}",
        memory="cluster",
        n_clusters=int(n_clusters),
        weighting=weighting,
        max_steps=int(steps),
        seed=int(seed),
    )


def live_score(result) -> tuple[float, str]:
    """The score of a live run and what it is the mean of.

    The mean of its scored episodes if it reached any; otherwise the mean of all its
    completed episodes (a short budget may end before ε reaches its minimum).

    Returns:
        ``(score, description)``, e.g. ``(143.2, "mean of 7 scored episodes")``.

    Raises:
        ValueError: if the run completed no episode.
    """
    scores = np.asarray(result.scores)
    if scores.size == 0:
        raise ValueError("result completed no episode: give the live run more steps")
    scored = scored_episodes(scores, result.scoring_started)
    if scored.size:
        return float(scored.mean()), f"mean of {scored.size} scored episodes"
    return float(scores.mean()), f"mean of all {scores.size} episodes (none was scored)"


def plot_live_run(
    run_scores: Mapping[str, Sequence[float]],
    score: float,
    label: str,
    order: Sequence[str] | None = None,
    reference: str = "shipped",
) -> Figure:
    """The shipped runs' scores per config, with a live run's score marked across them.

    Args:
        run_scores: ``{config: (n,) run scores}`` of the shipped (or quick) grid.
        score: the live run's score (finite).
        label: says what the live run is and how its budget differs, e.g.
            ``"live k=8 normalised: 3000 steps (short budget, not comparable)"``.
        order: the configs to draw (default: all, in the paper's order first).
        reference: names the runs of ``run_scores`` in the legend and title, e.g.
            ``"shipped"`` or ``"quick-grid"``.

    Returns:
        The Figure.

    Raises:
        ValueError: for empty ``run_scores``, a non-finite ``score``, an empty ``label`` or
            ``reference``, or an ``order`` naming an unknown config.
    """
    if not isinstance(run_scores, Mapping) or not run_scores:
        raise ValueError("run_scores must be a non-empty mapping {config: run scores}")
    if (
        isinstance(score, bool)
        or not isinstance(score, (int, float, np.number))
        or not math.isfinite(score)
    ):
        raise ValueError(f"score must be a finite number, got {score!r}")
    if not isinstance(label, str) or not label.strip():
        raise ValueError("label must say what the live run is, got an empty label")
    if not isinstance(reference, str) or not reference.strip():
        raise ValueError(f"reference must name the runs compared with, got {reference!r}")
    if order is None:
        order = [n for n in PAPER_ORDER if n in run_scores]
        order += [n for n in run_scores if n not in order]
    else:
        order = list(order)
        unknown = [n for n in order if n not in run_scores]
        if unknown or not order:
            raise ValueError(
                f"order names configs without runs: {unknown}; known: {list(run_scores)}"
            )
    fig, ax = plt.subplots(figsize=(max(6.0, 1.0 * len(order) + 3.0), 4.5), layout="constrained")
    counts = []
    for i, name in enumerate(order):
        values = _check_scores(f"run_scores[{name!r}]", run_scores[name])
        counts.append(values.size)
        offsets = np.linspace(-0.2, 0.2, values.size) if values.size > 1 else np.zeros(1)
        colour = CONFIG_COLOURS.get(name, f"C{i % 10}")
        ax.scatter(
            i + offsets,
            values,
            s=22,
            color=colour,
            alpha=0.8,
            label=f"one {reference} run (seed)" if i == 0 else None,
        )
        ax.hlines(
            values.mean(),
            i - 0.3,
            i + 0.3,
            color="black",
            lw=2,
            label=f"mean of the {reference} runs" if i == 0 else None,
        )
    ax.axhline(score, color="crimson", ls="--", lw=2, label=f"{label}: {score:.1f}")
    ax.set_xticks(np.arange(len(order)), order)
    ax.set_xlabel("configuration")
    ax.set_ylabel("run score (mean steps per scored episode)")
    ax.set_ylim(bottom=0)
    low, high = min(counts), max(counts)
    seeds = f"{low}" if low == high else f"{low}–{high}"
    ax.set_title(f"The live run beside the {reference} runs ({seeds} seeds per config)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=2, fontsize=8)
    return fig


# --------------------------------------------------------------------------- locating


def locate_results(path: str | os.PathLike) -> Path | None:
    """The results folder ``path`` names, or None if it does not exist.

    An absolute path is taken as is. A relative one is tried against the working directory
    first (a notebook runs in ``notebooks/``, so ``"../results/paper"``), then against the
    repository's ``notebooks/`` folder and its root, found from this package's location (for
    a notebook run from elsewhere). No ``sys.path`` changes are involved.

    >>> locate_results("/no/such/folder") is None
    True
    """
    if not isinstance(path, (str, os.PathLike)) or not str(path):
        raise ValueError(f"path must be a non-empty path, got {path!r}")
    path = Path(path).expanduser()
    if path.is_absolute():
        return path if path.is_dir() else None
    root = Path(__file__).resolve().parents[2]
    for anchor in (Path.cwd(), root / "notebooks", root):
        candidate = (anchor / path).resolve()
        if candidate.is_dir():
            return candidate
    return None
