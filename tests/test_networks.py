import math

import pytest
import torch

from dqn_lessons.networks import QNetwork


def make(seed=0, **kwargs):
    return QNetwork(4, 2, generator=torch.Generator().manual_seed(seed), **kwargs)


def test_shapes_and_layers():
    net = make(hidden_sizes=(64, 64, 64))
    linears = [m for m in net.modules() if isinstance(m, torch.nn.Linear)]
    assert [(m.in_features, m.out_features) for m in linears] == [
        (4, 64),
        (64, 64),
        (64, 64),
        (64, 2),
    ]
    assert net(torch.zeros(5, 4)).shape == (5, 2)


def test_same_generator_seed_same_weights_and_global_rng_untouched():
    torch.manual_seed(123)
    before = torch.rand(1)
    torch.manual_seed(123)
    a, b = make(seed=7), make(seed=7)
    after = torch.rand(1)
    assert torch.equal(before, after), "building a network consumed torch's global RNG"
    for pa, pb in zip(a.parameters(), b.parameters(), strict=True):
        assert torch.equal(pa, pb)
    c = make(seed=8)
    assert not torch.equal(next(a.parameters()), next(c.parameters()))


def test_he_uniform_bounds_and_zero_bias():
    net = make(hidden_sizes=(64,))
    first = net.layers[0]
    bound = math.sqrt(6 / 4)
    assert first.weight.abs().max() <= bound
    assert first.weight.abs().max() > 0.8 * bound
    assert torch.count_nonzero(first.bias) == 0


def test_torch_default_init_has_biases():
    net = make(init="torch_default")
    assert torch.count_nonzero(net.layers[0].bias) > 0


def test_bad_input():
    with pytest.raises(ValueError, match="init"):
        make(init="xavier")
    with pytest.raises(ValueError, match="generator"):
        QNetwork(4, 2)
