import math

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
