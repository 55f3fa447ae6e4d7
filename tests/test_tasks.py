"""Lesson 10's study: names, the normalised scale, per-task summaries and the report."""

import numpy as np
import pytest

from dqn_lessons.config import BEYOND_CARTPOLE_CONFIGS, BEYOND_MEMORIES
from dqn_lessons.tasks import (
    TASKS,
    normalise,
    random_policy_score,
    split_name,
    summarise_tasks,
    write_tasks_report,
)


def test_every_lesson_10_config_splits_into_a_task_and_a_memory():
    for name, config in BEYOND_CARTPOLE_CONFIGS.items():
        task, memory = split_name(name)
        assert TASKS[task].env_id == config.env_id and memory in BEYOND_MEMORIES
    for bad in ("cl1", "acrobot_norm16", "pong_uniform", "acrobot"):
        with pytest.raises(ValueError, match="name"):
            split_name(bad)


def test_random_policy_scores_are_seeded_and_plausible():
    assert random_policy_score("MountainCar-v0", episodes=5) == -200.0  # never reaches the flag
    acrobot = random_policy_score("Acrobot-v1", episodes=5)
    assert -500.0 <= acrobot < -300.0
    lander = random_policy_score("LunarLander-v3", episodes=20)
    assert lander == random_policy_score("LunarLander-v3", episodes=20)  # seeded
    assert -400.0 < lander < 0.0
    with pytest.raises(ValueError, match="episodes"):
        random_policy_score("Acrobot-v1", episodes=0)


def test_normalised_scale_is_zero_at_random_and_one_at_solved():
    zero = random_policy_score("LunarLander-v3")
    np.testing.assert_allclose(normalise([zero, 200.0], "lunarlander"), [0.0, 1.0])
    with pytest.raises(ValueError, match="task"):
        normalise(1.0, "pong")


def fake_scores(rng):
    scores = {}
    for task, spec in TASKS.items():
        for k, memory in enumerate(("uniform", "norm8", "norm8_std")):
            scores[f"{task}_{memory}"] = spec.solved - 50.0 + 10.0 * k + rng.normal(0, 5, size=6)
    return scores


def test_summaries_are_per_task_against_that_tasks_uniform_memory():
    tables = summarise_tasks(fake_scores(np.random.default_rng(0)), n_resamples=500)
    assert list(tables) == list(TASKS)
    for task, rows in tables.items():
        assert [r.config for r in rows] == [
            f"{task}_{m}" for m in ("uniform", "norm8", "norm8_std")
        ]
        assert all(r.baseline == f"{task}_uniform" for r in rows)
        gain = rows[2]
        assert gain.difference == pytest.approx(rows[2].mean - rows[0].mean)
        assert gain.difference_ci[0] > 0  # +20 against noise of 5: the seeds support it
    normalised = summarise_tasks(
        fake_scores(np.random.default_rng(0)), normalised=True, n_resamples=500
    )
    lander = normalised["lunarlander"][0]
    assert lander.mean == pytest.approx(
        float(normalise(tables["lunarlander"][0].mean, "lunarlander"))
    )
    with pytest.raises(ValueError, match="name"):
        summarise_tasks({"cl1": np.ones(3)})


def test_the_report_writes_a_table_per_task_and_the_summary_figure(tmp_path):
    from dqn_lessons.experiments import Results, Run
    from dqn_lessons.report import write_report

    rng = np.random.default_rng(1)
    results = Results()
    for name, values in fake_scores(rng).items():
        config = BEYOND_CARTPOLE_CONFIGS[name]
        results[name] = [
            Run(
                name,
                seed,
                config,
                np.array([v]),
                np.array([0.1]),
                np.array([1.0]),
                1000,
                1.0,
                0,
                0,
                True,
            )
            for seed, v in enumerate(values)
        ]
    text = write_report(results, tmp_path)  # dispatches on the runs' tasks
    for spec in TASKS.values():
        assert f"## {spec.env_id}" in text
    assert "P(better than acrobot_uniform)" in text
    assert (tmp_path / "summary.png").stat().st_size > 10_000
    assert (tmp_path / "table.md").read_text() == text
    assert write_tasks_report(results, tmp_path / "again") == text


