"""The checks of lesson 03 accept the reference solutions and reject the typical wrong answers."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import torch

from dqn_lessons.agent import DQNAgent
from dqn_lessons.checks import CheckFailed, ExerciseNotDone, exercise, lesson03
from dqn_lessons.envs import make_cartpole
from dqn_lessons.exploration import EpsilonGreedy
from dqn_lessons.memory import ReplayMemory
from dqn_lessons.seeding import child_seed

# ----------------------------------------------------------------------------------------------
# Reference solutions (identical in behaviour to the notebook's)
# ----------------------------------------------------------------------------------------------


def dqn_target(online, batch, gamma):
    rewards = torch.from_numpy(batch.rewards)
    terminated = torch.from_numpy(batch.terminated)
    with torch.no_grad():
        next_q = online(torch.from_numpy(batch.next_states))
    return rewards + gamma * (1.0 - terminated) * next_q.max(dim=1).values


def learn_step(online, optimizer, batch, gamma):
    y = dqn_target(online, batch, gamma)
    q = online(torch.from_numpy(batch.states))
    q_taken = q.gather(1, torch.from_numpy(batch.actions).unsqueeze(1)).squeeze(1)
    loss = torch.mean((y - q_taken) ** 2)
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    return loss.item()


def run_dqn(
    config,
    store_truncation_as_done=False,
    reset_seed=None,
    memory_seed=None,
    late_start=False,
    count_unfinished=False,
    keep_state=False,
    schedule_from_the_start=False,
    never_learn=False,
    cumulative_score=False,
    ignore_episodes=False,
    batch_size=None,
    default_env=False,
):
    """The notebook's loop; the keyword arguments switch on one typical mistake each."""
    rng = np.random.default_rng(config.seed)
    if default_env:
        env = make_cartpole()
    else:
        env = make_cartpole(config.max_episode_steps, config.final_reward)
    agent = DQNAgent(4, 2, config, rng)
    memory = ReplayMemory(config.memory_size, 4, seed=rng if memory_seed is None else memory_seed)
    exploration = EpsilonGreedy(config.epsilon_start, config.epsilon_min, config.epsilon_decay)
    scores, total_steps = [], 0
    state, _ = env.reset(seed=child_seed(rng) if reset_seed is None else reset_seed)
    while (ignore_episodes or len(scores) < config.episodes) and total_steps < config.max_steps:
        steps_in_episode, epsilon, done = 0, 1.0, False
        while not done and total_steps < config.max_steps:
            if late_start:
                learning = len(memory) > config.learning_starts
            else:
                learning = len(memory) >= config.learning_starts
            if learning or schedule_from_the_start:
                epsilon = exploration.step(steps_in_episode)
            action = agent.act(state, epsilon)
            next_state, reward, terminated, truncated, _ = env.step(action)
            stored = (terminated or truncated) if store_truncation_as_done else terminated
            memory.add(state, action, reward, next_state, stored)
            total_steps += 1
            steps_in_episode += 1
            if learning and not never_learn:
                agent.learn(memory.sample(batch_size or config.batch_size))
            if not keep_state:
                state = next_state
            done = terminated or truncated
        if done or count_unfinished:
            scores.append(total_steps if cumulative_score else steps_in_episode)
        state, _ = env.reset()
    env.close()
    return np.array(scores), memory


def target_network_target(online, target, batch, gamma, double):
    rewards = torch.from_numpy(batch.rewards)
    terminated = torch.from_numpy(batch.terminated)
    next_states = torch.from_numpy(batch.next_states)
    with torch.no_grad():
        q_target = target(next_states)
        if double:
            best = online(next_states).argmax(dim=1, keepdim=True)
            next_value = q_target.gather(1, best).squeeze(1)
        else:
            next_value = q_target.max(dim=1).values
    return rewards + gamma * (1.0 - terminated) * next_value


def _failure(check, function, *args) -> str:
    with pytest.raises(CheckFailed) as info:
        check(function, *args)
    return str(info.value)


# ----------------------------------------------------------------------------------------------
# 03.1 the DQN target
# ----------------------------------------------------------------------------------------------


def test_dqn_target_accepts_the_reference(capsys):
    lesson03.check_dqn_target(dqn_target)
    assert "all 5 checks passed" in capsys.readouterr().out


def test_dqn_target_rejects_a_missing_one_minus_terminated():
    def wrong(online, batch, gamma):
        with torch.no_grad():
            next_q = online(torch.from_numpy(batch.next_states))
        return torch.from_numpy(batch.rewards) + gamma * next_q.max(dim=1).values

    message = _failure(lesson03.check_dqn_target, wrong)
    assert "a terminal step" in message and "its target is the reward alone" in message


