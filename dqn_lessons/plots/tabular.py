"""Figures of the tabular lessons (01 value iteration, 02 Q-learning).

Every function draws on an ``Axes`` it is given (or on a new pyplot figure) and returns the
``Axes`` or ``Figure``, so tests can inspect labels and data and a notebook shows it with
``plt.show()``. Nothing here calls ``plt.show()``; close figures you do not show.
The ``*_view`` functions are the widget callbacks: plain functions of the slider values.

>>> import numpy as np
>>> from dqn_lessons.envs import make_frozen_lake
>>> ax = plot_value_heatmap(np.zeros(16), np.zeros(16, int), make_frozen_lake().unwrapped.desc)
>>> ax.get_xlabel(), ax.get_ylabel()
('column', 'row')
>>> plt.close("all")
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from dqn_lessons.envs import make_cartpole, make_frozen_lake
from dqn_lessons.seeding import SeedLike
from dqn_lessons.tabular import (
    CARTPOLE_BOUNDS,
    MaximisationBiasResult,
    count_visited_cells,
    greedy_policy,
    optimal_actions,
    policy_agreement,
    q_learning,
    random_policy_observations,
    terminal_states,
    value_iteration,
)
from dqn_lessons.validation import check_int

__all__ = [
    "FROZEN_LAKE_ARROWS",
    "plot_convergence",
    "plot_maximisation_bias",
    "plot_policy_comparison",
    "plot_q_learning_curve",
    "plot_table_growth",
    "plot_value_heatmap",
    "q_learning_view",
    "running_mean",
    "table_growth",
    "value_iteration_view",
]

FROZEN_LAKE_ARROWS = np.array([[-1.0, 0.0], [0.0, -1.0], [1.0, 0.0], [0.0, 1.0]])
"""``float64[4, 2]``: screen direction (dx, dy) of FrozenLake's actions 0 left, 1 down,
2 right, 3 up."""


def _new_axes(ax: Axes | None, figsize: tuple[float, float] = (5.0, 4.0)) -> Axes:
    if ax is not None:
        return ax
    _, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax


def _desc_as_str(desc) -> np.ndarray:
    """FrozenLake's ``desc`` (bytes array or list of strings) as a 2-D array of 1-char str."""
    rows = [
        [c.decode() if isinstance(c, bytes) else str(c) for c in row]
        for row in (np.asarray(desc) if not isinstance(desc, list) else desc)
    ]
    rows = [list("".join(row)) for row in rows]
    if len({len(row) for row in rows}) != 1:
        raise ValueError("desc must be a rectangular grid of 'S', 'F', 'H', 'G'")
    return np.array(rows)


def running_mean(values: np.ndarray, window: int) -> np.ndarray:
    """Mean of the last ``window`` values at every position (fewer at the start).

    Args:
        values: ``float[N]``.
        window: >= 1.

    Returns:
        ``float64[N]``.

    >>> running_mean(np.array([0.0, 1.0, 1.0, 0.0]), 2).tolist()
    [0.0, 0.5, 1.0, 0.5]
    """
    values = np.asarray(values, dtype=np.float64)
    window = check_int("window", window, 1)
    if values.ndim != 1:
        raise ValueError(f"values must be 1-D, got shape {values.shape}")
    cumsum = np.concatenate([[0.0], np.cumsum(values)])
    ends = np.arange(1, len(values) + 1)
    starts = np.maximum(ends - int(window), 0)
    return (cumsum[ends] - cumsum[starts]) / (ends - starts)


