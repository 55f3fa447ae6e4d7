"""The Q-network: a small multilayer perceptron from a state to one Q-value per action.

The paper (§III-B) uses 2 hidden layers of 64 ReLU units; its public code uses 3 and
He-uniform initial weights with zero biases (Keras' ``he_uniform``). Weights are drawn from
an explicit ``torch.Generator`` so that a seed fixes them; nothing touches torch's global RNG.

>>> import torch
>>> net = QNetwork(4, 2, hidden_sizes=(64, 64), generator=torch.Generator().manual_seed(0))
>>> net(torch.zeros(3, 4)).shape
torch.Size([3, 2])
"""

from __future__ import annotations

import math

import torch
from torch import nn

from .config import INITS
from .validation import check_choice

__all__ = ["QNetwork"]


class QNetwork(nn.Module):
    """MLP ``state_dim → hidden_sizes… → n_actions`` with ReLU between layers.

    Args:
        state_dim: size of the observation (CartPole: 4).
        n_actions: number of discrete actions (CartPole: 2).
        hidden_sizes: width of each hidden layer.
        init: ``"he_uniform"`` (U(±√(6/fan_in)) weights, zero biases — the paper's code) or
            ``"torch_default"`` (``nn.Linear``'s own scheme).
        generator: the source of the initial weights.

    Input ``(B, state_dim)`` float32, output ``(B, n_actions)`` float32.
    """

    def __init__(
        self,
        state_dim: int,
        n_actions: int,
        hidden_sizes: tuple[int, ...] = (64, 64),
        init: str = "he_uniform",
        generator: torch.Generator | None = None,
    ):
        super().__init__()
        check_choice("init", init, INITS)
        if generator is None:
            raise ValueError("generator must be a torch.Generator (randomness is injected)")
        sizes = (int(state_dim), *map(int, hidden_sizes), int(n_actions))
        layers: list[nn.Module] = []
        for i, (fan_in, fan_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
            # skip_init: build the layer without touching torch's global RNG, then fill it.
            linear = nn.utils.skip_init(nn.Linear, fan_in, fan_out)
            _initialise(linear, init, generator)
            layers.append(linear)
            if i < len(sizes) - 2:
                layers.append(nn.ReLU())
        self.layers = nn.Sequential(*layers)

    def forward(self, states: torch.Tensor) -> torch.Tensor:
        return self.layers(states)


def _initialise(linear: nn.Linear, init: str, generator: torch.Generator) -> None:
    with torch.no_grad():
        if init == "he_uniform":
            nn.init.kaiming_uniform_(linear.weight, nonlinearity="relu", generator=generator)
            linear.bias.zero_()
        else:
            nn.init.kaiming_uniform_(linear.weight, a=math.sqrt(5), generator=generator)
            bound = 1.0 / math.sqrt(linear.in_features)
            nn.init.uniform_(linear.bias, -bound, bound, generator=generator)
