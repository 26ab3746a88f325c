"""Actor and critic: MLPs with ReLU, Glorot-uniform weights (paper IV-B)."""

from __future__ import annotations

import torch
from torch import nn


def mlp(sizes: list[int], out_act: nn.Module | None, generator: torch.Generator) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        lin = nn.Linear(a, b)
        nn.init.xavier_uniform_(lin.weight, generator=generator)
        nn.init.zeros_(lin.bias)
        layers.append(lin)
        if i < len(sizes) - 2:
            layers.append(nn.ReLU())
    if out_act is not None:
        layers.append(out_act)
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """obs -> hidden... -> action in [-1, 1] (tanh)."""

    def __init__(self, obs_dim: int, action_dim: int, hidden: tuple[int, ...], g: torch.Generator):
        super().__init__()
        self.net = mlp([obs_dim, *hidden, action_dim], nn.Tanh(), g)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(obs)


class Critic(nn.Module):
    """(obs, action) -> hidden... -> Q."""

    def __init__(self, obs_dim: int, action_dim: int, hidden: tuple[int, ...], g: torch.Generator):
        super().__init__()
        self.net = mlp([obs_dim + action_dim, *hidden, 1], None, g)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, action], dim=-1)).squeeze(-1)
