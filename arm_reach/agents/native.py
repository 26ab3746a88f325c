"""The DDPG update in C (`native.c`), built with the system C compiler on first use and called
through ctypes: `learn`'s arithmetic member by member, with no Python, torch dispatch or
tensor conversion in the way (docs/PERFORMANCE.md). It works on the agent's own CPU tensors
in place, so checkpoints, resume and `agent.update="torch"` see the same state.

The build is cached under `$ARM_REACH_CACHE` (default `~/.cache/arm-reach`), keyed by the
source, the flags, the compiler and the CPU, and written atomically, so that parallel
processes may race.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shlex
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import torch

from arm_reach.errors import NativeBuildError

SOURCE = Path(__file__).with_name("native.c")
FLAGS = ["-O3", "-march=native", "-fopenmp-simd", "-fno-math-errno", "-ffp-contract=fast",
         "-std=gnu99", "-fPIC", "-shared"]
# GCC tuned for AMD Zen (what -march=native gives there) leaves some a += b * c unfused, so
# that the same source rounds differently by machine; this fuses them all, as elsewhere
GCC_FLAGS = ["--param=avoid-fma-max-bits=0"]

_lib: ctypes.CDLL | None = None


def _cpu() -> str:
    """What a -march=native build depends on: the machine, and its CPU's features (x86's
    `flags`; ARM's `Features` and its part numbers, as ARM has no `flags` line)."""
    keys = ("flags", "Features", "CPU implementer", "CPU part")
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return f"{platform.machine()} {platform.processor()}"
    firsts = {k: next((ln for ln in lines if ln.split(":")[0].strip() == k), "") for k in keys}
    return "\n".join([platform.machine(), *firsts.values()])


def _compiler() -> list[str]:
    """The C compiler's command: CC as a shell reads it (`ccache gcc`), else cc or gcc."""
    cc = os.environ.get("CC", "").strip()
    if cc:
        try:
            return shlex.split(cc)
        except ValueError as e:
            raise NativeBuildError(f"agent.update: native: CC={cc!r} cannot be read as a "
                                   f"command ({e}); set CC to a C compiler, e.g. gcc or "
                                   "'ccache gcc'") from None
    found = shutil.which("cc") or shutil.which("gcc")
    if not found:
        raise NativeBuildError("agent.update: native needs a C compiler (cc or gcc; or set CC); "
                               "use agent.update: torch without one")
    return [found]


def _flags(cc: list[str]) -> list[str]:
    """FLAGS, and GCC_FLAGS if `cc` is GCC (by its predefined macros: `cc` may be either)."""
    try:
        macros = subprocess.run([*cc, "-dM", "-E", "-x", "c", os.devnull], capture_output=True,
                                text=True, timeout=60).stdout
    except (OSError, subprocess.TimeoutExpired):
        macros = ""  # the build below says what is wrong with the compiler
    gcc = "#define __GNUC__ " in macros and "__clang__" not in macros
    return FLAGS + GCC_FLAGS if gcc else FLAGS


def library() -> ctypes.CDLL:
    """The built kernel (built and cached on first use)."""
    global _lib
    if _lib is not None:
        return _lib
    command = _compiler()
    flags = _flags(command)
    cc = " ".join(command)  # for the messages
    so = cached_build(command, flags)
    cache = so.parent
    if not so.is_file():
        _build(command, flags, cache, so)
    try:
        lib = _load(so)
    except (OSError, AttributeError):  # a damaged build in the cache (cut short, or not ours)
        try:
            so.unlink(missing_ok=True)  # (another process may have removed it first)
        except OSError as e:
            raise NativeBuildError(f"agent.update: native: its cached build {so} cannot be "
                                   f"loaded, nor removed ({e.strerror}); remove it, or set "
                                   "ARM_REACH_CACHE to another folder") from None
        _build(command, flags, cache, so)
        try:
            lib = _load(so)
        except (OSError, AttributeError) as e:
            raise NativeBuildError(f"agent.update: native: {cc} built {so}, which cannot be "
                                   f"loaded ({e}); set ARM_REACH_CACHE to another folder (one "
                                   "that allows running programs), or use agent.update: torch"
                                   ) from None
    _lib = lib
    return lib


def cached_build(command: list[str], flags: list[str]) -> Path:
    """Where the build for this compiler, these flags, this source and this CPU is kept."""
    key = hashlib.sha256(b"\0".join([SOURCE.read_bytes(), " ".join(flags).encode(),
                                     " ".join(command).encode(), _cpu().encode()]))
    cache = Path(os.path.expanduser(os.environ.get("ARM_REACH_CACHE", "").strip()
                                    or "~/.cache/arm-reach"))  # empty: unset
    return cache / f"native-{key.hexdigest()[:16]}.so"


