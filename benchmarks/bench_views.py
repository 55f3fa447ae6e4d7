"""How long the lessons' widget redraws and one exercise check take (a widget should redraw
in well under a second; the check cell of exercise 06.3 should answer in about one).

These were assertions in the unit tests (< 1 s, < 2 s); a parallel suite on two busy cores is
no place for a wall-clock limit, so they are measured here instead. Run from the repository
root::

    python benchmarks/bench_views.py            # the median of 5 runs of each
    python benchmarks/bench_views.py --repeats 1

The widgets: lesson 04's ``modified_epsilon_view`` (the paper's Fig. 3 over the demo episodes)
and lesson 05's ``quantile_bins_view`` (2000 skewed states, 16 bins per feature); the check:
``checks.lesson06.check_cluster_stream`` given a reference answer.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dqn_lessons.checks import exercise, lesson06  # noqa: E402
from dqn_lessons.plots.exploration import modified_epsilon_view  # noqa: E402
from dqn_lessons.plots.quantile import quantile_bins_view  # noqa: E402

GOALS = {"lesson 04 modified_epsilon_view": 1.0, "lesson 05 quantile_bins_view": 1.0}
GOALS["lesson 06 check_cluster_stream"] = 2.0


@exercise("06.3", "online clustering with eviction")
def cluster_stream(vectors, n_clusters, capacity):
    """A reference answer to exercise 06.3 (as in tests/test_checks_lesson06.py)."""
    size = capacity // n_clusters
    clusters = [[] for _ in range(n_clusters)]
    for i, x in enumerate(vectors):
        if i < n_clusters:
            clusters[i].append(i)
            continue
        centres = np.array([vectors[cluster[0]] for cluster in clusters])
        c = int(np.argmin(np.linalg.norm(centres - x, axis=1)))
        if len(clusters[c]) == size:
            clusters[c].pop(0)
        clusters[c].append(i)
    return clusters


def skewed_states(n: int = 2000, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return (rng.standard_t(df=1.5, size=(n, 4)) * 0.05).astype(np.float32)


def seconds(function, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
        plt.close("all")
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    states = skewed_states()
    cases = {
        "lesson 04 modified_epsilon_view": lambda: modified_epsilon_view(
            0.001, 0.1, 0.001, 0.1, "geometric"
        ),
        "lesson 05 quantile_bins_view": lambda: quantile_bins_view(states, 16, seed=0),
        "lesson 06 check_cluster_stream": lambda: lesson06.check_cluster_stream(cluster_stream),
    }
    for name, function in cases.items():
        median = seconds(function, args.repeats)
        verdict = "ok" if median < GOALS[name] else "SLOWER than the goal"
        print(f"{name:34s} {median:6.3f} s  (goal < {GOALS[name]:.0f} s: {verdict})")


if __name__ == "__main__":
    main()
