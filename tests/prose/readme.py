"""README.md's run-dependent prose: its generated blocks and its quoted values (tests/test_readme.py).

README quotes the shipped results in two ways, both recomputed here from the shipped JSON (or
from the tables ``report`` rebuilds from it, which tests/test_report.py holds to the JSON):

* **blocks**: ``<!-- name -->`` … ``<!-- /name -->`` hold generated lines, copied whole from the
  function that makes them (:data:`BLOCKS`: name -> the lines, without blank ones). Regenerate
  with ``python tests/prose/readme.py``, which rewrites every block in place;
* **quotes**: ``<span data-quote="readme.name">TEXT</span>`` as in the lessons
  (tests/prose/harness.py); :data:`QUOTES` computes each TEXT.

Every number of README's sections on the shipped results (from "## Reproducing the paper's
comparison" to "## Speed") outside a block, a span, code or a reference is a key of
:data:`CONSTANTS`, with the reason it may stand unmarked.
"""

from __future__ import annotations

import re
import sys
from functools import cache
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
CHECKED = ("### What the shipped results say", "## Speed")
"""README's sections whose numbers are checked: from the first heading up to the second."""


def random_policy(task_heading: str) -> float:
    """A task's random-policy score, as results/beyond/table.md's heading prints it."""
    text = (ROOT / "results" / "beyond" / "table.md").read_text()
    return float(re.search(rf"## {task_heading} \(random policy ([-\d.]+),", text).group(1))


RANDOM_LUNARLANDER = random_policy("LunarLander-v3")


@cache
def results(folder: str):
    from dqn_lessons.experiments import load_results

    return load_results(ROOT / "results" / folder)


def run_scores(folder: str, config: str) -> dict[int, float]:
    return {run.seed: float(run.score) for run in results(folder)[config]}


def _verdict_headings(text: str) -> list[str]:
    """The family lines (``**family** — …``) of a table.md's "## Verdicts" section."""
    section = text.split("## Verdicts", 1)[1]
    return [line for line in section.splitlines() if line.startswith("**")]


def results_verdicts() -> list[str]:
    return _verdict_headings((ROOT / "results" / "paper" / "table.md").read_text())


@cache
def _task_verdicts():
    from dqn_lessons.verdicts import TASK_FAMILIES, planned_verdicts, seed_scores_of

    runs = {**results("beyond"), **results("slow_per")}
    return planned_verdicts(seed_scores_of(runs), families=TASK_FAMILIES)


def beyond_verdicts() -> list[str]:
    from dqn_lessons.tasks import task_verdict_lines

    lines = task_verdict_lines(results("beyond"), follow_up=results("slow_per"))
    return [line for line in lines if line.startswith("**")]


def slow_per_table() -> list[str]:
    text = (ROOT / "results" / "slow_per" / "table.md").read_text()
    return [line for line in text.splitlines() if line.startswith("|")]


@cache
def fresh_follow_up_verdicts():
    """The follow-up's four comparisons on results/slow_per_fresh (seeds 10–19 of all four)."""
    from dqn_lessons.verdicts import FOLLOW_UP_FAMILY, planned_verdicts, seed_scores_of

    return planned_verdicts(seed_scores_of(results("slow_per_fresh")), families=[FOLLOW_UP_FAMILY])


def follow_up_reading() -> list[str]:
    from dqn_lessons.readings import fresh_source, step_size_reading
    from dqn_lessons.tasks import describe_seeds

    source = fresh_source(describe_seeds(results("slow_per_fresh")))
    return [
        step_size_reading(_task_verdicts(), fresh=fresh_follow_up_verdicts(), fresh_source=source)
    ]


def slow_per_fresh_table() -> list[str]:
    text = (ROOT / "results" / "slow_per_fresh" / "table.md").read_text()
    return [line for line in text.splitlines() if line.startswith("|")]


