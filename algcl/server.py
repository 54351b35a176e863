"""A resident ``algcl`` process for the command line: ``algcl serve`` keeps numpy, pyopencl, the
OpenCL platform and device, OpenImageIO and algcl's modules loaded, and each ``algcl render`` that
finds it sends it its command instead of loading them again. Most of a short render's process is
that loading (docs/performance.md, "The command-line process"); a served one is Python's start, this
module and a socket.

The rule that keeps a served command the same as one run in its own process: the client sends its
arguments and folder, the server runs `algcl.cli.main` on them in that folder, and the client prints
the server's stdout and stderr and ends with its exit status. A server serves only the processes
that would have run the same way on their own: the socket's name is a hash of algcl's version and
folder, the Python that runs it, the user, and every environment variable algcl or an OpenCL
implementation reads (`SETTINGS_PREFIXES`). A client whose settings differ finds no socket under
its own name and runs the command itself; so does one that finds no server, or a server that does
not answer (then it says nothing either, since a served command and its own are the same). Only
``render`` is served, one request at a time: a client whose request the server has not taken within
`ACK_SECONDS` (it is busy with another, or stopped) runs the command itself. ``ALGCL_NO_SERVER=1``
keeps a command in its own process. A served render shows no progress bar, and Ctrl-C ends the
client only: the server finishes the render it was sent. What the server cannot see change (an
upgraded numpy, pyopencl or OpenCL implementation) needs ``algcl serve --stop`` and a new server;
algcl's own files (its modules, kernels and shipped surfaces) and the OpenCL loader's folder are
watched (`watched_folders`).

A render that ran in its own process and succeeded starts a server in the background for the next
ones (`start_in_background`), as sccache's or Gradle's client starts their daemon: the next `algcl
render` with the same settings is then served. It starts after the render's output is written, so
the render itself waits for nothing; it is detached (its own session, no terminal, no inherited
files: a caller that reads the render's output through pipes is not kept waiting), runs in ``/``,
logs to the socket's name with ``.log``, and ends after ``ALGCL_SERVER_IDLE`` seconds without a
request (`AUTO_IDLE_SECONDS` by default). None starts where `MAX_STARTED_SERVERS` of the user's
already run. ``ALGCL_SERVER_IDLE=0`` starts none; ``ALGCL_NO_SERVER=1``
neither uses nor starts one. A server binds its socket before it loads numpy and the device, so a
render that comes while it loads waits for it (at most `ACK_SECONDS`) instead of starting another.

The socket lives in a folder of the user's own under $XDG_RUNTIME_DIR, else $TMPDIR or /tmp, mode
0700, which the client and the server refuse where it is a link, another user owns it or others may
enter it. The server ends
after ``--idle`` seconds without a request (10 minutes by default), with ``algcl serve --stop``,
or on Ctrl-C; it removes its socket as it goes.

>>> socket_path({"ALGCL_CACHE_DIR": "/a"}) == socket_path({"ALGCL_CACHE_DIR": "/b"})
False
"""

from __future__ import annotations

import contextlib
import contextvars
import hashlib
import io
import json
import os
import socket
import sys
from pathlib import Path

from .version import __version__

# Environment variables that change what a command does: algcl's own, pyopencl's, and those of the
# OpenCL loader and implementations (PoCL, Intel's CPU runtime, NVIDIA's). A server serves only
# clients with the same values of every one (the socket's name hashes them).
SETTINGS_PREFIXES = ("ALGCL_", "PYOPENCL_", "POCL_", "OCL_", "OPENCL_", "CL_CONFIG_", "DPCPP_", "CUDA_",
                     "OPENBLAS_", "OMP_", "TMPDIR", "HOME", "XDG_CACHE_HOME", "LD_LIBRARY_PATH", "LD_PRELOAD",
                     "PYTHONPATH", "PYTHONHOME")
