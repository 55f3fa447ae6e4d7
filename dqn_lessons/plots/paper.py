"""The paper's result figures (Fig. 5–9), re-drawn over many seeds with confidence intervals.

The paper shows a single run per configuration (its code fixes the seed, 7, of the environment
and of the random actions, but not of the network's initial weights or of the ε draws, so a
rerun differs). These functions draw the same figures from many runs per configuration, so a
reader sees the run-to-run spread next to the gaps between the memories:

- :func:`plot_average_scores` (Fig. 5): the mean run score per configuration with its bootstrap
  CI, every run as a dot and, optionally, the paper's single-run values as markers;
- :func:`plot_running_average` (Fig. 6): the average score through the scored episodes, the
  mean over seeds with a t-interval band. The paper's Fig. 6 is the *cumulative* average, the
  mean of all scored episodes so far, so its last point is the run score: ``window=None``
  draws ``cumsum / k`` after the k-th scored episode. (The paper's code divides the total by
  ``e + 1`` where its counter ``e`` is already k, i.e. by k + 1: an off-by-one that lowers its
  early points, k / (k + 1) of the mean, which the course does not copy.) A trailing mean over the last ``window``
  episodes (``window=100``) shows the recent level instead and is not the paper's curve;
  :func:`plot_fig6` draws the two side by side, each labelled;
- :func:`plot_overview` / :func:`plot_overviews` (Fig. 7/8): one run's per-episode scores and
  running average, and cl1 beside norm8;
- :func:`plot_modE_quant` (Fig. 9): modified ε-greedy and quantile sampling against cl1;
- :func:`plot_differences`: a forest plot of each variant's gain over cl1 and its probability of
  improvement, with CIs: the figure that answers "does norm8 beat the plain DQN?".

Inputs are plain numbers: ``run_scores`` maps a configuration name to its run scores (one
number per seed: the mean episode length over the run's scored episodes), ``run_scored`` maps
it to the list of each run's ``scored`` arrays (the scores of its scored episodes). The bar
figures also take the rows of :func:`dqn_lessons.stats.summarise`. Every function returns a
``Figure`` and never calls ``plt.show()``; close the figures you do not show.

>>> import matplotlib.pyplot as plt
>>> fig = plot_average_scores({"cl1": [236.0, 250.0, 241.0], "norm8": [279.0, 262.0, 255.0]},
...                           n_resamples=500)
>>> fig.axes[0].get_ylabel()
'average score (steps per scored episode)'
>>> "3 seeds" in fig.axes[0].get_title()
True
>>> plt.close("all")
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from scipy import stats as _scipy_stats

from dqn_lessons.plots.training import plot_scores, running_mean
from dqn_lessons.seeding import SeedLike
from dqn_lessons.stats import Row, summarise
from dqn_lessons.validation import check_int, check_real
from dqn_lessons.verdicts import verdicts_of_rows

__all__ = [
    "CONFIG_COLOURS",
    "PAPER_REPORTED",
    "plot_average_scores",
    "plot_differences",
    "plot_fig6",
    "plot_modE_quant",
    "plot_overview",
    "plot_overviews",
    "plot_running_average",
    "running_average_band",
]

PAPER_REPORTED = MappingProxyType(
    {
        # Fig. 5 ("Bar plot of the average scores"): one run per configuration (seed 7 for the
        # environment and the random actions; network weights and ε draws not seeded).
        "fig5": MappingProxyType(
            {"cl1": 236.0, "rec4": 226.0, "rec8": 265.0, "norm4": 260.0, "norm8": 279.0}
        ),
        # Fig. 9 ("Modified E-Greedy and Quantiles Sampling"): separate runs, with their own
        # plain-DQN run ("original" in the paper, cl1 here).
        "fig9": MappingProxyType({"cl1": 265.0, "modE": 215.0, "quant": 253.0}),
    }
)
"""The paper's reported average scores, read off its Fig. 5 and Fig. 9, by figure.

