"""The hand-written backward passes agree with autograd."""

import pytest
import torch

from arm_reach.agents.networks import backward, forward, init_mlp


@pytest.mark.parametrize("hidden", [[8], [8, 6]])
@pytest.mark.parametrize("tanh_out", [True, False])
def test_backward_matches_autograd(hidden, tanh_out):
    g = torch.Generator().manual_seed(0)
    net = init_mlp([5, *hidden, 3], members=2, tanh_out=tanh_out, generator=g)
    for b in net.biases:
        b.uniform_(-0.5, 0.5, generator=g)  # non-zero biases exercise their gradients
    x = torch.randn(2, 4, 5, generator=g)
    dy = torch.randn(2, 4, 3, generator=g)

    y, cache = forward(net, x)
    grads, dx = backward(net, cache, y, dy, need_params=True, need_input=True)

    params = [p.clone().requires_grad_(True) for p in net.params()]
    xr = x.clone().requires_grad_(True)
    h = xr
    n = len(hidden) + 1
    for i in range(n):
        h = torch.baddbmm(params[n + i], h, params[i])
        h = torch.relu(h) if i < n - 1 else (torch.tanh(h) if tanh_out else h)
    torch.testing.assert_close(h, y)
    (h * dy).sum().backward()
    for mine, ref in zip(grads, params):
        torch.testing.assert_close(mine, ref.grad)
    torch.testing.assert_close(dx, xr.grad)


def test_members_are_independent():
    g = torch.Generator().manual_seed(1)
    net = init_mlp([3, 4, 1], members=2, tanh_out=False, generator=g)
    x = torch.randn(2, 5, 3, generator=g)
    y, _ = forward(net, x)
    net.weights[0][1].add_(1.0)  # change member 1 only
    y2, _ = forward(net, x)
    torch.testing.assert_close(y2[0], y[0])
    assert not torch.allclose(y2[1], y[1])


def test_glorot_bounds_and_zero_biases():
    net = init_mlp([7, 400, 2], 1, True, torch.Generator().manual_seed(0))
    assert net.weights[0].abs().max() <= (6 / 407) ** 0.5
    assert net.weights[0].abs().max() > 0.9 * (6 / 407) ** 0.5
    assert all(torch.all(b == 0) for b in net.biases)
