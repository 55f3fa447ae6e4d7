from dataclasses import replace

import numpy as np
import pytest
import torch

from dqn_lessons.agent import DQNAgent
from dqn_lessons.batched import BatchedQNetwork, _BatchedLearner, train_many
from dqn_lessons.config import BEYOND_CONFIGS, PAPER_CONFIGS, DQNConfig
from dqn_lessons.memory import Batch

TINY = dict(episodes=10**6, max_steps=1500, learning_starts=200, memory_size=400)


def random_batch(rng, n=64):
    return Batch(
        states=rng.normal(size=(n, 4)).astype(np.float32),
        actions=rng.integers(0, 2, size=n).astype(np.int64),
        rewards=np.ones(n, dtype=np.float32),
        next_states=rng.normal(size=(n, 4)).astype(np.float32),
        terminated=(rng.random(n) < 0.2).astype(np.float32),
        indices=np.arange(n),
    )


def test_batched_forward_equals_each_network():
    agents = [DQNAgent(4, 2, DQNConfig(), np.random.default_rng(s)) for s in range(3)]
    net = BatchedQNetwork([a.online for a in agents])
    x = torch.randn(3, 10, 4, generator=torch.Generator().manual_seed(0))
    out = net(x)
    for i, agent in enumerate(agents):
        torch.testing.assert_close(out[i], agent.online(x[i]))


