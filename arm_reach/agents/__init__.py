"""Learners. DDPG (Lillicrap et al.) as the paper uses it."""

from arm_reach.agents.ddpg import DDPG, NonFiniteLossError, load_agent

__all__ = ["DDPG", "NonFiniteLossError", "load_agent"]
