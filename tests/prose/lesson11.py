"""Lesson 11 (reading the grid of lesson 10's tasks): the quoted values of its prose and the
numbers that stand unmarked.

Its quoted values come from the shipped results (``results/beyond``: the grid, 3 tasks × 8
memories × 10 seeds; ``results/slow_per``: the follow-up) and from one executed cell, 2ac61618
(section 3: the runs below a random policy). Lesson 11 was split off lesson 10 (issue 23) with its
cells' ids kept, so until ``site/executed/11_*.ipynb`` exists that cell is read from the
full-budget execution of the old lesson 10 (``site/executed/10_beyond_cartpole.ipynb``, made
before the split), where it has the same id and ran the same code on the same shipped runs.
"""

from __future__ import annotations

import re

import numpy as np

from prose.harness import Sources

LESSON = "11"
COLLAPSES = "2ac61618"  # section 3: runs below a random policy, with their TD-loss peaks


def outputs(s: Sources, cell_id: str) -> str:
    """What a cell of lesson 11 showed in its full-budget execution: ``site/executed/11_*``
    when it exists, else the pre-split copy of lesson 10, which holds the cell with this id."""
    problems = []
    for lesson in ("11", "10"):
        try:
            return s.outputs(lesson, cell_id)
        except AssertionError as error:
            problems.append(str(error))
    raise AssertionError("; ".join(problems))


def runs(s: Sources, name: str):
    return s.results("beyond")[name]


def scores(s: Sources, name: str) -> np.ndarray:
    return np.array([run.score for run in runs(s, name)])


def run_of(s: Sources, name: str, seed: int):
    (run,) = [run for run in runs(s, name) if run.seed == seed]
    return run


def signed(value: float) -> str:
    return f"{'−' if value < 0 else ''}{abs(value):.1f}"


def loss_peaks(s: Sources) -> str:
    """The range of the listed runs' TD-loss peaks. Section 3 also says each listed run first
    learns, then falls: every one's best 100-episode mean is above the random policy's score."""
    text = outputs(s, COLLAPSES)
    peaks = [int(p) for p in re.findall(r"TD loss peaks at (\d+)×", text)]
    assert peaks, f"cell {COLLAPSES}: no 'TD loss peaks at' line"
    pattern = r"random policy (-?[\d.]+)\);.*best 100-episode mean (-?[\d.]+)"
    pairs = [(float(r), float(b)) for r, b in re.findall(pattern, text)]
    assert len(pairs) == len(peaks) and all(best > random for random, best in pairs), pairs
    return f"{min(peaks)} to {max(peaks)}"


def widest_gap_has_collapses(s: Sources) -> None:
    """Section 2's last cell: the memory whose mean and IQM differ most has runs in section 3's
    list of runs below a random policy (the text sends the reader there)."""
    from dqn_lessons.stats import iqm

    names = list(s.results("beyond"))
    widest = max(names, key=lambda n: abs(scores(s, n).mean() - iqm(scores(s, n))))
    assert widest in {name for name, _ in collapsed(s)}, widest


def collapsed(s: Sources):
    from dqn_lessons.plots.lesson10 import runs_below_random

    return runs_below_random(s.results("beyond"))


def more_episodes(s: Sources) -> str:
    """Every LunarLander run below a random policy has more episodes than every uniform run."""
    fallen = [len(run.scores) for name, run in collapsed(s) if name.startswith("lunarlander_")]
    uniform = [len(run.scores) for run in runs(s, "lunarlander_uniform")]
    assert fallen, "no LunarLander run below a random policy"
    return "any" if min(fallen) > max(uniform) else f"not all: {min(fallen)} <= {max(uniform)}"


def per_difference(s: Sources) -> str:
    """PER's mean minus uniform's on LunarLander: negative, and the largest in size of the grid."""
    from dqn_lessons.config import BEYOND_MEMORIES
    from dqn_lessons.tasks import TASKS

    differences = {
        f"{task}_{memory}": scores(s, f"{task}_{memory}").mean()
        - scores(s, f"{task}_uniform").mean()
        for task in TASKS
        for memory in BEYOND_MEMORIES
        if memory != "uniform"
    }
    largest = max(differences, key=lambda name: abs(differences[name]))
    assert largest == "lunarlander_per" and differences[largest] < 0, (largest, differences)
    # the rates the section writes in its maths: the Zoo's 6.3e-4, a quarter of it 1.575e-4
    from dqn_lessons.config import SLOW_PER_CONFIGS, zoo_config

    assert zoo_config("LunarLander-v3").learning_rate == 6.3e-4
    assert {c.learning_rate for c in SLOW_PER_CONFIGS.values()} == {1.575e-4}
    widest_gap_has_collapses(s)
    return f"{abs(differences[largest]):.1f}"


def fisher(collapses: int) -> str:
    from scipy.stats import fisher_exact

    p = fisher_exact([[collapses, 10 - collapses], [0, 10]]).pvalue
    return f"{p:.0f}" if abs(p - 1) < 1e-12 else f"{p:.2f}"