def plot_value_heatmap(
    V: np.ndarray,
    policy: np.ndarray | None,
    desc,
    ax: Axes | None = None,
    title: str = "V(s) and greedy policy",
    vmin: float | None = None,
    vmax: float | None = None,
) -> Axes:
    """FrozenLake grid coloured by ``V`` with the greedy action(s) drawn as arrows.

    Holes (``H``) and the goal (``G``) are labelled instead of getting an arrow (their action
    does not matter); the start is marked ``S`` next to its arrow.

    Ties are drawn as ties: given a ``bool[S, A]`` mask of the greedy actions (e.g.
    ``optimal_actions(Q)``), a cell gets one arrow from its centre per greedy action, and a
    dot when *all* actions are equally good (e.g. every cell whose values are all 0). A single
    ``int[S]`` policy draws exactly one arrow per cell, centred.

    Args:
        V: ``float[nrow * ncol]`` state values (row-major, as FrozenLake numbers states).
        policy: ``int[nrow * ncol]`` actions (0 left, 1 down, 2 right, 3 up), or
            ``bool[nrow * ncol, 4]`` greedy-action mask (ties allowed), or None.
        desc: the map, ``env.unwrapped.desc`` (bytes array) or a list of strings.
        ax: axes to draw on; a new figure if None.
        title: axes title.
        vmin, vmax: colour range (share it when comparing two maps).

    Returns:
        The ``Axes`` (its image is ``ax.images[0]``).
    """
    grid = _desc_as_str(desc)
    nrow, ncol = grid.shape
    V = np.asarray(V, dtype=np.float64)
    if V.shape != (nrow * ncol,):
        raise ValueError(
            f"V must have shape ({nrow * ncol},) for a {nrow}x{ncol} map, got {V.shape}"
        )
    if policy is not None:
        policy = np.asarray(policy)
        n_actions = len(FROZEN_LAKE_ARROWS)
        if policy.ndim == 2:
            if policy.shape != (V.shape[0], n_actions) or policy.dtype != bool:
                raise ValueError(
                    f"policy as a greedy-action mask must be bool of shape "
                    f"({V.shape[0]}, {n_actions}), got {policy.dtype} of shape {policy.shape}"
                )
            if not np.all(policy.any(axis=1)):
                raise ValueError("policy mask must mark at least one action in every state")
        elif policy.shape != V.shape:
            raise ValueError(
                f"policy must have shape {V.shape} (one action per state) or "
                f"({V.shape[0]}, {n_actions}) (a greedy-action mask), got {policy.shape}"
            )
    ax = _new_axes(ax)
    image = ax.imshow(V.reshape(nrow, ncol), cmap="viridis", vmin=vmin, vmax=vmax)
    ax.figure.colorbar(image, ax=ax, label="value")
    small = nrow > 4
    for s in range(nrow * ncol):
        row, col = divmod(s, ncol)
        cell = grid[row, col]
        if cell in ("H", "G"):
            ax.text(
                col,
                row,
                "hole" if cell == "H" else "goal",
                ha="center",
                va="center",
                color="white" if cell == "H" else "black",
                fontsize=7 if small else 10,
                fontweight="bold",
                bbox={
                    "boxstyle": "round",
                    "facecolor": "black" if cell == "H" else "gold",
                    "alpha": 0.8,
                },
            )
            continue
        # Dark text on the bright (yellow) end of viridis, white text elsewhere.
        ink = "black" if float(image.norm(V[s])) > 0.6 else "white"
        if not small:
            ax.text(col, row + 0.34, f"{V[s]:.2f}", ha="center", va="center", fontsize=8, color=ink)
        if cell == "S":
            ax.text(
                col - 0.38,
                row - 0.3,
                "S",
                ha="left",
                va="center",
                fontsize=9,
                color=ink,
                fontweight="bold",
            )
    if policy is not None:
        _draw_policy(ax, policy, grid, small)
    ax.set_xticks(range(ncol))
    ax.set_yticks(range(nrow))
    ax.set_xlabel("column")
    ax.set_ylabel("row")
    ax.set_title(title)
    return ax


