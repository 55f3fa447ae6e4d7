from dataclasses import replace

import numpy as np
import pytest

from dqn_lessons.config import BEYOND_CONFIGS, PAPER_CONFIGS, DQNConfig
from dqn_lessons.train import build_exploration, build_memory, train

TINY = dict(episodes=10**6, max_steps=1500, learning_starts=200, memory_size=400)


def test_same_config_and_seed_give_identical_runs():
    config = replace(PAPER_CONFIGS["cl1"], **TINY, seed=3)
    a, b = train(config, progress=False), train(config, progress=False)
    np.testing.assert_array_equal(a.scores, b.scores)
    np.testing.assert_array_equal(a.epsilons, b.epsilons)
    np.testing.assert_array_equal(a.losses, b.losses)
    other = train(replace(config, seed=4), progress=False)
    assert not np.array_equal(a.scores, other.scores)


@pytest.mark.parametrize("name", sorted(PAPER_CONFIGS) + sorted(BEYOND_CONFIGS))
def test_every_paper_config_runs_in_quick_mode(name):
    config = replace({**PAPER_CONFIGS, **BEYOND_CONFIGS}[name], **TINY)
    result = train(config, progress=False)
    assert result.steps == 1500
    assert len(result.scores) == len(result.epsilons) == len(result.losses) >= 1
    assert result.scores.sum() <= result.steps
    assert result.learning_started >= 0
    learned = result.losses[result.learning_started :]
    assert np.isfinite(learned).all()
    assert np.isnan(result.losses[: result.learning_started]).all()
    assert 0.001 <= result.epsilons.min() <= result.epsilons.max() <= 1.0


def test_episodes_budget_and_max_steps_cut():
    by_episodes = train(replace(PAPER_CONFIGS["cl1"], episodes=7, learning_starts=64), False)
    assert len(by_episodes.scores) == 7
    assert by_episodes.scores.sum() == by_episodes.steps
    cut = train(replace(PAPER_CONFIGS["cl1"], episodes=10**6, max_steps=500), progress=False)
    # the episode running when max_steps hit is not counted
    assert cut.steps == 500 and cut.scores.sum() < 500


def test_epsilon_is_one_until_learning_starts():
    result = train(replace(PAPER_CONFIGS["cl1"], **TINY), progress=False)
    assert (result.epsilons[: result.learning_started] == 1.0).all()
    assert np.cumsum(result.scores)[result.learning_started - 1] < TINY["learning_starts"] + 1


def test_record_transitions():
    config = replace(PAPER_CONFIGS["cl1"], episodes=3, final_reward=-1.0)
    result = train(config, progress=False, record_transitions=True)
    t = result.transitions
    assert result.visited_states.shape == t.next_states.shape == (result.steps, 4)
    assert t.actions.shape == t.rewards.shape == t.terminated.shape == (result.steps,)
    ends = np.cumsum(result.scores) - 1
    assert t.terminated[ends].all() and t.terminated.sum() == 3
    assert (t.rewards[ends] == -1.0).all() and (np.delete(t.rewards, ends) == 1.0).all()
    # within an episode, s' is the next s
    inner = np.setdiff1d(np.arange(result.steps - 1), ends)
    np.testing.assert_array_equal(t.next_states[inner], t.states[inner + 1])
    assert train(replace(PAPER_CONFIGS["cl1"], episodes=1), False).transitions is None


def test_builders_follow_the_config():
    rng = np.random.default_rng(0)
    assert type(build_memory(PAPER_CONFIGS["quant"], 4, rng)).__name__ == "QuantileMemory"
    memory = build_memory(PAPER_CONFIGS["norm8"], 4, rng)
    assert type(memory).__name__ == "ClusterMemory" and memory.n_clusters == 8
    assert type(build_exploration(PAPER_CONFIGS["modE"])).__name__ == "ModifiedEpsilonGreedy"


def test_bad_config_type():
    with pytest.raises(ValueError, match="config"):
        train({"name": "cl1"})


