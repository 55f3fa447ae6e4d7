from dataclasses import replace

import numpy as np
import pytest

from dqn_lessons.config import PAPER_CONFIGS
from dqn_lessons.memory import ClusterMemory, ReplayMemory
from dqn_lessons.multiagent import agent_scores, memory_coverage, train_shared
from dqn_lessons.plots.training import memory_states
from dqn_lessons.train import train

# Tiny budgets: 250 steps per agent, learning after 64 stored transitions.
TINY = dict(episodes=10**6, max_steps=250, learning_starts=64, memory_size=200)
CL1 = replace(PAPER_CONFIGS["cl1"], **TINY)
ROOMY = replace(CL1, memory_size=400)  # 2-3 agents x 250 steps fit without eviction


def test_same_config_and_seeds_give_identical_runs():
    a = train_shared(CL1, [1, 2], "shared", progress=False)
    b = train_shared(CL1, [1, 2], "shared", progress=False)
    for ra, rb in zip(a, b, strict=True):
        np.testing.assert_array_equal(ra.scores, rb.scores)
        np.testing.assert_array_equal(ra.losses, rb.losses)
    np.testing.assert_array_equal(memory_states(a[0].memory), memory_states(b[0].memory))


def test_a_private_agent_is_the_single_agent_train_run():
    (result,) = train_shared(CL1, [4], "private", progress=False)
    reference = train(replace(CL1, seed=4), progress=False)
    np.testing.assert_array_equal(result.scores, reference.scores)
    np.testing.assert_array_equal(result.losses, reference.losses)


def test_shared_memory_receives_every_agents_transitions():
    results = train_shared(ROOMY, [0, 1, 2], "shared", progress=False, record_transitions=True)
    memory = results[0].memory
    assert all(r.memory is memory for r in results)
    assert isinstance(memory, ReplayMemory)
    assert memory.capacity == 3 * ROOMY.memory_size
    assert len(memory) == sum(r.steps for r in results) == 3 * 250  # nothing evicted yet
    stored = {tuple(s) for s in memory_states(memory)}
    for r in results:  # every state each agent acted in is in the shared memory
        assert {tuple(s) for s in r.visited_states} <= stored
    assert [r.config.seed for r in results] == [0, 1, 2]


def test_shared_cluster_memory_follows_the_config():
    norm = replace(PAPER_CONFIGS["norm4"], **{**TINY, "max_steps": 120, "memory_size": 600})
    results = train_shared(norm, [0, 1], "shared", progress=False)
    memory = results[0].memory
    assert isinstance(memory, ClusterMemory)
    assert memory.n_clusters == 4 and memory.capacity == 2 * norm.memory_size
    assert len(memory) == 240


def test_private_memories_are_separate_and_hold_only_their_agents_data():
    results = train_shared(CL1, [0, 1], "private", progress=False, record_transitions=True)
    a, b = results
    assert a.memory is not b.memory
    assert a.memory._storage.states is not b.memory._storage.states
    assert len(a.memory) == len(b.memory) == CL1.memory_size  # 250 steps into 200 slots
    for own, other in ((a, b), (b, a)):
        kept = {tuple(s) for s in memory_states(own.memory)}
        assert kept <= {tuple(s) for s in own.visited_states}
        assert not kept & {tuple(s) for s in other.visited_states}


def test_coverage_and_scores_helpers():
    results = train_shared(ROOMY, [0, 1], "shared", progress=False, record_transitions=True)
    coverage = memory_coverage(results)
    assert coverage.shape == (2, 4)
    np.testing.assert_array_equal(coverage, 1.0)  # nothing evicted: the memory holds it all
    assert agent_scores(results).shape == (2,)
    with pytest.raises(ValueError, match="record_transitions"):
        memory_coverage(train_shared(CL1, [0], "private", progress=False))


@pytest.mark.parametrize(
    ("kwargs", "parameter"),
    [
        (dict(seeds=[0], memory="pooled"), "memory"),
        (dict(seeds=[], memory="shared"), "seeds"),
        (dict(seeds=[1, 1], memory="shared"), "seeds"),
        (dict(seeds=[-1], memory="private"), "seeds"),
        (dict(seeds=3, memory="private"), "seeds"),
    ],
)
def test_bad_input_names_the_parameter(kwargs, parameter):
    with pytest.raises(ValueError, match=parameter):
        train_shared(CL1, progress=False, **kwargs)


def test_bad_config_is_rejected():
    with pytest.raises(ValueError, match="config"):
        train_shared({"name": "cl1"}, [0], progress=False)
