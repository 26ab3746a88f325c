import dataclasses
import math
import re

import numpy as np
import pytest
import torch

from arm_reach.agents import DDPG, NonFiniteLossError, adam, load_agent, losses
from arm_reach.agents.adam import AdamState, adam_step
from arm_reach.agents.ddpg import save_agent
from arm_reach.config import AgentConfig, Config
from arm_reach.memory import Batch

CFG = AgentConfig(hidden=(16,), batch_size=4, compile=False, update="torch")  # `learn` itself


def batch(rng, n=8, obs=7, act=2, lead=()):
    return Batch(rng.standard_normal((*lead, n, obs)).astype(np.float32),
                 rng.uniform(-1, 1, (*lead, n, act)).astype(np.float32),
                 rng.standard_normal((*lead, n)).astype(np.float32),
                 rng.standard_normal((*lead, n, obs)).astype(np.float32),
                 (rng.random((*lead, n)) < 0.3).astype(np.float32),
                 rng.uniform(0, 0.2, (*lead, n)))


def test_critic_target_hand_computed_terminal_vs_truncated():
    r = torch.tensor([10.0, -0.001, -0.001])
    terminal = torch.tensor([1.0, 0.0, 0.0])  # a reach; a plain step; a time-limit end
    next_q = torch.tensor([5.0, 2.0, -1.0])
    y = losses.critic_target(r, terminal, next_q, gamma=0.99)
    torch.testing.assert_close(y, torch.tensor([10.0, -0.001 + 1.98, -0.001 - 0.99]))


def test_losses_hand_computed():
    assert losses.critic_loss(torch.tensor([1.0, 3.0]), torch.tensor([0.0, 1.0])) == 2.5
    assert losses.actor_loss(torch.tensor([1.0, 3.0])) == -2.0
    per_member = losses.critic_loss(torch.tensor([[1.0, 3.0], [0.0, 0.0]]), torch.zeros(2, 2))
    torch.testing.assert_close(per_member, torch.tensor([5.0, 0.0]))


@pytest.mark.parametrize("tau,expect", [(0.0, 0.0), (1.0, 1.0), (0.25, 0.25)])
def test_soft_update_edge_cases(tau, expect):
    target, source = [torch.zeros(3)], [torch.ones(3)]
    losses.soft_update(target, source, tau)
    torch.testing.assert_close(target[0], torch.full((3,), expect))
    torch.testing.assert_close(source[0], torch.ones(3))  # the source is untouched


def test_actions_are_bounded_and_shaped():
    agent = DDPG(7, 2, CFG, seed=0)
    obs = np.random.default_rng(0).standard_normal((50, 7)) * 100
    a = agent.act(obs)
    assert a.shape == (50, 2) and np.all(np.abs(a) <= 1)
    assert agent.act(obs[0]).shape == (2,)
    np.testing.assert_allclose(agent.act(obs[3]), a[3], rtol=1e-6)


def test_update_matches_an_autograd_reference():
    """One update equals DDPG written with torch.nn + autograd, on the same weights."""
    rng = np.random.default_rng(0)
    agent = DDPG(7, 2, AgentConfig(hidden=(16,), tau=0.1, compile=False, update="torch"), seed=1)
    b = batch(rng)

    def module(net, tanh):
        lin = [torch.nn.Linear(w.shape[1], w.shape[2]) for w in net.weights]
        with torch.no_grad():
            for layer, w, bias in zip(lin, net.weights, net.biases):
                layer.weight.copy_(w[0].T)
                layer.bias.copy_(bias[0, 0])
        seq = [lin[0], torch.nn.ReLU(), lin[1]] + ([torch.nn.Tanh()] if tanh else [])
        return torch.nn.Sequential(*seq)

    actor, critic = module(agent.actor, True), module(agent.critic, False)
    actor_t, critic_t = module(agent.actor_target, True), module(agent.critic_target, False)
    a_opt = torch.optim.Adam(actor.parameters(), lr=1e-4)
    c_opt = torch.optim.Adam(critic.parameters(), lr=2e-4)
    s, a, r, s2, d = (torch.from_numpy(x) for x in b[:5])
    with torch.no_grad():
        y = r + 0.99 * (1 - d) * critic_t(torch.cat([s2, actor_t(s2)], -1)).squeeze(-1)
    c_loss = ((critic(torch.cat([s, a], -1)).squeeze(-1) - y) ** 2).mean()
    c_opt.zero_grad()
    c_loss.backward()
    c_opt.step()
    a_loss = -critic(torch.cat([s, actor(s)], -1)).mean()
    a_opt.zero_grad()
    a_loss.backward()
    a_opt.step()

    mine_c, mine_a = agent.update(b)
    assert mine_c[0] == pytest.approx(c_loss.item(), rel=1e-5)
    assert mine_a[0] == pytest.approx(a_loss.item(), rel=1e-5)
    def same(net, ref, ref_before=None):
        for k, layer in enumerate((ref[0], ref[2])):
            w, b = layer.weight.detach(), layer.bias.detach()
            if ref_before is not None:  # a target network moved a tenth of the way
                w0, b0 = ref_before[k]
                w, b = w0 + 0.1 * (w - w0), b0 + 0.1 * (b - b0)
            torch.testing.assert_close(net.weights[k][0].T, w)
            torch.testing.assert_close(net.biases[k][0, 0], b)

    same(agent.actor, actor)
    same(agent.critic, critic)
    same(agent.actor_target, actor, [(layer.weight.detach(), layer.bias.detach())
                                     for layer in (actor_t[0], actor_t[2])])
    same(agent.critic_target, critic, [(layer.weight.detach(), layer.bias.detach())
                                       for layer in (critic_t[0], critic_t[2])])