def test_dqn_target_rejects_the_max_over_the_current_state():
    def wrong(online, batch, gamma):
        with torch.no_grad():
            q = online(torch.from_numpy(batch.states))
        terminated = torch.from_numpy(batch.terminated)
        return torch.from_numpy(batch.rewards) + gamma * (1 - terminated) * q.max(dim=1).values

    message = _failure(lesson03.check_dqn_target, wrong)
    assert "8 ordinary steps" in message and "NEXT state" in message


def test_dqn_target_rejects_a_gradient_through_the_target():
    def wrong(online, batch, gamma):
        next_q = online(torch.from_numpy(batch.next_states))  # no torch.no_grad()
        terminated = torch.from_numpy(batch.terminated)
        return torch.from_numpy(batch.rewards) + gamma * (1 - terminated) * next_q.max(1).values

    message = _failure(lesson03.check_dqn_target, wrong)
    assert "carries a gradient" in message and "semi-gradient" in message


def test_dqn_target_rejects_a_fixed_gamma_and_a_kept_dimension():
    def fixed_gamma(online, batch, gamma):
        return dqn_target(online, batch, 0.95)

    assert "use the γ passed in" in _failure(lesson03.check_dqn_target, fixed_gamma)

    def kept_dim(online, batch, gamma):
        return dqn_target(online, batch, gamma).unsqueeze(1)

    message = _failure(lesson03.check_dqn_target, kept_dim)
    assert "shape (8,)" in message and "without keeping a trailing dimension" in message


def test_dqn_target_reports_an_exception_inside_the_learners_code():
    def broken(online, batch, gamma):
        return online(batch.next_states)  # a numpy array, not a tensor

    assert "your function raised TypeError" in _failure(lesson03.check_dqn_target, broken)


# ----------------------------------------------------------------------------------------------
# 03.2 one learning step
# ----------------------------------------------------------------------------------------------


def test_learn_step_accepts_the_reference(capsys):
    lesson03.check_learn_step(learn_step)
    assert "all 8 checks passed" in capsys.readouterr().out


def _learn_step_with(target_fn=dqn_target, pick=None, reduce=torch.mean, zero_grad=True):
    def step(online, optimizer, batch, gamma):
        y = target_fn(online, batch, gamma)
        q = online(torch.from_numpy(batch.states))
        if pick is None:
            q_taken = q.gather(1, torch.from_numpy(batch.actions).unsqueeze(1)).squeeze(1)
        else:
            q_taken = pick(q)
        loss = reduce((y - q_taken) ** 2)
        if zero_grad:
            optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        return loss.item()

    return step


def test_learn_step_rejects_a_gradient_through_the_target():
    def target_with_grad(online, batch, gamma):
        next_q = online(torch.from_numpy(batch.next_states))
        terminated = torch.from_numpy(batch.terminated)
        return torch.from_numpy(batch.rewards) + gamma * (1 - terminated) * next_q.max(1).values

    message = _failure(lesson03.check_learn_step, _learn_step_with(target_fn=target_with_grad))
    assert "learning step 1" in message and "updated weights" in message
    assert "torch.no_grad()" in message and "the loss was right" in message


def test_learn_step_rejects_a_missing_one_minus_terminated():
    def no_terminated(online, batch, gamma):
        with torch.no_grad():
            next_q = online(torch.from_numpy(batch.next_states))
        return torch.from_numpy(batch.rewards) + gamma * next_q.max(dim=1).values

    message = _failure(lesson03.check_learn_step, _learn_step_with(target_fn=no_terminated))
    assert "learning step 2: a terminal step" in message and "the reward alone" in message


def test_learn_step_rejects_the_max_over_the_current_state():
    def current_state(online, batch, gamma):
        with torch.no_grad():
            q = online(torch.from_numpy(batch.states))
        terminated = torch.from_numpy(batch.terminated)
        return torch.from_numpy(batch.rewards) + gamma * (1 - terminated) * q.max(dim=1).values

    message = _failure(lesson03.check_learn_step, _learn_step_with(target_fn=current_state))
    assert "learning step 1" in message and "NEXT state" in message


def test_learn_step_rejects_max_q_instead_of_the_action_taken():
    wrong = _learn_step_with(pick=lambda q: q.max(dim=1).values)
    assert "of the action TAKEN" in _failure(lesson03.check_learn_step, wrong)


def test_learn_step_rejects_a_sum_for_the_mean():
    wrong = _learn_step_with(reduce=torch.sum)
    assert "MEAN of the squared errors" in _failure(lesson03.check_learn_step, wrong)


def test_learn_step_rejects_a_forgotten_zero_grad():
    message = _failure(lesson03.check_learn_step, _learn_step_with(zero_grad=False))
    assert "learning step 2" in message and "clear the gradients before" in message


