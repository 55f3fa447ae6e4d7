"""Figures of the DQN lessons (03 onward): learning curves, memory inspection, the agent playing.

Every function draws on the ``Axes`` it is given (or on a new figure) and returns the ``Axes``
or ``Figure``, so tests can inspect labels and data and a notebook shows it with
``plt.show()``. Nothing here calls ``plt.show()``; close the figures you do not show.
The ``*_view`` functions are widget callbacks: plain, fast functions of the slider values.

>>> import numpy as np
>>> ax = plot_scores(np.array([10, 20, 30, 40]), window=2)
>>> ax.get_xlabel(), ax.get_ylabel()
('episode', 'score (episode length, steps)')
>>> plt.close("all")
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import FuncAnimation
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from dqn_lessons.agent import rollout
from dqn_lessons.config import DQNConfig
from dqn_lessons.envs import make_cartpole
from dqn_lessons.memory import feature_coverage, memory_states  # re-exported (moved)
from dqn_lessons.train import train
from dqn_lessons.validation import check_int, check_states

__all__ = [
    "CARTPOLE_FEATURES",
    "animate_frames",
    "cartpole_frames",
    "episode_view",
    "feature_coverage",
    "frames_to_html",
    "greedy_episode_length",
    "memory_size_run_view",
    "memory_size_view",
    "memory_states",
    "plot_epsilon",
    "plot_memory_histograms",
    "plot_scores",
    "running_mean",
]

CARTPOLE_FEATURES = (
    "cart position",
    "cart velocity",
    "pole angle (rad)",
    "pole angular velocity",
)
"""Names of CartPole's four state features, in observation order."""


def _new_axes(ax: Axes | None, figsize: tuple[float, float] = (7.0, 4.0)) -> Axes:
    if ax is not None:
        return ax
    _, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax


def running_mean(x, window: int) -> np.ndarray:
    """Trailing mean of the last ``window`` values at every position (fewer at the start).

    Position ``i`` averages ``x[max(0, i - window + 1) : i + 1]``, so the output is as long as
    the input and its first values average what exists so far (as a running score does).

    Args:
        x: ``(N,)`` numbers (scores, losses ...).
        window: an int >= 1.

    Returns:
        ``(N,)`` float64.

    Raises:
        ValueError: if ``window`` is not an int >= 1 or ``x`` is not 1-D.

    >>> running_mean([0, 2, 4, 6], 2).tolist()
    [0.0, 1.0, 3.0, 5.0]
    >>> running_mean([1, 2, 3], 10).tolist()
    [1.0, 1.5, 2.0]
    >>> running_mean([], 3).tolist()
    []
    """
    window = check_int("window", window, 1)
    values = np.asarray(x, dtype=np.float64)
    if values.ndim != 1:
        raise ValueError(f"x must be 1-D, got shape {values.shape}")
    cumsum = np.concatenate([[0.0], np.cumsum(values)])
    ends = np.arange(1, values.size + 1)
    starts = np.maximum(ends - window, 0)
    return (cumsum[ends] - cumsum[starts]) / (ends - starts)


def plot_scores(
    scores, window: int = 100, ax: Axes | None = None, label: str | None = None
) -> Axes:
    """Per-episode scores and their running average (the paper's Fig. 7 style).

    Args:
        scores: ``(N,)`` episode scores (CartPole: the episode lengths).
        window: episodes in the running average.
        ax: the Axes to draw on (a new figure if None).
        label: a name for the run (legend entries become "label: ...").

    Returns:
        The Axes, with ``x`` the episode and ``y`` the score.
    """
    scores = np.asarray(scores, dtype=np.float64)
    ax = _new_axes(ax)
    prefix = f"{label}: " if label else ""
    episodes = np.arange(scores.size)
    ax.plot(episodes, scores, lw=0.6, alpha=0.45, label=f"{prefix}score per episode")
    ax.plot(
        episodes, running_mean(scores, window), lw=2.0, label=f"{prefix}running average ({window})"
    )
    ax.set_xlabel("episode")
    ax.set_ylabel("score (episode length, steps)")
    ax.set_title("Scores during training")
    ax.legend(loc="upper left")
    return ax


def plot_epsilon(epsilons, ax: Axes | None = None) -> Axes:
    """ε at the end of each episode, on a log scale (it decays from 1 to 0.001).

    Args:
        epsilons: ``(N,)`` values in (0, 1].
        ax: the Axes to draw on (a new figure if None).

    Returns:
        The Axes.
    """
    epsilons = np.asarray(epsilons, dtype=np.float64)
    ax = _new_axes(ax, figsize=(7.0, 3.0))
    ax.plot(np.arange(epsilons.size), epsilons, color="tab:green")
    if epsilons.size and (epsilons > 0).all():
        ax.set_yscale("log")
    ax.set_xlabel("episode")
    ax.set_ylabel("ε (last step of the episode)")
    ax.set_title("Exploration rate ε")
    return ax


