"""DDPG (SPEC section 7): one update per environment step, Adam, soft target networks.

The agent holds M independent members (M = 1 for an ordinary run): each its own weights and
optimiser state, all updated in one call. It knows nothing of memories or environments:
`update` takes a `memory.Batch` whose arrays lead with the member axis (M, B, ...) or, for
M = 1, just (B, ...). A checkpoint carries the config needed to rebuild it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch

from arm_reach.agents import losses
from arm_reach.agents.adam import FusedAdam
from arm_reach.agents.networks import MLP, backward, forward, init_mlp
from arm_reach.config import AgentConfig, Config, from_dict, to_dict
from arm_reach.errors import NonFiniteLossError
from arm_reach.io import atomic_torch_save

CHECKPOINT_FORMAT = "arm-reach-agent/1"
_NETS = ("actor", "critic", "actor_target", "critic_target")


def _copy(net: MLP) -> MLP:
    return MLP([w.clone() for w in net.weights], [b.clone() for b in net.biases], net.tanh_out)


class DDPG:
    def __init__(self, obs_dim: int, action_dim: int, config: AgentConfig, seed: int = 0,
                 members: int = 1):
        self.obs_dim, self.action_dim, self.config, self.members = (
            obs_dim, action_dim, config, members)
        self.device = torch.device(config.device)
        g = torch.Generator().manual_seed(seed)
        hidden = list(config.hidden)
        self.actor = init_mlp([obs_dim, *hidden, action_dim], members, True, g, self.device)
        self.critic = init_mlp([obs_dim + action_dim, *hidden, 1], members, False, g, self.device)
        self.actor_target, self.critic_target = _copy(self.actor), _copy(self.critic)
        self.actor_opt = FusedAdam(self.actor.params(), lr=config.actor_lr)
        self.critic_opt = FusedAdam(self.critic.params(), lr=config.critic_lr)

    def _tensor(self, x: np.ndarray, ndim: int) -> torch.Tensor:
        """A batch array on the device, with the member axis first (added when M = 1)."""
        t = torch.as_tensor(x, dtype=torch.float32, device=self.device)
        return t.unsqueeze(0) if t.ndim == ndim else t

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Noise-free actions, same leading shape as `obs`: (d,) or (B, d) when M = 1;
        (M, d) or (M, B, d) for M members."""
        x = torch.as_tensor(obs, dtype=torch.float32, device=self.device)
        y, _ = forward(self.actor, x.reshape(self.members, -1, self.obs_dim))
        return y.reshape(*x.shape[:-1], self.action_dim).cpu().numpy().astype(np.float64)

    @torch.no_grad()
    def update(self, batch) -> tuple[np.ndarray, np.ndarray]:
        """One critic and one actor Adam step per member, then the soft target update.
        Returns the per-member critic and actor losses."""
        obs, action, next_obs = (self._tensor(x, 2) for x in (batch.obs, batch.action,
                                                              batch.next_obs))
        reward, terminal = (self._tensor(x, 1) for x in (batch.reward, batch.terminal))
        cfg, n = self.config, obs.shape[1]

        # critic: minimise mean (Q(s, a) - y)^2, y = r + gamma (1 - terminal) Q'(s', mu'(s'))
        next_a, _ = forward(self.actor_target, next_obs)
        next_q, _ = forward(self.critic_target, torch.cat([next_obs, next_a], -1))
        y = losses.critic_target(reward, terminal, next_q.squeeze(-1), cfg.gamma)
        q, cache = forward(self.critic, torch.cat([obs, action], -1))
        err = q.squeeze(-1) - y
        grads, _ = backward(self.critic, cache, q, (2.0 / n) * err.unsqueeze(-1))
        self.critic_opt.step(grads)

        # actor: ascend Q(s, mu(s)) through the updated critic
        a, a_cache = forward(self.actor, obs)
        q_pi, c_cache = forward(self.critic, torch.cat([obs, a], -1))
        _, dx = backward(self.critic, c_cache, q_pi, torch.full_like(q_pi, -1.0 / n),
                         need_params=False, need_input=True)
        grads, _ = backward(self.actor, a_cache, a, dx[..., self.obs_dim:])
        self.actor_opt.step(grads)

        losses.soft_update(self.actor_target.params(), self.actor.params(), cfg.tau)
        losses.soft_update(self.critic_target.params(), self.critic.params(), cfg.tau)
        c_loss = losses.critic_loss(q.squeeze(-1), y)  # the gradients above are of these
        a_loss = losses.actor_loss(q_pi.squeeze(-1))
        if not math.isfinite(float((c_loss + a_loss).sum())):  # NaN and inf propagate
            raise NonFiniteLossError(f"non-finite loss (critic {c_loss.tolist()}, "
                                     f"actor {a_loss.tolist()})")
        return c_loss.cpu().numpy(), a_loss.cpu().numpy()

    # --- persistence ----------------------------------------------------------------------
    def state_dict(self) -> dict:
        nets = {name: [p.detach().cpu().clone() for p in getattr(self, name).params()]
                for name in _NETS}
        return {**nets, "actor_opt": self.actor_opt.state_dict(),
                "critic_opt": self.critic_opt.state_dict()}

    def load_state_dict(self, d: dict) -> None:
        with torch.no_grad():
            for name in _NETS:
                params = getattr(self, name).params()
                if len(params) != len(d[name]) or any(
                        p.shape != q.shape for p, q in zip(params, d[name])):
                    raise ValueError(f"checkpoint network {name!r} does not match this agent's "
                                     f"shape (obs {self.obs_dim}, action {self.action_dim}, "
                                     f"hidden {list(self.config.hidden)}, members {self.members})")
                for p, q in zip(params, d[name]):
                    p.copy_(q)
        self.actor_opt.load_state_dict(d["actor_opt"])
        self.critic_opt.load_state_dict(d["critic_opt"])


def save_agent(path: Path, agent: DDPG, config: Config, metrics: dict | None = None) -> None:
    """The agent and all that is needed to rebuild and run it (atomically written)."""
    atomic_torch_save(path, {"format": CHECKPOINT_FORMAT, "config": to_dict(config),
                             "obs_dim": agent.obs_dim, "action_dim": agent.action_dim,
                             "agent": agent.state_dict(), "metrics": metrics or {}})


def load_agent(path: str | Path, device: str = "cpu") -> tuple[DDPG, Config]:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"agent file not found: {path}")
    try:
        data = torch.load(path, map_location=device, weights_only=False)
    except Exception as e:  # a truncated or foreign file
        raise ValueError(f"{path}: not an arm-reach agent ({type(e).__name__}: {e})") from None
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{path}: not an arm-reach agent (expected format {CHECKPOINT_FORMAT})")
    config = from_dict(data["config"])
    agent_cfg = from_dict({**to_dict(config), "agent": {**to_dict(config.agent),
                                                        "device": device}}).agent
    agent = DDPG(data["obs_dim"], data["action_dim"], agent_cfg)
    agent.load_state_dict(data["agent"])
    return agent, config
