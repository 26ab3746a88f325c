"""DDPG (SPEC section 7): one update per environment step, Adam, soft target networks.

The agent holds M independent members (M = 1 for an ordinary run): each its own weights and
optimiser state, all updated in one call. It knows nothing of memories or environments:
`update` takes a `memory.Batch` whose arrays lead with the member axis (M, B, ...) or, for
M = 1, just (B, ...). A checkpoint carries the config needed to rebuild it.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import torch

from arm_reach.agents import losses, native
from arm_reach.agents.adam import AdamState, adam_step
from arm_reach.agents.networks import MLP, backward, forward, init_mlp
from arm_reach.config import AgentConfig, Config, ConfigError, MachineLacks, from_dict, to_dict
from arm_reach.errors import NativeBuildError, NonFiniteLossError, first_line
from arm_reach.io import atomic_torch_save, load_torch
from arm_reach.resources import physical_memory

CHECKPOINT_FORMAT = "arm-reach-agent/1"
_NETS = ("actor", "critic", "actor_target", "critic_target")
MAX_DIM = 10_000  # the largest observation or action an agent file may declare


def _copy(net: MLP) -> MLP:
    return MLP([w.clone() for w in net.weights], [b.clone() for b in net.biases], net.tanh_out)


def _stack(nets: list[MLP]) -> MLP:
    return MLP([torch.cat(ws) for ws in zip(*(n.weights for n in nets))],
               [torch.cat(bs) for bs in zip(*(n.biases for n in nets))], nets[0].tanh_out)


def _member(net: MLP, i: int) -> MLP:
    return MLP([w[i:i + 1] for w in net.weights], [b[i:i + 1] for b in net.biases], net.tanh_out)


@torch.no_grad()
def _act(actor: MLP, obs: np.ndarray, device: torch.device) -> np.ndarray:
    """The actor's actions for obs of shape (..., d), the leading axes member-major."""
    x = torch.as_tensor(obs, dtype=torch.float32, device=device)
    members, obs_dim = actor.weights[0].shape[:2]
    y, _ = forward(actor, x.reshape(members, -1, obs_dim))
    return y.reshape(*x.shape[:-1], y.shape[-1]).cpu().numpy().astype(np.float64)