BLOCKS = {
    "results-verdicts": results_verdicts,
    "beyond-verdicts": beyond_verdicts,
    "slow-per-table": slow_per_table,
    "follow-up-reading": follow_up_reading,
    "slow-per-fresh-table": slow_per_fresh_table,
}


def block(text: str, name: str) -> list[str]:
    """The non-blank lines between ``<!-- name -->`` and ``<!-- /name -->`` of ``text``."""
    found = re.search(rf"<!-- {name} -->\n(.*?)<!-- /{name} -->", text, re.S)
    assert found, f"README.md has no <!-- {name} --> block"
    return [line for line in found.group(1).splitlines() if line.strip()]


# ----------------------------------------------------------------------------------------------
# Quotes


def _minus(value: float, digits: int = 1) -> str:
    return f"{value:.{digits}f}".replace("-", "−")


def widget_seconds() -> str:
    """Lesson 07's last cell: the range of the widget's timed changes (site/executed)."""
    import nbformat

    path = next((ROOT / "site" / "executed").glob("07_*.ipynb"))
    nb = nbformat.read(path, as_version=4)
    text = "".join(
        output.get("text", "")
        for cell in nb.cells
        if cell.cell_type == "code" and "weighting_view" in cell.source
        for output in cell.get("outputs", [])
    )
    seconds = [float(x) for x in re.findall(r"weighting_view\(.*?\): ([\d.]+) s", text)]
    assert seconds, "lesson 07's executed copy prints no weighting_view timings"
    return f"{min(seconds):.2f}–{max(seconds):.2f} s"


def _detectable(heading: str) -> str:
    """The difference a comparison's seeds detect with 80 % power (its line in table.md)."""
    text = (ROOT / "results" / "paper" / "table.md").read_text().split("## Verdicts", 1)[1]
    line = next(line for line in text.splitlines() if line.startswith(heading))
    return re.search(r"detect (±[\d.]+)", line).group(1)


def norm8_detectable() -> str:
    detectable = _detectable("- norm8 − cl1 = ")
    # the sentence says it is "more than the paper's 43", because norm8 spreads more than the
    # 60.5 of its seeds 0-9, from which the plan fixed the seed count
    assert float(detectable[1:]) > 43, detectable
    norm8 = run_scores("paper", "norm8")
    first_ten = np.std([score for seed, score in norm8.items() if seed < 10], ddof=1)
    assert f"{first_ten:.1f}" == "60.5", first_ten
    assert np.std(list(norm8.values()), ddof=1) > first_ten
    return detectable


PLANNED = {"cl1": 32, "norm4": 32, "norm8": 32, "rec8": 32, "cl1_3x64": 32, "norm8_3x64": 32}
PLANNED_FROM = {"cl1": 10, "norm4": 10, "norm8": 10, "rec8": 10}  # seeds 0-9 already shipped
PLANNED_WIDTH = {"quant_width": 10}


def grid_status() -> str:
    """How many of the plan's new runs are in results/paper."""
    shipped = results("paper")
    planned = {**PLANNED, **PLANNED_WIDTH}
    wanted = sum(n - PLANNED_FROM.get(name, 0) for name, n in planned.items())
    landed = sum(
        sum(1 for run in shipped.get(name, []) if run.seed >= PLANNED_FROM.get(name, 0))
        for name in planned
    )
    if landed == 0:
        return "None of these runs has landed yet"
    if landed == wanted:
        return f"All {wanted} of these runs have landed"
    missing = [name for name, n in planned.items() if len(shipped.get(name, [])) < n]
    done = [name for name in planned if name not in missing]
    if not done:
        return f"{landed} of these {wanted} runs have landed"
    return (
        f"{landed} of these {wanted} runs have landed: {_and(done)} are complete, "
        f"{_and(missing)} still to come"
    )


def _and(names: list[str]) -> str:
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


def _all_beyond(task: str) -> list[tuple[str, int, float]]:
    return [
        (name, run.seed, float(run.score))
        for name, runs in results("beyond").items()
        if name.startswith(f"{task}_")
        for run in runs
    ]


