import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from dqn_lessons.exploration import EpsilonGreedy, ModifiedEpsilonGreedy


def test_epsilon_greedy_returns_then_decays_to_floor():
    eps = EpsilonGreedy(start=1.0, minimum=0.001, decay=0.001)
    first = eps.step(0)
    assert first == 1.0
    assert eps.epsilon == pytest.approx(0.999)
    for t in range(20_000):
        eps.step(t)
    assert eps.epsilon == 0.001


def test_epsilon_greedy_matches_closed_form():
    eps = EpsilonGreedy(start=1.0, minimum=0.0, decay=0.01)
    values = [eps.step(t) for t in range(50)]
    assert values == pytest.approx([0.99**t for t in range(50)])


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"start": 1.5}, "start"),
        ({"minimum": -0.1}, "minimum"),
        ({"decay": 1.0}, "decay"),
        ({"decay": math.nan}, "decay"),
        ({"start": 0.1, "minimum": 0.5}, "minimum"),
    ],
)
def test_epsilon_greedy_bad_input(kwargs, name):
    with pytest.raises(ValueError, match=name):
        EpsilonGreedy(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"maximum": 0.0001, "minimum": 0.001}, "maximum"),
        ({"mode": "exponential"}, "mode"),
        ({"increment": -1.0}, "increment"),
    ],
)
def test_modified_bad_input(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ModifiedEpsilonGreedy(**kwargs)


def test_modified_follows_base_below_the_average():
    plain = EpsilonGreedy(start=1.0, minimum=0.001, decay=0.01)
    modified = ModifiedEpsilonGreedy(start=1.0, minimum=0.001, maximum=0.1, decay=0.01)
    modified.end_episode(1_000)  # a high average: every step stays below it
    for t in range(500):
        assert modified.step(t) == pytest.approx(plain.step(t))


def test_modified_no_rise_before_first_episode():
    eps = ModifiedEpsilonGreedy(start=0.001, minimum=0.001, maximum=0.1, increment=0.01)
    assert all(eps.step(t) == 0.001 for t in range(100))


def test_modified_linear_rise_is_capped_and_reset():
    eps = ModifiedEpsilonGreedy(
        start=0.001, minimum=0.001, maximum=0.1, decay=0.001, increment=0.001, mode="linear"
    )
    eps.end_episode(10)
    values = [eps.step(t) for t in range(1, 400)]
    assert values[:10] == [0.001] * 10  # steps 1..10 are not above the average 10
    assert values[10] == pytest.approx(0.002)
    rises = [b - a for a, b in zip(values[10:60], values[11:61], strict=True)]
    assert rises == pytest.approx([0.001] * 50)
    assert max(values) == 0.1 and values[-1] == 0.1
    eps.end_episode(400)
    assert eps.epsilon == 0.001


def test_modified_geometric_rise_as_the_papers_code():
    eps = ModifiedEpsilonGreedy(
        start=0.001, minimum=0.001, maximum=0.1, decay=0.001, increment=0.1, mode="geometric"
    )
    eps.end_episode(5)
    values = [eps.step(t) for t in range(1, 100)]
    assert values[5] == pytest.approx(0.001 * 1.1)
    assert values[6] == pytest.approx(0.001 * 1.1**2)
    assert max(values) == pytest.approx(0.1)


def test_modified_stays_at_base_while_base_above_maximum():
    eps = ModifiedEpsilonGreedy(start=1.0, minimum=0.001, maximum=0.1, decay=0.001)
    eps.end_episode(1)
    base = EpsilonGreedy(start=1.0, minimum=0.001, decay=0.001)
    for t in range(2, 100):
        assert eps.step(t) == pytest.approx(base.step(t))


def test_modified_rejects_non_finite_score():
    with pytest.raises(ValueError, match="score"):
        ModifiedEpsilonGreedy().end_episode(math.inf)


@given(
    minimum=st.floats(0.0, 0.5),
    spread=st.floats(0.0, 0.5),
    increment=st.floats(0.0, 0.5),
    mode=st.sampled_from(["linear", "geometric"]),
    scores=st.lists(st.integers(1, 50), min_size=1, max_size=5),
)
def test_modified_epsilon_always_within_bounds(minimum, spread, increment, mode, scores):
    maximum = minimum + spread
    eps = ModifiedEpsilonGreedy(
        start=1.0, minimum=minimum, maximum=maximum, decay=0.05, increment=increment, mode=mode
    )
    for score in scores:
        for t in range(score):
            value = eps.step(t)
            assert minimum <= value <= 1.0
            assert value <= max(eps.base_epsilon / 0.95 + 1e-12, maximum)
        eps.end_episode(score)


# -- the paper's code rule (kaoulis/clusteredDQN, ModEorQuantsAgent.py) ---------------------


def code_rule(**kwargs):
    settings = dict(
        start=0.02,
        minimum=0.001,
        maximum=0.1,
        decay=0.5,
        increment=0.1,
        mode="geometric",
        rule="code",
    )
    return ModifiedEpsilonGreedy(**{**settings, **kwargs})


def test_code_rule_hand_worked_sequence():
    eps = code_rule()
    # Episode 1 begins with base 0.02 > 0.001 + 0.01: not scored, the plain decay.
    assert not eps.scoring
    assert [eps.step(0), eps.step(1)] == [0.02, 0.01]
    eps.end_episode(2)  # base is now 0.005 <= 0.011: the next episode is scored
    assert eps.scoring and eps.epsilon == 0.005
    # Episode 2, the first scored one: i > (0 + i) / (1 + 1) from the first step; x1.1 per step,
    # and the base no longer decays.
    got = [eps.step(t) for t in range(3)]
    np.testing.assert_allclose(got, [0.0055, 0.00605, 0.006655])
    assert eps.base_epsilon == 0.005
    eps.end_episode(3)  # back to the minimum, and the minimum is the new base
    assert eps.epsilon == eps.base_epsilon == 0.001
    # Episode 3: i=1: 1 > (3 + 1) / 3? no.  i=2: 2 > 5/3, yes.  i=3: 3 > 6/3, yes.
    np.testing.assert_allclose([eps.step(t) for t in range(3)], [0.001, 0.0011, 0.00121])
    assert eps.average_score == 3.0  # the scored episodes only


def test_code_rule_averages_only_the_scored_episodes():
    # The example: 50 random episodes of 22 steps, then 10 of 300. The text rule
    # averages all 60 (68.3); the code's average is over the scored ten only (300).
    text = ModifiedEpsilonGreedy(start=1.0, minimum=0.001, decay=0.0)
    code = code_rule(start=1.0, decay=0.0)
    for score in [22] * 50:
        text.end_episode(score)
        code.end_episode(score)
    code._base = 0.005  # as if the base had decayed by now (decay is 0 here to keep it simple)
    code.end_episode(22)  # one more unscored episode; the next one is scored
    for score in [300] * 10:
        text.end_episode(score)
        code.end_episode(score)
    assert round(text.average_score, 1) == round((22 * 50 + 3000) / 60, 1)
    assert code.average_score == 300.0


def test_code_rule_no_rise_before_scoring_even_past_the_average():
    eps = code_rule(start=0.5, decay=0.001)
    plain = EpsilonGreedy(start=0.5, minimum=0.001, decay=0.001)
    for _ in range(5):
        got = [eps.step(t) for t in range(100)]
        assert got == [plain.step(t) for t in range(100)]
        eps.end_episode(100)
        plain.end_episode(100)
    assert not eps.scoring


def test_code_rule_may_overshoot_the_maximum_by_one_step():
    eps = code_rule(start=0.01, decay=0.0, maximum=0.02)
    trace = [eps.step(t) for t in range(20)]
    assert max(trace) > 0.02  # 0.0195 x 1.1
    over = [e for e in trace if e >= 0.02]
    assert len(set(over)) == 1  # it stops rising once at or above the maximum
    text = ModifiedEpsilonGreedy(
        start=0.01, minimum=0.001, maximum=0.02, decay=0.0, increment=0.1, mode="geometric"
    )
    text.end_episode(1)
    assert max(text.step(t) for t in range(20)) == 0.02  # the text rule is capped


@pytest.mark.parametrize(
    "kwargs, name", [(dict(rule="paper"), "rule"), (dict(scoring_margin=2.0), "scoring_margin")]
)
def test_code_rule_bad_input(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ModifiedEpsilonGreedy(**kwargs)


# -- the linear schedule of SB3 and the Zoo (lesson 10) ------------------------------------------

from dqn_lessons.exploration import LinearEpsilonGreedy  # noqa: E402


def test_linear_schedule_by_hand():
    """start 1, floor 0.2, 4 steps: 1 − 0.8·t/4 = 1, 0.8, 0.6, 0.4, then 0.2 for ever."""
    eps = LinearEpsilonGreedy(start=1.0, minimum=0.2, steps=4)
    values = [eps.step(t) for t in range(7)]
    np.testing.assert_allclose(values, [1.0, 0.8, 0.6, 0.4, 0.2, 0.2, 0.2])
    eps.end_episode(10.0)  # no effect on the schedule
    assert eps.base_epsilon == pytest.approx(0.2)


@given(
    start=st.floats(0.0, 1.0),
    fraction=st.floats(0.0, 1.0),
    steps=st.integers(1, 50),
    extra=st.integers(0, 50),
)
def test_linear_schedule_is_monotone_and_ends_at_the_floor(start, fraction, steps, extra):
    minimum = start * fraction
    eps = LinearEpsilonGreedy(start=start, minimum=minimum, steps=steps)
    values = [eps.step(t) for t in range(steps + 1 + extra)]
    assert values[0] == start
    assert all(b <= a + 1e-12 for a, b in zip(values, values[1:], strict=False))
    assert values[steps] == pytest.approx(minimum, abs=1e-12)
    assert all(minimum - 1e-12 <= v <= start + 1e-12 for v in values)


@pytest.mark.parametrize("steps", [0, -3, 2.5, True])
def test_linear_schedule_rejects_bad_steps(steps):
    with pytest.raises(ValueError, match="steps"):
        LinearEpsilonGreedy(steps=steps)
