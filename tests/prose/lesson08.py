"""Lesson 08's quoted values (tests/test_prose.py; the mechanism: tests/prose/harness.py).

Lesson 08 reads the shipped grid (``results/paper``) and decides every comparison by the course's
one rule (``dqn_lessons.verdicts.planned_verdicts``). Its prose quotes no verdict: the cells print
them. What the prose does quote is recomputed here from the shipped JSON with the package (the
verdicts take about three seconds), or read from the executed copy
(``site/executed/08_reproducing_the_paper.ipynb``, cells by id), or is arithmetic on the paper's
settings (``PAPER_CONFIGS``) and the paper's reported scores (``PAPER_REPORTED``).
"""

from __future__ import annotations

import math
import re
from functools import cache

import numpy as np

from prose.harness import Sources

LESSON = "08"
BOOTSTRAPS = "c970380f"  # your interval, scipy's percentile interval, the package's BCa
PAPER_GAPS = "a10a6d25"  # the two cl1 runs of the paper and norm8's gain


def _scores(s: Sources, name: str) -> np.ndarray:
    return np.array([run.score for run in s.results("paper")[name]], dtype=float)


@cache
def _seed_scores(root: str) -> dict[str, dict[int, float]]:
    from dqn_lessons.experiments import load_results
    from dqn_lessons.verdicts import seed_scores_of

    return seed_scores_of(load_results(f"{root}/results/paper"))


@cache
def _verdicts(root: str, below: int | None = None):
    """The lesson's verdicts (cell dd6a0db9: N_RESAMPLES = 10_000, BOOTSTRAP_SEED = 0), over
    every shipped seed or, with ``below``, over the seeds under it (Try this 1 asks for 10)."""
    from dqn_lessons.verdicts import planned_verdicts

    scores = _seed_scores(root)
    if below is not None:
        scores = {name: {k: v for k, v in s.items() if k < below} for name, s in scores.items()}
    return planned_verdicts(scores, n_resamples=10_000, seed=0)


def _margin(_s: Sources) -> str:
    from dqn_lessons.verdicts import TABLE1_MARGIN

    return f"{TABLE1_MARGIN:g} steps"


def _margin_share(s: Sources) -> str:
    from dqn_lessons.plots.paper import PAPER_REPORTED
    from dqn_lessons.verdicts import TABLE1_MARGIN

    paper_gain = PAPER_REPORTED["fig5"]["norm8"] - PAPER_REPORTED["fig5"]["cl1"]
    assert TABLE1_MARGIN < paper_gain / 2, "the prose says: under half the paper's gain of 43"
    return f"{100 * TABLE1_MARGIN / _scores(s, 'cl1').mean():.0f} %"


def _flips(verdicts) -> str:
    """Table 1's comparisons where the BCa and the percentile interval disagree about 0."""
    flips = []
    for verdict in verdicts.families["Table 1"]:
        excludes = [low > 0 or high < 0 for low, high in (verdict.ci_bca, verdict.ci_percentile)]
        if excludes[0] != excludes[1]:
            flips.append(f"{verdict.variant} − {verdict.baseline}")
    if not flips:
        return "no comparison of Table 1"
    return flips[0] if len(flips) == 1 else ", ".join(flips[:-1]) + " and " + flips[-1]


def _interval_flips(s: Sources) -> str:
    return _flips(_verdicts(str(s.root)))


def _interval_flips_first_ten(s: Sources) -> str:
    flips = _flips(_verdicts(str(s.root), below=10))
    assert flips != "no comparison of Table 1", "the answer needs a flip over seeds 0-9"
    return flips


def _sentence(s: Sources) -> str:
    """What section 10 says every printed verdict carries, in the sentences the package prints
    (``Verdict.sentence``; the committed executed copy predates this format)."""
    verdicts = _verdicts(str(s.root))
    for verdict in verdicts.families["Table 1"]:
        text = verdict.sentence()
        for part in ("BCa [", "percentile [", "permutation p = ", "Holm over 6: p = ", "detect ±"):
            assert part in text, (part, text)
        if not verdict.intervals_agree:  # the flag either way the test and an interval part
            assert "an interval alone would" in text or "an interval includes 0" in text, text
    return "the difference these seeds could detect"


def _iqm_gap_largest(s: Sources) -> str:
    from dqn_lessons.stats import iqm

    names = [n for n in s.results("paper") if n in _table1_and_text()]
    gaps = {n: _scores(s, n).mean() - iqm(_scores(s, n)) for n in names}
    name = max(gaps, key=lambda n: abs(gaps[n]))
    return f"{name}'s {gaps[name]:+.1f}"


def _table1_and_text() -> set[str]:
    from dqn_lessons.config import PAPER_CONFIGS, PAPER_TEXT_CONFIGS

    return set(PAPER_CONFIGS) | set(PAPER_TEXT_CONFIGS)


def _same_size(s: Sources) -> str:
    """Section 3: the paper's two cl1 runs differ by about as much as norm8's gain (cell output)."""
    gap = float(s.find(LESSON, r"\(Fig\. 9\): gap (\d+)", PAPER_GAPS))
    gain = float(s.find(LESSON, r"against the Fig\. 5 cl1: gain (\d+)", PAPER_GAPS))
    assert 0.5 <= gap / gain <= 2, (gap, gain)
    return "of the same size as"


