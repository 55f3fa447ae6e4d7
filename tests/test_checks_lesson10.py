"""Lesson 10's checks accept the reference solutions and reject the typical wrong answers."""

from __future__ import annotations

import numpy as np
import pytest

from dqn_lessons.checks import CheckFailed, ExerciseNotDone, exercise
from dqn_lessons.checks import lesson10 as checks

# --------------------------------------------------------------------------- 10.1


def welford_update(count, mean, m2, x):
    """The reference solution, as in the notebook."""
    count = count + 1
    delta = x - mean
    mean = mean + delta / count
    m2 = m2 + delta * (x - mean)
    return count, mean, m2


def welford_in_place(count, mean, m2, x):
    """Also right: updating the arrays in place (the check hands over copies)."""
    count += 1
    delta = x - mean
    mean += delta / count
    m2 += delta * (x - mean)
    return count, mean, m2


def welford_other_form(count, mean, m2, x):
    """Also right: m2 += delta² (n - 1) / n is the same update, rearranged."""
    count += 1
    delta = x - mean
    return count, mean + delta / count, m2 + delta**2 * (count - 1) / count


def old_mean_twice(count, mean, m2, x):
    count += 1
    delta = x - mean
    return count, mean + delta / count, m2 + delta**2


def naive_sum_of_squares(count, mean, m2, x):
    squares = m2 + count * mean**2 + x**2
    count += 1
    mean = (mean * (count - 1) + x) / count
    return count, mean, squares - count * mean**2


def new_mean_twice(count, mean, m2, x):
    count += 1
    mean = mean + (x - mean) / count
    return count, mean, m2 + (x - mean) ** 2


def returns_variance(count, mean, m2, x):
    count, mean, m2 = welford_update(count, mean, m2, x)
    return count, mean, m2 / count


def count_not_incremented(count, mean, m2, x):
    _, mean, m2 = welford_update(count, mean, m2, x)
    return count, mean, m2


def divides_by_old_count(count, mean, m2, x):
    delta = x - mean
    mean = mean + delta / count
    return count + 1, mean, m2 + delta * (x - mean)


def returns_a_list(count, mean, m2, x):
    return list(welford_update(count, mean, m2, x))[:2]


def test_reference_welford_passes(capsys):
    checks.check_welford_update(welford_update)
    out = capsys.readouterr().out
    assert "Exercise 10.1" in out and "checks passed" in out
    assert "300 vectors near 1e9" in out and "ClusterMemory's running statistics" in out


@pytest.mark.parametrize("right", [welford_in_place, welford_other_form])
def test_other_right_forms_pass(right):
    checks.check_welford_update(right)


WELFORD_MISTAKES = [
    (old_mean_twice, "the first vector", "from the OLD mean and from the UPDATED one"),
    (new_mean_twice, "40 vectors of 3 features", "squaring the deviation from the UPDATED mean"),
    (naive_sum_of_squares, "300 vectors near 1e9", "cancels catastrophically"),
    (returns_variance, "40 vectors of 3 features", "the SUM of squared deviations"),
    (count_not_incremented, "the first vector", "return count + 1"),
    (divides_by_old_count, "the first vector", "increment the count BEFORE dividing"),
    (returns_a_list, "the first vector", "return a tuple (count, mean, m2)"),
]


@pytest.mark.parametrize(("wrong", "case", "hint"), WELFORD_MISTAKES)
def test_wrong_welford_updates_are_rejected(wrong, case, hint):
    with pytest.raises(CheckFailed) as failure:
        checks.check_welford_update(wrong)
    message = str(failure.value)
    assert case in message and hint in message, message
    assert "expected" in message and "got" in message, message


def test_the_naive_formula_really_fails_at_a_large_offset():
    """The point of the case: the textbook formula loses every digit near 1e9."""
    rng = np.random.default_rng(0)
    stream = 1e9 + rng.normal(size=(300, 1))
    count, mean, m2 = 0, np.zeros(1), np.zeros(1)
    naive = (0, np.zeros(1), np.zeros(1))
    for x in stream:
        count, mean, m2 = welford_update(count, mean, m2, x)
        naive = naive_sum_of_squares(*naive, x)
    exact = 300 * stream.var(axis=0)
    np.testing.assert_allclose(m2, exact, rtol=1e-6)  # digits left: about 8
    assert abs(naive[2][0] - exact[0]) > 0.5 * exact[0]


# --------------------------------------------------------------------------- 10.2


def standardised_nearest_centre(centres, vector, count, m2):
    """The reference solution, as in the notebook."""
    std = np.sqrt(m2 / count)
    scale = np.where(std > 0, std, 1.0)
    squared = (((centres - vector) / scale) ** 2).sum(axis=1)
    return int(np.argmin(squared))


