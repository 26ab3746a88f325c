"""Configuration: YAML -> frozen dataclasses, checked before any work is done.

Every configurable number of `../shared/SPEC.md` is a default here (the timestep, links and
joint ranges are in the MJCF). A
YAML file may name a `base:` file (relative to itself, or a packaged config name) whose values
it overrides, so configs compose rather than copy. Unknown keys, wrong types and out-of-range
values raise `ConfigError` naming the dotted key and what is allowed.
"""

from __future__ import annotations

import collections.abc
import dataclasses
import json
import math
import os
import re
import reprlib
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from arm_reach.resources import arm_key, data_dir


class ConfigError(ValueError):
    """A configuration that cannot be run; the message names the dotted key."""


class MachineLacks(ConfigError):
    """A configuration this machine cannot run, though another could: a CUDA device, or more
    memory, than it has (a run begun elsewhere resumes only where it can)."""


class _Loader(yaml.SafeLoader):
    """YAML as people write configs: `1e-3` is a float (YAML 1.1 reads it as a string), only
    true/false are booleans (`yes`, `on`, `no`, `off` stay strings, and a bool field refuses
    them by name), and numbers are decimal: `010` is not 8 (octal) nor `1:40` 100 (base 60),
    and a number field refuses them by name."""


_BOOL, _INT, _FLOAT = ("tag:yaml.org,2002:bool", "tag:yaml.org,2002:int",
                       "tag:yaml.org,2002:float")
_Loader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag not in (_BOOL, _INT, _FLOAT)]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
_Loader.add_implicit_resolver(_BOOL, re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"),
                              list("tTfF"))
_Loader.add_implicit_resolver(_INT, re.compile(r"^[-+]?(?:0|[1-9][0-9_]*)$"),
                              list("-+0123456789"))
_DOT_FLOAT = (r"^(?:[-+]?[0-9][0-9_]*\.[0-9_]*(?:[eE][-+][0-9]+)?|\.[0-9][0-9_]*(?:[eE][-+]"
              r"[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$")  # SafeLoader's, less base 60
_EXP_FLOAT = r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"  # 1e-3, 2.5E6
for _rx in (_DOT_FLOAT, _EXP_FLOAT):
    _Loader.add_implicit_resolver(_FLOAT, re.compile(_rx), list("-+0123456789."))


def _mapping(loader: _Loader, node: yaml.MappingNode) -> dict:
    """A mapping that refuses a key given twice (PyYAML keeps the last one silently)."""
    seen: set = set()
    for key_node, _ in node.value:
        if key_node.tag == "tag:yaml.org,2002:merge":  # `<<: *base`, flattened by PyYAML
            continue
        key = loader.construct_object(key_node, deep=True)
        if not isinstance(key, collections.abc.Hashable):
            continue  # construct_mapping says what is wrong with it
        if key in seen:
            mark = key_node.start_mark
            raise yaml.constructor.ConstructorError(
                None, None, f"the key {key!r} is given twice in one mapping", mark)
        seen.add(key)
    return loader.construct_mapping(node, deep=True)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)


def read_yaml(text: str) -> Any:
    """Parse config YAML (see `_Loader`); what it cannot read is a `yaml.YAMLError`."""
    try:
        return yaml.load(text, Loader=_Loader)
    except RecursionError:  # [[[[...]]]] thousands deep
        raise yaml.YAMLError("values nested too deeply") from None
    except ValueError as e:  # an integer of more than Python's 4,300 digits, a bad date
        raise yaml.YAMLError(f"a value that cannot be read ({str(e).split(';')[0]})") from None


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxstring, _REPR.maxother, _REPR.maxlong = 2, 60, 60, 40
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = 6


def show(value: Any) -> str:
    """`repr(value)` cut to a readable length for a message (a config may hold a value that
    YAML aliases make millions of characters long)."""
    return _REPR.repr(value)


def yaml_problem(e: yaml.YAMLError) -> str:
    """A YAML error on one line: where, and what ("line 2, column 1: expected ...")."""
    mark = getattr(e, "problem_mark", None)
    what = " ".join(str(getattr(e, "problem", None) or e).split())
    return f"line {mark.line + 1}, column {mark.column + 1}: {what}" if mark else what


