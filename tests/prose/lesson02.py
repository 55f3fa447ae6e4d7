"""Lesson 02's quoted values (tests/test_prose.py; the mechanism: tests/prose/harness.py).

The peaks of section 5 are read from the executed copy; that both curves of its right panel
stay above the true value is recomputed with the lesson's own settings (seeded: it repeats). "Try this" 5 quotes runs of
``maximisation_bias`` the lesson does not make itself (1000 runs, seed 0, as the answer says);
they are seeded and repeat exactly, so they are recomputed here.
"""

from __future__ import annotations

from functools import cache

from prose.harness import Sources


def _peak(s: Sources, name: str) -> str:
    return s.find("02", rf"^\s*{name}: .*peak mean Q\(A, left\) ([+-]\d\.\d+)", cell_id=26)


@cache
def _shares(method: str, **settings) -> tuple[str, str]:
    """Share of 'left' in episodes 11-50 and in the last 20 of 300, over 1000 runs, seed 0."""
    from dqn_lessons.tabular import maximisation_bias

    result = maximisation_bias(method, 300, 1000, seed=0, **settings)
    return f"{result.left[10:50].mean():.0%}", f"{result.left[-20:].mean():.0%}"


def _both(method: str, **settings) -> str:
    early, late = _shares(method, **settings)
    return f"{early} / {late}"


def _above_true(_s: Sources) -> str:
    """Section 5's right panel, recomputed with the lesson's budget (300 episodes, 5000 runs)."""
    from dqn_lessons.tabular import maximisation_bias

    lowest = min(
        maximisation_bias(method, 300, 5000, seed=0).q_left.min()
        for method in ("q_learning", "double_q_learning")
    )
    return "above the true −0.1" if lowest > -0.1 else f"not above −0.1 (lowest {lowest:+.3f})"


QUOTES = {
    "02.above_true": _above_true,
    "02.peak_q": lambda s: _peak(s, "Q-learning"),
    "02.peak_double": lambda s: _peak(s, "double Q-learning"),
    "02.bias_default_q": lambda s: _both("q_learning"),
    "02.bias_default_double": lambda s: _both("double_q_learning"),
    "02.bias_no_noise_q": lambda s: _both("q_learning", reward_std=0.0),
    "02.bias_one_action_q": lambda s: _both("q_learning", n_b_actions=1),
    "02.bias_100_q_last": lambda s: _shares("q_learning", n_b_actions=100)[1],
    "02.bias_100_double": lambda s: _both("double_q_learning", n_b_actions=100),
}

CONSTANTS = {
    "0": "zero initial values and rewards, ε = 0, action 0 (left), a return of 0, seed 0",
    "0.1": "ALPHA and EPSILON of the config cell; the settings of maximisation_bias; −0.1 is "
    "the true value of left in Sutton & Barto's §6.7 MDP",
    "0.2": "ε of the checks (dqn_lessons/checks/lesson02.py) and of Try this 4's schedule",
    "0.5": "Q_demo[0, 0] of the worked example (cell 8) and a stage of Try this 4's schedule",
    "0.522": "the worked example's arithmetic: 0.5 + 0.1 (0.72 − 0.5), printed by cell 8",
    "0.45": "the worked example's arithmetic: 0.5 + 0.1 (0 − 0.5), printed by cell 8",
    "0.3": "a stage of Try this 4's ε schedule (an instruction)",
    "0.05": "a stage of Try this 4's ε schedule (an instruction)",
    "0.02": "a stage of Try this 4's ε schedule (an instruction)",
    "0.01": "a stage of Try this 4's ε schedule (an instruction)",
    "0.9": "γ of Try this 3's non-slippery example (γ⁵ = V*(start) there)",
    "1": "rewards and returns of 1, ε = 1 and α = 1 of the checks, q_init = 1, spread 1 of the "
    "rewards in B",
    "4": "FrozenLake 4×4; the 4-step time limit of check 02.3; Try this items 1–4",
    "5": "ε/2 = 5 %: the share of left an ε-greedy agent keeps at ε = 0.1 (a property of every run)",
    "10": "B's 10 actions in Sutton & Barto's MDP (maximisation_bias's n_b_actions)",
    "11": "FrozenLake 4×4's 11 non-terminal states; episodes 11–50 of the printed share",
    "20": "the last 20 episodes of the printed share (cell 26)",
    "50": "50 % (the line the share of left crosses) and episodes 11–50 of the printed share",
    "100": "FrozenLake's 100-step time limit; n_b_actions = 100 in Try this 5",
    "300": "BIAS_EPISODES of the config cell",
    "400": "steps counted by check 02.3 (dqn_lessons/checks/lesson02.py)",
    "625": "stage length of Try this 4's ε schedule (an instruction)",
    "1000": "greedy choices in cell 13; runs of Try this 5",
    "02.1": "exercise number",
    "02.2": "exercise number",
    "02.3": "exercise number",
}
