"""Adam on a fixed list of tensors through torch's fused kernel (`torch._fused_adam_`, the
kernel behind `torch.optim.Adam(fused=True)`), without `torch.optim`'s per-step Python
bookkeeping: on the project machine that bookkeeping cost about 0.4 ms a step, half of a whole
DDPG update of these small networks (docs/PERFORMANCE.md). Same arithmetic as torch.optim.Adam
(tests/test_ddpg.py checks it against an update written with torch.optim and autograd)."""

from __future__ import annotations

import torch


class FusedAdam:
    def __init__(self, params: list[torch.Tensor], lr: float, betas: tuple[float, float] = (
            0.9, 0.999), eps: float = 1e-8):
        self.params, self.lr, self.betas, self.eps = params, lr, betas, eps
        self.exp_avg = [torch.zeros_like(p) for p in params]
        self.exp_avg_sq = [torch.zeros_like(p) for p in params]
        self.steps = [torch.zeros((), dtype=torch.float32, device=p.device) for p in params]

    @torch.no_grad()
    def step(self, grads: list[torch.Tensor]) -> None:
        torch._foreach_add_(self.steps, 1.0)
        torch._fused_adam_(self.params, grads, self.exp_avg, self.exp_avg_sq, [], self.steps,
                           lr=self.lr, beta1=self.betas[0], beta2=self.betas[1],
                           weight_decay=0.0, eps=self.eps, amsgrad=False, maximize=False)

    def state_dict(self) -> dict:
        return {"exp_avg": [t.cpu().clone() for t in self.exp_avg],
                "exp_avg_sq": [t.cpu().clone() for t in self.exp_avg_sq],
                "steps": [t.cpu().clone() for t in self.steps]}

    @torch.no_grad()
    def load_state_dict(self, d: dict) -> None:
        for name in ("exp_avg", "exp_avg_sq", "steps"):
            mine = getattr(self, name)
            if len(d[name]) != len(mine) or any(a.shape != b.shape for a, b in zip(d[name], mine)):
                raise ValueError(f"optimiser state {name!r} does not match this agent's shape")
            for a, b in zip(mine, d[name]):
                a.copy_(b)
