"""Lesson 04's quoted values (tests/test_prose.py; the mechanism: tests/prose/harness.py).

Section 2's counts are read from the executed copy. The "Try this" answers run the ε schedules
on the lesson's made-up episodes (``DEMO_EPISODE_LENGTHS``) and on one long episode; those are
deterministic and are recomputed here. Try this 2 quotes the shipped runs (``results/paper``).
"""

from __future__ import annotations

from functools import cache

import numpy as np

from prose.harness import Sources

PAPER = dict(minimum=0.001, decay=0.001)  # the paper's ε floor and decay


def _cell11(s: Sources, regex: str) -> str:
    return s.find("04", regex, cell_id=11)


@cache
def _demo(rule: str, maximum: float = 0.1):
    from dqn_lessons.plots.exploration import DEMO_EPISODE_LENGTHS, epsilon_schedule

    settings = (
        dict(mode="geometric", increment=0.1)
        if rule == "code"
        else dict(mode="linear", increment=0.001)
    )
    return epsilon_schedule(DEMO_EPISODE_LENGTHS, maximum=maximum, rule=rule, **PAPER, **settings)


def _code_raised(_s: Sources) -> str:
    trace = _demo("code")
    raised = trace.epsilons > trace.base
    return f"{raised.sum():,} ({raised.mean():.1%})"


def _last_100_of_longest(maximum: float) -> str:
    from dqn_lessons.plots.exploration import DEMO_EPISODE_LENGTHS

    lengths = np.asarray(DEMO_EPISODE_LENGTHS)
    end = int(np.cumsum(lengths)[np.argmax(lengths)])
    return f"{_demo('text', maximum).epsilons[end - 100 : end].mean():.2f}"


@cache
def _long_episode(maximum: float):
    """One 4000-step episode past an average of 200, the base at its floor, the text's rule."""
    from dqn_lessons.plots.exploration import epsilon_schedule

    trace = epsilon_schedule(
        [4000], start=0.001, maximum=maximum, increment=0.001, mode="linear", rule="text",
        prior_scores=[200], **PAPER,
    )  # fmt: skip
    at_max = np.flatnonzero(trace.epsilons >= maximum - 1e-12)
    return int(at_max[0]), len(at_max), float(trace.epsilons.sum())


def _passes(window: int | None) -> str:
    """Episodes whose last step t = L - 1 passes the average of all (or the last few) before."""
    lengths = np.asarray(_demo_lengths())

    def average(i: int) -> float:
        return lengths[:i].mean() if window is None else lengths[max(0, i - window) : i].mean()

    passed = [lengths[i] - 1 > average(i) for i in range(1, len(lengths))]
    return f"{sum(passed)} ({np.mean(passed):.0%})"


def _scores(s: Sources, config: str) -> np.ndarray:
    return np.array([run.score for run in s.first_seeds("paper")[config]])


def _p_better(s: Sources) -> str:
    x, y = _scores(s, "modE"), _scores(s, "cl1")
    wins = (x[:, None] > y[None, :]).mean() + 0.5 * (x[:, None] == y[None, :]).mean()
    return f"{wins:.2f}"


def _seeds(s: Sources) -> str:
    seeds = {tuple(run.seed for run in s.first_seeds("paper")[name]) for name in ("modE", "cl1")}
    assert len(seeds) == 1, seeds  # both configs have the same seeds
    (shared,) = seeds
    assert shared == tuple(range(len(shared))), shared
    return f"{shared[0]}–{shared[-1]}"


QUOTES = {
    "04.demo_episodes": lambda s: _cell11(s, r"^(\d+) episodes; \d+ passed"),
    "04.demo_steps": lambda s: _cell11(s, r"agree on all ([\d,]+) steps"),
    "04.text_crossed": lambda s: _cell11(s, r"episodes; (\d+) passed the running average"),
    "04.text_raised": lambda s: _cell11(s, r"above the base: ([\d,]+ \(\d+\.\d%\))"),
    "04.code_crossed": lambda s: f"{int((_demo('code').crossings >= 0).sum())}",
    "04.code_raised": _code_raised,
    "04.longest": lambda s: f"{max(_demo_lengths())}",
    "04.last100_max05": lambda s: _last_100_of_longest(0.5),
    "04.last100_max01": lambda s: _last_100_of_longest(0.1),
    "04.reach_05": lambda s: f"{_long_episode(0.5)[0]}",
    "04.stay_05": lambda s: f"{_long_episode(0.5)[1]:,}",
    "04.random_05": lambda s: f"{_long_episode(0.5)[2]:,.0f}",
    "04.random_01": lambda s: f"{_long_episode(0.1)[2]:,.0f}",
    "04.later_episodes": lambda s: f"{len(_demo_lengths()) - 1}",
    "04.pass_all": lambda s: _passes(None),
    "04.pass_last10": lambda s: _passes(10),
    "04.seeds": _seeds,
    "04.mean_mode": lambda s: f"{_scores(s, 'modE').mean():.1f}",
    "04.mean_cl1": lambda s: f"{_scores(s, 'cl1').mean():.1f}",
    "04.std_mode": lambda s: f"{_scores(s, 'modE').std(ddof=1):.1f}",
    "04.std_cl1": lambda s: f"{_scores(s, 'cl1').std(ddof=1):.1f}",
    "04.p_better": _p_better,
}


def _demo_lengths() -> list[int]:
    from dqn_lessons.plots.exploration import DEMO_EPISODE_LENGTHS

    return [int(n) for n in DEMO_EPISODE_LENGTHS]


CONSTANTS = {
    "0": "t = 0 at an episode's first step (the lesson's convention)",
    "0.001": "the paper's decay and ε floor (Table 1) and the course's increment (its choice)",
    "0.01": "the code's scoring margin (ε ≤ ε_min + 0.01) and a widget value to try",
    "0.011": "ε_min + 0.01 = 0.011 (the code's scoring margin)",
    "0.1": "the paper's ε maximum (Table 1) and the code's increment (factor 1.1)",
    "0.5": "the maximum Try this 3 asks for",
    "1": "ε starts at 1 (Table 1); episode lengths are ints ≥ 1",
    "1.1": "the code's factor ×1.1 (ModEorQuantsAgent.py)",
    "2": "point 2 of section 3 (a list item referred to)",
    "2.6": "1.1^10 ≈ 2.59 (arithmetic)",
    "4000": "the paper's time limit (§III-A)",
    "100": "the last 100 steps of an episode; i > 200/2 = 100 (arithmetic)",
    "200": "the previous average of section 3's one-episode demo (prior_scores=[200])",
    "10": "the last 10 episodes of Try this 4's windowed average",
    "215": "the paper's Fig. 9 modE score (a paper fact)",
    "265": "the paper's Fig. 9 original-DQN score (a paper fact)",
    "1000": "learning starts after 1000 stored transitions (the paper's code)",
    "2,300": "ln 0.1 / ln 0.999 ≈ 2,301 learning steps until the base is below 0.1 (arithmetic)",
    "4,500": "ln 0.011 / ln 0.999 ≈ 4,507 learning steps until scoring (arithmetic)",
    "6,900": "ln 0.001 / ln 0.999 ≈ 6,904 learning steps to the floor (cell 5 prints it)",
    "04.1": "exercise number",
}
