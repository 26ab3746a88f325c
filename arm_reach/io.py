"""Atomic file writes and the CSV logs of a run: a crash never leaves a half-written file."""

from __future__ import annotations

import contextlib
import csv
import errno
import io
import math
import numbers
import os
import re
import tempfile
import zipfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


NAME_MAX = 255  # bytes of a file's name (Linux, macOS)
TEMPORARY_EXTRA = 14  # what `atomic_path` adds to it: ".", ".", 8 random and its suffix of 4


@contextlib.contextmanager
def atomic_path(path: Path, suffix: str = ".tmp") -> Iterator[Path]:
    """A temporary path beside `path` to write to; it replaces `path` only if the block ends
    without an error, and is removed otherwise."""
    path = Path(path)
    with _naming(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
        with _naming(path):
            if path.is_dir():
                raise IsADirectoryError(errno.EISDIR, "a folder, where a file belongs",
                                        str(path))
            os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)


@contextlib.contextmanager
def _naming(path: Path) -> Iterator[None]:
    """A file error while writing `path` names `path`, not the temporary file beside it."""
    try:
        yield
    except OSError as e:
        if e.filename is None or Path(e.filename).parent != path.parent or e.filename == str(path):
            raise
        raise type(e)(e.errno, e.strerror, str(path)) from None


# the files a run directory holds (`training.run`), which no other command may write over
RUN_FILES = ("config.yaml", "episodes.csv", "stories.csv", "checkpoint.pt", "agent.pt",
             "metrics.json", "progress.json")
# and the files of its stories, by folder
STORY_FILES = {"checkpoints": r"story_\d+\.pt", "recordings": r"story_\d+\.npz"}
# its two CSVs' columns in order, and what their cells hold (`read_csv`'s kinds)
EPISODE_COLUMNS = {"story": "count", "episode": "count", "target_size": "number",
                   "success": "count", "steps": "count", "phase": "text", "cum_steps": "count",
                   "noise": "number"}
STORY_COLUMNS = {"story": "count", "target_index": "count", "target_x": "number",
                 "target_y": "number", "target_z": "number", "episodes": "count",
                 "steps": "count", "cum_steps": "count", "solved": "count",
                 "reliability": "number or empty", "train_success": "number or empty",
                 "test_success": "number or empty", "train_steps": "text", "test_steps": "text",
                 "main_memory": "count", "local_memory": "count", "wall_s": "number"}


def drop_stale_temporaries(run_dir: Path) -> list[Path]:
    """Remove what a killed write left in `run_dir`: `atomic_path`'s temporaries of the run's
    own files (.NAME.XXXXXXXX.tmp beside NAME), which only a process killed in the middle of
    a write leaves. Call it holding `run_lock`, when no write of the run's is under way
    (where the file system cannot lock, a process beside it might be writing one).
    Returns what it removed."""
    temporary = re.compile(r"\.(?P<name>.+)\.[a-z0-9_]{8}\.tmp")  # mkstemp's 8 letters
    own = {"": "|".join(re.escape(f) for f in RUN_FILES), **STORY_FILES}
    gone = []
    for sub, names in own.items():
        folder = Path(run_dir) / sub
        for p in folder.glob(".*.tmp") if folder.is_dir() else ():
            m = temporary.fullmatch(p.name)
            if m and re.fullmatch(names, m["name"]) and p.is_file():
                p.unlink(missing_ok=True)
                gone.append(p)
    return gone


@contextlib.contextmanager
def run_lock(run_dir: Path) -> Iterator[None]:
    """Hold an exclusive lock on the folder `run_dir` (flock on the folder itself: no file is
    added) while a process trains in it; a second process that would train the same run (a
    requeued job's resume beside the first, a train --resume of a member that a compare is
    running) is refused. The lock goes with the process, however it ends. Where the file
    system cannot lock (or fcntl is missing), no lock."""
    try:
        import fcntl
        fd = os.open(run_dir, os.O_RDONLY)
    except (ImportError, OSError):
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            from arm_reach.errors import RunInUseError
            raise RunInUseError(f"{run_dir} is in use: another arm-reach process (a train or a "
                                "compare) is training this run; wait for it, or stop it"
                                ) from None
        except OSError:  # a file system without locks (some network mounts)
            pass
        yield
    finally:
        os.close(fd)  # closing releases the lock


def is_run_dir(folder: Path) -> bool:
    """Whether `folder` is a run directory: config.yaml and a run's own files beside it (a
    comparison folder may hold a config.yaml of its own)."""
    folder = Path(folder)
    return (folder / "config.yaml").is_file() and any(
        (folder / f).is_file() for f in ("stories.csv", "checkpoint.pt", "agent.pt"))


