"""Lesson 06 (cluster memory): the quoted values of its prose and the numbers that stand unmarked.

Cells of site/executed/06_cluster_memory.ipynb by index: 20 trains and records cl1, 22 prints the
spread of the stored states, 24 the cluster sizes, 30 times the widget, 32 compares the distance
over the transition with the distance over the state.
"""

from __future__ import annotations

import re

import numpy as np

from prose.harness import Sources

LESSON = "06"
RECORD, SPREAD, SIZES, WIDGET_TIME, DISTANCE_ON = 20, 22, 24, 30, 32
FEATURES = ("cart position", "cart velocity", "pole angle (rad)", "pole angular velocity")


def spreads(s: Sources) -> dict[str, str]:
    """The printed standard deviation of each feature of the stored states (cell 22)."""
    text = s.outputs(LESSON, SPREAD)
    found = dict(re.findall(r"standard deviation of (.+?)\s*: ([\d.]+)", text))
    assert set(found) == set(FEATURES), f"lesson 06, cell {SPREAD}: spreads of {sorted(found)}"
    return found


def widest_two(s: Sources) -> str:
    ordered = sorted(spreads(s).items(), key=lambda item: -float(item[1]))
    return " and ".join(f"{name} ({value})" for name, value in ordered[:2])


def angle_std(s: Sources) -> str:
    found = spreads(s)
    assert min(found, key=lambda name: float(found[name])) == "pole angle (rad)", (
        "lesson 06: the prose says the pole angle has the smallest spread"
    )
    return found["pole angle (rad)"]


def angle_variance_share(s: Sources) -> str:
    variances = {name: float(value) ** 2 for name, value in spreads(s).items()}
    return f"{100 * variances['pole angle (rad)'] / sum(variances.values()):.1f} %"


def cl1_window(s: Sources, steps: int = 30_000, episodes: int = 20) -> np.ndarray:
    """Per shipped cl1 seed: the mean of the last 20 episodes completed within 30000 steps."""
    means = []
    for run in s.first_seeds("paper")["cl1"]:
        done = np.searchsorted(np.cumsum(run.scores), steps, side="right")
        means.append(run.scores[done - episodes : done].mean())
    return np.array(means)


def seconds_and_steps(s: Sources) -> tuple[float, int]:
    match = re.search(r"^(\d+) steps, \d+ episodes, ([\d.]+) s", s.outputs(LESSON, RECORD), re.M)
    assert match, f"lesson 06, cell {RECORD}: no 'N steps, M episodes, S s' line"
    return float(match.group(2)), int(match.group(1))


QUOTES = {
    "06.minutes": lambda s: f"{s.manifest(LESSON)['seconds'] / 60:.0f}",
    "06.record_seconds": lambda s: f"{seconds_and_steps(s)[0]:.1f}",
    "06.ms_per_step": lambda s: (lambda sec, n: f"{sec / n * 1e3:.1f}")(*seconds_and_steps(s)),
    "06.widest_two": widest_two,
    "06.angle_std": angle_std,
    "06.largest_std": lambda s: max(spreads(s).values(), key=float),
    "06.angle_variance_share": angle_variance_share,
    "06.sizes_k4": lambda s: s.find(LESSON, r"package: (\[[\d, ]+\])", SIZES),
    "06.view_seconds_k1": lambda s: s.find(LESSON, r"cluster_view\(k=1\): ([\d.]+) s", WIDGET_TIME),
    "06.view_seconds_kmax": lambda s: s.find(
        LESSON, r"cluster_view\(k=16\): ([\d.]+) s", WIDGET_TIME
    ),
    "06.spread_state": lambda s: s.find(
        LESSON, r"over the state\s*: mean state distance to the centre ([\d.]+)", DISTANCE_ON
    ),
    "06.spread_transition": lambda s: s.find(
        LESSON, r"over the transition: mean state distance to the centre ([\d.]+)", DISTANCE_ON
    ),
    "06.cl1_low": lambda s: f"{cl1_window(s).min():.0f}",
    "06.cl1_high": lambda s: f"{cl1_window(s).max():.0f}",
    "06.cl1_low_seed": lambda s: str(
        s.first_seeds("paper")["cl1"][int(cl1_window(s).argmin())].seed
    ),
    "06.cl1_high_seed": lambda s: str(
        s.first_seeds("paper")["cl1"][int(cl1_window(s).argmax())].seed
    ),
    "06.cl1_second_low": lambda s: f"{np.sort(cl1_window(s))[1]:.0f}",
    "06.cl1_second_high": lambda s: f"{np.sort(cl1_window(s))[-2]:.0f}",
}

CONSTANTS = {
    "0": "definitions and the toy stream (and seeds 0–9): action 0 or 1, done 0.0, cluster 0 (printed by the toy "
    "cell: fixed inputs, the same in every run)",
    "1": "definitions and the toy stream: action 1, cluster 1, a unit difference, k = 1, 1-D",
    "2": "the toy stream's transition 2 and step 2 (fixed inputs, printed by the toy cell)",
    "4": "k = 4: N_CLUSTERS of the config cell and the paper's 4 clusters (§III-E); the toy's step 4",
    "5": "the toy stream's step 5 (fixed inputs, printed by the toy cell)",
    "8": "the paper's 8 clusters (Table 1)",
    "9": "seeds 0–9: the ten seeds of lesson 08 the lesson quotes (Sources.first_seeds)",
    "16": "64 / 4 per cluster: the paper's example (§III-E)",
    "20": "the window of 20 episodes the comparison cell and the answer use",
    "64": "the batch size (BATCH_SIZE, the paper's Table 1)",
    "667": "round(2000 / 3), arithmetic on the paper's code's deque size",
    "1.0": "done as the float 1.0 (a definition of exercise 06.1)",
    "0.0": "done as the float 0.0 (a definition of exercise 06.1)",
    "1998": "3 × (2000 // 3), arithmetic",
    "2000": "the memory capacity (the paper's Table 1)",
    "2001": "3 × 667, arithmetic",
    "30000": "RECORD_STEPS and COMPARE_STEPS of the config cell (the full budget)",
}
