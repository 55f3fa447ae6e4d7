import os
from dataclasses import replace

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dqn_lessons.agent import DQNAgent, torch_threads
from dqn_lessons.batched import _MALLOC_TRIM, BatchedQNetwork, _BatchedLearner, train_many
from dqn_lessons.config import (
    BEYOND_CARTPOLE_CONFIGS,
    BEYOND_CONFIGS,
    PAPER_CONFIGS,
    PAPER_TEXT_CONFIGS,
    DQNConfig,
)
from dqn_lessons.memory import Batch

TINY = dict(episodes=10**6, max_steps=1500, learning_starts=200, memory_size=400)


def random_batch(rng, n=64, state_dim=4, n_actions=2, terminal=0.2):
    """A batch of random transitions (CartPole's shapes unless told), every reward 1."""
    return Batch(
        states=rng.normal(size=(n, state_dim)).astype(np.float32),
        actions=rng.integers(0, n_actions, size=n).astype(np.int64),
        rewards=np.ones(n, dtype=np.float32),
        next_states=rng.normal(size=(n, state_dim)).astype(np.float32),
        terminated=(rng.random(n) < terminal).astype(np.float32),
        indices=np.arange(n),
    )


def test_batched_forward_equals_each_network():
    agents = [DQNAgent(4, 2, DQNConfig(), np.random.default_rng(s)) for s in range(3)]
    net = BatchedQNetwork([a.online for a in agents])
    x = torch.randn(3, 10, 4, generator=torch.Generator().manual_seed(0))
    out = net(x)
    for i, agent in enumerate(agents):
        torch.testing.assert_close(out[i], agent.online(x[i]))


