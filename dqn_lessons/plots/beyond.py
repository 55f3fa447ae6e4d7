"""Lesson 09's figures and helpers: the sum tree checked, overestimation, and the multi-agent run.

- :func:`sumtree_frequencies` / :func:`plot_sampling_check`: draw from a
  :class:`~dqn_lessons.memory.SumTree` many times and set the observed frequencies beside
  ``P(i) = p_i / Σ p``;
- :func:`max_bias` / :func:`plot_overestimation`: the upward bias of ``max_a`` over noisy
  estimates, and the double estimator that reduces it (the idea behind Double DQN): exactly
  unbiased only when the two estimates' errors are independent and all true values are equal;
  biased upward when the errors are correlated (a target network is a lagged copy of the online
  one), and biased *downward* when the true values differ;
- :func:`plot_multiagent`: per-agent scores and memory coverage of lesson 09's multi-agent
  experiment (:mod:`dqn_lessons.multiagent`);
- :func:`section_results`: which runs a section of the lesson reads.

Every plotting function returns a ``Figure`` and never calls ``plt.show()``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from dqn_lessons.memory import SumTree
from dqn_lessons.seeding import SeedLike, as_generator
from dqn_lessons.validation import check_int

from .training import CARTPOLE_FEATURES

__all__ = [
    "max_bias",
    "plot_multiagent",
    "plot_overestimation",
    "plot_sampling_check",
    "section_results",
    "sumtree_frequencies",
]


def sumtree_frequencies(
    tree: SumTree, draws: int = 100_000, seed: SeedLike = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Sample ``tree`` ``draws`` times (uniform prefix sums in ``[0, total)``) and count.

    Args:
        tree: a sum tree with a positive total.
        draws: the number of draws, an int >= 1.
        seed: the generator of the prefix sums.

    Returns:
        ``(expected, observed)``, each ``(capacity,)`` float64: ``value_i / total`` and the
        share of draws that landed on ``i``.

    >>> tree = SumTree(4)
    >>> tree.update_many(np.arange(4), np.array([1.0, 0.0, 3.0, 4.0]))
    >>> expected, observed = sumtree_frequencies(tree, draws=20_000)
    >>> expected.tolist(), bool(np.abs(observed - expected).max() < 0.02), float(observed[1])
    ([0.125, 0.0, 0.375, 0.5], True, 0.0)
    """
    if not isinstance(tree, SumTree):
        raise ValueError(f"tree must be a SumTree, got {type(tree).__name__}")
    draws = check_int("draws", draws, 1)
    if not tree.total > 0:
        raise ValueError(f"tree must have a positive total, got {tree.total}")
    rng = as_generator(seed)
    found = tree.find(rng.random(int(draws)) * tree.total)
    observed = np.bincount(found, minlength=tree.capacity) / draws
    return tree.values / tree.total, observed


def plot_sampling_check(expected, observed, draws: int | None = None) -> Figure:
    """Bars of ``P(i)`` beside the observed sampling frequency of every leaf."""
    expected, observed = np.asarray(expected, float), np.asarray(observed, float)
    if expected.ndim != 1 or expected.shape != observed.shape:
        raise ValueError(
            f"expected and observed must be 1-D of one shape, got {expected.shape} and "
            f"{observed.shape}"
        )
    fig, ax = plt.subplots(figsize=(7.0, 3.8), layout="constrained")
    x = np.arange(expected.size)
    ax.bar(x - 0.2, expected, width=0.4, label="P(i) = p_i / Σ p (the tree's values)")
    ax.bar(x + 0.2, observed, width=0.4, label="observed share of draws")
    ax.set_xticks(x)
    ax.set_xlabel("leaf i (memory slot)")
    ax.set_ylabel("probability")
    note = f" ({draws:,} draws)" if draws else ""
    ax.set_title(f"Sampling through the sum tree matches P(i){note}")
    ax.legend(fontsize=8)
    return fig


