"""Lesson 03's quoted values (tests/test_prose.py; the mechanism: tests/prose/harness.py).

This run's numbers are read from the executed copy. The "Try this" answers compare it with the
shipped runs of lessons 08 and 09 (``results/paper``, made by ``train_many``), cut to this
lesson's budget: the episodes finished within their first ``MAX_STEPS`` steps, with this
lesson's running average over ``WINDOW`` episodes.
"""

from __future__ import annotations

import numpy as np

from prose.harness import Sources

MAX_STEPS = 100_000  # the lesson's full-budget MAX_STEPS
WINDOW = 20  # the lesson's WINDOW


_COLLAPSES: dict[tuple[str, int], dict] = {}


def _collapse(s: Sources, config: str, seed: int) -> dict:
    """Best running average, its episode, the fall after it, within the first MAX_STEPS steps."""
    if (config, seed) not in _COLLAPSES:
        _COLLAPSES[config, seed] = _measure(s, config, seed)
    return _COLLAPSES[config, seed]


def _measure(s: Sources, config: str, seed: int) -> dict:
    from dqn_lessons.plots.training import running_mean

    (run,) = [r for r in s.first_seeds("paper")[config] if r.seed == seed]
    scores = np.asarray(run.scores)
    scores = scores[np.cumsum(scores) <= MAX_STEPS]
    average = running_mean(scores, WINDOW)
    best = int(np.argmax(average))
    trough = best + int(np.argmin(average[best:]))
    return {
        "peak": average[best],
        "best": best,
        "fall": 1 - average[trough] / average[best],
        "after": len(scores) - 1 - best,  # finished episodes after the peak's
        "longest": int(scores.max()),
    }


def _falls(s: Sources, config: str, seeds=range(5)) -> str:
    falls = [f"{_collapse(s, config, seed)['fall']:.0%}".rstrip("%") for seed in seeds]
    return ", ".join(falls[:-1]) + f" and {falls[-1]} %"


def _shipped_cl1(s: Sources) -> list[dict]:
    seeds = [r.seed for r in s.first_seeds("paper")["cl1"]]
    assert seeds == list(range(10)), seeds
    return [_collapse(s, "cl1", seed) for seed in seeds]


def _peak_episodes(s: Sources) -> str:
    best = [c["best"] for c in _shipped_cl1(s)]
    return f"{min(best)} and {max(best)}"


def _peak_heights(s: Sources) -> str:
    peaks = [c["peak"] for c in _shipped_cl1(s)]
    return f"{min(peaks):.0f} to {max(peaks):.0f}"


def _shipped_falls(s: Sources) -> str:
    falls = [c["fall"] for c in _shipped_cl1(s)]
    assert min(falls) == _collapse(s, "cl1", 0)["fall"], "the prose says seed 0 falls least"
    return f"{min(falls):.0%}".rstrip("%") + f"–{max(falls):.0%}".replace("%", " %")


def _over_60(s: Sources) -> str:
    runs = _shipped_cl1(s)
    return f"{sum(c['fall'] > 0.6 for c in runs)} of {len(runs)}"


def _target_seed3(s: Sources, key: str) -> str:
    collapse = _collapse(s, "cl1_target", 3)
    falls = [_collapse(s, "cl1_target", seed)["fall"] for seed in range(5)]
    assert sorted(falls)[1] > 0.6, "the prose calls seed 3's the one small fall"
    return f"{collapse[key]}"


QUOTES = {
    "03.peak": lambda s: s.find(
        "03", r"best running average: (\d+ at episode \d+)", cell_id="5353c948"
    ),
    "03.shipped_seed0_peak": lambda s: (
        f"{_collapse(s, 'cl1', 0)['peak']:.0f} at episode {_collapse(s, 'cl1', 0)['best']}"
    ),
    "03.shipped_peak_episodes": _peak_episodes,
    "03.shipped_peak_heights": _peak_heights,
    "03.shipped_falls": _shipped_falls,
    "03.shipped_seed0_left": lambda s: f"{_collapse(s, 'cl1', 0)['after']}",
    "03.shipped_over_60": _over_60,
    "03.weights_text": lambda s: s.find(
        "03", r"paper's text \(cl1\): ([\d,]+) weights", cell_id="a059765e"
    ),
    "03.weights_code": lambda s: s.find(
        "03", r"paper's code: ([\d,]+) weights", cell_id="a059765e"
    ),
    "03.target_falls": lambda s: _falls(s, "cl1_target"),
    "03.double_falls": lambda s: _falls(s, "cl1_double"),
    "03.cl1_falls": lambda s: _falls(s, "cl1"),
    "03.target_seed3_left": lambda s: _target_seed3(s, "after"),
    "03.target_seed3_longest": lambda s: _target_seed3(s, "longest"),
}

CONSTANTS = {
    "0": "action 0 (left), the final reward 0 of the paper's CartPole, ε = 0, seed 0",
    "0.0": "the float value of terminated = False in a Batch (a format fact)",
    "1.0": "the float value of terminated = True in a Batch (a format fact)",
    "0.001": "ε's floor (Table 1, PAPER_CONFIGS['cl1'].epsilon_min)",
    "0.999": "ε's factor per learning step, 1 − epsilon_decay (the paper's code)",
    "1": "action 1 (right), reward 1 per step, ε starts at 1",
    "2": "CartPole's 2 actions; the text's 2 hidden layers",
    "2.4": "CartPole's track limit (gymnasium)",
    "3": "the code's 3 hidden layers; seed 3 of the shipped runs",
    "4": "CartPole's 4 features; seeds 0–4 of lesson 09's runs",
    "5": "the demo memory's capacity (cell 14)",
    "8": "transitions fed to the demo memory (cell 14)",
    "9": "seeds 0–9 of the shipped cl1 runs",
    "12": "CartPole's pole-angle limit, ±12° (gymnasium)",
    "20": "the bound 1/(1 − γ) = 20 at γ = 0.95 (a property of every run); WINDOW = 20",
    "40": "the time limit of check 03.3's config (dqn_lessons/checks/lesson03.py)",
    "60": "a threshold of the sentence; the count of seeds beyond it is quoted",
    "64": "batch size and hidden units (Table 1)",
    "500": "gymnasium's time limit, Try this 3's setting",
    "1000": "learning starts after 1000 stored transitions (the paper's code, learning_starts)",
    "2000": "memory size (Table 1)",
    "4000": "the paper's time limit (§III-A)",
    "100,000": "MAX_STEPS of the config cell: the shipped runs are cut to this lesson's budget",
    "03.1": "exercise number",
    "03.4": "exercise number",
}
