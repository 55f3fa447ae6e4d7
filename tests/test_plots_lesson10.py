"""Lesson 10's figures and helpers (dqn_lessons/plots/lesson10.py)."""

from __future__ import annotations

import re
from dataclasses import replace
from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from dqn_lessons import tasks
from dqn_lessons.config import zoo_config
from dqn_lessons.plots import lesson10
from dqn_lessons.stats import summarise
from dqn_lessons.tasks import TASKS
from dqn_lessons.verdicts import planned_verdicts, verdicts_of_rows


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


@pytest.fixture
def fast_random_scores(monkeypatch):
    """The random policy's score without its 100 episodes (the tests check the plumbing)."""
    monkeypatch.setattr(lesson10, "random_policy_score", lambda env_id: -300.0)
    monkeypatch.setattr(tasks, "random_policy_score", lambda env_id: -300.0)  # normalise's


class ConstantAgent:
    """Always the same action: a deterministic stand-in for a trained agent."""

    def __init__(self, action=0):
        self.action = action

    def act(self, state, epsilon):
        return self.action


# --------------------------------------------------------------------------- the tasks


def test_every_task_has_names_for_its_features_and_actions():
    from dqn_lessons.envs import make_env

    for task, spec in TASKS.items():
        env = make_env(spec.env_id)
        assert len(lesson10.TASK_FEATURES[task]) == env.observation_space.shape[0], task
        assert len(lesson10.TASK_ACTIONS[task]) == env.action_space.n, task
        assert lesson10.TASK_REWARDS[task]
        env.close()


def test_task_overview_is_a_table_of_the_three_tasks(fast_random_scores):
    table = lesson10.task_overview()
    lines = table.splitlines()
    assert lines[0].startswith("| task |") and len(lines) == 2 + len(TASKS)
    for spec in TASKS.values():
        assert spec.env_id in table
    assert "| 200 | -300.0 | -110 |" in table  # MountainCar: time limit, random, solved


def test_the_gallery_shows_one_frame_per_task():
    fig = lesson10.plot_task_gallery(seed=0, random_steps=3)
    assert isinstance(fig, Figure) and len(fig.axes) == len(TASKS)
    assert all(ax.images for ax in fig.axes)


# --------------------------------------------------------------------------- distances


def test_random_states_are_seeded_and_restart_after_an_episode():
    states = lesson10.random_states("MountainCar-v0", steps=250, seed=3)
    assert states.shape == (250, 2) and states.dtype == np.float32
    np.testing.assert_array_equal(states, lesson10.random_states("MountainCar-v0", 250, seed=3))
    assert not np.array_equal(states, lesson10.random_states("MountainCar-v0", 250, seed=4))
    assert states[200, 1] == 0.0  # step 200 is a fresh reset: MountainCar starts at rest
    assert -0.6 <= states[200, 0] <= -0.4


def test_random_states_refuses_a_bad_length():
    with pytest.raises(ValueError, match="steps"):
        lesson10.random_states("MountainCar-v0", steps=0)


def test_feature_shares_draw_one_bar_per_feature_and_the_equal_share():
    shares = {"mountaincar": np.array([0.99, 0.01]), "acrobot": np.full(6, 1 / 6)}
    fig = lesson10.plot_feature_shares(shares)
    left = fig.axes[0]
    assert [p.get_height() for p in left.patches] == pytest.approx([0.99, 0.01])
    assert left.lines[0].get_ydata()[0] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="shape"):
        lesson10.plot_feature_shares({"mountaincar": np.ones(3) / 3})
    with pytest.raises(ValueError, match="task"):
        lesson10.plot_feature_shares({"cartpole": np.ones(4) / 4})


def test_standardised_clusters_differ_from_raw_ones_on_mountaincar():
    states = lesson10.random_states("MountainCar-v0", steps=600, seed=0)
    fig = lesson10.plot_standardised_clusters(states, n_clusters=4)
    raw, standardised = fig.axes[:2]
    assert "raw" in raw.get_title() and "standardised" in standardised.get_title()
    assert raw.get_title() != standardised.get_title()  # the cluster sizes differ
    with pytest.raises(ValueError, match="n >= n_clusters"):
        lesson10.plot_standardised_clusters(states[:2], n_clusters=4)


def test_the_loss_figure_shows_hubers_gradient_bounded_by_one():
    fig = lesson10.plot_losses(limit=3.0)
    _, gradients = fig.axes
    squared, huber = (line.get_ydata() for line in gradients.lines[:2])
    assert np.abs(huber).max() == pytest.approx(1.0)
    assert np.abs(squared).max() == pytest.approx(6.0)  # d(δ²)/dδ = 2δ at |δ| = 3