def _draw_policy(ax: Axes, policy: np.ndarray, grid: np.ndarray, small: bool) -> None:
    """Arrows for ``int[S]`` actions or a ``bool[S, A]`` greedy mask (dots for all-equal)."""
    nrow, ncol = grid.shape
    keep = np.flatnonzero([c not in ("H", "G") for c in grid.ravel()])
    lift = 0.08 if not small else 0.0
    style = {
        "color": "white",
        "scale_units": "xy",
        "width": 0.012,
        "headwidth": 4,
        "edgecolor": "black",
        "linewidth": 0.5,
    }
    if policy.ndim == 1:
        rows, cols = np.divmod(keep, ncol)
        directions = FROZEN_LAKE_ARROWS[policy[keep]]
        length = 0.45 if not small else 0.6
        ax.quiver(
            cols,
            rows - lift,
            directions[:, 0],
            directions[:, 1],
            pivot="middle",
            scale=1.0 / length,
            **style,
        )
        return
    all_tied = policy[keep].all(axis=1)
    arrow_states, arrow_actions = np.nonzero(policy[keep[~all_tied]])
    states = keep[~all_tied][arrow_states]
    rows, cols = np.divmod(states, ncol)
    directions = FROZEN_LAKE_ARROWS[arrow_actions].reshape(-1, 2)
    length = 0.3 if not small else 0.38
    ax.quiver(
        cols,
        rows - lift,
        directions[:, 0],
        directions[:, 1],
        pivot="tail",
        scale=1.0 / length,
        **style,
    )
    dot_rows, dot_cols = np.divmod(keep[all_tied], ncol)
    ax.scatter(
        dot_cols,
        dot_rows - lift,
        s=40 if not small else 20,
        color="white",
        edgecolors="black",
        linewidths=0.5,
        zorder=3,
        label="all actions tie",
    )


def plot_convergence(
    deltas: np.ndarray, theta: float | None = None, ax: Axes | None = None
) -> Axes:
    """Largest value change per sweep of value iteration, on a log scale.

    Args:
        deltas: ``float[n_sweeps]``, ``ValueIterationResult.deltas``.
        theta: the stopping threshold, drawn as a dashed line if given.
        ax: axes to draw on; a new figure if None.

    Returns:
        The ``Axes``.
    """
    deltas = np.asarray(deltas, dtype=np.float64)
    if deltas.ndim != 1 or deltas.size == 0:
        raise ValueError(f"deltas must be a non-empty 1-D array, got shape {deltas.shape}")
    ax = _new_axes(ax)
    sweeps = np.arange(1, len(deltas) + 1)
    shown = np.where(deltas > 0, deltas, np.nan)  # an exact 0 has no place on a log axis
    ax.plot(sweeps, shown, marker="o" if len(deltas) <= 30 else None, label="max |ΔV| of the sweep")
    if theta is not None:
        ax.axhline(theta, color="grey", linestyle="--", label=f"θ = {theta:g}")
    if np.any(deltas == 0):
        ax.plot([], [], " ", label="(sweeps with no change at all are not drawn)")
    ax.set_yscale("log")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("sweep")
    ax.set_ylabel("max_s |V_new(s) − V_old(s)|")
    ax.set_title(f"Value iteration converged in {len(deltas)} sweeps")
    ax.legend()
    return ax


def plot_q_learning_curve(
    returns: np.ndarray,
    window: int = 100,
    ax: Axes | None = None,
    reference: float | None = None,
    label: str = "Q-learning",
) -> Axes:
    """Return per episode during training, smoothed by a running mean.

    Args:
        returns: ``float[episodes]``, ``QLearningResult.returns``.
        window: running-mean window in episodes, >= 1.
        ax: axes to draw on; a new figure if None.
        reference: a level to draw as a dashed line (e.g. the optimal policy's success rate).
        label: legend label of the curve.

    Returns:
        The ``Axes``.
    """
    returns = np.asarray(returns, dtype=np.float64)
    smoothed = running_mean(returns, window)
    ax = _new_axes(ax)
    episodes = np.arange(1, len(returns) + 1)
    ax.plot(episodes, smoothed, label=f"{label} (mean of last {window})")
    if reference is not None:
        ax.axhline(reference, color="grey", linestyle="--", label=f"reference {reference:.2f}")
    ax.set_xlabel("episode")
    ax.set_ylabel("return (running mean)")
    ax.set_title("Learning curve")
    ax.legend(loc="lower right")
    return ax


