"""Lesson 09's quoted values (tests/test_prose.py; the mechanism: tests/prose/harness.py).

What lesson 09's prose says of its cells is read from the executed copy
(``site/executed/09_beyond.ipynb``, cells by id): the sum-tree lookups, the batch of the
four-transition memory, the max-bias tables. The shipped runs (``results/paper``) give the seed
counts, the steps of a run and, through the course's one rule (``planned_verdicts``, about three
seconds), the detectable difference quoted beside the PER verdict. Settings are read from the
package (``PrioritizedMemory``'s defaults, ``BEYOND_CONFIGS["per"]``, ``quick_config``), and the
answer of Try this 3 is recomputed with the package on the lesson's four TD errors.
"""

from __future__ import annotations

import ast
import inspect
import re
from functools import cache

import numpy as np

from prose.harness import Sources

LESSON = "09"
TREE = "04e9677b"  # the five-leaf sum tree and its lookups
FREQUENCIES = "f2b7e60a"  # P(i) against the frequencies of 200 000 draws through find
MEMORY = "dd63d8ec"  # the four-transition PrioritizedMemory and its batch
MAX_BIAS = "aedf665f"  # E[max A] and E[B(argmax A)] with independent noise
SHARED_UNEQUAL = "f11a4dcf"  # correlated errors; unequal true values
TD_ERRORS = np.array([0.1, 0.5, -1.0, 3.0])  # the TD errors of cell dd63d8ec
MULTI = "345af282"  # the multi-agent runs: scores and memory coverage per feature
TARGET_VARIANTS = ("cl1_target", "cl1_double", "norm8_target", "norm8_double")


def _default(name: str) -> float:
    from dqn_lessons.memory import PrioritizedMemory

    return inspect.signature(PrioritizedMemory).parameters[name].default


def _lookups(s: Sources) -> tuple[list[float], list[int]]:
    line = s.find(LESSON, r"^(find \[.*)$", TREE)
    queries, found = line[len("find ") :].split(" -> ")
    return ast.literal_eval(queries), ast.literal_eval(found)


def _empty_leaf(s: Sources) -> str:
    values = ast.literal_eval(
        s.find(LESSON, r"^after update\(4, 6\.0\): values (\[[^\]]*\])", TREE)
    )
    assert values[1] == 0.0, values
    assert 1 not in _lookups(s)[1], _lookups(s)
    return "never found"


def _end_of_leaf0(s: Sources) -> str:
    queries, found = _lookups(s)
    return f"leaf {found[queries.index(1.0)]}"


def _bars_match(s: Sources) -> str:
    """Every leaf's observed frequency within four sampling standard deviations of P(i)."""
    expected = np.array(ast.literal_eval(s.find(LESSON, r"^P\(i\):\s+(\[[^\]]*\])", FREQUENCIES)))
    observed = np.array(ast.literal_eval(s.find(LESSON, r"^observed:\s+(\[[^\]]*\])", FREQUENCIES)))
    noise = float(s.find(LESSON, r"sampling noise is about ([\d.]+)", FREQUENCIES))
    assert expected[1] == observed[1] == 0.0, (expected, observed)  # leaf 1 stays empty
    assert np.abs(observed - expected).max() <= 4 * noise + 1e-4, (expected, observed, noise)
    return "to match"


def _memory_batch(s: Sources) -> tuple[list[int], list[float]]:
    slots = ast.literal_eval(s.find(LESSON, r"batch slots \(memory\) (\[[^\]]*\])", MEMORY))
    weights = ast.literal_eval(s.find(LESSON, r"^weights \(memory\): (\[[^\]]*\])", MEMORY))
    return slots, weights


WORDS = {1: "one", 2: "two", 3: "three", 4: "four"}


def _top_slot_share(s: Sources) -> str:
    slots, weights = _memory_batch(s)
    top = int(np.argmax(np.abs(TD_ERRORS)))
    assert len(slots) == 4 and slots.count(top) == max(slots.count(i) for i in set(slots))
    assert min(weights) == weights[slots.index(top)], (slots, weights)
    return f"{WORDS[slots.count(top)]} of the four"


