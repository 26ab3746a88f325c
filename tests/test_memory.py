import numpy as np
import pytest

from arm_reach.memory import FIELDS, ReplayMemory


def fill(mem, start, n):
    for i in range(start, start + n):
        mem.add(np.full(3, i), np.full(2, -i), float(i), np.full(3, i + 0.5), i % 2 == 0)


def test_wrap_around_keeps_the_newest():
    mem = ReplayMemory(5, 3, 2)
    fill(mem, 0, 7)
    assert len(mem) == 5 and mem.pos == 2
    assert sorted(mem.reward.tolist()) == [2, 3, 4, 5, 6]
    np.testing.assert_array_equal(mem.obs[0], [5, 5, 5])


def test_sampling_draws_only_filled_slots():
    mem = ReplayMemory(100, 3, 2)
    fill(mem, 1, 4)  # rewards 1..4; slots 4..99 are zeros and must never be drawn
    b = mem.sample(1000, np.random.default_rng(0))
    assert set(b.reward.tolist()) == {1.0, 2.0, 3.0, 4.0}
    np.testing.assert_array_equal(b.next_obs[:, 0], b.reward + 0.5)
    np.testing.assert_array_equal(b.terminal, (b.reward % 2 == 0).astype(np.float32))
    assert b.obs.dtype == np.float32 and b.obs.shape == (1000, 3)


def test_sampling_an_empty_memory_fails():
    with pytest.raises(ValueError, match="empty memory"):
        ReplayMemory(4, 3, 2).sample(2, np.random.default_rng(0))


def test_copy_at_story_start_and_independence():
    main, local = ReplayMemory(6, 3, 2), ReplayMemory(6, 3, 2)
    fill(local, 100, 6)  # stale content from the last story
    fill(main, 0, 8)  # wrapped
    local.copy_from(main)
    assert (local.pos, local.size) == (main.pos, main.size)
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(local, f), getattr(main, f))
    fill(local, 50, 1)
    assert 50.0 not in main.reward  # a copy, not a view


def test_copy_of_a_partly_filled_memory_forgets_the_rest():
    main, local = ReplayMemory(6, 3, 2), ReplayMemory(6, 3, 2)
    fill(local, 100, 6)
    fill(main, 0, 2)
    local.copy_from(main)
    assert len(local) == 2
    assert set(local.sample(200, np.random.default_rng(1)).reward.tolist()) == {0.0, 1.0}


def test_state_round_trip():
    mem = ReplayMemory(6, 3, 2)
    fill(mem, 0, 8)
    other = ReplayMemory(6, 3, 2)
    other.load_state_dict(mem.state_dict())
    g1, g2 = np.random.default_rng(3), np.random.default_rng(3)
    for a, b in zip(mem.sample(10, g1), other.sample(10, g2)):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="capacity"):
        ReplayMemory(7, 3, 2).load_state_dict(mem.state_dict())


def test_bank_rows_are_independent_memories():
    from arm_reach.memory import MemoryBank
    bank = MemoryBank(3, 4, 3, 2)
    rows = np.array([0, 2])
    bank.add(rows, np.ones((2, 3)), np.ones((2, 2)), [1.0, 2.0], np.ones((2, 3)), [0, 1],
             [0.1, 0.2])
    a, b, c = (bank.member(i) for i in range(3))
    assert (len(a), len(b), len(c)) == (1, 0, 1) and c.reward[0] == 2.0 and c.terminal[0] == 1
    b.add(np.zeros(3), np.zeros(2), 5.0, np.zeros(3), False)
    assert bank.size.tolist() == [1, 1, 1] and bank.reward[1, 0] == 5.0
    batch = bank.gather(np.zeros((3, 2), np.int64))
    assert batch.obs.shape == (3, 2, 3) and batch.reward[:, 0].tolist() == [1.0, 5.0, 2.0]
    assert batch.distance[:, 0].tolist() == [0.1, 0.0, 0.2]
    lean = bank.gather(np.zeros((3, 2), np.int64), distance=False)  # what relabelling alone reads
    assert lean.distance is None
    assert all(np.array_equal(x, y) for x, y in zip(lean[:5], batch[:5]))


def test_a_banks_gather_is_each_members_own_rows():
    from arm_reach.memory import FIELDS, MemoryBank
    rng = np.random.default_rng(0)
    bank = MemoryBank(3, 50, 4, 2)
    for _ in range(60):  # past the capacity: the rings wrap
        bank.add(np.arange(3), rng.normal(size=(3, 4)), rng.normal(size=(3, 2)), rng.normal(size=3),
                 rng.normal(size=(3, 4)), rng.integers(0, 2, 3), rng.random(3))
    idx = rng.integers(0, 50, (3, 16))
    batch = bank.gather(idx)
    for f in FIELDS:
        want = np.stack([getattr(bank.member(i), f)[idx[i]] for i in range(3)])
        got = getattr(batch, f)
        assert got.dtype == want.dtype and got.flags.c_contiguous
        assert np.array_equal(got, want), f


@pytest.mark.parametrize("n", [0, 3, 5])
def test_append_last_adds_what_add_would_have_added(n):
    source = ReplayMemory(5, 3, 2)
    fill(source, 0, 8)  # wrapped: the last 5 written are 3..7, starting at slot 3
    got, want = ReplayMemory(6, 3, 2), ReplayMemory(6, 3, 2)
    fill(got, 100, 4)
    fill(want, 100, 4)
    got.append_last(source, n)  # wraps got too: 4 + 5 > 6
    fill(want, 8 - n, n)
    assert (got.pos, len(got)) == (want.pos, len(want))
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(got, f), getattr(want, f))
    with pytest.raises(ValueError, match="cannot take the last 6 of 5 transitions"):
        got.append_last(source, 6)  # more than the source holds
