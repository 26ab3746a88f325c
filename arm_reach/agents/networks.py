"""Actor and critic MLPs for M independent members at once, with hand-written backward passes.

A network is a list of layers; layer l holds W_l of shape (M, in, out) and b_l of shape
(M, 1, out), so `torch.baddbmm` runs every member's layer in one call. Hidden layers use ReLU;
the actor's output uses tanh, the critic's none. Weights are Glorot-uniform, biases zero
(paper IV-B).

Why by hand: one DDPG update on these small networks costs a few MFLOP, and autograd's
per-operation bookkeeping costs more than the arithmetic (docs/PERFORMANCE.md). The backward
passes below are checked against autograd in tests/test_networks.py.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import torch


class MLP(NamedTuple):
    weights: list[torch.Tensor]  # (M, in, out)
    biases: list[torch.Tensor]  # (M, 1, out)
    tanh_out: bool

    def params(self) -> list[torch.Tensor]:
        return [*self.weights, *self.biases]


def init_mlp(sizes: list[int], members: int, tanh_out: bool, generator: torch.Generator,
             device: torch.device | str = "cpu") -> MLP:
    weights, biases = [], []
    for fan_in, fan_out in zip(sizes[:-1], sizes[1:]):
        bound = math.sqrt(6.0 / (fan_in + fan_out))  # Glorot uniform
        w = (torch.rand(members, fan_in, fan_out, generator=generator) * 2 - 1) * bound
        weights.append(w.to(device))
        biases.append(torch.zeros(members, 1, fan_out, device=device))
    return MLP(weights, biases, tanh_out)


def forward(net: MLP, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
    """y = net(x) for x of shape (M, B, in); also the layer inputs, kept for `backward`."""
    inputs = []
    h = x
    last = len(net.weights) - 1
    for i, (w, b) in enumerate(zip(net.weights, net.biases)):
        inputs.append(h)
        # compiled, the bias add fuses into the next kernel, where baddbmm would first copy the
        # broadcast bias into its output (a quarter of the compiled update); eagerly, baddbmm
        h = torch.bmm(h, w) + b if torch.compiler.is_compiling() else torch.baddbmm(b, h, w)
        if i < last:
            h = torch.relu_(h)
        elif net.tanh_out:
            h = torch.tanh_(h)
    return h, inputs


def backward(net: MLP, inputs: list[torch.Tensor], y: torch.Tensor, dy: torch.Tensor,
             need_params: bool = True, need_input: bool = False
             ) -> tuple[list[torch.Tensor] | None, torch.Tensor | None]:
    """Gradients of sum(dy * y) w.r.t. the parameters (in `MLP.params()` order) and the input."""
    dz = dy * (1.0 - y * y) if net.tanh_out else dy
    dws: list[torch.Tensor] = []
    dbs: list[torch.Tensor] = []
    dx = None
    for i in range(len(net.weights) - 1, -1, -1):
        h = inputs[i]
        if need_params:
            dws.append(torch.bmm(h.transpose(1, 2), dz))
            dbs.append(dz.sum(dim=1, keepdim=True))
        if i > 0 or need_input:
            dh = torch.bmm(dz, net.weights[i].transpose(1, 2))
            # h is a ReLU output for every layer but the first; threshold_backward is the ReLU
            # gradient kernel autograd itself uses (a bool-mask product is ~8x slower here)
            dz = torch.ops.aten.threshold_backward(dh, h, 0) if i > 0 else dh
            if i == 0:
                dx = dh
    grads = [*reversed(dws), *reversed(dbs)] if need_params else None
    return grads, dx
