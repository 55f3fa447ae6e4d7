"""Lesson 10's study: the memories of the paper on three other control tasks.

Each task of :data:`TASKS` is trained with the RL Baselines3 Zoo's tuned DQN
(:func:`~dqn_lessons.config.zoo_config`), and only the replay memory changes
(:data:`~dqn_lessons.config.BEYOND_MEMORIES`). A run's score is the mean return of its last
100 episodes. Scores of different tasks are not comparable as they are (Acrobot's best is
about −60, LunarLander's above 200), so the summary puts them on one scale:

.. math::  \\text{normalised} = \\frac{\\text{score} - \\text{random}}{\\text{solved} - \\text{random}}

0 is a uniformly random policy (measured here: :func:`random_policy_score`), 1 is
gymnasium's ``reward_threshold`` for the task — the score at which it counts as "solved".

:func:`summarise_tasks` gives, per task, the rows of :func:`dqn_lessons.stats.summarise`
(bootstrap CIs of the mean and IQM, the difference to the uniform memory, the probability of
improvement); :func:`write_tasks_report` writes them as ``table.md`` with the summary figure
(``python -m dqn_lessons report results/beyond``; the figure is drawn by the function it is
given: this module imports nothing from :mod:`dqn_lessons.plots`). :func:`write_follow_up_report` does the same
for the learning-rate follow-up (:data:`~dqn_lessons.config.SLOW_PER_CONFIGS`,
``results/slow_per``).
"""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

from .config import BEYOND_MEMORIES, SLOW_PER_CONFIGS, SLOW_PER_FACTOR, ZOO_SOURCE
from .envs import make_env
from .seeding import as_generator, child_seed
from .stats import COLLAPSED, COLLAPSED_NOTE, Row, format_table, summarise
from .validation import check_int
from .verdicts import (
    FOLLOW_UP_FAMILY,
    TASK_FAMILIES,
    family_summary,
    planned_verdicts,
    seed_scores_of,
)

__all__ = [
    "FOLLOW_UP_CONFIGS",
    "TASKS",
    "Task",
    "describe_seeds",
    "normalise",
    "random_policy_score",
    "split_name",
    "summarise_tasks",
    "task_verdict_lines",
    "write_follow_up_report",
    "write_tasks_report",
]


@dataclass(frozen=True)
class Task:
    """One task of lesson 10."""

    short: str
    """The prefix of its config names (``acrobot`` in ``acrobot_norm8``)."""
    env_id: str
    """Its gymnasium id."""
    rare: str
    """The rare, informative experience a diverse memory might keep (lesson 10's question)."""

    @property
    def solved(self) -> float:
        """gymnasium's ``reward_threshold``: the score at which the task counts as solved."""
        return float(gym.spec(self.env_id).reward_threshold)


TASKS: dict[str, Task] = {
    "acrobot": Task(
        "acrobot", "Acrobot-v1", "the few swings that lift the tip above the bar (reward 0)"
    ),
    "mountaincar": Task(
        "mountaincar", "MountainCar-v0", "the rare episodes that reach the flag on the hill"
    ),
    "lunarlander": Task(
        "lunarlander", "LunarLander-v3", "the landings (+100) among many crashes (−100)"
    ),
}
"""Lesson 10's tasks, by the prefix of their config names."""


def split_name(name: str) -> tuple[str, str]:
    """``"lunarlander_norm8_std"`` → ``("lunarlander", "norm8_std")``.

    Raises:
        ValueError: for a name that is not ``<task>_<memory>`` of lesson 10.
    """
    task, _, memory = name.partition("_")
    if task not in TASKS or memory not in BEYOND_MEMORIES:
        raise ValueError(
            f"name must be <task>_<memory> with task in {tuple(TASKS)} and memory in "
            f"{tuple(BEYOND_MEMORIES)}, got {name!r}"
        )
    return task, memory