def acrobot_range() -> str:
    scores = [score for *_, score in _all_beyond("acrobot")]
    assert len(scores) == 80 and min(scores) > -100  # "every one of the 80 runs ... past solved"
    return f"{_minus(min(scores))} and {_minus(max(scores))}"


def _reached_flag(run) -> bool:
    """MountainCar: some episode of the last 100 ended before the 200-step limit."""
    return bool((np.asarray(run.scores[-100:]) > -200).any())


def mountaincar_flag() -> str:
    runs = [
        run
        for name, rs in results("beyond").items()
        if name.startswith("mountaincar_")
        for run in rs
    ]
    assert len(runs) == 80
    assert max(float(run.score) for run in runs) < -110  # "none reaches solved"
    return f"{sum(_reached_flag(run) for run in runs)} of the 80"


def mountaincar_best() -> str:
    return _minus(max(score for *_, score in _all_beyond("mountaincar")))


def _failed(config: str) -> str:
    return str(sum(not _reached_flag(run) for run in results("beyond")[config]))


def lunarlander_best() -> str:
    scores = [score for *_, score in _all_beyond("lunarlander")]
    assert max(scores) < 200  # "no run of the grid reaches solved"
    return f"{max(scores):.1f}"


COLLAPSING = ("lunarlander_norm4", "lunarlander_norm8", "lunarlander_rec8", "lunarlander_norm8_std")


def _collapsed() -> list[tuple[str, int, float]]:
    found = [
        (name, seed, score)
        for name, seed, score in _all_beyond("lunarlander")
        if name in COLLAPSING and score < RANDOM_LUNARLANDER
    ]
    return sorted(found, key=lambda item: (COLLAPSING.index(item[0]), item[1]))


def lunarlander_collapsed() -> str:
    found = _collapsed()
    assert [name for name, *_ in found] == list(COLLAPSING), found  # one seed each, in order
    return ", ".join(
        f"{name.removeprefix('lunarlander_')}'s seed {seed} ({_minus(score)})"
        for name, seed, score in found[:-1]
    ) + " and {}'s seed {} ({})".format(
        found[-1][0].removeprefix("lunarlander_"), found[-1][1], _minus(found[-1][2])
    )


def lunarlander_safe() -> str:
    lowest = min(
        score
        for name, _, score in _all_beyond("lunarlander")
        if name in ("lunarlander_uniform", "lunarlander_quant", "lunarlander_rec4")
    )
    # the sentence is "no seed of the uniform, quant or rec4 memory falls below it"
    assert lowest >= RANDOM_LUNARLANDER, f"a uniform, quant or rec4 seed scored {lowest:.1f}"
    return "falls below it"


def _episodes(config: str, seed: int) -> int:
    return next(len(run.scores) for run in results("beyond")[config] if run.seed == seed)


def lunarlander_collapsed_episodes() -> str:
    worst = sorted(_collapsed(), key=lambda item: item[2])[:3]
    counts = [_episodes(name, seed) for name, seed, _ in worst]
    return f"{min(counts)}–{max(counts)}"


def lunarlander_uniform_episodes() -> str:
    counts = [len(run.scores) for run in results("beyond")["lunarlander_uniform"]]
    return f"{min(counts)}–{max(counts)}"


def lunarlander_norm8_peak() -> str:
    run = next(run for run in results("beyond")["lunarlander_norm8"] if run.seed == 3)
    scores = np.asarray(run.scores, dtype=float)
    return f"{np.convolve(scores, np.ones(100) / 100, 'valid').max():.1f}"


def _slow_per() -> list[float]:
    return sorted(run_scores("slow_per", "lunarlander_per_lr4").values())


def slow_per_highest() -> str:
    assert _slow_per()[-1] > 200  # "past solved"
    return f"{_slow_per()[-1]:.1f}"


def _fresh(config: str) -> list[float]:
    return sorted(run_scores("slow_per_fresh", config).values())