def _table(s: Sources, cell: str, label: str, column: str) -> np.ndarray:
    """A list printed by cell f11a4dcf: ``label:  DQN [...]  Double [...]``."""
    line = s.find(LESSON, rf"^({re.escape(label)}:.*)$", cell)
    match = re.search(rf"{column} (\[[^\]]*\])", line)
    assert match, line
    return np.array(ast.literal_eval(match.group(1)))


def _max_rises(s: Sources) -> str:
    rows = re.findall(
        r"^\s*(\d+) actions: E\[max A\] = ([-+\d.]+)\s+E\[B\(argmax A\)\] = ([-+\d.]+)",
        s.outputs(LESSON, MAX_BIAS),
        re.M,
    )
    actions = [int(r[0]) for r in rows]
    single = np.array([float(r[1]) for r in rows])
    double = np.array([float(r[2]) for r in rows])
    assert actions[0] == 2 and np.all(np.diff(single) > 0), rows  # smallest at CartPole's 2
    assert np.all(np.abs(double) < 0.02), rows  # "at 0 up to sampling noise"
    return "rising with the number of actions"


def _correlated(s: Sources) -> str:
    single = _table(s, SHARED_UNEQUAL, "correlated errors, rho 0.8", "DQN")
    double = _table(s, SHARED_UNEQUAL, "correlated errors, rho 0.8", "Double")
    assert np.all(double > 0) and np.all(double < single), (single, double)
    return "still overestimates, less than the max"


def _unequal(s: Sources) -> str:
    assert np.all(_table(s, SHARED_UNEQUAL, "true values 0, -0.3, ...", "Double") < 0)
    return "underestimates"


def _target_seeds(s: Sources) -> list[list[int]]:
    seeds = [[run.seed for run in s.results("paper")[name]] for name in TARGET_VARIANTS]
    assert all(x == seeds[0] for x in seeds), seeds
    for base in ("cl1", "norm8"):
        assert len(s.results("paper")[base]) > len(seeds[0]), "fewer than cl1 and norm8 have"
    return seeds[0]


def _seed_range(s: Sources) -> str:
    seeds = _target_seeds(s)
    assert seeds == list(range(seeds[0], seeds[-1] + 1)), seeds
    return f"seeds {seeds[0]}–{seeds[-1]}"


@cache
def _verdicts(root: str):
    from dqn_lessons.experiments import load_results
    from dqn_lessons.verdicts import planned_verdicts, seed_scores_of

    # the lesson's own call (cell 584e45cd): N_RESAMPLES = 10_000, BOOTSTRAP_SEED = 0
    results = load_results(f"{root}/results/paper")
    return planned_verdicts(seed_scores_of(results), n_resamples=10_000, seed=0)


def _per_detectable(s: Sources) -> str:
    """The detectable difference the PER line prints (``Verdict.sentence``, the current format;
    the committed executed copy predates it)."""
    verdict = _verdicts(str(s.root)).of("per", "cl1")
    value = f"±{verdict.detectable:.1f}"
    assert f"detect {value}" in verdict.sentence(), verdict.sentence()
    return value


def _per(field: str):
    from dqn_lessons.config import BEYOND_CONFIGS

    return getattr(BEYOND_CONFIGS["per"], field)


@cache
def _try3(alpha: float):
    """Cell dd63d8ec with another alpha: P(i) and the first batch's slots."""
    from dqn_lessons.memory import PrioritizedMemory

    memory = PrioritizedMemory(capacity=4, state_dim=1, alpha=alpha, beta=0.4, beta_steps=4, seed=0)
    for x in range(4):
        memory.add([x], action=0, reward=0.0, next_state=[x], terminated=False)
    memory.update_priorities(np.arange(4), TD_ERRORS)
    probabilities = memory.priorities / memory.priorities.sum()
    batch = memory.sample(4)
    return probabilities, batch.indices.tolist(), batch.weights.astype(float)


def _alpha1_top_draws(_s: Sources) -> str:
    probabilities, slots, weights = _try3(1.0)
    top = int(np.argmax(probabilities))
    assert probabilities[top] > 0.5, "the last two segments lie wholly in its range"
    assert slots.count(top) >= 2 and weights[slots.index(top)] == weights.min(), (slots, weights)
    return WORDS[slots.count(top)]


