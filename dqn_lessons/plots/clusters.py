"""Figures of lessons 06-07: the cluster memory (paper §III-E, Fig. 4) and its weighted sampling.

A training run records its transitions ``(s, a, r, s', done)``
(``train(..., record_transitions=True)``), and :func:`fill_cluster_memory` replays them into a fresh :class:`~dqn_lessons.memory.ClusterMemory`
(a few thousand transitions take well under a second), recording the cluster sizes as it goes.
The figures then show what is stored, which cluster holds what, how the weights of §III-F
depend on the agent's current state, and how a batch is shared between the clusters.

Every function draws on a new figure (or the ``Axes`` it is given) and returns the ``Figure``;
nothing here calls ``plt.show()``. :func:`cluster_view` and :func:`weighting_view` are the
widget callbacks of the two lessons.

>>> import numpy as np
>>> from dqn_lessons.memory import ClusterMemory
>>> memory = ClusterMemory(capacity=6, state_dim=1, n_clusters=2, distance_on="state", seed=0)
>>> for x in [0.0, 5.0, 0.2, 4.9, 0.1]:
...     memory.add([x], action=0, reward=1.0, next_state=[x], terminated=False)
>>> cluster_labels(memory).tolist()  # storage order: cluster 0's transitions, then cluster 1's
[0, 0, 0, 1, 1]
>>> batch_composition(memory, 64, state=[0.0], weighting="reciprocal").tolist()
[64, 0]
>>> batch_composition(memory, 64, state=[1.0], weighting="normalised").tolist()
[51, 13]
"""

from __future__ import annotations

import math
from typing import NamedTuple

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from dqn_lessons.memory import (
    WEIGHTINGS,
    ClusterMemory,
    largest_remainder_shares,
    memory_states,
    normalised_weights,
    reciprocal_weights,
)
from dqn_lessons.plots.training import CARTPOLE_FEATURES
from dqn_lessons.train import Transitions
from dqn_lessons.validation import check_choice, check_int

__all__ = [
    "WEIGHTINGS",  # defined beside ClusterMemory, re-exported
    "ClusterFill",
    "Transitions",
    "WeightGrid",
    "batch_composition",
    "cluster_labels",
    "cluster_view",
    "cluster_weights_at",
    "fill_cluster_memory",
    "normalised_entropy",
    "plot_batch_composition",
    "plot_cluster_sizes",
    "plot_clusters",
    "plot_weight_heatmaps",
    "transitions_from_run",
    "weight_grid",
    "weighting_view",
]

_ROUNDINGS = ("largest_remainder", "floor")


class ClusterFill(NamedTuple):
    """A cluster memory filled from a stream, and its cluster sizes along the way.

    Attributes:
        memory: the filled :class:`~dqn_lessons.memory.ClusterMemory`.
        added: (T,) int64, the number of transitions added at each record.
        sizes: (T, n_clusters) int64, ``memory.cluster_sizes`` at each record.
    """

    memory: ClusterMemory
    added: np.ndarray
    sizes: np.ndarray


class WeightGrid(NamedTuple):
    """Cluster weights for a current state moved over a grid of two features.

    Attributes:
        x: (nx,) float64, the values of the first feature.
        y: (ny,) float64, the values of the second feature.
        weights: (ny, nx, k) float64, the weight of each of the ``k`` opened clusters when the
            current state has ``x[j]``, ``y[i]`` in the two features (the other features kept).
        features: the two feature indices.
    """

    x: np.ndarray
    y: np.ndarray
    weights: np.ndarray
    features: tuple[int, int]


# ----------------------------------------------------------------------------------------------
# Validation helpers
# ----------------------------------------------------------------------------------------------


def _check_weighting(weighting) -> str:
    return check_choice("weighting", weighting, WEIGHTINGS)


def _check_weightings(weightings) -> list[str]:
    checked = [_check_weighting(w) for w in weightings]
    if not checked:
        raise ValueError("weightings must name at least one weighting")
    return checked


