"""Tests of dqn_lessons.plots.exploration: the traces reproduce the exploration classes."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from dqn_lessons.exploration import EpsilonGreedy, ModifiedEpsilonGreedy
from dqn_lessons.plots.exploration import (
    DEMO_EPISODE_LENGTHS,
    epsilon_schedule,
    modified_epsilon_view,
    plot_epsilon_schedule,
)

# Base ε already at its floor, so every change comes from the rise.
FLAT = dict(start=0.01, minimum=0.01, maximum=0.2, decay=0.0)


def test_trace_equals_calling_the_class_by_hand():
    lengths = [30, 80, 10, 120, 60]
    params = dict(start=1.0, minimum=0.05, maximum=0.3, decay=0.02, increment=0.01)
    trace = epsilon_schedule(lengths, **params, mode="linear")
    schedule = ModifiedEpsilonGreedy(**params, mode="linear")
    expected = []
    for length in lengths:
        expected += [schedule.step(t) for t in range(length)]
        schedule.end_episode(length)
    np.testing.assert_array_equal(trace.epsilons, expected)
    assert trace.epsilons.size == sum(lengths)
    assert trace.episode_starts.tolist() == [0, 30, 110, 120, 240]


def test_plain_schedule_trace_is_epsilon_greedy():
    trace = epsilon_schedule([50, 50], start=1.0, minimum=0.5, decay=0.01, modified=False)
    schedule = EpsilonGreedy(start=1.0, minimum=0.5, decay=0.01)
    np.testing.assert_array_equal(trace.epsilons, [schedule.step(0) for _ in range(100)])
    assert np.isnan(trace.averages).all() and (trace.crossings == -1).all()


def test_linear_rise_has_slope_increment_and_caps_at_maximum():
    trace = epsilon_schedule([20, 100], **FLAT, increment=0.01, mode="linear")
    second = trace.epsilons[trace.episode == 1]
    t0 = 21  # first step with t > average (20)
    assert np.all(second[:t0] == pytest.approx(0.01))
    rise = np.diff(second[t0 - 1 :])
    rising = second[t0:] < 0.2 - 1e-12
    np.testing.assert_allclose(rise[rising], 0.01)
    assert second.max() == pytest.approx(0.2) and (second <= 0.2 + 1e-12).all()
    assert trace.crossings[1] == 20 + t0


def test_geometric_rise_has_ratio_one_plus_increment():
    trace = epsilon_schedule([10, 60], **FLAT, increment=0.1, mode="geometric")
    second = trace.epsilons[trace.episode == 1]
    ratios = second[12:] / second[11:-1]
    below_cap = second[12:] < 0.2 - 1e-12
    np.testing.assert_allclose(ratios[below_cap], 1.1)
    assert second[-1] == pytest.approx(0.2)


def test_epsilon_resets_to_base_at_episode_end():
    trace = epsilon_schedule([10, 60, 5], **FLAT, increment=0.05, mode="linear")
    first_of_third = trace.epsilons[trace.episode_starts[2]]
    assert trace.epsilons[trace.episode_starts[2] - 1] == pytest.approx(0.2)
    assert first_of_third == pytest.approx(0.01)
    np.testing.assert_allclose(trace.base, 0.01)


def test_averages_are_the_running_mean_and_prior_scores_seed_it():
    trace = epsilon_schedule([4, 8, 6], **FLAT, prior_scores=[2.0])
    np.testing.assert_allclose(trace.averages, [2.0, 3.0, 14 / 3])


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        (dict(minimum=1.5), "minimum"),
        (dict(maximum=-0.1), "maximum"),
        (dict(decay=1.0), "decay"),
        (dict(increment=-1.0), "increment"),
        (dict(mode="cubic"), "mode"),
        (dict(minimum=0.2, maximum=0.1), "maximum"),
    ],
)
def test_bad_parameters_are_refused_by_the_class(kwargs, name):
    with pytest.raises(ValueError, match=name):
        modified_epsilon_view(**kwargs)


@pytest.mark.parametrize("lengths", [[], [3, 0], [[1, 2]], [1.5], "abc"])
def test_bad_episode_lengths(lengths):
    with pytest.raises(ValueError, match="episode_lengths"):
        epsilon_schedule(lengths)


def test_view_is_labelled():
    # how long a redraw takes: benchmarks/bench_views.py
    fig = modified_epsilon_view(0.001, 0.1, 0.001, 0.1, "geometric")
    assert isinstance(fig, Figure)
    for ax in fig.axes:
        assert ax.get_xlabel() or ax is fig.axes[0]  # shared x: the label is on the bottom
        assert ax.get_ylabel() and ax.get_title()
    assert fig.axes[1].get_xlabel().startswith("learning step")
    plt.close(fig)


def test_plot_marks_the_crossings():
    fig = plot_epsilon_schedule(DEMO_EPISODE_LENGTHS[:10])
    labels = [line.get_label() for line in fig.axes[1].get_lines()]
    assert "episode passes its average" in labels
    plt.close(fig)


def test_code_rule_trace_equals_calling_the_class_by_hand():
    lengths = [30, 50, 20, 60]
    kwargs = dict(
        start=0.02, minimum=0.001, maximum=0.1, decay=0.01, increment=0.1, mode="geometric"
    )
    trace = epsilon_schedule(lengths, rule="code", prior_scores=[10, 12], **kwargs)
    schedule = ModifiedEpsilonGreedy(rule="code", **kwargs)
    for score in (10, 12):
        schedule.end_episode(score)
    by_hand = []
    for length in lengths:
        by_hand.extend(schedule.step(t) for t in range(length))
        schedule.end_episode(length)
    np.testing.assert_array_equal(trace.epsilons, by_hand)


def test_code_rule_crossings_are_the_first_rising_steps():
    # Base 0.005 <= 0.001 + 0.01: scored from the first episode on, and never decaying.
    lengths = [10, 30, 4, 40]
    trace = epsilon_schedule(
        lengths,
        start=0.005,
        minimum=0.001,
        maximum=0.5,
        decay=0.0,
        increment=0.1,
        mode="geometric",
        rule="code",
    )
    for e, start in enumerate(trace.episode_starts.tolist()):
        eps = trace.epsilons[start : start + lengths[e]]
        previous = np.concatenate([[0.005 if e == 0 else 0.001], eps[:-1]])
        rising = np.flatnonzero(eps > previous + 1e-15)
        expected = start + rising[0] if rising.size else -1
        assert trace.crossings[e] == expected, (e, trace.crossings, rising)


def test_view_draws_the_code_rule():
    fig = modified_epsilon_view(increment=0.1, mode="geometric", rule="code")
    assert "code rule" in fig.axes[1].get_title()
    plt.close(fig)