# Settings of the server itself, not of the commands it runs: not in the socket's name.
SERVER_SETTINGS = ("ALGCL_NO_SERVER", "ALGCL_SERVER_IDLE")
ACK = b"ok\n"  # the server's word that it has read a request and will answer it
ACK_SECONDS = 5.0  # a client waits this long for it, then runs the command itself (a busy or stopped server)
SERVED_COMMANDS = ("render",)
IDLE_SECONDS = 600.0  # `algcl serve`'s default
AUTO_IDLE_SECONDS = 600.0  # a server started by a render: ALGCL_SERVER_IDLE's default
# A render starts no server where this many of the user's already run (each holds its libraries and
# device, 0.3-0.4 GB of memory with Intel's CPU runtime): settings that change from render to render
# (a sweep over OpenCL implementations) do not leave a server each.
MAX_STARTED_SERVERS = 2
MAX_LOG_BYTES = 1 << 20  # a server's log, appended to by each server of its settings, starts again past this
# Unix sockets and user ids: where either is missing (Windows), every command runs in its own process.
SUPPORTED = hasattr(socket, "AF_UNIX") and hasattr(os, "getuid")
MAX_REQUEST_BYTES = 1 << 20
MAX_SOCKET_PATH = 100  # bytes: Unix sockets' paths end at 104-108 bytes, by system


def _folder(environ: dict | None = None) -> Path:
    """The user's folder of sockets (`serve` makes it, mode 0700) for a process with the environment
    *environ* (default: this one's): under $XDG_RUNTIME_DIR where set, else under $TMPDIR or /tmp
    (not `tempfile.gettempdir`, which writes a file to choose)."""
    environ = os.environ if environ is None else environ
    root = environ.get("XDG_RUNTIME_DIR") or environ.get("TMPDIR") or "/tmp"
    return Path(root) / f"algcl-{os.getuid()}"


def _folder_is_private(folder: Path) -> bool:
    """Whether the folder is a folder (not a link to one) of this user's own that no one else may enter."""
    import stat

    try:
        info = folder.lstat()
    except OSError:
        return False
    return stat.S_ISDIR(info.st_mode) and info.st_uid == os.getuid() and info.st_mode & 0o077 == 0


def watched_folders() -> tuple[Path, ...]:
    """The folders whose files' change a server cannot see, so that their modification times go
    into the socket's name: algcl's modules, its kernels and shipped surfaces (inside the package
    where installed, its siblings in a checkout: `algcl/__init__.py`) and the OpenCL loader's folder
    of implementations."""
    package = Path(__file__).resolve().parent
    data = [package / name if (package / name).is_dir() else package.parent / name
            for name in ("kernels", "surfaces")]
    return (package, *data, Path("/etc/OpenCL/vendors"))


def _modification_times(folder: Path) -> list:
    """The names and modification times of the files in *folder* (not in its subfolders: bytecode
    caches change as modules are first imported)."""
    try:
        with os.scandir(folder) as entries:
            return sorted((e.name, e.stat().st_mtime_ns) for e in entries if e.is_file())
    except OSError:
        return [(str(folder), None)]


def socket_path(environ: dict | None = None) -> Path:
    """Where the server for a process with these settings (default: this process's environment)
    listens: the hash of algcl's version and folder, the Python, `SETTINGS_PREFIXES`' values and
    the modification times of `watched_folders`' files."""
    environ = os.environ if environ is None else environ
    settings = sorted((k, v) for k, v in environ.items()
                      if k.startswith(SETTINGS_PREFIXES) and k not in SERVER_SETTINGS)
    times = [_modification_times(folder) for folder in watched_folders()]
    # The Python: its environment (a venv's prefix) and its interpreter, whichever name ran it (a
    # console script's python3 and `python -m`'s python are the same one).
    python = [sys.prefix, os.path.realpath(sys.executable)]
    key = json.dumps([__version__, str(Path(__file__).resolve().parent), python, settings, times])
    return _folder(environ) / f"{hashlib.sha256(key.encode()).hexdigest()[:24]}.sock"


