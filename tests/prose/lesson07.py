"""Lesson 07 (weighted cluster sampling): the quoted values of its prose and its unmarked numbers.

Cells of site/executed/07_weighted_cluster_sampling.ipynb by index: 15 the by-hand weights, 17 the
bias table, 20 the largest weight and entropy per k, 26 the batch for the current state, 35 the
widget's time. Lesson 08's shipped results (results/paper) give the seed-to-seed spread.
"""

from __future__ import annotations

import ast
import collections
import re

import numpy as np

from prose.harness import Sources

LESSON = "07"
BY_HAND, BIAS, PER_K, BATCH, WIDGET_TIME = 15, 17, 20, 26, 35
COMPARED = ["cl1", "rec4", "rec8", "norm4", "norm8"]  # the configurations of section 6
DISTANCES = np.array([0.5, 1.0, 2.0, 4.0])  # the by-hand distances (cell 15)


def per_k(s: Sources, k: int, column: str) -> str:
    """One value of cell 20's line for k: 'normalised', 'reciprocal' (mean largest weight),
    'entropy normalised' or 'entropy reciprocal'."""
    line = s.find(LESSON, rf"^(k =\s*{k}:.*)$", PER_K)
    match = re.search(
        r"normalised ([\d.]+) \(uniform.*reciprocal ([\d.]+); entropy ([\d.]+) vs ([\d.]+)", line
    )
    assert match, f"lesson 07, cell {PER_K}: cannot read {line!r}"
    index = ["normalised", "reciprocal", "entropy normalised", "entropy reciprocal"].index(column)
    return match.group(index + 1)


def batch(s: Sources, weighting: str) -> list[int]:
    """The printed batch composition of one weighting for the current state (cell 26)."""
    return ast.literal_eval(s.find(LESSON, rf"^{weighting}\s*: (\[[\d, ]+\])", BATCH))


def by_hand(s: Sources, column: int) -> str:
    """Cell 15's normalised (column 1) or reciprocal (column 2) weights, to two decimals."""
    rows = re.findall(r"^\s*([\d.]+)\s+([\d.]+)\s+([\d.]+)\s*$", s.outputs(LESSON, BY_HAND), re.M)
    assert [float(row[0]) for row in rows] == DISTANCES.tolist(), f"cell {BY_HAND}: {rows}"
    return ", ".join(f"{float(row[column]):.2f}" for row in rows)


def softmax(temperature: float) -> np.ndarray:
    """A softmax of -d/T over the by-hand distances: arithmetic, the same in every run."""
    z = np.exp(-DISTANCES / temperature)
    return z / z.sum()


def view_seconds(s: Sources) -> list[float]:
    return [float(x) for x in re.findall(r": ([\d.]+) s$", s.outputs(LESSON, WIDGET_TIME), re.M)]


def window_means(s: Sources, name: str, steps: int = 20_000, episodes: int = 20) -> np.ndarray:
    """Per shipped seed of ``name``: the mean of its last 20 episodes completed within 20000 steps."""
    means = []
    for run in s.first_seeds("paper")[name]:
        done = np.searchsorted(np.cumsum(run.scores), steps, side="right")
        means.append(run.scores[done - episodes : done].mean())
    return np.array(means)


def orders(s: Sources) -> list[tuple[str, ...]]:
    """Per shipped seed: the five configurations of section 6, best first."""
    results = s.first_seeds("paper")
    seeds = [run.seed for run in results["cl1"]]
    for name in COMPARED:
        assert [run.seed for run in results[name]] == seeds, f"{name}: seeds differ from cl1's"
    means = {name: window_means(s, name) for name in COMPARED}
    return [
        tuple(sorted(COMPARED, key=lambda name, i=i: -means[name][i])) for i in range(len(seeds))
    ]


def places(s: Sources, position: int) -> str:
    """'cl1 and norm8 (3 seeds each), rec4 and rec8 (2 each)': who takes a place how often."""
    counts = collections.Counter(order[position] for order in orders(s))
    groups = sorted(set(counts.values()), reverse=True)
    parts = []
    for number, count in enumerate(groups):
        names = [name for name in COMPARED if counts[name] == count]
        joined = names[0] if len(names) == 1 else ", ".join(names[:-1]) + f" and {names[-1]}"
        unit = " seeds" if number == 0 and count != 1 else (" seed" if number == 0 else "")
        each = " each" if len(names) > 1 else ""
        parts.append(f"{joined} ({count}{unit}{each})")
    return ", ".join(parts)