# --------------------------------------------------------------------------- results


def rows_for(scores, baseline="a_uniform"):
    return summarise(scores, baseline=baseline, n_resamples=500, seed=0)


def test_memory_verdicts_print_the_one_rules_verdicts_with_their_support():
    rows = rows_for(
        {
            "a_uniform": [-100.0, -90.0, -95.0, -92.0, -98.0, -91.0, -94.0, -96.0],
            "a_per": [-80.0, -70.0, -75.0, -72.0, -78.0, -71.0, -74.0, -76.0],
            "a_quant": [-101.0, -85.0, -97.0, -90.0, -99.0, -88.0, -93.0, -95.0],
        }
    )
    verdicts = verdicts_of_rows(rows)
    higher, unclear = lesson10.memory_verdicts(rows)
    assert higher.startswith(verdicts.of("a_per", "a_uniform").sentence())
    assert "→ better" in higher and "IQM -74.2 against -94.2" in higher
    assert unclear.startswith(verdicts.of("a_quant", "a_uniform").sentence())
    assert "→ cannot tell" in unclear and "Holm over 2" in unclear


def test_memory_verdicts_without_two_runs_say_so():
    rows = rows_for({"a_uniform": [-100.0, -90.0], "a_per": [-80.0]})
    [line] = lesson10.memory_verdicts(rows)
    assert "too few runs, no verdict" in line


SCORES = {
    "mountaincar_uniform": np.array([-200.0, -190.0, -180.0]),
    "mountaincar_norm8": np.array([-150.0, -140.0, -145.0]),
    "mountaincar_per": np.array([-200.0, -185.0, -195.0]),
}


def test_task_view_prints_verdicts_and_draws_both_panels(fast_random_scores, capsys):
    fig = lesson10.task_view(SCORES, "mountaincar", ["per", "norm8", "uniform"], n_resamples=300)
    out = capsys.readouterr().out.splitlines()
    assert [line.split(" − ")[0] for line in out] == ["mountaincar_norm8", "mountaincar_per"]
    left, right = fig.axes
    assert [t.get_text() for t in left.get_xticklabels()] == ["uniform", "norm8", "per"]
    assert [t.get_text() for t in right.get_xticklabels()] == ["norm8", "per"]
    assert "MountainCar-v0: 3 runs per memory" in fig.get_suptitle()


def test_task_view_compares_with_uniform_even_when_it_is_not_chosen(fast_random_scores, capsys):
    fig = lesson10.task_view(SCORES, "mountaincar", ("norm8",), n_resamples=300, source="smoke")
    assert capsys.readouterr().out.startswith("mountaincar_norm8 − mountaincar_uniform")
    assert [t.get_text() for t in fig.axes[0].get_xticklabels()] == ["norm8"]
    assert fig.get_suptitle().endswith("— smoke")


def test_task_view_with_uniform_alone_says_what_to_choose(fast_random_scores, capsys):
    fig = lesson10.task_view(SCORES, "mountaincar", ["uniform"], n_resamples=300)
    assert capsys.readouterr().out == ""
    assert "choose a memory other than uniform" in fig.axes[1].texts[0].get_text()


@pytest.mark.parametrize(
    ("task", "memories", "says"),
    [
        ("cartpole", ["per"], "task must be one of"),
        ("mountaincar", [], "at least one"),
        ("mountaincar", ["norm9"], "at least one"),
        ("mountaincar", ["rec4"], "no runs of"),
        ("acrobot", ["per"], "no runs of"),
    ],
)
def test_task_view_refuses_what_it_cannot_draw(task, memories, says):
    with pytest.raises(ValueError, match=says):
        lesson10.task_view(SCORES, task, memories)


# --------------------------------------------------------------------------- playing


@pytest.mark.parametrize("env_id", [spec.env_id for spec in TASKS.values()])
def test_short_run_config_keeps_the_zoos_settings_and_exploration_fraction(env_id):
    zoo = zoo_config(env_id)
    short = lesson10.short_run_config(env_id, 20_000, seed=3)
    assert short.max_steps == 20_000 and short.seed == 3
    fraction = (zoo.learning_starts + zoo.epsilon_decay_steps) / zoo.max_steps
    assert (short.learning_starts + short.epsilon_decay_steps) / 20_000 == pytest.approx(fraction)
    same = ("memory_size", "batch_size", "gamma", "learning_rate", "hidden_sizes", "loss")
    assert all(getattr(short, f) == getattr(zoo, f) for f in same)
    full = lesson10.short_run_config(env_id, zoo.max_steps)
    assert replace(full, name=zoo.name) == zoo  # the whole budget: the Zoo's config itself


