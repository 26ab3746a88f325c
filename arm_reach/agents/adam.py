"""Adam for parameters stacked over M members (leading axis), written as plain tensor
operations so that `torch.compile` fuses the whole optimiser step into a few loops
(docs/PERFORMANCE.md). Same arithmetic as torch.optim.Adam (tests/test_ddpg.py checks it
against an update written with torch.optim and autograd).

Every member has its own moments and its own step counts, and a step may leave members out:
a member whose mask is 0 keeps its parameters, moments and step counts exactly.

The bias corrections' powers beta^t are read from a table of the C library's `powf`, the
values that the C update computes and that the compiled update computed before the table, with
two `powf` calls for every 8 parameters: the two Adam loops were 42 % of the compiled
[400, 400] update (docs/PERFORMANCE.md, session 16). torch's own vectorised pow differs from
`powf` in the last bit at some t, so the table keeps the arithmetic the compiled update had,
but for one loop: where a parameter is one number per member (the critic's output bias), a
group's compiled update took the vectorised pow, and its members' runs parted from their runs
alone; with the table they are the same (docs/RESULTS.md, session 17).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
import torch

BETAS = (0.9, 0.999)


@functools.cache
def _powf() -> Callable[[float, float], float] | None:
    """The C library's float powf (the process's own symbols first, then libm), or None."""
    for name in (None, ctypes.util.find_library("m")):
        try:
            powf = ctypes.CDLL(name).powf
        except (OSError, AttributeError, TypeError):  # no such library, symbol, or CDLL(None)
            continue
        powf.restype, powf.argtypes = ctypes.c_float, [ctypes.c_float, ctypes.c_float]
        return powf
    return None


@functools.cache
def _powers(base: float) -> np.ndarray:
    """base^t in float32 for t = 0, 1, ... up to the first t where it is 0 (and stays 0, the
    powers falling): 988 values for 0.9, 103,923 for 0.999. From the C library's `powf`, or,
    where there is none to load, numpy's float32 power (which may differ in the last bit)."""
    powf = _powf() or (lambda b, t: float(np.power(np.float32(b), np.float32(t))))
    b, out = np.float32(base), [1.0]
    while out[-1] != 0:
        out.append(powf(b, float(len(out))))
    return np.array(out, np.float32)


@functools.cache
def power_table(betas: tuple[float, ...], device: str) -> torch.Tensor:
    """(len(betas), T): row i holds betas[i]^t for t = 0 .. T - 1 (zero from where it
    underflows on). Built once per process and device (0.15 s, the C library called 105,000
    times through ctypes)."""
    rows = [_powers(b) for b in betas]
    table = np.zeros((len(rows), max(len(r) for r in rows)), np.float32)
    for row, r in zip(table, rows):
        row[:len(r)] = r
    return torch.from_numpy(table).to(device)


class AdamState(NamedTuple):
    exp_avg: list[torch.Tensor]
    exp_avg_sq: list[torch.Tensor]
    steps: torch.Tensor  # (M, number of parameter tensors), float
    # power_table(BETAS, device): not state, and not saved; held here so that the compiled
    # update takes it as an input, and never traces the cached ctypes calls that build it
    powers: torch.Tensor

    @staticmethod
    def zeros(params: list[torch.Tensor]) -> AdamState:
        device = params[0].device
        return AdamState([torch.zeros_like(p) for p in params],
                         [torch.zeros_like(p) for p in params],
                         torch.zeros(params[0].shape[0], len(params), device=device),
                         power_table(BETAS, str(device)))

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
              mask: torch.Tensor, lr: float, eps: float = 1e-8) -> None:
    """One Adam step (betas `BETAS`), in place, for the members where `mask` (shape (M,), 0 or
    1) is 1."""
    beta1, beta2 = BETAS
    state.steps.add_(mask.unsqueeze(1))
    # beta^t for t = max(steps, 1) (a member never stepped has t = 0), from the table
    t = state.steps.clamp(min=1.0, max=state.powers.shape[1] - 1).long()
    bias1, bias2 = 1.0 - state.powers[0][t], 1.0 - state.powers[1][t]
    for j, (p, g, m, v) in enumerate(zip(params, grads, state.exp_avg, state.exp_avg_sq)):
        per_member = (-1,) + (1,) * (p.ndim - 1)
        on = mask.view(per_member)
        m.lerp_(g, (1.0 - beta1) * on)
        v.mul_(1.0 - (1.0 - beta2) * on).addcmul_(g, g * on, value=1.0 - beta2)
        step_size = on * lr / bias1[:, j].view(per_member)
        denom = v.sqrt() / torch.sqrt(bias2[:, j]).view(per_member) + eps
        p.sub_(step_size * m / denom)