def sample_std(centres, vector, count, m2):
    """Also right: the sample std differs by one factor for every feature (argmin unchanged)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        std = np.sqrt(m2 / (count - 1))
    scale = np.where(std > 0, std, 1.0)
    return int(np.argmin((((centres - vector) / scale) ** 2).sum(axis=1)))


def raw_distances(centres, vector, count, m2):
    return int(np.argmin(((centres - vector) ** 2).sum(axis=1)))


def no_zero_rule(centres, vector, count, m2):
    scale = np.sqrt(m2 / count)
    return int(np.argmin((((centres - vector) / scale) ** 2).sum(axis=1)))


def by_variance(centres, vector, count, m2):
    variance = np.where(m2 > 0, m2 / count, 1.0)
    return int(np.argmin((((centres - vector) / variance) ** 2).sum(axis=1)))


def multiplied(centres, vector, count, m2):
    std = np.sqrt(m2 / count)
    scale = np.where(std > 0, std, 1.0)
    return int(np.argmin((((centres - vector) * scale) ** 2).sum(axis=1)))


def farthest(centres, vector, count, m2):
    std = np.sqrt(m2 / count)
    scale = np.where(std > 0, std, 1.0)
    return int(np.argmax((((centres - vector) / scale) ** 2).sum(axis=1)))


def ties_to_the_last(centres, vector, count, m2):
    std = np.sqrt(m2 / count)
    scale = np.where(std > 0, std, 1.0)
    best, best_distance = 0, np.inf
    for k, centre in enumerate(centres):
        distance = (((centre - vector) / scale) ** 2).sum()
        if distance <= best_distance:
            best, best_distance = k, distance
    return best


def returns_distances(centres, vector, count, m2):
    std = np.sqrt(m2 / count)
    scale = np.where(std > 0, std, 1.0)
    return (((centres - vector) / scale) ** 2).sum(axis=1)


def test_reference_nearest_centre_passes(capsys):
    checks.check_standardised_nearest_centre(standardised_nearest_centre)
    out = capsys.readouterr().out
    assert "Exercise 10.2" in out and "ClusterMemory(distance_scaling='standardised')" in out


def test_the_sample_std_is_accepted():
    checks.check_standardised_nearest_centre(sample_std)


NEAREST_MISTAKES = [
    (raw_distances, "feature 0 in thousandths", "raw distances let the widest feature decide"),
    (no_zero_rule, "feature 1 constant so far", "divide by 1 instead"),
    (by_variance, "std [2, 1]", "not by the variance"),
    (multiplied, "feature 0 in thousandths", "DIVIDE by the scale"),
    (farthest, "feature 0 in thousandths", "argmin, not argmax"),
    (ties_to_the_last, "a tie", "the LOWEST index wins"),
    (returns_distances, "feature 0 in thousandths", "not its distance"),
]


@pytest.mark.parametrize(("wrong", "case", "hint"), NEAREST_MISTAKES)
def test_wrong_nearest_centres_are_rejected(wrong, case, hint):
    with pytest.raises(CheckFailed) as failure:
        checks.check_standardised_nearest_centre(wrong)
    message = str(failure.value)
    assert case in message and hint in message, message
    assert "expected centre" in message, message


def test_a_wrong_answer_only_the_memory_stream_finds_is_named_there():
    """Right on the hand-made cases, wrong once the first centre is skipped: the stream case
    reports the state, the memory's centre and how many differ."""

    def skips_centre_0(centres, vector, count, m2):
        if len(centres) < 4:
            return standardised_nearest_centre(centres, vector, count, m2)
        return 1 + standardised_nearest_centre(centres[1:], vector, count, m2)

    with pytest.raises(CheckFailed) as failure:
        checks.check_standardised_nearest_centre(skips_centre_0)
    message = str(failure.value)
    assert "150 states" in message and "joined centre 0 in the memory" in message, message


# --------------------------------------------------------------------------- 10.3


def huber(td_errors):
    """The reference solution, as in the notebook."""
    d = np.abs(td_errors)
    return np.where(d < 1.0, 0.5 * td_errors**2, d - 0.5)


def huber_le(td_errors):
    """Also right: at |δ| = 1 both branches give ½."""
    d = np.abs(td_errors)
    return np.where(d <= 1.0, 0.5 * d**2, d - 0.5)


def l1_shifted(td_errors):
    return np.abs(td_errors) - 0.5


def l1(td_errors):
    return np.abs(td_errors)


def half_squared(td_errors):
    return 0.5 * td_errors**2


def squared(td_errors):
    return td_errors**2


def no_half(td_errors):
    d = np.abs(td_errors)
    return np.where(d < 1, td_errors**2, d - 0.5)


def doubled(td_errors):
    d = np.abs(td_errors)
    return np.where(d < 1, td_errors**2, 2 * d - 1)


def no_offset(td_errors):
    d = np.abs(td_errors)
    return np.where(d < 1, 0.5 * td_errors**2, d)


def no_abs_in_switch(td_errors):
    return np.where(td_errors < 1, 0.5 * td_errors**2, td_errors - 0.5)