def plot_memory_histograms(
    memory_states,
    visited_states,
    feature_names: Sequence[str] = CARTPOLE_FEATURES,
    bins: int = 50,
    axes: Sequence[Axes] | None = None,
    log: bool = True,
) -> Figure:
    """One panel per state feature: the memory's histogram against everything visited.

    Both histograms are density-normalised over the same bin edges (spanning what was
    visited), so a memory of low diversity shows up as a narrow spike inside a wide outline.
    Each panel's title gives the feature's :func:`feature_coverage`.

    Args:
        memory_states: ``(M, d)`` states in the memory (see :func:`memory_states`).
        visited_states: ``(N, d)`` every state visited (``train(..., record_transitions=True)``).
        feature_names: ``d`` names, one per panel.
        bins: bins per feature (an int >= 1).
        axes: ``d`` Axes to draw on (a new 1 × d figure if None).
        log: a log density axis, so the rare states in the tails stay visible.

    Returns:
        The Figure.
    """
    memory = check_states("memory_states", memory_states)
    visited = check_states("visited_states", visited_states)
    d = visited.shape[1]
    if memory.shape[1] != d:
        raise ValueError(
            f"memory_states must have {d} features like visited_states, got {memory.shape[1]}"
        )
    if len(feature_names) != d:
        raise ValueError(f"feature_names must name all {d} features, got {len(feature_names)}")
    bins = check_int("bins", bins, 1)
    if axes is None:
        # a fixed layout: the constrained one doubles the drawing time of these log axes,
        # and this figure backs a slider (lesson 03) that should answer within a second
        fig, axes = plt.subplots(1, d, figsize=(3.2 * d, 3.4))
        fig.subplots_adjust(left=0.06, right=0.99, bottom=0.16, top=0.76, wspace=0.35)
        axes = np.atleast_1d(axes)
    else:
        if len(axes) != d:
            raise ValueError(f"axes must hold {d} Axes, one per feature, got {len(axes)}")
        fig = axes[0].figure
    coverage = feature_coverage(memory, visited)
    for i, ax in enumerate(axes):
        low, high = visited[:, i].min(), visited[:, i].max()
        low, high = min(low, memory[:, i].min()), max(high, memory[:, i].max())
        if high <= low:
            low, high = low - 0.5, high + 0.5
        edges = np.linspace(low, high, bins + 1)
        # np.histogram + stairs: the same picture as ax.hist, without a patch per bar
        visited_density, _ = np.histogram(visited[:, i], bins=edges, density=True)
        memory_density, _ = np.histogram(memory[:, i], bins=edges, density=True)
        ax.stairs(
            visited_density, edges, lw=1.5, color="tab:gray", label=f"visited ({len(visited):,})"
        )
        ax.stairs(
            memory_density,
            edges,
            fill=True,
            alpha=0.6,
            color="tab:orange",
            label=f"memory ({len(memory):,})",
        )
        if log:
            ax.set_yscale("log")
        ax.set_xlabel(feature_names[i])
        ax.set_ylabel("density (log scale)" if log else "density")
        ax.set_title(
            f"{feature_names[i]}\nmemory spans {coverage[i]:.0%} of visited range", fontsize=9
        )
    axes[0].legend(loc="upper left", fontsize=8)
    return fig


def memory_size_view(
    visited_states,
    memory_size: int,
    at_step: int | None = None,
    feature_names: Sequence[str] = CARTPOLE_FEATURES,
    bins: int = 50,
) -> Figure:
    """Widget callback: what a FIFO memory of ``memory_size`` would hold at ``at_step``.

    A uniform ring buffer holds exactly the last ``memory_size`` transitions, so its states
    are ``visited_states[at_step - memory_size : at_step]`` (all of the first ``at_step``
    while ``at_step < memory_size``: the memory is not full yet). This replays the recorded run
    with other capacities (cheaply: no training), keeping in mind that a different memory
    would also have changed how the agent learned and so what it visited.

    Args:
        visited_states: ``(N, d)`` states of a run, in time order.
        memory_size: capacity to look at, an int in [1, N].
        at_step: the moment to look at, an int in [1, N] (None: the end, N).
        feature_names: ``d`` names.
        bins: bins per feature.

    Returns:
        The Figure of :func:`plot_memory_histograms` with a title naming size and step.

    Raises:
        ValueError: if ``memory_size`` or ``at_step`` is out of range.
    """
    visited = check_states("visited_states", visited_states)
    n = visited.shape[0]
    memory_size = check_int("memory_size", memory_size, 1, n)
    at_step = n if at_step is None else check_int("at_step", at_step, 1, n)
    held = visited[max(0, at_step - memory_size) : at_step]
    fig = plot_memory_histograms(held, visited[:at_step], feature_names=feature_names, bins=bins)
    fig.suptitle(
        f"A memory of {memory_size:,} transitions at step {at_step:,} (holding {len(held):,}) "
        f"vs the {at_step:,} states visited so far"
    )
    return fig


