"""Lesson 11's figures: the memories on three tasks, on one normalised scale.

Every plotting function returns a ``Figure`` and never calls ``plt.show()``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from dqn_lessons.config import BEYOND_MEMORIES
from dqn_lessons.stats import Row
from dqn_lessons.verdicts import verdicts_of_rows

__all__ = ["plot_task_summary"]


def _memory(name: str) -> str:
    return name.partition("_")[2]


def plot_task_summary(rows_by_task: Mapping[str, Sequence[Row]], verdicts=None) -> Figure:
    """Left: each memory's mean normalised score per task with its CI (0 = random policy,
    1 = solved). Right: its difference to the uniform memory of the same task, with the
    two-sample CI, in the memory's colour; "better" or "worse" marks the comparison's verdict
    by the course's one rule (:mod:`dqn_lessons.verdicts`: each task's memories are one family),
    no mark "cannot tell". The mark is the verdict's, not the interval's.

    Args:
        rows_by_task: :func:`dqn_lessons.tasks.summarise_tasks` with ``normalised=True``.
        verdicts: :func:`dqn_lessons.verdicts.planned_verdicts` over every run loaded (default:
            :func:`dqn_lessons.verdicts.verdicts_of_rows` of all the rows).

    Raises:
        ValueError: if there is no row at all.
    """
    tasks = [task for task, rows in rows_by_task.items() if rows]
    if not tasks:
        raise ValueError("rows_by_task must hold at least one task with rows")
    if verdicts is None:
        verdicts = verdicts_of_rows([row for task in tasks for row in rows_by_task[task]])
    memories = [
        m
        for m in BEYOND_MEMORIES
        if any(_memory(r.config) == m for t in tasks for r in rows_by_task[t])
    ]
    width = 0.8 / len(memories)
    colours = plt.get_cmap("tab10")
    fig, (left, right) = plt.subplots(1, 2, figsize=(12.0, 4.6), layout="constrained")
    labelled: set[str] = set()
    for j, memory in enumerate(memories):
        for i, task in enumerate(tasks):
            row = next((r for r in rows_by_task[task] if _memory(r.config) == memory), None)
            if row is None:
                continue
            x = i - 0.4 + (j + 0.5) * width
            label = None if memory in labelled else memory
            labelled.add(memory)
            error = None
            if row.mean_ci is not None:
                error = [[row.mean - row.mean_ci[0]], [row.mean_ci[1] - row.mean]]
            left.errorbar(
                x, row.mean, yerr=error, fmt="o", color=colours(j), capsize=3, label=label
            )
            left.scatter(np.full(row.n, x), row.scores, s=6, color=colours(j), alpha=0.35)
            if row.difference is None:
                continue
            error = None
            decided = verdicts.of(row.config, row.baseline)
            verdict = decided.outcome if decided and decided.outcome in ("better", "worse") else ""
            if row.difference_ci is not None:
                low, high = row.difference_ci
                error = [[row.difference - low], [high - row.difference]]
            right.errorbar(x, row.difference, yerr=error, fmt="o", color=colours(j), capsize=3)
            if verdict:  # the seeds support a difference: say which
                right.annotate(
                    verdict,
                    (x, row.difference),
                    xytext=(4, 0),
                    textcoords="offset points",
                    fontsize=7,
                    color="tab:green" if verdict == "better" else "tab:red",
                )
    for ax in (left, right):
        ax.set_xticks(range(len(tasks)), tasks)
        ax.set_xlim(-0.5, len(tasks) - 0.5)
    left.axhline(0.0, color="black", lw=0.8, ls=":")
    left.axhline(1.0, color="black", lw=0.8, ls="--")
    left.set_ylabel("normalised score (0 = random policy, 1 = solved)")
    left.set_title("mean over seeds, 95 % CI (dots: runs)")
    left.legend(title="memory", fontsize=8, ncols=2)
    right.axhline(0.0, color="black", lw=1.0, ls="--")
    right.set_ylabel("memory − uniform (normalised score)")
    right.set_title("difference to the uniform memory, 95 % CI")
    counts = sorted({r.n for t in tasks for r in rows_by_task[t]})
    seeds = f"{counts[0]}" if len(counts) == 1 else f"{counts[0]}–{counts[-1]}"
    fig.suptitle(f"Do diverse memories help beyond CartPole? {seeds} seeds per (task, memory)")
    return fig