def fresh_per_lr4_collapsed() -> str:
    below = [s for s in _fresh("lunarlander_per_lr4") if s < RANDOM_LUNARLANDER]
    return {1: "one", 2: "two", 3: "three"}[
        len(below)
    ]  # "... run(s) ... fell below a random policy"


def fresh_per_difference() -> str:
    gap = np.mean(_fresh("lunarlander_uniform")) - np.mean(_fresh("lunarlander_per"))
    assert gap > 0  # "lies ... below the uniform memory"
    return f"{gap:.1f}"


TABLE1 = ("cl1", "modE", "quant", "rec4", "rec8", "norm4", "norm8", "modE_text")


def table1_seeds() -> str:
    counts = sorted({len(results("paper")[name]) for name in TABLE1})
    return str(counts[0]) if len(counts) == 1 else f"{counts[0]}–{counts[-1]}"


def previous_mean(config: str) -> str:
    import warnings

    from dqn_lessons.experiments import load_results

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        runs = load_results(ROOT / "results" / "previous" / "paper")[config]
    return f"{np.mean([float(run.score) for run in runs]):.1f}"


def mountaincar_span(feature: int, digits: int) -> str:
    """The width of MountainCar's observation space in one feature (gymnasium's bounds)."""
    import gymnasium as gym

    space = gym.make("MountainCar-v0").observation_space
    return f"{float(space.high[feature] - space.low[feature]):.{digits}f}"


COLLAPSED_BELOW = 50.0
"""A CartPole run whose mean scored episode lasts fewer steps than this has collapsed (a random
policy lasts about 22; every 2 × 64 Table 1 run of cl1 and norm4 is above 150)."""


def collapsed(config: str) -> str:
    """How many of the config's shipped runs collapsed (run score below COLLAPSED_BELOW)."""
    scores = run_scores("paper", config).values()
    n = sum(score < COLLAPSED_BELOW for score in scores)
    return f"{'none' if n == 0 else n} of {len(scores)}"


QUOTES = {
    "readme.widget_seconds": widget_seconds,
    "readme.table1_seeds": table1_seeds,
    "readme.previous_cl1": lambda: previous_mean("cl1"),
    "readme.previous_norm8": lambda: previous_mean("norm8"),
    "readme.beyond_runs": lambda: str(sum(len(runs) for runs in results("beyond").values())),
    "readme.mountaincar_position_span": lambda: mountaincar_span(0, 1),
    "readme.mountaincar_velocity_span": lambda: mountaincar_span(1, 2),
    "readme.norm8_detectable": norm8_detectable,
    "readme.norm8_cl1_seeds": lambda: (
        f"{len(results('paper')['norm8'])} and {len(results('paper')['cl1'])}"
    ),
    "readme.grid_status": grid_status,
    "readme.collapsed_norm8_3x64": lambda: collapsed("norm8_3x64"),
    "readme.collapsed_cl1_3x64": lambda: collapsed("cl1_3x64"),
    "readme.collapsed_cl1": lambda: collapsed("cl1"),
    "readme.norm8_3x64_detectable": lambda: _detectable("- norm8_3x64 − cl1_3x64 = "),
    "readme.acrobot_range": acrobot_range,
    "readme.mountaincar_flag": mountaincar_flag,
    "readme.mountaincar_best": mountaincar_best,
    "readme.mountaincar_norm8_failed": lambda: _failed("mountaincar_norm8"),
    "readme.mountaincar_norm8_std_failed": lambda: _failed("mountaincar_norm8_std"),
    "readme.lunarlander_best": lunarlander_best,
    "readme.lunarlander_random": lambda: _minus(RANDOM_LUNARLANDER),
    "readme.lunarlander_collapsed": lunarlander_collapsed,
    "readme.lunarlander_safe": lunarlander_safe,
    "readme.lunarlander_collapsed_episodes": lunarlander_collapsed_episodes,
    "readme.lunarlander_uniform_episodes": lunarlander_uniform_episodes,
    "readme.lunarlander_norm8_peak": lunarlander_norm8_peak,
    "readme.slow_per_lowest": lambda: f"{_slow_per()[0]:.1f}",
    "readme.slow_per_highest": slow_per_highest,
    "readme.fresh_per_lr4_collapsed": fresh_per_lr4_collapsed,
    "readme.fresh_per_lr4_lowest": lambda: _minus(_fresh("lunarlander_per_lr4")[0]),
    "readme.fresh_per_difference": fresh_per_difference,
}


