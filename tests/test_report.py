"""The report of a results folder, and the shipped results' text kept equal to their data."""

import pathlib
import re
import warnings

import pytest

from dqn_lessons.experiments import load_results
from dqn_lessons.report import write_report
from dqn_lessons.stats import COLLAPSED

ROOT = pathlib.Path(__file__).parent.parent
SHIPPED = ROOT / "results" / "paper"


def table_lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.startswith("|")]


def readme_table(marker: str) -> list[str]:
    """The table lines between README's ``<!-- marker -->`` and ``<!-- /marker -->``."""
    readme = (ROOT / "README.md").read_text()
    block = re.search(rf"<!-- {marker} -->(.*?)<!-- /{marker} -->", readme, re.S)
    assert block, f"README.md has no <!-- {marker} --> block"
    return table_lines(block.group(1))


@pytest.fixture(scope="module")
def rebuilt(tmp_path_factory):
    """table.md rebuilt from the shipped JSON files (figures too, into a temporary folder)."""
    out = tmp_path_factory.mktemp("report")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an unreadable shipped file fails the test
        results = load_results(SHIPPED)
    write_report(results, out)
    return (out / "table.md").read_text()


def test_shipped_table_is_rebuilt_from_the_shipped_runs(rebuilt):
    assert (SHIPPED / "table.md").read_text() == rebuilt, (
        "results/paper/table.md differs from the report of the shipped runs: run "
        "python -m dqn_lessons report results/paper"
    )


def test_lesson_10s_shipped_tables_are_rebuilt_from_its_runs(tmp_path):
    shipped = ROOT / "results" / "beyond"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        results = load_results(shipped)
    assert results, "results/beyond holds no runs"
    write_report(results, tmp_path)
    rebuilt = (tmp_path / "table.md").read_text()
    assert (shipped / "table.md").read_text() == rebuilt, (
        "results/beyond/table.md differs from the report of its runs: run "
        "python -m dqn_lessons report results/beyond"
    )
    assert readme_table("beyond-table") == table_lines(rebuilt), (
        "README's lesson-11 table is not the one of results/beyond/table.md: copy it over"
    )


def test_the_follow_ups_shipped_table_is_rebuilt_from_its_runs(tmp_path):
    shipped = ROOT / "results" / "slow_per"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        results = load_results(shipped)
    assert set(results) == {"lunarlander_uniform_lr4", "lunarlander_per_lr4"}
    write_report(results, tmp_path)
    assert (shipped / "table.md").read_text() == (tmp_path / "table.md").read_text(), (
        "results/slow_per/table.md differs from the report of its runs: run "
        "python -m dqn_lessons report results/slow_per"
    )


def test_the_fresh_follow_ups_shipped_table_is_rebuilt_from_its_runs(tmp_path):
    from dqn_lessons.tasks import FOLLOW_UP_CONFIGS

    shipped = ROOT / "results" / "slow_per_fresh"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        results = load_results(shipped)
    assert set(results) == set(FOLLOW_UP_CONFIGS)
    for name, runs in results.items():  # the plan's seeds, none seen before
        assert sorted(run.seed for run in runs) == list(range(10, 20)), name
        # re-made at the clipping fix, from a clean tree (README: "Made twice")
        assert all(
            run.meta["git_clean"] and run.meta["git_commit"].startswith("f4ee10a") for run in runs
        )
    write_report(results, tmp_path)
    assert (shipped / "table.md").read_text() == (tmp_path / "table.md").read_text(), (
        "results/slow_per_fresh/table.md differs from the report of its runs: run "
        "python -m dqn_lessons report results/slow_per_fresh"
    )


def test_readme_shows_the_shipped_table(rebuilt):
    assert readme_table("results-table") == table_lines(rebuilt), (
        "README's results table is not the one of results/paper/table.md: copy it over"
    )


def test_collapsed_intervals_are_explained(tmp_path):
    import numpy as np

    from dqn_lessons.config import DQNConfig
    from dqn_lessons.experiments import Results, Run

    def run(name, seed, score):
        scores = np.full(5, score, dtype=np.int64)
        return Run(
            name, seed, DQNConfig(name=name), scores, np.zeros(5), np.zeros(5), 5, 1.0, 0, 0, True
        )

    results = Results(
        {
            "cl1": [run("cl1", s, 200 + s) for s in range(3)],
            "better": [run("better", s, 300 + s) for s in range(3)],
        }
    )
    table = write_report(results, tmp_path)
    assert f"1.00 [1.00, 1.00] {COLLAPSED}" in table
    assert "collapsed to a point" in table and "not certainty" in table


def test_every_verdict_family_heading_summarises_its_lines(rebuilt):
    """Each family in the Verdicts section (the fresh-seed check included) opens with a summary
    naming every variant under the outcome its own line gives."""
    section = rebuilt.split("## Verdicts", 1)[1]
    families = re.findall(r"^\*\*(?!Interim)(.+?)\*\*(.*)\n\n((?:- .*\n)+)", section, re.M)
    assert len(families) >= 7, [name for name, *_ in families]
    for name, summary, body in families:
        assert summary.startswith(" — "), f"{name!r} has no summary: {summary!r}"
        named = {}
        for part in summary[3:].split("; "):
            outcome, variants = part.split(": ")
            named.update(dict.fromkeys(variants.split(", "), outcome))
        for line in body.splitlines():
            variant, baseline = re.match(r"- (\S+) − (\S+) = ", line).groups()
            outcome = re.search(r"→ (better|worse|no better|cannot tell)", line).group(1)
            key = variant if variant in named else f"{variant} vs {baseline}"
            assert named.pop(key) == outcome, (name, line)
        assert not named, f"{name!r} summarises comparisons it does not list: {named}"


def test_verdicts_that_depend_on_the_seen_seeds_are_named(rebuilt):
    """The plan reports a Table 1 verdict that differs between all seeds and the fresh seeds
    alone as depending on the seen seeds: the report's line names exactly the lines marked
    DIFFERS."""
    section = rebuilt.split("**Table 1 on the fresh seeds alone", 1)[1]
    differs = re.findall(r"^- (\S+ − \S+) = .* — DIFFERS$", section, re.M)
    depends = re.search(r"^\*\*Depends on the seen seeds\*\* — (.*)$", section, re.M).group(1)
    if differs:
        assert re.findall(r"(\S+ − \S+) \(", depends) == differs
    else:
        assert depends.startswith("none")