def _f(default: Any, help: str, lo: float | None = None, hi: float | None = None,
       lo_open: bool = False, allow_empty: bool = False) -> Any:
    """A dataclass field with its help text and allowed range (checked by `_check`)."""
    meta = {"help": help, "lo": lo, "hi": hi, "lo_open": lo_open, "allow_empty": allow_empty}
    if isinstance(default, (list, tuple)):
        return field(default_factory=lambda: tuple(default), metadata=meta)
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class EnvConfig:
    arm: str = _f("arm_2dof", "arm name in assets/ or a path to an MJCF file (a relative one "
                  "is taken from the current folder, and kept as an absolute path)")
    max_steps: int = _f(800, "steps before an episode is truncated (time limit)", lo=1)
    control_timestep: float = _f(0.01, "seconds per agent step, the control period (a whole "
                                 "number of the arm's <option timestep>)", lo=0, hi=1,
                                 lo_open=True)
    success_reward: float = _f(10.0, "reward on reaching the target (terminal)", lo=-1e6,
                               hi=1e6)
    step_penalty: float = _f(0.001, "cost of every other step (reward -step_penalty)", lo=0,
                             hi=1e6)
    action_deg: float = _f(1.0, "servo set-point change per step at |action| = 1, degrees (at "
                           "most a full turn: far beyond it the servos drive the simulation "
                           "unstable)", lo=0, hi=360, lo_open=True)
    joints: Literal["servo", "kinematic"] = _f(
        "servo", "servo: position servos move the joints through the physics (SPEC section 2); "
        "kinematic, a variant: each action sets the joint angles directly, with no dynamics "
        "(the paper's simulator), on the same model")
    observe_size: bool = _f(False, "a variant: append the target radius over the reach to the "
                            "observation (the paper's eq. 3 has no size)")

    def __post_init__(self) -> None:
        if isinstance(self.arm, str):  # (an MJCF path kept absolute: `resources.arm_key`)
            object.__setattr__(self, "arm", arm_key(self.arm))


@dataclass(frozen=True)
class TargetSetConfig:
    radii: tuple[float, ...] = _f((0.35, 0.5, 0.65, 0.8), "ring radii as fractions of reach",
                                  lo=0, hi=1, lo_open=True)
    azimuths: int = _f(18, "targets per ring, evenly spaced in azimuth", lo=1, hi=3600)
    azimuth_offset_deg: float = _f(0.0, "azimuth of the first target of each ring, degrees")
    elevations_deg: tuple[float, ...] = _f((0.0,), "elevations of the rings (0: the arm's plane)",
                                           lo=-90, hi=90)

    @property
    def size(self) -> int:
        """Number of targets in the set."""
        return len(self.elevations_deg) * len(self.radii) * self.azimuths


def _test_set() -> TargetSetConfig:
    return TargetSetConfig(radii=(0.425, 0.575, 0.725), azimuths=8, azimuth_offset_deg=10.0)


@dataclass(frozen=True)
class LayoutConfig:
    train: TargetSetConfig = field(default_factory=TargetSetConfig,
                                   metadata={"help": "training targets (one story each)"})
    test: TargetSetConfig = field(default_factory=_test_set,
                                  metadata={"help": "test targets, never trained on"})


@dataclass(frozen=True)
class CurriculumConfig:
    condition: Literal["simplification", "baseline"] = _f(
        "simplification", "baseline keeps the target at s_min; simplification adapts it")
    episode_threshold: int = _f(20, "E_thr: episodes at s_min before the size adapts", lo=0)
    performance_threshold: float = _f(0.9, "P_thr: MAS above which the target shrinks", lo=0, hi=1)
    window: int = _f(20, "episodes in the moving average of success (MAS)", lo=1)
    s_min: float = _f(0.01, "minimum (true) target radius, metres", lo=0, lo_open=True)
    s_max: float = _f(0.06, "maximum target radius, metres (swept: docs/RESULTS.md)", lo=0,
                      lo_open=True)
    delta_plus: float = _f(0.006, "growth per episode while failing, metres", lo=0)
    delta_minus: float = _f(0.003, "shrink per episode while succeeding, metres", lo=0)