Pass ``PAPER_REPORTED["fig5"]`` or ``PAPER_REPORTED["fig9"]`` as ``paper_values``. The two
plain-DQN runs (236 in Fig. 5, 265 in Fig. 9) differ by as much as norm8's gain.
"""

CONFIG_COLOURS = MappingProxyType(
    {
        "cl1": "tab:gray",
        "modE": "tab:olive",
        "modE_text": "tab:brown",
        "quant": "tab:cyan",
        "rec4": "tab:orange",
        "rec8": "tab:red",
        "norm4": "tab:blue",
        "norm8": "tab:purple",
        "per": "tab:green",
    }
)
"""One colour per paper configuration, the same in every figure (others cycle through tab10)."""

_AVERAGE_SCORE = "average score (steps per scored episode)"


# --------------------------------------------------------------------------- helpers


def _colour(name: str, index: int) -> str:
    return CONFIG_COLOURS.get(name, f"C{index % 10}")


def _seed_text(counts: Sequence[int]) -> str:
    """``"1 seed"``, ``"10 seeds"`` or ``"4–10 seeds"`` for the run counts of the configs."""
    low, high = min(counts), max(counts)
    if low == high:
        return f"{low} seed" + ("s" if low != 1 else "")
    return f"{low}–{high} seeds"


def _figure_axes(ax: Axes | None, figsize: tuple[float, float]) -> tuple[Figure, Axes]:
    if ax is not None:
        return ax.figure, ax
    fig, ax = plt.subplots(figsize=figsize, layout="constrained")
    return fig, ax


def _as_rows(
    data, baseline: str | None, confidence: float, n_resamples: int, seed: SeedLike
) -> list[Row]:
    """Rows of :func:`~dqn_lessons.stats.summarise` from rows or from ``{config: run scores}``."""
    if isinstance(data, Mapping):
        if not data:
            raise ValueError("data must be a non-empty mapping {config name: run scores}")
        if baseline is not None and baseline not in data:
            baseline = None
        return summarise(
            data, baseline=baseline, confidence=confidence, n_resamples=n_resamples, seed=seed
        )
    rows = list(data) if isinstance(data, Sequence) and not isinstance(data, str) else None
    if not rows or not all(isinstance(row, Row) for row in rows):
        raise ValueError(
            "data must be the rows of dqn_lessons.stats.summarise or a non-empty mapping "
            f"{{config name: run scores}}, got {data!r}"
        )
    return rows


def _ordered(names: Sequence[str], order: Sequence[str] | None, what: str) -> list[str]:
    """``order`` (checked against ``names``) or ``names`` as given."""
    if order is None:
        return list(names)
    if isinstance(order, str):
        raise ValueError(f"order must be a sequence of config names, got {order!r}")
    missing = [name for name in order if name not in names]
    if missing:
        raise ValueError(f"order names configs not in {what}: {missing}; known: {list(names)}")
    if not order:
        raise ValueError("order must name at least one config")
    return list(order)


def _check_window(window) -> int | None:
    if window is None:
        return None
    return check_int("window", window, 1)


def _check_run(name: str, scored) -> np.ndarray:
    try:
        run = np.asarray(scored, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a 1-D array of episode scores") from None
    if run.ndim != 1 or run.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D array of scores, got shape {run.shape}")
    if not np.isfinite(run).all():
        raise ValueError(f"{name} must be finite (no NaN or infinite scores)")
    return run


def _running(run: np.ndarray, window: int | None) -> np.ndarray:
    """Trailing mean over ``window`` episodes, or the cumulative mean when ``window`` is None."""
    if window is None:
        return np.cumsum(run) / np.arange(1, run.size + 1)
    return running_mean(run, window)


# --------------------------------------------------------------------------- Fig. 5 and 9


def _draw_bars(ax: Axes, rows: Sequence[Row], paper_values: Mapping[str, float] | None) -> None:
    """Bars of the mean with CI error bars, a dot per run, optional paper markers."""
    positions = np.arange(len(rows))
    for i, row in enumerate(rows):
        colour = _colour(row.config, i)
        error = None
        if row.mean_ci is not None:
            # A BCa interval need not be centred on the estimate; clip so the bars stay valid.
            error = [[max(0.0, row.mean - row.mean_ci[0])], [max(0.0, row.mean_ci[1] - row.mean)]]
        ax.bar(
            i,
            row.mean,
            width=0.6,
            color=colour,
            alpha=0.55,
            yerr=error,
            capsize=6,
            error_kw={"elinewidth": 1.5, "ecolor": "black"},
            label=f"mean and {row.confidence * 100:g} % CI" if i == 0 else None,
        )
        # Runs as dots, spread evenly across the bar (no random jitter).
        offsets = np.linspace(-0.2, 0.2, row.n) if row.n > 1 else np.zeros(1)
        ax.scatter(
            i + offsets,
            row.scores,
            s=16,
            color="black",
            alpha=0.7,
            zorder=3,
            label="one run (seed)" if i == 0 else None,
        )
    if paper_values:
        shown = [
            (i, paper_values[row.config])
            for i, row in enumerate(rows)
            if row.config in paper_values
        ]
        if shown:
            xs, ys = zip(*shown, strict=True)
            ax.scatter(
                xs,
                ys,
                marker="D",
                s=60,
                facecolor="white",
                edgecolor="crimson",
                linewidth=2,
                zorder=4,
                label="paper (a single run)",
            )
    ax.set_xticks(positions, [f"{row.config}\n{row.mean:.0f}" for row in rows])
    ax.set_xlabel("configuration and its mean score")
    ax.set_ylabel(_AVERAGE_SCORE)
    ax.set_ylim(bottom=0)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=3, fontsize=8)


def plot_average_scores(
    data,
    order: Sequence[str] | None = None,
    paper_values: Mapping[str, float] | None = None,
    ax: Axes | None = None,
    title: str | None = None,
    confidence: float = 0.95,
    n_resamples: int = 10_000,
    seed: SeedLike = 0,
) -> Figure:
    """Fig. 5 re-drawn: the average score per configuration with its confidence interval.

    Each bar is the mean of the configuration's run scores, its error bar the bootstrap CI of
    :func:`dqn_lessons.stats.mean_ci` (none for a single run), each dot one run.

    Args:
        data: the rows of :func:`dqn_lessons.stats.summarise`, or ``{config: (n,) run scores}``
            (then summarised here with ``confidence``, ``n_resamples`` and ``seed``).
        order: the configs to draw, left to right (default: all, in the order given).
        paper_values: ``{config: score}`` drawn as diamonds, e.g. ``PAPER_REPORTED["fig5"]``.
        ax: the Axes to draw on (a new figure if None).
        title: the title (default: the figure's name, the CI level and the seed count).
        confidence: CI level when ``data`` is a mapping.
        n_resamples: bootstrap resamples when ``data`` is a mapping.
        seed: bootstrap seed when ``data`` is a mapping.

    Returns:
        The Figure.

    Raises:
        ValueError: for bad ``data``, or ``order`` naming a config not in ``data``.
    """
    rows = _as_rows(data, None, confidence, n_resamples, seed)
    by_name = {row.config: row for row in rows}
    rows = [by_name[name] for name in _ordered(list(by_name), order, "data")]
    fig, ax = _figure_axes(ax, (max(6.0, 1.1 * len(rows) + 2.0), 5.0))
    _draw_bars(ax, rows, paper_values)
    if title is None:
        title = (
            "Fig. 5 re-drawn: average score per configuration\n"
            f"mean and {rows[0].confidence * 100:g} % bootstrap CI over "
            f"{_seed_text([row.n for row in rows])}"
        )
    ax.set_title(title)
    return fig


def plot_modE_quant(
    data,
    order: Sequence[str] = ("cl1", "modE", "quant"),
    paper_values: Mapping[str, float] | None = None,
    ax: Axes | None = None,
    confidence: float = 0.95,
    n_resamples: int = 10_000,
    seed: SeedLike = 0,
) -> Figure:
    """Fig. 9 re-drawn: modified ε-greedy and quantile sampling against the plain DQN.

    The same bars, CIs and dots as :func:`plot_average_scores`, for ``order`` only.

    Args:
        data: the rows of :func:`dqn_lessons.stats.summarise`, or ``{config: (n,) run scores}``
            holding at least the configs of ``order``.
        order: the configs to draw (default cl1, modE, quant).
        paper_values: e.g. ``PAPER_REPORTED["fig9"]`` (the paper's separate runs).
        ax: the Axes to draw on (a new figure if None).
        confidence: CI level when ``data`` is a mapping.
        n_resamples: bootstrap resamples when ``data`` is a mapping.
        seed: bootstrap seed when ``data`` is a mapping.

    Returns:
        The Figure.

    Raises:
        ValueError: for bad ``data`` or a config of ``order`` missing from it.
    """
    order = list(order)
    if isinstance(data, Mapping):
        missing = [name for name in order if name not in data]
        if missing:
            raise ValueError(f"data is missing the configs {missing} (order is {order})")
        data = {name: data[name] for name in order}
    rows = _as_rows(data, None, confidence, n_resamples, seed)
    seeds = _seed_text([row.n for row in rows if row.config in order] or [row.n for row in rows])
    return plot_average_scores(
        rows,
        order=order,
        paper_values=paper_values,
        ax=ax,
        title=(
            "Fig. 9 re-drawn: modified ε-greedy (modE)\nand quantile sampling (quant) against cl1\n"
            f"mean and {rows[0].confidence * 100:g} % bootstrap CI over {seeds}"
        ),
    )


# --------------------------------------------------------------------------- Fig. 6


def running_average_band(
    runs: Sequence[np.ndarray], window: int | None = 100, confidence: float = 0.95
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The mean over seeds of the runs' running averages, with a t-interval per episode.

    Each run's running average (:func:`dqn_lessons.plots.training.running_mean`, or the
    cumulative mean when ``window`` is None) is cut to the length of the shortest run, so
    every point averages the same seeds (a run that hit its step cap has fewer scored
    episodes; a NaN-aware mean would instead change the seeds, and so the curve, along the
    x axis). At each episode the band is ``mean ± t(n−1) · sd / √n`` over the ``n`` seeds: a
    bootstrap per episode would be slow and the running averages are near normal. With one run
    the band has zero width.

    Args:
        runs: one ``(N_i,)`` array of scored-episode scores per seed (``N_i`` >= 1).
        window: episodes in the running average, or None for the average so far.
        confidence: the band's level, in (0, 1).

    Returns:
        ``(mean, low, high)``, each ``(min N_i,)`` float64, without NaN.

    Raises:
        ValueError: for no runs, an empty or non-finite run, a bad window or confidence.

    >>> mean, low, high = running_average_band([np.array([1, 3]), np.array([3, 5, 9])], window=1)
    >>> mean.tolist(), bool((low <= mean).all() and (mean <= high).all())
    ([2.0, 4.0], True)
    """
    window = _check_window(window)
    check_real("confidence", confidence, 0.0, 1.0, low_open=True, high_open=True)
    if isinstance(runs, np.ndarray) and runs.ndim == 1:
        raise ValueError("runs must be a list of 1-D score arrays (one per seed), got one array")
    runs = [_check_run(f"runs[{i}]", run) for i, run in enumerate(runs)]
    if not runs:
        raise ValueError("runs must hold at least one run")
    length = min(run.size for run in runs)
    curves = np.stack([_running(run, window)[:length] for run in runs])
    mean = curves.mean(axis=0)
    if len(runs) < 2:
        return mean, mean.copy(), mean.copy()
    quantile = _scipy_stats.t.ppf((1.0 + confidence) / 2.0, df=len(runs) - 1)
    half = quantile * curves.std(axis=0, ddof=1) / np.sqrt(len(runs))
    return mean, mean - half, mean + half


def plot_running_average(
    run_scored: Mapping[str, Sequence[np.ndarray]],
    window: int | None = 100,
    order: Sequence[str] | None = None,
    confidence: float = 0.95,
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """The average score through the scored episodes, over seeds (``window=None``: Fig. 6).

    One line per configuration (the mean over its seeds) with a shaded t-interval band; see
    :func:`running_average_band` for how unequal run lengths and the band are handled. With
    ``window=None`` each run's curve is its cumulative average (the mean of its scored episodes
    so far), which is what the paper's Fig. 6 plots; with a window it is a trailing mean, and
    the default title says it is not the paper's curve.

    Args:
        run_scored: ``{config: [each run's (N_i,) scored-episode scores]}``.
        window: episodes in a trailing mean, or None for the cumulative average so far (the
            paper's Fig. 6, whose last value is the run score).
        order: the configs to draw (default: all, in the order given).
        confidence: the band's level, in (0, 1).
        ax: the Axes to draw on (a new figure if None).
        title: the title (default: the figure's name, the band and the seed count).

    Returns:
        The Figure.

    Raises:
        ValueError: for an empty mapping, a config without runs, an empty or non-finite run,
            an ``order`` naming an unknown config, or a bad window or confidence.
    """
    if not isinstance(run_scored, Mapping) or not run_scored:
        raise ValueError("run_scored must be a non-empty mapping {config: [scored arrays]}")
    window = _check_window(window)
    names = _ordered(list(run_scored), order, "run_scored")
    fig, ax = _figure_axes(ax, (8.0, 4.5))
    counts, truncated = [], False
    for i, name in enumerate(names):
        runs = list(run_scored[name])
        if not runs:
            raise ValueError(f"run_scored[{name!r}] holds no runs")
        checked = [_check_run(f"run_scored[{name!r}][{j}]", run) for j, run in enumerate(runs)]
        mean, low, high = running_average_band(checked, window, confidence)
        truncated |= any(run.size > mean.size for run in checked)
        episodes = np.arange(1, mean.size + 1)
        colour = _colour(name, i)
        ax.plot(episodes, mean, color=colour, lw=1.8, label=f"{name} ({len(runs)})")
        ax.fill_between(episodes, low, high, color=colour, alpha=0.2, lw=0)
        counts.append(len(runs))
    ax.set_xlabel("scored episode (after ε reached its minimum)")
    ax.set_ylabel(
        "cumulative average score so far (steps)"
        if window is None
        else f"trailing mean score, last {window} episodes (steps)"
    )
    ax.legend(title="config (seeds)", fontsize=8, loc="best")
    if title is None:
        note = ", runs cut to the shortest" if truncated else ""
        head = (
            "Fig. 6 re-drawn: cumulative average score (the paper's curve)"
            if window is None
            else f"Trailing mean over {window} scored episodes (not the paper's Fig. 6 curve)"
        )
        title = (
            f"{head}\nmean and {confidence * 100:g} % t-interval over {_seed_text(counts)}{note}"
        )
    ax.set_title(title)
    return fig


def plot_fig6(
    run_scored: Mapping[str, Sequence[np.ndarray]],
    window: int = 100,
    order: Sequence[str] | None = None,
    confidence: float = 0.95,
) -> Figure:
    """Fig. 6 as the paper drew it (cumulative average), beside a trailing mean.

    Left: each configuration's cumulative average score through its scored episodes, mean over
    seeds with a t-band (the paper's Fig. 6 plots this, one run per configuration; after the
    k-th scored episode this draws ``cumsum / k``, where the paper's code divides by k + 1).
    Right: the trailing mean over the
    last ``window`` scored episodes, which shows where a run is *now* rather than how it has
    done so far. Same colours, same seeds.

    Args:
        run_scored: ``{config: [each run's (N_i,) scored-episode scores]}``.
        window: episodes in the trailing mean of the right panel (an int >= 1).
        order: the configs to draw (default: all, in the order given).
        confidence: the bands' level, in (0, 1).

    Returns:
        The Figure, two Axes sharing the y axis.

    Raises:
        ValueError: as :func:`plot_running_average`, or a ``window`` that is not an int >= 1.

    >>> fig = plot_fig6({"cl1": [np.array([1.0, 3.0, 5.0])]}, window=2)
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['cumulative average score so far (steps)', 'trailing mean score, last 2 episodes (steps)']
    >>> plt.close("all")
    """
    window = _check_window(window)
    if window is None:
        raise ValueError("window must be an int >= 1 (the right panel's trailing mean), got None")
    fig, (left, right) = plt.subplots(1, 2, figsize=(13.0, 4.6), sharey=True, layout="constrained")
    plot_running_average(
        run_scored,
        window=None,
        order=order,
        confidence=confidence,
        ax=left,
        title="The paper's Fig. 6: cumulative average (mean of the scored episodes so far)",
    )
    plot_running_average(
        run_scored,
        window=window,
        order=order,
        confidence=confidence,
        ax=right,
        title=f"Beside it: trailing mean of the last {window} scored episodes",
    )
    right.tick_params(labelleft=True)
    counts = [len(list(run_scored[name])) for name in (order or list(run_scored))]
    fig.suptitle(
        f"Fig. 6 re-drawn over {_seed_text(counts)}: mean over seeds, {confidence * 100:g} % t-band"
    )
    return fig


# --------------------------------------------------------------------------- Fig. 7/8


def plot_overview(
    scored,
    window: int = 100,
    label: str | None = None,
    title: str | None = None,
    ax: Axes | None = None,
) -> Figure:
    """Fig. 7/8 re-drawn: one run's per-episode scores, running average and run score.

    Args:
        scored: ``(N,)`` the scores of the run's scored episodes.
        window: episodes in the running average.
        label: names the run in the title and legend, e.g. ``"cl1, seed 3"``.
        title: the title (default: the run, "1 seed", its episode count and run score).
        ax: the Axes to draw on (a new figure if None).

    Returns:
        The Figure.

    Raises:
        ValueError: for an empty or non-finite ``scored`` or a bad ``window``.
    """
    run = _check_run("scored", scored)
    window = _check_window(window)
    if window is None:
        raise ValueError("window must be an int >= 1, got None")
    fig, ax = _figure_axes(ax, (8.0, 4.0))
    plot_scores(run, window=window, ax=ax)
    ax.axhline(run.mean(), color="black", ls="--", lw=1.0, label=f"run score {run.mean():.1f}")
    ax.set_xlabel("scored episode")
    ax.set_ylabel("score (episode length, steps)")
    ax.legend(loc="upper left", fontsize=8)
    if title is None:
        name = label or "one run"
        title = f"Overview of {name} (1 seed): {run.size} scored episodes"
    ax.set_title(title)
    return fig


def plot_overviews(
    run_a,
    run_b,
    labels: tuple[str, str] = ("cl1", "norm8"),
    window: int = 100,
) -> Figure:
    """Fig. 7 and 8 side by side: the overview of two runs (by default cl1 and norm8).

    Args:
        run_a: ``(N,)`` scored-episode scores of the first run.
        run_b: ``(M,)`` scored-episode scores of the second run.
        labels: names of the two runs, e.g. ``("cl1, seed 0", "norm8, seed 0")``.
        window: episodes in the running averages.

    Returns:
        The Figure, with two Axes sharing the y axis.

    Raises:
        ValueError: as :func:`plot_overview`, or ``labels`` not two names.
    """
    if isinstance(labels, str) or len(labels) != 2:
        raise ValueError(f"labels must be two names, got {labels!r}")
    fig, axes = plt.subplots(1, 2, figsize=(12.0, 4.0), sharey=True, layout="constrained")
    for ax, run, label in zip(axes, (run_a, run_b), labels, strict=True):
        plot_overview(run, window=window, label=label, ax=ax)
    axes[1].set_ylabel("")
    axes[1].tick_params(labelleft=True)
    fig.suptitle(f"Fig. 7/8 re-drawn: overview of {labels[0]} and {labels[1]} (1 seed each)")
    return fig


# --------------------------------------------------------------------------- differences

VERDICT_COLOURS = {
    "better": "tab:green",
    "worse": "tab:red",
    "no better": "tab:blue",
    "cannot tell": "tab:gray",
}
"""The colour of each outcome of :func:`dqn_lessons.verdicts.decide_pairs` in every figure."""


def plot_differences(
    data,
    baseline: str = "cl1",
    confidence: float = 0.95,
    n_resamples: int = 10_000,
    seed: SeedLike = 0,
    verdicts=None,
) -> Figure:
    """A forest plot: each variant's gain over the baseline and its probability of improvement.

    Left, the difference of mean run scores (variant − baseline) with its two-sample bootstrap
    CI; right, the probability that a run of the variant beats a run of the baseline, with
    its CI. The colour is the comparison's verdict by the course's one rule
    (:mod:`dqn_lessons.verdicts`), the same in both panels: green "better", red "worse", blue
    "no better" (by more than the margin), grey "cannot tell". It is not read off either
    interval: an interval clear of 0 can still be "cannot tell" once the family is corrected.

    Args:
        data: the rows of :func:`dqn_lessons.stats.summarise` (made with a baseline), or
            ``{config: (n,) run scores}`` (then summarised here against ``baseline``).
        baseline: the baseline when ``data`` is a mapping.
        confidence: CI level when ``data`` is a mapping.
        n_resamples: bootstrap resamples when ``data`` is a mapping.
        seed: bootstrap seed when ``data`` is a mapping.
        verdicts: :func:`dqn_lessons.verdicts.planned_verdicts` over every run loaded (default:
            :func:`dqn_lessons.verdicts.verdicts_of_rows` of the rows).

    Returns:
        The Figure, with two Axes.

    Raises:
        ValueError: for bad ``data``, a ``baseline`` not in it, or no variant to compare.
    """
    if isinstance(data, Mapping) and baseline not in data:
        raise ValueError(f"baseline must be one of {list(data)}, got {baseline!r}")
    rows = _as_rows(data, baseline, confidence, n_resamples, seed)
    variants = [row for row in rows if row.difference is not None]
    if not variants:
        raise ValueError(
            "data has no variant compared with a baseline "
            "(summarise(..., baseline='cl1') with at least two configs)"
        )
    base = variants[0].baseline
    base_n = next((row.n for row in rows if row.config == base), None)
    if verdicts is None:
        verdicts = verdicts_of_rows(rows)
    fig, (left, right) = plt.subplots(
        1, 2, figsize=(10.0, 0.6 * len(variants) + 2.2), sharey=True, layout="constrained"
    )
    positions = np.arange(len(variants))
    panels = (
        (left, "difference", "difference_ci", 0.0),
        (right, "improvement", "improvement_ci", 0.5),
    )
    for ax, field, ci_field, null in panels:
        for y, row in zip(positions, variants, strict=True):
            value, ci = getattr(row, field), getattr(row, ci_field)
            verdict = verdicts.get((row.config, row.baseline))
            colour = VERDICT_COLOURS[verdict.outcome] if verdict else "tab:gray"
            error = None
            if ci is not None:
                error = [[max(0.0, value - ci[0])], [max(0.0, ci[1] - value)]]
            ax.errorbar(value, y, xerr=error, fmt="o", color=colour, capsize=5, ms=7, lw=2)
            ax.annotate(
                f"{value:+.1f}" if field == "difference" else f"{value:.2f}",
                (value, y),
                xytext=(0, 7),
                textcoords="offset points",
                ha="center",
                fontsize=8,
            )
        ax.axvline(null, color="black", lw=1.0, ls="--")
    left.set_yticks(positions, [row.config for row in variants])
    left.invert_yaxis()
    left.set_ylabel("configuration")
    left.set_xlabel(f"mean score − {base} (steps)")
    right.set_xlabel(f"probability of improvement over {base}")
    right.set_xlim(-0.03, 1.03)
    left.set_title(f"difference of means, {variants[0].confidence * 100:g} % CI (BCa)")
    handles = [
        plt.Line2D([], [], color=colour, marker="o", ls="", label=outcome)
        for outcome, colour in VERDICT_COLOURS.items()
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=4, fontsize=8, title="verdict")
    right.set_title("P(a run beats a baseline run)")
    counts = [row.n for row in variants] + ([base_n] if base_n is not None else [])
    fig.suptitle(
        f"Does a variant beat {base}? Gains over {base} with bootstrap CIs, "
        f"{_seed_text(counts)} per config"
    )
    return fig
