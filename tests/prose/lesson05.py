"""Lesson 05 (quantile sampling): the quoted values of its prose and the numbers that stand unmarked.

Cells of site/executed/05_quantile_sampling.ipynb by index: 5 trains cl1 and prints the memory's
quantiles, 10 counts the equal-width bins, 12 bins the tie-heavy feature, 20 and 22 measure batch
coverage, 26 counts refills, 28 trains quant, 30 times the samplers.
"""

from __future__ import annotations

import ast
import math
import re

import numpy as np

from prose.harness import Sources

LESSON = "05"
MEMORY, BINNING, TIES, COVERAGE_ONE, COVERAGE, REFILLS, TRAINING, TIMING = (
    5,
    10,
    12,
    20,
    22,
    26,
    28,
    30,
)


def angular_velocity(s: Sources, column: str) -> str:
    """One printed statistic (min, 1%:, median, 99%:, max) of the memory's pole angular velocity."""
    return s.find(LESSON, rf"^\s*pole angular velocity\s.*?{re.escape(column)} (\S+)", MEMORY)


def tie_counts(s: Sources, label: str) -> list[int]:
    """A printed list of bin counts of the tie-heavy feature (cell 12)."""
    return ast.literal_eval(s.find(LESSON, rf"^{re.escape(label)}.*?counts (\[[\d, ]+\])", TIES))


def bins_above_q99(s: Sources) -> int:
    """Equal-width bins of the pole angular velocity lying wholly above its 99 % quantile."""
    low, q99, high = (float(angular_velocity(s, c)) for c in ("min", "99%:", "max"))
    width = (high - low) / 16
    return 16 - math.ceil((q99 - low) / width)


def paper_scores(s: Sources, name: str) -> np.ndarray:
    """The shipped run scores (results/paper) of one configuration over its seeds."""
    return np.array([run.score for run in s.first_seeds("paper")[name]])


SCAN = np.arange(1, 161) * 0.005  # tie fractions 0.005 … 0.8


def qcut_scan(seeds=range(5), fractions=SCAN):
    """The smallest tie fraction at which qcut_bins(tie_heavy_sample(2000, f, seed), 16) raises.

    Asserts that it raises at every larger fraction up to 0.8 (the answer says so).
    """
    from dqn_lessons.plots.quantile import DuplicateEdgesError, qcut_bins, tie_heavy_sample

    first = []
    for seed in seeds:
        raised = []
        for fraction in np.round(fractions, 3):
            try:
                qcut_bins(tie_heavy_sample(2000, tie_fraction=float(fraction), seed=seed), 16)
                raised.append(False)
            except DuplicateEdgesError:
                raised.append(True)
        start = raised.index(True)
        assert all(raised[start:]), f"seed {seed}: qcut stops raising above {fractions[start]:.3f}"
        first.append(f"{fractions[start]:.3f}")
    return first


def raises_at(fraction: float) -> str:
    from dqn_lessons.plots.quantile import DuplicateEdgesError, qcut_bins, tie_heavy_sample

    outcomes = set()
    for seed in range(5):
        try:
            qcut_bins(tie_heavy_sample(2000, tie_fraction=fraction, seed=seed), 16)
            outcomes.add("does not raise")
        except DuplicateEdgesError:
            outcomes.add("raises")
    return outcomes.pop() if len(outcomes) == 1 else "raises for some seeds"