@functools.cache
def random_policy_score(env_id: str, episodes: int = 100, seed: int = 0) -> float:
    """Mean return of a uniformly random policy over ``episodes`` seeded episodes.

    The zero of the normalised score. Seeded, so the same every time (Acrobot ≈ −499,
    MountainCar −200, LunarLander ≈ −163 with the defaults).
    """
    check_int("episodes", episodes, 1)
    rng = as_generator(seed)
    env = make_env(env_id)
    env.reset(seed=child_seed(rng))
    env.action_space.seed(child_seed(rng))
    returns = []
    for _ in range(episodes):
        total, done = 0.0, False
        while not done:
            _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
        env.reset()
    env.close()
    return float(np.mean(returns))


def normalise(score, task: str):
    """``score`` (a number or an array) on the 0 = random, 1 = solved scale of ``task``.

    >>> float(normalise(-200.0, "mountaincar")), float(normalise(-110.0, "mountaincar"))
    (0.0, 1.0)
    """
    if task not in TASKS:
        raise ValueError(f"task must be one of {tuple(TASKS)}, got {task!r}")
    zero, one = random_policy_score(TASKS[task].env_id), TASKS[task].solved
    return (np.asarray(score, dtype=np.float64) - zero) / (one - zero)


def summarise_tasks(
    run_scores: Mapping[str, np.ndarray], normalised: bool = False, **kwargs
) -> dict[str, list[Row]]:
    """Per task, the :func:`~dqn_lessons.stats.summarise` rows of its memories against
    ``<task>_uniform`` (or without a comparison when the uniform memory has no runs).

    Args:
        run_scores: ``{config name: (n,) run scores}`` of lesson-10 configs
            (:meth:`dqn_lessons.experiments.Results.scores`).
        normalised: summarise the normalised scores (:func:`normalise`) instead.
        kwargs: passed to ``summarise`` (``confidence``, ``n_resamples``, ``seed``).

    Returns:
        ``{task: rows}``, tasks in :data:`TASKS` order, memories in
        :data:`~dqn_lessons.config.BEYOND_MEMORIES` order.
    """
    by_task: dict[str, dict[str, np.ndarray]] = {}
    for name in run_scores:
        split_name(name)  # validates
    for task in TASKS:
        names = [f"{task}_{m}" for m in BEYOND_MEMORIES if f"{task}_{m}" in run_scores]
        if names:
            by_task[task] = {
                n: normalise(run_scores[n], task) if normalised else np.asarray(run_scores[n])
                for n in names
            }
    out = {}
    for task, scores in by_task.items():
        baseline = f"{task}_uniform" if f"{task}_uniform" in scores else None
        out[task] = summarise(scores, baseline=baseline, **kwargs)
    return out


def _task_section(task: str, rows) -> list[str]:
    """A report's lines for one task: its heading (random policy, solved score) and table."""
    spec = TASKS[task]
    return [
        f"## {spec.env_id} (random policy {random_policy_score(spec.env_id):.1f}, "
        f"solved at {spec.solved:g})",
        "",
        format_table(rows),
        "",
    ]


def _write_table(lines: list[str], out_dir: Path) -> str:
    """Join a report's lines (with the note on collapsed intervals if one is marked), write
    them to ``out_dir / "table.md"`` and return the text."""
    text = "\n".join(lines)
    if COLLAPSED in text:
        text += f"\n{COLLAPSED_NOTE}\n"
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "table.md").write_text(text)
    return text


