import copy
from dataclasses import replace

import numpy as np
import pytest
import torch

from dqn_lessons.agent import DQNAgent, torch_threads
from dqn_lessons.config import DQNConfig
from dqn_lessons.memory import Batch


def make_batch(rng, n=64, terminated_fraction=0.2):
    return Batch(
        states=rng.normal(size=(n, 4)).astype(np.float32),
        actions=rng.integers(0, 2, size=n).astype(np.int64),
        rewards=np.ones(n, dtype=np.float32),
        next_states=rng.normal(size=(n, 4)).astype(np.float32),
        terminated=(rng.random(n) < terminated_fraction).astype(np.float32),
        indices=np.arange(n, dtype=np.int64),
        weights=None,
    )


def reference_loss(net, batch, gamma, target_net=None, double=False):
    """The DQN loss written out with two separate forwards (the textbook way)."""
    s, s2 = torch.from_numpy(batch.states), torch.from_numpy(batch.next_states)
    with torch.no_grad():
        if target_net is None:
            next_value = net(s2).max(1).values
        elif double:
            best = net(s2).argmax(1, keepdim=True)
            next_value = target_net(s2).gather(1, best).squeeze(1)
        else:
            next_value = target_net(s2).max(1).values
        y = (
            torch.from_numpy(batch.rewards)
            + gamma * (1 - torch.from_numpy(batch.terminated)) * next_value
        )
    q = net(s).gather(1, torch.from_numpy(batch.actions).unsqueeze(1)).squeeze(1)
    return torch.mean((q - y) ** 2)


@pytest.mark.parametrize(
    "config",
    [DQNConfig(), DQNConfig(target_update=10), DQNConfig(target_update=10, double_dqn=True)],
    ids=["paper", "target", "double"],
)
def test_learning_step_equals_textbook_step(config):
    rng = np.random.default_rng(0)
    agent = DQNAgent(4, 2, config, np.random.default_rng(1))
    batch = make_batch(rng)
    net = copy.deepcopy(agent.online)
    target = copy.deepcopy(agent.target) if agent.target is not None else None
    optimizer = torch.optim.Adam(net.parameters(), lr=config.learning_rate)
    expected = reference_loss(net, batch, config.gamma, target, config.double_dqn)
    optimizer.zero_grad()
    expected.backward()
    optimizer.step()

    loss = agent.learn(batch)
    assert loss == pytest.approx(float(expected.detach()), rel=1e-5)
    for pa, pb in zip(agent.online.parameters(), net.parameters(), strict=True):
        torch.testing.assert_close(pa, pb, rtol=1e-5, atol=1e-6)


def test_terminated_transitions_do_not_bootstrap():
    agent = DQNAgent(4, 2, DQNConfig(gamma=0.95), np.random.default_rng(0))
    batch = make_batch(np.random.default_rng(2), terminated_fraction=1.0)
    # with every transition terminated the target is the reward alone
    q = agent.q_values(batch.states)[np.arange(64), batch.actions]
    expected = np.mean((q - batch.rewards) ** 2)
    assert agent.learn(batch) == pytest.approx(expected, rel=1e-5)