def test_compiled_update_matches_the_eager_one():
    """agent.compile=true (the default) runs the same arithmetic, masks included."""
    rng = np.random.default_rng(5)
    eager = DDPG(7, 2, CFG, seed=[0, 1, 2])
    compiled = DDPG(7, 2, AgentConfig(hidden=(16,), batch_size=4, compile=True,
                                           update="torch"), seed=[0, 1, 2])
    for mask in (None, np.array([True, False, True]), None):
        b = batch(rng, lead=(3,))
        c_e, a_e = eager.update(b, mask)
        c_c, a_c = compiled.update(b, mask)
        np.testing.assert_allclose(c_c, c_e, rtol=1e-4)
        np.testing.assert_allclose(a_c, a_e, rtol=1e-4)
    for name in ("actor", "critic", "actor_target", "critic_target"):
        for p, q in zip(getattr(compiled, name).params(), getattr(eager, name).params()):
            torch.testing.assert_close(p, q, rtol=1e-4, atol=1e-6)
    s_e, s_c = eager.state_dict(), compiled.state_dict()
    assert torch.equal(s_e["critic_opt"]["steps"], s_c["critic_opt"]["steps"])
    assert s_c["critic_opt"]["steps"][:, 0].tolist() == [3, 2, 3]


def test_members_learn_independently():
    """Member i of a multi-member agent is exactly a one-member agent with seed i."""
    rng = np.random.default_rng(2)
    b = batch(rng, lead=(3,))
    multi = DDPG(7, 2, CFG, seed=[4, 5, 6])
    single = DDPG(7, 2, CFG, seed=5)
    for p, q in zip(multi.actor.params(), single.actor.params()):
        assert torch.equal(p[1:2], q)
    for _ in range(3):
        c_multi, _ = multi.update(b)
        c_single, _ = single.update(Batch(*(x[1] for x in b)))
        assert c_multi[1] == c_single[0]
    for name in ("actor", "critic", "actor_target", "critic_target"):
        for p, q in zip(getattr(multi, name).params(), getattr(single, name).params()):
            assert torch.equal(p[1:2], q)
    obs = rng.standard_normal((5, 7))
    np.testing.assert_array_equal(multi.member(1).act(obs), single.act(obs))


@pytest.mark.parametrize("steps", [0.0, 99.0, 2e5, 5e6])  # t = 1, 100, past the table's end
def test_adam_step_against_its_formula(steps):
    """p -= lr m_hat / (sqrt(v_hat) + eps), per member, with t = steps + 1; a masked member is
    left as it was, its moments and step count too."""
    rng = np.random.default_rng(7)
    p = torch.tensor(rng.standard_normal((2, 3, 4)), dtype=torch.float32)
    g = torch.tensor(rng.standard_normal((2, 3, 4)), dtype=torch.float32)
    state = AdamState.zeros([p])
    state.exp_avg[0].copy_(torch.tensor(rng.standard_normal((2, 3, 4))))
    state.exp_avg_sq[0].copy_(torch.tensor(rng.random((2, 3, 4))))
    state.steps.fill_(steps)
    m0, v0, p0 = state.exp_avg[0].clone(), state.exp_avg_sq[0].clone(), p.clone()
    adam_step([p], [g], state, torch.tensor([1.0, 0.0]), lr=1e-3)
    t = steps + 1
    m, v = 0.9 * m0[0] + 0.1 * g[0], 0.999 * v0[0] + 0.001 * g[0] ** 2
    want = p0[0] - 1e-3 * (m / (1 - 0.9 ** t)) / ((v / (1 - 0.999 ** t)).sqrt() + 1e-8)
    torch.testing.assert_close(p[0], want, rtol=1e-5, atol=1e-7)
    assert torch.equal(p[1], p0[1]) and torch.equal(state.exp_avg[0][1], m0[1])
    assert torch.equal(state.exp_avg_sq[0][1], v0[1])
    assert state.steps[:, 0].tolist() == [t, steps]


