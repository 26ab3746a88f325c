"""Replay memories (SPEC section 5): preallocated numpy ring buffers of
(s, a, r, s', terminal), plus each transition's fingertip-to-target distance (for the
`memory.relabel_size` variant). Plain numpy: no MuJoCo, no torch.

The main memory R_M holds only experience gathered at the true (minimum) target size; the
local memory R_L starts each story as a copy of R_M, receives every transition, and is the
one that updates sample from.

A `MemoryBank` holds the memories of M members member-major, in (M, capacity, ...) arrays,
so that a lockstep group adds and samples for all its members with one indexing operation
each; a `ReplayMemory` is one member's row of a bank (an ordinary run's bank has one row).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Batch(NamedTuple):
    obs: np.ndarray
    action: np.ndarray
    reward: np.ndarray
    next_obs: np.ndarray
    terminal: np.ndarray  # 1.0 only when the episode truly ended (a reach); never a time limit
    distance: np.ndarray | None = None  # fingertip to target after the step, metres


FIELDS = Batch._fields


class MemoryBank:
    """The memories of `members` members, member-major."""

    def __init__(self, members: int, capacity: int, obs_dim: int, action_dim: int):
        self.members, self.capacity = members, capacity
        try:
            self._allocate(members, capacity, obs_dim, action_dim)
        except (ValueError, OverflowError) as e:  # numpy's "array is too big": no machine has it
            raise MemoryError(f"Unable to allocate replay memories of {capacity} transitions "
                              f"({e})") from None

    @staticmethod
    def layout(obs_dim: int, action_dim: int) -> dict[str, tuple[tuple[int, ...], type]]:
        """Each stored field's shape per transition, and its dtype."""
        return {"obs": ((obs_dim,), np.float32), "action": ((action_dim,), np.float32),
                "reward": ((), np.float32), "next_obs": ((obs_dim,), np.float32),
                "terminal": ((), np.float32),
                "distance": ((), np.float64)}  # exact: relabelling compares

    @staticmethod
    def transition_bytes(obs_dim: int, action_dim: int) -> int:
        """Bytes one stored transition takes."""
        return sum(int(np.prod(shape)) * np.dtype(dtype).itemsize
                   for shape, dtype in MemoryBank.layout(obs_dim, action_dim).values())

    def _allocate(self, members: int, capacity: int, obs_dim: int, action_dim: int) -> None:
        for name, (shape, dtype) in self.layout(obs_dim, action_dim).items():
            setattr(self, name, np.zeros((members, capacity, *shape), dtype))
        self.pos = np.zeros(members, np.int64)  # next slot to write, per member
        self.size = np.zeros(members, np.int64)  # filled slots, per member

    def add(self, rows: np.ndarray, obs, action, reward, next_obs, terminal, distance) -> None:
        """One transition for each member in `rows` (arrays lead with len(rows))."""
        p = self.pos[rows]
        for f, v in zip(FIELDS, (obs, action, reward, next_obs, terminal, distance)):
            getattr(self, f)[rows, p] = v
        self.pos[rows] = (p + 1) % self.capacity
        self.size[rows] = np.minimum(self.size[rows] + 1, self.capacity)

    def gather(self, idx: np.ndarray, distance: bool = True) -> Batch:
        """Slots `idx` (members, B) of every member: a (members, B, ...) batch (without the
        distances unless `distance`: only relabelling reads them). One `take` of flat rows per
        field: a few times faster than indexing with two broadcast index arrays, for the same
        elements (docs/PERFORMANCE.md, session 18)."""
        rows = (idx + (np.arange(self.members) * self.capacity)[:, None]).ravel()
        out = []
        for f in FIELDS if distance else FIELDS[:-1]:
            a = getattr(self, f)
            shape = a.shape[2:]  # one transition's
            out.append(a.reshape(-1, *shape).take(rows, axis=0).reshape(*idx.shape, *shape))
        return Batch(*out)

    def member(self, i: int) -> ReplayMemory:
        return ReplayMemory(self.capacity, self.obs.shape[2], self.action.shape[2], self, i)


class ReplayMemory:
    """One member's memory: row `row` of `bank` (a bank of its own when none is given)."""

    def __init__(self, capacity: int, obs_dim: int, action_dim: int,
                 bank: MemoryBank | None = None, row: int = 0):
        self.bank = bank if bank is not None else MemoryBank(1, capacity, obs_dim, action_dim)
        self.row, self.capacity = row, capacity
        for f in FIELDS:
            setattr(self, f, getattr(self.bank, f)[row])  # views into the bank

    @property
    def pos(self) -> int:
        return int(self.bank.pos[self.row])

    @property
    def size(self) -> int:
        return int(self.bank.size[self.row])

    def _set(self, pos: int, size: int) -> None:
        self.bank.pos[self.row], self.bank.size[self.row] = pos, size

    def __len__(self) -> int:
        return self.size

    def add(self, obs, action, reward: float, next_obs, terminal: bool,
            distance: float = 0.0) -> None:
        i = self.pos
        self.obs[i] = obs
        self.action[i] = action
        self.reward[i] = reward
        self.next_obs[i] = next_obs
        self.terminal[i] = terminal
        self.distance[i] = distance
        self._set((i + 1) % self.capacity, min(self.size + 1, self.capacity))

    def sample_indices(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        """Slots of a uniform mini-batch (with replacement) of filled slots."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty memory")
        return rng.integers(0, self.size, size=batch_size)

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        idx = self.sample_indices(batch_size, rng)
        return Batch(*(getattr(self, f)[idx] for f in FIELDS))

    def append_last(self, other: ReplayMemory, n: int) -> None:
        """Add the last `n` transitions written to `other`, oldest first, as `add` would have
        added them one by one."""
        if not 0 <= n <= other.size:
            raise ValueError(f"cannot take the last {n} of {other.size} transitions")
        if n == 0:
            return
        src = (other.pos - n + np.arange(n)) % other.capacity
        dst = (self.pos + np.arange(n)) % self.capacity
        for f in FIELDS:
            getattr(self, f)[dst] = getattr(other, f)[src]
        self._set((self.pos + n) % self.capacity, min(self.size + n, self.capacity))

    def copy_from(self, other: ReplayMemory) -> None:
        """Become a copy of `other` (same capacity): a few array copies, no Python loop."""
        if other.capacity != self.capacity:
            raise ValueError("memories differ in capacity")
        n = other.size
        for f in FIELDS:
            getattr(self, f)[:n] = getattr(other, f)[:n]
        self._set(other.pos, n)

    def state_dict(self) -> dict:
        n = self.size
        return {"pos": self.pos, "size": n, "capacity": self.capacity,
                **{f: getattr(self, f)[:n].copy() for f in FIELDS}}

    def load_state_dict(self, d: dict) -> None:
        if d["capacity"] != self.capacity:
            raise ValueError(f"memory.capacity: checkpoint has {d['capacity']}, "
                             f"config has {self.capacity}")
        missing = [f for f in FIELDS if f not in d]
        if missing:
            raise ValueError(f"memory: the checkpoint lacks {missing} (written by an older "
                             "arm-reach); start the run anew")
        for f in FIELDS:
            if d[f].shape[1:] != getattr(self, f).shape[1:]:
                raise ValueError(f"memory field {f!r}: checkpoint holds shape {d[f].shape[1:]}, "
                                 f"this arm needs {getattr(self, f).shape[1:]}")
        self._set(d["pos"], d["size"])
        for f in FIELDS:
            getattr(self, f)[:self.size] = d[f]

