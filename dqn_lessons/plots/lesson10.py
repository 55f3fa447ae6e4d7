"""Lesson 10's figures and helpers: the three tasks, standardised distances, the results, the
agents playing.

- :data:`TASK_FEATURES`, :data:`TASK_ACTIONS`, :data:`TASK_REWARDS` and :func:`task_overview`:
  what an agent sees, can do and is paid on each task of :data:`dqn_lessons.tasks.TASKS`;
- :func:`random_states` / :func:`plot_feature_shares` / :func:`plot_standardised_clusters`: why a
  raw Euclidean distance lets the widest feature decide, and what dividing by the running
  standard deviation changes;
- :func:`plot_losses`: the squared error and the Huber loss with their gradients;
- :func:`memory_verdicts` and :func:`task_view`: one task's memories against its uniform memory
  (the widget's callback);
- :func:`runs_below_random`, :func:`describe_collapse` and :func:`plot_collapsed_runs`: the runs
  that ended worse than a random policy, and how they got there;
- :func:`plot_score_strip` and :func:`step_size_reading`: any configs of one task side by side,
  and what the learning-rate follow-up says (``SLOW_PER_CONFIGS``; the reading is defined in
  :mod:`dqn_lessons.readings` and re-exported here);
- :func:`short_run_config`, :func:`episode_returns`, :func:`play_episode`,
  :func:`plot_frame_strip`, :func:`plot_training_returns`: a short training run per task, and
  the trained agent playing.

Every plotting function returns a ``Figure`` and never calls ``plt.show()``.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from dqn_lessons.agent import rollout
from dqn_lessons.config import BEYOND_MEMORIES, DQNConfig, zoo_config
from dqn_lessons.envs import make_env
from dqn_lessons.memory import ClusterMemory
from dqn_lessons.readings import FOLLOW_UP, step_size_reading  # re-exported (moved)
from dqn_lessons.seeding import SeedLike, as_generator, child_seed
from dqn_lessons.stats import Row, summarise
from dqn_lessons.tasks import TASKS, normalise, random_policy_score
from dqn_lessons.validation import check_int, check_real
from dqn_lessons.verdicts import Verdicts, planned_verdicts, verdicts_of_rows

from .paper import VERDICT_COLOURS
from .training import running_mean

__all__ = [
    "TASK_ACTIONS",
    "TASK_FEATURES",
    "TASK_REWARDS",
    "describe_collapse",
    "episode_returns",
    "memory_verdicts",
    "play_episode",
    "plot_feature_shares",
    "plot_frame_strip",
    "plot_collapsed_runs",
    "plot_losses",
    "plot_score_strip",
    "plot_standardised_clusters",
    "plot_task_gallery",
    "plot_training_returns",
    "random_states",
    "runs_below_random",
    "short_run_config",
    "FOLLOW_UP",
    "step_size_reading",
    "task_overview",
    "task_view",
]

TASK_FEATURES: dict[str, tuple[str, ...]] = {
    "acrobot": ("cos θ1", "sin θ1", "cos θ2", "sin θ2", "θ1 velocity", "θ2 velocity"),
    "mountaincar": ("position", "velocity"),
    "lunarlander": (
        "x",
        "y",
        "x velocity",
        "y velocity",
        "angle",
        "angular velocity",
        "left leg contact",
        "right leg contact",
    ),
}
"""The observation's features of each task, in order (gymnasium's documentation)."""

TASK_ACTIONS: dict[str, tuple[str, ...]] = {
    "acrobot": ("torque −1 on the middle joint", "no torque", "torque +1"),
    "mountaincar": ("push left", "no push", "push right"),
    "lunarlander": ("do nothing", "fire the left engine", "fire the main engine", "fire the right"),
}
"""What each discrete action does, in action order."""

TASK_REWARDS: dict[str, str] = {
    "acrobot": "−1 per step until the tip swings above the bar (that step ends the episode, 0)",
    "mountaincar": "−1 per step until the car reaches the flag at position ≥ 0.5",
    "lunarlander": (
        "shaped: nearer the pad, slower and level pays; each leg contact +10; the main engine "
        "−0.3 and a side engine −0.03 per frame; +100 for coming to rest, −100 for a crash"
    ),
}
"""How each task pays, in one line."""


def _check_task(task: str) -> str:
    if task not in TASKS:
        raise ValueError(f"task must be one of {tuple(TASKS)}, got {task!r}")
    return task


# ----------------------------------------------------------------------------------------------
# The tasks
# ----------------------------------------------------------------------------------------------


def task_overview(tasks: Sequence[str] = tuple(TASKS)) -> str:
    """A Markdown table: per task its observation, actions, reward, time limit, the random
    policy's score, the "solved" threshold and the rare experience lesson 10 asks about.

    The random policy's score is measured (100 seeded episodes, :func:`random_policy_score`).
    """
    lines = [
        "| task | observation | actions | reward | time limit | random policy | solved at | "
        "the rare, informative experience |",
        "| --- | --- | --- | --- | ---: | ---: | ---: | --- |",
    ]
    for task in tasks:
        spec = TASKS[_check_task(task)]
        env = make_env(spec.env_id)
        try:
            limit = env.spec.max_episode_steps
            features = ", ".join(TASK_FEATURES[task])
            dims = env.observation_space.shape[0]
        finally:
            env.close()
        actions = "; ".join(f"{i}: {a}" for i, a in enumerate(TASK_ACTIONS[task]))
        lines.append(
            f"| {spec.env_id} | {dims} floats: {features} | {actions} | {TASK_REWARDS[task]} | "
            f"{limit} | {random_policy_score(spec.env_id):.1f} | {spec.solved:g} | {spec.rare} |"
        )
    return "\n".join(lines)


def plot_task_gallery(seed: int = 0, random_steps: int = 40, shrink: int = 2) -> Figure:
    """One frame of each task after ``random_steps`` random actions from a seeded reset."""
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    random_steps = check_int("random_steps", random_steps, 0)
    shrink = check_int("shrink", shrink, 1)
    fig, axes = plt.subplots(1, len(TASKS), figsize=(4.2 * len(TASKS), 3.3), layout="constrained")
    rng = as_generator(seed)
    for ax, (task, spec) in zip(axes, TASKS.items(), strict=True):
        env = make_env(spec.env_id, render_mode="rgb_array")
        try:
            env.reset(seed=child_seed(rng))
            env.action_space.seed(child_seed(rng))
            for _ in range(random_steps):
                _, _, terminated, truncated, _ = env.step(env.action_space.sample())
                if terminated or truncated:
                    break
            frame = env.render()
        finally:
            env.close()
        ax.imshow(frame[::shrink, ::shrink])
        ax.set_axis_off()
        ax.set_title(f"{spec.env_id}\n({TASKS[task].rare})", fontsize=8)
    fig.suptitle(f"The three tasks, each after {random_steps} random actions")
    return fig


# ----------------------------------------------------------------------------------------------
# Distances
# ----------------------------------------------------------------------------------------------


def random_states(env_id: str, steps: int = 5000, seed: SeedLike = 0) -> np.ndarray:
    """``(steps, d)`` float32: the states a uniformly random policy visits, episode after
    episode (a new seeded reset whenever one ends).

    >>> random_states("MountainCar-v0", steps=300).shape
    (300, 2)
    """
    steps = check_int("steps", steps, 1)
    rng = as_generator(seed)
    env = make_env(env_id)
    states = np.empty((steps, env.observation_space.shape[0]), dtype=np.float32)
    try:
        state, _ = env.reset(seed=child_seed(rng))
        env.action_space.seed(child_seed(rng))
        for t in range(steps):
            states[t] = state
            state, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                state, _ = env.reset(seed=child_seed(rng))
    finally:
        env.close()
    return states


def plot_feature_shares(shares: Mapping[str, np.ndarray]) -> Figure:
    """Per task, each feature's share of the summed variance (bars), which is its share of the
    mean squared raw distance between two random states; the dashed line is ``1 / d``, every
    feature's share once each is divided by its standard deviation.

    Args:
        shares: ``{task: (d,) shares}`` (each summing to 1), tasks of :data:`TASK_FEATURES`.
    """
    if not shares:
        raise ValueError("shares must hold at least one task")
    fig, axes = plt.subplots(
        1, len(shares), figsize=(4.4 * len(shares), 3.9), layout="constrained", squeeze=False
    )
    for ax, (task, share) in zip(axes[0], shares.items(), strict=True):
        share = np.asarray(share, dtype=float)
        names = TASK_FEATURES[_check_task(task)]
        if share.shape != (len(names),):
            raise ValueError(f"shares[{task!r}] must have shape ({len(names)},), got {share.shape}")
        ax.bar(range(share.size), share, color="tab:blue", label="raw (the paper)")
        ax.axhline(1.0 / share.size, color="tab:orange", ls="--", label="standardised: 1 / d")
        ax.set_xticks(range(share.size), names, rotation=60, ha="right", fontsize=8)
        ax.set_ylim(0, 1.0)
        ax.set_title(TASKS[task].env_id, fontsize=10)
    axes[0][0].set_ylabel("share of the mean squared distance")
    axes[0][0].legend(fontsize=8)
    fig.suptitle("Which features decide a raw Euclidean distance (states of a random policy)")
    return fig


def plot_standardised_clusters(
    states: np.ndarray,
    n_clusters: int = 4,
    feature_names: Sequence[str] = TASK_FEATURES["mountaincar"],
    features: tuple[int, int] = (0, 1),
) -> Figure:
    """The same stream of states clustered twice by :class:`ClusterMemory` (distance on the
    state), with raw and with standardised distances; the stored states drawn over two features,
    coloured by cluster, each centre a black cross.

    The memory holds the whole stream (capacity ``len(states)``, so ``len(states) // n_clusters``
    per cluster): what is shown is where the clusters' borders fall, not what is forgotten.
    """
    states = np.asarray(states, dtype=np.float32)
    if states.ndim != 2 or len(states) < n_clusters:
        raise ValueError(f"states must be (n, d) with n >= n_clusters, got {states.shape}")
    i, j = features
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 4.2), layout="constrained", sharey=True)
    for ax, scaling in zip(axes, ("none", "standardised"), strict=True):
        memory = ClusterMemory(
            capacity=len(states) - len(states) % n_clusters,
            state_dim=states.shape[1],
            n_clusters=n_clusters,
            distance_on="state",
            distance_scaling=scaling,
            seed=0,
        )
        for s in states:
            memory.add(s, 0, 0.0, s, False)
        stored, labels = memory.states, memory.labels
        ax.scatter(stored[:, i], stored[:, j], c=labels, cmap="tab10", s=4, vmin=0, vmax=9)
        centres = memory.centres
        ax.scatter(centres[:, i], centres[:, j], marker="x", color="black", s=80, lw=2)
        ax.set_xlabel(feature_names[i])
        sizes = memory.cluster_sizes.tolist()
        what = "raw distances (the paper)" if scaling == "none" else "standardised distances"
        ax.set_title(f"{what}\ncluster sizes {sizes}", fontsize=10)
    axes[0].set_ylabel(feature_names[j])
    fig.suptitle(f"{len(states)} states of a random policy in {n_clusters} clusters")
    return fig


def plot_losses(limit: float = 3.0) -> Figure:
    """The squared TD error and the Huber loss (left) and their gradients (right), from
    :func:`dqn_lessons.agent.td_loss` itself."""
    import torch

    from dqn_lessons.agent import td_loss

    delta = torch.linspace(-limit, limit, 241, dtype=torch.float64, requires_grad=True)
    fig, (left, right) = plt.subplots(1, 2, figsize=(11.0, 3.8), layout="constrained")
    for kind, label in (("mse", "squared error δ² (the paper)"), ("huber", "Huber (SB3)")):
        loss = td_loss(delta, kind)
        (gradient,) = torch.autograd.grad(loss.sum(), delta)
        x = delta.detach().numpy()
        left.plot(x, loss.detach().numpy(), label=label)
        right.plot(x, gradient.numpy(), label=label)
    for ax in (left, right):
        ax.axvline(-1.0, color="grey", lw=0.8, ls=":")
        ax.axvline(1.0, color="grey", lw=0.8, ls=":")
        ax.set_xlabel("TD error δ")
        ax.legend(fontsize=8)
    left.set_ylabel("loss")
    left.set_title("Quadratic near 0, linear beyond |δ| = 1")
    right.set_ylabel("d loss / d δ")
    right.set_title("Huber's gradient never exceeds 1 in size")
    return fig


# ----------------------------------------------------------------------------------------------
# Results
# ----------------------------------------------------------------------------------------------


def _memory_of(name: str) -> str:
    return name.partition("_")[2]


def memory_verdicts(rows: Sequence[Row], verdicts: Verdicts | None = None) -> list[str]:
    """One line per row compared with a baseline: the verdict by the course's one rule
    (:meth:`dqn_lessons.verdicts.Verdict.sentence`), then, as support, the IQM and the
    probability that a run of the memory beats a run of the baseline, with theirs. A † marks an
    interval of the probability that collapsed to a point (the two samples do not overlap at
    all: not certainty, too few runs), as :func:`~dqn_lessons.stats.format_table` marks them.

    Args:
        rows: rows of :func:`~dqn_lessons.stats.summarise` with a baseline.
        verdicts: :func:`~dqn_lessons.verdicts.planned_verdicts` over every run loaded
            (default: :func:`~dqn_lessons.verdicts.verdicts_of_rows` of ``rows``).

    >>> from dqn_lessons.stats import summarise
    >>> rows = summarise({"a_uniform": [-100, -90, -95], "a_per": [-80, -70, -75]},
    ...                  baseline="a_uniform", n_resamples=500)
    >>> print(memory_verdicts(rows)[0])  # doctest: +ELLIPSIS
    a_per − a_uniform = +20.0 (BCa [...]; 3 vs 3 seeds); permutation p = 0.100 → cannot tell...; IQM -75.0 against -95.0; P(a run beats one of a_uniform) = 1.00 [1.00, 1.00] †
    """
    if verdicts is None:
        verdicts = verdicts_of_rows(rows)
    baseline = {r.config: r for r in rows}
    lines = []
    for row in rows:
        if row.difference is None:
            continue
        base = baseline.get(row.baseline)
        decided = verdicts.of(row.config, row.baseline)
        line = (
            decided.sentence()
            if decided is not None
            else f"{row.config} − {row.baseline} = {row.difference:+.1f}: too few runs, no verdict"
        )
        line += f"; IQM {row.iqm:.1f}" + (f" against {base.iqm:.1f}" if base else "")
        if row.improvement is not None:
            line += f"; P(a run beats one of {row.baseline}) = {row.improvement:.2f}"
            if row.improvement_ci is not None:
                low, high = row.improvement_ci
                collapsed = " †" if low == high else ""
                line += f" [{low:.2f}, {high:.2f}]{collapsed}"
        lines.append(line)
    return lines


def _task_of(name: str) -> str:
    """The task of a lesson-10 config name (``"lunarlander_per_lr4"`` → ``"lunarlander"``)."""
    task = name.partition("_")[0]
    if task not in TASKS:
        raise ValueError(f"name must start with a task of {tuple(TASKS)} and '_', got {name!r}")
    return task


def runs_below_random(runs: Mapping[str, Sequence]) -> list[tuple[str, object]]:
    """The runs that ended worse than a uniformly random policy on their own task.

    A run's score is the mean return of its last episodes; below the random policy's mean
    return (:func:`~dqn_lessons.tasks.random_policy_score`) the agent has not just failed to
    learn, it has learned something harmful. (MountainCar's floor −200 *is* its random
    policy's score, so a MountainCar run is never below it: one that never reaches the flag
    ties with it.)

    Args:
        runs: ``{config name: runs}`` of lesson-10 configs (``<task>_…``), as
            :func:`~dqn_lessons.experiments.load_results` gives them.

    Returns:
        ``[(name, run)]``, the furthest below its task's random policy first, on the
        normalised scale (:func:`~dqn_lessons.tasks.normalise`) so that tasks compare.

    Raises:
        ValueError: for a name that does not start with a task of
            :data:`~dqn_lessons.tasks.TASKS`.
    """
    found = []
    for name, task_runs in runs.items():
        task = _task_of(name)
        floor = random_policy_score(TASKS[task].env_id)
        for run in task_runs:
            if run.score < floor:
                found.append((float(normalise(run.score, task)), name, run))
    found.sort(key=lambda item: (item[0], item[1], item[2].seed))
    return [(name, run) for _, name, run in found]


LOSS_WINDOW = 20
"""Episodes in the running mean of the TD loss whose peak :func:`describe_collapse` reports."""


def describe_collapse(name: str, run, window: int = 100) -> str:
    """One line on how a run ended up where it did: its score against the random policy, its
    episodes, its best running mean of ``window`` episodes (and where), and how far its TD loss
    rose above its level over the first ``window`` learning episodes.

    The loss is each episode's mean training loss (NaN before learning starts); its peak is
    the largest running mean of :data:`LOSS_WINDOW` episodes, so one odd episode does not set
    it. (With
    prioritized replay the loss is weighted by importance-sampling weights of at most 1, so it
    reads lower than an unweighted loss of the same errors.)

    >>> from types import SimpleNamespace
    >>> run = SimpleNamespace(seed=3, score=-400.0, scores=[-100.0] * 60 + [-400.0] * 60,
    ...                       losses=[1.0] * 100 + [30.0] * 20)
    >>> print(describe_collapse("lunarlander_norm8", run, window=50))  # doctest: +ELLIPSIS
    lunarlander_norm8 seed 3: score -400.0 (random policy -163...); 120 episodes; best 50-episode mean -100.0 (episodes 1–50); TD loss peaks at 30× its mean over the first 50 learning episodes
    """
    window = check_int("window", window, 1)
    task = _task_of(name)
    floor = random_policy_score(TASKS[task].env_id)
    returns = np.asarray(run.scores, dtype=np.float64)
    line = f"{name} seed {run.seed}: score {run.score:.1f} (random policy {floor:.1f}); "
    line += f"{returns.size} episodes"
    if returns.size >= window:  # only whole windows: an early mean of a few episodes is noise
        running = running_mean(returns, window)[window - 1 :]
        best = int(np.argmax(running))
        line += f"; best {window}-episode mean {running[best]:.1f} (episodes {best + 1}–"
        line += f"{best + window})"
    losses = np.asarray(run.losses, dtype=np.float64)
    losses = losses[np.isfinite(losses)]
    if losses.size >= 2 * LOSS_WINDOW:
        early = float(np.mean(losses[:window]))
        peak = float(np.max(running_mean(losses, LOSS_WINDOW)[LOSS_WINDOW - 1 :]))
        if early > 0:
            line += f"; TD loss peaks at {peak / early:.0f}× its mean over the first {window}"
            line += " learning episodes"
    return line


def plot_collapsed_runs(
    runs: Mapping[str, Sequence], picked: Sequence[tuple[str, object]], window: int = 50
) -> Figure:
    """The learning curves of ``picked`` runs (:func:`runs_below_random`) against their task's
    uniform-memory runs (grey): the running mean return over ``window`` episodes (top) and
    each episode's mean TD loss, log scale (bottom), by training episode. One column per task.

    A collapsing run has *more* episodes than a healthy one: its episodes are short crashes.

    Raises:
        ValueError: if ``picked`` is empty.
    """
    window = check_int("window", window, 1)
    if not picked:
        raise ValueError("picked must hold at least one (name, run)")
    tasks = list(dict.fromkeys(_task_of(name) for name, _ in picked))
    fig, axes = plt.subplots(
        2,
        len(tasks),
        figsize=(max(9.0, 6.0 * len(tasks)), 6.4),
        layout="constrained",
        squeeze=False,
        sharex="col",
    )
    colours = plt.get_cmap("tab10")
    for column, task in enumerate(tasks):
        top, bottom = axes[0][column], axes[1][column]
        for k, run in enumerate(runs.get(f"{task}_uniform", [])):
            label = f"{task}_uniform (every seed)" if k == 0 else None
            returns = np.asarray(run.scores, dtype=np.float64)
            top.plot(running_mean(returns, window), color="grey", lw=0.8, alpha=0.6, label=label)
            bottom.plot(run.losses, color="grey", lw=0.5, alpha=0.4)
        mine = [(name, run) for name, run in picked if _task_of(name) == task]
        for j, (name, run) in enumerate(mine):
            colour = colours(j % 10)
            returns = np.asarray(run.scores, dtype=np.float64)
            top.plot(
                running_mean(returns, window),
                color=colour,
                lw=1.6,
                label=f"{name} seed {run.seed} ({run.score:.0f})",
            )
            bottom.plot(run.losses, color=colour, lw=0.8)
        spec = TASKS[task]
        top.axhline(random_policy_score(spec.env_id), color="black", ls=":", lw=1, label="random")
        top.axhline(spec.solved, color="black", ls="--", lw=1, label="solved")
        top.set_ylabel(f"return, running mean of {window} episodes")
        top.set_title(f"{spec.env_id}: runs that end below a random policy", fontsize=10)
        top.legend(fontsize=7, loc="lower left")
        bottom.set_yscale("log")
        bottom.set_ylabel("mean TD loss in the episode (log)")
        bottom.set_xlabel("training episode")
    fig.suptitle("How a run falls apart: its returns sink while its TD loss climbs")
    return fig


def plot_score_strip(
    rows: Sequence[Row], task: str, title: str, labels: Mapping[str, str] | None = None
) -> Figure:
    """Each row's runs (dots) and mean with its interval, in ``task``'s units, beside a random
    policy and the solved score; rows with a difference to a baseline get it in the right panel.

    Args:
        rows: :func:`~dqn_lessons.stats.summarise` rows of configs of one task.
        task: the task of :data:`~dqn_lessons.tasks.TASKS`.
        title: the figure's title.
        labels: optional ``{config: axis label}``.

    Raises:
        ValueError: if ``rows`` is empty or ``task`` is unknown.
    """
    spec = TASKS[_check_task(task)]
    if not rows:
        raise ValueError("rows must hold at least one row")
    labels = dict(labels or {})
    names = [labels.get(r.config, r.config) for r in rows]
    fig, (left, right) = plt.subplots(1, 2, figsize=(12.0, 4.0), layout="constrained")
    colours = plt.get_cmap("tab10")
    for i, row in enumerate(rows):
        left.scatter(np.full(row.n, i), row.scores, s=10, color=colours(i), alpha=0.5)
        error = None
        if row.mean_ci is not None:
            error = [[row.mean - row.mean_ci[0]], [row.mean_ci[1] - row.mean]]
        left.errorbar(i + 0.15, row.mean, yerr=error, fmt="o", color=colours(i), capsize=4)
        if row.difference is not None:
            error = None
            if row.difference_ci is not None:
                low, high = row.difference_ci
                error = [[row.difference - low], [high - row.difference]]
            right.errorbar(i, row.difference, yerr=error, fmt="o", color=colours(i), capsize=4)
    left.axhline(random_policy_score(spec.env_id), color="black", ls=":", lw=1, label="random")
    left.axhline(spec.solved, color="black", ls="--", lw=1, label="solved")
    left.set_ylabel("run score (mean return of the last 100 episodes)")
    left.legend(fontsize=8)
    baseline = next((r.baseline for r in rows if r.baseline), None)
    right.axhline(0.0, color="black", lw=0.8)
    right.set_ylabel(f"mean − {labels.get(baseline, baseline)}, 95 % interval")
    for ax in (left, right):
        ax.set_xticks(range(len(rows)), names, rotation=15, fontsize=8)
    left.set_title("Each run (dots), the mean and its 95 % interval", fontsize=10)
    right.set_title("Difference to the baseline: an interval clear of 0 counts", fontsize=10)
    fig.suptitle(title)
    return fig


def task_view(
    run_scores: Mapping[str, Sequence[float]],
    task: str,
    memories: Sequence[str],
    n_resamples: int = 2000,
    seed: int = 0,
    source: str = "",
) -> Figure:
    """The widget's callback: one task's chosen memories, each against the task's uniform memory.

    Prints one verdict line per chosen memory other than uniform (:func:`memory_verdicts`), and
    draws, left, each chosen memory's mean run score with its 95 % CI and its runs (dots), the
    random policy and the "solved" score as lines; right, each chosen memory's difference to the
    uniform memory with the two-sample CI, coloured by its verdict (green: better, red: worse,
    grey: cannot tell), decided over the task's whole family of memories whichever are chosen.
    The uniform memory is the baseline whether or not it is chosen.

    Args:
        run_scores: ``{config name: (n,) run scores}`` holding ``<task>_uniform`` and every
            ``<task>_<memory>`` chosen.
        task: a key of :data:`~dqn_lessons.tasks.TASKS`.
        memories: memories of :data:`~dqn_lessons.config.BEYOND_MEMORIES` (at least one).
        n_resamples, seed: of the bootstrap.
        source: a note for the title (e.g. ``"quick-mode smoke runs"``).

    Raises:
        ValueError: for an unknown task, no memory, or a memory without runs.
    """
    task = _check_task(task)
    if isinstance(memories, str):
        memories = [memories]
    memories = [m for m in BEYOND_MEMORIES if m in set(memories)]
    unknown = sorted(set(memories) - set(BEYOND_MEMORIES))
    if not memories or unknown:
        raise ValueError(f"memories must name at least one of {tuple(BEYOND_MEMORIES)}")
    baseline = f"{task}_uniform"
    names = [f"{task}_{m}" for m in memories]
    missing = [n for n in [baseline, *names] if n not in run_scores]
    if missing:
        raise ValueError(f"run_scores has no runs of {missing}; have {sorted(run_scores)}")
    scores = {baseline: run_scores[baseline], **{n: run_scores[n] for n in names}}
    rows = [
        r
        for r in summarise(scores, baseline=baseline, n_resamples=n_resamples, seed=seed)
        if r.config in names
    ]
    # the task's whole family decides, whichever memories are chosen
    verdicts = planned_verdicts(run_scores, n_resamples=n_resamples, seed=seed)
    for line in memory_verdicts(rows, verdicts):
        print(line)
    spec = TASKS[task]
    fig, (left, right) = plt.subplots(1, 2, figsize=(12.0, 4.4), layout="constrained")
    colours = plt.get_cmap("tab10")
    order = list(BEYOND_MEMORIES)
    for x, row in enumerate(rows):
        colour = colours(order.index(_memory_of(row.config)))
        error = None
        if row.mean_ci is not None:
            error = [[row.mean - row.mean_ci[0]], [row.mean_ci[1] - row.mean]]
        left.errorbar(x, row.mean, yerr=error, fmt="o", color=colour, capsize=4, ms=7)
        left.scatter(np.full(row.n, x + 0.15), row.scores, s=10, color=colour, alpha=0.5)
    left.axhline(random_policy_score(spec.env_id), color="black", ls=":", lw=1, label="random")
    left.axhline(spec.solved, color="black", ls="--", lw=1, label="solved")
    left.set_xticks(range(len(rows)), [_memory_of(r.config) for r in rows])
    left.set_xlim(-0.6, len(rows) - 0.4)
    left.set_ylabel("run score (mean return of the last episodes)")
    left.set_title("mean over seeds, 95 % CI (dots: runs)", fontsize=10)
    left.legend(fontsize=8, loc="best")
    compared = [r for r in rows if r.difference is not None]
    for x, row in enumerate(compared):
        decided = verdicts.of(row.config, row.baseline)
        colour = VERDICT_COLOURS[decided.outcome] if decided else "tab:gray"
        error = None
        if row.difference_ci is not None:
            low, high = row.difference_ci
            error = [[row.difference - low], [high - row.difference]]
        right.errorbar(x, row.difference, yerr=error, fmt="o", color=colour, capsize=4, ms=7)
    right.axhline(0.0, color="black", lw=1, ls="--")
    right.set_xticks(range(len(compared)), [_memory_of(r.config) for r in compared])
    right.set_xlim(-0.6, max(len(compared), 1) - 0.4)
    right.set_ylabel("memory − uniform (run score)")
    right.set_title("difference to the uniform memory, 95 % CI", fontsize=10)
    if not compared:
        right.text(
            0.5,
            0.5,
            "choose a memory other than uniform\nto see its difference",
            transform=right.transAxes,
            ha="center",
            va="center",
        )
    runs = sorted({r.n for r in rows})
    seeds = f"{runs[0]}" if len(runs) == 1 else f"{runs[0]}–{runs[-1]}"
    note = f" — {source}" if source else ""
    fig.suptitle(f"{spec.env_id}: {seeds} runs per memory{note}")
    return fig


# ----------------------------------------------------------------------------------------------
# The agents playing
# ----------------------------------------------------------------------------------------------


def short_run_config(env_id: str, steps: int, seed: int = 0) -> DQNConfig:
    """``zoo_config(env_id)`` on a budget of ``steps`` environment steps instead of the Zoo's.

    Everything else stays the Zoo's, except what a shorter budget forces: learning starts after
    ``max(batch_size, min(the Zoo's start, steps // 10))`` transitions, and ε reaches its floor
    at the same *fraction* of the budget as in the Zoo (``exploration_fraction``).

    >>> cfg = short_run_config("MountainCar-v0", 30_000)
    >>> cfg.max_steps, cfg.learning_starts, cfg.learning_starts + cfg.epsilon_decay_steps
    (30000, 1000, 6000)
    """
    steps = check_int("steps", steps, 1)
    zoo = zoo_config(env_id)
    fraction = (zoo.learning_starts + zoo.epsilon_decay_steps) / zoo.max_steps
    starts = max(zoo.batch_size, min(zoo.learning_starts, steps // 10))
    return replace(
        zoo,
        name=f"{zoo.name}_short",
        seed=seed,
        max_steps=steps,
        learning_starts=starts,
        epsilon_decay_steps=max(1, round(fraction * steps) - starts),
    )


def _rollout(agent, env_id: str, seed: int, render_every: int | None, epsilon: float):
    """One episode: (frames every ``render_every`` steps, return, length)."""
    env = make_env(env_id, render_mode="rgb_array" if render_every else None)
    played = rollout(agent, env, seed, render_every=render_every, epsilon=epsilon)
    return played.frames, played.total_return, played.steps


def _generator_state(agent):
    """The agent's generator state (its ε draws), or None for an agent without one."""
    rng = getattr(agent, "rng", None)
    return None if rng is None else copy.deepcopy(rng.bit_generator.state)


def _check_epsilon(epsilon) -> float:
    return check_real("epsilon", epsilon, 0.0, 1.0)


def play_episode(
    agent, env_id: str, seed: int = 0, max_frames: int = 40, shrink: int = 2, epsilon: float = 0.0
) -> tuple[list[np.ndarray], float, int]:
    """One episode of ``agent`` on ``env_id``, ε-greedy with ``epsilon`` (0: greedy): its
    frames, return and length.

    The episode is played twice from the same seeded reset and the same state of the agent's
    generator (``agent.rng``, which draws the ε choices), so both passes are the same episode:
    once to find its length, once rendering every ``ceil(length / (max_frames - 1))``-th step
    (and the first and last), so at most ``max_frames`` frames, each keeping every
    ``shrink``-th pixel.

    Args:
        agent: anything with ``act(state, epsilon) -> int`` (a trained ``DQNAgent``).
        env_id: the task's gymnasium id.
        seed: the reset seed of the episode.
        max_frames: an int >= 2.
        shrink: an int >= 1.
        epsilon: the probability of a random action at each step, in [0, 1].

    Returns:
        ``(frames, return, length)``: a list of ``(H, W, 3)`` uint8 images, the episode's return
        and its number of steps.
    """
    max_frames = check_int("max_frames", max_frames, 2)
    shrink = check_int("shrink", shrink, 1)
    epsilon = _check_epsilon(epsilon)
    start = _generator_state(agent)
    _, total, steps = _rollout(agent, env_id, seed, None, epsilon)
    if start is not None:
        agent.rng.bit_generator.state = start  # the same ε draws again
    every = max(1, math.ceil(steps / (max_frames - 1)))
    frames, _, _ = _rollout(agent, env_id, seed, every, epsilon)
    frames = [np.ascontiguousarray(f[::shrink, ::shrink], dtype=np.uint8) for f in frames]
    return frames[:max_frames], total, steps


def episode_returns(agent, env_id: str, seeds: Sequence[int], epsilon: float = 0.0) -> np.ndarray:
    """``(len(seeds),)`` float64: the return of one episode per reset seed, ε-greedy with
    ``epsilon`` (0: greedy)."""
    if len(seeds) == 0:
        raise ValueError("seeds must hold at least one reset seed")
    epsilon = _check_epsilon(epsilon)
    return np.array([_rollout(agent, env_id, int(seed), None, epsilon)[1] for seed in seeds])


def plot_frame_strip(frames: Sequence[np.ndarray], title: str, n: int = 6) -> Figure:
    """``n`` frames spread evenly over ``frames`` (first and last included), side by side."""
    if len(frames) == 0:
        raise ValueError("frames must hold at least one (H, W, 3) image, got none")
    n = min(check_int("n", n, 1), len(frames))
    picks = np.unique(np.linspace(0, len(frames) - 1, n).round().astype(int))
    height, width = frames[0].shape[:2]
    fig, axes = plt.subplots(
        1, len(picks), figsize=(2.2 * len(picks), 2.2 * height / width + 0.7), squeeze=False
    )
    for ax, k in zip(axes[0], picks, strict=True):
        ax.imshow(frames[k])
        ax.set_axis_off()
        ax.set_title(f"frame {k + 1}/{len(frames)}", fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def plot_training_returns(results: Mapping[str, object], window: int = 10) -> Figure:
    """Per task, the return of every training episode (dots) and its running mean, beside the
    random policy and the "solved" score.

    Args:
        results: ``{task: TrainResult}``.
        window: episodes in the running mean.
    """
    if not results:
        raise ValueError("results must hold at least one task")
    fig, axes = plt.subplots(
        1, len(results), figsize=(4.4 * len(results), 3.6), layout="constrained", squeeze=False
    )
    for ax, (task, result) in zip(axes[0], results.items(), strict=True):
        spec = TASKS[_check_task(task)]
        returns = np.asarray(result.scores, dtype=float)
        ax.plot(returns, ".", ms=3, alpha=0.5, color="tab:blue")
        if returns.size:
            ax.plot(running_mean(returns, min(window, returns.size)), color="tab:blue")
        ax.axhline(random_policy_score(spec.env_id), color="black", ls=":", lw=1, label="random")
        ax.axhline(spec.solved, color="black", ls="--", lw=1, label="solved")
        ax.set_xlabel("training episode")
        ax.set_title(f"{spec.env_id}: {result.steps:,} steps", fontsize=10)
    axes[0][0].set_ylabel("return")
    axes[0][0].legend(fontsize=8)
    fig.suptitle("The short training runs: return per episode (dots) and its running mean")
    return fig