def _last_digit(s: Sources) -> str:
    """The learner's percentile interval equals scipy's on every loaded configuration."""
    rows = re.findall(
        r"yours \[\s*([-\d.]+),\s*([-\d.]+)\]\s+scipy percentile \[\s*([-\d.]+),\s*([-\d.]+)\]",
        s.outputs(LESSON, BOOTSTRAPS),
    )
    assert len(rows) >= 7, rows
    assert all(row[:2] == row[2:] for row in rows), rows
    return "to the last digit"


def _code_rise(_s: Sources) -> str:
    """Steps of ε ← 1.1 ε from the floor until ε reaches the maximum (the code's modE)."""
    from dqn_lessons.config import PAPER_CONFIGS

    c = PAPER_CONFIGS["modE"]
    factor = 1 + c.epsilon_increment
    assert c.epsilon_mode == "geometric" and math.isclose(factor, 1.1), c
    return f"{math.ceil(math.log(c.epsilon_max / c.epsilon_min) / math.log(factor) - 1e-12)}"


def _text_rise(_s: Sources) -> str:
    """Steps of + increment from the floor until ε reaches the maximum (the text's modE)."""
    from dqn_lessons.config import PAPER_TEXT_CONFIGS

    c = PAPER_TEXT_CONFIGS["modE_text"]
    assert c.epsilon_mode == "linear", c
    return f"{math.ceil((c.epsilon_max - c.epsilon_min) / c.epsilon_increment - 1e-9)}"


def _score_margin(_s: Sources) -> str:
    """How far above its floor ε may be when a scored episode begins (protocol_config)."""
    from dqn_lessons.config import PAPER_CONFIGS
    from dqn_lessons.experiments import protocol_config

    protocol = protocol_config(PAPER_CONFIGS["cl1"])
    return f"{protocol.score_below_epsilon - protocol.epsilon_min:.2g}"


QUOTES = {
    "08.score_margin": _score_margin,
    "08.margin": _margin,
    "08.margin_share": _margin_share,
    "08.interval_flips": _interval_flips,
    "08.interval_flips_first_ten": _interval_flips_first_ten,
    "08.sentence": _sentence,
    "08.iqm_gap_largest": _iqm_gap_largest,
    "08.same_size": _same_size,
    "08.last_digit": _last_digit,
    "08.code_rise": _code_rise,
    "08.text_rise": _text_rise,
}

CONSTANTS = {
    "0": "an interval that contains 0; the permutation test's distance from 0 (definitions)",
    "0.5": "P(improvement) of no difference; an interval containing 0.5 (definitions)",
    "0.001": "the paper's ε decay and floor (Table 1); the text's increment, the course's choice",
    "0.05": "the test's level α (dqn_lessons.verdicts.ALPHA)",
    "0.1": "the paper's ε maximum (Table 1)",
    "1.1": "the code's factor ×1.1 (PAPER_CONFIGS['modE'])",
    "1000": "learning starts after 1000 transitions; 1000 scored episodes (protocol_config, "
    "SCORED_EPISODES; cell 8c1de79a prints both)",
    "4000": "the paper's time limit (§III-A)",
    "236": "the paper's reported cl1 score in Fig. 5 (PAPER_REPORTED, a paper fact)",
    "265": "the paper's reported cl1 score in Fig. 9 (a paper fact)",
    "279": "the paper's reported norm8 score (a paper fact)",
    "43": "279 − 236, arithmetic on the paper's reported scores",
    "95": "the confidence level of every interval (a setting)",
    "90": "the skewed case's confidence level in check 08.1 (a case of the check)",
    "80": "the power of the detectable difference (dqn_lessons.verdicts.POWER)",
    "5": "5 % tests (ALPHA); Holm's second factor; 3 runs against 5 (a case of check 08.3)",
    "6": "Holm's first factor over Table 1's six comparisons; 10 runs leave the middle 6 "
    "(n − 2⌊n/4⌋, arithmetic); 6 runs (a case of check 08.2)",
    "9": "seeds 0–9: the seeds shipped before the analysis plan (results/paper/ANALYSIS_PLAN.md)",
    "10": "with 10 runs (arithmetic on n, true for any run); 10 distinct resamples of 3 runs "
    "(C(5, 3), arithmetic); 10 unsorted runs (a case of check 08.2)",
    "8": "norm8's 8 clusters (Table 1); 8 runs (a case of check 08.2)",
    "7": "7 runs (a case of check 08.2)",
    "4": "rec4's 4 clusters (Table 1); fewer than 4 runs cut nothing (⌊n/4⌋ = 0); claim 4",
    "3": "3 runs (cases of checks 08.2 and 08.3, Try this 2); the code's 3 × 64 network; seed 3 "
    "as an example",
    "2": "with 10 runs the IQM drops 2 from each end (⌊10/4⌋, arithmetic)",
    "16": "n ≈ 15.7 σ²/Δ² at Δ = σ (arithmetic)",
    "64": "the code's 3 × 64 network (a fact of the paper's code)",
}