def test_short_run_config_learns_from_one_batch_at_least():
    tiny = lesson10.short_run_config("MountainCar-v0", 500)
    assert tiny.learning_starts == tiny.batch_size == 128 and tiny.epsilon_decay_steps >= 1
    with pytest.raises(ValueError, match="steps"):
        lesson10.short_run_config("MountainCar-v0", 0)


def test_play_episode_repeats_a_greedy_episode_and_spreads_its_frames():
    agent = ConstantAgent(action=0)  # MountainCar: always push left, never reaches the flag
    frames, episode_return, length = lesson10.play_episode(
        agent, "MountainCar-v0", seed=1, max_frames=9, shrink=4
    )
    assert length == 200 and episode_return == -200.0
    assert 2 <= len(frames) <= 9
    assert frames[0].shape == (100, 150, 3) and frames[0].dtype == np.uint8
    np.testing.assert_array_equal(
        lesson10.episode_returns(agent, "MountainCar-v0", seeds=[1, 2]), [-200.0, -200.0]
    )
    with pytest.raises(ValueError, match="seeds"):
        lesson10.episode_returns(agent, "MountainCar-v0", seeds=[])
    with pytest.raises(ValueError, match="epsilon"):
        lesson10.episode_returns(agent, "MountainCar-v0", seeds=[1], epsilon=1.5)


def test_an_epsilon_greedy_episode_is_the_same_episode_in_both_passes():
    """play_episode replays the agent's generator: the frames belong to the measured episode."""
    from dqn_lessons.agent import DQNAgent

    config = lesson10.short_run_config("Acrobot-v1", 1000)
    agent = DQNAgent(6, 3, config, np.random.default_rng(0))
    start = agent.rng.bit_generator.state
    frames, episode_return, length = lesson10.play_episode(
        agent, "Acrobot-v1", seed=5, max_frames=600, shrink=5, epsilon=0.5
    )
    assert len(frames) == length + 1  # every step rendered, and the reset
    agent.rng.bit_generator.state = start
    [again] = lesson10.episode_returns(agent, "Acrobot-v1", seeds=[5], epsilon=0.5)
    assert again == episode_return


def test_frame_strip_picks_first_and_last():
    frames = [np.full((4, 6, 3), k, dtype=np.uint8) for k in range(10)]
    fig = lesson10.plot_frame_strip(frames, "a title", n=4)
    shown = [int(ax.images[0].get_array()[0, 0, 0]) for ax in fig.axes]
    assert shown[0] == 0 and shown[-1] == 9 and len(shown) == 4
    assert fig.get_suptitle() == "a title"
    with pytest.raises(ValueError, match="frames"):
        lesson10.plot_frame_strip([], "empty")


def test_training_returns_draw_each_task(fast_random_scores):
    results = {
        "acrobot": SimpleNamespace(scores=np.array([-500.0, -400.0, -300.0]), steps=1300),
        "mountaincar": SimpleNamespace(scores=np.array([-200.0]), steps=200),
    }
    fig = lesson10.plot_training_returns(results, window=2)
    assert [ax.get_title() for ax in fig.axes] == [
        "Acrobot-v1: 1,300 steps",
        "MountainCar-v0: 200 steps",
    ]
    with pytest.raises(ValueError, match="at least one"):
        lesson10.plot_training_returns({})


def _run(seed, score, episodes=120, loss=1.0):
    returns = [score] * episodes
    return SimpleNamespace(seed=seed, score=score, scores=returns, losses=[loss] * episodes)


def test_runs_below_random_are_listed_worst_first_across_tasks(fast_random_scores):
    # normalised on each task's own scale: Acrobot's (-300 random, -100 solved) unit is 200,
    # LunarLander's (-300, 200) is 500, so -500 on Acrobot (-1.0) is worse than -700 there (-0.8)
    runs = {
        "acrobot_uniform": [_run(0, -500.0), _run(1, -90.0)],
        "lunarlander_per_lr4": [_run(0, -700.0), _run(1, -299.0), _run(2, -300.0)],
    }
    found = lesson10.runs_below_random(runs)
    assert [(name, run.seed) for name, run in found] == [
        ("acrobot_uniform", 0),
        ("lunarlander_per_lr4", 0),
    ]  # -299 is above the random -300, and a tie (-300) is not below it
    assert lesson10.runs_below_random({"acrobot_uniform": [_run(0, -90.0)]}) == []


