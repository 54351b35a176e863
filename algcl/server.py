"""A resident ``algcl`` process for the command line: a server keeps numpy, pyopencl, the OpenCL
platform and device, OpenImageIO and algcl's modules loaded, and each ``algcl render`` that finds it
sends it its command instead of loading them again. Most of a short render's process is that loading
(docs/performance.md, "The command-line process"); a served one is Python's start, this module and a
socket.

The rule that keeps a served command the same as one run in its own process: the client sends its
arguments, folder and umask, the server runs `algcl.cli.main` on them in that folder, and the client
prints the server's stdout and stderr and ends with its exit status. A server serves only the
processes that would have run the same way on their own: the socket's name (`socket_path`) is a hash
of the settings read at the process's start (`settings_key`: algcl's version and folder, the Python's
environment, interpreter, version and flags, the process's CPU set, groups, priority and limits, and
every environment variable algcl, Python, OpenImageIO, an OpenCL implementation or the locale reads,
`SETTINGS_PREFIXES`) and of the modification times of algcl's files, of the site-packages folders
and of the OpenCL loader's folders (`watched_folders`). A client whose settings differ finds no
socket under its own name and runs the command itself; so does one whose settings name a folder by
a relative path, one that finds no server, a server loading or serving another request (``.busy``
locked), another client talking to it (``.client`` locked), or a server that does not take the
request within `ACK_SECONDS`; it says nothing of it either, since a served command and its own are
the same. A server ends within `CHECK_SECONDS` of its files' times changing (algcl's files edited, a
package installed or removed, the OpenCL loader's folder changed); a client with the new times looks
for another socket. Only
``render`` is served, one request at a time. A served render shows no progress bar; Ctrl-C on the
client hangs up, and the server stops the render there as Ctrl-C stops its own process's (between
bands of rows), then ends (the interrupt may have landed anywhere in algcl's state).

Servers start by themselves: a render that ran in its own process and succeeded, where an earlier
one with the same settings did too at most ``ALGCL_SERVER_IDLE`` seconds before, starts one for the
next ones as it ends (`start_in_background`; sccache's and Gradle's clients start their daemons so).
So a one-off render leaves nothing behind, and from the third of a series on each is served. The
render waits for nothing: its output is written first. The server is detached (its own session, the
default handling of the signals its starter ignored, no terminal, none of the caller's open files: a
caller that reads the render's output through pipes, or holds a lock, is not kept waiting), runs in
``/``, appends to a log beside its socket (``.log``), and ends after ``ALGCL_SERVER_IDLE`` seconds
without a request (`AUTO_IDLE_SECONDS` by default) or once it holds more memory than
`MAX_SERVER_BYTES`. None starts where `MAX_STARTED_SERVERS` of the user's already run, or where one
for these settings failed to load within that time (``.failed``). ``ALGCL_SERVER_IDLE=0`` starts
none; ``ALGCL_NO_SERVER=1`` neither uses nor starts one. ``algcl serve`` runs a server in the
foreground, logging to the terminal.

A server holds its ``.lock`` file locked for its whole life, with its process id in it (which is
how clients, starters and ``algcl serve --stop`` tell a live server from a socket left behind,
without a connection), and its ``.busy`` file while it loads and while it serves a request. It binds
its socket before it loads numpy and the device.

The socket lives in a folder of the user's own under $XDG_RUNTIME_DIR, else $TMPDIR or /tmp, mode
0700, which the client and the server refuse where it is a link, another user owns it or others may
enter it. A server ends after ``--idle`` seconds without a request (10 minutes by default), with
``algcl serve --stop`` (``--all``: every server of the user's in that folder; SIGTERM to one that
does not take the request), on SIGTERM or on Ctrl-C; it removes its socket as it goes. The files of
servers long gone are swept when a server starts (`_sweep`).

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
import threading
import time
from pathlib import Path

from .version import __version__

# Environment variables that change what a command does: algcl's own, Python's, pyopencl's,
# OpenImageIO's and its colour configuration's, and those of the OpenCL loader and implementations
# (PoCL, Intel's CPU runtime and TBB, NVIDIA's, Mesa's, AMD's ROCm, oneAPI's level zero), of the
# libraries numpy starts, and the locale (a surface file's encoding). A server serves only clients
# with the same values of every one (the socket's name hashes them).
SETTINGS_PREFIXES = ("ALGCL_", "PYTHON", "PYOPENCL_", "OPENIMAGEIO_", "OCIO", "POCL_", "OCL_", "OPENCL_",
                     "CL_CONFIG_", "DPCPP_", "SYCL_", "ONEAPI_", "ZE_", "TBB_", "CUDA_", "RUSTICL_", "MESA_",
                     "HSA_", "ROCR_", "GPU_", "AMD_", "OPENBLAS_", "OMP_", "TMPDIR", "HOME", "XDG_CACHE_HOME",
                     "XDG_RUNTIME_DIR", "LD_LIBRARY_PATH", "LD_PRELOAD", "LANG", "LC_")
# Settings of the server itself, or of Python's that change no command's result: not in the name.
# ALGCL_EVERY_PLATFORM: a server lists every platform anyway (`_warm`).
NOT_SETTINGS = ("ALGCL_NO_SERVER", "ALGCL_SERVER_IDLE", "ALGCL_EVERY_PLATFORM", "PYTHONDONTWRITEBYTECODE",
                "PYTHONUNBUFFERED")
# Settings that name files or folders: a relative one means another file in each folder, so a
# process with one is neither served nor starts a server.
PATH_SETTINGS = ("TMPDIR", "HOME", "XDG_CACHE_HOME", "XDG_RUNTIME_DIR", "LD_LIBRARY_PATH", "PYTHONPATH",
                 "PYTHONHOME", "PYTHONUSERBASE", "PYTHONPYCACHEPREFIX", "OCIO")
PATH_SUFFIXES = ("_DIR", "_PATH", "_FILENAMES", "_VENDORS", "_FILE", "_HOME")
ACK = b"ok\n"  # the server's word that it has read a request and will answer it
ACK_SECONDS = 5.0  # a client waits this long for it, then runs the command itself (a stopped server)
CHECK_SECONDS = 10.0  # a server looks this often whether its name is still its settings'
SERVED_COMMANDS = ("render",)
IDLE_SECONDS = 600.0  # `algcl serve`'s default
AUTO_IDLE_SECONDS = 600.0  # a server started by a render: ALGCL_SERVER_IDLE's default
MAX_IDLE_SECONDS = 1e7  # socket timeouts end near 9e9 s; no server needs more than ~4 months
# A render starts no server where this many of the user's already run (each holds its libraries and
# device, 0.3-0.4 GB of memory with Intel's CPU runtime): settings that change from render to render
# (a sweep over OpenCL implementations) do not leave a server each.
MAX_STARTED_SERVERS = 2
MAX_SERVER_BYTES = 2 << 30  # a server holding more memory than this ends after the request
MAX_LOG_BYTES = 1 << 20  # a server's log starts again past this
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


def relative_setting(environ: dict) -> str | None:
    """The first setting of *environ* that names a file or folder by a relative path
    (`PATH_SETTINGS`, or a name ending in one of `PATH_SUFFIXES`), as ``NAME=value``; None if none.

    >>> relative_setting({"TMPDIR": "tmp"}), relative_setting({"POCL_CACHE_DIR": "/c", "HOME": "/h"})
    ('TMPDIR=tmp', None)
    """
    for name, value in sorted(environ.items()):
        if not name.startswith(SETTINGS_PREFIXES) or name in NOT_SETTINGS:
            continue
        if not (name in PATH_SETTINGS or name.endswith(PATH_SUFFIXES)) or "://" in value:
            continue  # not a path, or a URL (OCIO's ocio://)
        parts = value.split(os.pathsep)
        if name in ("LD_LIBRARY_PATH", "PYTHONPATH") and len(parts) > 1 and "" in parts:
            return f"{name}={value}"  # an empty entry is the current folder
        for part in parts:
            if not part or os.path.isabs(part):
                continue
            if name.endswith("_FILENAMES") and "/" not in part:
                continue  # a library's bare name: the dynamic loader's search, not the folder
            return f"{name}={value}"
    return None


def watched_folders(environ: dict | None = None) -> tuple[Path, ...]:
    """The folders whose files' change a server cannot see, so that their modification times go
    into the socket's name: algcl's modules, its kernels and shipped surfaces (inside the package
    where installed, its siblings in a checkout: `algcl/__init__.py`) and the OpenCL loader's
    folders of implementations (the system's, and ``OCL_ICD_VENDORS`` where it names one)."""
    environ = os.environ if environ is None else environ
    package = Path(__file__).resolve().parent
    data = [package / name if (package / name).is_dir() else package.parent / name
            for name in ("kernels", "surfaces")]
    vendors = [Path(environ["OCL_ICD_VENDORS"])] if os.path.isdir(environ.get("OCL_ICD_VENDORS", "")) else []
    return (package, *data, Path("/etc/OpenCL/vendors"), *vendors)


def _modification_times(folder: Path) -> list:
    """The names and modification times of the files in *folder* (not in its subfolders: bytecode
    caches change as modules are first imported)."""
    try:
        with os.scandir(folder) as entries:
            return sorted((e.name, e.stat().st_mtime_ns) for e in entries if e.is_file())
    except OSError:
        return [(str(folder), None)]


_start_cpus: set | None = None  # the CPU set at the process's start: a server it starts gets it too


def _process_settings() -> list:
    """What the process inherits besides its environment that changes a render: the CPUs it may run
    on, its groups, its priority and its limits. Read at the process's start, before any library
    loads (an OpenMP runtime may bind the thread to one CPU as it loads). Not the control group's
    name, which differs from one terminal to the next (systemd's scopes)."""
    global _start_cpus
    found: list = []
    with contextlib.suppress(AttributeError, OSError):
        if _start_cpus is None:
            _start_cpus = os.sched_getaffinity(0)
        found.append(sorted(_start_cpus))
    with contextlib.suppress(AttributeError, OSError):
        found += [sorted(os.getgroups()), os.getpriority(os.PRIO_PROCESS, 0)]
    with contextlib.suppress(ImportError, OSError, ValueError):
        import resource

        found.append([resource.getrlimit(getattr(resource, name)) for name in
                      ("RLIMIT_AS", "RLIMIT_CPU", "RLIMIT_FSIZE", "RLIMIT_NOFILE", "RLIMIT_DATA")
                      if hasattr(resource, name)])
    return found


def _python_flags() -> list[str]:
    """The command-line flags of this Python that change which modules it imports or how they run
    (-O, -OO, -s, -S, -E, -I, -P, -X utf8): a server runs with them too."""
    f = sys.flags
    flags = ["-" + "O" * f.optimize] if f.optimize else []
    if f.utf8_mode and (f.ignore_environment or os.environ.get("PYTHONUTF8") != "1"):
        flags += ["-X", "utf8"]
    for name, flag in (("no_user_site", "-s"), ("no_site", "-S"), ("ignore_environment", "-E"),
                       ("isolated", "-I"), ("safe_path", "-P")):
        if getattr(f, name, 0) and not (flag in ("-s", "-E", "-P") and f.isolated):
            flags.append(flag)  # -I implies -s, -E and -P
    return flags


def _site_folder_times() -> list:
    """The modification times of the folders packages are installed in (site-packages, the user's):
    installing or removing a package changes them."""
    import site

    folders = list(getattr(site, "getsitepackages", list)())
    if site.ENABLE_USER_SITE:
        folders.append(site.getusersitepackages())
    found = []
    for folder in folders:
        with contextlib.suppress(OSError):
            found.append((folder, os.stat(folder).st_mtime_ns))
    return found


def settings_key(environ: dict | None = None) -> str:
    """The settings a server must share with its clients that do not change while a process runs:
    algcl's version and folder, the Python, `SETTINGS_PREFIXES`' values in *environ* (default: this
    process's environment) and the process's own (`_process_settings`)."""
    environ = os.environ if environ is None else environ
    settings = sorted((k, v) for k, v in environ.items()
                      if k.startswith(SETTINGS_PREFIXES) and k not in NOT_SETTINGS)
    # The Python: its environment (a venv's prefix), its interpreter whichever name ran it (a console
    # script's python3 and `python -m`'s python are the same one), its version and its flags.
    python = [sys.prefix, os.path.realpath(sys.executable), sys.version, _python_flags()]
    return json.dumps([__version__, str(Path(__file__).resolve().parent), python, settings,
                       _process_settings()])


def socket_path(environ: dict | None = None, key: str | None = None) -> Path:
    """Where the server for a process with these settings (default: this process's environment; *key*:
    its `settings_key`, computed where not given) listens: the hash of the key and of the modification
    times of `watched_folders`' files and of the folders packages are installed in (an install or
    removal changes them)."""
    environ = os.environ if environ is None else environ
    key = settings_key(environ) if key is None else key
    times = [_modification_times(folder) for folder in watched_folders(environ)]
    times.append(_site_folder_times())
    text = json.dumps([key, times])
    return _folder(environ) / f"{hashlib.sha256(text.encode()).hexdigest()[:24]}.sock"


def _locked_by_another(lock: Path) -> bool:
    """Whether another process holds *lock* (a server's ``.lock`` or ``.busy``); False where the file
    is missing or the lock is free."""
    import fcntl

    try:
        fd = os.open(lock, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)  # and the shared lock with it
    return False


def _alive(path: Path) -> bool:
    """Whether a server runs for the socket *path* (it holds the ``.lock`` beside it)."""
    return _locked_by_another(path.with_suffix(".lock"))


def _send(path: Path, request: dict) -> dict:
    """One request to the server at *path*, its reply; OSError where the server does not take it
    within ACK_SECONDS (stopped, ending, dead, or one that will not serve it)."""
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


def command_socket(argv: list[str], environ: dict) -> Path | None:
    """The socket of the server for the command *argv* with the environment *environ* (this process's,
    at its start), or None where the command is not one served, ``ALGCL_NO_SERVER`` is set or a
    setting names a relative path (`relative_setting`)."""
    if not (SUPPORTED and argv and argv[0] in SERVED_COMMANDS):
        return None
    if environ.get("ALGCL_NO_SERVER", "0") not in ("", "0") or relative_setting(environ) is not None:
        return None
    return socket_path(environ)


def forward(argv: list[str], path: Path | None) -> int | None:
    """Run the command *argv* on the server at *path* (`command_socket`), printing its output: its
    exit status, or None where no server takes it (the caller runs the command itself): none runs,
    it is loading or serving (``.busy``), another client is talking to it (``.client``), or it does
    not take the request within `ACK_SECONDS`."""
    import fcntl

    if path is None:
        return None
    try:
        if not path.exists() or not _folder_is_private(path.parent):
            return None
        if _locked_by_another(path.with_suffix(".busy")):
            return None  # loading, or serving another: this process is quicker on its own
        client = os.open(path.with_suffix(".client"), os.O_RDWR | os.O_CREAT, 0o600)
    except OSError:
        return None
    try:
        fcntl.flock(client, fcntl.LOCK_EX | fcntl.LOCK_NB)  # clients that come together: one is served
        umask = os.umask(0o077)  # reading the umask means setting it; put it straight back
        os.umask(umask)
        reply = _send(path, {"argv": argv, "cwd": os.getcwd(), "umask": umask})
        status, out, err = int(reply["status"]), str(reply["stdout"]), str(reply["stderr"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
    except KeyboardInterrupt:
        print("algcl: interrupted; the server stops the render it was sent (nothing is written unless it "
              "had finished)", file=sys.stderr)
        return 130
    finally:
        os.close(client)  # and its lock
    sys.stdout.write(out)
    sys.stderr.write(err)
    return status


def _request_fault(request) -> str | None:
    """What makes *request* one the server cannot run, or None."""
    if not isinstance(request, dict):
        return "a request is {'argv': [str, ...], 'cwd': str, 'umask': 0-0o777}"
    argv, cwd, umask = request.get("argv"), request.get("cwd"), request.get("umask", 0o022)
    if not (isinstance(argv, list) and all(isinstance(a, str) for a in argv) and isinstance(cwd, str)
            and type(umask) is int and 0 <= umask <= 0o777):
        return "a request is {'argv': [str, ...], 'cwd': str, 'umask': 0-0o777}"
    if not argv or argv[0] not in SERVED_COMMANDS:
        return f"only {', '.join(SERVED_COMMANDS)} is served, not {argv[:1]}"
    return None


def _serve_one(main, request: dict) -> dict:
    """Run one request's command in its folder through *main* (`algcl.cli.main`), with its output
    captured; the server's folder and umask are its own again after it."""
    out, err = io.StringIO(), io.StringIO()
    home = os.getcwd()
    fault = _request_fault(request)
    try:
        if fault is not None:
            raise ValueError(fault)
        os.chdir(request["cwd"])
    except (OSError, ValueError) as exc:
        print(f"algcl: error: the server could not run the request: {exc}", file=err)
        return {"status": 1, "stdout": "", "stderr": err.getvalue()}
    own_umask = os.umask(request.get("umask", 0o022))  # the client's: its files get its own modes
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                # A context of its own: the server's own reporting block (algcl.progress) is not the
                # command's, whose stage lines then go to the captured stderr.
                status = contextvars.Context().run(main, request["argv"])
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


def _lock_file(path: Path) -> int:
    """The server's lock file *path* opened (made where missing, mode 0600); an `AlgclError` where it
    cannot be."""
    from .errors import AlgclError

    try:
        return os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
    except OSError as exc:
        raise AlgclError(f"cannot open the server's lock file {path}: {exc.strerror}") from None


class _Lock:
    """An exclusive lock on a file that this process holds until `release` (or its end)."""

    def __init__(self, path: Path):
        import fcntl

        from .errors import AlgclError

        self.fd = _lock_file(path)
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self.fd)
            raise
        except OSError as exc:
            os.close(self.fd)
            raise AlgclError(f"cannot lock the server's lock file {path}: {exc.strerror}") from None

    def release(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)  # closing the file releases the lock
            self.fd = -1


class _Busy:
    """The ``.busy`` lock, taken while the server loads or serves: clients then run by themselves."""

    def __init__(self, path: Path):
        import fcntl

        self.fcntl = fcntl
        self.fd = _lock_file(path)

    def __enter__(self):
        self.fcntl.flock(self.fd, self.fcntl.LOCK_EX)

    def __exit__(self, *exc) -> None:
        self.fcntl.flock(self.fd, self.fcntl.LOCK_UN)


class _Stop(BaseException):
    """SIGTERM: the server ends at once (a request it serves is not answered: its client runs the
    command itself)."""


def check_idle(seconds: float, what: str) -> float:
    """*seconds* as a server's idle time, or an `AlgclError` naming *what* gave it."""
    import math

    from .errors import AlgclError

    if not (math.isfinite(seconds) and 0 < seconds <= MAX_IDLE_SECONDS):
        raise AlgclError(f"{what} must be a positive number of seconds up to {MAX_IDLE_SECONDS:g}, "
                         f"not {seconds:g}")
    return seconds


def serve(main, idle: float = IDLE_SECONDS, log=None) -> int:
    """Serve `SERVED_COMMANDS` through *main* (`algcl.cli.main`) on `socket_path` until *idle*
    seconds pass without a request (or a ``stop`` request, SIGTERM, Ctrl-C, or the settings' name
    changing); one line on *log* (default stderr) per request. Returns the exit status; an
    `AlgclError` where another server already serves these settings."""
    import signal

    from .errors import AlgclError

    log = sys.stderr if log is None else log
    if not SUPPORTED:
        raise AlgclError("algcl serve needs Unix sockets, which this system lacks")
    check_idle(idle, "--idle")
    environ = dict(os.environ)  # the settings: a request may change the process's own environment
    key = settings_key(environ)  # before any library loads (`_process_settings`)
    bad = relative_setting(environ)
    if bad is not None:
        raise AlgclError(f"{bad} is a relative path, and a server serves clients in every folder: "
                         "make it absolute")
    _make_folder(environ)
    path = socket_path(environ, key)
    if len(os.fsencode(path)) > MAX_SOCKET_PATH:
        raise AlgclError(f"the socket's path {path} is longer than {MAX_SOCKET_PATH} bytes: set TMPDIR or "
                         "XDG_RUNTIME_DIR to a shorter folder")
    try:
        life = _Lock(path.with_suffix(".lock"))  # held until the server ends
    except BlockingIOError:
        raise AlgclError(f"a server for these settings already runs ({path}); "
                         "algcl serve --stop ends it") from None
    with contextlib.suppress(OSError):  # at once: no earlier server's pid for `stop` to find here
        os.ftruncate(life.fd, 0)
        os.write(life.fd, f"{os.getpid()}\n".encode())  # for `stop`, where the socket does not answer
    ctrl_c: list[bool] = []

    def on_term(*_):
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # one is enough: the server is ending
        raise _Stop

    def on_int(*_):
        if not _hanging_up.is_set():  # Ctrl-C on the server itself, not a client's hang-up
            ctrl_c.append(True)
        raise KeyboardInterrupt

    previous = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    try:
        # Set here, not inherited: a server started from a shell's background job finds SIGINT ignored.
        signal.signal(signal.SIGTERM, on_term)
        signal.signal(signal.SIGINT, on_int)
        busy = _Busy(path.with_suffix(".busy"))
        with contextlib.suppress(OSError):
            path.unlink()  # a server that died without removing it: the lock was free
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
            try:
                s.bind(str(path))
            except OSError as exc:
                raise AlgclError(f"cannot listen at {path}: {exc.strerror}") from None
            try:
                with busy:  # a client that comes while the server loads runs by itself
                    s.listen(16)
                    try:
                        _warm()
                    except Exception:  # not SIGTERM or Ctrl-C while it loads: those are no failure
                        with contextlib.suppress(OSError):
                            path.with_suffix(".failed").touch(mode=0o600)  # renders start no other soon
                        raise
                print(f"algcl: serving render at {path} until {idle:g} s pass without a request "
                      f"(process {os.getpid()})", file=log, flush=True)
                return _loop(main, s, path, environ, key, idle, busy, ctrl_c, log)
            finally:
                with contextlib.suppress(OSError):
                    path.unlink()  # under the life lock: no later server's socket yet
    except (KeyboardInterrupt, _Stop):
        return 0
    finally:
        with contextlib.suppress(_Stop, KeyboardInterrupt):
            signal.signal(signal.SIGTERM, previous[0])
            signal.signal(signal.SIGINT, previous[1])
        life.release()


def _loop(main, s: socket.socket, path: Path, environ: dict, key: str, idle: float, busy: _Busy,
          ctrl_c: list, log) -> int:
    """The server's requests, one at a time, until it ends (its exit status)."""
    start_peak = _peak_bytes()
    deadline = time.monotonic() + idle  # moved on by requests served, not by connections that say nothing
    checked = time.monotonic()  # when the files' times were last compared
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            print("algcl: idle: the server ends", file=log, flush=True)
            return 0
        s.settimeout(min(left, CHECK_SECONDS))
        try:
            conn, _ = s.accept()
        except TimeoutError:
            conn = None
        except OSError as exc:  # out of file descriptors, say: the clients run by themselves meanwhile
            print(f"algcl: cannot take a connection: {exc.strerror}", file=log, flush=True)
            time.sleep(0.5)
            continue
        # At most once in CHECK_SECONDS, not per request: a client's socket name holds the files'
        # times as it found them, so one that connects found them unchanged.
        if time.monotonic() - checked >= CHECK_SECONDS and socket_path(environ, key) != path:
            print("algcl: the settings' files changed (algcl's, the installed packages or the OpenCL "
                  "loader's): the server ends", file=log, flush=True)
            if conn is not None:
                conn.close()  # unanswered: the client runs by itself
            return 0
        if time.monotonic() - checked >= CHECK_SECONDS:
            checked = time.monotonic()
        if conn is None:
            continue
        try:
            with conn, busy:
                served, go_on = _answer(main, conn, ctrl_c, log)
        except KeyboardInterrupt:  # Ctrl-C on the server before it took the request: not answered
            print("algcl: interrupted: the server ends; its client renders by itself", file=log, flush=True)
            return 0
        if served:
            deadline = time.monotonic() + idle
            _trim(log)
        if ctrl_c:
            return 0
        if not go_on:
            return 0
        held = _memory_bytes(start_peak)
        if held > MAX_SERVER_BYTES:
            print(f"algcl: the server holds {held / 2**30:.1f} GiB of memory: it ends", file=log, flush=True)
            return 0


def _peak_bytes() -> int:
    """The process's peak resident memory. It carries over a fork and exec: a server started from a
    large process begins with that process's peak."""
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * (1 if sys.platform == "darwin" else 1024)


def _memory_bytes(start_peak: int) -> int:
    """The memory the server holds: resident now (Linux), else its peak's growth past *start_peak*."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return _peak_bytes() - start_peak


def _trim(log) -> None:
    """Start the log again once past `MAX_LOG_BYTES` (a file; a terminal is left alone)."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        fd = log.fileno()
        if os.fstat(fd).st_size > MAX_LOG_BYTES and not os.isatty(fd):
            os.ftruncate(fd, 0)


# Set by the hang-up watcher just before it interrupts the main thread (the SIGINT handler then knows
# the interrupt is not Ctrl-C on the server).
_hanging_up = threading.Event()


def _watch_for_hang_up(conn: socket.socket, wake: int, done, lock) -> None:
    """Thread: where the client hangs up (Ctrl-C) before its answer, interrupt the main thread's
    command as Ctrl-C interrupts a render's own process. *wake* (a pipe's end) ends the watch."""
    import _thread
    import select

    poll = select.poll()
    poll.register(conn.fileno(), select.POLLIN | select.POLLHUP)
    poll.register(wake, select.POLLIN)
    while not done.is_set():
        events = dict(poll.poll())
        if wake in events or done.is_set():
            return
        if not events:
            continue
        try:
            gone = conn.recv(1, socket.MSG_PEEK | socket.MSG_DONTWAIT) == b""
        except BlockingIOError:
            gone = False
        except (OSError, ValueError):
            gone = True
        if gone:
            with lock:
                if not done.is_set():
                    _hanging_up.set()
                    _thread.interrupt_main()
            return
        done.wait(0.1)  # bytes after the request: not a hang-up


def _answer(main, conn: socket.socket, ctrl_c: list, log) -> tuple[bool, bool]:
    """Read one request from *conn* and answer it: whether a command was served, and whether the
    server goes on (False after a stop request, after a render its client's hang-up interrupted (the
    interrupt may have landed anywhere in algcl's state), or after Ctrl-C on the server: that
    render's client then gets no answer and runs the render itself)."""
    conn.settimeout(ACK_SECONDS)
    data = b""
    wake = None
    try:
        while not data.endswith(b"\n") and len(data) <= MAX_REQUEST_BYTES:
            chunk = conn.recv(1 << 16)
            if not chunk:
                break
            data += chunk
        if not data:
            return False, True  # a connection that says nothing
        request = json.loads(data)
        if not isinstance(request, dict):
            return False, True
        if not request.get("stop") and _request_fault(request) is None:
            cwd = request["cwd"]
            if not (os.path.isdir(cwd) and os.access(cwd, os.X_OK)):
                return False, True  # not taken: the client, which is in that folder, runs by itself
        if not request.get("stop"):
            wake = os.pipe()  # wakes the hang-up watcher at the end (made here: no files, not taken)
        conn.sendall(ACK)  # a client that gave up waiting has closed: this fails, and it is not run
    except (OSError, ValueError, RecursionError):
        for fd in wake or ():
            os.close(fd)
        return False, True
    if request.get("stop"):
        print("algcl: stopped: the server ends", file=log, flush=True)
        reply = {"status": 0, "stdout": "", "stderr": ""}
    else:
        done, lock = threading.Event(), threading.Lock()
        _hanging_up.clear()
        watcher = None
        try:
            try:
                watcher = threading.Thread(target=_watch_for_hang_up, args=(conn, wake[0], done, lock),
                                           daemon=True)
                watcher.start()
                reply = _serve_one(main, request)
            finally:
                try:
                    with lock:
                        done.set()
                    os.write(wake[1], b"x")
                    if watcher is not None and watcher.ident is not None:
                        watcher.join()
                finally:
                    os.close(wake[0])
                    os.close(wake[1])
        except KeyboardInterrupt:  # landing outside the command's own handling (a build, say)
            if not _hanging_up.is_set():
                ctrl_c.append(True)  # Ctrl-C on the server
            reply = {"status": 130, "stdout": "", "stderr": ""}
        if ctrl_c and not _hanging_up.is_set():
            print("algcl: interrupted: the server ends; its client renders by itself", file=log, flush=True)
            return True, False
        argv = request.get("argv")
        command = " ".join(argv) if isinstance(argv, list) and all(isinstance(a, str) for a in argv) else argv
        ending = "; the client hung up: the server ends" if _hanging_up.is_set() else ""
        print(f"algcl: served {command!r} in {request.get('cwd')!r}: status {reply['status']}{ending}",
              file=log, flush=True)
        if _hanging_up.is_set():
            return True, False
    with contextlib.suppress(OSError):  # a client that went away (Ctrl-C) takes no answer
        conn.settimeout(None)
        conn.sendall(json.dumps(reply).encode())
    return not request.get("stop"), not request.get("stop")


def _server_pid(lock: Path) -> int | None:
    """The process id the server holding *lock* wrote there, where that process is an algcl server
    still (Linux: its command line says so; elsewhere, where /proc is missing, not checked)."""
    try:
        pid = int(lock.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None  # a server that has not written it yet
    try:
        command = Path(f"/proc/{pid}/cmdline").read_bytes()
    except FileNotFoundError:
        return pid if not os.path.isdir("/proc/self") else None
    except OSError:
        return None
    return pid if b"algcl" in command and b"serve" in command else None


def stop(every: bool = False) -> int:
    """Ask the server for this process's settings (*every*: each of the user's servers in this
    folder) to end: how many were running. One that does not take the request within `ACK_SECONDS`
    (a long render, or loading) is sent SIGTERM: it ends at once, its client runs the render itself."""
    import signal

    if not SUPPORTED:
        return 0
    folder = _folder()
    if not _folder_is_private(folder):
        return 0
    locks = sorted(folder.glob("*.lock")) if every else [socket_path().with_suffix(".lock")]
    count = 0
    for lock in locks:
        if not _locked_by_another(lock):
            continue
        count += 1
        try:
            _send(lock.with_suffix(".sock"), {"stop": True})
        except (OSError, ValueError):
            pid = _server_pid(lock)
            if pid is not None:
                with contextlib.suppress(OSError):
                    os.kill(pid, signal.SIGTERM)
    return count


def auto_idle_seconds(environ: dict | None = None) -> float:
    """How long a server that a render starts waits for a request (``ALGCL_SERVER_IDLE``, seconds;
    default `AUTO_IDLE_SECONDS`); 0 where none is to be started. An `AlgclError` names a value that
    is not a number of seconds from 0 to `MAX_IDLE_SECONDS`.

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
    if not (math.isfinite(seconds) and 0 <= seconds <= MAX_IDLE_SECONDS):
        raise AlgclError(f"ALGCL_SERVER_IDLE must be a number of seconds from 0 to {MAX_IDLE_SECONDS:g} "
                         f"(0: start no server), not {text!r}")
    return seconds


def start_in_background(path: Path | None, environ: dict, began: float) -> bool:
    """After a command ran in its own process and succeeded, with the environment *environ* (the one
    it started with, before the command changed any of it), begun at *began* (`time.time`), whose
    server would listen at *path* (`command_socket`, computed at the process's start; None: the
    command may use none): start that server in the background, where none runs, an earlier command
    with these settings ended here at most `auto_idle_seconds` (which is not 0) before this one
    began, no server for them failed to load within that time (``.failed``), and fewer than
    `MAX_STARTED_SERVERS` of the user's others run. Whether one was started. Its output is appended
    to the socket's name with ``.log``; nothing of this process's is passed to it (open files,
    terminal, session, folder)."""
    from .errors import AlgclError

    if path is None or not (hasattr(os, "posix_spawn") and sys.executable):
        return False
    idle = auto_idle_seconds(environ)
    if idle == 0:
        return False
    try:
        folder = _make_folder(environ)
        if len(os.fsencode(path)) > MAX_SOCKET_PATH or _alive(path):
            return False
        with contextlib.suppress(OSError):
            if began - path.with_suffix(".failed").stat().st_mtime <= idle:
                return False  # it would fail again: the render's own process is the way
        seen = path.with_suffix(".seen")  # the last render with these settings that came here
        try:
            recent = began - seen.stat().st_mtime <= idle
        except OSError:
            recent = False
        seen.touch(mode=0o600)
        if not recent:
            return False  # a one-off render leaves no server behind
        others = [lock for lock in folder.glob("*.lock") if lock != path.with_suffix(".lock")]
        if sum(_locked_by_another(lock) for lock in others) >= MAX_STARTED_SERVERS:
            return False
        _sweep(others)
        _spawn_server(path, environ, idle)
    except (OSError, AlgclError):  # the render is done; a server that cannot start changes nothing
        return False
    return True


SERVER_FILES = (".lock", ".busy", ".client", ".seen", ".failed", ".log", ".sock")


def _sweep(locks: list[Path], age: float = 86400.0) -> None:
    """Remove the files of servers long gone (none holds the lock, none of the files changed within
    *age* seconds): every edit of algcl's files or package install gives the settings a new name."""
    now = time.time()
    for lock in locks:
        files = [lock.with_suffix(s) for s in SERVER_FILES]
        times = []
        for f in files:
            with contextlib.suppress(OSError):
                times.append(f.lstat().st_mtime)
        if times and now - max(times) > age and not _locked_by_another(lock):
            for f in files:
                with contextlib.suppress(OSError):
                    f.unlink()


def _spawn_server(path: Path, environ: dict, idle: float) -> None:
    """Start ``algcl serve --idle IDLE`` detached: the same Python with the same flags
    (`_python_flags`) and the same algcl as this process's (wherever it was imported from, a
    checkout's root included), in a session of its own, in ``/``, its input and output /dev/null,
    its errors appended to the log; every file this process has open for its children closed in it."""
    import signal

    log = os.open(path.with_suffix(".log"), os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600)
    try:
        if os.fstat(log).st_size > MAX_LOG_BYTES:
            os.ftruncate(log, 0)
        fds = "/proc/self/fd" if os.path.isdir("/proc/self/fd") else "/dev/fd"
        inherited = [int(fd) for fd in os.listdir(fds) if fd.isdigit() and int(fd) > 2]
        closing = [(os.POSIX_SPAWN_CLOSE, fd) for fd in inherited if fd != log and _inheritable(fd)]
        # sys.path's '' (the folder: the server changes into each client's) goes, and algcl's root
        # comes first where it is not on the path already.
        code = ("import os, sys; os.getsid(0) == os.getpid() or os.setsid(); os.chdir('/'); "
                "root = sys.argv.pop(1); "
                "sys.path[:] = [p for p in sys.path if p]; root in sys.path or sys.path.insert(0, root); "
                "from algcl.cli import run; run()")
        root = str(Path(__file__).resolve().parent.parent)
        argv = [sys.executable, *_python_flags(), "-c", code, root, "serve", "--idle", repr(idle)]
        actions = [(os.POSIX_SPAWN_OPEN, 0, os.devnull, os.O_RDONLY, 0),
                   (os.POSIX_SPAWN_OPEN, 1, os.devnull, os.O_WRONLY, 0), (os.POSIX_SPAWN_DUP2, log, 2),
                   *closing]
        # Signals this process ignores or blocks (a shell's background job ignores SIGINT) are not
        # the server's.
        signals = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT, signal.SIGPIPE}
        # A child gets the calling thread's CPU set, which a library loaded since (OpenMP) may have
        # narrowed: the server's must be the one the key was read with.
        with contextlib.suppress(AttributeError, OSError, TypeError):
            if _start_cpus is not None and os.sched_getaffinity(0) != _start_cpus:
                os.sched_setaffinity(0, _start_cpus)
        try:
            os.posix_spawn(sys.executable, argv, environ, file_actions=actions, setsid=True,
                           setsigdef=signals, setsigmask=())
        except NotImplementedError:  # no POSIX_SPAWN_SETSID here: the server's os.setsid() does it
            os.posix_spawn(sys.executable, argv, environ, file_actions=actions, setsigdef=signals,
                           setsigmask=())
    finally:
        os.close(log)


def _inheritable(fd: int) -> bool:
    try:
        return os.get_inheritable(fd)
    except OSError:
        return False