def round_differs() -> str:
    ns = [n for n in range(1, 16) if round(n / 4) != n // 4]
    return "n = " + ", ".join(map(str, ns))


def mountaincar_seed0(s: Sources):
    """The grid's mountaincar_uniform seed 0, which Try this 3's full-budget run is: the same
    configuration as short_run_config at the Zoo's budget (only the name differs)."""
    from dataclasses import replace

    from dqn_lessons.plots.lesson10 import short_run_config

    run = run_of(s, "mountaincar_uniform", 0)
    mine = short_run_config("MountainCar-v0", run.config.max_steps, seed=0)
    assert replace(mine, name=run.config.name) == run.config, "Try this 3: not the grid's config"
    return run


def first_flag(s: Sources) -> str:
    returns = mountaincar_seed0(s).scores
    reached = np.flatnonzero(returns > -200)
    assert len(reached) and (returns[: reached[0]] == -200).all()
    return str(int(reached[0]))


def quick(field: str) -> str:
    from dqn_lessons.config import BEYOND_CARTPOLE_CONFIGS
    from dqn_lessons.experiments import quick_config

    values = {getattr(quick_config(config), field) for config in BEYOND_CARTPOLE_CONFIGS.values()}
    assert len(values) == 1, (field, values)
    return str(values.pop())


def rec4_below(s: Sources) -> str:
    return "no" if not [1 for name, _ in collapsed(s) if name == "lunarlander_rec4"] else "some"


QUOTES = {
    # section 3 (cell 2ac61618, and the shipped runs)
    "11.loss_peak_range": loss_peaks,
    "11.more_episodes_than": more_episodes,
    # section 4: the result the follow-up checks, and Fisher's test of rare collapses
    "11.per_difference": per_difference,
    "11.fisher_1": lambda s: fisher(1),
    "11.fisher_2": lambda s: fisher(2),
    "11.fisher_3": lambda s: fisher(3),
    # Try this 1: quick_config's budget for these tasks
    "11.quick_steps": lambda s: quick("max_steps"),
    "11.quick_starts": lambda s: quick("learning_starts"),
    "11.quick_floor": lambda s: quick("epsilon_decay_steps"),
    # Try this 2: where round(n / 4) and floor(n / 4) differ
    "11.round_differs": lambda s: round_differs(),
    # Try this 3: results/beyond/mountaincar_uniform, seed 0
    "11.mc_first_flag": first_flag,
    "11.mc_flag_episodes": lambda s: str(int((mountaincar_seed0(s).scores > -200).sum())),
    "11.mc_episodes": lambda s: str(len(mountaincar_seed0(s).scores)),
    "11.mc_score": lambda s: signed(mountaincar_seed0(s).score),
    # Try this 5: results/beyond/lunarlander_norm4, seed 5
    "11.norm4_seed5_score": lambda s: signed(run_of(s, "lunarlander_norm4", 5).score),
    "11.norm4_seed5_episodes": lambda s: str(len(run_of(s, "lunarlander_norm4", 5).scores)),
    "11.rec4_below_random": rec4_below,
}

CONSTANTS = {
    "0": "definitions: 0 for a random policy, an interval clearing 0, 0 in 10 collapses, ε = 0",
    "2,000": "the widget's 2,000 resamples (task_view's n_resamples in the widget cell)",
    "10,000": "MountainCar's memory, the Zoo's smallest (zoo_config.memory_size)",
    "50,000": "the Zoo's largest memory (zoo_config: LunarLander)",
    "100,000": "the Zoo's budget for Acrobot and LunarLander (zoo_config.max_steps)",
    "120,000": "the Zoo's budget for MountainCar (zoo_config.max_steps)",
    "0.07": "the ε floors of the Zoo (zoo_config.epsilon_min, held by lesson 10's 10.eps_floors)",
    "0.1": "the ε floors of the Zoo (as 0.07)",
    "0.4": "β's start of prioritized replay (PrioritizedMemory's default, Schaul et al.)",
    "1": "definitions: 1 at the solved threshold, a win counts 1, β = 1, 1 in 10, one from each end",
    "2": "⌊10/4⌋ = 2: of 10 runs the IQM drops 2 from each end (stats.iqm); 2 in 10",
    "3": "3 tasks (TASKS); 3 in 10 (Fisher's example)",
    "4": "a quarter: 4 divides n, fewer than 4 runs; Schaul et al. divided the step size by 4",
    "5": "5 % per comparison / per task (the verdict rule's level)",
    "6": "the middle 6 of 10 runs (stats.iqm); Try this 2's 6 runs (a case of check 11.1)",
    "7": "7 memories against the uniform one per task (BEYOND_MEMORIES); Try this 2's 7 runs",
    "8": "8 memories (BEYOND_MEMORIES); 8 clusters",
    "10": "10 seeds per memory (the grid, results/beyond); 10 runs in the IQM examples",
    "21": "7 memories × 3 tasks",
    "95": "the 95 % bootstrap interval (the tables' confidence)",
    "100": "a run's score is the mean of its last 100 episodes (score_last_episodes); budgets "
    "100,000–120,000 (the Zoo's n_timesteps)",
    "110": "MountainCar's solved level −110 (gymnasium's reward_threshold)",
    "200": "MountainCar's −200 (its 200-step limit at −1 per step)",
    "1000": "quick_config's 1000-step runs (the settings cell says so); reset seeds from 1000 "
    "(the play cell's code)",
}
