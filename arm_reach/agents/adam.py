"""Adam through torch's fused kernel (`torch._fused_adam_`, the kernel behind
`torch.optim.Adam(fused=True)`), without `torch.optim`'s per-step Python bookkeeping: on the
project machine that bookkeeping cost about 0.4 ms a step, half of a whole DDPG update of
these small networks (docs/PERFORMANCE.md). Same arithmetic as torch.optim.Adam
(tests/test_ddpg.py checks it against an update written with torch.optim and autograd).

Parameters are stacked over M members (leading axis). The kernel runs on per-member views, so
every member has its own moments and its own step count, and a step may leave members out.
"""

from __future__ import annotations

import numpy as np
import torch


class FusedAdam:
    def __init__(self, params: list[torch.Tensor], lr: float, betas: tuple[float, float] = (
            0.9, 0.999), eps: float = 1e-8):
        self.params, self.lr, self.betas, self.eps = params, lr, betas, eps
        self.members = params[0].shape[0]
        self.exp_avg = [torch.zeros_like(p) for p in params]
        self.exp_avg_sq = [torch.zeros_like(p) for p in params]
        self.steps = torch.zeros(self.members, len(params), dtype=torch.float32,
                                 device=params[0].device)
        # per-member views, made once (in-place updates keep the storage)
        self._all = self._views(range(self.members))

    def _views(self, members) -> tuple[list, list, list, list]:
        n = len(self.params)
        return ([t[i] for i in members for t in self.params],
                [t[i] for i in members for t in self.exp_avg],
                [t[i] for i in members for t in self.exp_avg_sq],
                [self.steps[i, j] for i in members for j in range(n)])

    @torch.no_grad()
    def step(self, grads: list[torch.Tensor], mask: np.ndarray | None = None) -> None:
        """One Adam step for every member, or only those where `mask` is true."""
        if mask is None:
            members, (params, avg, avg_sq, steps) = range(self.members), self._all
        else:
            members = np.flatnonzero(mask).tolist()
            params, avg, avg_sq, steps = self._views(members)
        grads = [g[i] for i in members for g in grads]
        torch._foreach_add_(steps, 1.0)
        torch._fused_adam_(params, grads, avg, avg_sq, [], steps, lr=self.lr,
                           beta1=self.betas[0], beta2=self.betas[1], weight_decay=0.0,
                           eps=self.eps, amsgrad=False, maximize=False)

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