def test_target_network_is_copied_every_target_update_steps():
    """After learning step k the target holds the online weights of step 3·⌊k/3⌋ (the initial
    weights before step 3): copied at steps 3, 6, 9, …, and left alone in between."""
    agent = DQNAgent(4, 2, DQNConfig(target_update=3), np.random.default_rng(0))
    rng = np.random.default_rng(1)
    online_after = [[p.detach().clone() for p in agent.online.parameters()]]  # after step k
    for k in range(1, 11):
        agent.learn(make_batch(rng))
        online_after.append([p.detach().clone() for p in agent.online.parameters()])
        expected = online_after[3 * (k // 3)]
        assert all(
            torch.equal(a, b) for a, b in zip(expected, agent.target.parameters(), strict=True)
        ), f"after learning step {k} the target should hold the weights of step {3 * (k // 3)}"
        assert k % 3 == 0 or not torch.equal(online_after[k][0], agent.target.layers[0].weight)


def test_act_greedy_and_random():
    agent = DQNAgent(4, 2, DQNConfig(), np.random.default_rng(0))
    state = np.array([0.01, 0.0, -0.02, 0.0], dtype=np.float32)
    greedy = int(np.argmax(agent.q_values(state)))
    assert all(agent.act(state, 0.0) == greedy for _ in range(20))
    actions = {agent.act(state, 1.0) for _ in range(100)}
    assert actions == {0, 1}


def test_same_seed_same_weights():
    a = DQNAgent(4, 2, DQNConfig(), np.random.default_rng(5))
    b = DQNAgent(4, 2, replace(DQNConfig(), name="other"), np.random.default_rng(5))
    for pa, pb in zip(a.online.parameters(), b.online.parameters(), strict=True):
        assert torch.equal(pa, pb)


def test_torch_threads_restores_setting():
    before = torch.get_num_threads()  # 1 under the test configuration (conftest.py)
    with torch_threads(before + 1):
        assert torch.get_num_threads() == before + 1
    assert torch.get_num_threads() == before
    with torch_threads(None):  # None leaves torch's setting alone
        assert torch.get_num_threads() == before


def test_importance_weights_weight_the_squared_errors():
    agent = DQNAgent(4, 2, DQNConfig(), np.random.default_rng(0))
    batch = make_batch(np.random.default_rng(3))
    weights = np.linspace(0.1, 1.0, 64).astype(np.float32)
    net = copy.deepcopy(agent.online)
    s, s2 = torch.from_numpy(batch.states), torch.from_numpy(batch.next_states)
    with torch.no_grad():
        y = (
            torch.from_numpy(batch.rewards)
            + 0.95 * (1 - torch.from_numpy(batch.terminated)) * net(s2).max(1).values
        )
    q = net(s).gather(1, torch.from_numpy(batch.actions).unsqueeze(1)).squeeze(1)
    expected = torch.mean(torch.from_numpy(weights) * (q - y) ** 2)
    loss = agent.learn(batch._replace(weights=weights))
    assert loss == pytest.approx(float(expected.detach()), rel=1e-5)
    np.testing.assert_allclose(agent.last_td_errors, (q - y).detach().numpy(), rtol=1e-5)


# -- Huber loss and gradient clipping (SB3's DQN, lesson 10) ------------------------------------

from dqn_lessons.agent import td_loss  # noqa: E402


def test_huber_loss_by_hand():
    errors = torch.tensor([0.0, 0.5, -1.0, 3.0, -4.0])
    np.testing.assert_allclose(td_loss(errors, "huber"), [0.0, 0.125, 0.5, 2.5, 3.5])
    np.testing.assert_allclose(td_loss(errors, "mse"), [0.0, 0.25, 1.0, 9.0, 16.0])
    with pytest.raises(ValueError, match="loss"):
        td_loss(errors, "l1")


def test_huber_agent_learns_on_the_huber_loss():
    rng = np.random.default_rng(0)
    batch = make_batch(rng)._replace(rewards=np.full(64, 30.0, dtype=np.float32))
    config = DQNConfig(loss="huber")
    agent = DQNAgent(4, 2, config, np.random.default_rng(1))
    before = copy.deepcopy(agent.online)
    loss = agent.learn(batch)
    # recompute the loss the agent minimised from the network it started with
    with torch.no_grad():
        q = before(torch.from_numpy(batch.states)).gather(
            1, torch.from_numpy(batch.actions)[:, None]
        )[:, 0]
        next_q = before(torch.from_numpy(batch.next_states)).max(dim=1).values
        target = (
            torch.from_numpy(batch.rewards)
            + 0.95 * (1 - torch.from_numpy(batch.terminated)) * next_q
        )
        expected = torch.nn.functional.smooth_l1_loss(q, target).item()
    assert loss == pytest.approx(expected, rel=1e-5)
    assert loss < np.mean((agent.last_td_errors.astype(np.float64)) ** 2)  # errors > 1: linear


def test_importance_weights_weight_the_huber_losses_with_a_target_network():
    """Lesson 10's prioritized replay: weights times the elementwise Huber loss, targets from
    the target network, and the unweighted errors kept for the priorities."""
    rng = np.random.default_rng(4)
    batch = make_batch(rng)._replace(rewards=rng.normal(0.0, 5.0, 64).astype(np.float32))
    config = DQNConfig(loss="huber", target_update=250, gamma=0.99)
    agent = DQNAgent(4, 2, config, np.random.default_rng(2))
    with torch.no_grad():  # a target network that differs from the online one
        for p in agent.target.parameters():
            p.add_(0.1)
    online, target = copy.deepcopy(agent.online), copy.deepcopy(agent.target)
    weights = np.linspace(0.05, 1.0, 64).astype(np.float32)
    with torch.no_grad():
        y = (
            torch.from_numpy(batch.rewards)
            + 0.99
            * (1 - torch.from_numpy(batch.terminated))
            * target(torch.from_numpy(batch.next_states)).max(1).values
        )
        q = online(torch.from_numpy(batch.states)).gather(
            1, torch.from_numpy(batch.actions).unsqueeze(1)
        )[:, 0]
        errors = q - y
        huber = torch.where(errors.abs() < 1, 0.5 * errors**2, errors.abs() - 0.5)
        expected = torch.mean(torch.from_numpy(weights) * huber).item()
    assert (errors.abs() > 1).any() and (errors.abs() < 1).any()  # both branches of Huber
    loss = agent.learn(batch._replace(weights=weights))
    assert loss == pytest.approx(expected, rel=1e-5)
    np.testing.assert_allclose(agent.last_td_errors, errors.numpy(), rtol=1e-5, atol=1e-6)


def test_gradient_clipping_limits_the_step():
    """With max_grad_norm the gradient that Adam sees is at most that long (plain SGD view:
    check the clipped gradient itself through clip_gradients)."""
    rng = np.random.default_rng(0)
    batch = make_batch(rng)._replace(rewards=np.full(64, 1000.0, dtype=np.float32))
    agent = DQNAgent(4, 2, DQNConfig(max_grad_norm=0.5), np.random.default_rng(1))
    agent.online.zero_grad()
    q = agent.online(torch.from_numpy(batch.states)).sum()
    (q * 1000).backward()
    unclipped = torch.sqrt(sum((p.grad**2).sum() for p in agent.online.parameters())).item()
    agent.clip_gradients()
    clipped = torch.sqrt(sum((p.grad**2).sum() for p in agent.online.parameters())).item()
    assert unclipped > 0.5 and clipped == pytest.approx(0.5, rel=1e-4)


# -- each piece of the update, against a result computed without the package's functions -------
# (issue 26: break each piece once on purpose and some test must fail; these are the tests that
# fail when clipping is dropped or when the target network picks a′ under Double DQN)

from dqn_lessons.agent import target_network_values  # noqa: E402


def gradient_norm(parameters) -> float:
    return float(torch.sqrt(sum((p.grad.double() ** 2).sum() for p in parameters)))


def record_gradient_norms(agent) -> list[float]:
    """Make the agent's optimiser note the L2 norm of the gradient it is given at each step."""
    seen, step = [], agent.optimizer.step

    def noting_step(*args, **kwargs):
        seen.append(gradient_norm(agent.online.parameters()))
        return step(*args, **kwargs)

    agent.optimizer.step = noting_step
    return seen


@pytest.mark.parametrize("target_update", [0, 5])
def test_adam_is_given_the_gradient_clipped_to_max_grad_norm(target_update):
    """The textbook loss's gradient, computed here with plain autograd, is far longer than 0.5;
    the gradient the agent's Adam steps with must be exactly 0.5 long — and a gradient shorter
    than max_grad_norm must reach Adam unchanged."""
    batch = make_batch(np.random.default_rng(0))._replace(rewards=np.full(64, 100.0, np.float32))
    for max_grad_norm, clipped in ((0.5, True), (1e6, False)):
        config = DQNConfig(max_grad_norm=max_grad_norm, target_update=target_update)
        agent = DQNAgent(4, 2, config, np.random.default_rng(1))
        net = copy.deepcopy(agent.online)
        reference_loss(net, batch, config.gamma, copy.deepcopy(agent.target)).backward()
        unclipped = gradient_norm(net.parameters())
        seen = record_gradient_norms(agent)
        agent.learn(batch)
        assert unclipped > 10.0
        expected = max_grad_norm if clipped else unclipped
        assert seen == [pytest.approx(expected, rel=1e-4)]


def test_clipping_changes_the_weights_as_clipping_by_hand_does():
    """Three steps with gradients of very different lengths: Adam's moments see the clipped
    gradients (scaled here by hand, min(1, max / (norm + 1e-6)) as torch's clip_grad_norm_)."""
    rng = np.random.default_rng(5)
    config = DQNConfig(max_grad_norm=1.0, learning_rate=0.01)
    agent = DQNAgent(4, 2, config, np.random.default_rng(2))
    net = copy.deepcopy(agent.online)
    optimizer = torch.optim.Adam(net.parameters(), lr=config.learning_rate)
    for reward in (1000.0, 0.01, 30.0):
        batch = make_batch(rng)._replace(rewards=np.full(64, reward, np.float32))
        optimizer.zero_grad()
        reference_loss(net, batch, config.gamma).backward()
        scale = min(1.0, config.max_grad_norm / (gradient_norm(net.parameters()) + 1e-6))
        for p in net.parameters():
            p.grad.mul_(scale)
        optimizer.step()
        agent.learn(batch)
    for pa, pb in zip(agent.online.parameters(), net.parameters(), strict=True):
        torch.testing.assert_close(pa, pb, rtol=1e-4, atol=1e-5)


class FixedQ(torch.nn.Module):
    """A "network" that gives every state the same Q-values (for hand-computed targets)."""

    def __init__(self, values):
        super().__init__()
        self.values = torch.tensor(values, dtype=torch.float32)

    def forward(self, states):
        return self.values.expand(*states.shape[:-1], len(self.values))


def test_target_network_values_by_hand():
    # the online network prefers a′ = 1; the target network values the actions 5, 0, 4
    online, target = FixedQ([1.0, 3.0, 2.0]), FixedQ([5.0, 0.0, 4.0])
    s2 = torch.zeros(2, 4)
    assert target_network_values(s2, online, target, double_dqn=True).tolist() == [0.0, 0.0]
    assert target_network_values(s2, online, target, double_dqn=False).tolist() == [5.0, 5.0]
    stacked = torch.zeros(3, 2, 4)  # (S, B, d): the batched learner's shape
    assert target_network_values(stacked, online, target, True).shape == (3, 2)
    assert (target_network_values(stacked, online, target, True) == 0.0).all()


def test_double_dqn_values_the_online_networks_choice_with_the_target_network():
    """With a target network that differs from the online one, the loss is the textbook
    Double-DQN loss (a′ = argmax of the online network, valued by the target), which differs
    from the plain target network's max on this batch."""
    batch = make_batch(np.random.default_rng(6))
    config = DQNConfig(target_update=100, double_dqn=True)
    agent = DQNAgent(4, 2, config, np.random.default_rng(3))
    generator = torch.Generator().manual_seed(0)
    with torch.no_grad():
        for p in agent.target.parameters():
            p.add_(torch.randn(p.shape, generator=generator))
    online, target = copy.deepcopy(agent.online), copy.deepcopy(agent.target)
    s2 = torch.from_numpy(batch.next_states)
    with torch.no_grad():
        online_choice = online(s2).argmax(1)
        assert (online_choice != target(s2).argmax(1)).any()  # the two networks disagree
    double = float(reference_loss(online, batch, config.gamma, target, double=True))
    plain = float(reference_loss(online, batch, config.gamma, target, double=False))
    assert abs(double - plain) > 1e-3
    assert agent.learn(batch) == pytest.approx(double, rel=1e-5)