def _build(command: list[str], flags: list[str], cache: Path, so: Path) -> None:
    """Compile the kernel to `so` (atomically: a build cut short leaves no file there)."""
    cc = " ".join(command)
    try:
        cache.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=cache, suffix=".so")
    except OSError as e:
        raise NativeBuildError(f"agent.update: native: cannot write its build to {cache} "
                               f"({e.strerror}); set ARM_REACH_CACHE to a writable folder"
                               ) from None
    os.close(fd)
    try:
        out = subprocess.run([*command, *flags, str(SOURCE), "-o", tmp, "-lm"],
                             capture_output=True, text=True)
        if out.returncode != 0:  # its first error line (a compiler prints many)
            lines = [ln.strip() for ln in out.stderr.splitlines() if ln.strip()]
            said = next((ln for ln in lines if "error" in ln.lower()),
                        lines[0] if lines else "it printed nothing")
            raise NativeBuildError(f"agent.update: native: {cc} failed to build {SOURCE.name}"
                                   f" ({said}); use agent.update: torch, or set CC to a "
                                   "working C compiler")
        os.replace(tmp, so)
    except OSError as e:  # the compiler named by CC does not exist
        raise NativeBuildError(f"agent.update: native: cannot run {cc} ({e.strerror}); "
                               "use agent.update: torch without a C compiler") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _load(so: Path) -> ctypes.CDLL:
    """The built kernel, its functions typed."""
    lib = ctypes.CDLL(str(so))
    try:
        f, w = lib.arm_reach_ddpg_update, lib.arm_reach_ddpg_workspace
    except AttributeError:  # not our build: unloaded, or a new build at its name would not be
        import _ctypes
        _ctypes.dlclose(lib._handle)
        raise
    vp = ctypes.c_void_p  # addresses passed as ints: the cheapest conversion ctypes has
    f.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int, vp, vp, vp, vp, vp, vp, vp, vp, vp,
                  vp, vp, ctypes.c_float, ctypes.c_float, ctypes.c_float, ctypes.c_float, vp,
                  vp, vp]
    f.restype = ctypes.c_int
    w.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
    w.restype = ctypes.c_size_t
    return lib


def _f32(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float32)


class NativeUpdate:
    """`learn` for the networks and optimiser states of one DDPG agent (CPU, float32)."""

    def __init__(self, actor, critic, actor_target, critic_target, actor_opt, critic_opt,
                 config):
        tensors = [*actor.params(), *critic.params(), *actor_target.params(),
                   *critic_target.params(), *actor_opt.exp_avg, *actor_opt.exp_avg_sq,
                   *critic_opt.exp_avg, *critic_opt.exp_avg_sq]
        steps = [actor_opt.steps, critic_opt.steps]
        if any(t.device.type != "cpu" or t.dtype != torch.float32 or not t.is_contiguous()
               for t in tensors + steps):
            raise ValueError("agent.update: native runs on contiguous float32 CPU tensors; "
                             "use agent.update: torch on other devices")
        self._keep = tensors + steps  # the kernel writes into these in place
        self._fn = None  # the library is built (or found) at the first update
        self.layers = len(actor.weights)
        self.members = actor.weights[0].shape[0]
        asz = [actor.weights[0].shape[1], *(w.shape[2] for w in actor.weights)]
        csz = [critic.weights[0].shape[1], *(w.shape[2] for w in critic.weights)]
        self.obs_dim, self.action_dim = asz[0], asz[-1]
        self._sizes = np.array([asz, csz], np.int32)
        self._ptrs = np.array([t.data_ptr() for t in tensors], np.uintp)
        self._head = (self.layers, self._sizes[0].ctypes.data, self._sizes[1].ctypes.data,
                      self._ptrs.ctypes.data, *(t.data_ptr() for t in steps))
        self._tail = (config.gamma, config.tau, config.actor_lr, config.critic_lr)
        self._losses = np.zeros((2, self.members), np.float32)
        self._work = np.zeros(0, np.float32)  # the kernel's scratch, kept between calls
        self._work_batch = -1

    def __call__(self, obs, action, reward, next_obs, terminal, mask: np.ndarray | None
                 ) -> tuple[np.ndarray, np.ndarray]:
        """One update of every member (where `mask` is true); batch arrays (M, B, ...) or, for
        one member, (B, ...). Returns the per-member critic and actor losses (0 where masked)."""
        m, d, a = self.members, self.obs_dim, self.action_dim
        obs, action, next_obs = (_f32(x).reshape(m, -1, k) for x, k in
                                 ((obs, d), (action, a), (next_obs, d)))
        reward, terminal = (_f32(x).reshape(m, -1) for x in (reward, terminal))
        b = obs.shape[1]
        if any(x.shape[1] != b for x in (action, reward, next_obs, terminal)):
            raise ValueError("batch arrays differ in batch size")
        on = None if mask is None else _f32(mask).reshape(m)
        if self._fn is None:
            self._fn = library().arm_reach_ddpg_update
        if b != self._work_batch:
            n = library().arm_reach_ddpg_workspace(b, *self._head[:3])
            self._work, self._work_batch = np.zeros(n, np.float32), b
        losses = self._losses
        rc = self._fn(m, b, *self._head, obs.ctypes.data, action.ctypes.data,
                      reward.ctypes.data, next_obs.ctypes.data, terminal.ctypes.data,
                      None if on is None else on.ctypes.data, *self._tail,
                      losses[0].ctypes.data, losses[1].ctypes.data, self._work.ctypes.data)
        if rc != 0:
            raise RuntimeError(f"native update failed (code {rc})")
        return losses[0].copy(), losses[1].copy()
