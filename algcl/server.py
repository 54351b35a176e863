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
algcl's own files and the OpenCL loader's folder are watched (`WATCHED`).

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
# Files whose change a server cannot see: algcl's own (an editable install's edits) and the OpenCL
# loader's folder of implementations. Their modification times go into the socket's name too; an
# upgrade of numpy, pyopencl or an OpenCL implementation needs `algcl serve --stop` and a new server.
WATCHED = (Path(__file__).resolve().parent, Path("/etc/OpenCL/vendors"))
ACK = b"ok\n"  # the server's word that it has read a request and will answer it
ACK_SECONDS = 5.0  # a client waits this long for it, then runs the command itself (a busy or stopped server)
SERVED_COMMANDS = ("render",)
IDLE_SECONDS = 600.0
# Unix sockets and user ids: where either is missing (Windows), every command runs in its own process.
SUPPORTED = hasattr(socket, "AF_UNIX") and hasattr(os, "getuid")
MAX_REQUEST_BYTES = 1 << 20
MAX_SOCKET_PATH = 100  # bytes: Unix sockets' paths end at 104-108 bytes, by system


def _folder() -> Path:
    """The user's folder of sockets (`serve` makes it, mode 0700): under $XDG_RUNTIME_DIR where set,
    else under $TMPDIR or /tmp (not `tempfile.gettempdir`, which writes a file to choose)."""
    root = os.environ.get("XDG_RUNTIME_DIR") or os.environ.get("TMPDIR") or "/tmp"
    return Path(root) / f"algcl-{os.getuid()}"


def _folder_is_private(folder: Path) -> bool:
    """Whether the folder is a folder (not a link to one) of this user's own that no one else may enter."""
    import stat

    try:
        info = folder.lstat()
    except OSError:
        return False
    return stat.S_ISDIR(info.st_mode) and info.st_uid == os.getuid() and info.st_mode & 0o077 == 0


def socket_path(environ: dict | None = None) -> Path:
    """Where the server for a process with these settings (default: this process's environment)
    listens: the hash of algcl's version and folder, the Python, and `SETTINGS_PREFIXES`' values."""
    environ = os.environ if environ is None else environ
    settings = sorted((k, v) for k, v in environ.items()
                      if k.startswith(SETTINGS_PREFIXES) and k != "ALGCL_NO_SERVER")
    times = []
    for folder in WATCHED:
        try:
            times += sorted((p.name, p.stat().st_mtime_ns) for p in folder.iterdir())
        except OSError:
            times.append((str(folder), None))
    key = json.dumps([__version__, str(Path(__file__).resolve().parent), sys.executable, settings, times])
    return _folder() / f"{hashlib.sha256(key.encode()).hexdigest()[:24]}.sock"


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
        reply = _send(path, {"argv": argv, "cwd": os.getcwd()})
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
        argv, cwd = request["argv"], request["cwd"]
        if not (isinstance(argv, list) and all(isinstance(a, str) for a in argv) and isinstance(cwd, str)):
            raise TypeError("a request is {'argv': [str, ...], 'cwd': str}")
        if not argv or argv[0] not in SERVED_COMMANDS:
            raise ValueError(f"only {', '.join(SERVED_COMMANDS)} is served, not {argv[:1]}")
        os.chdir(cwd)
    except (OSError, KeyError, TypeError, ValueError) as exc:
        print(f"algcl: error: the server could not run the request: {exc}", file=err)
        return {"status": 1, "stdout": "", "stderr": err.getvalue()}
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
    folder = _folder()
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
    except OSError as exc:
        raise AlgclError(f"cannot make the server's folder {folder}: {exc.strerror}") from None
    if not _folder_is_private(folder):
        raise AlgclError(f"{folder} is not a folder of this user's own with mode 0700: no server there")
    path = socket_path()
    if len(os.fsencode(path)) > MAX_SOCKET_PATH:
        raise AlgclError(f"the socket's path {path} is longer than {MAX_SOCKET_PATH} bytes: set TMPDIR or "
                         "XDG_RUNTIME_DIR to a shorter folder")
    if path.exists():
        if _alive(path):
            raise AlgclError(f"a server for these settings already runs ({path}); "
                             "`algcl serve --stop` ends it")
        path.unlink()  # a server that died without removing it
    _warm()
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        try:
            s.bind(str(path))
        except OSError as exc:
            raise AlgclError(f"cannot listen at {path}: {exc.strerror}") from None
        own = path.stat().st_ino
        try:
            s.listen(16)
            s.settimeout(idle)
            print(f"algcl: serving render at {path} until {idle:g} s pass without a request", file=log,
                  flush=True)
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