def test_the_follow_up_report_compares_with_uniform_at_the_same_rate(tmp_path):
    from dqn_lessons.config import SLOW_PER_CONFIGS
    from dqn_lessons.experiments import Results, Run
    from dqn_lessons.report import write_report
    from dqn_lessons.tasks import write_follow_up_report

    def runs(name, values):
        config = SLOW_PER_CONFIGS[name]
        return [
            Run(name, seed, config, np.array([v]), np.array([0.1]), np.array([1.0]), 1000, 1.0,
                0, 0, True)
            for seed, v in enumerate(values)
        ]  # fmt: skip

    results = Results()
    results["lunarlander_uniform_lr4"] = runs("lunarlander_uniform_lr4", [80.0, 90.0, 100.0])
    results["lunarlander_per_lr4"] = runs("lunarlander_per_lr4", [10.0, 20.0, 30.0])
    text = write_report(results, tmp_path)  # dispatches on the follow-up's names
    assert "the Zoo's divided by 4" in text and "0.0001575" in text
    assert "## LunarLander-v3" in text
    assert "| lunarlander_per_lr4 | 3 | 20.0" in text
    assert "mean − lunarlander_uniform_lr4" in text
    assert (tmp_path / "table.md").read_text() == text
    with pytest.raises(ValueError, match="only configs of"):
        write_follow_up_report({"lunarlander_quant": []}, tmp_path)
    with pytest.raises(ValueError, match="runs of one of"):
        write_follow_up_report({"lunarlander_per": []}, tmp_path)


def test_the_fresh_follow_up_report_sets_all_four_against_the_zoo_rate_with_verdicts(tmp_path):
    from dqn_lessons.config import BEYOND_CARTPOLE_CONFIGS, SLOW_PER_CONFIGS
    from dqn_lessons.experiments import Results, Run
    from dqn_lessons.report import write_report
    from dqn_lessons.verdicts import FOLLOW_UP_FAMILY, planned_verdicts, seed_scores_of

    configs = {**BEYOND_CARTPOLE_CONFIGS, **SLOW_PER_CONFIGS}

    def runs(name, values):
        return [
            Run(name, seed, configs[name], np.array([v]), np.array([0.1]), np.array([1.0]),
                1000, 1.0, 0, 0, True)
            for seed, v in enumerate(values, start=10)
        ]  # fmt: skip

    results = Results()
    values = {
        "lunarlander_uniform": [100.0, 110.0, 90.0, 105.0, 95.0],
        "lunarlander_per": [-300.0, -250.0, -280.0, -260.0, -240.0],
        "lunarlander_uniform_lr4": [60.0, 70.0, 80.0, 65.0, 75.0],
        "lunarlander_per_lr4": [130.0, 140.0, 120.0, 135.0, 125.0],
    }
    for name, scores in values.items():
        results[name] = runs(name, scores)
    text = write_report(results, tmp_path)  # dispatches on the four names
    assert text.startswith("# Lesson 11's follow-up on seeds 10–14: 20 runs")
    assert "mean − lunarlander_uniform [95 % CI]" in text
    table = [line for line in text.splitlines() if line.startswith("| lunarlander")]
    assert [line.split(" | ")[0] for line in table] == [f"| {name}" for name in values]
    decided = planned_verdicts(seed_scores_of(results), families=[FOLLOW_UP_FAMILY])
    sentences = [v.sentence() for v in decided.families[FOLLOW_UP_FAMILY.name]]
    assert len(sentences) == 4
    for sentence in sentences:  # every verdict printed is the one function's
        assert f"- {sentence}" in text
    assert "lunarlander_per_lr4 − lunarlander_per = +396.0" in text
    assert (tmp_path / "table.md").read_text() == text