@dataclass(frozen=True)
class StoryConfig:
    count: int | None = _f(None, "stories to run (first N of the shuffled training targets); "
                           "null: all", lo=1)
    end_rule: Literal["consecutive", "cumulative"] = _f(
        "consecutive", "consecutive: reliable_successes successes at s_min in a row start the "
        "fine-tune phase (a failure or an episode above s_min resets the count; the paper's "
        "text); cumulative: that many successes at s_min over the whole story (kept for "
        "comparison)")
    reliable_successes: int = _f(20, "successes at s_min (see end_rule) that start the "
                                 "fine-tune phase", lo=1)
    fine_tune_episodes: int = _f(50, "episodes at s_min after that, then the story ends", lo=0)
    max_steps: int | None = _f(None, "a story not solved after this many learning steps ends "
                               "unsolved (checked after each episode; the same for both "
                               "conditions); null: no step cap", lo=1)
    max_episodes: int = _f(1500, "a story not solved after this many episodes ends unsolved "
                           "(a backstop to max_steps)", lo=1)


@dataclass(frozen=True)
class MemoryConfig:
    capacity: int = _f(1_000_000, "transitions held by each of the main and local memory", lo=1)
    relabel_size: bool = _f(False, "a variant of the paper's method: when a batch is sampled, "
                            "recompute each transition's reward and terminal for the target "
                            "size of the episode now running (from its stored fingertip-to-"
                            "target distance), so that successes stored at a larger size stop "
                            "teaching the critic")
    main_episodes: Literal["all", "reached"] = _f(
        "all", "all: every episode at s_min enters the main memory R_M (Algorithm 1); reached, "
        "a variant: only those that reached the target, so that R_M holds no failed search "
        "(a test of the paper's reading that R_M's content is what makes it faster)")


@dataclass(frozen=True)
class AgentConfig:
    hidden: tuple[int, ...] = _f((400, 400), "hidden layer widths of actor and critic ([400, 400]: "
                                 "SPEC section 7, chosen on the quick protocol; [400]: the "
                                 "paper's literal reading, configs/paper-shallow.yaml)", lo=1)
    actor_lr: float = _f(1e-4, "Adam learning rate of the actor", lo=0, lo_open=True)
    critic_lr: float = _f(2e-4, "Adam learning rate of the critic", lo=0, lo_open=True)
    gamma: float = _f(0.99, "discount factor", lo=0, hi=1)
    tau: float = _f(0.001, "soft target update rate", lo=0, hi=1)
    batch_size: int = _f(64, "mini-batch size; updates start once the local memory holds one",
                         lo=1)
    sigma_start: float = _f(0.3, "exploration noise half-width at the first episode (actions "
                            "lie in [-1, 1]: a half-width of 2 already spans them all from any "
                            "action)", lo=0, hi=2)
    sigma_end: float = _f(0.05, "exploration noise half-width after sigma_episodes (at most 2, "
                          "as sigma_start)", lo=0, hi=2)
    sigma_episodes: int = _f(300, "episodes over which sigma falls linearly (see "
                             "sigma_schedule)", lo=1)
    sigma_schedule: Literal["run", "story"] = _f(
        "run", "run: sigma falls over the first sigma_episodes episodes of the run, then stays "
        "(SPEC section 7); story: a variant, it falls anew in every story, counting the story's "
        "episodes (the paper's \"over 300 epochs\" read per story)")
    device: str = _f("cpu", "torch device: cpu or cuda")
    compile: bool = _f(True, "where the update runs in torch (see update): compile it with "
                       "torch.compile (a one-off cost of seconds; several times faster); false "
                       "runs it eagerly")
    update: Literal["auto", "native", "torch"] = _f(
        "auto", "native: the update in C (arm_reach/agents/native.c, built with the system C "
        "compiler on first use), the CPU only; torch: in torch, compiled or eager (see "
        "compile); auto: native on the CPU with one hidden layer, where it was measured "
        "faster, torch otherwise (docs/PERFORMANCE.md)")


@dataclass(frozen=True)
class EvaluationConfig:
    every: int = _f(1, "evaluate after every N stories (and after the last); 0: never", lo=0)
    seed: int = _f(12345, "seed of the fixed start poses used by every evaluation", lo=0)
    train: bool = _f(True, "evaluate on all training targets")
    test: bool = _f(True, "evaluate on all test targets")


@dataclass(frozen=True)
class RecordingConfig:
    stories: tuple[int, ...] = _f((), "stories (numbered from 1) whose episodes are recorded "
                                  "for curriculum videos; [] records none", lo=1,
                                  allow_empty=True)
    every: int = _f(10, "record every N-th episode of those stories", lo=1)