# what a run holds before its first story ends: nothing to resume
UNBEGUN_FILES = {"config.yaml", "progress.json"}


def drop_unbegun(run_dir: Path, keep_folder: bool = False) -> bool:
    """Remove a run that no story of had finished (its folder holds only UNBEGUN_FILES): the
    files, and the folder unless `keep_folder`. Returns whether it did."""
    run_dir = Path(run_dir)
    from arm_reach.errors import RunInUseError
    try:
        with run_lock(run_dir):  # never a run that another process has begun meanwhile
            if not run_dir.is_dir() or not {p.name for p in run_dir.iterdir()} <= UNBEGUN_FILES:
                return False
            for name in UNBEGUN_FILES:
                (run_dir / name).unlink(missing_ok=True)
    except RunInUseError:
        return False
    if not keep_folder:
        run_dir.rmdir()
    return True


def runs_in(folder: Path) -> list[Path]:
    """The run directories directly in `folder` (a comparison's members), by name."""
    return sorted(p for p in Path(folder).iterdir() if (p / "config.yaml").is_file())


def _run_of(path: Path) -> Path | None:
    """The run directory whose own file `path` is (one of RUN_FILES, or a story's checkpoint
    or recording), whether or not it exists yet; None for any other path."""
    if path.name in RUN_FILES and (path.parent / "config.yaml").is_file():
        return path.parent
    own = STORY_FILES
    if (path.parent.name in own and re.fullmatch(own[path.parent.name], path.name)
            and (path.parent.parent / "config.yaml").is_file()):
        return path.parent.parent
    return None


def user_path(path: Path | str, name: str) -> Path:
    """`path` as a Path with a leading "~" read as the home folder, as a shell (and the CLI)
    would have it: a folder named "~" is never meant. Anything but a str or a path is a
    TypeError naming the argument."""
    if isinstance(path, bytes) or not isinstance(path, str | os.PathLike):
        raise TypeError(f"{name}: a path (a str or a pathlib.Path), got "
                        f"{type(path).__name__} {path!r}")
    return Path(os.path.expanduser(path))


