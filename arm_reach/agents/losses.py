"""DDPG's losses and the soft target update, as pure functions."""

from __future__ import annotations

import torch


def critic_target(reward: torch.Tensor, terminal: torch.Tensor, next_q: torch.Tensor,
                  gamma: float) -> torch.Tensor:
    """y = r + gamma (1 - terminal) Q'(s', mu'(s')). A time-limit end is not terminal."""
    return reward + gamma * (1.0 - terminal) * next_q


def critic_loss(q: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Mean squared TD error over the batch (the last axis): one value per member."""
    return torch.mean((q - y) ** 2, dim=-1)


def actor_loss(q_of_policy: torch.Tensor) -> torch.Tensor:
    """Ascend Q(s, mu(s)): minimise its negative mean over the batch (the last axis)."""
    return -q_of_policy.mean(dim=-1)


@torch.no_grad()
def soft_update(target: list[torch.Tensor], source: list[torch.Tensor],
                tau: float | torch.Tensor) -> None:
    """theta' <- tau theta + (1 - tau) theta' for every pair of tensors; a tensor `tau` of
    shape (M,) gives each member (leading axis) its own rate."""
    for t, s in zip(target, source):
        t.lerp_(s, tau if isinstance(tau, float) else tau.view((-1,) + (1,) * (t.ndim - 1)))