@dataclass(frozen=True)
class Config:
    seed: int = _f(0, "seed of the run: story order, start poses, noise, weights, sampling",
                   lo=0)
    torch_threads: int = _f(1, "torch intra-op threads (1 lets runs share cores)", lo=1,
                            hi=1024)
    env: EnvConfig = field(default_factory=EnvConfig, metadata={"help": "arm and task"})
    layout: LayoutConfig = field(default_factory=LayoutConfig, metadata={"help": "targets"})
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig,
                                         metadata={"help": "target size controller"})
    story: StoryConfig = field(default_factory=StoryConfig, metadata={"help": "stories"})
    memory: MemoryConfig = field(default_factory=MemoryConfig, metadata={"help": "memories"})
    agent: AgentConfig = field(default_factory=AgentConfig, metadata={"help": "DDPG"})
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig,
                                         metadata={"help": "evaluation after stories"})
    recording: RecordingConfig = field(default_factory=RecordingConfig,
                                       metadata={"help": "episodes recorded for videos"})

    @property
    def stories(self) -> int:
        """Stories in a run: `story.count`, or one per training target."""
        return self.story.count or self.layout.train.size

    def __post_init__(self) -> None:
        for name in ("train", "test"):  # a layout that puts two targets on one point
            t = getattr(self.layout, name)
            for key in ("radii", "elevations_deg"):
                values = getattr(t, key)
                twice = sorted({v for v in values if values.count(v) > 1})
                if twice:
                    raise ConfigError(f"layout.{name}.{key}: each value at most once (two rings "
                                      f"would hold the same targets), got {twice} twice")
            poles = [e for e in t.elevations_deg if abs(e) == 90]
            if poles and t.azimuths > 1:
                raise ConfigError(f"layout.{name}.elevations_deg: {poles[0]} is the pole, where "
                                  f"every azimuth gives the same point; with layout.{name}."
                                  f"azimuths {t.azimuths}, allowed are elevations between -90 "
                                  "and 90 exclusive")
        c = self.curriculum
        if c.s_max < c.s_min:
            raise ConfigError(f"curriculum.s_max: must be >= curriculum.s_min ({c.s_min}), "
                              f"got {c.s_max}")
        n_train = self.layout.train.size
        if self.story.count is not None and self.story.count > n_train:
            raise ConfigError(f"story.count: must be <= the {n_train} training targets of "
                              f"layout.train (or null), got {self.story.count}")
        n_stories = self.stories
        twice = sorted({s for s in self.recording.stories if self.recording.stories.count(s) > 1})
        if twice:
            raise ConfigError(f"recording.stories: each story at most once, got {twice} twice")
        late = [s for s in self.recording.stories if s > n_stories]
        if late:
            raise ConfigError(f"recording.stories: stories are 1..{n_stories}, got {late}")
        if self.agent.batch_size > self.memory.capacity:
            raise ConfigError(f"agent.batch_size: must be <= memory.capacity "
                              f"({self.memory.capacity}), got {self.agent.batch_size}")
        a = self.agent
        if a.update == "native" and a.device != "cpu":
            raise ConfigError(f"agent.update: native runs on the CPU only (agent.device is "
                              f"{a.device!r}); use agent.update: torch")
        if a.device != "cpu" and not re.fullmatch(r"cuda(:(0|[1-9][0-9]*))?", a.device):
            raise ConfigError(f"agent.device: allowed are 'cpu', 'cuda' or 'cuda:N', "
                              f"got {a.device!r}")


# --- conversion -------------------------------------------------------------------------------

def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is Literal:
        return " | ".join(repr(a) for a in typing.get_args(tp))
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in typing.get_args(tp))
    if origin is tuple:
        return f"list of {_type_name(typing.get_args(tp)[0])}"
    return {type(None): "null"}.get(tp, getattr(tp, "__name__", str(tp)))


def _digits(n: int) -> int:
    """About how many decimal digits `n` has (str() refuses past 4,300)."""
    return int(abs(n).bit_length() * math.log10(2)) + 1