def test_learn_step_rejects_a_missing_optimiser_step():
    def no_step(online, optimizer, batch, gamma):
        y = dqn_target(online, batch, gamma)
        q = online(torch.from_numpy(batch.states))
        q_taken = q.gather(1, torch.from_numpy(batch.actions).unsqueeze(1)).squeeze(1)
        return torch.mean((y - q_taken) ** 2).item()

    message = _failure(lesson03.check_learn_step, no_step)
    assert "learning step 1" in message and "updated weights" in message
    assert "your weights did not change" in message


def test_learn_step_names_an_unfinished_target_exercise():
    @exercise("03.1", "the DQN target")
    def unfinished_target(online, batch, gamma):
        raise NotImplementedError()

    with pytest.raises(ExerciseNotDone, match="03.1"):
        lesson03.check_learn_step(_learn_step_with(target_fn=unfinished_target))


# ----------------------------------------------------------------------------------------------
# 03.3 the training loop
# ----------------------------------------------------------------------------------------------


def test_training_loop_accepts_the_reference(capsys):
    lesson03.check_training_loop(run_dqn)
    out = capsys.readouterr().out
    assert "all 15 checks passed" in out
    assert "✓ (optional) draw for draw the same run as train(config)" in out


def test_the_check_config_reaches_the_time_limit_and_learns():
    config = lesson03.LOOP_CHECK_CONFIG
    scores, memory = run_dqn(config)
    assert (scores == config.max_episode_steps).sum() >= 3  # truncations happen
    assert len(memory) == config.max_steps <= config.memory_size  # all transitions kept
    stored = lesson03._stored(memory)
    terminal = stored["terminated"] == 1.0
    assert config.final_reward != 0 and terminal.any()
    assert (stored["rewards"][terminal] == config.final_reward).all()


@pytest.mark.parametrize(
    "switches",
    [dict(reset_seed=4), dict(memory_seed=4), dict(reset_seed=11, memory_seed=12)],
    ids=["another reset seed", "another memory seed", "both"],
)
def test_a_correct_loop_with_other_draws_passes_with_a_note(switches, capsys):
    """Any correct loop passes; only the optional line says it is not train's run."""
    lesson03.check_training_loop(lambda c: run_dqn(c, **switches))
    out = capsys.readouterr().out
    assert "all 14 checks passed" in out, out
    assert "· (optional) draw for draw the same run as train(config): no" in out, out


LOOP_MISTAKES = [
    (dict(store_truncation_as_done=True), "time limit", "not `terminated or truncated`"),
    (dict(late_start=True), "when learning starts", "not one step later"),
    (dict(count_unfinished=True), "what is scored", "cut short by config.max_steps"),
    (dict(keep_state=True), "stored transition 1", "the one of the step before"),
    (dict(schedule_from_the_start=True), "the ε of each step", "the schedule is not touched"),
    (dict(never_learn=True), "agent.learn was never called", "samples a batch from the memory"),
    (dict(cumulative_score=True), "what is scored", "the length of ONE episode"),
    (dict(ignore_episodes=True), "stopped after 5 episodes", "stop once config.episodes"),
    (dict(batch_size=64), "samples config.batch_size = 32", "memory.sample(config.batch_size)"),
    (dict(default_env=True), "the environment", "the config's time limit and final reward"),
]


@pytest.mark.parametrize(
    ("switches", "case", "hint"), LOOP_MISTAKES, ids=[next(iter(m[0])) for m in LOOP_MISTAKES]
)
def test_training_loop_rejects(switches, case, hint):
    message = _failure(lesson03.check_training_loop, lambda c: run_dqn(c, **switches))
    assert case in message and hint in message, message


def test_training_loop_rejects_a_wrong_return_value():
    message = _failure(lesson03.check_training_loop, lambda c: run_dqn(c)[0])
    assert "expected (scores, memory)" in message


def test_the_watched_names_are_restored():
    import dqn_lessons.envs
    import dqn_lessons.memory

    before = (dqn_lessons.envs.make_cartpole, dqn_lessons.memory.ReplayMemory, make_cartpole)
    _failure(lesson03.check_training_loop, lambda c: run_dqn(c, never_learn=True))
    after = (dqn_lessons.envs.make_cartpole, dqn_lessons.memory.ReplayMemory, make_cartpole)
    assert before == after


# ----------------------------------------------------------------------------------------------
# 03.4 the target-network and Double DQN targets
# ----------------------------------------------------------------------------------------------


def test_target_network_target_accepts_the_reference(capsys):
    lesson03.check_target_network_target(target_network_target)
    assert "all 6 checks passed" in capsys.readouterr().out


