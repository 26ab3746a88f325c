"""Adam for parameters stacked over M members (leading axis), written as plain tensor
operations so that `torch.compile` fuses the whole optimiser step into a few loops
(docs/PERFORMANCE.md). Same arithmetic as torch.optim.Adam (tests/test_ddpg.py checks it
against an update written with torch.optim and autograd).

Every member has its own moments and its own step counts, and a step may leave members out:
a member whose mask is 0 keeps its parameters, moments and step counts exactly.
"""

from __future__ import annotations

from typing import NamedTuple

import torch


class AdamState(NamedTuple):
    exp_avg: list[torch.Tensor]
    exp_avg_sq: list[torch.Tensor]
    steps: torch.Tensor  # (M, number of parameter tensors), float

    @staticmethod
    def zeros(params: list[torch.Tensor]) -> AdamState:
        return AdamState([torch.zeros_like(p) for p in params],
                         [torch.zeros_like(p) for p in params],
                         torch.zeros(params[0].shape[0], len(params), device=params[0].device))

    def state_dict(self, member: int | None = None) -> dict:
        """All members, or one member's state shaped as a one-member optimiser's."""
        sl = slice(None) if member is None else slice(member, member + 1)
        return {"exp_avg": [t[sl].cpu().clone() for t in self.exp_avg],
                "exp_avg_sq": [t[sl].cpu().clone() for t in self.exp_avg_sq],
                "steps": self.steps[sl].cpu().clone()}

    @torch.no_grad()
    def load_state_dict(self, d: dict, member: int | None = None) -> None:
        sl = slice(None) if member is None else slice(member, member + 1)
        for name in ("exp_avg", "exp_avg_sq"):
            mine = [t[sl] for t in getattr(self, name)]
            if len(d[name]) != len(mine) or any(a.shape != b.shape for a, b in zip(d[name], mine)):
                raise ValueError(f"optimiser state {name!r} does not match this agent's shape")
            for a, b in zip(mine, d[name]):
                a.copy_(b)
        if d["steps"].shape != self.steps[sl].shape:
            raise ValueError("optimiser step counts do not match this agent's shape")
        self.steps[sl] = d["steps"]


def adam_step(params: list[torch.Tensor], grads: list[torch.Tensor], state: AdamState,
              mask: torch.Tensor, lr: float, betas: tuple[float, float] = (0.9, 0.999),
              eps: float = 1e-8) -> None:
    """One Adam step, in place, for the members where `mask` (shape (M,), 0 or 1) is 1."""
    beta1, beta2 = betas
    state.steps.add_(mask.unsqueeze(1))
    for j, (p, g, m, v) in enumerate(zip(params, grads, state.exp_avg, state.exp_avg_sq)):
        per_member = (-1,) + (1,) * (p.ndim - 1)
        on = mask.view(per_member)
        t = state.steps[:, j].clamp(min=1.0).view(per_member)  # a member never stepped: t = 0
        m.lerp_(g, (1.0 - beta1) * on)
        v.mul_(1.0 - (1.0 - beta2) * on).addcmul_(g, g * on, value=1.0 - beta2)
        step_size = on * lr / (1.0 - beta1 ** t)
        denom = v.sqrt() / torch.sqrt(1.0 - beta2 ** t) + eps
        p.sub_(step_size * m / denom)