def test_runs_below_random_refuses_a_name_without_a_task():
    with pytest.raises(ValueError, match="name must start with a task"):
        lesson10.runs_below_random({"cl1": [_run(0, 10.0)]})


def test_describe_collapse_reads_the_best_window_and_the_loss_rise(fast_random_scores):
    run = SimpleNamespace(
        seed=5,
        score=-600.0,
        scores=[-200.0] * 100 + [50.0] * 100 + [-600.0] * 100,
        losses=[float("nan")] * 10 + [2.0] * 200 + [80.0] * 90,
    )
    line = lesson10.describe_collapse("lunarlander_norm4", run)
    assert line.startswith("lunarlander_norm4 seed 5: score -600.0 (random policy -300.0); 300")
    assert "best 100-episode mean 50.0 (episodes 101–200)" in line
    assert "TD loss peaks at 40× its mean over the first 100 learning episodes" in line
    short = SimpleNamespace(seed=0, score=-400.0, scores=[-400.0] * 30, losses=[1.0] * 30)
    line = lesson10.describe_collapse("lunarlander_norm4", short)
    assert "best" not in line and "TD loss" not in line  # too few episodes to say either


def test_collapsed_runs_are_drawn_against_the_uniform_runs(fast_random_scores):
    runs = {
        "lunarlander_uniform": [_run(0, 100.0), _run(1, 120.0)],
        "lunarlander_norm4": [_run(5, -600.0, episodes=300, loss=20.0)],
        "acrobot_rec8": [_run(2, -400.0)],
    }
    picked = lesson10.runs_below_random(runs)
    figure = lesson10.plot_collapsed_runs(runs, picked)
    assert isinstance(figure, Figure)
    axes = figure.axes
    assert len(axes) == 4  # two tasks: returns above, losses below
    titles = {ax.get_title() for ax in axes if ax.get_title()}
    assert any("LunarLander-v3" in t for t in titles) and any("Acrobot-v1" in t for t in titles)
    lunar = next(ax for ax in axes if "LunarLander" in ax.get_title())
    labels = [line.get_label() for line in lunar.get_lines()]
    assert "lunarlander_norm4 seed 5 (-600)" in labels
    assert "lunarlander_uniform (every seed)" in labels
    assert axes[2].get_yscale() == "log" or axes[3].get_yscale() == "log"
    with pytest.raises(ValueError, match="picked must hold"):
        lesson10.plot_collapsed_runs(runs, [])


def test_score_strip_draws_each_row_and_its_difference(fast_random_scores):
    rows = summarise(
        {"lunarlander_uniform": [100.0, 110.0, 90.0], "lunarlander_per_lr4": [50.0, 60.0, 40.0]},
        baseline="lunarlander_uniform",
        n_resamples=200,
    )
    figure = lesson10.plot_score_strip(
        rows, "lunarlander", "follow-up", labels={"lunarlander_per_lr4": "PER, lr ÷ 4"}
    )
    left, right = figure.axes
    assert [t.get_text() for t in left.get_xticklabels()] == ["lunarlander_uniform", "PER, lr ÷ 4"]
    assert "mean − lunarlander_uniform" in right.get_ylabel()
    assert len(right.containers) == 1  # one difference: the baseline has none
    with pytest.raises(ValueError, match="rows must hold"):
        lesson10.plot_score_strip([], "lunarlander", "x")
    with pytest.raises(ValueError, match="task must be one of"):
        lesson10.plot_score_strip(rows, "cartpole", "x")


def spread(centre: float) -> list[float]:
    return [centre + d for d in (-6.0, -3.0, -1.0, 0.0, 1.0, 2.0, 3.0, 5.0)]


def follow_up_verdicts(per_lr4: float):
    """The follow-up's four configs, prioritized replay at the smaller rate centred on per_lr4."""
    return planned_verdicts(
        {
            "lunarlander_uniform": spread(100.0),
            "lunarlander_per": spread(-450.0),
            "lunarlander_uniform_lr4": spread(101.0),
            "lunarlander_per_lr4": spread(per_lr4),
        },
        n_resamples=500,
    )