def _convert(tp: Any, value: Any, key: str) -> Any:
    origin = typing.get_origin(tp)
    if hasattr(value, "dtype") and hasattr(value, "tolist"):  # numpy: np.int64(5), an array
        value = value.tolist()
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{key}: expected a mapping, got {show(value)}")
        return _build(tp, value, key + ".")
    if origin is Literal:
        if value not in typing.get_args(tp):
            raise ConfigError(f"{key}: allowed are {_type_name(tp)}, got {show(value)}")
        return value
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        if value is None and type(None) in args:
            return None
        try:
            return _convert(next(a for a in args if a is not type(None)), value, key)
        except ConfigError as e:
            if type(None) not in args:
                raise
            raise ConfigError(f"{e}; or null (written null or ~)") from None
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{key}: expected a {_type_name(tp)}, got {show(value)}")
        inner = typing.get_args(tp)[0]
        return tuple(_convert(inner, v, f"{key}[{i}]") for i, v in enumerate(value))
    if tp is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        try:
            return float(value)
        except OverflowError:  # an integer beyond any float
            raise ConfigError(f"{key}: must be a finite number, got an integer of about "
                              f"{_digits(value)} digits") from None
    if tp is int and isinstance(value, float) and value.is_integer():
        if abs(value) >= 2**53:  # from 2**53 on, a float may not be the integer written
            raise ConfigError(f"{key}: {value!r} is written as a float, which holds every "
                              "whole number exactly only below 2**53 (9,007,199,254,740,992) "
                              "in size; write it as an integer, without a point or an "
                              "exponent")
        return int(value)  # 1e6 written for a count
    if tp in (int, str, bool) and type(value) is tp:
        return value
    raise ConfigError(f"{key}: expected {_type_name(tp)}, got {show(value)}")


INT64_MAX = 2**63 - 1  # the most numpy, torch and a deque (sys.maxsize) hold


def _check(f: dataclasses.Field, value: Any, key: str) -> None:
    lo, hi, lo_open = f.metadata.get("lo"), f.metadata.get("hi"), f.metadata.get("lo_open")
    if isinstance(value, tuple) and not value and not f.metadata.get("allow_empty"):
        raise ConfigError(f"{key}: must not be empty")
    for v in value if isinstance(value, tuple) else (value,):
        if v is None or isinstance(v, (str, bool)):
            continue
        if isinstance(v, float) and not math.isfinite(v):
            raise ConfigError(f"{key}: must be a finite number, got {v!r}")
        if isinstance(v, int) and abs(v) > INT64_MAX:  # what numpy and torch can hold
            raise ConfigError(f"{key}: must be a 64-bit integer (at most {INT64_MAX:,} in "
                              f"size), got an integer of about {_digits(v)} digits")
        if (lo is not None and (v < lo or (lo_open and v == lo))) or (hi is not None and v > hi):
            lo_s = "" if lo is None else f"{'>' if lo_open else '>='} {lo}"
            hi_s = "" if hi is None else f"<= {hi}"
            allowed = " and ".join(s for s in (lo_s, hi_s) if s)
            raise ConfigError(f"{key}: must be {allowed}, got {show(v)}")


def _check_keys(cls: type, keys, prefix: str = "") -> None:
    """Every key is one of `cls`'s fields, or one `ConfigError` naming it."""
    fields = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(str(k) for k in set(keys) - fields)
    if unknown:
        raise ConfigError(f"{prefix}{show(unknown[0])[1:-1]}: unknown key; allowed under "
                          f"{prefix.rstrip('.') or 'the top level'} are {sorted(fields)}")


def _known_keys(cls: type, data: dict, prefix: str = "") -> None:
    """`_check_keys` at every level of `data` (only the keys: a file in a `base:` chain is
    checked alone for them)."""
    _check_keys(cls, data, prefix)
    hints = typing.get_type_hints(cls)
    for name, value in data.items():
        if dataclasses.is_dataclass(hints[name]) and isinstance(value, dict):
            _known_keys(hints[name], value, f"{prefix}{name}.")


def _build(cls: type, data: dict, prefix: str = "") -> Any:
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    _check_keys(cls, data, prefix)
    kwargs = {}
    for name, value in data.items():
        key = prefix + name
        kwargs[name] = _convert(hints[name], value, key)
        _check(fields[name], kwargs[name], key)
    return cls(**kwargs)


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


RETIRED = {"paper-deep": " (retired: paper itself has its [400, 400] now, and paper-shallow "
                        "has [400])"}