QUOTES = {
    # section 2 (cells 17, 20)
    "07.rec_at_01": lambda s: s.find(LESSON, r"^\s*0\.100\s+[\d.]+\s+([\d.]+)\s*$", BIAS),
    "07.norm_max_k4": lambda s: per_k(s, 4, "normalised"),
    "07.norm_max_k8": lambda s: per_k(s, 8, "normalised"),
    "07.rec_max_k4": lambda s: per_k(s, 4, "reciprocal"),
    "07.rec_max_k8": lambda s: per_k(s, 8, "reciprocal"),
    "07.norm_entropy_k8": lambda s: per_k(s, 8, "entropy normalised"),
    "07.rec_entropy_k8": lambda s: per_k(s, 8, "entropy reciprocal"),
    # section 4 (cell 26)
    "07.rec_share_min": lambda s: str(min(batch(s, "reciprocal"))),
    "07.rec_share_max": lambda s: str(max(batch(s, "reciprocal"))),
    "07.norm_share_min": lambda s: str(min(batch(s, "normalised"))),
    "07.norm_share_max": lambda s: str(max(batch(s, "normalised"))),
    "07.rec_batch_last": lambda s: str(batch(s, "reciprocal")),
    # section 5 (cell 35)
    "07.view_seconds_min": lambda s: f"{min(view_seconds(s)):.2f}",
    "07.view_seconds_max": lambda s: f"{max(view_seconds(s)):.2f}",
    # section 6 and Try this 4: lesson 08's shipped results
    "07.cl1_low": lambda s: f"{window_means(s, 'cl1').min():.0f}",
    "07.cl1_high": lambda s: f"{window_means(s, 'cl1').max():.0f}",
    "07.cl1_score_low": lambda s: f"{min(run.score for run in s.first_seeds('paper')['cl1']):.0f}",
    "07.cl1_score_high": lambda s: f"{max(run.score for run in s.first_seeds('paper')['cl1']):.0f}",
    "07.orders": lambda s: str(len(set(orders(s)))),
    "07.top": lambda s: places(s, 0),
    "07.last": lambda s: places(s, -1),
    # Try this 2: the by-hand weights (cell 15) and softmaxes of the same distances
    "07.normalised_by_hand": lambda s: by_hand(s, 1),
    "07.reciprocal_by_hand": lambda s: by_hand(s, 2),
    "07.softmax_t10": lambda s: ", ".join(f"{w:.2f}" for w in softmax(10.0)),
    "07.softmax_t1": lambda s: ", ".join(f"{w:.2f}" for w in softmax(1.0)),
    "07.softmax_t01_nearest": lambda s: f"{softmax(0.1)[0]:.2f}",
}

CONSTANTS = {
    "0": "definitions: a distance of 0, an empty cluster gets 0, a weight of 0 (the check's case)",
    "1": "definitions: weights sum to 1, the reciprocal weight's limit 1, distance 1 of the bias "
    "table (a setting of its cell), 1 of 3 clusters opened (a check case)",
    "2": "k from 2 (a setting of the cell); the by-hand distance 2; 2 of 4 clusters (a check case)",
    "3": "k = 3 (a check case); 1 of 3 clusters opened (a check case)",
    "4": "the by-hand distance 4; k = 4 of the paper (rec4, norm4) and of the check cases",
    "6": "k = 6 (a check case)",
    "8": "k = 8: N_CLUSTERS of the config cell (the paper's rec8, norm8); 64 / 8 per uniform cluster",
    "16": "k = 16: MAX_CLUSTERS of the config cell",
    "10": "10 different orders in 10 seeds (seeds 0–9, Sources.first_seeds); 10 of 64 is the "
    "bound floor(64/7) + 1, arithmetic",
    "9": "seeds 0–9: the ten seeds of lesson 08 the lesson quotes (Sources.first_seeds)",
    "20": "the window of 20 episodes the comparison cell and the answers use",
    "64": "the batch size (BATCH_SIZE, the paper's Table 1)",
    "0.5": "the by-hand distance 0.5 (a setting of its cell)",
    "0.1": "the bias table's distance 0.1 (a setting of its cell)",
    "20000": "RECORD_STEPS and COMPARE_STEPS of the config cell (the full budget)",
    "236": "the paper's reported score of cl1 (Fig. 5: a fact of the paper)",
    "226": "the paper's reported score of rec4 (a fact of the paper)",
    "265": "the paper's reported score of rec8 (a fact of the paper)",
    "260": "the paper's reported score of norm4 (a fact of the paper)",
    "279": "the paper's reported score of norm8 (a fact of the paper)",
    "53": "279 - 226, arithmetic on the paper's reported scores",
}
