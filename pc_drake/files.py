"""Files written whole or not at all, and files read with a one-line error.

Every file the project writes goes through ``atomic_path`` (or a helper built on it): the
content goes to a unique temporary name beside the target and is renamed onto it only when
complete, so a reader (or a second writer) never sees half a file, and a process killed
mid-write leaves the previous version intact. Every file it reads back goes through a validating
reader: a user file that cannot be used is a one-line ``PcDrakeError``; a cache that cannot be
used is a warning and a rebuild (``read_cache``).

Model files and checkpoints are read with ``torch.load(weights_only=True)`` only
(``load_tensors``): a file that holds anything but plain data and tensors is refused, never run.
"""

from __future__ import annotations

import contextlib
import json
import os
import pickle
import tempfile
import warnings
from pathlib import Path
from typing import Any, Callable, Iterator, TypeVar

from pc_drake.errors import PcDrakeError, first_line

__all__ = ["atomic_path", "write_bytes_atomic", "write_text_atomic", "write_json_atomic", "read_json_object", "load_tensors",
           "read_cache"]

T = TypeVar("T")

_UMASK = os.umask(0)
os.umask(_UMASK)  # read once, at import (changing it later, in threads, would race)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A unique temporary path beside ``path`` (same suffix, so writers that add one, like
    ``np.savez``, keep it); renamed onto ``path`` when the block ends without an exception,
    removed otherwise."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes it private (0600); a plain open() would not
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` whole or not at all."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_bytes_atomic(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns ``path``."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_json_atomic(path: str | Path, obj: Any, **dumps: Any) -> Path:
    """``json.dumps(obj, **dumps)`` to ``path``, whole or not at all."""
    return write_text_atomic(path, json.dumps(obj, **dumps))


def read_json_object(path: str | Path, error: type[PcDrakeError], what: str = "file") -> dict:
    """A JSON object (dict) read from ``path``, or ``error`` with one line saying why not."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise error(f"{what} not found: {path}") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise error(f"{what} {path} is not readable JSON ({first_line(exc, 160)})") from None
    if not isinstance(data, dict):
        raise error(f"{what} {path} holds a JSON {type(data).__name__}, not an object")
    return data


def load_tensors(path: str | Path, error: type[PcDrakeError], what: str = "file", *, map_location="cpu") -> dict:
    """``torch.load(path, weights_only=True)`` as a dict, or ``error`` with one line.

    Only plain data (dict, list, str, numbers) and tensors are accepted; a file that holds any
    other object (which could run code when unpickled) is refused.
    """
    import torch

    path = Path(path)
    if not path.is_file():
        raise error(f"{what} not found: {path}")
    try:
        data = torch.load(path, map_location=map_location, weights_only=True)
    except pickle.UnpicklingError:
        raise error(f"{what} {path} holds objects other than plain data and tensors; refusing to load it") from None
    except Exception as exc:  # noqa: BLE001 - truncated, empty or not a torch file at all
        raise error(f"cannot read {what} {path}: {first_line(exc, 160)}") from None
    if not isinstance(data, dict):
        raise error(f"{what} {path} does not hold a dictionary")
    return data


def read_cache(path: str | Path, reader: Callable[[Path], T], what: str = "cache") -> T | None:
    """``reader(path)``, or None (with a warning, the file removed) when the cache file is missing
    or cannot be used: the caller rebuilds it."""
    path = Path(path)
    if not path.is_file():
        return None
    try:
        return reader(path)
    except Exception as exc:  # noqa: BLE001 - any unusable cache is rebuilt
        warnings.warn(f"{what} {path} is unusable ({first_line(exc, 160)}); rebuilding it", stacklevel=2)
        with contextlib.suppress(OSError):
            path.unlink()
        return None