def learn(actor: MLP, critic: MLP, actor_target: MLP, critic_target: MLP,
          actor_opt: AdamState, critic_opt: AdamState, obs: torch.Tensor, action: torch.Tensor,
          reward: torch.Tensor, next_obs: torch.Tensor, terminal: torch.Tensor,
          on: torch.Tensor, cfg: AgentConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """The DDPG update of every member where `on` (M,) is 1, in place; batch tensors are
    (M, B, ...). Returns the per-member critic and actor losses (of the gradients taken)."""
    n, obs_dim = obs.shape[1], obs.shape[2]
    # critic: minimise mean (Q(s, a) - y)^2, y = r + gamma (1 - terminal) Q'(s', mu'(s'))
    next_a, _ = forward(actor_target, next_obs)
    next_q, _ = forward(critic_target, torch.cat([next_obs, next_a], -1))
    y = losses.critic_target(reward, terminal, next_q.squeeze(-1), cfg.gamma)
    q, cache = forward(critic, torch.cat([obs, action], -1))
    err = q.squeeze(-1) - y
    grads, _ = backward(critic, cache, q, (2.0 / n) * err.unsqueeze(-1))
    adam_step(critic.params(), grads, critic_opt, on, cfg.critic_lr)

    # actor: ascend Q(s, mu(s)) through the updated critic
    a, a_cache = forward(actor, obs)
    q_pi, c_cache = forward(critic, torch.cat([obs, a], -1))
    _, dx = backward(critic, c_cache, q_pi, torch.full_like(q_pi, -1.0 / n),
                     need_params=False, need_input=True)
    grads, _ = backward(actor, a_cache, a, dx[..., obs_dim:])
    adam_step(actor.params(), grads, actor_opt, on, cfg.actor_lr)

    tau = on * cfg.tau  # masked members keep their targets
    for target, source in ((actor_target, actor), (critic_target, critic)):
        losses.soft_update(target.params(), source.params(), tau)
    return losses.critic_loss(q.squeeze(-1), y), losses.actor_loss(q_pi.squeeze(-1))


def flushing() -> bool:
    """Whether this thread flushes subnormal floats (x86's FTZ or DAZ, aarch64's FZ): a
    subnormal float32 made and halved in numpy comes out as 0 then."""
    with np.errstate(under="ignore"):
        return bool(np.float32(1e-39) * np.float32(0.5) == 0)


@contextmanager
def subnormals_flushed():
    """Subnormal floats flushed to zero and read as zero on this thread while inside
    (`torch.set_flush_denormal`), the caller's mode put back after (both bits as `flushing`
    found them: a caller with one of FTZ and DAZ set gets both). A trained [400, 400] critic's
    Adam moments are mostly subnormal (its dead units' moments decay through that range), and
    each operation on one takes a microcode assist, while such a moment moves no weight
    (docs/PERFORMANCE.md, sessions 6 and 16); the C update flushes in the same way itself.
    Only this thread: with torch_threads > 1, torch's worker threads keep the mode they
    were started with; on CUDA the GPU's arithmetic is not affected."""
    was = flushing()
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        torch.set_flush_denormal(was)


def uses_native(config: AgentConfig) -> bool:
    """Whether the update runs in C (agent.update, with auto resolved)."""
    if config.update == "auto":
        return torch.device(config.device).type == "cpu" and len(config.hidden) == 1
    return config.update == "native"


def network_parameters(obs_dim: int, action_dim: int, hidden: list[int]) -> int:
    """Weights and biases of one member's actor and critic together."""
    def count(sizes: list[int]) -> int:
        return sum(a * b + b for a, b in zip(sizes[:-1], sizes[1:]))
    return (count([obs_dim, *hidden, action_dim])
            + count([obs_dim + action_dim, *hidden, 1]))


def check_fits_memory(obs_dim: int, action_dim: int, config: AgentConfig,
                      members: int = 1) -> None:
    """Refuse, before anything is allocated, networks that this machine's memory cannot hold:
    actor and critic, their targets and Adam's two moments, and one mini-batch's hidden
    activations of each, float32, at the least (a width such as 10**8 would otherwise be
    found out only after seconds of allocating, or by the kernel's OOM killer)."""
    total = physical_memory()
    if total is None or config.device != "cpu":  # CUDA memory is not this machine's
        return
    hidden = list(config.hidden)
    n = network_parameters(obs_dim, action_dim, hidden)
    weights = 4 * 4 * n * members
    activations = 4 * 2 * config.batch_size * sum(hidden) * members
    if weights + activations > total:
        each = f" for each of {members} members" if members > 1 else ""
        key, allowed = (("agent.hidden", "narrower or fewer layers (the paper: [400])")
                        if weights >= activations else
                        ("agent.batch_size", "a smaller mini-batch (the paper: 64)"))
        raise MachineLacks(f"{key}: networks of widths {hidden} ({n:,} parameters{each}) and "
                          f"mini-batches of {config.batch_size:,} need at least "
                          f"{(weights + activations) / 2**30:,.1f} GiB (actor, critic, their "
                          f"targets, Adam state and a mini-batch's activations), more than "
                          f"this machine's {total / 2**30:.1f} GiB; allowed are {allowed}")


def check_device(config: AgentConfig) -> None:
    """Refuse a CUDA device this machine does not have (torch itself would fail later, or read
    an index past its range as another device)."""
    if not config.device.startswith("cuda"):
        return
    if not torch.cuda.is_available():
        raise MachineLacks(f"agent.device: {config.device!r} but this torch has no CUDA "
                          "device; allowed here: 'cpu'")
    index, count = config.device.partition(":")[2], torch.cuda.device_count()
    if index and int(index) >= count:
        raise MachineLacks(f"agent.device: {config.device!r} but this machine has {count} CUDA "
                          f"device{'s' if count > 1 else ''}; allowed here: 'cpu', 'cuda' or "
                          f"{' '.join(f'cuda:{i}' for i in range(count))}")


COMPILE_ADVICE = ("install a C++ compiler (g++, or name one in CXX), or set agent.compile: false "
                  "(the same update, run eagerly: a few times slower)")


TRITON_ADVICE = ("set agent.compile: false (the same update, run eagerly: a few times slower), "
                 "or install the Triton of this torch")


def check_compile(device: str = "cpu") -> None:
    """torch.compile builds the update with a C++ compiler, and on a CUDA device with Triton:
    fail now if it finds none that runs, rather than at the first update, seconds into the
    run."""
    try:
        from torch._inductor.cpp_builder import get_cpp_compiler
        from torch.utils._triton import has_triton_package
    except ImportError:  # another torch's layout: a failure would show at the first update
        return
    try:
        get_cpp_compiler()
    except Exception:  # noqa: BLE001 (torch's InvalidCxxCompiler, or the probe failing)
        raise NativeBuildError("agent.compile: true, but torch.compile finds no C++ compiler "
                               f"that runs here; {COMPILE_ADVICE}") from None
    if device.startswith("cuda") and not (  # Triton runs from compute capability 7.0 on
            has_triton_package() and torch.cuda.get_device_capability(device) >= (7, 0)):
        raise NativeBuildError(f"agent.compile: true on agent.device {device!r}, but "
                               "torch.compile finds no Triton that runs on this GPU (not "
                               "installed, or a GPU older than compute capability 7.0); "
                               f"{TRITON_ADVICE}")


def _cxx_failed(e: BaseException) -> BaseException | None:
    """The C++ compiler's (or, on a GPU, Triton's) error if `e` is torch.compile failing to
    build the update with it (at the first update); None for any other error, a compiled
    one's own bugs included.
    torch._dynamo is looked up, not imported: only a compiled update has loaded it."""
    exc = sys.modules.get("torch._dynamo.exc")
    if exc is None or not isinstance(e, exc.BackendCompilerFailed):
        return None
    inner = getattr(e, "inner_exception", None) or e
    said = f"{type(inner).__name__}: {inner}"
    return inner if any(k in said for k in ("CppCompileError", "InvalidCxxCompiler",
                                            "GPUTooOldForTriton", "TritonMissing")) else None


def check_update(config: AgentConfig) -> None:
    """Fail now, before any work, if the device is not here (`check_device`) or the update
    needs a C or C++ build that cannot be made."""
    check_device(config)
    if uses_native(config):
        native.library()
    elif config.compile:
        check_compile(config.device)


class DDPG:
    """DDPG for `len(seeds)` members (one seed each: a member is initialised exactly as a
    one-member agent with that seed)."""

    def __init__(self, obs_dim: int, action_dim: int, config: AgentConfig,
                 seed: int | list[int] = 0):
        seeds = [seed] if isinstance(seed, int) else list(seed)
        self.obs_dim, self.action_dim, self.config, self.members = (
            obs_dim, action_dim, config, len(seeds))
        self.device = torch.device(config.device)
        hidden = list(config.hidden)
        try:
            self._init_networks(seeds, hidden)
        except RuntimeError as e:  # torch's allocators (CPU and CUDA) say it so
            if "alloc" not in str(e):
                raise
            each = f" for each of {self.members} members" if self.members > 1 else ""
            raise MemoryError(f"{str(e).splitlines()[0]} (agent.hidden {hidden}: networks of "
                              f"{network_parameters(obs_dim, action_dim, hidden):,} "
                              f"parameters{each})") from None
        self._all_on = torch.ones(self.members, device=self.device)
        # one compiled program for the whole update: the small networks' cost is per-operation
        # overhead and passes over memory, which compilation fuses (docs/PERFORMANCE.md)
        # (cpp_wrapper: the compiled program's own calls are made from C++, not Python)
        self._learn = torch.compile(learn, fullgraph=True, dynamic=False,
                                    options={"cpp_wrapper": True}) if config.compile else learn
        # the same update in C, on these very tensors (agents/native.py)
        self._native = (native.NativeUpdate(self.actor, self.critic, self.actor_target,
                                            self.critic_target, self.actor_opt,
                                            self.critic_opt, config)
                        if uses_native(config) else None)

    def _init_networks(self, seeds: list[int], hidden: list[int]) -> None:
        """Actor, critic, their targets and Adam state, member i initialised from seeds[i]."""
        obs_dim, action_dim = self.obs_dim, self.action_dim
        actors, critics = [], []
        for s in seeds:
            g = torch.Generator().manual_seed(s)
            actors.append(init_mlp([obs_dim, *hidden, action_dim], 1, True, g, self.device))
            critics.append(init_mlp([obs_dim + action_dim, *hidden, 1], 1, False, g,
                                    self.device))
        self.actor, self.critic = _stack(actors), _stack(critics)
        self.actor_target, self.critic_target = _copy(self.actor), _copy(self.critic)
        self.actor_opt = AdamState.zeros(self.actor.params())
        self.critic_opt = AdamState.zeros(self.critic.params())

    def _tensor(self, x: np.ndarray, ndim: int) -> torch.Tensor:
        """A batch array on the device, with the member axis first (added when M = 1)."""
        t = torch.as_tensor(x, dtype=torch.float32, device=self.device)
        return t.unsqueeze(0) if t.ndim == ndim else t

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Noise-free actions, same leading shape as `obs`: (d,) or (B, d) when M = 1;
        (M, d) or (M, B, d) for M members."""
        return _act(self.actor, obs, self.device)

    def member(self, i: int) -> MemberView:
        return MemberView(self, i)

    @torch.no_grad()
    def update(self, batch, mask: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """One critic and one actor Adam step per member (only those where `mask` is true: the
        others' weights, optimiser state and targets stay as they were), then the soft target
        update. Returns the per-member critic and actor losses."""
        if self._native is not None:
            c_loss, a_loss = self._native(batch.obs, batch.action, batch.reward, batch.next_obs,
                                          batch.terminal, mask)
        else:
            c_loss, a_loss = self._torch_update(batch, mask)
        checked = c_loss + a_loss if mask is None else (c_loss + a_loss)[np.asarray(mask, bool)]
        if not np.isfinite(checked).all():  # NaN and inf propagate
            raise NonFiniteLossError(f"non-finite loss (critic {c_loss.tolist()}, "
                                     f"actor {a_loss.tolist()})")
        return c_loss, a_loss

    def _torch_update(self, batch, mask: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """`update`'s steps in torch (`agent.update: torch`): the per-member losses."""
        obs, action, next_obs = (self._tensor(x, 2) for x in (batch.obs, batch.action,
                                                              batch.next_obs))
        reward, terminal = (self._tensor(x, 1) for x in (batch.reward, batch.terminal))
        on = (self._all_on if mask is None else
              torch.as_tensor(np.asarray(mask, np.float32), device=self.device))
        with subnormals_flushed():
            try:
                c_loss, a_loss = self._learn(self.actor, self.critic, self.actor_target,
                                             self.critic_target, self.actor_opt,
                                             self.critic_opt, obs, action, reward, next_obs,
                                             terminal, on, self.config)
            except RuntimeError as e:
                cxx = _cxx_failed(e)
                if cxx is None:
                    raise
                triton = "Triton" in f"{type(cxx).__name__}{cxx}"
                advice = TRITON_ADVICE if triton else COMPILE_ADVICE
                raise NativeBuildError(f"agent.compile: torch.compile could not build the "
                                       f"update ({first_line(cxx)}); {advice}") from None
        return c_loss.cpu().numpy(), a_loss.cpu().numpy()

    # --- persistence ----------------------------------------------------------------------
    def state_dict(self, member: int | None = None) -> dict:
        """All members, or one member's state shaped as a one-member agent's."""
        sl = slice(None) if member is None else slice(member, member + 1)
        nets = {name: [p[sl].detach().cpu().clone() for p in getattr(self, name).params()]
                for name in _NETS}
        return {**nets, "actor_opt": self.actor_opt.state_dict(member),
                "critic_opt": self.critic_opt.state_dict(member)}

    def load_state_dict(self, d: dict, member: int | None = None) -> None:
        sl = slice(None) if member is None else slice(member, member + 1)
        members = self.members if member is None else 1
        if not isinstance(d, dict):
            raise ValueError(f"the agent's state is a {type(d).__name__}, not a mapping")
        with torch.no_grad():
            for name in _NETS:
                params = [p[sl] for p in getattr(self, name).params()]
                got = d.get(name)
                if not (isinstance(got, list | tuple)
                        and all(isinstance(q, torch.Tensor) for q in got)):
                    raise ValueError(f"network {name!r} is not a list of tensors")
                if len(params) != len(got) or any(p.shape != q.shape for p, q in zip(params, got)):
                    raise ValueError(f"checkpoint network {name!r} does not match this agent's "
                                     f"shape (obs {self.obs_dim}, action {self.action_dim}, "
                                     f"hidden {list(self.config.hidden)}, members {members})")
                if not all(bool(torch.isfinite(q).all()) for q in got):
                    raise ValueError(f"network {name!r} holds non-finite weights (NaN or "
                                     "infinite)")
                for p, q in zip(params, d[name]):
                    p.copy_(q)
        self.actor_opt.load_state_dict(d["actor_opt"], member)
        self.critic_opt.load_state_dict(d["critic_opt"], member)


class MemberView:
    """Member i of a multi-member `DDPG`, seen as a one-member agent: its actions and its state
    (for evaluation, checkpoints and resume); updates go through the whole agent."""

    def __init__(self, agent: DDPG, i: int):
        self.agent, self.i = agent, i
        self.obs_dim, self.action_dim = agent.obs_dim, agent.action_dim

    def act(self, obs: np.ndarray) -> np.ndarray:
        return _act(_member(self.agent.actor, self.i), obs, self.agent.device)

    def state_dict(self) -> dict:
        return self.agent.state_dict(self.i)

    def load_state_dict(self, d: dict) -> None:
        self.agent.load_state_dict(d, self.i)


def save_agent(path: Path, agent: DDPG, config: Config, metrics: dict | None = None,
               model: dict | None = None) -> None:
    """The agent and all that is needed to rebuild and run it (atomically written), with the
    `env.model_digest` of the arm it was trained on."""
    atomic_torch_save(path, {"format": CHECKPOINT_FORMAT, "config": to_dict(config),
                             "obs_dim": agent.obs_dim, "action_dim": agent.action_dim,
                             "agent": agent.state_dict(), "metrics": metrics or {},
                             **({"model": model} if model is not None else {})})


def load_agent(path: str | Path, device: str = "cpu") -> tuple[DDPG, Config]:
    agent, config, _ = read_agent(path, device)
    return agent, config


def read_agent(path: str | Path, device: str = "cpu") -> tuple[DDPG, Config, object]:
    """`load_agent`, and the model digest the file holds (None in files from before it)."""
    path = Path(path)
    data = load_torch(path, "an arm-reach agent", device)
    if isinstance(data, dict) and "next_story" in data and "format" not in data:
        raise ValueError(f"{path}: a run's resume checkpoint, not an agent file; the agent as it "
                         f"was at each story's end is in {path.parent / 'checkpoints'}/"
                         "story_NNNN.pt, the finished run's in agent.pt")
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise ValueError(f"{path}: not an arm-reach agent (expected format {CHECKPOINT_FORMAT})")
    missing = [k for k in ("config", "obs_dim", "action_dim", "agent") if k not in data]
    if missing or not isinstance(data["config"], dict):
        what = f"no {missing[0]!r}" if missing else "its config is not a mapping"
        raise ValueError(f"{path}: a damaged arm-reach agent ({what})")
    for key in ("obs_dim", "action_dim"):
        v = data[key]
        if not (isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= MAX_DIM):
            raise ValueError(f"{path}: a damaged arm-reach agent ({key} is {v!r}; a size from "
                             f"1 to {MAX_DIM} belongs there)")
    model = data.get("model")  # (absent from files written before the digest)
    if model is not None and not (isinstance(model, dict) and all(
            isinstance(model.get(k), str) for k in ("digest", "mujoco"))):
        raise ValueError(f"{path}: a damaged arm-reach agent (its model entry is "
                         f"{str(model)[:80]}; the digest and MuJoCo version, two strings, "
                         "belong there)")
    try:
        config = from_dict(data["config"])
    except ConfigError as e:
        raise ConfigError(f"{path}: the agent's config: {e}") from None
    agent_cfg = from_dict({**to_dict(config), "agent": {**to_dict(config.agent),
                                                        "device": device}}).agent
    agent = DDPG(data["obs_dim"], data["action_dim"], agent_cfg)
    try:
        agent.load_state_dict(data["agent"])
    except (KeyError, TypeError, IndexError, AttributeError) as e:
        raise ValueError(f"{path}: agent state of another format ({type(e).__name__}: {e})"
                         ) from None
    except ValueError as e:  # networks of another shape, or not finite
        raise ValueError(f"{path}: {e}") from None
    return agent, config, model
