"""Lesson 01's quoted values (tests/test_prose.py; the mechanism: tests/prose/harness.py).

Values printed by a cell are read from the executed copy. The "Try this" answers quote
computations the lesson does not run itself; value iteration is deterministic and a seeded
simulation repeats exactly, so those are recomputed here, with the lesson's settings.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from prose.harness import Sources

TOLERANCE = 1e-10  # the lesson's THETA (the tolerance τ)
GAMMA = 0.99  # the lesson's GAMMA
TIE_ATOL = 1e-8  # ties as the lesson draws them


def _printed(s: Sources, regex: str, cell: int) -> str:
    return s.find("01", regex, cell_id=cell)


@cache
def _start_actions_by_gamma() -> list[tuple[float, tuple[int, ...]]]:
    """The best actions at the start for every γ of the widget's slider (steps of 0.01)."""
    from dqn_lessons.envs import make_frozen_lake
    from dqn_lessons.tabular import optimal_actions, value_iteration

    P = make_frozen_lake(is_slippery=True).unwrapped.P
    rows = []
    for gamma in np.round(np.arange(0.0, 1.0 + 1e-9, 0.01), 2):
        result = value_iteration(P, float(gamma), theta=TOLERANCE)
        best = np.flatnonzero(optimal_actions(result.Q, atol=TIE_ATOL)[0])
        rows.append((float(gamma), tuple(int(a) for a in best)))
    return rows


def _tied_down_right(which: str) -> str:
    gammas = [g for g, best in _start_actions_by_gamma() if best == (1, 2)]
    # the tie is one unbroken stretch of the slider
    steps = np.round(np.diff(gammas), 2)
    assert (steps == 0.01).all(), f"the down/right tie is not one stretch: {gammas}"
    return f"{gammas[0] if which == 'from' else gammas[-1]:g}"


def _left_from(_s: Sources) -> str:
    rows = _start_actions_by_gamma()
    lefts = [g for g, best in rows if best == (0,)]
    assert lefts and all(best == (0,) for g, best in rows if lefts[0] <= g < 1.0), rows
    assert rows[-1][1] == (0, 1, 2, 3), "at γ = 1 all four actions should tie"
    return f"{lefts[0]:g}"


@cache
def _lake_8x8():
    from dqn_lessons.envs import make_frozen_lake
    from dqn_lessons.tabular import value_iteration

    return value_iteration(make_frozen_lake("8x8").unwrapped.P, GAMMA)


@cache
def _gauss_seidel_sweeps(gamma: float) -> int:
    """Sweeps of an in-place (Gauss–Seidel) value iteration until the change is below τ."""
    from dqn_lessons.envs import make_frozen_lake
    from dqn_lessons.tabular import value_iteration

    P = make_frozen_lake(is_slippery=True).unwrapped.P
    V, sweeps = np.zeros(len(P)), 0
    while True:
        change = 0.0
        for s in P:
            new = max(
                sum(p * (r + gamma * (1.0 - done) * V[s2]) for p, s2, r, done in P[s][a])
                for a in P[s]
            )
            change, V[s] = max(change, abs(new - V[s])), new
        sweeps += 1
        if change < TOLERANCE:
            break
    exact = value_iteration(P, gamma, theta=TOLERANCE).V
    assert np.abs(V - exact).max() < 1e-9, "the in-place sweep should reach the same V*"
    return sweeps


@cache
def _improved_policy():
    """One step of policy improvement on the uniform random policy: V(start), success rate."""
    from dqn_lessons.envs import make_frozen_lake
    from dqn_lessons.tabular import evaluate_policy, policy_evaluation, uniform_policy

    env = make_frozen_lake(is_slippery=True)
    P = env.unwrapped.P
    q_random = policy_evaluation(P, uniform_policy(len(P), 4), GAMMA).Q
    improved = np.argmax(q_random, axis=1)
    value = policy_evaluation(P, np.eye(4)[improved], GAMMA, theta=TOLERANCE).V[0]
    success = evaluate_policy(env, improved, episodes=5000, seed=0).mean()
    return value, success


def _ratio_start(s: Sources) -> str:
    v_star = float(_printed(s, r"V\*\(start\) = (\d\.\d+) against", 27))
    v_random = float(_printed(s, r"against (\d\.\d+) for the random policy", 27))
    return f"{v_star / v_random:.0f}"


QUOTES = {
    "01.v_random_start": lambda s: _printed(s, r"V_random\(start\) = (\d\.\d+)", 15),
    "01.ratio_start": _ratio_start,
    "01.v_star_start": lambda s: _printed(s, r"V\*\(start\) = (\d\.\d+) against", 27),
    "01.greedy_success": lambda s: _printed(s, r"reaches the goal in (\d+\.\d%)", 27),
    "01.sweeps": lambda s: _printed(s, r"agree after (\d+) sweeps", 21),
    "01.sweeps_09": lambda s: _printed(s, r"^\s*0\.9\s+(\d+)\s", 31),
    "01.v_start_gamma1": lambda s: _printed(s, r"^\s*1\.0\s+\d+\s+(\d\.\d+)", 31),
    "01.tied_from": lambda s: _tied_down_right("from"),
    "01.tied_to": lambda s: _tied_down_right("to"),
    "01.left_from": _left_from,
    "01.sweeps_8x8": lambda s: f"{len(_lake_8x8().deltas)}",
    "01.v_start_8x8": lambda s: f"{_lake_8x8().V[0]:.2f}",
    "01.shrink_8x8": lambda s: f"{_lake_8x8().deltas[-1] / _lake_8x8().deltas[-2]:.2f}",
    "01.gs_sweeps_099": lambda s: f"{_gauss_seidel_sweeps(0.99)}",
    "01.gs_sweeps_09": lambda s: f"{_gauss_seidel_sweeps(0.9)}",
    "01.improved_v_start": lambda s: f"{_improved_policy()[0]:.3f}",
    "01.improved_success": lambda s: f"{_improved_policy()[1]:.1%}",
}

CONSTANTS = {
    "0": "FrozenLake facts (action 0 is left, reward 0 except at the goal), a value bound and γ = 0",
    "1": "FrozenLake's goal reward, a value bound, γ = 1, action 1 (down), cell 1 and 01.1's bool",
    "2": "action 2 (right)",
    "3": "action 3 (up) and the number of a Try-this item",
    "4": "the 4×4 lake, its 4 actions, cell 4, a Try-this item number",
    "5": "check 01.1 sets V[goal] to 5 (dqn_lessons/checks/lesson01.py)",
    "16": "the 4×4 lake's 16 states",
    "0.01": "the step of lesson 01's γ slider (FloatSlider step=0.01)",
    "0.9": "a γ of the lesson's γ table (cell 31) and of check 01.2",
    "0.99": "GAMMA of the config cell",
    "5000": "EVAL_EPISODES of the config cell (full budget), used for the recomputed success rate",
    "01.1": "exercise number",
    "01.2": "exercise number",
    "01.3": "exercise number",
}