@pytest.mark.slow
@pytest.mark.timeout(1200)  # about a minute alone; far longer beside the lessons on 2 cores
def test_the_papers_plain_dqn_learns():
    """cl1 clearly beats a random policy (≈ 22 steps) within 20 000 steps, seed 0 (measured:
    180 over the second half of the episodes)."""
    result = train(replace(PAPER_CONFIGS["cl1"], episodes=10**6, max_steps=20_000), False)
    late = result.scores[len(result.scores) // 2 :]
    assert late.mean() >= 100, f"mean score {late.mean():.0f} over the second half of episodes"


def test_random_policy_baseline_is_low():
    """What 'clearly beats random' means: a random CartPole policy lasts ≈ 22 steps."""
    config = replace(DQNConfig(), episodes=30, learning_starts=2000)  # never learns
    result = train(config, progress=False)
    assert result.learning_started == -1
    assert result.scores.mean() < 40


def test_scored_episodes_begin_once_epsilon_is_low():
    # ε falls as 0.99^t per learning step: below 0.5 after 69 learning steps
    config = replace(
        PAPER_CONFIGS["cl1"],
        episodes=3,
        learning_starts=64,
        epsilon_decay=0.01,
        score_below_epsilon=0.5,
    )
    result = train(config, progress=False)
    assert result.scoring_started > 0
    assert len(result.scores) - result.scoring_started == 3
    # scored episodes began at or below the threshold, and ε only falls within them
    assert (result.epsilons[result.scoring_started :] <= 0.5).all()
    # the episode before the first scored one began above it: its first ε was > 0.5
    before = (
        result.scores[: result.scoring_started].sum() - result.scores[result.scoring_started - 1]
    )
    learning_steps_before = max(0, before - 64)
    assert 0.99**learning_steps_before > 0.5


def test_scoring_never_begins_when_budget_too_small():
    config = replace(PAPER_CONFIGS["cl1"], max_steps=500, score_below_epsilon=0.011)
    result = train(config, progress=False)
    assert result.scoring_started == -1 and result.steps == 500


def test_prioritized_replay_updates_priorities_from_td_errors():
    result = train(replace(BEYOND_CONFIGS["per"], **TINY), progress=False)
    memory = result.memory
    priorities = memory.priorities
    # new transitions enter at the max priority; learned ones carry (|δ| + ε)^α: they differ
    assert len(np.unique(np.round(priorities, 6))) > 10
    assert memory.beta > BEYOND_CONFIGS["per"].per_beta


# -- lesson 10's tasks through the same loop --------------------------------------------------

from dqn_lessons.envs import make_env  # noqa: E402


@pytest.mark.parametrize("name", ["acrobot_uniform", "mountaincar_uniform", "lunarlander_uniform"])
def test_each_task_trains_and_scores_by_return(name, small_zoo):
    config = small_zoo(name)
    result = train(config, progress=False, record_transitions=True)
    assert result.scores.dtype == np.float64 and len(result.scores) >= 1
    # an episode's score is the sum of its rewards: replay the recorded rewards episode by episode
    t = result.transitions
    env = make_env(config.env_id, config.max_episode_steps)
    ends = np.flatnonzero(t.terminated | _truncations(t, env.spec.max_episode_steps))
    returns, start = [], 0
    for end in ends[: len(result.scores)]:
        returns.append(float(t.rewards[start : end + 1].astype(np.float64).sum()))
        start = end + 1
    np.testing.assert_allclose(result.scores, returns, rtol=1e-5)
    assert result.epsilons[-1] == pytest.approx(config.epsilon_min)  # the linear fall ended


def _truncations(t, limit):
    """Where an episode hit its time limit: each episode's step count reaching ``limit``."""
    out = np.zeros(len(t.terminated), dtype=bool)
    count = 0
    for i, done in enumerate(t.terminated):
        count += 1
        if done:
            count = 0
        elif count == limit:
            out[i], count = True, 0
    return out


def test_gradient_steps_per_training_event(small_zoo):
    """train_every 4, gradient_steps 4: four gradient steps at every fourth learning step."""
    config = small_zoo("acrobot_uniform")
    result = train(config, progress=False)
    starts, budget = config.learning_starts, config.max_steps
    events = sum(1 for t in range(starts + 1, budget + 1) if t % config.train_every == 0)
    assert result.agent.learning_steps == config.gradient_steps * events
    one = train(replace(config, gradient_steps=1), progress=False)
    assert one.agent.learning_steps == events


def test_train_and_train_many_agree_on_a_lesson_10_task(small_zoo):
    from dqn_lessons.batched import train_many

    config = small_zoo("lunarlander_norm8_std")
    single = train(config, progress=False)
    batched = train_many(config, [config.seed], progress=False)[0]
    # the same draws in the same order: the episodes before learning starts are identical
    assert single.learning_started >= 1
    n = single.learning_started
    np.testing.assert_array_equal(single.scores[:n], batched.scores[:n])


# -- the learning start and the stored terminal flag, in every loop, by hand --------------------
# (issue 26: each piece broken on purpose must fail a test; these fail when a loop starts
# learning one step early or late, or stores a time-limit cut as a termination)

from dqn_lessons.batched import train_many  # noqa: E402
from dqn_lessons.multiagent import train_shared  # noqa: E402

LOOPS = {
    "train": lambda config, seeds: [
        train(replace(config, seed=seed), progress=False) for seed in seeds
    ],
    "train_many": lambda config, seeds: train_many(config, seeds, progress=False),
    "train_shared(private)": lambda config, seeds: train_shared(
        config, seeds, memory="private", progress=False
    ),
    # agents take turns writing into one memory and wait for n_agents × L transitions: agent
    # i's step t finds 2(t − 1) + i of them, so each also starts learning at its own step L + 1
    "train_shared(shared)": lambda config, seeds: train_shared(
        config, seeds, memory="shared", progress=False
    ),
}


@pytest.mark.parametrize("memory", ["uniform", "cluster"])
@pytest.mark.parametrize("loop", list(LOOPS))
def test_learning_starts_at_the_step_after_the_memory_holds_learning_starts(loop, memory):
    """ε is 1 until the memory holds ``learning_starts`` (L) transitions; the next step is the
    first learning step, and ε then falls once per step: an episode whose last step is global
    step T > L ends with ε = (1 − decay)^(T − L − 1), computed here from the episode lengths."""
    starts, decay = 150, 0.01
    config = replace(
        PAPER_CONFIGS["cl1"],
        episodes=15,
        learning_starts=starts,
        epsilon_decay=decay,
        memory=memory,
        n_clusters=2 if memory == "cluster" else 1,
        memory_size=2000,  # no cluster fills up in these runs: a memory's length is the step count
    )
    for result in LOOPS[loop](config, [0, 3]):
        last_steps = np.cumsum(result.scores)
        expected = [1.0 if t <= starts else (1.0 - decay) ** (t - starts - 1) for t in last_steps]
        assert last_steps[-1] > starts + 50  # the runs learn for a while
        np.testing.assert_allclose(result.epsilons, expected, rtol=1e-9)
        first = int(np.argmax(last_steps > starts))  # the episode holding step L + 1
        assert result.learning_started == first


@pytest.mark.parametrize("loop", list(LOOPS))
def test_a_time_limit_cut_is_stored_as_not_terminated(loop):
    """CartPole cannot fall within 5 steps (the pole starts within ±0.05 rad of upright, its
    limit is ±0.21): with a 5-step limit every episode is truncated, and no stored transition
    may carry terminated = 1 (it would stop the bootstrap)."""
    config = replace(
        PAPER_CONFIGS["cl1"], episodes=30, max_episode_steps=5, learning_starts=64, memory_size=400
    )
    for result in LOOPS[loop](config, [0, 1]):
        assert (result.scores == 5).all()
        batch = result.memory.sample(64, state=np.zeros(4, np.float32))
        assert not batch.terminated.any()


@pytest.mark.parametrize("memory", ["uniform", "quantile", "cluster", "prioritized"])
def test_build_memory_gives_a_memory_of_every_kind(memory):
    from dqn_lessons.memory import MEMORIES, Memory
    from dqn_lessons.train import build_memory

    assert memory in MEMORIES
    extra = {"n_clusters": 2} if memory == "cluster" else {}
    config = DQNConfig(memory=memory, **extra)
    built = build_memory(config, 4, np.random.default_rng(0))
    assert isinstance(built, Memory)
    assert built.capacity == config.memory_size and len(built) == 0


def test_a_seed_run_asks_for_the_greedy_action_only_when_its_draw_exploits():
    from dqn_lessons.train import SeedRun

    config = replace(PAPER_CONFIGS["cl1"], learning_starts=64, episodes=3, max_steps=400)
    run = SeedRun(config)
    asked = []
    while len(run.memory) < config.learning_starts:  # ε = 1 before learning: never greedy
        run.store(run.act(lambda: asked.append(run.steps) or 0))
        assert not run.learns_now() and run.epsilon == 1.0
        run.advance()
    assert asked == []
    epsilons = []
    for _ in range(200):  # learning: ε from the schedule, greedy asked when the draw exploits
        before = len(asked)
        action = run.act(lambda: asked.append(run.steps) or 1)
        assert run.learning and run.epsilon <= 1.0
        epsilons.append(run.epsilon)
        if len(asked) > before:
            assert action == 1  # the greedy action is the one taken
        run.store(action)
        assert run.learns_now()  # one gradient step per step from now on (train_every = 1)
        run.advance()
    assert asked and min(epsilons) < 1.0  # (an episode's end resets run.epsilon to 1)
