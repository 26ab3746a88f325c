"""agent.update: native (agents/native.c) against the torch update it reimplements."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from arm_reach.agents import DDPG
from arm_reach.agents import native as native_mod
from arm_reach.agents.adam import adam_step
from arm_reach.agents.ddpg import flushing, uses_native
from arm_reach.config import AgentConfig, ConfigError, load_config
from arm_reach.errors import NativeBuildError
from arm_reach.memory import Batch


def _batch(rng, m, d, a, b=64):
    return Batch(rng.normal(size=(m, b, d)).astype(np.float32),
                 rng.uniform(-1, 1, (m, b, a)).astype(np.float32),
                 rng.choice([-0.001, 10.0], (m, b), p=[0.8, 0.2]).astype(np.float32),
                 rng.normal(size=(m, b, d)).astype(np.float32),
                 rng.choice([0.0, 1.0], (m, b), p=[0.8, 0.2]).astype(np.float32))


def _tensors(agent):
    return [t for name in ("actor", "critic", "actor_target", "critic_target")
            for t in getattr(agent, name).params()] + [
        t for opt in (agent.actor_opt, agent.critic_opt)
        for t in (*opt.exp_avg, *opt.exp_avg_sq, opt.steps)]


@pytest.mark.parametrize("obs_dim, action_dim, hidden", [
    (8, 2, (40,)), (15, 6, (24, 20)), (8, 2, (80,)), (8, 2, (400,)), (8, 2, (13,))])
def test_one_update_matches_the_torch_update(obs_dim, action_dim, hidden):
    """From the same state, one native update lands where the eager torch update does, step
    after step (each time from the reference's state, so that rounding does not compound), for
    every member, with members masked out on some steps. Widths above and beside the kernels'
    blocks too (80 and 400: a block of 64 or 32 columns and 16 left over; before session 18 the
    columns left over of the output layer's weight gradient were wrong)."""
    seeds = [0, 1, 2]
    ref = DDPG(obs_dim, action_dim, AgentConfig(hidden=hidden, compile=False, update="torch"),
               seed=seeds)
    nat = DDPG(obs_dim, action_dim, AgentConfig(hidden=hidden, update="native"), seed=seeds)
    rng = np.random.default_rng(0)
    for step in range(12):
        nat.load_state_dict(ref.state_dict())
        batch = _batch(rng, len(seeds), obs_dim, action_dim)
        mask = None if step % 3 else np.array([True, False, True])
        c_ref, a_ref = ref.update(batch, mask)
        c_nat, a_nat = nat.update(batch, mask)
        on = np.ones(3, bool) if mask is None else mask
        np.testing.assert_allclose(c_nat[on], c_ref[on], rtol=1e-4, atol=1e-6)
        np.testing.assert_allclose(a_nat[on], a_ref[on], rtol=1e-4, atol=1e-6)
        assert (c_nat[~on] == 0).all() and (a_nat[~on] == 0).all()
        for r, n in zip(_tensors(ref), _tensors(nat)):
            diff = (r - n).abs()
            # Adam's step is about lr * sign(g) where g is near 0, so an element whose gradient
            # is rounding noise may move by up to 2 lr; every other element agrees closely
            assert float(diff.max()) <= 2.5e-4 + 1e-5 * float(r.abs().max())
            assert float((diff > 1e-6 + 1e-4 * r.abs()).float().mean()) < 0.01


@pytest.fixture(scope="module")
def two_widths_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("native_widths")  # the two builds, made once for the module


@pytest.mark.parametrize("hidden", [(13,), (45,), (80,), (45, 13)])
def test_the_vector_width_changes_no_bit(monkeypatch, two_widths_cache, hidden):
    """The kernels work in vectors of 16 floats with AVX-512 and of 8 otherwise. Both builds
    compute the same bits, at widths whose columns split differently into vectors and the
    columns left over (13: none and 13, or 8 and 5; 45: 2 x 16 and 13, or 5 x 8 and 5; 80, in
    blocks of 4 vectors: 64 and 16, or 2 x 32 and 16), and with two hidden layers (the input
    gradient of a hidden layer, by dot products)."""
    tmp_path = two_widths_cache
    monkeypatch.setenv("ARM_REACH_CACHE", str(tmp_path))
    flags = native_mod.FLAGS
    runs = []
    for vl in (8, 16):
        monkeypatch.setattr(native_mod, "FLAGS", [*flags, f"-DARM_REACH_VL={vl}"])
        monkeypatch.setattr(native_mod, "_lib", None)  # built anew, with these flags
        agent = DDPG(8, 2, AgentConfig(hidden=hidden, update="native"), seed=[0, 1, 2])
        rng = np.random.default_rng(0)
        losses = [agent.update(_batch(rng, 3, 8, 2), None if step % 3 else
                               np.array([True, False, True])) for step in range(30)]
        runs.append(([t.clone() for t in _tensors(agent)], np.array(losses)))
    assert len(list(tmp_path.glob("native-*.so"))) == 2
    (t8, l8), (t16, l16) = runs
    assert all(torch.equal(a, b) for a, b in zip(t8, t16))
    assert np.array_equal(l8.view(np.int32), l16.view(np.int32))


def test_a_masked_member_is_left_exactly_as_it_was():
    agent = DDPG(8, 2, AgentConfig(hidden=(32,), update="native"), seed=[0, 1])
    before = [t.clone() for t in _tensors(agent)]
    agent.update(_batch(np.random.default_rng(1), 2, 8, 2), np.array([True, False]))
    after = _tensors(agent)
    assert all(torch.equal(b[1], a[1]) for b, a in zip(before, after))
    assert not torch.equal(before[0][0], after[0][0])


def _dead_unit_with_subnormal_moments(update, compile_=False):
    """An agent whose actor's hidden unit 0 never fires (so its gradients are exactly zero),
    with that unit's Adam moments set to a subnormal value."""
    agent = DDPG(8, 2, AgentConfig(hidden=(32,), compile=compile_, update=update), seed=0)
    with torch.no_grad():
        agent.actor.biases[0][..., 0] = -1e6
        for moments in (agent.actor_opt.exp_avg, agent.actor_opt.exp_avg_sq):
            moments[0][..., 0] = 1e-40
    return agent


@pytest.mark.parametrize("update, compile_", [("native", False), ("torch", False),
                                              ("torch", True)])
def test_subnormal_moments_are_flushed_and_the_callers_mode_is_restored(update, compile_):
    """Every update writes subnormals as zero (they cost a microcode assist each and move no
    weight: docs/PERFORMANCE.md, sessions 6 and 16), where the same Adam step outside the
    update keeps them; and the update leaves the caller's mode as it found it: subnormals kept
    in the caller's own arithmetic, or flushed if it flushed, an update that fails included."""
    if update == "torch" and not torch.set_flush_denormal(False):
        pytest.skip("torch cannot flush subnormals on this CPU")
    batch = _batch(np.random.default_rng(4), 1, 8, 2)
    agent = _dead_unit_with_subnormal_moments(update, compile_)
    outside = _dead_unit_with_subnormal_moments("torch")
    zero = [torch.zeros_like(p) for p in outside.actor.params()]
    adam_step(outside.actor.params(), zero, outside.actor_opt, torch.ones(1), lr=1e-3)
    assert not flushing()
    agent.update(batch)
    for kept, flushed in ((outside.actor_opt.exp_avg, agent.actor_opt.exp_avg),
                          (outside.actor_opt.exp_avg_sq, agent.actor_opt.exp_avg_sq)):
        k, f = kept[0][..., 0], flushed[0][..., 0]
        assert bool(((k != 0) & (k.abs() < np.finfo(np.float32).tiny)).all())  # 0.9e-40 ...
        assert bool((f == 0).all())
    assert not flushing() and float(torch.tensor(1e-39) * 0.5) != 0
    torch.set_flush_denormal(True)
    try:
        agent.update(batch)
        assert flushing()
    finally:
        torch.set_flush_denormal(False)
    if update == "torch":
        def fail(*args):
            assert flushing()
            raise RuntimeError("inside the update")
        agent._learn = fail
        with pytest.raises(RuntimeError, match="inside the update"):
            agent.update(batch)
        assert not flushing()


def test_one_member_batches_without_a_member_axis():
    """A batch without the member axis is the one member's batch: the same losses and the
    same weights after, bit for bit, as the same batch given with the axis."""
    cfg = AgentConfig(hidden=(16,), update="native")
    flat, axis = DDPG(8, 2, cfg, seed=3), DDPG(8, 2, cfg, seed=3)
    b = _batch(np.random.default_rng(2), 1, 8, 2)
    c, a = flat.update(Batch(*(x[0] for x in b[:5])))
    c_axis, a_axis = axis.update(Batch(*b[:5]))
    assert c.shape == a.shape == (1,) and np.isfinite(c).all() and c[0] != 0
    np.testing.assert_array_equal(c, c_axis)
    np.testing.assert_array_equal(a, a_axis)
    for f, x in zip(_tensors(flat), _tensors(axis)):
        assert torch.equal(f, x)


@pytest.mark.parametrize("cc, cache", [("/bin/false", "cache"), ("/no/such/cc", "cache"),
                                       (None, "a_file"), ("chatty", "cache")])
def test_no_compiler_is_one_clear_error(monkeypatch, tmp_path, cc, cache):
    monkeypatch.setattr(native_mod, "_lib", None)
    (tmp_path / "a_file").write_text("")
    monkeypatch.setenv("ARM_REACH_CACHE", str(tmp_path / cache / "arm-reach"))
    if cc == "chatty":  # a compiler that fails as compilers do, on many lines
        cc = tmp_path / "cc"
        cc.write_text("#!/bin/sh\necho 'In file included from x.c:1:' >&2\n"
                      "echo 'x.c:2:10: fatal error: math.h: No such file' >&2\n"
                      "echo 'compilation terminated.' >&2\nexit 1\n")
        cc.chmod(0o755)
    if cc:
        monkeypatch.setenv("CC", str(cc))
    agent = DDPG(8, 2, AgentConfig(hidden=(16,), update="native"))  # nothing built yet
    agent.act(np.zeros(8))  # acting (evaluation, videos) needs no compiler
    with pytest.raises(NativeBuildError, match="agent.update: native") as e:
        agent.update(Batch(*(x[0] for x in _batch(np.random.default_rng(0), 1, 8, 2)[:5])))
    assert "\n" not in str(e.value)
    if isinstance(cc, Path):
        assert "(x.c:2:10: fatal error: math.h: No such file)" in str(e.value)


@pytest.mark.parametrize("damage", ["empty", "cut short", "another library"])
def test_a_damaged_build_in_the_cache_is_built_again(monkeypatch, tmp_path, damage):
    """A build cut short (a full disk, a kill before another tool's rename) or a library not
    ours at the cache's name is built again, not an error on every run after."""
    import subprocess
    monkeypatch.setenv("ARM_REACH_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(native_mod, "_lib", None)
    command = native_mod._compiler()
    so = native_mod.cached_build(command, native_mod._flags(command))
    so.parent.mkdir(parents=True)
    if damage == "another library":  # loads, but lacks the kernel's functions
        (tmp_path / "other.c").write_text("int other(void) { return 1; }\n")
        subprocess.run([*command, "-shared", "-fPIC", str(tmp_path / "other.c"), "-o", str(so)],
                       check=True)
    else:
        so.write_bytes(b"" if damage == "empty" else b"\x7fELF\x02\x01\x01")
    before = so.read_bytes()
    agent = DDPG(8, 2, AgentConfig(hidden=(16,), update="native"), seed=0)
    c, _ = agent.update(Batch(*(x[0] for x in _batch(np.random.default_rng(0), 1, 8, 2)[:5])))
    assert np.isfinite(c).all() and c[0] != 0 and so.read_bytes() != before
    assert [p.name for p in so.parent.iterdir()] == [so.name]  # built in place, nothing beside


def test_train_without_a_compiler_fails_before_any_work(monkeypatch, tmp_path, capsys):
    from arm_reach.cli import main
    monkeypatch.setattr(native_mod, "_lib", None)
    monkeypatch.setenv("ARM_REACH_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("CC", "/bin/false")
    assert main(["train", "smoke", "--out", str(tmp_path / "run")]) == 4
    assert "agent.update" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
    assert main(["compare", "smoke", "--seeds", "1", "--out", str(tmp_path / "cmp")]) == 4
    assert not (tmp_path / "cmp").exists()


def test_auto_is_native_on_the_cpu_with_one_hidden_layer():
    assert uses_native(AgentConfig(hidden=(400,)))
    assert not uses_native(AgentConfig(hidden=(400, 400)))
    assert not uses_native(AgentConfig(hidden=(400,), device="cuda"))
    assert uses_native(AgentConfig(hidden=(400, 400), update="native"))
    assert not uses_native(AgentConfig(hidden=(400,), update="torch"))


def test_native_is_for_the_cpu_only():
    with pytest.raises(ConfigError, match="agent.update: native runs on the CPU only"):
        load_config("smoke", ["agent.update=native", "agent.device=cuda"])
    with pytest.raises(ConfigError, match="agent.update: allowed are"):
        load_config("smoke", ["agent.update=fortran"])


@pytest.mark.parametrize("cache, where", [("~/c", "c"), ("", ".cache/arm-reach")])
def test_cc_as_a_command_and_the_cache_as_a_shell_would_read_them(monkeypatch, tmp_path, cache,
                                                                   where):
    """CC="env cc" is a program and its argument, as make reads it; ARM_REACH_CACHE='~/c' is
    under the home folder, and an empty ARM_REACH_CACHE is unset (not the current folder)."""
    monkeypatch.setattr(native_mod, "_lib", None)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.setenv("ARM_REACH_CACHE", cache)
    monkeypatch.setenv("CC", "env cc")
    monkeypatch.chdir(tmp_path)
    agent = DDPG(8, 2, AgentConfig(hidden=(16,), update="native"))
    c, a = agent.update(Batch(*(x[0] for x in _batch(np.random.default_rng(0), 1, 8, 2)[:5])))
    assert np.isfinite(c).all() and np.isfinite(a).all()
    assert len(list((tmp_path / "home" / where).glob("native-*.so"))) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["home"]


def test_cc_that_is_no_command_is_one_clear_error(monkeypatch, tmp_path):
    monkeypatch.setattr(native_mod, "_lib", None)
    monkeypatch.setenv("ARM_REACH_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", "gcc '-O2")  # an unclosed quote
    agent = DDPG(8, 2, AgentConfig(hidden=(16,), update="native"))
    with pytest.raises(NativeBuildError, match="CC=\"gcc '-O2\" cannot be read as a command"):
        agent.update(Batch(*(x[0] for x in _batch(np.random.default_rng(0), 1, 8, 2)[:5])))
