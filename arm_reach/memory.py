"""Replay memories (SPEC section 5): preallocated numpy ring buffers of
(s, a, r, s', terminal). Plain numpy: no MuJoCo, no torch.

The main memory R_M holds only experience gathered at the true (minimum) target size; the
local memory R_L starts each story as a copy of R_M, receives every transition, and is the
one that updates sample from.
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


class ReplayMemory:
    _FIELDS = ("obs", "action", "reward", "next_obs", "terminal")

    def __init__(self, capacity: int, obs_dim: int, action_dim: int):
        self.capacity = capacity
        self.obs = np.zeros((capacity, obs_dim), np.float32)
        self.action = np.zeros((capacity, action_dim), np.float32)
        self.reward = np.zeros(capacity, np.float32)
        self.next_obs = np.zeros((capacity, obs_dim), np.float32)
        self.terminal = np.zeros(capacity, np.float32)
        self.pos = 0  # next slot to write
        self.size = 0  # filled slots

    def __len__(self) -> int:
        return self.size

    def add(self, obs, action, reward: float, next_obs, terminal: bool) -> None:
        i = self.pos
        self.obs[i] = obs
        self.action[i] = action
        self.reward[i] = reward
        self.next_obs[i] = next_obs
        self.terminal[i] = terminal
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> Batch:
        """A uniform mini-batch (with replacement) of filled slots."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty memory")
        idx = rng.integers(0, self.size, size=batch_size)
        return Batch(*(getattr(self, f)[idx] for f in self._FIELDS))

    def copy_from(self, other: ReplayMemory) -> None:
        """Become a copy of `other` (same capacity): a few array copies, no Python loop."""
        if other.capacity != self.capacity:
            raise ValueError("memories differ in capacity")
        n = other.size
        for f in self._FIELDS:
            getattr(self, f)[:n] = getattr(other, f)[:n]
        self.pos, self.size = other.pos, other.size

    def state_dict(self) -> dict:
        n = self.size
        return {"pos": self.pos, "size": n, "capacity": self.capacity,
                **{f: getattr(self, f)[:n].copy() for f in self._FIELDS}}

    def load_state_dict(self, d: dict) -> None:
        if d["capacity"] != self.capacity:
            raise ValueError(f"memory.capacity: checkpoint has {d['capacity']}, "
                             f"config has {self.capacity}")
        for f in self._FIELDS:
            if d[f].shape[1:] != getattr(self, f).shape[1:]:
                raise ValueError(f"memory field {f!r}: checkpoint holds shape {d[f].shape[1:]}, "
                                 f"this arm needs {getattr(self, f).shape[1:]}")
        self.pos, self.size = d["pos"], d["size"]
        for f in self._FIELDS:
            getattr(self, f)[:self.size] = d[f]
