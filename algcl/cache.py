"""A small cache of generated artefacts, keyed by content hash (the key includes the compiler's
version and its options, such as the coefficient form: see ``compiler._structure_key``).

Two kinds of entry: JSON (`load`, `store`: the compiled surface, the device probes) and bytes
(`load_bytes`, `store_bytes`: the OpenCL program binaries `algcl.program.build` keeps, in the
folder ``binaries`` of the cache). ``ALGCL_NO_CACHE=1`` switches both off, ``ALGCL_NO_BINARIES=1``
the binaries only (`binaries_enabled`); ``ALGCL_CACHE_DIR`` moves them. A corrupt or read-only cache
never breaks a run: the entry is rebuilt, or the run goes on uncached. A bytes entry carries the
SHA-256 of its contents, so a truncated or altered file is found and dropped before anything reads
it as a binary; and a caller tries an entry inside `trying_bytes`, so an entry that crashed the
process trying it (an OpenCL driver may crash on a binary it made itself) is dropped by the next
`load_bytes` instead of crashing every later run.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

BINARIES = "binaries"  # the folder of the bytes entries, inside `directory()`
TRIALS = "trials"  # inside BINARIES: the marks of entries being tried, empty but for loads under way
_DIGEST = 32  # bytes of SHA-256 ahead of a bytes entry's contents


def directory() -> Path:
    """Where cached entries live."""
    root = os.environ.get("ALGCL_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "algcl")
    return Path(root)


def enabled() -> bool:
    """Whether caching is on (``ALGCL_NO_CACHE`` unset, empty or 0)."""
    return os.environ.get("ALGCL_NO_CACHE", "") in ("", "0")


def binaries_enabled() -> bool:
    """Whether program binaries are kept and looked up: caching on and ``ALGCL_NO_BINARIES`` unset,
    empty or 0. Off suits a run that builds each program once (a test session, a sweep over new
    surfaces): PoCL gives a program's binary only after compiling each of its kernels once more, for
    a work-group size left open, which is more than the first build itself costs
    (docs/performance.md), and PoCL keeps its own compiled kernels in ``POCL_CACHE_DIR`` anyway."""
    return enabled() and os.environ.get("ALGCL_NO_BINARIES", "") in ("", "0")



def load(kind: str, key: str) -> dict | None:
    """The cached JSON entry, or None when absent, unreadable or caching is off."""
    if not enabled():
        return None
    try:
        return json.loads((directory() / f"{kind}-{key}.json").read_text())
    except (OSError, ValueError):
        return None


def store(kind: str, key: str, value: dict) -> None:
    """Write an entry atomically (readers never see half of one); failures are ignored, and an
    interrupted write (Ctrl-C) leaves no temporary file behind."""
    if enabled():
        _write(directory(), f"{kind}-{key}.json", json.dumps(value).encode())


def bytes_path(kind: str, key: str) -> Path:
    """The file a bytes entry lives in."""
    return directory() / BINARIES / f"{kind}-{key}.bin"


def load_bytes(kind: str, key: str) -> bytes | None:
    """The cached bytes entry, or None when absent, unreadable, not what was stored (its checksum
    differs: the file is then removed) or binaries are off (`binaries_enabled`)."""
    if not binaries_enabled():
        return None
    if _crashed(kind, key):
        discard_bytes(kind, key)
        return None
    path = bytes_path(kind, key)
    try:
        data = path.read_bytes()
    except OSError:
        return None
    digest, contents = data[:_DIGEST], data[_DIGEST:]
    if len(digest) < _DIGEST or hashlib.sha256(contents).digest() != digest:
        discard_bytes(kind, key)
        return None
    return contents


def store_bytes(kind: str, key: str, contents: bytes) -> None:
    """Write a bytes entry atomically, with its checksum (not where binaries are off); failures are
    ignored, as in `store`."""
    if binaries_enabled():
        _write(directory() / BINARIES, bytes_path(kind, key).name,
               hashlib.sha256(contents).digest() + contents)


def discard_bytes(kind: str, key: str) -> None:
    """Remove a bytes entry (one that turned out unusable) and its trial marks; a missing one is no
    error."""
    path = bytes_path(kind, key)
    for mark in [path, *_trials(path)]:
        with contextlib.suppress(OSError):
            mark.unlink()


@contextlib.contextmanager
def trying_bytes(kind: str, key: str) -> Iterator[None]:
    """Mark the entry as being tried by this process for the time of the block: a mark left behind
    (the process died in the block) makes the next `load_bytes` of the entry drop it."""
    mark = trial_mark(bytes_path(kind, key), os.getpid())
    try:
        mark.parent.mkdir(exist_ok=True)
        mark.touch()
    except OSError:
        mark = None
    try:
        yield
    finally:
        if mark is not None:
            with contextlib.suppress(OSError):
                mark.unlink()


def trial_mark(path: Path, pid: int) -> Path:
    """The mark that process *pid* is trying the bytes entry *path*: a folder of its own (`TRIALS`), so
    that looking for an entry's marks reads a folder that is empty but while loads are under way,
    not the folder of every entry."""
    return path.parent / TRIALS / f"{path.name}.trial-{pid}"


def _trials(path: Path) -> list[Path]:
    try:
        return list((path.parent / TRIALS).glob(f"{path.name}.trial-*"))
    except OSError:
        return []


def _crashed(kind: str, key: str) -> bool:
    """Whether a process that tried the entry died before its trial ended (a mark whose process
    is gone; a live process's mark is a trial under way)."""
    for mark in _trials(bytes_path(kind, key)):
        pid = mark.name.rpartition("-")[2]
        if not pid.isdigit() or not _alive(int(pid)):
            return True
    return False


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return False  # this process is not in a trial when it loads
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # someone else's process: it exists
        return True
    return True


def _write(folder: Path, name: str, data: bytes) -> None:
    """*data* into folder/name through a temporary file in the same folder and a rename."""
    tmp = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{name}-", suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, folder / name)
        tmp = None
    except OSError:
        pass
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