def _check_features(features, state_dim: int) -> tuple[int, int]:
    try:
        pair = tuple(features)
    except TypeError:
        pair = ()
    if (
        len(pair) != 2
        or any(
            isinstance(f, (bool, np.bool_)) or not isinstance(f, (int, np.integer)) for f in pair
        )
        or not all(0 <= f < state_dim for f in pair)
        or pair[0] == pair[1]
    ):
        raise ValueError(
            f"features must be two different ints in [0, {state_dim - 1}], got {features!r}"
        )
    return int(pair[0]), int(pair[1])


def _check_memory(memory) -> ClusterMemory:
    if not isinstance(memory, ClusterMemory):
        raise ValueError(f"memory must be a ClusterMemory, got {type(memory).__name__}")
    if len(memory) == 0:
        raise ValueError("memory must hold at least one transition: add transitions first")
    return memory


def _check_current_state(state, state_dim: int, name: str = "current_state") -> np.ndarray:
    try:
        array = np.asarray(state, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be {state_dim} finite numbers, got {state!r}") from error
    if array.shape != (state_dim,) or not np.isfinite(array).all():
        raise ValueError(
            f"{name} must be a finite array of shape ({state_dim},), got {array.tolist()!r}"
        )
    return array


def _check_transitions(transitions) -> Transitions:
    if not isinstance(transitions, Transitions):
        raise ValueError(
            f"transitions must be a Transitions (see transitions_from_run), "
            f"got {type(transitions).__name__}"
        )
    if transitions.actions.shape[0] == 0:
        raise ValueError("transitions must hold at least one transition, got 0")
    return transitions


def _feature_name(feature: int) -> str:
    return CARTPOLE_FEATURES[feature] if feature < len(CARTPOLE_FEATURES) else f"feature {feature}"


def _opened(memory: ClusterMemory) -> int:
    """Clusters opened so far (they open in order, so these are clusters 0 .. opened-1)."""
    return int((memory.cluster_sizes > 0).sum())


# ----------------------------------------------------------------------------------------------
# Transitions from a recorded run, and replaying them into a cluster memory
# ----------------------------------------------------------------------------------------------


def transitions_from_run(result) -> Transitions:
    """The transitions a run recorded (``train(..., record_transitions=True)``).

    Raises:
        ValueError: if the run did not record them.
    """
    transitions = getattr(result, "transitions", None)
    if transitions is None:
        raise ValueError("result has no transitions: train with record_transitions=True")
    return _check_transitions(transitions)


def fill_cluster_memory(
    transitions: Transitions,
    n_clusters: int,
    capacity: int = 2000,
    weighting: str = "uniform",
    distance_on: str = "transition",
    seed=0,
    record_every: int | None = None,
) -> ClusterFill:
    """Replay ``transitions`` in order into a fresh cluster memory, recording its cluster sizes.

    Args:
        transitions: the stream (see :func:`transitions_from_run`).
        n_clusters: k, an int in [1, capacity].
        capacity: the memory's size (the paper: 2000).
        weighting: the memory's weighting (``"uniform"``, ``"normalised"``, ``"reciprocal"``).
        distance_on: ``"transition"`` (the paper) or ``"state"``.
        seed: the memory's seed.
        record_every: record the sizes after every this many additions (default: about 200
            records over the stream); the last addition is always recorded.

    Returns:
        A :class:`ClusterFill`.

    Raises:
        ValueError: naming the bad argument.

    >>> stream = Transitions(np.zeros((5, 1), np.float32), np.zeros(5, np.int64),
    ...                      np.ones(5, np.float32), np.zeros((5, 1), np.float32),
    ...                      np.zeros(5, bool))
    >>> fill = fill_cluster_memory(stream, n_clusters=2, capacity=4, record_every=2)
    >>> fill.added.tolist(), fill.sizes.tolist()  # identical transitions: ties go to cluster 0
    ([2, 4, 5], [[1, 1], [2, 1], [2, 1]])
    """
    transitions = _check_transitions(transitions)
    capacity = check_int("capacity", capacity, 1)
    n_clusters = check_int("n_clusters", n_clusters, 1, capacity)
    n = transitions.actions.shape[0]
    if record_every is None:
        record_every = max(1, n // 200)
    record_every = check_int("record_every", record_every, 1)
    memory = ClusterMemory(
        capacity,
        transitions.states.shape[1],
        n_clusters,
        weighting=_check_weighting(weighting),
        distance_on=distance_on,
        seed=seed,
    )
    s, a, r, s2, t = transitions
    actions, rewards, terminated = a.tolist(), r.tolist(), t.tolist()
    added, sizes = [], []
    for i in range(n):
        memory.add(s[i], actions[i], rewards[i], s2[i], terminated[i])
        if (i + 1) % record_every == 0 or i == n - 1:
            added.append(i + 1)
            sizes.append(memory.cluster_sizes)
    return ClusterFill(memory, np.asarray(added, dtype=np.int64), np.asarray(sizes, np.int64))


def cluster_labels(memory: ClusterMemory) -> np.ndarray:
    """Which cluster each stored transition is in, in the order of ``memory_states(memory)``.

    The stored transitions come cluster by cluster (``ClusterMemory.states``), so this is the
    memory's ``labels``.

    Returns:
        (len(memory),) int64; ``np.bincount(labels, minlength=k)`` equals ``cluster_sizes``.
    """
    return _check_memory(memory).labels.astype(np.int64)


# ----------------------------------------------------------------------------------------------
# Weights (§III-F) and batch composition
# ----------------------------------------------------------------------------------------------


def cluster_weights_at(memory: ClusterMemory, states, weighting: str) -> np.ndarray:
    """The share each opened cluster would get for each of many current states.

    The distance is Euclidean between the current state and each centre's *state*
    (``memory.centres``), as in :meth:`ClusterMemory.cluster_weights`, whatever the memory's
    own weighting; the formulas are the package's :func:`normalised_weights` and
    :func:`reciprocal_weights`.

    Args:
        memory: a non-empty ClusterMemory.
        states: (G, d) current states (or one (d,) state).
        weighting: ``"uniform"``, ``"normalised"`` or ``"reciprocal"``.

    Returns:
        (G, k) float64 (or (k,) for one state), each row summing to 1; ``k`` = opened clusters.
    """
    memory = _check_memory(memory)
    weighting = _check_weighting(weighting)
    array = np.asarray(states, dtype=np.float64)
    single = array.ndim == 1
    grid = array[None] if single else array
    if grid.ndim != 2 or grid.shape[1] != memory.state_dim or not np.isfinite(grid).all():
        raise ValueError(
            f"states must be finite with shape (G, {memory.state_dim}) or ({memory.state_dim},), "
            f"got shape {array.shape}"
        )
    k = _opened(memory)
    if weighting == "uniform":
        weights = np.full((grid.shape[0], k), 1.0 / k)
    else:
        centres = memory.centres[:k].astype(np.float64)
        distances = np.sqrt(((grid[:, None, :] - centres[None]) ** 2).sum(axis=2))
        formula = normalised_weights if weighting == "normalised" else reciprocal_weights
        weights = np.stack([formula(row) for row in distances])
    return weights[0] if single else weights


def batch_composition(
    memory: ClusterMemory,
    batch_size: int,
    state=None,
    weighting: str | None = None,
    rounding: str = "largest_remainder",
) -> np.ndarray:
    """How many of a batch each cluster gives, for the current ``state``.

    ``rounding="largest_remainder"`` is what :meth:`ClusterMemory.sample` does (the batch
    always has ``batch_size`` transitions); ``"floor"`` is the paper's public code, whose
    batches lost the fractional parts.

    Args:
        memory: a non-empty ClusterMemory.
        batch_size: an int >= 1.
        state: (d,) the current state (needed unless the weighting is ``"uniform"``).
        weighting: the weighting to apply (default: the memory's own).
        rounding: ``"largest_remainder"`` or ``"floor"``.

    Returns:
        (n_clusters,) int64 counts, 0 for clusters not opened yet.
    """
    memory = _check_memory(memory)
    batch_size = check_int("batch_size", batch_size, 1)
    weighting = memory.weighting if weighting is None else _check_weighting(weighting)
    if rounding not in _ROUNDINGS:
        raise ValueError(f"rounding must be one of {_ROUNDINGS}, got {rounding!r}")
    k = _opened(memory)
    if weighting == "uniform":
        weights = np.full(k, 1.0 / k)
    else:
        if state is None:
            raise ValueError(f"state is required for weighting={weighting!r}")
        state = _check_current_state(state, memory.state_dim, "state")
        weights = cluster_weights_at(memory, state, weighting)
    if rounding == "floor":
        shares = np.floor(weights * batch_size).astype(np.int64)
    else:
        shares = largest_remainder_shares(weights, batch_size)
    counts = np.zeros(memory.n_clusters, dtype=np.int64)
    counts[:k] = shares
    return counts


def weight_grid(
    memory: ClusterMemory,
    weighting: str,
    current_state,
    features=(1, 3),
    grid: int = 41,
    extent=None,
) -> WeightGrid:
    """The cluster weights as the current state moves over a grid of two features.

    The current state keeps its other features; ``features`` are set to every grid point.

    Args:
        memory: a non-empty ClusterMemory.
        weighting: ``"uniform"``, ``"normalised"`` or ``"reciprocal"``.
        current_state: (d,) the state whose two features are varied.
        features: the two feature indices (x, y); default cart and pole angular velocity, the
            features with the largest spread, which dominate the Euclidean distance.
        grid: points per axis (an int >= 2).
        extent: ``(x_min, x_max, y_min, y_max)``; default the stored states' range, padded 10 %.

    Returns:
        A :class:`WeightGrid` with (grid, grid, k) weights.
    """
    memory = _check_memory(memory)
    weighting = _check_weighting(weighting)
    fx, fy = _check_features(features, memory.state_dim)
    current = _check_current_state(current_state, memory.state_dim)
    grid = check_int("grid", grid, 2)
    if extent is None:
        stored = memory_states(memory)
        extent = []
        for f in (fx, fy):
            low, high = float(stored[:, f].min()), float(stored[:, f].max())
            pad = 0.1 * (high - low) or 0.1
            extent += [low - pad, high + pad]
    extent = np.asarray(extent, dtype=np.float64)
    if (
        extent.shape != (4,)
        or not np.isfinite(extent).all()
        or not (extent[0] < extent[1] and extent[2] < extent[3])
    ):
        raise ValueError(f"extent must be finite (x_min < x_max, y_min < y_max), got {extent}")
    x = np.linspace(extent[0], extent[1], grid)
    y = np.linspace(extent[2], extent[3], grid)
    points = np.tile(current, (grid * grid, 1))
    xx, yy = np.meshgrid(x, y)
    points[:, fx], points[:, fy] = xx.ravel(), yy.ravel()
    weights = cluster_weights_at(memory, points, weighting).reshape(grid, grid, -1)
    return WeightGrid(x, y, weights, (fx, fy))


# ----------------------------------------------------------------------------------------------
# Figures
# ----------------------------------------------------------------------------------------------


def _new_axes(ax: Axes | None, figsize=(6.0, 4.5)) -> Axes:
    if ax is not None:
        return ax
    _, ax = plt.subplots(figsize=figsize, layout="constrained")
    return ax


def _colours(k: int) -> np.ndarray:
    cmap = plt.get_cmap("tab10" if k <= 10 else "tab20")
    return cmap(np.arange(k) % cmap.N)


def _mark_centres(ax: Axes, memory: ClusterMemory, fx: int, fy: int, colours) -> None:
    k = _opened(memory)
    centres = memory.centres[:k]
    ax.scatter(
        centres[:, fx],
        centres[:, fy],
        s=160,
        marker="X",
        c=colours[:k],
        edgecolors="black",
        linewidths=1.2,
        label="centre (oldest member)",
        zorder=3,
    )


def plot_clusters(
    memory: ClusterMemory, features=(2, 3), ax: Axes | None = None, title: str | None = None
) -> Figure:
    """Stored states over two features, coloured by cluster, centres marked (the paper's Fig. 4).

    Args:
        memory: a non-empty ClusterMemory.
        features: the (x, y) feature indices; default pole angle and pole angular velocity.
        ax: draw here (default: a new figure).
        title: default ``"k = …: … stored transitions"``.

    Returns:
        The Figure.
    """
    memory = _check_memory(memory)
    fx, fy = _check_features(features, memory.state_dim)
    ax = _new_axes(ax)
    states = memory_states(memory)
    labels = cluster_labels(memory)
    colours = _colours(memory.n_clusters)
    ax.scatter(states[:, fx], states[:, fy], s=6, c=colours[labels], alpha=0.6, linewidths=0)
    _mark_centres(ax, memory, fx, fy, colours)
    ax.set_xlabel(_feature_name(fx))
    ax.set_ylabel(_feature_name(fy))
    ax.set_title(
        title
        or f"k = {memory.n_clusters}: {len(memory)} stored transitions by cluster\n"
        f"(distance over the {memory.distance_on})"
    )
    ax.legend(loc="upper right", fontsize="small")
    return ax.figure


def plot_cluster_sizes(
    added, sizes, cluster_capacity: int | None = None, ax: Axes | None = None
) -> Figure:
    """Each cluster's size as the stream is added (one line per cluster).

    Args:
        added: (T,) transitions added at each record (``ClusterFill.added``).
        sizes: (T, k) cluster sizes (``ClusterFill.sizes``).
        cluster_capacity: draw the per-cluster cap as a dashed line.
        ax: draw here (default: a new figure).

    Returns:
        The Figure.
    """
    added = np.asarray(added)
    sizes = np.asarray(sizes)
    if sizes.ndim != 2 or added.shape != (sizes.shape[0],) or sizes.shape[0] == 0:
        raise ValueError(
            f"sizes must be (T, k) and added (T,), with T >= 1, got {sizes.shape} and {added.shape}"
        )
    k = sizes.shape[1]
    ax = _new_axes(ax)
    colours = _colours(k)
    for c in range(k):
        ax.plot(
            added, sizes[:, c], color=colours[c], lw=1.5, label=f"cluster {c}" if k <= 8 else None
        )
    if cluster_capacity is not None:
        ax.axhline(cluster_capacity, color="grey", ls="--", lw=1, label="cluster capacity")
    ax.set_xlabel("transitions added")
    ax.set_ylabel("transitions in the cluster")
    ax.set_title(f"k = {k}: cluster sizes as the run's transitions arrive")
    ax.legend(loc="best", fontsize="small", ncol=2)
    return ax.figure


def _draw_heatmap(ax: Axes, memory, heat: WeightGrid, cluster, current, weighting: str):
    fx, fy = heat.features
    if cluster is None:
        values, what = heat.weights.max(axis=2), "weight of the nearest centre's cluster"
    else:
        values, what = heat.weights[:, :, cluster], f"weight of cluster {cluster}"
    dx, dy = (heat.x[1] - heat.x[0]) / 2, (heat.y[1] - heat.y[0]) / 2  # pixel centres on the grid
    image = ax.imshow(
        values,
        origin="lower",
        aspect="auto",
        vmin=0.0,
        vmax=1.0,
        cmap="viridis",
        extent=(heat.x[0] - dx, heat.x[-1] + dx, heat.y[0] - dy, heat.y[-1] + dy),
    )
    states = memory_states(memory)
    ax.scatter(states[:, fx], states[:, fy], s=2, c="white", alpha=0.25, linewidths=0)
    colours = _colours(memory.n_clusters)
    _mark_centres(ax, memory, fx, fy, colours)
    ax.scatter(
        [current[fx]],
        [current[fy]],
        marker="*",
        s=220,
        c="red",
        edgecolors="white",
        label="current state",
        zorder=4,
    )
    ax.set_xlabel(_feature_name(fx))
    ax.set_ylabel(_feature_name(fy))
    ax.set_title(f"{weighting}, k = {memory.n_clusters}")
    ax.legend(loc="upper right", fontsize="x-small")
    colorbar = ax.figure.colorbar(image, ax=ax)
    colorbar.set_label(what)
    return image


def plot_weight_heatmaps(
    memory: ClusterMemory,
    current_state,
    weightings=("normalised", "reciprocal"),
    features=(1, 3),
    grid: int = 41,
    cluster: int | None = None,
) -> Figure:
    """One heat map per weighting: a cluster's weight as the current state moves (§III-F).

    Args:
        memory: a non-empty ClusterMemory.
        current_state: (d,) the state whose two ``features`` are varied (marked by a star).
        weightings: the weightings to compare, one panel each.
        features: the (x, y) feature indices.
        grid: points per axis.
        cluster: show this cluster's weight; default (None) the largest weight, which is the
            nearest centre's (both formulas decrease with the distance).

    Returns:
        The Figure.
    """
    memory = _check_memory(memory)
    weightings = _check_weightings(weightings)
    if cluster is not None:
        cluster = check_int("cluster", cluster, 0, _opened(memory) - 1)
    current = _check_current_state(current_state, memory.state_dim)
    fig, axes = plt.subplots(
        1,
        len(weightings),
        figsize=(5.5 * len(weightings), 4.5),
        layout="constrained",
        squeeze=False,
    )
    for ax, weighting in zip(axes[0], weightings, strict=True):
        heat = weight_grid(memory, weighting, current, features, grid)
        _draw_heatmap(ax, memory, heat, cluster, current, weighting)
    return fig


def plot_batch_composition(
    memory: ClusterMemory,
    batch_size: int,
    state,
    weightings=WEIGHTINGS,
    ax: Axes | None = None,
) -> Figure:
    """Grouped bars: how many of a batch each cluster gives, per weighting.

    Args:
        memory: a non-empty ClusterMemory.
        batch_size: an int >= 1.
        state: (d,) the current state.
        weightings: one group of bars per weighting.
        ax: draw here (default: a new figure).

    Returns:
        The Figure.
    """
    memory = _check_memory(memory)
    weightings = _check_weightings(weightings)
    ax = _new_axes(ax, figsize=(7.0, 4.0))
    k = memory.n_clusters
    width = 0.8 / len(weightings)
    for i, weighting in enumerate(weightings):
        counts = batch_composition(memory, batch_size, state, weighting)
        ax.bar(
            np.arange(k) + (i - (len(weightings) - 1) / 2) * width, counts, width, label=weighting
        )
    ax.set_xticks(np.arange(k))
    ax.set_xlabel("cluster")
    ax.set_ylabel(f"transitions in a batch of {batch_size}")
    ax.set_title(f"k = {k}: batch composition for the current state")
    ax.legend(fontsize="small")
    return ax.figure


# ----------------------------------------------------------------------------------------------
# Widget callbacks
# ----------------------------------------------------------------------------------------------


def cluster_view(
    n_clusters: int,
    transitions: Transitions,
    distance_on: str = "transition",
    features=(2, 3),
    capacity: int = 2000,
    seed=0,
) -> Figure:
    """Widget callback of lesson 06: replay ``transitions`` into k clusters and show them.

    Left: the stored states coloured by cluster with the centres (Fig. 4); right: the cluster
    sizes as the transitions arrive.

    Args:
        n_clusters: k (the slider), an int in [1, capacity].
        transitions: the stream to replay (see :func:`transitions_from_run`).
        distance_on: ``"transition"`` or ``"state"``.
        features: the (x, y) features of the scatter.
        capacity: the memory's size.
        seed: the memory's seed.

    Returns:
        The Figure (two panels).
    """
    fill = fill_cluster_memory(
        transitions, n_clusters, capacity, distance_on=distance_on, seed=seed
    )
    fig, (left, right) = plt.subplots(1, 2, figsize=(12.0, 4.5), layout="constrained")
    plot_clusters(fill.memory, features, ax=left)
    plot_cluster_sizes(fill.added, fill.sizes, fill.memory.cluster_capacity, ax=right)
    return fig


def weighting_view(
    n_clusters: int,
    weighting: str,
    transitions: Transitions,
    current_state=None,
    features=(1, 3),
    batch_size: int = 64,
    capacity: int = 2000,
    distance_on: str = "transition",
    grid: int = 41,
    seed=0,
) -> Figure:
    """Widget callback of lesson 07: the weights and the batch they give, for k and a weighting.

    Left: the nearest centre's weight as the current state moves over two features (a heat map,
    centres and current state marked); right: the batch composition at the current state.

    Args:
        n_clusters: k (the slider), an int in [1, capacity].
        weighting: ``"uniform"``, ``"normalised"`` or ``"reciprocal"`` (the dropdown).
        transitions: the stream to replay into the memory.
        current_state: (d,) the agent's current state; default the stream's last ``s'`` (the
            state the training loop passes when it samples).
        features: the (x, y) features of the heat map.
        batch_size: the batch to share out.
        capacity, distance_on, grid, seed: the memory and the heat map's resolution.

    Returns:
        The Figure (two panels).
    """
    weighting = _check_weighting(weighting)
    transitions = _check_transitions(transitions)
    fill = fill_cluster_memory(
        transitions, n_clusters, capacity, weighting=weighting, distance_on=distance_on, seed=seed
    )
    memory = fill.memory
    if current_state is None:
        current_state = transitions.next_states[-1]
    current = _check_current_state(current_state, memory.state_dim)
    fig, (left, right) = plt.subplots(
        1, 2, figsize=(12.0, 4.5), layout="constrained", width_ratios=(1.2, 1.0)
    )
    heat = weight_grid(memory, weighting, current, features, grid)
    _draw_heatmap(left, memory, heat, None, current, weighting)
    counts = batch_composition(memory, batch_size, current, weighting)
    k = memory.n_clusters
    right.bar(np.arange(k), counts, color=_colours(k))
    right.set_xticks(np.arange(k) if k <= 16 else np.linspace(0, k - 1, 9).astype(int))
    right.set_xlabel("cluster")
    right.set_ylabel(f"transitions in a batch of {batch_size}")
    top = counts.max() / batch_size
    entropy = normalised_entropy(counts / batch_size)
    right.set_title(
        f"{weighting}, k = {k}: largest share {top:.0%}, normalised entropy {entropy:.2f}"
    )
    return fig


def normalised_entropy(weights) -> float:
    """Entropy of ``weights`` (summing to 1) divided by log(k): 1 if equal, 0 if one takes all.

    >>> normalised_entropy([0.25, 0.25, 0.25, 0.25]), normalised_entropy([1.0, 0.0, 0.0])
    (1.0, 0.0)
    """
    w = np.asarray(weights, dtype=np.float64)
    if w.size <= 1:
        return 1.0
    positive = w[w > 0]
    return max(0.0, float(-(positive * np.log(positive)).sum() / math.log(w.size)))