def plot_policy_comparison(
    V_left: np.ndarray,
    policy_left: np.ndarray,
    V_right: np.ndarray,
    policy_right: np.ndarray,
    desc,
    titles: tuple[str, str] = ("value iteration", "Q-learning"),
) -> Figure:
    """Two value heat maps side by side on one colour scale (see ``plot_value_heatmap``).

    Returns:
        The ``Figure`` (two heat-map axes plus their colour bars).
    """
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 4.2), layout="constrained")
    low = float(min(np.min(V_left), np.min(V_right)))
    high = float(max(np.max(V_left), np.max(V_right)))
    plot_value_heatmap(V_left, policy_left, desc, ax=axes[0], title=titles[0], vmin=low, vmax=high)
    plot_value_heatmap(
        V_right, policy_right, desc, ax=axes[1], title=titles[1], vmin=low, vmax=high
    )
    return fig


def plot_maximisation_bias(
    results: dict[str, MaximisationBiasResult],
    epsilon: float,
    true_left_value: float,
) -> Figure:
    """The maximisation-bias experiment: % left from A, and the estimate of Q(A, left).

    Args:
        results: label -> ``maximisation_bias(...)`` result (e.g. Q-learning, double Q-learning),
            all with the same number of episodes.
        epsilon: the ε used; the dashed line ``ε / 2`` is how often an ε-greedy agent that has
            learned the optimal action (right) still goes left.
        true_left_value: the true ``Q(A, left)`` (``γ · reward_mean``), drawn dashed.

    Returns:
        A ``Figure`` with two axes: % of runs going left per episode, and mean Q(A, left).

    >>> from dqn_lessons.tabular import maximisation_bias
    >>> fig = plot_maximisation_bias({"Q": maximisation_bias(episodes=5, runs=4, seed=0)}, 0.1, -0.1)
    >>> [ax.get_ylabel() for ax in fig.axes]
    ['% of runs going left from A', 'mean estimate of Q(A, left)']
    >>> plt.close("all")
    """
    if not results:
        raise ValueError("results must hold at least one labelled MaximisationBiasResult")
    fig, (left_ax, value_ax) = plt.subplots(1, 2, figsize=(11.0, 4.0), layout="constrained")
    for label, result in results.items():
        episodes = np.arange(1, len(result.left) + 1)
        left_ax.plot(episodes, 100.0 * result.left, label=label)
        value_ax.plot(episodes, result.q_left, label=label)
    left_ax.axhline(
        100.0 * epsilon / 2,
        color="grey",
        linestyle="--",
        label=f"optimal with ε-greedy (ε/2 = {100 * epsilon / 2:g}%)",
    )
    left_ax.set_ylim(0.0, 100.0)
    left_ax.set_xlabel("episode")
    left_ax.set_ylabel("% of runs going left from A")
    left_ax.set_title("Maximisation bias: how often the worse action is taken")
    left_ax.legend()
    value_ax.axhline(
        true_left_value, color="grey", linestyle="--", label=f"true value {true_left_value:g}"
    )
    value_ax.set_xlabel("episode")
    value_ax.set_ylabel("mean estimate of Q(A, left)")
    value_ax.set_title("The estimate behind it")
    value_ax.legend()
    return fig


def value_iteration_view(
    gamma: float = 0.99, slippery: bool = True, map_name: str = "4x4"
) -> Figure:
    """Widget callback of lesson 01: solve FrozenLake for ``gamma`` and show V and convergence.

    Args:
        gamma: discount factor in [0, 1].
        slippery: FrozenLake's ``is_slippery``.
        map_name: ``"4x4"`` or ``"8x8"``.

    Returns:
        A ``Figure`` with the heat map (left) and the convergence plot (right).
    """
    env = make_frozen_lake(map_name=map_name, is_slippery=slippery)
    result = value_iteration(env.unwrapped.P, gamma)
    fig, (heat_ax, conv_ax) = plt.subplots(1, 2, figsize=(10.0, 4.0), layout="constrained")
    plot_value_heatmap(
        result.V,
        optimal_actions(result.Q, atol=1e-8),
        env.unwrapped.desc,
        ax=heat_ax,
        title=f"V* and greedy policy (γ = {gamma:g}, slippery = {slippery})",
    )
    plot_convergence(result.deltas, ax=conv_ax)
    return fig