def max_bias(
    n_actions: Sequence[int] = (2, 4, 8, 16, 32),
    noise: float = 1.0,
    trials: int = 20_000,
    seed: SeedLike = 0,
    correlation: float = 0.0,
    gap: float = 0.0,
) -> dict[str, np.ndarray]:
    """The bias of two estimators of ``max_a Q(a)``, from noisy estimates ``A`` and ``B``.

    The true values are ``Q(a) = -gap · a`` for ``a = 0 .. k-1`` (all 0 when ``gap = 0``; the
    best is always ``Q(0) = 0``). Each trial draws ``A(a) = Q(a) + noise · Z1(a)`` and
    ``B(a) = Q(a) + noise · (ρ Z1(a) + sqrt(1 - ρ²) Z2(a))`` with standard normal ``Z1, Z2``
    and ``ρ = correlation``, then:

    * single (DQN's target): ``max_a A(a)``, biased upward (never below the true max on
      average: the max of the means is at most the mean of the max);
    * double (Double DQN's): ``B(argmax_a A(a))``. With ``ρ = 0`` and ``gap = 0`` it is
      exactly unbiased (the noise that won the argmax is not the noise that values it). With
      ``ρ > 0`` part of the lucky noise is shared, so it is biased upward, less than single.
      With ``gap > 0`` a noisy argmax sometimes picks a worse action, valued fairly, so it is
      biased *downward*: Double DQN can underestimate.

    Args:
        n_actions: action counts k to try (ints >= 1).
        noise: the estimates' standard deviation (> 0).
        trials: trials per action count (an int >= 1).
        seed: the generator (an int, a Generator or None).
        correlation: ρ in [0, 1], the correlation of A's and B's errors.
        gap: the step between consecutive true values (>= 0).

    Returns:
        ``{"n_actions", "single", "double", "correlation", "gap"}``: the first three
        ``(len(n_actions),)`` arrays, each estimator's mean over the trials minus the true
        maximum 0 (so, its bias); the last two the settings.

    >>> bias = max_bias((1, 2), trials=50_000)
    >>> bool(abs(bias["single"][0]) < 0.02), round(float(bias["single"][1]), 1)  # 1/√π ≈ 0.56
    (True, 0.6)
    >>> bool(max_bias((8,), correlation=0.8)["double"][0] > 0.5)  # shared luck: still biased up
    True
    >>> bool(max_bias((8,), gap=0.3)["double"][0] < -0.1)  # unequal values: biased down
    True
    """
    counts = np.asarray(n_actions)
    if counts.ndim != 1 or counts.size == 0 or counts.dtype.kind not in "iu" or counts.min() < 1:
        raise ValueError(f"n_actions must be a non-empty list of ints >= 1, got {n_actions!r}")
    if not (np.isfinite(noise) and noise > 0):
        raise ValueError(f"noise must be a finite number > 0, got {noise!r}")
    trials = check_int("trials", trials, 1)
    if not (np.isfinite(correlation) and 0.0 <= correlation <= 1.0):
        raise ValueError(f"correlation must be in [0, 1], got {correlation!r}")
    if not (np.isfinite(gap) and gap >= 0.0):
        raise ValueError(f"gap must be a finite number >= 0, got {gap!r}")
    rng = as_generator(seed)
    single, double = [], []
    for k in counts:
        q = -gap * np.arange(int(k))  # true values; the best is Q(0) = 0
        z1 = rng.normal(0.0, 1.0, size=(trials, int(k)))
        z2 = rng.normal(0.0, 1.0, size=(trials, int(k)))
        a = q + noise * z1
        b = q + noise * (correlation * z1 + np.sqrt(1.0 - correlation**2) * z2)
        single.append(a.max(axis=1).mean())
        double.append(b[np.arange(trials), a.argmax(axis=1)].mean())
    return {
        "n_actions": counts,
        "single": np.array(single),
        "double": np.array(double),
        "correlation": float(correlation),
        "gap": float(gap),
    }


