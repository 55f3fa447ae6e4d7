"""README.md says what the shipped results say (tests/prose/readme.py).

* ``test_generated_blocks``: each ``<!-- name -->`` block holds the lines its function makes from
  the shipped results (the verdicts of the one rule, the follow-up's table and reading);
* ``test_quoted_values`` / ``test_quote_keys``: each ``<span data-quote="readme.name">`` holds
  its computed TEXT, and the spans' keys are the registry's;
* ``test_unmarked_numbers``: every number of the results sections outside a block, a span,
  code or a reference is a CONSTANT, with its reason.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from prose import readme
from prose.harness import spans, unmarked_numbers

TEXT = readme.README.read_text()


@pytest.mark.parametrize("name", sorted(readme.BLOCKS))
def test_generated_blocks(name):
    assert readme.block(TEXT, name) == readme.BLOCKS[name](), (
        f"README's <!-- {name} --> block is not what the shipped results give: run "
        "python tests/prose/readme.py (it rewrites every block)"
    )


def test_quoted_values():
    wrong = []
    for key, written in spans(TEXT):
        if key in readme.QUOTES:
            computed = " ".join(readme.QUOTES[key]().split())
            if written != computed:
                wrong.append(f"{key}: written {written!r}, computed {computed!r}")
    assert not wrong, "README and the shipped results disagree:\n" + "\n".join(wrong)


def test_quote_keys():
    used = {key for key, _ in spans(TEXT)}
    assert used == set(readme.QUOTES), (
        f"spans without a QUOTES entry: {sorted(used - set(readme.QUOTES))}; "
        f"QUOTES no span uses: {sorted(set(readme.QUOTES) - used)}"
    )


def checked_text() -> str:
    """README's results sections, generated blocks and tables blanked."""
    start, end = (TEXT.index(heading) for heading in readme.CHECKED)
    text = TEXT[start:end]
    text = re.sub(r"<!-- ([\w-]+) -->.*?<!-- /\1 -->", " ", text, flags=re.S)
    return "\n".join(line for line in text.splitlines() if not line.startswith("|"))


def test_unmarked_numbers():
    seen, unheld = set(), []
    for number, sentence in unmarked_numbers(checked_text()):
        seen.add(number)
        if number not in readme.CONSTANTS:
            unheld.append(f"{number!r} in: {sentence}")
    stale = sorted(set(readme.CONSTANTS) - seen)
    assert not unheld and not stale, (
        "README numbers neither quoted nor in tests/prose/readme.py CONSTANTS:\n"
        + "\n".join(unheld)
        + (f"\nCONSTANTS no longer written: {stale}" if stale else "")
    )


def test_the_follow_ups_readme_states_its_verdicts():
    """results/slow_per/README.md says, in words, that the rate helped prioritized replay and that
    the seeds cannot tell the other three comparisons: the one rule must still say so."""
    from dqn_lessons.verdicts import FOLLOW_UP_FAMILY

    text = " ".join((readme.ROOT / "results" / "slow_per" / "README.md").read_text().split())
    assert 'raises prioritized replay\'s score (a verdict of "better")' in text
    assert "the other three comparisons cannot be told apart" in text
    decided = readme._task_verdicts()
    outcomes = [decided.of(*pair).outcome for pair in FOLLOW_UP_FAMILY.pairs]
    assert outcomes == ["better", "cannot tell", "cannot tell", "cannot tell"], outcomes


def test_the_fresh_follow_ups_readme_states_its_verdicts():
    """results/slow_per_fresh/README.md says the follow-up is not confirmed, with numbers of
    its runs: the one rule and the files must still say so."""
    from dqn_lessons.verdicts import FOLLOW_UP_FAMILY

    text = " ".join((readme.ROOT / "results" / "slow_per_fresh" / "README.md").read_text().split())
    assert "the follow-up is **not confirmed**" in text
    assert "The other three comparisons cannot be told apart either." in text
    decided = readme.fresh_follow_up_verdicts()
    outcomes = [decided.of(*pair).outcome for pair in FOLLOW_UP_FAMILY.pairs]
    assert outcomes == ["cannot tell"] * 4, outcomes
    rescue = decided.of("lunarlander_per_lr4", "lunarlander_per")
    lo, hi = rescue.ci_bca
    assert (
        f"+{rescue.difference:.1f} [{lo:+.1f}, {hi:+.1f}], permutation p = {rescue.p_value:.3f}"
        in text
    )
    assert f"Holm over the four p = {rescue.p_adjusted:.3f}" in text
    assert f"ten seeds detect only ±{rescue.detectable:.1f} here" in text
    fresh = readme._fresh("lunarlander_per_lr4")
    below = [s for s in fresh if s < readme.RANDOM_LUNARLANDER]
    assert len(below) == 1 and "one of the ten fresh runs" in text
    assert f"collapsed to {readme._minus(below[0])}" in text
    assert f"random policy's {readme._minus(readme.RANDOM_LUNARLANDER)}" in text
    fresh_std = np.std(fresh, ddof=1)
    seen_std = np.std(readme._slow_per(), ddof=1)
    assert f"standard deviation is {fresh_std:.1f} against {seen_std:.1f} on seeds 0–9" in text
    seen = readme._task_verdicts().of("lunarlander_per_lr4", "lunarlander_per")
    assert f"(+{seen.difference:.1f} there)" in text
    gap = np.mean(readme._fresh("lunarlander_per")) - np.mean(readme._fresh("lunarlander_uniform"))
    assert f"({readme._minus(gap)} [" in text


def test_readme_counts_the_pins_of_environment_txt():
    pins = [
        line
        for line in (readme.ROOT / "environment.txt").read_text().splitlines()
        if "==" in line and not line.lstrip().startswith("#")
    ]
    text = readme.README.read_text()
    assert f"`environment.txt` pins the {len(pins)} packages the course names itself" in text