@pytest.mark.parametrize(
    "config",
    [DQNConfig(), DQNConfig(target_update=2), DQNConfig(target_update=2, double_dqn=True)],
    ids=["paper", "target", "double"],
)
def test_batched_learning_steps_equal_separate_steps(config):
    seeds = range(4)
    singles = [DQNAgent(4, 2, config, np.random.default_rng(s)) for s in seeds]
    learner = _BatchedLearner(
        [DQNAgent(4, 2, config, np.random.default_rng(s)) for s in seeds], config
    )
    rng = np.random.default_rng(9)
    for _ in range(3):  # several steps: Adam's moments and the target copy are exercised too
        batches = [random_batch(rng) for _ in seeds]
        expected = [agent.learn(b) for agent, b in zip(singles, batches, strict=True)]
        losses = learner.learn(batches)
        np.testing.assert_allclose(losses, expected, rtol=1e-5)
    for i, agent in enumerate(singles):
        copy = DQNAgent(4, 2, config, np.random.default_rng(100))
        learner.online.copy_into(i, copy.online)
        for pa, pb in zip(agent.online.parameters(), copy.online.parameters(), strict=True):
            torch.testing.assert_close(pa, pb, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("target_update", [0, 2])
def test_dropping_finished_seeds_changes_nothing_for_the_others(target_update):
    config = DQNConfig(target_update=target_update)
    singles = [DQNAgent(4, 2, config, np.random.default_rng(s)) for s in range(3)]
    learner = _BatchedLearner([DQNAgent(4, 2, config, np.random.default_rng(s)) for s in range(3)],
                              config)
    rng = np.random.default_rng(4)
    batches = [random_batch(rng) for _ in range(3)]
    for agent, b in zip(singles, batches, strict=True):
        agent.learn(b)
    learner.learn(batches)
    learner.keep([0, 2])  # seed 1 finished
    for _ in range(3):
        batches = [random_batch(rng) for _ in range(2)]
        expected = [singles[0].learn(batches[0]), singles[2].learn(batches[1])]
        np.testing.assert_allclose(learner.learn(batches), expected, rtol=1e-5)
    for slice_index, agent in ((0, singles[0]), (1, singles[2])):
        copy = DQNAgent(4, 2, config, np.random.default_rng(100))
        learner.online.copy_into(slice_index, copy.online)
        for pa, pb in zip(agent.online.parameters(), copy.online.parameters(), strict=True):
            torch.testing.assert_close(pa, pb, rtol=1e-5, atol=1e-6)


def test_a_seed_alone_and_among_others_train_alike():
    """Slices are independent: seed 2 gives the same scores alone or with seeds that finish
    earlier or later than it."""
    config = replace(PAPER_CONFIGS["cl1"], episodes=12, learning_starts=200, memory_size=400)
    together = train_many(config, [0, 1, 2], progress=False)
    alone = train_many(config, [2], progress=False)
    np.testing.assert_array_equal(together[2].scores, alone[0].scores)


def test_per_seed_determinism_and_independence():
    config = replace(PAPER_CONFIGS["norm4"], **TINY)
    a = train_many(config, [3, 5], progress=False)
    b = train_many(config, [5, 3], progress=False)  # order does not matter
    np.testing.assert_array_equal(a[0].scores, b[1].scores)
    np.testing.assert_array_equal(a[1].scores, b[0].scores)
    assert a[0].memory is not a[1].memory
    ids_0 = a[0].memory.sample(64, state=np.zeros(4, np.float32)).states
    ids_1 = a[1].memory.sample(64, state=np.zeros(4, np.float32)).states
    assert not np.array_equal(ids_0, ids_1)


def test_first_steps_match_single_agent_train():
    """Before any learning the runs are the same draws as train's (greedy ties aside)."""
    from dqn_lessons.train import train

    config = replace(PAPER_CONFIGS["cl1"], episodes=5, learning_starts=2000, memory_size=2000)
    many = train_many(config, [0, 1], progress=False)
    for seed, result in zip([0, 1], many, strict=True):
        single = train(replace(config, seed=seed), progress=False)
        np.testing.assert_array_equal(result.scores, single.scores)


@pytest.mark.parametrize("name", ["cl1", "modE", "quant", "rec8", "per", "norm8_double"])
def test_paper_configs_run_batched(name):
    config = {**PAPER_CONFIGS, **BEYOND_CONFIGS}[name]
    results = train_many(replace(config, **TINY), [0, 1], progress=False)
    for r in results:
        assert r.steps == 1500 and len(r.scores) >= 1
        assert np.isfinite(r.losses[r.learning_started :]).all()


def test_episode_budget_stops_each_seed():
    config = replace(PAPER_CONFIGS["cl1"], episodes=4, learning_starts=64)
    results = train_many(config, [0, 1, 2], progress=False)
    assert [len(r.scores) for r in results] == [4, 4, 4]
    assert all(r.steps == r.scores.sum() for r in results)


@pytest.mark.parametrize(
    ("seeds", "match"), [([], "non-empty"), ([1, 1], "distinct"), ([-1], "seeds"), ([1.5], "seeds")]
)
def test_bad_seeds(seeds, match):
    with pytest.raises(ValueError, match=match):
        train_many(PAPER_CONFIGS["cl1"], seeds, progress=False)


@pytest.mark.slow
def test_batched_plain_dqn_learns():
    config = replace(PAPER_CONFIGS["cl1"], episodes=10**6, max_steps=40_000)
    results = train_many(config, [0, 1], progress=False)
    for r in results:
        late = r.scores[len(r.scores) // 2 :]
        assert late.mean() >= 100, f"seed {r.config.seed}: {late.mean():.0f}"


def test_batched_weighted_steps_equal_separate_weighted_steps():
    config = DQNConfig()
    singles = [DQNAgent(4, 2, config, np.random.default_rng(s)) for s in range(2)]
    learner = _BatchedLearner([DQNAgent(4, 2, config, np.random.default_rng(s)) for s in range(2)],
                              config)
    rng = np.random.default_rng(5)
    batches = [random_batch(rng)._replace(weights=rng.random(64).astype(np.float32))
               for _ in range(2)]
    expected = [agent.learn(b) for agent, b in zip(singles, batches, strict=True)]
    np.testing.assert_allclose(learner.learn(batches), expected, rtol=1e-5)
    for i, agent in enumerate(singles):
        np.testing.assert_allclose(learner.last_td_errors[i], agent.last_td_errors, rtol=1e-4,
                                   atol=1e-5)