def write_tasks_report(results, out_dir: str | os.PathLike, plot_summary=None) -> str:
    """Write ``table.md`` (one table per task) to ``out_dir`` and return its text; with
    ``plot_summary``, also ``summary.png``.

    Args:
        results: :func:`dqn_lessons.experiments.load_results` of lesson-10 runs.
        out_dir: the folder to write to (made if missing).
        plot_summary: draws the summary figure, ``plot_summary(rows_by_task, verdicts=...)
            -> Figure`` (:func:`dqn_lessons.plots.tasks.plot_task_summary`, which
            :func:`dqn_lessons.report.write_report` passes: this module computes, the plots
            draw); None: no figure.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    scores = results.scores()
    tables = summarise_tasks(scores)
    runs = sum(len(r) for r in results.values())
    steps = sum(run.steps for rs in results.values() for run in rs)
    lines = [
        f"# Lesson 11: {runs} runs on {len(tables)} tasks ({steps:,} environment steps)",
        "",
        f"Settings: {ZOO_SOURCE}; only the replay memory varies. Run score = mean return of the "
        "run's last 100 episodes; 95 % bootstrap CIs over seeds (BCa); IQM = interquartile "
        "mean; P(better) = probability that a run of the memory beats a run of the uniform "
        "memory on the same task.",
        "",
    ]
    for task, rows in tables.items():
        lines += _task_section(task, rows)
    lines += task_verdict_lines(results)
    text = _write_table(lines, out_dir)
    if plot_summary is None:
        return text
    import matplotlib
    import matplotlib.pyplot as plt

    verdicts = planned_verdicts(seed_scores_of(results), families=TASK_FAMILIES)
    with matplotlib.rc_context({"figure.dpi": 100}):
        figure = plot_summary(summarise_tasks(scores, normalised=True), verdicts=verdicts)
        figure.savefig(out_dir / "summary.png", bbox_inches="tight")
        plt.close(figure)
    return text


def task_verdict_lines(results, follow_up=None) -> list[str]:
    """The verdicts of lesson 10's planned families (:data:`dqn_lessons.verdicts.TASK_FAMILIES`)
    over ``results`` (and the follow-up's runs, when given), as Markdown lines: a heading per
    family, one sentence per comparison."""
    runs = {**results, **(follow_up or {})}
    decided = planned_verdicts(seed_scores_of(runs), families=TASK_FAMILIES)
    lines = [
        "## Verdicts",
        "",
        "By the one rule of `dqn_lessons/verdicts.py` (results/paper/ANALYSIS_PLAN.md, "
        '"Lesson 10"): a two-sided permutation test of the difference in means, Holm\'s '
        "correction within each family (α = 0.05).",
        "",
    ]
    for family, verdicts in decided.families.items():
        lines += _family_lines(family, verdicts)
    return lines


def _family_lines(family: str, verdicts) -> list[str]:
    """A family's Markdown lines in a report: its summary heading, one sentence a verdict."""
    return [
        f"**{family}** — {family_summary(verdicts)}",
        "",
        *(f"- {verdict.sentence()}" for verdict in verdicts),
        "",
    ]


FOLLOW_UP_CONFIGS = ("lunarlander_uniform", "lunarlander_per", *SLOW_PER_CONFIGS)
"""The configs of the follow-up's four comparisons (:data:`~dqn_lessons.verdicts.FOLLOW_UP_FAMILY`):
the grid's two LunarLander memories at the Zoo's rate and the two at a quarter of it."""


def describe_seeds(results) -> str:
    """The seeds of ``results`` (``{name: runs}``) in words: a range, or a list.

    >>> from types import SimpleNamespace as Run
    >>> describe_seeds({"a": [Run(seed=s) for s in range(10, 20)]})
    'seeds 10–19'
    >>> describe_seeds({"a": [Run(seed=0)], "b": [Run(seed=2), Run(seed=5)]})
    'seeds 0, 2, 5'
    """
    seeds = sorted({run.seed for runs in results.values() for run in runs})
    if seeds and seeds == list(range(seeds[0], seeds[-1] + 1)) and len(seeds) > 2:
        return f"seeds {seeds[0]}–{seeds[-1]}"
    return "seeds " + ", ".join(map(str, seeds))


def write_follow_up_report(results, out_dir: str | os.PathLike) -> str:
    """Write ``table.md`` for the learning-rate follow-up's runs to ``out_dir`` and return it.

    Runs of :data:`~dqn_lessons.config.SLOW_PER_CONFIGS` alone (``results/slow_per``) get one
    table against ``lunarlander_uniform_lr4`` (the same rate) when it has runs; lesson 11 sets
    them beside the grid's, against the grid's uniform memory. A folder that also holds the
    grid's two configs (:data:`FOLLOW_UP_CONFIGS`, ``results/slow_per_fresh``: all four on
    fresh seeds) gets one table against ``lunarlander_uniform`` and the verdicts of
    :data:`~dqn_lessons.verdicts.FOLLOW_UP_FAMILY` over its runs.

    Raises:
        ValueError: if a config is not one of :data:`FOLLOW_UP_CONFIGS`, or none is one of
            ``SLOW_PER_CONFIGS``.
    """
    out_dir = Path(out_dir)
    unknown = sorted(set(results) - set(FOLLOW_UP_CONFIGS))
    if unknown:
        raise ValueError(f"results must hold only configs of {FOLLOW_UP_CONFIGS}, got {unknown}")
    if not set(results) & set(SLOW_PER_CONFIGS):
        raise ValueError(
            f"results must hold runs of one of {tuple(SLOW_PER_CONFIGS)}, got {sorted(results)}"
        )
    scores = results.scores()
    config = next(iter(SLOW_PER_CONFIGS.values()))  # both differ only in the memory
    task = config.name.partition("_")[0]
    runs = sum(len(r) for r in results.values())
    steps = sum(run.steps for rs in results.values() for run in rs)
    if set(results) <= set(SLOW_PER_CONFIGS):
        order = [name for name in SLOW_PER_CONFIGS if name in scores]
        baseline = "lunarlander_uniform_lr4" if "lunarlander_uniform_lr4" in scores else None
        rows = summarise({name: scores[name] for name in order}, baseline=baseline)
        lines = [
            f"# Lesson 11's follow-up: {runs} runs ({steps:,} environment steps)",
            "",
            f"{config.env_id} with the grid's settings ({ZOO_SOURCE}) except the learning "
            f"rate: {config.learning_rate:g}, the Zoo's divided by {SLOW_PER_FACTOR}, as Schaul "
            "et al. (2016) lower it for prioritized replay. The same seeds as results/beyond. "
            "Run score = mean return of the run's last 100 episodes; 95 % bootstrap CIs over "
            "seeds (BCa); P(better) against the uniform memory at the same rate.",
            "",
            *_task_section(task, rows),
        ]
        return _write_table(lines, out_dir)
    order = [name for name in FOLLOW_UP_CONFIGS if name in scores]
    baseline = "lunarlander_uniform" if "lunarlander_uniform" in scores else None
    rows = summarise({name: scores[name] for name in order}, baseline=baseline)
    decided = planned_verdicts(seed_scores_of(results), families=[FOLLOW_UP_FAMILY])
    verdicts = decided.families.get(FOLLOW_UP_FAMILY.name, [])
    lines = [
        f"# Lesson 11's follow-up on {describe_seeds(results)}: {runs} runs ({steps:,} "
        "environment steps)",
        "",
        f"{config.env_id} with the grid's settings ({ZOO_SOURCE}): the grid's uniform and "
        f"prioritized replay at the Zoo's learning rate, and both at {config.learning_rate:g}, "
        f"the Zoo's divided by {SLOW_PER_FACTOR}, as Schaul et al. (2016) lower it for "
        "prioritized replay. Run score = mean return of the run's last 100 episodes; 95 % "
        "bootstrap CIs over seeds (BCa); P(better) against the uniform memory at the Zoo's rate.",
        "",
        *_task_section(task, rows),
        "## Verdicts",
        "",
        "By the one rule of `dqn_lessons/verdicts.py`: a two-sided permutation test of the "
        "difference in means, Holm's correction over the family's comparisons present "
        "(α = 0.05).",
        "",
    ]
    if verdicts:
        lines += _family_lines(FOLLOW_UP_FAMILY.name, verdicts)
    else:
        lines += ["No comparison of the family has runs on both sides.", ""]
    return _write_table(lines, out_dir)