def test_the_two_networks_of_the_check_disagree_on_some_next_actions():
    batch = lesson03._batches(41)[
        "a batch of 64 mixed transitions (terminal steps and truncations included)"
    ]
    online, target = lesson03._network(41), lesson03._network(42)
    with torch.no_grad():
        s2 = torch.from_numpy(batch.next_states)
        disagree = (online(s2).argmax(1) != target(s2).argmax(1)).float().mean()
    assert 0.05 < float(disagree) < 0.95


def test_target_network_target_rejects_the_plain_max_as_double():
    def wrong(online, target, batch, gamma, double):
        return target_network_target(online, target, batch, gamma, False)

    message = _failure(lesson03.check_target_network_target, wrong)
    assert "Double DQN" in message and "the ONLINE network picks" in message


def test_target_network_target_rejects_swapped_roles():
    def swapped(online, target, batch, gamma, double):
        return target_network_target(target, online, batch, gamma, double)

    message = _failure(lesson03.check_target_network_target, swapped)
    assert "target network (double=False)" in message and "TARGET network values s′" in message

    def swapped_double(online, target, batch, gamma, double):
        return target_network_target(
            online if not double else target, target if not double else online, batch, gamma, double
        )

    assert "roles are swapped" in _failure(lesson03.check_target_network_target, swapped_double)


def test_target_network_target_rejects_double_when_plain_was_asked():
    def always_double(online, target, batch, gamma, double):
        return target_network_target(online, target, batch, gamma, True)

    message = _failure(lesson03.check_target_network_target, always_double)
    assert "double=False" in message and "you computed the Double DQN target" in message


def test_target_network_target_rejects_a_missing_one_minus_terminated_and_a_gradient():
    def no_terminated(online, target, batch, gamma, double):
        ones = batch._replace(terminated=np.zeros_like(batch.terminated))  # never stop
        return target_network_target(online, target, ones, gamma, double)

    message = _failure(lesson03.check_target_network_target, no_terminated)
    assert "a terminal step" in message and "the reward alone" in message

    def with_grad(online, target, batch, gamma, double):
        next_q = target(torch.from_numpy(batch.next_states))
        terminated = torch.from_numpy(batch.terminated)
        return torch.from_numpy(batch.rewards) + gamma * (1 - terminated) * next_q.max(1).values

    target_with_grad = lesson03._network(42)
    assert next(target_with_grad.parameters()).requires_grad
    assert "carries a gradient" in _failure(lesson03.check_target_network_target, with_grad)


def test_target_network_target_rejects_the_max_over_the_current_state():
    def current_state(online, target, batch, gamma, double):
        with torch.no_grad():
            q = target(torch.from_numpy(batch.states))
        terminated = torch.from_numpy(batch.terminated)
        return torch.from_numpy(batch.rewards) + gamma * (1 - terminated) * q.max(dim=1).values

    assert "NEXT state" in _failure(lesson03.check_target_network_target, current_state)


# ----------------------------------------------------------------------------------------------
# Unfinished exercises
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("check", "n_args"),
    [
        (lesson03.check_dqn_target, 3),
        (lesson03.check_learn_step, 4),
        (lesson03.check_training_loop, 1),
        (lesson03.check_target_network_target, 5),
    ],
)
def test_an_unfinished_exercise_says_so(check, n_args):
    @exercise("03.9", "unfinished")
    def unfinished(*args):
        assert len(args) == n_args
        raise NotImplementedError()

    with pytest.raises(ExerciseNotDone, match="03.9"):
        check(unfinished)


def test_the_checks_are_deterministic():
    first = lesson03._batches(31)
    second = lesson03._batches(31)
    for name in first:
        np.testing.assert_array_equal(first[name].states, second[name].states)
    assert replace(lesson03.LOOP_CHECK_CONFIG).seed == lesson03.LOOP_CHECK_CONFIG.seed


# ----------------------------------------------------------------------------------------------
# Each catalogued mistake has its own hint (the hints the tests above look for)
# ----------------------------------------------------------------------------------------------

HINTS = {
    "03.1": [
        "its target is the reward alone",
        "NEXT state",
        "semi-gradient",
        "use the γ passed in",
        "without keeping a trailing dimension",
    ],
    "03.2": [
        "the loss was right",
        "the reward alone",
        "NEXT state",
        "of the action TAKEN",
        "MEAN of the squared errors",
        "clear the gradients before",
        "your weights did not change",
    ],
    "03.3": [hint for _, _, hint in LOOP_MISTAKES],
    "03.4": [
        "the ONLINE network picks",
        "TARGET network values s′",
        "roles are swapped",
        "you computed the Double DQN target",
        "the reward alone",
        "carries a gradient",
        "NEXT state",
    ],
}


@pytest.mark.parametrize("number", list(HINTS))
def test_each_catalogued_mistake_has_its_own_hint(number):
    hints = HINTS[number]
    assert len(hints) >= 5 and len(set(hints)) == len(hints)