def check_int(value, name: str) -> None:
    """An integer (a numpy one too), or a TypeError naming `name`: from Python, a 2.5 or a
    "64" would fail later, deep in the work, without a name."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name}: an integer, got {type(value).__name__} {value!r}")


def check_out(path: Path | str, flag: str, folder: bool = False,
              reads: tuple[Path | str, ...] = (), suffix: str | None = None) -> Path:
    """Refuse, before any work, an output path that cannot be written: a folder where a file is
    wanted (or a file where a folder is), a parent that is a file or cannot be written, an
    empty path, a file path ending in "/", one of a run directory's own files, a file the
    command reads (`reads`), or a name that does not end in `suffix`. Returns the path."""
    given, path = str(path), user_path(path, flag)  # (Path drops a trailing "/", and "" is ".")
    if not given.strip():
        raise ValueError(f"{flag}: an empty path; give a {'folder' if folder else 'file'}")
    if not folder and given.endswith(("/", os.sep)):
        raise ValueError(f"{flag}: {given} ends in '/', the name of a folder; give the path "
                         "of a file")
    for part in path.parts:  # (none so long can exist: a folder to be made, said first)
        if len(os.fsencode(part)) > NAME_MAX:
            raise ValueError(f"{flag}: {part[:40]}...: a name of {len(os.fsencode(part))} "
                             f"bytes; at most {NAME_MAX} fit")
    for p in (path, *path.parents):  # (a link in a parent would fail only at the write)
        if p.is_symlink() and not p.exists():
            raise ValueError(f"{flag}: {p} is a link to {os.readlink(p)}, which does not exist "
                             "(or leads back to itself); remove the link, or give another path")
    if path.exists() and not path.is_file() and not path.is_dir():
        raise ValueError(f"{flag}: {path} is not a regular file or folder (a device, FIFO or "
                         "socket); writing would replace it: give another path")
    if not folder:
        if path.is_file() and any(path.resolve() == Path(r).resolve() for r in reads):
            raise ValueError(f"{flag}: {path} is the file this command reads; give another "
                             "path")
        run = _run_of(path.resolve())
        if run is not None:
            raise ValueError(f"{flag}: {path} is a file of the run directory {run}; give a "
                             "path outside the run's own files")
    if folder and path.exists() and not path.is_dir():
        raise ValueError(f"{flag}: {path} exists and is a file; give a folder")
    if folder and path.is_dir() and not _writable(path):
        raise ValueError(f"{flag}: {path} is not writable")
    if not folder and path.is_dir():
        raise ValueError(f"{flag}: {path} is a directory; give the path of a file")
    for parent in () if folder and path.is_dir() else path.parents:  # (files go in the folder)
        if parent.exists():
            if not parent.is_dir():
                raise ValueError(f"{flag}: {parent} is a file, so {path} cannot be made")
            if not _writable(parent):
                raise ValueError(f"{flag}: {parent} is not writable")
            break
    longest = NAME_MAX - TEMPORARY_EXTRA
    if not folder and len(os.fsencode(path.name)) > longest:  # found only at the write
        raise ValueError(f"{flag}: the file's name is {len(os.fsencode(path.name))} bytes long; "
                         f"at most {longest} fit (its temporary name beside it, written first, "
                         f"adds {TEMPORARY_EXTRA} to the {NAME_MAX} a name may have)")
    if suffix is not None and path.name.lower() == suffix:  # (".pt" is a hidden file's name)
        raise ValueError(f"{flag}: the file's name is only the suffix {path.name!r}; give a "
                         f"name before it, as in agent{suffix}")
    if suffix is not None and path.suffix.lower() != suffix:
        raise ValueError(f"{flag}: the file's name must end in {suffix}, got {path.name!r}")
    return path


def json_safe(v):
    """A value for JSON: a non-finite float (which JSON cannot hold) as null."""
    return None if isinstance(v, float) and not math.isfinite(v) else v


def _writable(folder: Path) -> bool:
    """Whether a file can be made in `folder`, tried (permissions alone say yes to root on
    /sys or /proc)."""
    if not os.access(folder, os.W_OK | os.X_OK):
        return False
    try:
        with tempfile.TemporaryFile(dir=folder):
            return True
    except OSError:
        return False


def _atomic(path: Path, write) -> None:
    with atomic_path(path) as tmp:
        _synced(tmp, path, write)


def _synced(tmp: Path, path: Path, write) -> None:
    """`write(f)` into the temporary `tmp` of `path`, on disk when it returns."""
    try:
        with open(tmp, "wb") as f:  # (its close flushes again what a failed flush kept)
            write(f)
            f.flush()
            os.fsync(f.fileno())
    except OSError as e:  # a full disk: the error names the file, not "<no file>"
        if e.filename is not None or e.errno is None:
            raise
        raise type(e)(e.errno, e.strerror, str(path)) from None


def atomic_write_bytes(path: Path, data: bytes) -> None:
    _atomic(path, lambda f: f.write(data))


def atomic_write_files(files: dict[Path, bytes]) -> None:
    """Several files written as one: each goes to a temporary beside it first, and they
    replace their paths only once all are written (in the reverse of the given order, so the
    first is replaced last); an error or Ctrl-C before that leaves every path as it was."""
    with contextlib.ExitStack() as stack:
        for path, data in files.items():
            _synced(stack.enter_context(atomic_path(path)), path, lambda f, d=data: f.write(d))


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def atomic_torch_save(path: Path, obj: Any) -> None:
    import torch
    _atomic(path, lambda f: torch.save(obj, f))


def write_csv(path: Path, columns: list[str], rows: Iterable[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def read_csv(path: Path, columns: list[str] | None = None,
             kinds: dict[str, str] | None = None) -> list[dict]:
    """The rows of a CSV file with a header (which must be `columns`, if given); a row with
    more or fewer fields than the header (a file cut short or edited by hand) is refused,
    naming its line. `kinds` names columns that must be there and what their cells hold:
    "count" (digits), "number" (finite), "number or empty", or "text"; a cell that is not is
    one error naming the file, the line and the column."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{path}: a folder, where a CSV file belongs")
    if not path.is_file():
        raise FileNotFoundError(f"{path}: missing")
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:  # (a BOM, as Excel saves)
            reader = csv.DictReader(f)
            rows = list(reader)
            header = list(reader.fieldnames or [])
    except (UnicodeDecodeError, csv.Error) as e:
        raise ValueError(f"{path}: not a CSV text file ({type(e).__name__}); the file is "
                         "damaged") from None
    if columns is not None and header != list(columns):
        extra = [c for c in header if c not in columns]
        missing = [c for c in columns if c not in header]
        what = (f"an unknown column {extra[0]!r}" if extra else
                f"no column {missing[0]!r}" if missing else "its columns in another order")
        raise ValueError(f"{path}: the header has {what}; expected {','.join(columns)}; the "
                         "file is damaged")
    for line, row in enumerate(rows, start=2):
        if None in row or None in row.values():
            raise ValueError(f"{path}: line {line} has {'more' if None in row else 'fewer'} "
                             "fields than the header; the file is damaged")
    if kinds:
        missing = [c for c in kinds if c not in header]
        if missing and rows:  # (an empty file written before any row has no header to check)
            raise ValueError(f"{path}: no column {missing[0]!r}; the file is damaged")
        for line, row in enumerate(rows, start=2):
            for c, kind in kinds.items():
                if not _cell_is(row[c], kind):
                    what = "a count (digits)" if kind == "count" else "a finite number"
                    raise ValueError(f"{path}: line {line}, column {c!r}: {row[c]!r} is not "
                                     f"{what}; the file is damaged")
    return rows