CONSTANTS = {
    # number as written unmarked in README's results sections -> why it may stand
    "95": "the confidence level of every interval (dqn_lessons.stats)",
    "0.05": "α of the analysis plan (results/paper/ANALYSIS_PLAN.md, dqn_lessons.verdicts)",
    "20": "the plan's non-superiority margin (dqn_lessons.verdicts.TABLE1_MARGIN)",
    "0": "a difference of 0 / the normalised score's zero (a random policy): definitions",
    "1": "the normalised score's one (gymnasium's solved threshold): a definition",
    "80": "80 % power (the plan), and 80 runs per task (8 memories × 10 seeds: asserted by "
    "acrobot_range and mountaincar_flag)",
    "279": "the paper's norm8 score (its Fig. 5, a single run)",
    "236": "the paper's cl1 score (its Fig. 5, a single run)",
    "43": "279 − 236, arithmetic on the paper's numbers",
    "60.5": "norm8's std over seeds 0–9, from which the plan fixed the seed count "
    "(ANALYSIS_PLAN.md); norm8_detectable recomputes it and asserts all seeds spread more",
    "32": "the plan's seed count for the new runs (ANALYSIS_PLAN.md; PLANNED here)",
    "10": "the plan's first fresh seed and quant_width's seed count (ANALYSIS_PLAN.md)",
    "31": "the plan's last fresh seed (ANALYSIS_PLAN.md)",
    "9": "the last of the grid's and the follow-up's seeds 0–9 (results/beyond, results/slow_per)",
    "19": "the last fresh seed of the follow-up's test (results/slow_per_fresh/PLAN.md)",
    "3": "3 × 64: the paper code's hidden layers (PAPER_CODE_CONFIGS); norm8's seed 3, named "
    "by lunarlander_collapsed",
    "64": "3 × 64: the paper code's hidden layers (PAPER_CODE_CONFIGS)",
    "4": "k = 4 (a memory's setting), and Schaul et al.'s factor 4 (SLOW_PER_FACTOR)",
    "8": "k = 8 (a memory's setting), and the 8 memories per task (BEYOND_MEMORIES)",
    "100": "the score's window (last 100 episodes), solved at −100 (gymnasium's Acrobot "
    "threshold), 100 000 steps (LunarLander's budget, zoo_config)",
    "110": "MountainCar's solved threshold (gymnasium)",
    "200": "MountainCar's 200-step limit and LunarLander's solved threshold (gymnasium)",
    "000": "100 000 steps, LunarLander's budget (zoo_config)",
    "6.3": "the Zoo's LunarLander learning rate 6.3e-4 (ZOO_HYPERPARAMETERS)",
    "50": "the bound of a collapsed run, COLLAPSED_BELOW (a definition)",
}


def rewrite_blocks(path: Path = README) -> None:
    """Fill every block of :data:`BLOCKS` in ``path`` with its generated lines."""
    text = path.read_text()
    for name, make in BLOCKS.items():
        lines = make()
        tables = ("slow-per-table", "slow-per-fresh-table")
        body = "\n".join(lines) if name in tables else "\n\n".join(lines)
        text, n = re.subn(
            rf"<!-- {name} -->\n.*?<!-- /{name} -->",
            lambda _, name=name, body=body: f"<!-- {name} -->\n{body}\n<!-- /{name} -->",
            text,
            flags=re.S,
        )
        assert n == 1, f"README.md has {n} <!-- {name} --> blocks"
    path.write_text(text)


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    rewrite_blocks(Path(sys.argv[1]) if len(sys.argv) > 1 else README)