def _shared_spans_more(s: Sources) -> str:
    """Every shared memory covers at least as much of each feature as the private ones."""
    coverage = {
        label.strip(): np.array(ast.literal_eval(values))
        for label, values in re.findall(
            r"^(.{24}) agent scores .*memory coverage per feature (\[[^\]]*\])$",
            s.outputs(LESSON, MULTI),
            re.M,
        )
    }
    private = coverage.pop("private (uniform)")
    assert coverage and all(np.all(c >= private) for c in coverage.values()), coverage
    return "spans more"


def _cl1_steps(s: Sources) -> str:
    steps = np.mean([run.steps for run in s.results("paper")["cl1"]])
    return f"about {round(steps, -4):,.0f}"


def _quick_cap(_s: Sources) -> str:
    from dqn_lessons.config import BEYOND_CONFIGS
    from dqn_lessons.experiments import quick_config

    return f"{quick_config(BEYOND_CONFIGS['per']).max_steps}"


QUOTES = {
    "09.default_alpha": lambda s: f"{_default('alpha'):g}",
    "09.default_beta": lambda s: f"{_default('beta'):g}",
    "09.empty_leaf": _empty_leaf,
    "09.end_of_leaf0": _end_of_leaf0,
    "09.bars_match": _bars_match,
    "09.top_slot_share": _top_slot_share,
    "09.per_detectable": _per_detectable,
    "09.per_alpha": lambda s: f"{_per('per_alpha'):g}",
    "09.per_beta": lambda s: f"{_per('per_beta'):g}",
    "09.per_beta_steps": lambda s: f"{_per('per_beta_steps'):,}",
    "09.max_rises": _max_rises,
    "09.correlated": _correlated,
    "09.unequal": _unequal,
    "09.target_seeds": lambda s: f"{len(_target_seeds(s))}",
    "09.target_seed_range": _seed_range,
    "09.alpha0_slots": lambda s: ", ".join(str(i) for i in _try3(0.0)[1]),
    "09.alpha1_probabilities": lambda s: ", ".join(f"{p:.3f}" for p in _try3(1.0)[0]),
    "09.alpha1_top_share": lambda s: f"{100 * _try3(1.0)[0].max():.0f} %",
    "09.alpha1_top_draws": _alpha1_top_draws,
    "09.quick_cap": _quick_cap,
    "09.cl1_steps": _cl1_steps,
    "09.shared_spans_more": _shared_spans_more,
}

CONSTANTS = {
    "0": "leaf and node indices, a value of 0, uniforms of 0, true values of 0, β = 0 and α = 0 "
    "(definitions, cases of the checks)",
    "1": "β annealed to 1; node 1 the root; leaf 1 of the tree (a setting of cell 04e9677b); "
    "weights up to 1; α = 1; coverage 1; the paper's reference [1] (definitions)",
    "0.4": "the β the four-transition memory starts from (a setting of cell dd63d8ec)",
    "0.6": "α = 0.6 in check 09.2 (a case of the check)",
    "0.999999": "uniforms of 0.999999 (a case of check 09.2)",
    "0.25": "uniforms of 0.25 (a case of check 09.2); P(i) = 1/4 at α = 0 (in maths)",
    "2": "CartPole's 2 actions (the environment); 2 actions of Try this 4",
    "5": "5 leaves padded to 8 (a case of check 09.1); batches of 5 (check 09.2)",
    "8": "5 leaves padded to 8 (arithmetic: the next power of two)",
    "16": "batches of up to 16 (a case of check 09.2)",
    "60": "60 prefix sums (a case of check 09.1)",
    "95": "the confidence level of every interval (a setting)",
    "4000": "the paper's time limit (§III-A)",
    "2000": "the paper's memory size (Table 1), per agent in section 3",
    "1000": "learning starts after 1000 stored transitions, per agent (protocol_config)",
    "3": "slot 3, the largest TD error of cell dd63d8ec (a setting); noise=3.0's factor",
    "0.56": "1/√π ≈ 0.564, the bias of a max of two standard normals (arithmetic)",
    "0.1": "noise=0.1 of Try this 4 (a setting to try)",
    "3.0": "noise=3.0 of Try this 4 (a setting to try)",
    "10,000": "the memory size Try this 5 asks for",
}