def no_abs_in_branch(td_errors):
    return np.where(np.abs(td_errors) < 1, 0.5 * td_errors**2, td_errors - 0.5)


def switch_at_two(td_errors):
    d = np.abs(td_errors)
    return np.where(d < 2, 0.5 * td_errors**2, d - 0.5)


def averaged(td_errors):
    return float(huber(td_errors).mean())


def test_reference_huber_passes(capsys):
    checks.check_huber(huber)
    assert "Exercise 10.3" in capsys.readouterr().out


def test_huber_with_less_or_equal_passes():
    checks.check_huber(huber_le)


HUBER_MISTAKES = [
    (l1_shifted, "small errors", "near 0 it must be flat"),
    (l1, "small errors", "L1 loss"),
    (half_squared, "the switch point", "grows linearly"),
    (squared, "small errors", "the squared error"),
    (no_half, "small errors", "HALF the square"),
    (doubled, "small errors", "twice too large"),
    (no_offset, "the switch point", "shift the linear branch down"),
    (no_abs_in_switch, "the switch point", "a large NEGATIVE error is large too"),
    (no_abs_in_branch, "the switch point", "a loss is never negative"),
    (switch_at_two, "the switch point", "at any other point"),
    (averaged, "small errors", "one loss per TD error"),
]


@pytest.mark.parametrize(("wrong", "case", "hint"), HUBER_MISTAKES)
def test_wrong_hubers_are_rejected(wrong, case, hint):
    with pytest.raises(CheckFailed) as failure:
        checks.check_huber(wrong)
    message = str(failure.value)
    assert case in message and hint in message, message


def test_the_reference_is_the_packages_loss():
    """What the lesson says about td_loss: Huber is torch's smooth L1 with β = 1."""
    import torch

    from dqn_lessons.agent import td_loss

    x = np.linspace(-4, 4, 81)
    np.testing.assert_allclose(td_loss(torch.tensor(x), "huber").numpy(), huber(x), rtol=1e-12)


@pytest.mark.parametrize(
    "catalogue",
    [WELFORD_MISTAKES, NEAREST_MISTAKES, HUBER_MISTAKES],
    ids=["10.1", "10.2", "10.3"],
)
def test_each_catalogued_mistake_has_its_own_hint(catalogue):
    hints = [hint for _, _, hint in catalogue]
    assert len(catalogue) >= 5 and len(set(hints)) == len(hints)


@pytest.mark.parametrize(
    ("check", "number"),
    [
        (checks.check_welford_update, "10.1"),
        (checks.check_standardised_nearest_centre, "10.2"),
        (checks.check_huber, "10.3"),
    ],
)
def test_no_hint_is_the_solution_line(check, number):
    """Whatever is wrong, a hint describes the idea: no code of the reference solution in it."""

    @exercise(number, "a wrong answer no catalogue knows")
    def odd(*args):
        return (
            7
            if number == "10.2"
            else (args[0] + 5, args[1] * 3, args[2] - 1)
            if number == "10.1"
            else np.cos(args[0])
        )

    with pytest.raises(CheckFailed) as failure:
        check(odd)
    hint = str(failure.value).split("Hint:")[1]
    for code in (
        "np.where",
        "np.abs(d)",
        "delta = x - mean",
        "sqrt(m2 / count); scale",
        "argmin over",
    ):
        assert code not in hint, hint


SOLUTION_FRAGMENTS = (
    # pieces of the reference solutions and of the whole formulas they compute
    "np.where",
    "np.sqrt",
    "np.argmin(",
    "delta * (x - mean)",
    "delta / count",
    "sqrt(m2 / count)",
    "½δ² below",
    "|δ| − ½ above",
    "0.5 * ",
)


@pytest.mark.parametrize(
    ("check", "wrong"),
    [(checks.check_welford_update, wrong) for wrong, _, _ in WELFORD_MISTAKES]
    + [(checks.check_standardised_nearest_centre, wrong) for wrong, _, _ in NEAREST_MISTAKES]
    + [(checks.check_huber, wrong) for wrong, _, _ in HUBER_MISTAKES],
    ids=lambda x: getattr(x, "__name__", ""),
)
def test_no_catalogued_hint_gives_the_solution_or_the_whole_formula(check, wrong):
    """Each catalogued mistake's hint names the mistake, without a line or formula to copy."""
    with pytest.raises(CheckFailed) as failure:
        check(wrong)
    hint = str(failure.value).split("Hint:")[1].split("\n  (passed before it")[0]
    for code in SOLUTION_FRAGMENTS:
        assert code not in hint, (code, hint)


# --------------------------------------------------------------------------- unfinished


@pytest.mark.parametrize(
    "check",
    [checks.check_welford_update, checks.check_standardised_nearest_centre, checks.check_huber],
)
def test_unfinished_exercises_raise_exercise_not_done(check):
    @exercise("10.x", "unfinished")
    def unfinished(*args):
        raise NotImplementedError()

    with pytest.raises(ExerciseNotDone):
        check(unfinished)