def resolve_config_path(name: str | Path) -> Path:
    """A path to a YAML file (a leading ~ is the home folder), or the name of a packaged
    config ("paper", "smoke")."""
    if isinstance(name, str) and not name.strip():  # (Path("") is the current folder)
        names = sorted(p.stem for p in data_dir("configs").glob("*.yaml"))
        raise ConfigError(f"config {show(name)}: an empty name; give a YAML file's path or a "
                          f"packaged config: {names}")
    path = Path(os.path.expanduser(name))
    if path.is_file():
        return path
    packaged = data_dir("configs") / f"{Path(name).stem}.yaml"
    if path.suffix in ("", ".yaml") and packaged.is_file() and len(path.parts) == 1:
        return packaged  # (a folder of that name here, a comparison's, does not hide it)
    if path.is_dir():
        run = ((path / "config.yaml").is_file() and
               f" (a run directory: `arm-reach train --resume {path}` continues it, and "
               f"{path / 'config.yaml'} is its config)")
        raise ConfigError(f"config {show(str(name))}: a folder, where a YAML file belongs"
                          f"{run or ''}")
    if path.exists():  # <(printf ...), /dev/null: read once, a config may be read again
        raise ConfigError(f"config {show(str(name))}: not a regular file (a pipe or a device); "
                          "write the config to a YAML file and give its path")
    names = sorted(p.stem for p in data_dir("configs").glob("*.yaml"))
    gone = RETIRED.get(path.stem, "") if len(path.parts) == 1 else ""
    raise ConfigError(f"config {show(str(name))}: no such file{gone}; packaged configs are "
                      f"{names}")


def read_yaml_file(path: Path, damaged: str = "") -> Any:
    """A YAML file's data: a file that is not YAML, or not text in UTF-8, is one ConfigError
    naming it, `damaged` appended (what that means for a run)."""
    try:
        return read_yaml(Path(path).read_text())
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: not valid YAML ({yaml_problem(e)}){damaged}") from None
    except UnicodeDecodeError as e:
        raise ConfigError(f"{path}: not a text file in UTF-8 (byte {e.start}){damaged}") from None


def _claim(origin: dict, data: dict, where: Path | None) -> None:
    """Record in `origin` that `where` (a file; None: a dict or --set, which name themselves)
    set each key of `data`, in place of whatever set it, or the keys under it, before."""
    for key in _leaves(data):
        parts = key.split(".")  # (seed.x=1 replaces what set seed, as the error will say)
        above = {".".join(parts[:i]) for i in range(1, len(parts))}
        for k in [k for k in origin if k == key or k.startswith(f"{key}.") or k in above]:
            del origin[k]
        if where is not None:
            origin[key] = where


def _origin_of(message: str, origin: dict[str, Path]) -> Path | None:
    """The file that set the key a config error begins with (`seed: must be >= 0`), if a
    file of the chain set it, and set every other key the message names (`agent.batch_size:
    must be <= memory.capacity` is not the file's alone when --set gave the capacity)."""
    key = re.sub(r"(\[\d+\])+$", "", message.split(":", 1)[0])  # agent.hidden[0]: ...
    where = origin.get(key)
    top = {f.name for f in dataclasses.fields(Config)}  # (datetime.date is not a key)
    unquoted = re.sub(r"'[^']*'", "", message)  # (a value given, 'agent.x', is not a key)
    named = {k for k in re.findall(r"\b[a-z_]+(?:\.[a-z_]+)+\b", unquoted)
             if k.split(".")[0] in top} - {key}
    if where is None or any(origin.get(k) != where for k in named):
        return None
    return where


def _load_yaml(path: Path, seen: tuple[Path, ...] = (), origin: dict | None = None) -> dict:
    path = path.resolve()
    if path in seen:
        raise ConfigError(f"base: {path} includes itself")
    data = read_yaml_file(path)
    if data is None:  # (not the defaults: a file emptied by mistake would start hours of work)
        raise ConfigError(f"{path}: empty (no keys); write base: paper for the paper's "
                          "settings, then the keys to change")
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: the top level must be a mapping")
    try:  # this file's own keys, said with its name (a base's are, where it is read)
        _known_keys(Config, {k: v for k, v in data.items() if k != "base"})
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None
    return _with_base(data, path, seen, origin)