def plot_overestimation(
    bias: Mapping[str, np.ndarray], title: str | None = None, ax=None
) -> Figure:
    """The two estimators' bias (from :func:`max_bias`) against the number of actions.

    The default title names the setting: independent errors and equal true values (where the
    double estimator is exactly unbiased), or the correlation and gap used.
    """
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.5, 3.8), layout="constrained")
    else:
        fig = ax.figure
    counts = bias["n_actions"]
    ax.plot(counts, bias["single"], "o-", label="max_a A(a)   (DQN target)")
    ax.plot(counts, bias["double"], "s-", label="B(argmax_a A(a))   (Double DQN)")
    ax.axhline(0.0, color="black", lw=1.0, ls="--", label="true max Q = 0")
    ax.set_xscale("log", base=2)
    ax.set_xticks(counts, [str(int(k)) for k in counts])
    ax.set_xlabel("number of actions")
    ax.set_ylabel("mean estimate of max Q (bias)")
    if title is None:
        rho, gap = float(bias.get("correlation", 0.0)), float(bias.get("gap", 0.0))
        if rho == 0.0 and gap == 0.0:
            title = (
                "Independent errors, equal true values:\n"
                "the max is biased upward, the double estimator is not"
            )
        else:
            setting = ", ".join(
                part
                for part in (
                    f"errors correlated (ρ = {rho:g})" if rho else "",
                    f"true values 0, −{gap:g}, −{2 * gap:g}, …" if gap else "",
                )
                if part
            )
            verdict = (
                "the double estimator underestimates"
                if gap
                else "decoupling reduces the bias, it does not remove it"
            )
            title = f"{setting}:\n{verdict}"
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=8)
    return fig


def plot_multiagent(
    scores: Mapping[str, np.ndarray],
    coverage: Mapping[str, np.ndarray],
    feature_names: Sequence[str] = CARTPOLE_FEATURES,
) -> Figure:
    """Lesson 09's multi-agent experiment: per-agent scores, and what each memory spans.

    Args:
        scores: ``{mode: (n_agents,) agent scores}`` (NaN: no scored episode, not drawn).
        coverage: ``{mode: (n_agents, d) memory coverage}`` (:func:`memory_coverage`).
        feature_names: the ``d`` feature labels.

    Returns:
        The Figure, two Axes: left, each agent's score as a dot and the mean as a bar; right,
        the mean coverage per feature and mode.
    """
    if not scores or set(scores) != set(coverage):
        raise ValueError("scores and coverage must be non-empty and name the same modes")
    modes = list(scores)
    fig, (left, right) = plt.subplots(1, 2, figsize=(12.0, 4.2), layout="constrained")
    for i, mode in enumerate(modes):
        values = np.asarray(scores[mode], float)
        finite = values[np.isfinite(values)]
        left.bar(i, finite.mean() if finite.size else 0.0, color=f"C{i}", alpha=0.35)
        left.plot(np.full(finite.size, i), finite, "o", color=f"C{i}")
    left.set_xticks(range(len(modes)), modes)
    left.set_ylabel("agent score (mean steps per scored episode)")
    n_agents = len(next(iter(scores.values())))
    left.set_title(f"Each agent's score (dots; {n_agents} agents per mode) and the mean (bar)")
    width = 0.8 / len(modes)
    x = np.arange(len(feature_names))
    for i, mode in enumerate(modes):
        mean = np.asarray(coverage[mode], float).mean(axis=0)
        right.bar(
            x + (i - (len(modes) - 1) / 2) * width, mean, width=width, color=f"C{i}", label=mode
        )
    right.set_xticks(x, ["\n".join(name.rsplit(" ", 1)) for name in feature_names])
    right.set_ylim(0, 1.05)
    right.set_ylabel("memory range / range visited by all agents")
    right.set_title("How much of the joint experience the memory still spans (end of run)")
    right.legend(fontsize=8)
    return fig


def section_results(
    shipped: Mapping[str, Sequence] | None,
    names: Sequence[str],
    quick_dir: str | os.PathLike,
    seeds: Sequence[int] = (0, 1),
    progress: bool = True,
) -> tuple[dict[str, list], str]:
    """The runs one section of the lesson compares, all from one budget.

    If ``shipped`` holds runs of every config in ``names``, those are used. Otherwise all of
    ``names`` run on the tiny quick budget through :func:`~dqn_lessons.experiments.run_grid`
    (into ``quick_dir``, where earlier sections' runs are reused), so that a section never
    sets quick runs beside full ones.

    Returns:
        ``({name: runs}, source)`` with ``source`` ``"shipped"`` or ``"quick"``.
    """
    from dqn_lessons.experiments import load_results, run_grid

    if shipped and all(name in shipped for name in names):
        return {name: list(shipped[name]) for name in names}, "shipped"
    run_grid(list(names), list(seeds), quick_dir, quick=True, progress=progress)
    loaded = load_results(quick_dir)
    return {name: loaded[name] for name in names}, "quick"
