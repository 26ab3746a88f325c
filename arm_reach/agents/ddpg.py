"""DDPG (SPEC section 7): one update per environment step, Adam, soft target networks.

The agent owns its networks and optimisers; it knows nothing of memories or environments:
`update` takes a `memory.Batch`. A checkpoint carries the config needed to rebuild it.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import torch

from arm_reach.agents import losses
from arm_reach.agents.networks import Actor, Critic
from arm_reach.config import AgentConfig, Config, from_dict, to_dict
from arm_reach.io import atomic_torch_save

CHECKPOINT_FORMAT = "arm-reach-agent/1"


class NonFiniteLossError(RuntimeError):
    """A loss became NaN or infinite: the run stops; the last good checkpoint stays."""


class DDPG:
    def __init__(self, obs_dim: int, action_dim: int, config: AgentConfig, seed: int = 0):
        self.obs_dim, self.action_dim, self.config = obs_dim, action_dim, config
        self.device = torch.device(config.device)
        g = torch.Generator().manual_seed(seed)
        self.actor = Actor(obs_dim, action_dim, config.hidden, g).to(self.device)
        self.critic = Critic(obs_dim, action_dim, config.hidden, g).to(self.device)
        self.actor_target = copy.deepcopy(self.actor)
        self.critic_target = copy.deepcopy(self.critic)
        for p in (*self.actor_target.parameters(), *self.critic_target.parameters()):
            p.requires_grad_(False)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=config.critic_lr)
        self._pairs = [(list(self.actor_target.parameters()), list(self.actor.parameters())),
                       (list(self.critic_target.parameters()), list(self.critic.parameters()))]

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Noise-free action(s) for one observation (obs_dim,) or a batch (B, obs_dim)."""
        x = torch.as_tensor(obs, dtype=torch.float32, device=self.device)
        return self.actor(x).cpu().numpy().astype(np.float64)

    def update(self, batch) -> tuple[float, float]:
        """One critic and one actor step on a `memory.Batch`, then the soft target update."""
        dev = self.device
        obs, action, reward, next_obs, terminal = (torch.from_numpy(x).to(dev) for x in batch)
        with torch.no_grad():
            next_q = self.critic_target(next_obs, self.actor_target(next_obs))
            y = losses.critic_target(reward, terminal, next_q, self.config.gamma)
        c_loss = losses.critic_loss(self.critic(obs, action), y)
        self.critic_opt.zero_grad(set_to_none=True)
        c_loss.backward()
        self.critic_opt.step()

        a_loss = losses.actor_loss(self.critic(obs, self.actor(obs)))
        self.actor_opt.zero_grad(set_to_none=True)
        a_loss.backward()
        self.actor_opt.step()
        # the actor step also filled critic grads; they are cleared before the next critic step

        for target, source in self._pairs:
            losses.soft_update(target, source, self.config.tau)
        c, a = c_loss.item(), a_loss.item()
        if not (math.isfinite(c) and math.isfinite(a)):
            raise NonFiniteLossError(f"non-finite loss (critic {c}, actor {a})")
        return c, a

    # --- persistence ----------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {name: getattr(self, name).state_dict() for name in
                ("actor", "critic", "actor_target", "critic_target", "actor_opt", "critic_opt")}

    def load_state_dict(self, d: dict) -> None:
        for name, state in d.items():
            getattr(self, name).load_state_dict(state)


def save_agent(path: Path, agent: DDPG, config: Config, metrics: dict | None = None) -> None:
    """The agent and all that is needed to rebuild and run it (atomically written)."""
    atomic_torch_save(path, {"format": CHECKPOINT_FORMAT, "config": to_dict(config),
                             "obs_dim": agent.obs_dim, "action_dim": agent.action_dim,
                             "agent": agent.state_dict(), "metrics": metrics or {}})


def load_agent(path: str | Path, device: str = "cpu") -> tuple[DDPG, Config]:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"agent file not found: {path}")
    data = torch.load(path, map_location=device, weights_only=False)
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{path}: not an arm-reach agent (expected format {CHECKPOINT_FORMAT})")
    config = from_dict(data["config"])
    agent_cfg = AgentConfig(**{**to_dict(config.agent), "device": device,
                               "hidden": tuple(config.agent.hidden)})
    agent = DDPG(data["obs_dim"], data["action_dim"], agent_cfg)
    agent.load_state_dict(data["agent"])
    return agent, config