def _cell_is(cell: str, kind: str) -> bool:
    if kind == "text" or (cell == "" and kind == "number or empty"):
        return True
    if kind == "count":
        return re.fullmatch(r"[0-9]+", cell) is not None
    try:
        return math.isfinite(float(cell))
    except ValueError:
        return False


def read_json(path: Path | str) -> dict:
    """A JSON file this library wrote that holds a mapping (metrics.json); a damaged one is one
    error naming it."""
    import json
    path = Path(path)
    if path.exists() and not path.is_file():
        raise ValueError(f"{path}: not a file (a folder?), where a JSON file belongs")
    if not path.is_file():
        raise FileNotFoundError(f"{path}: missing")
    def refuse(word: str):  # json reads NaN and Infinity, which this library never writes
        raise ValueError(f"{path}: holds {word}, which arm-reach never writes (null stands for a "
                         "missing number); the file is damaged")

    try:
        data = json.loads(path.read_text(), parse_constant=refuse)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not valid JSON ({e}); the file is damaged") from None
    if not isinstance(data, dict):
        raise ValueError(f"{path}: holds a {type(data).__name__}, where a mapping belongs; the "
                         "file is damaged")
    return data


def _numpy_globals() -> list:
    """What a checkpoint's numpy arrays need to be rebuilt (random states, memories)."""
    import numpy as np
    core = getattr(np, "_core", None) or np.core
    kinds = (np.bool_, np.int8, np.int16, np.int32, np.int64, np.uint8, np.uint16, np.uint32,
             np.uint64, np.float16, np.float32, np.float64)
    rebuild = core.multiarray._reconstruct  # named numpy.core before numpy 2, numpy._core since
    return [*((rebuild, f"numpy.{c}.multiarray._reconstruct") for c in ("core", "_core")),
            np.ndarray, np.dtype, *{type(np.dtype(k)) for k in kinds}]


def _is_zip(f) -> bool:
    try:
        return zipfile.is_zipfile(f)
    except Exception:  # (BadZipFile: "zipfiles that span multiple disks", from damage)
        return False


def _holds_pickle(f) -> bool:
    """Whether a zip archive holds the `data.pkl` that torch.save writes in its one folder."""
    try:
        return any(name.endswith("/data.pkl") for name in zipfile.ZipFile(f).namelist())
    except Exception:  # a damaged index (BadZipFile, UnicodeDecodeError, NotImplementedError)
        return True  # torch's own reader names the damage, or reads what it can


def load_torch(path: Path | str, what: str, map_location: str = "cpu") -> Any:
    """A torch file this library wrote (an agent or a checkpoint), loaded without running code
    from it: tensors, numpy arrays and plain data only. A missing file, a folder, a file that
    cannot be read, or one that is damaged or holds other objects is one error naming it."""
    import pickle
    import warnings

    import torch
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{path}: a folder, where {what} belongs")
    if not path.is_file():
        raise FileNotFoundError(f"{what} not found: {path}")
    with open(path, "rb") as f:  # a file that cannot be read is the OSError of its path
        if not _is_zip(f):  # torch.save writes a zip archive; pickle would guess
            raise ValueError(f"{path}: not {what}: not a torch file (a zip archive), or a "
                             "damaged one")
        f.seek(0)
        if not _holds_pickle(f):  # another zip archive (an empty one, a folder zipped)
            raise ValueError(f"{path}: not {what}: a zip archive, but not a torch file (it "
                             "holds no data.pkl)")
        f.seek(0)
        try:
            with warnings.catch_warnings(), torch.serialization.safe_globals(_numpy_globals()):
                warnings.simplefilter("ignore")
                return torch.load(f, map_location=map_location, weights_only=True)
        except pickle.UnpicklingError as e:
            if "Weights only load failed" not in str(e):
                raise ValueError(f"{path}: not {what} (damaged: {e})") from None
            raise ValueError(f"{path}: not {what}: it holds objects other than tensors, arrays "
                             "and plain data, and loading it could run code, so it was refused"
                             ) from None
        except MemoryError:
            raise
        except Exception as e:  # a truncated, empty or foreign file
            first = str(e).splitlines()[0].split(" (Could this")[0][:120] if str(e) else ""
            raise ValueError(f"{path}: not {what}: not a torch file, or a damaged one "
                             f"({type(e).__name__}{': ' + first if first else ''})") from None