def memory_size_run_view(
    config: DQNConfig, memory_size: int, window: int = 20, progress: bool = True
) -> Figure:
    """Button callback: train ``config`` with another memory size; scores and memory histograms.

    ``learning_starts`` is lowered to ``memory_size`` if it was larger (learning can only begin
    once the memory can hold that many transitions).

    Args:
        config: the run to repeat (keep its budget small: this trains for real).
        memory_size: the capacity to try, an int >= ``config.batch_size``.
        window: episodes in the running average of the score panel.
        progress: show a ``tqdm.auto`` bar while training.

    Returns:
        A Figure: the scores on top, one memory-vs-visited histogram per feature below.

    Raises:
        ValueError: if ``memory_size`` is not an int >= ``config.batch_size``.
    """
    memory_size = check_int("memory_size", memory_size, config.batch_size)
    run = replace(
        config,
        memory_size=memory_size,
        learning_starts=min(config.learning_starts, memory_size),
    )
    result = train(run, progress=progress, record_transitions=True)
    d = result.visited_states.shape[1]
    fig = plt.figure(figsize=(3.2 * d, 6.5), layout="constrained")
    grid = fig.add_gridspec(2, d)
    plot_scores(
        result.scores,
        window=window,
        ax=fig.add_subplot(grid[0, :]),
        label=f"memory {memory_size:,}",
    )
    plot_memory_histograms(
        memory_states(result.memory),
        result.visited_states,
        feature_names=CARTPOLE_FEATURES,
        axes=[fig.add_subplot(grid[1, i]) for i in range(d)],
    )
    fig.suptitle(
        f"memory size {memory_size:,}: {len(result.scores)} episodes in {result.steps:,} steps"
    )
    return fig


def episode_view(result, episode: int, window: int = 100) -> Figure:
    """Widget callback: the training run up to ``episode``, with what ε and the loss were then.

    Three panels share the episode axis (fixed to the whole run, so a slider does not rescale
    it): the scores and running average up to ``episode`` with a marker at it, ε, and the
    mean loss of each episode (log scales; NaN before learning starts).

    Args:
        result: a ``TrainResult`` (anything with ``scores``, ``epsilons`` and ``losses``).
        episode: an int in [0, len(result.scores) - 1].
        window: episodes in the running average.

    Returns:
        The Figure, titled with the episode's score, running average, ε and loss.

    Raises:
        ValueError: if ``episode`` is out of range (or the run has no episodes).
    """
    scores = np.asarray(result.scores, dtype=np.float64)
    epsilons = np.asarray(result.epsilons, dtype=np.float64)
    losses = np.asarray(result.losses, dtype=np.float64)
    n = scores.size
    if n == 0:
        raise ValueError("episode: the run has no completed episodes to show")
    episode = check_int("episode", episode, 0, n - 1)
    average = running_mean(scores, window)
    shown = slice(0, episode + 1)
    x = np.arange(n)

    fig, (ax_score, ax_eps, ax_loss) = plt.subplots(
        3,
        1,
        figsize=(8.0, 6.5),
        sharex=True,
        layout="constrained",
        height_ratios=(2.2, 1.0, 1.0),
    )
    ax_score.plot(x[shown], scores[shown], lw=0.6, alpha=0.45, label="score per episode")
    ax_score.plot(x[shown], average[shown], lw=2.0, label=f"running average ({window})")
    ax_score.plot([episode], [scores[episode]], "o", color="tab:red", label="this episode")
    ax_score.set_xlim(-0.5, n - 0.5)
    ax_score.set_ylim(0, max(scores.max(), 1.0) * 1.05)
    ax_score.set_ylabel("score (steps)")
    ax_score.legend(loc="upper left", fontsize=8)

    ax_eps.plot(x[shown], epsilons[shown], color="tab:green")
    ax_eps.plot([episode], [epsilons[episode]], "o", color="tab:red")
    if (epsilons > 0).all():
        ax_eps.set_yscale("log")
    ax_eps.set_ylabel("ε")

    finite = np.isfinite(losses) & (losses > 0)
    ax_loss.plot(x[shown], losses[shown], color="tab:purple")
    if np.isfinite(losses[episode]):
        ax_loss.plot([episode], [losses[episode]], "o", color="tab:red")
    if finite.any():
        ax_loss.set_yscale("log")
        ax_loss.set_ylim(losses[finite].min() / 1.5, losses[finite].max() * 1.5)
    ax_loss.set_ylabel("mean loss")
    ax_loss.set_xlabel("episode")

    loss_text = f"{losses[episode]:.3g}" if np.isfinite(losses[episode]) else "— (not learning yet)"
    fig.suptitle(
        f"episode {episode}: score {scores[episode]:.0f}, running average "
        f"{average[episode]:.1f}, ε {epsilons[episode]:.3g}, loss {loss_text}"
    )
    return fig