def _with_base(data: dict, path: Path | None, seen: tuple[Path, ...] = (),
               origin: dict | None = None) -> dict:
    """`data` over the config its `base:` names (a file beside `path`, or any config); with
    `origin`, each key's file goes in it (`_origin_of`: a bad value's error names its file)."""
    data = dict(data)
    base = data.pop("base", None)
    where = f"{path}: " if path is not None else ""
    if base is None:
        if origin is not None:
            _claim(origin, data, path)
        return data
    if not isinstance(base, str | Path) or not str(base).strip():
        raise ConfigError(f"{where}base: expected the name or path of one config, got "
                          f"{show(base)}")
    base = os.path.expanduser(base)  # `base: ~/configs/mine.yaml`, as a shell would have it
    base_path = path.parent / base if path is not None else Path(base)
    if not base_path.is_file():
        try:
            base_path = resolve_config_path(base)
        except ConfigError as e:
            if base_path.is_dir():  # (a packaged config of the name is not hidden by it)
                raise ConfigError(f"{where}base: {base_path} is a folder, where a config file "
                                  "belongs") from None
            raise ConfigError(f"{where}base: {e}") from None
    merged = _merge(_load_yaml(base_path, seen + ((path,) if path is not None else ()), origin),
                    data)
    if origin is not None:  # (after the base's: this file's win)
        _claim(origin, data, path)
    return merged


def parse_override(text: str) -> dict:
    """`agent.hidden=[400,400]` -> {"agent": {"hidden": [400, 400]}} (the value read as YAML)."""
    key, sep, raw = text.partition("=")
    if not sep or not key:
        raise ConfigError(f"--set {show(text)}: expected key.sub=value")
    if not raw.strip():  # (an unset shell variable: --set story.count=$N)
        raise ConfigError(f"--set {show(text)}: an empty value; give a value (null for none, "
                          "where the key allows it)")
    try:
        value = read_yaml(raw)
    except yaml.YAMLError as e:  # (a value the shell split at a space holds no space)
        cut = raw.count("[") + raw.count("{") > raw.count("]") + raw.count("}")
        hint = ("; a value with spaces must be quoted, as in --set 'agent.hidden=[400, 400]'"
                if raw.lstrip()[:1] in "[{" and " " not in raw.strip() and cut else "")
        raise ConfigError(f"--set {show(text)}: the value is not valid YAML "
                          f"({yaml_problem(e)}){hint}") from None
    out: dict = {}
    node = out
    parts = key.strip().split(".")
    if not all(p.strip() for p in parts):
        raise ConfigError(f"--set {show(text)}: the key {key.strip()!r} has an empty part; "
                          "expected key.sub=value, as in --set story.count=3")
    for p in parts[:-1]:
        node = node.setdefault(p, {})
    node[parts[-1]] = value
    return out


def sets_key(override: dict, key: str) -> bool:
    """Whether an override (`parse_override`'s) sets the dotted key, or replaces the mapping
    that holds it (`--set 'curriculum={condition: baseline}'`)."""
    node: object = override
    for part in key.split("."):
        if not isinstance(node, dict):
            return True
        if part not in node:
            return False
        node = node[part]
    return True


def _leaves(override: dict, prefix: str = "") -> list[str]:
    """The dotted keys an override sets: {"agent": {"tau": 1}} -> ["agent.tau"] (an empty
    mapping sets none: merged, it changes nothing)."""
    return [leaf for k, v in override.items()
            for leaf in (_leaves(v, f"{prefix}{k}.") if isinstance(v, dict) else [f"{prefix}{k}"])]


def _check_set_once(texts: list[str], sets: list[dict]) -> None:
    """Refuse two overrides of one key (or of a key and the mapping that holds it), where the
    last would win without a word."""
    seen: dict[str, str] = {}
    for text, override in zip(texts, sets):
        for leaf in _leaves(override):
            for other, before in seen.items():
                if leaf == other or leaf.startswith(f"{other}.") or other.startswith(f"{leaf}."):
                    both = min(leaf, other, key=len)
                    raise ConfigError(f"--set {show(before)} and --set {show(text)}: both set "
                                      f"{both}; give each key once")
        seen.update(dict.fromkeys(_leaves(override), text))


def override_list(overrides) -> list[str]:
    """`overrides` as a list of 'key.sub=value' strings (read once: it may be a generator), or
    a TypeError naming it: a lone string would be read a character at a time."""
    overrides = overrides if isinstance(overrides, str) else list(overrides or ())
    if isinstance(overrides, str) or not all(isinstance(o, str) for o in overrides):
        raise TypeError(f"overrides: a list of 'key.sub=value' strings, got "
                        f"{type(overrides).__name__} {show(overrides)}")
    return overrides