def test_a_groups_compiled_adam_step_is_each_members_own():
    """Compiled, the Adam step of six members is bit for bit each member's step alone, for a
    parameter of one number per member (like a network's output bias, whose loop inductor
    vectorises across the members) and a larger one, at six step counts where torch's eager
    pow and powf part in 1 - beta^t (bench/pow_check.py). The powers come from a table now, so
    the two agree by construction; this guards against beta^t computed in the loops again.
    Until session 16 a group's loop took torch's vectorised pow and one member's powf, and
    [400, 400] runs parted; on that code this test fails (docs/RESULTS.md, session 17). It
    compiles `adam_step` alone, not the whole update."""
    t = [31, 168, 357, 1097, 3273, 3606]
    rng = np.random.default_rng(3)
    shapes = [(1, 1), (3, 5)]
    data = {sh: [torch.tensor(rng.standard_normal((6, *sh)), dtype=torch.float32),
                 torch.tensor(rng.random((6, *sh)), dtype=torch.float32),
                 torch.tensor(rng.standard_normal((6, *sh)), dtype=torch.float32)]
            for sh in shapes}  # first moments, second moments, gradients

    def make(rows):
        ps = [torch.zeros(6, *sh)[rows].clone() for sh in shapes]
        state = AdamState.zeros(ps)
        for x, y, sh in zip(state.exp_avg, state.exp_avg_sq, shapes):
            x.copy_(data[sh][0][rows]), y.copy_(data[sh][1][rows])
        state.steps.copy_(torch.tensor(t, dtype=torch.float32)[rows, None] - 1)
        return ps, state

    step = torch.compile(adam_step, fullgraph=True)
    group, gstate = make(slice(None))
    step(group, [data[sh][2] for sh in shapes], gstate, torch.ones(6), lr=1.0)
    apart = []
    for k in range(6):
        alone, astate = make(slice(k, k + 1))
        step(alone, [data[sh][2][k:k + 1] for sh in shapes], astate, torch.ones(1), lr=1.0)
        apart += [(k, t[k], shapes[j]) for j, (a, g) in enumerate(zip(alone, group))
                  if not torch.equal(a[0], g[k])]
    assert not apart  # (member, t, parameter shape)