def q_learning_view(
    alpha: float = 0.1,
    gamma: float = 0.99,
    epsilon: float = 0.1,
    episodes: int = 2000,
    seed: SeedLike = 0,
    slippery: bool = True,
    window: int = 100,
) -> Figure:
    """Widget callback of lesson 02: train tabular Q-learning on FrozenLake 4x4 and compare.

    Args:
        alpha, gamma, epsilon, episodes, seed: passed to ``q_learning``.
        slippery: FrozenLake's ``is_slippery``.
        window: running-mean window of the learning curve.

    Returns:
        A ``Figure``: the learning curve, Q-learning's ``max_a Q`` with its greedy policy, and
        value iteration's V* with its policy (same γ) for reference. The suptitle gives the
        fraction of non-terminal states where Q-learning's greedy action is optimal.
    """
    env = make_frozen_lake(is_slippery=slippery)
    P = env.unwrapped.P
    learned = q_learning(env, episodes, alpha, gamma, epsilon, seed=seed)
    optimal = value_iteration(P, gamma)
    policy = greedy_policy(learned.Q)
    agreement = policy_agreement(policy, optimal_actions(optimal.Q), ~terminal_states(P))
    fig, (curve_ax, learned_ax, optimal_ax) = plt.subplots(
        1, 3, figsize=(15.0, 4.2), layout="constrained"
    )
    plot_q_learning_curve(learned.returns, min(window, episodes), ax=curve_ax)
    V_learned = learned.Q.max(axis=1)
    high = float(max(V_learned.max(), optimal.V.max()))
    plot_value_heatmap(
        V_learned,
        optimal_actions(learned.Q, atol=1e-8),
        env.unwrapped.desc,
        ax=learned_ax,
        title="Q-learning: max_a Q(s, a)",
        vmin=0.0,
        vmax=high,
    )
    plot_value_heatmap(
        optimal.V,
        optimal_actions(optimal.Q, atol=1e-8),
        env.unwrapped.desc,
        ax=optimal_ax,
        title="value iteration: V*(s)",
        vmin=0.0,
        vmax=high,
    )
    fig.suptitle(
        f"α = {alpha:g}, γ = {gamma:g}, ε = {epsilon:g}, {episodes} episodes: greedy action "
        f"optimal in {agreement:.0%} of non-terminal states"
    )
    return fig


def table_growth(
    bins: list[int] | np.ndarray, steps: int = 20_000, seed: SeedLike = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Count the grid cells a random CartPole policy visits as the grid gets finer.

    Args:
        bins: intervals per feature to try (each >= 1).
        steps: environment steps of the random policy.
        seed: seeds the random policy (the same observations are used for every grid).

    Returns:
        ``(bins, visited, cells)``: ``int64[k]`` each; ``cells = bins ** 4`` is the table size.

    >>> table_growth([1, 2], steps=100, seed=0)[2].tolist()
    [1, 16]
    """
    bins = np.asarray(bins, dtype=np.int64)
    observations = random_policy_observations(make_cartpole(), steps, seed=seed)
    visited = np.array([count_visited_cells(observations, int(b), CARTPOLE_BOUNDS) for b in bins])
    return bins, visited, bins ** CARTPOLE_BOUNDS.shape[0]


def plot_table_growth(
    bins: np.ndarray, visited: np.ndarray, cells: np.ndarray, steps: int, ax: Axes | None = None
) -> Axes:
    """Table size against cells actually visited (log scale), from ``table_growth``.

    Args:
        bins, visited, cells: the output of ``table_growth``.
        steps: the number of observations (drawn as a dashed line: no more cells can be visited).
        ax: axes to draw on; a new figure if None.

    Returns:
        The ``Axes``.
    """
    ax = _new_axes(ax, figsize=(6.0, 4.0))
    ax.plot(bins, cells, marker="o", label="cells in the table (bins⁴)")
    ax.plot(bins, visited, marker="s", label="cells visited by a random policy")
    ax.axhline(steps, color="grey", linestyle="--", label=f"observations collected ({steps})")
    ax.set_yscale("log")
    ax.set_xlabel("bins per state feature")
    ax.set_ylabel("number of cells")
    ax.set_title("Discretising CartPole's 4-D state")
    ax.legend()
    return ax