QUOTES = {
    # section 2 (cell 10) and the answers that refer to it
    "05.empty_bins_velocity": lambda s: s.find(
        LESSON, r"^pole angular velocity\s+equal-width:\s+(\d+ empty)", BINNING
    ),
    "05.velocity_smallest_bin": lambda s: s.find(
        LESSON, r"^cart velocity\s+equal-width:.*?smallest non-empty bin\s+(\d+)", BINNING
    ),
    "05.angvel_max": lambda s: angular_velocity(s, "max"),
    "05.angvel_q99": lambda s: angular_velocity(s, "99%:"),
    # the tie-heavy feature (cell 12)
    "05.ties_width_empty": lambda s: str(tie_counts(s, "equal width").count(0)),
    "05.ties_width_largest": lambda s: str(max(tie_counts(s, "equal width"))),
    "05.ties_width_second": lambda s: str(sorted(tie_counts(s, "equal width"))[-2]),
    "05.ties_qcut_bins": lambda s: str(len(tie_counts(s, "qcut (drop):"))),
    "05.ties_qcut_largest": lambda s: str(max(tie_counts(s, "qcut (drop):"))),
    "05.ties_rank_count": lambda s: (
        lambda counts: str(counts[0]) if len(set(counts)) == 1 else f"{min(counts)}–{max(counts)}"
    )(tie_counts(s, "rank bins:")),
    # section 4 (cells 20, 22)
    "05.uniform_coverage_one_batch": lambda s: s.find(
        LESSON, r"coverage per feature, uniform:\s+(\[[^\]]*\])", COVERAGE_ONE
    ),
    "05.uniform_mean_coverage": lambda s: s.find(
        LESSON, r"^uniform\s*: mean coverage ([\d.]+)", COVERAGE
    ),
    "05.uniform_missing_share": lambda s: s.find(
        LESSON, r"^uniform\s*: mean coverage.*some feature ([\d.]+%)", COVERAGE
    ),
    # section 5 (cell 26)
    "05.refills_cl1": lambda s: s.find(LESSON, r"^cl1 memory\s*:\s*([\d.]+) of 64", REFILLS),
    "05.refills_ties": lambda s: s.find(LESSON, r"^tie-heavy memory\s*:\s*([\d.]+) of 64", REFILLS),
    # section 6 (cell 28) and lesson 08's shipped results
    "05.window": lambda s: s.find(LESSON, r"^cl1\s*:.*?last-(\d+) mean", TRAINING),
    "05.cl1_last_mean": lambda s: s.find(LESSON, r"^cl1\s*:.*?last-\d+ mean\s+(\d+)", TRAINING),
    "05.quant_last_mean": lambda s: s.find(LESSON, r"^quant\s*:.*?last-\d+ mean\s+(\d+)", TRAINING),
    "05.cl1_seed_low": lambda s: f"{paper_scores(s, 'cl1').min():.0f}",
    "05.cl1_seed_high": lambda s: f"{paper_scores(s, 'cl1').max():.0f}",
    "05.quant_seed_low": lambda s: f"{paper_scores(s, 'quant').min():.0f}",
    "05.quant_seed_high": lambda s: f"{paper_scores(s, 'quant').max():.0f}",
    "05.cl1_quant_mean_difference": lambda s: (
        f"{abs(paper_scores(s, 'cl1').mean() - paper_scores(s, 'quant').mean()):.0f}"
    ),
    # section 7 (cell 30)
    "05.rank_sample_us": lambda s: s.find(
        LESSON, r"^QuantileMemory \(rank\)\s+sample\(64\):\s+([\d.]+) µs", TIMING
    ),
    "05.uniform_sample_us": lambda s: s.find(
        LESSON, r"^ReplayMemory \(uniform\)\s+sample\(64\):\s+([\d.]+) µs", TIMING
    ),
    "05.rank_add_us": lambda s: s.find(
        LESSON, r"^QuantileMemory \(rank\)\s+add \(full memory\):\s+([\d.]+) µs", TIMING
    ),
    "05.uniform_add_us": lambda s: s.find(
        LESSON, r"^ReplayMemory \(uniform\)\s+add \(full memory\):\s+([\d.]+) µs", TIMING
    ),
    # Try this 3: computed with the package's own functions (seeded, deterministic, < 1 s)
    "05.qcut_at_005": lambda s: raises_at(0.05),
    "05.qcut_raise_from": lambda s: (
        lambda first: ", ".join(first[:-1]) + f" and {first[-1]} for seeds 0–4"
    )(qcut_scan()),
    # Try this 4: from the printed statistics of cells 5 and 10
    "05.angvel_bins_above_q99": lambda s: str(bins_above_q99(s)),
    "05.angvel_tail_draws": lambda s: str(
        bins_above_q99(s) - int(QUOTES["05.empty_bins_velocity"](s).split()[0])
    ),
}

CONSTANTS = {
    "0": "definitions, not results: rank 0 = the smallest, a count of 0, width 0, u = 0, seeds 0–4 "
    "and seeds 0–9 (the ten seeds of lesson 08 the lesson quotes: Sources.first_seeds)",
    "1": "definitions, not results: n_bins >= 1, u just below 1, a count never below 1 (rank bins "
    "by construction), the top 1 % (above the 99 % quantile)",
    "2": "the n = 10, B_f = 4 example (ranks 0–2, 2–4; rank 2) and 2 of 16 draws in the outer "
    "sixteenths by construction",
    "4": "d = 4 CartPole features (the batch is bins × 4); the n = 10 example's ranks 2–4; seeds 0–4",
    "5": "the n = 10, B_f = 4 example: ranks 5–7",
    "7": "the n = 10, B_f = 4 example (ranks 5–7, 7–9); the paper's code's seed 7 (a fact of its code)",
    "9": "the n = 10, B_f = 4 example: ranks 7–9; seeds 0–9 of lesson 08 (Sources.first_seeds)",
    "0.2": "the n = 10, B_f = 4 example: rank 2's chance from each bin (0.5 / 2.5), arithmetic",
    "12": "the paper's Fig. 9 difference, 265 - 253 (facts of the paper)",
    "12.5": "2/16, arithmetic (the share of the outer sixteenths, and a centred run of ties)",
    "6.25": "n/16 as a share, arithmetic",
    "16": "BINS, bins per feature: the config cell (the paper's 64 / 4)",
    "64": "the batch size of the paper (Table 1) and 16 bins × 4 features",
    "80": "tie_fraction=0.8 of the tie-heavy feature: the cell's setting",
    "100": "a quantile batch's coverage, 100 % by construction",
    "99": "the 99 % quantile: a column the memory cell prints (np.quantile(column, 0.99))",
    "1000": "learning starts after 1000 stored transitions (the paper's code; DQNConfig)",
    "2000": "the memory capacity (the paper's Table 1) and the tie-heavy sample's size (the cell's setting)",
    "253": "the paper's Fig. 9: quant's reported score (a fact of the paper)",
    "265": "the paper's Fig. 9: the plain DQN's reported score (a fact of the paper)",
    "0.05": "the tie fraction Try this 3 asks to set",
    "0.005": "the step of the scan Try this 3 describes",
    "0.8": "the end of that scan (and the cell's tie_fraction)",
}