def test_adams_powers_are_the_c_librarys_powf_to_where_they_vanish(monkeypatch):
    """Each row of the table is beta^t as the C library's powf gives it, bit for bit, up to
    the first t where it is 0 in float32; without a C library to load, numpy's power fills
    the same table to within one unit in the last place (bit for bit on the AVX2 machine of
    sessions 12 to 26; on session 27's AVX-512 machine 1 unit off in 18,812 of its 104,907
    entries, which in the subnormal range is a relative 8e-6)."""
    powf = adam._powf()
    assert powf is not None  # Linux and macOS have one
    rows = [adam._powers(b) for b in adam.BETAS]
    table = adam.power_table(adam.BETAS, "cpu")
    for beta, row, trow in zip(adam.BETAS, rows, table.numpy()):
        assert row[-1] == 0 and row[-2] > 0 and powf(np.float32(beta), float(len(row))) == 0
        assert (np.diff(row) <= 0).all()  # never rising: 0 once, 0 from there on
        assert not trow[len(row):].any() and np.array_equal(trow[:len(row)], row)
        for t in (0, 1, 31, 168, len(row) // 2, len(row) - 2):
            assert row[t] == powf(np.float32(beta), float(t))
    assert table.shape == (2, max(len(r) for r in rows))
    for beta, row in zip(adam.BETAS, rows):  # beta^t falls below float32's least subnormal,
        vanish = 150 * math.log(2) / -math.log(beta)  # 2^-149, near t = 150 ln 2 / -ln beta
        assert abs(len(row) - vanish) < 0.01 * vanish  # (988 for 0.9, 103,923 for 0.999)
    monkeypatch.setattr(adam, "_powf", lambda: None)
    adam._powers.cache_clear()
    try:
        for beta, row in zip(adam.BETAS, rows):
            np.testing.assert_array_max_ulp(adam._powers(beta)[:-2], row[:len(row) - 2], 1)
            assert adam._powers(beta)[-1] == 0
    finally:
        adam._powers.cache_clear()


def test_masked_members_do_not_change():
    rng = np.random.default_rng(3)
    agent = DDPG(7, 2, CFG, seed=[0, 1])
    agent.update(batch(rng, lead=(2,)))
    before = agent.member(0).state_dict()
    agent.update(batch(rng, lead=(2,)), mask=np.array([False, True]))
    after = agent.member(0).state_dict()
    for name in ("actor", "critic", "actor_target", "critic_target"):
        assert all(torch.equal(x, y) for x, y in zip(before[name], after[name]))
    assert torch.equal(before["actor_opt"]["steps"], after["actor_opt"]["steps"])
    assert agent.member(1).state_dict()["actor_opt"]["steps"][0, 0] == 2  # member 1 stepped


def test_member_state_round_trip_into_a_single_agent():
    rng = np.random.default_rng(4)
    multi = DDPG(7, 2, CFG, seed=[0, 1])
    for _ in range(3):
        multi.update(batch(rng, lead=(2,)))
    single = DDPG(7, 2, CFG, seed=9)
    single.load_state_dict(multi.member(1).state_dict())
    b = batch(rng, lead=(2,))
    c_multi, _ = multi.update(b)
    c_single, _ = single.update(Batch(*(x[1] for x in b)))
    assert c_single[0] == pytest.approx(c_multi[1], rel=1e-5)


def test_checkpoint_round_trip_gives_identical_actions(tmp_path):
    rng = np.random.default_rng(1)
    agent = DDPG(7, 2, CFG, seed=3)
    for _ in range(5):
        agent.update(batch(rng))
    config = Config(agent=CFG)
    save_agent(tmp_path / "agent.pt", agent, config)
    loaded, loaded_cfg = load_agent(tmp_path / "agent.pt")
    assert loaded_cfg == config
    obs = rng.standard_normal((20, 7))
    np.testing.assert_array_equal(loaded.act(obs), agent.act(obs))
    b = batch(rng)
    np.testing.assert_array_equal(loaded.update(b)[0], agent.update(b)[0])  # optimiser too


def test_checkpoint_of_another_shape_is_refused(tmp_path):
    """A 2-DoF arm's agent (obs 7, action 2) into a 6-DoF arm's (obs 17, action 6), and the
    other way round: refused, naming the network and the agent's shape, and nothing copied."""
    two, six = DDPG(7, 2, CFG, seed=0), DDPG(17, 6, CFG, seed=1)
    before = [p.clone() for p in six.actor.params()]
    with pytest.raises(ValueError, match=re.escape(
            "checkpoint network 'actor' does not match this agent's shape (obs 17, action 6, "
            "hidden [16], members 1)")):
        six.load_state_dict(two.state_dict())
    assert all(torch.equal(p, q) for p, q in zip(before, six.actor.params()))
    with pytest.raises(ValueError, match=re.escape("(obs 7, action 2, hidden [16], members 1)")):
        two.load_state_dict(six.state_dict())
    (tmp_path / "x.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match=re.escape(f"{tmp_path / 'x.pt'}: not an arm-reach agent")):
        load_agent(tmp_path / "x.pt")
    with pytest.raises(FileNotFoundError, match=re.escape(
            f"an arm-reach agent not found: {tmp_path / 'missing.pt'}")):
        load_agent(tmp_path / "missing.pt")


@pytest.mark.parametrize("update", ["torch", "native"])
def test_non_finite_loss_stops_unless_its_member_is_masked_off(update):
    cfg = dataclasses.replace(CFG, update=update)
    b = batch(np.random.default_rng(0))
    b.reward[0] = np.inf
    with pytest.raises(NonFiniteLossError, match="non-finite loss"):
        DDPG(7, 2, cfg).update(b)
    two = batch(np.random.default_rng(0), lead=(2,))
    two.reward[1, 0] = np.inf  # member 1's batch; member 1 does not learn this step
    c_loss, a_loss = DDPG(7, 2, cfg, seed=[0, 1]).update(two, mask=np.array([True, False]))
    assert np.isfinite(c_loss[0]) and np.isfinite(a_loss[0])
    with pytest.raises(NonFiniteLossError):
        DDPG(7, 2, cfg, seed=[0, 1]).update(two, mask=np.array([False, True]))