def _send(path: Path, request: dict) -> dict:
    """One request to the server at *path*, its reply; OSError where the server does not take it
    within ACK_SECONDS (busy with another, stopped, dead)."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(ACK_SECONDS)
        s.connect(str(path))
        s.sendall(json.dumps(request).encode() + b"\n")
        ack = b""
        while len(ack) < len(ACK):
            chunk = s.recv(len(ACK) - len(ack))
            if not chunk:
                raise ConnectionError("the server closed the connection")
            ack += chunk
        if ack != ACK:
            raise ConnectionError("not an algcl server")
        s.settimeout(None)  # a render takes what it takes
        reply = b"".join(iter(lambda: s.recv(1 << 16), b""))
    return json.loads(reply)


def _alive(path: Path) -> bool:
    """Whether a server listens at *path* (a connection is taken, however busy it is)."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(ACK_SECONDS)
        try:
            s.connect(str(path))
        except OSError:
            return False
    return True


def forward(argv: list[str]) -> int | None:
    """Run the command *argv* on a server for this process's settings, printing its output: its exit
    status, or None where no server answers (the caller runs the command itself)."""
    if not SUPPORTED or not argv or argv[0] not in SERVED_COMMANDS:
        return None
    if os.environ.get("ALGCL_NO_SERVER", "0") not in ("", "0"):
        return None
    try:
        path = socket_path()
        if not path.exists() or not _folder_is_private(path.parent):
            return None
        umask = os.umask(0o077)  # reading the umask means setting it; put it straight back
        os.umask(umask)
        reply = _send(path, {"argv": argv, "cwd": os.getcwd(), "umask": umask})
        status, out, err = int(reply["status"]), str(reply["stdout"]), str(reply["stderr"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    except KeyboardInterrupt:
        print("algcl: interrupted; the server finishes the render it was sent", file=sys.stderr)
        return 130
    sys.stdout.write(out)
    sys.stderr.write(err)
    return status


def _serve_one(main, request: dict) -> dict:
    """Run one request's command in its folder through *main* (`algcl.cli.main`), with its output
    captured."""
    out, err = io.StringIO(), io.StringIO()
    home = os.getcwd()
    try:
        argv, cwd, umask = request["argv"], request["cwd"], request.get("umask", 0o022)
        if not (isinstance(argv, list) and all(isinstance(a, str) for a in argv) and isinstance(cwd, str)
                and type(umask) is int and 0 <= umask <= 0o777):
            raise TypeError("a request is {'argv': [str, ...], 'cwd': str, 'umask': 0-0o777}")
        if not argv or argv[0] not in SERVED_COMMANDS:
            raise ValueError(f"only {', '.join(SERVED_COMMANDS)} is served, not {argv[:1]}")
        os.chdir(cwd)
    except (OSError, KeyError, TypeError, ValueError) as exc:
        print(f"algcl: error: the server could not run the request: {exc}", file=err)
        return {"status": 1, "stdout": "", "stderr": err.getvalue()}
    own_umask = os.umask(umask)  # the client's: the files it writes get the modes its own process gives
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                # A context of its own: the server's own reporting block (algcl.progress) is not the
                # command's, whose stage lines then go to the captured stderr.
                status = contextvars.Context().run(main, argv)
            except SystemExit as exc:  # argparse: a malformed command line, or --help
                status = 0 if exc.code is None else exc.code if isinstance(exc.code, int) else 2
            except Exception:  # noqa: BLE001 - a bug: its traceback, as the command's own process shows it
                import traceback

                traceback.print_exc()
                status = 1
    finally:
        os.chdir(home)
        os.umask(own_umask)
    return {"status": status, "stdout": out.getvalue(), "stderr": err.getvalue()}


def _warm() -> None:
    """Load what a render needs before the first request: the modules and the default device."""
    from . import render, scene, write  # noqa: F401
    from .device import context_for

    context_for(None)
    with contextlib.suppress(ImportError):
        import OpenImageIO  # noqa: F401


def serve(main, idle: float = IDLE_SECONDS, log=None) -> int:
    """Serve `SERVED_COMMANDS` through *main* (`algcl.cli.main`) on `socket_path` until *idle*
    seconds pass without a request (or a ``stop`` request, or Ctrl-C); one line on *log* (default
    stderr) per request. Returns the exit status; an `AlgclError` where another server already
    serves these settings."""
    from .errors import AlgclError

    log = sys.stderr if log is None else log
    if not SUPPORTED:
        raise AlgclError("algcl serve needs Unix sockets, which this system lacks")
    _make_folder()
    path = socket_path()
    if len(os.fsencode(path)) > MAX_SOCKET_PATH:
        raise AlgclError(f"the socket's path {path} is longer than {MAX_SOCKET_PATH} bytes: set TMPDIR or "
                         "XDG_RUNTIME_DIR to a shorter folder")
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        with _locked(path):  # two servers starting at once: one takes the socket, the other is refused
            if path.exists():
                if _alive(path):
                    raise AlgclError(f"a server for these settings already runs ({path}); "
                                     "`algcl serve --stop` ends it")
                path.unlink()  # a server that died without removing it
            try:
                s.bind(str(path))
            except OSError as exc:
                raise AlgclError(f"cannot listen at {path}: {exc.strerror}") from None
            s.listen(16)  # a client that comes while the server loads waits (ACK_SECONDS at most)
        own = path.stat().st_ino
        try:
            _warm()
            s.settimeout(idle)
            print(f"algcl: serving render at {path} until {idle:g} s pass without a request "
                  f"(process {os.getpid()})", file=log, flush=True)
            while True:
                try:
                    conn, _ = s.accept()
                except TimeoutError:
                    print("algcl: idle: the server ends", file=log, flush=True)
                    return 0
                with conn:
                    if not _answer(main, conn, log):
                        return 0
        except KeyboardInterrupt:
            return 0
        finally:
            with contextlib.suppress(OSError):
                if path.stat().st_ino == own:  # not a later server's
                    path.unlink()


def _make_folder(environ: dict | None = None) -> Path:
    """The user's folder of sockets (`_folder`), made where missing; an `AlgclError` where it cannot
    be, or is not private (`_folder_is_private`)."""
    from .errors import AlgclError

    folder = _folder(environ)
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
    except OSError as exc:
        raise AlgclError(f"cannot make the server's folder {folder}: {exc.strerror}") from None
    if not _folder_is_private(folder):
        raise AlgclError(f"{folder} is not a folder of this user's own with mode 0700: no server there")
    return folder


@contextlib.contextmanager
def _locked(path: Path):
    """Hold an exclusive lock on *path*'s lock file (beside it, ``.lock``) for the block."""
    import fcntl

    from .errors import AlgclError

    lock = path.with_suffix(".lock")
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o600)
    except OSError as exc:
        raise AlgclError(f"cannot open the server's lock file {lock}: {exc.strerror}") from None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing the file releases the lock


def _answer(main, conn: socket.socket, log) -> bool:
    """Read one request from *conn* and answer it; False for a stop request."""
    conn.settimeout(ACK_SECONDS)
    data = b""
    try:
        while not data.endswith(b"\n") and len(data) <= MAX_REQUEST_BYTES:
            chunk = conn.recv(1 << 16)
            if not chunk:
                break
            data += chunk
        request = json.loads(data)
        if not isinstance(request, dict):
            return True
        conn.sendall(ACK)  # a client that gave up waiting has closed: this fails, and it is not run
    except (OSError, ValueError):
        return True
    if request.get("stop"):
        print("algcl: stopped: the server ends", file=log, flush=True)
        reply = {"status": 0, "stdout": "", "stderr": ""}
    else:
        reply = _serve_one(main, request)
        argv = request.get("argv")
        command = " ".join(argv) if isinstance(argv, list) and all(isinstance(a, str) for a in argv) else argv
        print(f"algcl: served {command!r} in {request.get('cwd')!r}: status {reply['status']}", file=log,
              flush=True)
    with contextlib.suppress(OSError):  # a client that went away (Ctrl-C) takes no answer
        conn.settimeout(None)
        conn.sendall(json.dumps(reply).encode())
    return not request.get("stop")


def stop() -> bool:
    """Ask the server for this process's settings to end; whether one was running."""
    path = socket_path()
    if not path.exists():
        return False
    try:
        _send(path, {"stop": True})
    except (OSError, ValueError):
        with contextlib.suppress(OSError):
            path.unlink()
        return False
    return True


def auto_idle_seconds(environ: dict | None = None) -> float:
    """How long a server that a render starts waits for a request (``ALGCL_SERVER_IDLE``, seconds;
    default `AUTO_IDLE_SECONDS`); 0 where none is to be started. An `AlgclError` names a value that
    is not a number of seconds, zero or more.

    >>> auto_idle_seconds({"ALGCL_SERVER_IDLE": "30"}), auto_idle_seconds({})
    (30.0, 600.0)
    """
    import math

    from .errors import AlgclError

    environ = os.environ if environ is None else environ
    text = environ.get("ALGCL_SERVER_IDLE", "").strip()
    if not text:
        return AUTO_IDLE_SECONDS
    try:
        seconds = float(text)
    except ValueError:
        seconds = math.nan
    if not (math.isfinite(seconds) and seconds >= 0):
        raise AlgclError(f"ALGCL_SERVER_IDLE must be a number of seconds, 0 or more (0: start no server), "
                         f"not {text!r}")
    return seconds


def start_in_background(argv: list[str], environ: dict) -> bool:
    """After the command *argv* ran in its own process and succeeded, with the environment *environ*
    (the one it started with, before the command changed any of it): start a server for those
    settings in the background, where *argv* is a command that is served, none listens, fewer than
    `MAX_STARTED_SERVERS` of the user's others do, ``ALGCL_NO_SERVER`` is not set and
    `auto_idle_seconds` is not 0. Whether one was started. Its output is appended to the socket's
    name with ``.log``; nothing of this process's is passed to it (open
    files, terminal, session, folder)."""
    from .errors import AlgclError

    if not (SUPPORTED and hasattr(os, "posix_spawn") and sys.executable):
        return False
    if not argv or argv[0] not in SERVED_COMMANDS:
        return False
    if environ.get("ALGCL_NO_SERVER", "0") not in ("", "0"):
        return False
    idle = auto_idle_seconds(environ)
    if idle == 0:
        return False
    try:
        folder = _make_folder(environ)
        path = socket_path(environ)
        if len(os.fsencode(path)) > MAX_SOCKET_PATH or (path.exists() and _alive(path)):
            return False
        if sum(_alive(other) for other in folder.glob("*.sock") if other != path) >= MAX_STARTED_SERVERS:
            return False
        # Appended to: two servers started at once (one refused) do not write over each other.
        log = os.open(path.with_suffix(".log"), os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600)
        try:
            if os.fstat(log).st_size > MAX_LOG_BYTES:
                os.ftruncate(log, 0)
            # The same algcl as this process's, wherever it was imported from (a checkout's root), in
            # "/" (no folder of the caller's kept busy). posix_spawn, not subprocess: this process
            # ends without waiting for it.
            code = ("import os, sys; os.chdir('/'); sys.path.insert(0, sys.argv.pop(1)); "
                    "from algcl.cli import run; run()")
            os.posix_spawn(sys.executable,
                           [sys.executable, "-c", code, str(Path(__file__).resolve().parent.parent),
                            "serve", "--idle", repr(idle)], environ,
                           file_actions=[(os.POSIX_SPAWN_OPEN, 0, os.devnull, os.O_RDONLY, 0),
                                         (os.POSIX_SPAWN_OPEN, 1, os.devnull, os.O_WRONLY, 0),
                                         (os.POSIX_SPAWN_DUP2, log, 2)],
                           setsid=True)
        finally:
            os.close(log)
    except (OSError, AlgclError):  # the render is done; a server that cannot start changes nothing
        return False
    return True