def load_config(source: str | Path | dict | None = None, overrides: list[str] = ()) -> Config:
    """Build a checked `Config` from a YAML path / packaged name / dict, then `--set` overrides."""
    overrides = override_list(overrides)
    sets = [parse_override(text) for text in overrides]  # first: a --set split by the shell
    for text, override in zip(overrides, sets):
        if "base" in override:
            raise ConfigError(f"--set {show(text)}: base names the config a YAML file builds "
                              "on; give that config itself, as CONFIG (e.g. `train quick`)")
    _check_set_once(overrides, sets)
    origin: dict[str, Path] = {}  # which file set each key
    if source is None:                                   # would else be read as the config
        data: dict = {}
    elif isinstance(source, dict):
        data = _with_base(source, None, origin=origin)
    elif isinstance(source, str | os.PathLike):
        data = _load_yaml(resolve_config_path(source), origin=origin)
    else:
        raise TypeError(f"source: a packaged config's name, a YAML file's path or a dict, got "
                        f"{type(source).__name__}")
    for override in sets:
        data = _merge(data, override)
        _claim(origin, override, None)  # (its error names --set's key already)
    try:
        return from_dict(data)
    except ConfigError as e:
        where = _origin_of(str(e), origin)
        if where is None:
            raise
        raise ConfigError(f"{where}: {e}") from None


def from_dict(data: dict) -> Config:
    if not isinstance(data, dict):
        raise TypeError(f"data: a mapping of config keys, got {type(data).__name__}")
    return _build(Config, data)


def checked(config: Any, prefix: str = "") -> Any:
    """A config dataclass made in code (`EnvConfig(max_steps=0)`), checked as one read from
    YAML is: an equal one, or a `ConfigError` naming the key (`prefix`, e.g. "env.", leads
    it)."""
    return _build(type(config), to_dict(config), prefix)


def checked_config(config: Any) -> Config:
    """A whole run's `Config` handed to the library (`train`, `compare`'s members), checked as
    `load_config` checks one: a `TypeError` for anything else, a `ConfigError` naming a key
    out of range (a `dataclasses.replace` is not checked when it is made)."""
    if not isinstance(config, Config):
        raise TypeError(f"config: a Config (arm_reach.load_config), got {type(config).__name__}"
                        f"{f' {show(config)}' if isinstance(config, str | Path) else ''}")
    return checked(config)


def to_dict(config: Any) -> dict:
    """A plain, YAML-ready dict (tuples become lists, numpy scalars Python numbers)."""
    def plain(v: Any) -> Any:
        if isinstance(v, tuple | list):
            return [plain(x) for x in v]
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        return v.item() if hasattr(v, "item") and hasattr(v, "dtype") else v
    return plain(dataclasses.asdict(config))


def differences(there: Config, here: Config) -> dict[str, tuple[Any, Any]]:
    """Where two configs differ: {"agent.tau": (0.001, 0.5)}, key by key, in key order."""
    def flat(d: dict, prefix: str = "") -> dict:
        out = {}
        for k, v in d.items():
            out.update(flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {prefix + k: v})
        return out
    a, b = flat(to_dict(there)), flat(to_dict(here))
    return {k: (a.get(k), b.get(k)) for k in sorted(a.keys() | b.keys()) if a.get(k) != b.get(k)}


def member_differences(there: Config, here: Config) -> dict[str, tuple[Any, Any]]:
    """`differences` but for what sets one comparison member apart from another: its seed
    and its condition."""
    return {k: v for k, v in differences(there, here).items()
            if k not in ("seed", "curriculum.condition")}


def describe(changed: dict[str, tuple[Any, Any]], most: int | None = None) -> str:
    """"agent.tau: 0.001 there, 0.5 here; ..." for `differences`; past `most` keys, "; and N
    more"."""
    shown = list(changed.items())[:most]
    more = len(changed) - len(shown)
    return "; ".join(f"{k}: {a!r} there, {b!r} here" for k, (a, b) in shown) + (
        f"; and {more} more" if more else "")


def as_overrides(values: dict[str, Any]) -> str:
    """The `--set` flags that give these values: "--set agent.update=torch ..."."""
    return " ".join(f"--set {k}={json.dumps(list(v) if isinstance(v, tuple) else v)}"
                    if not isinstance(v, str) else f"--set {k}={v}" for k, v in values.items())


def dump_config(config: Config) -> str:
    return yaml.safe_dump(to_dict(config), sort_keys=False)