def _greedy_rollout(agent, seed: int, max_steps: int, render_every: int | None):
    """Play one greedy episode; return (steps, terminated, frames rendered every k steps)."""
    max_steps = check_int("max_steps", max_steps, 1)
    env = make_cartpole(
        max_episode_steps=int(max_steps),
        render_mode="rgb_array" if render_every is not None else None,
    )
    played = rollout(agent, env, seed, render_every=render_every)
    return played.steps, played.terminated, played.frames


def greedy_episode_length(agent, seed: int = 0, max_steps: int = 4000) -> int:
    """Steps one greedy (ε = 0) episode of the paper's CartPole lasts, up to ``max_steps``.

    Args:
        agent: anything with ``act(state, epsilon) -> int`` (a ``DQNAgent``).
        seed: the episode's reset seed.
        max_steps: the time limit of the episode.
    """
    return _greedy_rollout(agent, seed, max_steps, render_every=None)[0]


def cartpole_frames(
    agent, seed: int = 0, max_steps: int = 1000, max_frames: int = 200, shrink: int = 2
) -> list[np.ndarray]:
    """RGB frames of one greedy (ε = 0) episode of the trained agent, for an inline animation.

    Only every ``ceil(steps / (max_frames - 1))``-th step of the episode's ``steps`` is rendered
    (plus the first and the last), so at most ``max_frames`` frames come back, and
    each frame keeps every ``shrink``-th pixel, so a notebook stays small.

    Args:
        agent: anything with ``act(state, epsilon) -> int`` (a ``DQNAgent``).
        seed: the episode's reset seed.
        max_steps: the time limit of the episode (an int >= 1).
        max_frames: the most frames to return (an int >= 2).
        shrink: keep every ``shrink``-th pixel row and column (an int >= 1).

    Returns:
        A list of ``(H, W, 3)`` uint8 arrays (CartPole renders 400 × 600 before shrinking).
    """
    max_steps = check_int("max_steps", max_steps, 1)
    max_frames = check_int("max_frames", max_frames, 2)
    shrink = check_int("shrink", shrink, 1)
    # A first, unrendered pass finds the episode's length (greedy play and a seeded reset
    # repeat exactly), so the frames spread over the episode actually played.
    steps = _greedy_rollout(agent, seed, max_steps, render_every=None)[0]
    every = max(1, math.ceil(steps / (max_frames - 1)))
    _, _, frames = _greedy_rollout(agent, seed, max_steps, render_every=every)
    frames = frames[:max_frames]
    return [np.ascontiguousarray(frame[::shrink, ::shrink], dtype=np.uint8) for frame in frames]


def animate_frames(frames: Sequence[np.ndarray], fps: int = 30, title: str | None = None):
    """A ``FuncAnimation`` that plays ``frames`` (close its figure after converting it).

    Args:
        frames: a non-empty list of ``(H, W, 3)`` uint8 images.
        fps: frames per second.
        title: a title above the image (default: the frame number).

    Returns:
        ``matplotlib.animation.FuncAnimation``; ``anim.to_jshtml()`` gives an HTML player.
    """
    if len(frames) == 0:
        raise ValueError("frames must hold at least one (H, W, 3) image, got none")
    fps = check_int("fps", fps, 1)
    height, width = frames[0].shape[:2]
    fig, ax = plt.subplots(figsize=(width / 100, height / 100 + 0.4), layout="constrained")
    image = ax.imshow(frames[0])
    ax.set_axis_off()  # a picture of the cart, not a plot: no axes to read
    heading = ax.set_title(title or f"frame 1 / {len(frames)}", fontsize=9)

    def update(i: int):
        image.set_data(frames[i])
        if title is None:
            heading.set_text(f"frame {i + 1} / {len(frames)}")
        return (image, heading)

    return FuncAnimation(fig, update, frames=len(frames), interval=1000 / fps, blit=False)


def frames_to_html(frames: Sequence[np.ndarray], fps: int = 30, title: str | None = None) -> str:
    """An HTML/JavaScript player of ``frames`` (for ``IPython.display.HTML``); no figure left open."""
    animation = animate_frames(frames, fps=fps, title=title)
    try:
        return animation.to_jshtml(fps=fps, default_mode="once")
    finally:
        plt.close(animation._fig)