@pytest.mark.parametrize("per_seed_start", [False, True], ids=["fused-adam", "slice-adam"])
@pytest.mark.parametrize(
    "config",
    [DQNConfig(), DQNConfig(target_update=2), DQNConfig(target_update=2, double_dqn=True)],
    ids=["paper", "target", "double"],
)
def test_batched_learning_steps_equal_separate_steps(config, per_seed_start):
    seeds = range(4)
    singles = [DQNAgent(4, 2, config, np.random.default_rng(s)) for s in seeds]
    learner = _BatchedLearner(
        [DQNAgent(4, 2, config, np.random.default_rng(s)) for s in seeds],
        config,
        per_seed_start=per_seed_start,
    )
    rng = np.random.default_rng(9)
    for _ in range(5):  # Adam's moments, and the target copies at steps 2 and 4 (not only once)
        batches = [random_batch(rng) for _ in seeds]
        expected = [agent.learn(b) for agent, b in zip(singles, batches, strict=True)]
        losses = learner.learn(batches)
        np.testing.assert_allclose(losses, expected, rtol=1e-5)
    for i, agent in enumerate(singles):
        copy = DQNAgent(4, 2, config, np.random.default_rng(100))
        learner.online.copy_into(i, copy.online)
        for pa, pb in zip(agent.online.parameters(), copy.online.parameters(), strict=True):
            torch.testing.assert_close(pa, pb, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("per_seed_start", [False, True], ids=["fused-adam", "slice-adam"])
@pytest.mark.parametrize("target_update", [0, 2])
def test_dropping_finished_seeds_changes_nothing_for_the_others(target_update, per_seed_start):
    config = DQNConfig(target_update=target_update)
    singles = [DQNAgent(4, 2, config, np.random.default_rng(s)) for s in range(3)]
    learner = _BatchedLearner(
        [DQNAgent(4, 2, config, np.random.default_rng(s)) for s in range(3)],
        config,
        per_seed_start=per_seed_start,
    )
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
@pytest.mark.timeout(1200)  # about a minute alone; far longer beside the lessons on 2 cores
def test_batched_plain_dqn_learns():
    """cl1 clearly beats a random policy (≈ 22 steps) within 20 000 steps, seeds 0 and 1 (the
    shipped full runs of seeds 0-9 score 117-240 over the second half of their first 20 000
    steps)."""
    config = replace(PAPER_CONFIGS["cl1"], episodes=10**6, max_steps=20_000)
    results = train_many(config, [0, 1], progress=False)
    for r in results:
        late = r.scores[len(r.scores) // 2 :]
        assert late.mean() >= 100, f"seed {r.config.seed}: {late.mean():.0f}"


def test_batched_weighted_steps_equal_separate_weighted_steps():
    config = DQNConfig()
    singles = [DQNAgent(4, 2, config, np.random.default_rng(s)) for s in range(2)]
    learner = _BatchedLearner(
        [DQNAgent(4, 2, config, np.random.default_rng(s)) for s in range(2)], config
    )
    rng = np.random.default_rng(5)
    batches = [
        random_batch(rng)._replace(weights=rng.random(64).astype(np.float32)) for _ in range(2)
    ]
    expected = [agent.learn(b) for agent, b in zip(singles, batches, strict=True)]
    np.testing.assert_allclose(learner.learn(batches), expected, rtol=1e-5)
    for i, agent in enumerate(singles):
        np.testing.assert_allclose(
            learner.last_td_errors[i], agent.last_td_errors, rtol=1e-4, atol=1e-5
        )


# -- a seed's numbers never depend on its companions (every memory kind, both ε rules) -------

GROUPING_CONFIGS = {
    "uniform": PAPER_CONFIGS["cl1"],
    "quantile-rank": PAPER_CONFIGS["quant"],
    "quantile-width": replace(PAPER_CONFIGS["quant"], quantile_binning="width"),
    "cluster-uniform": replace(PAPER_CONFIGS["norm8"], weighting="uniform"),
    "cluster-normalised": PAPER_CONFIGS["norm8"],
    "cluster-reciprocal": PAPER_CONFIGS["rec4"],
    "cluster-state-distance": replace(PAPER_CONFIGS["norm4"], distance_on="state"),
    "cluster-target-network": BEYOND_CONFIGS["norm8_double"],
    "prioritized": BEYOND_CONFIGS["per"],
    "modified-code-rule": PAPER_CONFIGS["modE"],
    "modified-text-rule": PAPER_TEXT_CONFIGS["modE_text"],
}


@pytest.mark.parametrize("kind", list(GROUPING_CONFIGS))
def test_a_seed_alone_equals_the_seed_in_any_group(kind):
    """The issue's example: norm8, 1500 steps, seeds 0-3 start learning at memory lengths
    1001, 951, 960, 967 — each must start on its own count, so seed 2 alone, with seed 0 and
    with all four gives the same scores, ε and losses, bitwise. Learning (and for the code rule
    the rise) is made to begin early enough to matter within the budget."""
    config = replace(GROUPING_CONFIGS[kind], episodes=10**6, max_steps=1500)
    if config.exploration == "modified":
        config = replace(config, epsilon_decay=0.01, learning_starts=300)
    alone = train_many(config, [2], progress=False)[0]
    for group in ([0, 2], [2, 0, 1, 3]):
        results = train_many(config, group, progress=False)
        together = results[group.index(2)]
        np.testing.assert_array_equal(together.scores, alone.scores)
        np.testing.assert_array_equal(together.epsilons, alone.epsilons)
        np.testing.assert_array_equal(together.losses, alone.losses)
        assert together.learning_started == alone.learning_started


def test_cluster_seeds_start_learning_at_different_steps():
    """Guard that the test above exercises the mixed phase: cluster memories of different
    seeds reach learning_starts at different steps (ring buffers: all at the same one)."""
    from dqn_lessons.envs import make_cartpole
    from dqn_lessons.seeding import as_generator, child_seed
    from dqn_lessons.train import build_memory

    starts = {}
    for name in ("cl1", "norm8"):
        config = PAPER_CONFIGS[name]
        firsts = []
        for seed in range(4):
            rng = as_generator(seed)
            env = make_cartpole()
            memory = build_memory(config, 4, rng)
            state, _ = env.reset(seed=child_seed(rng))
            step = 0
            while len(memory) < config.learning_starts:
                action = int(rng.integers(2))
                next_state, reward, terminated, truncated, _ = env.step(action)
                memory.add(state, action, reward, next_state, terminated)
                state = env.reset()[0] if terminated or truncated else next_state
                step += 1
            firsts.append(step)
        starts[name] = firsts
    assert len(set(starts["cl1"])) == 1
    assert len(set(starts["norm8"])) > 1


def test_slice_adam_is_adam():
    """With every slice stepping, SliceAdam follows torch's Adam (to rounding)."""
    from dqn_lessons.batched import SliceAdam

    gen = torch.Generator().manual_seed(0)
    a = torch.randn(3, 5, 4, generator=gen, requires_grad=True)
    b = a.detach().clone().requires_grad_(True)
    reference = torch.optim.Adam([a], lr=1e-3)
    ours = SliceAdam([b], lr=1e-3)
    for _ in range(5):
        grad = torch.randn(3, 5, 4, generator=gen)
        a.grad, b.grad = grad.clone(), grad.clone()
        reference.step()
        ours.step(torch.ones(3, dtype=torch.bool))
        torch.testing.assert_close(a, b, rtol=1e-6, atol=1e-7)


def test_slice_adam_leaves_masked_slices_untouched():
    from dqn_lessons.batched import SliceAdam

    p = torch.ones(2, 3, requires_grad=True)
    opt = SliceAdam([p], lr=0.1)
    p.grad = torch.ones(2, 3)
    opt.step(torch.tensor([True, False]))
    assert (p[1] == 1).all() and (p[0] < 1).all()
    assert opt.steps.tolist() == [1.0, 0.0]
    assert (opt.exp_avg[0][1] == 0).all()


@settings(max_examples=25, deadline=None)
@given(
    masks=st.lists(st.lists(st.booleans(), min_size=4, max_size=4), min_size=1, max_size=12),
    lr=st.sampled_from([1e-3, 6.3e-4, 4e-3]),
    seed=st.integers(0, 2**16),
)
def test_slice_adam_in_place_path_is_bitwise_the_masked_one(masks, lr, seed):
    from dqn_lessons.batched import SliceAdam

    gen = torch.Generator().manual_seed(seed)
    shapes = [(4, 6, 256), (4, 1, 256), (4, 256, 16), (4, 1, 16)]  # lesson 10's layers, 4 seeds
    ours_params = [torch.randn(shape, generator=gen) for shape in shapes]
    ref_params = [p.clone() for p in ours_params]
    ours, ref = SliceAdam(ours_params, lr=lr), SliceAdam(ref_params, lr=lr)
    ref.in_place = False  # the masked update on every step: the shipped runs were made with it
    for row in masks + [[True] * 4] * 3:  # always some all-True steps: the in-place path
        mask = torch.tensor(row)
        for a, b in zip(ours_params, ref_params, strict=True):
            a.grad = torch.randn(a.shape, generator=gen) * 10.0 ** float(torch.randint(-4, 2, ()))
            b.grad = a.grad.clone()
        ours.step(mask)
        ref.step(mask)
        for a, b in zip(
            ours_params + ours.exp_avg + ours.exp_avg_sq,
            ref_params + ref.exp_avg + ref.exp_avg_sq,
            strict=True,
        ):
            assert torch.equal(a, b)


@settings(max_examples=25, deadline=None)
@given(
    masks=st.lists(st.lists(st.booleans(), min_size=3, max_size=3), min_size=1, max_size=12),
    lr=st.sampled_from([1e-3, 6.3e-4, 4e-3]),
    seed=st.integers(0, 2**16),
)
def test_fused_slice_adam_gives_each_slice_torchs_fused_adam_bitwise(masks, lr, seed):
    """Each slice of FusedSliceAdam follows torch.optim.Adam(fused=True) run on that slice's
    own steps, bit for bit, and a masked-out slice keeps its weights, moments and count."""
    from dqn_lessons.batched import FusedSliceAdam

    gen = torch.Generator().manual_seed(seed)
    shapes = [(3, 4, 64), (3, 1, 64), (3, 64, 64), (3, 1, 64), (3, 64, 2), (3, 1, 16)]
    ours_params = [torch.randn(shape, generator=gen) for shape in shapes]
    # one torch Adam per slice, on that slice alone: what the seed would get on its own
    alone = [[p[i].clone().requires_grad_(True) for p in ours_params] for i in range(3)]
    references = [torch.optim.Adam(params, lr=lr, fused=True) for params in alone]
    ours = FusedSliceAdam(ours_params, lr=lr)
    for row in masks:
        grads = [torch.randn(shape, generator=gen) for shape in shapes]
        for p, g in zip(ours_params, grads, strict=True):
            p.grad = g.clone()
        ours.step(torch.tensor(row))
        for i, stepping in enumerate(row):
            if stepping:
                for q, g in zip(alone[i], grads, strict=True):
                    q.grad = g[i].clone()
                references[i].step()
    for i in range(3):
        assert float(ours.steps[i]) == sum(row[i] for row in masks)
        for j, q in enumerate(alone[i]):
            assert torch.equal(ours_params[j][i], q.detach())
            state = references[i].state.get(q)
            exp_avg = state["exp_avg"] if state else torch.zeros_like(q)
            assert torch.equal(ours.exp_avg[j][i], exp_avg)


def test_fused_slice_adam_reset_starts_a_slice_afresh():
    from dqn_lessons.batched import FusedSliceAdam, SliceAdam

    for adam in (FusedSliceAdam, SliceAdam):
        p = torch.ones(2, 1, 16)
        opt = adam([p], lr=0.1)
        p.grad = torch.ones(2, 1, 16)
        opt.step(torch.tensor([True, True]))
        opt.reset(1)
        assert [float(s) for s in opt.steps] == [1.0, 0.0]
        assert (opt.exp_avg[0][1] == 0).all() and (opt.exp_avg_sq[0][1] == 0).all()
        assert (opt.exp_avg[0][0] != 0).all()


REFILL_CONFIGS = {
    **GROUPING_CONFIGS,
    "target-network": BEYOND_CONFIGS["cl1_target"],
    "double-dqn": BEYOND_CONFIGS["cl1_double"],
}


@pytest.mark.parametrize("kind", list(REFILL_CONFIGS))
def test_a_seed_that_takes_a_finished_seeds_slot_trains_as_in_a_full_group(kind, monkeypatch):
    """slots=2 over five seeds: three seeds join a running group, at different steps, while
    the others learn; each seed's scores, ε, losses, steps and final weights are bitwise those
    of the group that started all five together."""
    config = replace(REFILL_CONFIGS[kind], episodes=40, max_steps=2500, learning_starts=300)
    if config.exploration == "modified":
        config = replace(config, epsilon_decay=0.01)
    together = train_many(config, [0, 1, 2, 3, 4], progress=False)
    joined = []
    real_replace = _BatchedLearner.replace
    monkeypatch.setattr(
        _BatchedLearner,
        "replace",
        lambda self, i, agent: (joined.append(i), real_replace(self, i, agent)),
    )
    refilled = train_many(config, [0, 1, 2, 3, 4], progress=False, slots=2)
    assert len(joined) == 3  # seeds 2, 3 and 4 each took a finished seed's slot
    for a, b in zip(together, refilled, strict=True):
        np.testing.assert_array_equal(b.scores, a.scores)
        np.testing.assert_array_equal(b.epsilons, a.epsilons)
        np.testing.assert_array_equal(b.losses, a.losses)
        assert (b.steps, b.learning_started) == (a.steps, a.learning_started)
        for p, q in zip(a.agent.online.parameters(), b.agent.online.parameters(), strict=True):
            assert torch.equal(p, q)


def test_each_seed_that_joins_gets_its_own_step_budget():
    config = replace(PAPER_CONFIGS["cl1"], episodes=10**6, max_steps=700, learning_starts=300)
    results = train_many(config, [0, 1, 2], progress=False, slots=1)
    assert [r.steps for r in results] == [700, 700, 700]
    alone = train_many(config, [2], progress=False)[0]
    np.testing.assert_array_equal(results[2].scores, alone.scores)


def test_bad_slots():
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="slots"):
            train_many(PAPER_CONFIGS["cl1"], [0], progress=False, slots=bad)
    with pytest.raises(ValueError, match="adam must be one of"):
        _BatchedLearner([], DQNConfig(), adam="sgd")


# -- lesson 10's settings: Huber, clipping, several gradient steps, linear ε, other tasks -------


def test_batched_clipping_is_each_seeds_own_clipping():
    config = DQNConfig(max_grad_norm=0.05, loss="huber")
    seeds = range(3)
    singles = [DQNAgent(4, 2, config, np.random.default_rng(s)) for s in seeds]
    learner = _BatchedLearner(
        [DQNAgent(4, 2, config, np.random.default_rng(s)) for s in seeds], config
    )
    rng = np.random.default_rng(4)
    for _ in range(3):
        batches = [random_batch(rng)._replace(rewards=np.full(64, 50.0, np.float32)) for _ in seeds]
        expected = [agent.learn(b) for agent, b in zip(singles, batches, strict=True)]
        np.testing.assert_allclose(learner.learn(batches), expected, rtol=1e-5)
    for i, agent in enumerate(singles):
        copy = DQNAgent(4, 2, config, np.random.default_rng(100))
        learner.online.copy_into(i, copy.online)
        for pa, pb in zip(agent.online.parameters(), copy.online.parameters(), strict=True):
            torch.testing.assert_close(pa, pb, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize(
    "name", ["acrobot_uniform", "mountaincar_per", "lunarlander_norm8_std", "lunarlander_quant"]
)
def test_a_lesson_10_seed_alone_equals_the_seed_in_any_group(name, small_zoo):
    config = small_zoo(name)
    alone = train_many(config, [2], progress=False)[0]
    assert alone.scores.dtype == np.float64 and len(alone.scores) > 0
    together = train_many(config, [0, 2, 1], progress=False)[1]
    np.testing.assert_array_equal(together.scores, alone.scores)
    np.testing.assert_array_equal(together.epsilons, alone.epsilons)
    np.testing.assert_array_equal(together.losses, alone.losses)


def _lunar_batch(rng, n=128):
    """LunarLander's shapes, rewards of ±100 as its crashes and landings give."""
    batch = random_batch(rng, n, state_dim=8, n_actions=4, terminal=0.1)
    return batch._replace(rewards=(100 * rng.normal(size=n)).astype(np.float32))


@pytest.mark.parametrize("group", [4, 5, 7, 8, 10])
def test_a_clipped_step_on_lunar_landers_network_is_the_same_in_any_group(group):
    """Found on LunarLander (results/slow_per_fresh/README.md): with 4-7 seeds, torch summed
    some seeds' squared gradients (mostly the first four) in another order than a seed alone,
    so the scale of a clipped step, and then the whole run, depended on the group. Here every
    step is clipped (norms ≈ 0.3 against max_grad_norm 0.1), on lesson 10's 8-256-256-4 network.
    Fails for groups of 4, 5 and 7 with the stacked reduction of 3d13866."""
    config = replace(BEYOND_CARTPOLE_CONFIGS["lunarlander_uniform"], max_grad_norm=0.1)
    with torch_threads(1):  # as train_many runs; with 2 threads torch splits work by group
        _clipped_steps_match(config, group)


def _clipped_steps_match(config, group):
    seeds = range(group)
    together = _BatchedLearner(
        [DQNAgent(8, 4, config, np.random.default_rng(s)) for s in seeds], config
    )
    alone = [
        _BatchedLearner([DQNAgent(8, 4, config, np.random.default_rng(s))], config) for s in seeds
    ]
    rng = np.random.default_rng(group)
    for _ in range(3):
        batches = [_lunar_batch(rng) for _ in seeds]
        losses = together.learn(batches)
        for i, learner in enumerate(alone):
            assert learner.learn([batches[i]])[0] == losses[i]
    for i, learner in enumerate(alone):
        for mine, theirs in zip(
            learner.online.parameters(), together.online.parameters(), strict=True
        ):
            assert torch.equal(mine[0], theirs[i]), f"seed {i} of {group}"


def test_train_many_trims_the_heap_every_trim_every_steps(monkeypatch):
    """train_many hands the C heap's free pages back every TRIM_EVERY steps of the group (on
    LunarLander the heap otherwise grew until the machine ran out of memory), and trimming
    changes no number."""
    import dqn_lessons.batched as batched

    config = replace(PAPER_CONFIGS["cl1"], **TINY)
    monkeypatch.setattr(batched, "TRIM_EVERY", 100)
    trimmed = train_many(config, [0, 1], progress=False)  # glibc's malloc_trim, 15 times
    calls = []  # the same run again, with the trim replaced by a counter that releases nothing
    monkeypatch.setattr(batched, "release_free_memory", lambda: calls.append(1) or True)
    untrimmed = train_many(config, [0, 1], progress=False)
    assert len(calls) == TINY["max_steps"] // 100
    for a, b in zip(trimmed, untrimmed, strict=True):
        np.testing.assert_array_equal(a.scores, b.scores)
        np.testing.assert_array_equal(a.losses, b.losses)


@pytest.mark.skipif(
    _MALLOC_TRIM is None or not os.path.exists("/proc/self/statm"),
    reason="needs glibc's malloc_trim and Linux's /proc/self/statm",
)
def test_release_free_memory_gives_freed_heap_pages_back_to_the_system():
    """16 MB freed inside the heap (a live block above it stops glibc's own trim at the top)
    stay in the process until release_free_memory hands them back."""
    import ctypes

    from dqn_lessons.batched import release_free_memory

    libc = ctypes.CDLL(None)
    libc.malloc.restype, libc.malloc.argtypes = ctypes.c_void_p, [ctypes.c_size_t]
    libc.free.argtypes = [ctypes.c_void_p]
    page = os.sysconf("SC_PAGE_SIZE")

    def resident() -> int:
        with open("/proc/self/statm") as statm:
            return int(statm.read().split()[1]) * page

    size = 64 * 1024  # below glibc's mmap threshold: these live in the heap
    blocks = [libc.malloc(size) for _ in range(256)]
    for block in blocks:
        ctypes.memset(block, 1, size)  # touch every page, so that it is resident
    above = libc.malloc(size)
    try:
        for block in blocks:
            libc.free(block)
        before = resident()
        assert release_free_memory() is True
        assert before - resident() >= 8 * 2**20
    finally:
        libc.free(above)


def test_release_free_memory_calls_malloc_trim_0_and_says_what_it_returned(monkeypatch):
    import dqn_lessons.batched as batched

    calls = []
    for returned, expected in ((1, True), (0, False)):
        monkeypatch.setattr(batched, "_MALLOC_TRIM", lambda pad, r=returned: calls.append(pad) or r)
        assert batched.release_free_memory() is expected
    assert calls == [0, 0]
    monkeypatch.setattr(batched, "_MALLOC_TRIM", None)  # no malloc_trim in the C library
    assert batched.release_free_memory() is False


# -- each piece of the batched update, against single networks computed by hand ----------------


def textbook_loss(net, batch, gamma, target_net=None, double=False):
    """One seed's DQN loss with plain torch (two forwards; no package function)."""
    s, s2 = torch.from_numpy(batch.states), torch.from_numpy(batch.next_states)
    with torch.no_grad():
        values = net(s2) if target_net is None else target_net(s2)
        if double:
            next_value = values.gather(1, net(s2).argmax(1, keepdim=True)).squeeze(1)
        else:
            next_value = values.max(1).values
        y = (
            torch.from_numpy(batch.rewards)
            + gamma * (1 - torch.from_numpy(batch.terminated)) * next_value
        )
    q = net(s).gather(1, torch.from_numpy(batch.actions).unsqueeze(1)).squeeze(1)
    return torch.mean((q - y) ** 2)


def seed_networks(learner, network, n, state_dim=4, n_actions=2):
    """Slice i of a stacked network as a single QNetwork, for i < n."""
    copies = []
    for i in range(n):
        single = DQNAgent(state_dim, n_actions, DQNConfig(), np.random.default_rng(100)).online
        network.copy_into(i, single)
        copies.append(single)
    return copies


@pytest.mark.parametrize("per_seed_start", [False, True], ids=["fused-adam", "slice-adam"])
def test_each_seeds_gradient_reaches_adam_clipped_to_max_grad_norm(per_seed_start):
    """Per seed, the norm of the gradient the optimiser steps with is min(norm, max_grad_norm),
    the norm computed here from that seed's network alone."""
    config = DQNConfig(max_grad_norm=50.0)  # the three seeds' norms: ≈ 4500, 23 and 490
    learner = _BatchedLearner(
        [DQNAgent(4, 2, config, np.random.default_rng(s)) for s in range(3)],
        config,
        per_seed_start=per_seed_start,
    )
    rng = np.random.default_rng(8)
    batches = [
        random_batch(rng)._replace(rewards=np.full(64, reward, np.float32))
        for reward in (500.0, 0.0, 50.0)
    ]
    unclipped = []
    for net, batch in zip(seed_networks(learner, learner.online, 3), batches, strict=True):
        textbook_loss(net, batch, config.gamma).backward()
        unclipped.append(float(torch.sqrt(sum((p.grad**2).sum() for p in net.parameters()))))
    seen, step = [], learner.optimizer.step

    def noting_step(*args, **kwargs):
        grads = [p.grad for p in learner.online.parameters()]
        squares = sum((g.double() ** 2).flatten(1).sum(1) for g in grads)
        seen.append(squares.sqrt().tolist())
        return step(*args, **kwargs)

    learner.optimizer.step = noting_step
    learner.learn(batches)
    expected = [min(norm, config.max_grad_norm) for norm in unclipped]
    assert max(unclipped) > 10 * config.max_grad_norm  # some seeds are clipped...
    assert min(unclipped) < config.max_grad_norm  # ... and one is not
    np.testing.assert_allclose(seen, [expected], rtol=1e-4)


@pytest.mark.parametrize("per_seed_start", [False, True], ids=["fused-adam", "slice-adam"])
def test_batched_double_dqn_values_each_seeds_online_choice_with_its_target(per_seed_start):
    config = DQNConfig(target_update=100, double_dqn=True)
    learner = _BatchedLearner(
        [DQNAgent(4, 2, config, np.random.default_rng(s)) for s in range(3)],
        config,
        per_seed_start=per_seed_start,
    )
    generator = torch.Generator().manual_seed(1)
    with torch.no_grad():  # a target network that differs from the online one
        for p in learner.target.parameters():
            p.add_(torch.randn(p.shape, generator=generator))
    onlines = seed_networks(learner, learner.online, 3)
    targets = seed_networks(learner, learner.target, 3)
    rng = np.random.default_rng(2)
    batches = [random_batch(rng) for _ in range(3)]
    double = [
        float(textbook_loss(o, b, config.gamma, t, double=True))
        for o, t, b in zip(onlines, targets, batches, strict=True)
    ]
    plain = [
        float(textbook_loss(o, b, config.gamma, t))
        for o, t, b in zip(onlines, targets, batches, strict=True)
    ]
    assert all(abs(d - p) > 1e-3 for d, p in zip(double, plain, strict=True))
    np.testing.assert_allclose(learner.learn(batches), double, rtol=1e-5)