@pytest.mark.parametrize(
    "per_lr4, says",
    [
        (100.0, "the loss is consistent with a step too large"),  # rescued, like uniform
        (160.0, "prioritized replay scores higher: "),
        (-150.0, "does not close the gap"),  # helped, still worse
        (-455.0, "does not explain prioritized replay's loss"),
    ],
)
def test_step_size_reading_follows_the_four_verdicts(per_lr4, says):
    scores = {
        "lunarlander_uniform": spread(100.0),
        "lunarlander_per": spread(-450.0),
        "lunarlander_uniform_lr4": spread(101.0),
        "lunarlander_per_lr4": spread(per_lr4),
    }
    verdicts = planned_verdicts(scores, n_resamples=500)
    assert len(verdicts.families["LunarLander's learning-rate follow-up"]) == 4
    text = lesson10.step_size_reading(verdicts)
    assert says in text
    if says.startswith("the loss is consistent"):  # each memory at its own step: alike
        assert "the seeds cannot tell them apart: " in text
        assert "not that the step is its only cause" in text
    assert "(the control)" in text and "changed the uniform memory's mean" in text


def test_step_size_reading_needs_all_four_comparisons():
    scores = {
        n: [1.0, 2.0] for n in ("lunarlander_uniform", "lunarlander_per", "lunarlander_uniform_lr4")
    }
    with pytest.raises(ValueError, match="missing"):
        lesson10.step_size_reading(planned_verdicts(scores, n_resamples=200))


@pytest.mark.parametrize(
    "fresh_per_lr4, says",
    [
        (100.0, "The gain is **seen again**"),
        (-449.0, "The fresh seeds **do not confirm** the gain, so it rests on the seen seeds"),
        (-600.0, "the smaller rate **lowered** its score: the gain rests on the seen seeds"),
    ],
)
def test_the_fresh_seeds_reading_replaces_the_promise_of_a_test(fresh_per_lr4, says):
    from dqn_lessons.readings import fresh_follow_up_reading, fresh_source

    seen, fresh = follow_up_verdicts(100.0), follow_up_verdicts(fresh_per_lr4)
    before = lesson10.step_size_reading(seen)
    assert "Fresh seeds (`--first-seed 10`) would test it." in before
    source = fresh_source("seeds 10–19")
    text = lesson10.step_size_reading(seen, fresh=fresh, fresh_source=source)
    assert "would test it" not in text
    assert text.startswith(before.replace(" Fresh seeds (`--first-seed 10`) would test it.", ""))
    sentence = fresh_follow_up_reading(fresh, source, seen)
    assert text.endswith(" " + sentence) and says in sentence
    assert sentence.startswith("On fresh seeds 10–19, run for this test with all four configs")
    rescue = fresh.of("lunarlander_per_lr4", "lunarlander_per")
    assert f"Zoo's: {rescue.difference:+.1f} [" in sentence
    assert (
        f"p = {rescue.p_adjusted:.3f}), {rescue.outcome}. " in sentence or rescue.p_adjusted < 1e-3
    )
    with pytest.raises(ValueError, match="together"):
        lesson10.step_size_reading(seen, fresh=fresh)
    with pytest.raises(ValueError, match="fresh must hold"):
        fresh_follow_up_reading(planned_verdicts({"lunarlander_per": [1.0, 2.0]}), source, seen)


@pytest.mark.parametrize(
    "fresh_per_lr4, says",
    [
        (100.0, "the smaller rate **raised** its score, which the seen seeds had not shown"),
        (-449.0, "The fresh seeds **cannot tell** the two rates apart (these detect only"),
        (-600.0, "There the smaller rate **lowered** its score."),
    ],
)
def test_the_fresh_seeds_reading_speaks_of_a_gain_only_where_the_seen_seeds_found_one(
    fresh_per_lr4, says
):
    from dqn_lessons.readings import fresh_follow_up_reading, fresh_source

    seen = follow_up_verdicts(-449.0)  # the seen seeds cannot tell the two rates apart
    assert seen.of("lunarlander_per_lr4", "lunarlander_per").outcome == "cannot tell"
    source = fresh_source("seeds 10–19")
    sentence = fresh_follow_up_reading(follow_up_verdicts(fresh_per_lr4), source, seen)
    assert says in sentence and not re.search(r"\bgain\b", sentence)
    text = lesson10.step_size_reading(
        seen, fresh=follow_up_verdicts(fresh_per_lr4), fresh_source=source
    )
    assert text.endswith(" " + sentence)
    with pytest.raises(ValueError, match="seen must hold"):
        fresh_follow_up_reading(
            follow_up_verdicts(100.0), source, planned_verdicts({"lunarlander_per": [1.0, 2.0]})
        )
