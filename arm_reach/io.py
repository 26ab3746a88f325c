"""Atomic file writes and the CSV logs of a run: a crash never leaves a half-written file."""

from __future__ import annotations

import contextlib
import csv
import io
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: Path, suffix: str = ".tmp") -> Iterator[Path]:
    """A temporary path beside `path` to write to; it replaces `path` only if the block ends
    without an error, and is removed otherwise."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)


def check_out(path: Path | str, flag: str, folder: bool = False) -> Path:
    """Refuse, before any work, an output path that cannot be written: a folder where a file is
    wanted (or a file where a folder is), a parent that is a file, or an empty path. Returns
    the path."""
    if not str(path).strip():
        raise ValueError(f"{flag}: an empty path; give a {'folder' if folder else 'file'}")
    path = Path(path)
    if folder and path.exists() and not path.is_dir():
        raise ValueError(f"{flag}: {path} exists and is a file; give a folder")
    if folder and path.is_dir() and not os.access(path, os.W_OK | os.X_OK):
        raise ValueError(f"{flag}: {path} is not writable")
    if not folder and path.is_dir():
        raise ValueError(f"{flag}: {path} is a directory; give the path of a file")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ValueError(f"{flag}: {parent} is a file, so {path} cannot be made")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise ValueError(f"{flag}: {parent} is not writable")
            break
    return path


def _atomic(path: Path, write) -> None:
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        write(f)
        f.flush()
        os.fsync(f.fileno())


def atomic_write_bytes(path: Path, data: bytes) -> None:
    _atomic(path, lambda f: f.write(data))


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


def read_csv(path: Path) -> list[dict]:
    """The rows of a CSV file with a header; a row with more or fewer fields than the header
    (a file cut short or edited by hand) is refused, naming its line."""
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{path}: a folder, where a CSV file belongs")
    if not path.is_file():
        raise FileNotFoundError(f"{path}: missing")
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except (UnicodeDecodeError, csv.Error) as e:
        raise ValueError(f"{path}: not a CSV text file ({type(e).__name__}); the file is "
                         "damaged") from None
    for line, row in enumerate(rows, start=2):
        if None in row or None in row.values():
            raise ValueError(f"{path}: line {line} has {'more' if None in row else 'fewer'} "
                             "fields than the header; the file is damaged")
    return rows
