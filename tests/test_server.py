"""`algcl serve` and the renders it runs (algcl.server): a served render writes what the render's own
process writes, says the same, ends with the same status; a client whose settings differ, or that
finds no live server, runs the command itself."""

import os
import queue
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not hasattr(os, "getuid"), reason="Unix sockets and user ids")


@pytest.fixture
def env(tmp_path):
    """The environment of the test's processes: its own cache and a short temporary folder (a Unix
    socket's path has ~100 characters at most), so the server is the test's own."""
    short = tempfile.mkdtemp(prefix="s", dir="/tmp")
    environ = {k: v for k, v in os.environ.items() if k not in ("ALGCL_NO_SERVER", "XDG_RUNTIME_DIR")}
    # A render in its own process starts no server here (ALGCL_SERVER_IDLE=0) unless a test says so.
    yield {**environ, "ALGCL_CACHE_DIR": str(tmp_path / "cache"), "TMPDIR": short, "ALGCL_SERVER_IDLE": "0"}
    shutil.rmtree(short, ignore_errors=True)


def _algcl(args, cwd, env, **extra):
    return subprocess.run([sys.executable, "-m", "algcl.cli", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300, env={**env, **extra})


class Server:
    """An `algcl serve` process; its log lines read as they come."""

    def __init__(self, env, cwd, idle=120, proc=None):
        command = [sys.executable, "-m", "algcl.cli", "serve", "--idle", str(idle)]
        self.proc = proc or subprocess.Popen(command, cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                                             stderr=subprocess.PIPE, text=True)
        self.lines = queue.Queue()
        threading.Thread(target=lambda: [self.lines.put(x) for x in self.proc.stderr], daemon=True).start()
        if proc is None:
            first = self.line()
            assert first.startswith("algcl: serving render at "), first
            self.socket = first.split(" at ")[1].split(" until ")[0]

    def line(self, timeout: float = 120) -> str:
        """The server's next log line; an AssertionError where none comes within *timeout* seconds."""
        try:
            return self.lines.get(timeout=timeout).strip()
        except queue.Empty:
            raise AssertionError(f"no line from the server within {timeout} s") from None

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(30)


@pytest.fixture
def server(env, tmp_path):
    s = Server(env, tmp_path)
    yield s
    s.close()


def test_a_served_render_writes_and_says_what_its_own_process_does(server, env, tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    args = ["render", "sphere", "--size", "48x32"]
    served = _algcl([*args, "-o", "served.png"], work, env)
    assert served.returncode == 0, served.stderr
    assert server.line() == f"algcl: served 'render sphere --size 48x32 -o served.png' in '{work}': status 0"
    own = _algcl([*args, "-o", "own.png"], work, env, ALGCL_NO_SERVER="1")
    assert own.returncode == 0, own.stderr
    import OpenImageIO as oiio

    a, b = (oiio.ImageBuf(str(work / f"{n}.png")) for n in ("served", "own"))
    assert (a.get_pixels(oiio.UINT8) == b.get_pixels(oiio.UINT8)).all()
    meta = [{m.name: m.value for m in x.spec().extra_attribs
             if m.name not in ("algcl:render_seconds", "oiio:SourcePath")} for x in (a, b)]
    assert meta[0] == meta[1] and meta[0]["algcl:file"] == "sphere"
    assert served.stderr.startswith("served.png: 48x32, ") and own.stderr.startswith("own.png: 48x32, ")
    # Mistakes: the same message and status either way, nothing written.
    for bad, status in ((["render", "no-such-surface", "-o", "x.png"], 1), (["render", "sphere"], 2),
                        (["render", "sphere", "-o", "x.png", "--size", "0x3"], 2)):
        served, own = _algcl(bad, work, env), _algcl(bad, work, env, ALGCL_NO_SERVER="1")
        assert (served.returncode, served.stderr) == (own.returncode, own.stderr) and own.returncode == status
        assert server.line().endswith(f"status {status}")
    assert not (work / "x.png").exists()


def test_a_served_render_loads_neither_numpy_nor_pyopencl(server, env, tmp_path):
    command = [sys.executable, "-X", "importtime", "-m", "algcl.cli", "render", "sphere", "--size", "8x8",
               "-o", str(tmp_path / "s.png")]
    done = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr
    assert server.line().endswith("status 0")
    imported = {line.split("|")[-1].strip() for line in done.stderr.splitlines()
                if line.startswith("import time:")}
    assert "algcl.server" in imported and not imported & {"numpy", "pyopencl", "algcl.scene", "OpenImageIO"}


def test_other_settings_or_no_live_server_mean_the_render_runs_in_its_own_process(env, tmp_path):
    server = Server(env, tmp_path)
    try:
        # Another value of a setting algcl reads: a server of its own would serve it, not this one.
        other = _algcl(["render", "sphere", "--size", "8x8", "-o", "a.png"], tmp_path, env,
                       ALGCL_SOLVER_NOTE="other")
        assert other.returncode == 0, other.stderr
        # A second server for the same settings is refused while the first runs.
        second = _algcl(["serve"], tmp_path, env)
        assert second.returncode == 1 and "already runs" in second.stderr
        served = _algcl(["render", "sphere", "--size", "8x8", "-o", "b.png"], tmp_path, env)
        assert served.returncode == 0
        assert server.line().startswith("algcl: served 'render sphere --size 8x8 -o b.png'")  # not a.png
        # A server killed without a word leaves its socket: clients run by themselves, a new server
        # takes the socket over.
        server.proc.send_signal(signal.SIGKILL)
        server.proc.wait(30)
        assert os.path.exists(server.socket)
        alone = _algcl(["render", "sphere", "--size", "8x8", "-o", "c.png"], tmp_path, env)
        assert alone.returncode == 0 and (tmp_path / "c.png").stat().st_size > 0
    finally:
        server.close()
    again = Server(env, tmp_path)
    try:
        assert again.socket == server.socket
        assert _algcl(["serve", "--stop"], tmp_path, env).returncode == 0
        assert again.line() == "algcl: stopped: the server ends"
        assert again.proc.wait(30) == 0 and not os.path.exists(again.socket)
    finally:
        again.close()
    assert "no server runs" in _algcl(["serve", "--stop"], tmp_path, env).stderr


def test_an_idle_server_ends_by_itself(env, tmp_path):
    s = Server(env, tmp_path, idle=0.5)
    try:
        began = time.monotonic()
        assert s.proc.wait(60) == 0 and s.line() == "algcl: idle: the server ends"
        assert time.monotonic() - began < 30 and not os.path.exists(s.socket)
    finally:
        s.close()
    bad = _algcl(["serve", "--idle", "-1"], tmp_path, env)
    assert bad.returncode == 1 and "--idle must be a positive number" in bad.stderr


def test_a_request_the_server_cannot_run_is_answered_not_fatal(tmp_path):
    """`_serve_one`: a malformed request, a folder that is gone and a command's own bug each give a
    status of 1 and a message, and the server's folder stays its own."""
    from algcl.server import _serve_one

    def buggy(argv):
        print("started")
        raise RuntimeError("a bug")

    home = os.getcwd()
    gone = str(tmp_path / "gone")
    for request, words in (({"argv": "render", "cwd": "/"}, "a request is"),
                           ({"argv": ["compile", "x"], "cwd": "/"}, "only render is served"),
                           ({"argv": ["render"], "cwd": gone}, "could not run the request")):
        reply = _serve_one(buggy, request)
        assert reply["status"] == 1 and words in reply["stderr"] and os.getcwd() == home
    reply = _serve_one(buggy, {"argv": ["render"], "cwd": str(tmp_path)})
    assert reply["status"] == 1 and reply["stdout"] == "started\n"
    assert "RuntimeError: a bug" in reply["stderr"] and os.getcwd() == home


def test_a_stopped_server_or_a_malformed_request_leaves_clients_working(env, tmp_path):
    """A server that takes no request within ACK_SECONDS (here: stopped by SIGSTOP) leaves the client to
    run the command itself, and never runs the request it gave up on; a request that is not a command
    is answered and the server goes on."""
    import json
    import socket

    from algcl.server import ACK_SECONDS

    s = Server(env, tmp_path)
    try:
        s.proc.send_signal(signal.SIGSTOP)
        began = time.monotonic()
        alone = _algcl(["render", "sphere", "--size", "8x8", "-o", "alone.png"], tmp_path, env)
        assert alone.returncode == 0 and (tmp_path / "alone.png").stat().st_size > 0
        assert time.monotonic() - began >= ACK_SECONDS
        s.proc.send_signal(signal.SIGCONT)
        for request in ({"argv": [1], "cwd": "/"}, {"argv": None}, "not a request"):
            with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as c:
                c.connect(s.socket)
                c.sendall(json.dumps(request).encode() + b"\n")
                b"".join(iter(lambda c=c: c.recv(1 << 16), b""))
        served = _algcl(["render", "sphere", "--size", "8x8", "-o", "served.png"], tmp_path, env)
        assert served.returncode == 0
        lines = [s.line() for _ in range(3)]
        assert lines[-1].startswith("algcl: served 'render sphere --size 8x8 -o served.png'"), lines
        assert not any("alone.png" in line for line in lines)  # the request the client gave up on
    finally:
        s.close()


def test_a_socket_path_too_long_is_refused_by_the_server_and_passed_over_by_clients(env, tmp_path):
    deep = tmp_path / ("d" * 60) / ("e" * 60)
    deep.mkdir(parents=True)
    long_env = {**env, "TMPDIR": str(deep)}
    refused = _algcl(["serve"], tmp_path, long_env)
    assert refused.returncode == 1 and "longer than 100 bytes: set TMPDIR" in refused.stderr
    done = _algcl(["render", "sphere", "--size", "8x8", "-o", "s.png"], tmp_path, long_env)
    assert done.returncode == 0


def _log_with(log, words: str, seconds: float = 120) -> str:
    """The server's log once it holds *words* (waiting up to *seconds*)."""
    deadline = time.monotonic() + seconds
    text = ""
    while time.monotonic() < deadline:
        text = log.read_text() if log.exists() else ""
        if words in text:
            return text
        time.sleep(0.05)
    raise AssertionError(f"{log} never said {words!r}: {text!r}")


def _ended(sock, seconds: float = 60) -> bool:
    """Whether the server of *sock* ends (its socket removed) within *seconds*."""
    deadline = time.monotonic() + seconds
    while sock.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    return not sock.exists()


def _seen(env):
    """The socket, and a mark as if a render with *env*'s settings had just run in its own process
    (the second such render within ALGCL_SERVER_IDLE starts a server)."""
    from algcl.server import _make_folder, socket_path

    _make_folder(env)
    sock = socket_path(env)
    sock.with_suffix(".seen").touch()
    return sock


def test_a_second_render_in_its_own_process_starts_a_detached_server_that_serves_the_next(env, tmp_path):
    import OpenImageIO as oiio

    from algcl.server import socket_path

    auto = {**env, "ALGCL_SERVER_IDLE": "120"}
    sock = socket_path(auto)
    log = sock.with_suffix(".log")
    work = tmp_path / "work"
    work.mkdir()
    args = [sys.executable, "-m", "algcl.cli", "render", "sphere", "--size", "48x32"]
    one_off = _algcl(["render", "sphere", "--size", "8x8", "-o", "first.png"], work, auto)
    assert one_off.returncode == 0 and not log.exists()  # a one-off render leaves nothing behind
    # The second starts one. Read through pipes, it ends when its own process does, and the server
    # holds nothing of its: not its output, nor a file it was given (a lock's, another pipe's).
    keep_r, keep_w = os.pipe()
    second = subprocess.Popen([*args, "-o", "own.png"], cwd=work, env=auto, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, umask=0o022, pass_fds=(keep_w,))
    os.close(keep_w)
    out, err = second.communicate(timeout=300)
    assert second.returncode == 0 and err.startswith("own.png: 48x32, "), err
    text = _log_with(log, "algcl: serving render at")
    pid = int(text.split("(process ")[1].split(")")[0])
    try:
        import select

        assert select.select([keep_r], [], [], 30)[0] and os.read(keep_r, 1) == b""
        assert os.getsid(pid) == pid != os.getsid(0)  # a session of its own: no terminal, no job
        if os.path.isdir(f"/proc/{pid}"):
            assert os.readlink(f"/proc/{pid}/cwd") == "/"
            fds = {int(fd): os.readlink(f"/proc/{pid}/fd/{fd}") for fd in os.listdir(f"/proc/{pid}/fd")}
            assert fds[0] == fds[1] == os.devnull and fds[2] == str(log)
        served = subprocess.run([sys.executable, "-X", "importtime", *args[1:], "-o", "served.png"], cwd=work,
                                env=auto, capture_output=True, text=True, timeout=300, umask=0o027)
        assert served.returncode == 0, served.stderr
        _log_with(log, "algcl: served 'render sphere --size 48x32 -o served.png'")
        imported = {line.split("|")[-1].strip() for line in served.stderr.splitlines()
                    if line.startswith("import time:")}
        assert imported and not imported & {"numpy", "pyopencl", "OpenImageIO"}
        a, b = (oiio.ImageBuf(str(work / f"{n}.png")) for n in ("own", "served"))
        assert (a.get_pixels(oiio.UINT8) == b.get_pixels(oiio.UINT8)).all()
        # The client's umask, not the server's, gives the file its mode.
        assert (work / "own.png").stat().st_mode & 0o777 == 0o644
        assert (work / "served.png").stat().st_mode & 0o777 == 0o640
        # A render the server serves starts no other.
        again = _algcl(["render", "sphere", "--size", "8x8", "-o", "again.png"], work, auto)
        assert again.returncode == 0
        assert _log_with(log, "-o again.png").count("algcl: serving render at") == 1
    finally:
        os.close(keep_r)
        _algcl(["serve", "--stop"], work, auto)
    assert _ended(sock)


def test_no_server_is_started_after_a_failure_or_where_the_settings_say_none(env, tmp_path):
    cases = [(["render", "no-such-surface", "-o", "x.png"], {"ALGCL_SERVER_IDLE": "60"}, 1),
             (["render", "sphere", "--size", "0x3", "-o", "x.png"], {"ALGCL_SERVER_IDLE": "60"}, 2),
             (["surfaces"], {"ALGCL_SERVER_IDLE": "60"}, 0),
             (["render", "sphere", "--size", "8x8", "-o", "a.png"], {"ALGCL_SERVER_IDLE": "0"}, 0),
             (["render", "sphere", "--size", "8x8", "-o", "b.png"],
              {"ALGCL_SERVER_IDLE": "60", "ALGCL_NO_SERVER": "1"}, 0)]
    for argv, extra, status in cases:
        sock = _seen({**env, **extra})
        done = _algcl(argv, tmp_path, env, **extra)
        assert done.returncode == status, (argv, extra, done.stderr)
        # The server would have been started, and its log opened, before the process ended.
        assert not sock.with_suffix(".log").exists() and not sock.exists(), (argv, extra)
    assert not (tmp_path / "x.png").exists()
    # A setting that names a folder by a relative path: each folder's would differ.
    for _ in range(3):
        done = _algcl(["render", "sphere", "--size", "8x8", "-o", "r.png"], tmp_path, env, TMPDIR="rel",
                      ALGCL_SERVER_IDLE="60")
        assert done.returncode == 0 and not (tmp_path / "rel").exists()
    for bad in ("x", "-1", "inf", "nan", "1e10"):
        done = _algcl(["render", "sphere", "--size", "8x8", "-o", "c.png"], tmp_path, env,
                      ALGCL_SERVER_IDLE=bad)
        assert done.returncode == 1 and done.stderr == (
            f"algcl: error: ALGCL_SERVER_IDLE must be a number of seconds from 0 to 1e+07 (0: start no "
            f"server), not {bad!r}\n")
        assert _algcl(["surfaces"], tmp_path, env, ALGCL_SERVER_IDLE=bad).returncode == 0
    assert not (tmp_path / "c.png").exists()
    for bad in ("0", "-1", "1e10", "nan"):
        done = _algcl(["serve", "--idle", bad], tmp_path, env)
        assert done.returncode == 1
        assert "--idle must be a positive number of seconds up to 1e+07" in done.stderr
    assert "--all goes with --stop" in _algcl(["serve", "--all"], tmp_path, env).stderr


def test_a_started_server_ends_after_its_idle_time(env, tmp_path):
    auto = {**env, "ALGCL_SERVER_IDLE": "3"}
    sock = _seen(auto)
    assert _algcl(["render", "sphere", "--size", "8x8", "-o", "a.png"], tmp_path, auto).returncode == 0
    assert "until 3 s pass" in _log_with(sock.with_suffix(".log"), "algcl: idle: the server ends")
    assert _ended(sock)


def test_servers_started_at_once_leave_one_and_a_render_that_finds_one_busy_runs_by_itself(env,
                                                                                                  tmp_path):
    from algcl.server import socket_path

    sock = socket_path(env)
    command = [sys.executable, "-m", "algcl.cli", "serve", "--idle", "120"]
    for _ in range(3):
        procs = [subprocess.Popen(command, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.PIPE, text=True) for _ in range(2)]
        try:
            firsts = [p.stderr.readline() for p in procs]
            serving = [p for p, line in zip(procs, firsts) if line.startswith("algcl: serving render at")]
            refused = [p for p, line in zip(procs, firsts) if "already runs" in line]
            assert len(serving) == len(refused) == 1, firsts
            assert refused[0].wait(60) == 1
            assert _algcl(["serve", "--stop"], tmp_path, env).returncode == 0
            assert serving[0].wait(60) == 0 and not sock.exists()
        finally:
            for p in procs:
                if p.poll() is None:
                    p.kill()
                p.wait(30)
                p.stderr.close()
    # The socket is there, and the server busy, before numpy and the device are loaded (so a render
    # that comes then runs by itself and starts no other); and a render that finds the server busy
    # runs in its own process at once (the test holds `.busy`: no race with the loading's end).
    import fcntl

    from algcl.server import _locked_by_another

    s = Server(env, tmp_path, proc=subprocess.Popen(command, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL,
                                                    stderr=subprocess.PIPE, text=True))
    try:
        while not (sock.exists() and _locked_by_another(sock.with_suffix(".busy"))):
            assert s.proc.poll() is None
            time.sleep(0.002)
        assert s.line().startswith("algcl: serving render at")
        with open(sock.with_suffix(".busy")) as busy:
            fcntl.flock(busy, fcntl.LOCK_EX)
            done = _algcl(["render", "sphere", "--size", "8x8", "-o", "busy.png"], tmp_path, env)
            assert done.returncode == 0 and (tmp_path / "busy.png").exists()
        assert _algcl(["render", "sphere", "--size", "8x8", "-o", "late.png"], tmp_path, env).returncode == 0
        assert s.line().startswith("algcl: served 'render sphere --size 8x8 -o late.png'")  # not busy.png
    finally:
        _algcl(["serve", "--stop"], tmp_path, env)
        s.close()


def test_no_server_is_started_where_the_user_runs_enough_already(env, tmp_path):
    from algcl.server import MAX_STARTED_SERVERS

    others = [Server({**env, "ALGCL_SOLVER_NOTE": str(i)}, tmp_path) for i in range(MAX_STARTED_SERVERS)]
    auto = {**env, "ALGCL_SERVER_IDLE": "60"}
    sock = _seen(auto)
    log = sock.with_suffix(".log")
    try:
        done = _algcl(["render", "sphere", "--size", "8x8", "-o", "a.png"], tmp_path, auto)
        assert done.returncode == 0 and not log.exists()
        others.pop().close()  # killed: its socket stays, and a dead one does not count
        done = _algcl(["render", "sphere", "--size", "8x8", "-o", "b.png"], tmp_path, auto)
        assert done.returncode == 0
        _log_with(log, "algcl: serving render at")
        # --stop --all ends each of them; one that takes no request (stopped) gets SIGTERM.
        others[0].proc.send_signal(signal.SIGSTOP)
        stopped = _algcl(["serve", "--stop", "--all"], tmp_path, auto)
        assert stopped.returncode == 0 and stopped.stderr == ""
        others[0].proc.send_signal(signal.SIGCONT)
        assert others[0].proc.wait(60) == 0 and _ended(sock)
        assert "no server runs for this user" in _algcl(["serve", "--stop", "--all"], tmp_path, auto).stderr
    finally:
        for s in others:
            s.close()
        _algcl(["serve", "--stop"], tmp_path, auto)


def test_a_client_that_hangs_up_stops_the_render_it_was_sent(env, tmp_path):
    """Also where the server was started by a render that ignored SIGINT (a shell's background job):
    the server's own handling of it is its own. The client here is the test, which hangs up as soon as
    the server has taken the request (its ACK), as `algcl render` does on Ctrl-C."""
    import json
    import socket

    from algcl.server import ACK

    auto = {**env, "ALGCL_SERVER_IDLE": "120"}
    sock = _seen(auto)
    log = sock.with_suffix(".log")
    starter = subprocess.run([sys.executable, "-m", "algcl.cli", "render", "sphere", "--size", "8x8", "-o",
                              "a.png"], cwd=tmp_path, env=auto, capture_output=True, timeout=300,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    assert starter.returncode == 0
    _log_with(log, "algcl: serving render at")
    argv = ["render", "chmutov-16", "--size", "4096x4096", "--solver", "sturm", "-o", "big.png"]
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as c:
            c.settimeout(60)
            c.connect(str(sock))
            c.sendall(json.dumps({"argv": argv, "cwd": str(tmp_path), "umask": 0o022}).encode() + b"\n")
            assert c.recv(len(ACK)) == ACK
        text = _log_with(log, "; the client hung up: the server ends")
        assert f"served '{' '.join(argv)}' in" in text
        assert "status 130; the client hung up: the server ends" in text
        assert _ended(sock)
        assert not (tmp_path / "big.png").exists() and not list(tmp_path.glob(".big*"))
    finally:
        _algcl(["serve", "--stop"], tmp_path, auto)


def test_a_render_that_finds_another_client_talking_to_the_server_runs_by_itself(server, env, tmp_path):
    import fcntl

    from algcl.server import ACK_SECONDS

    with open(server.socket[:-5] + ".client", "w") as held:
        fcntl.flock(held, fcntl.LOCK_EX)
        began = time.monotonic()
        done = _algcl(["render", "sphere", "--size", "8x8", "-o", "alone.png"], tmp_path, env)
        assert done.returncode == 0 and time.monotonic() - began < ACK_SECONDS + 30
    assert _algcl(["render", "sphere", "--size", "8x8", "-o", "served.png"], tmp_path, env).returncode == 0
    assert server.line().startswith("algcl: served 'render sphere --size 8x8 -o served.png'")  # not alone.png


def test_relative_settings_are_found_and_urls_bare_library_names_and_absolute_paths_are_not():
    from algcl.server import relative_setting

    assert relative_setting({"TMPDIR": "tmp"}) == "TMPDIR=tmp"
    assert relative_setting({"POCL_CACHE_DIR": "./c"}) == "POCL_CACHE_DIR=./c"
    assert relative_setting({"PYTHONPATH": "/a:b"}) == "PYTHONPATH=/a:b"
    assert relative_setting({"LD_LIBRARY_PATH": "/a::/b"}) == "LD_LIBRARY_PATH=/a::/b"  # '' is the folder
    assert relative_setting({"OCL_ICD_FILENAMES": "lib/libpocl.so"}) == "OCL_ICD_FILENAMES=lib/libpocl.so"
    for fine in ({"OCL_ICD_FILENAMES": "libpocl.so.2:/opt/libintelocl.so"}, {"OCIO": "ocio://default"},
                 {"HOME": "/root", "TMPDIR": "/tmp", "LD_LIBRARY_PATH": "/a:/b"}, {"ALGCL_LANES": "auto"},
                 {"SOME_DIR": "rel"}, {"ALGCL_NO_SERVER": "x/y"}, {"LD_LIBRARY_PATH": ""}):
        assert relative_setting(fine) is None, fine


def test_a_started_server_s_files_a_failed_load_and_old_files(env, tmp_path):
    """A recent `.failed` starts no server; `_sweep` removes the files of servers gone for a day,
    not a live one's nor recent ones; `--stop`'s SIGTERM goes only to a process that is a server."""
    import fcntl

    from algcl.server import SERVER_FILES, _make_folder, _server_pid, _sweep, socket_path, start_in_background

    auto = {**env, "ALGCL_SERVER_IDLE": "60"}
    folder = _make_folder(auto)
    sock = _seen(auto)
    sock.with_suffix(".failed").touch()
    assert not start_in_background(sock, auto, time.time()) and not sock.with_suffix(".log").exists()
    old, held, recent = (folder / f"{name}.lock" for name in ("old", "held", "recent"))
    for lock in (old, held, recent):
        for suffix in SERVER_FILES:
            lock.with_suffix(suffix).touch()
    for lock in (old, held):
        for suffix in SERVER_FILES:
            os.utime(lock.with_suffix(suffix), (time.time() - 2 * 86400,) * 2)
    with open(held) as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        _sweep([old, held, recent])
    assert not any(old.with_suffix(x).exists() for x in SERVER_FILES)
    assert all(held.with_suffix(x).exists() and recent.with_suffix(x).exists() for x in SERVER_FILES)
    lock = folder / "pid.lock"
    for text in ("", "x", f"{os.getpid()}"):  # nothing yet, nonsense, a process that is no server
        lock.write_text(text)
        assert _server_pid(lock) is None
    server = Server(env, tmp_path)
    try:
        assert _server_pid(socket_path(env).with_suffix(".lock")) == server.proc.pid
    finally:
        server.close()


def test_ctrl_c_on_the_server_ends_it_and_its_client_renders_by_itself(server, env, tmp_path):
    from algcl.server import _locked_by_another

    busy = server.socket[:-5] + ".busy"
    client = subprocess.Popen([sys.executable, "-m", "algcl.cli", "render", "chmutov-16", "--size",
                               "2048x2048", "--solver", "sturm", "-o", "big.png"], cwd=tmp_path, env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    while not _locked_by_another(Path(busy)):  # the server took the request
        assert client.poll() is None
        time.sleep(0.002)
    server.proc.send_signal(signal.SIGINT)
    out, err = client.communicate(timeout=300)
    assert client.returncode == 0 and err.startswith("big.png: 2048x2048, "), err
    assert (tmp_path / "big.png").stat().st_size > 0
    assert server.line() == "algcl: interrupted: the server ends; its client renders by itself"
    assert server.proc.wait(60) == 0 and not os.path.exists(server.socket)


@pytest.mark.skipif(not os.path.exists("/proc/self/statm"), reason="a process's resident memory from /proc")
def test_a_server_started_from_a_large_process_does_not_take_that_process_s_peak_for_its_own(env, tmp_path):
    """The peak resident size carries over fork and exec (a test session's worker, 2 GB, starting a
    server): the bound is on what the server holds."""
    from algcl.server import MAX_SERVER_BYTES

    big = MAX_SERVER_BYTES + (256 << 20)
    code = (f"import os, sys; x = b'1' * {big}; "  # touched: resident
            "os.execv(sys.executable, [sys.executable, '-m', 'algcl.cli', 'serve', '--idle', '120'])")
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=tmp_path, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    server = Server(env, tmp_path, proc=proc)
    try:
        assert server.line().startswith("algcl: serving render at")
        for name in ("a", "b"):
            done = _algcl(["render", "sphere", "--size", "8x8", "-o", f"{name}.png"], tmp_path, env)
            assert done.returncode == 0
            assert server.line().startswith(f"algcl: served 'render sphere --size 8x8 -o {name}.png'")
        assert proc.poll() is None
    finally:
        _algcl(["serve", "--stop"], tmp_path, env)
        server.close()


def test_a_server_ends_once_the_files_its_name_holds_change(env, tmp_path):
    """Within CHECK_SECONDS (and a request's time) of a watched folder's files changing, here the
    OpenCL loader's folder (OCL_ICD_VENDORS, naming the libraries the default search loads, so the
    platforms are the same); clients with the new times look for another socket."""
    from algcl.device import registered_icds
    from algcl.server import CHECK_SECONDS

    vendors = tmp_path / "vendors"
    vendors.mkdir()
    default = {k: v for k, v in env.items() if k not in ("OCL_ICD_VENDORS", "OCL_ICD_FILENAMES")}
    for i, library in enumerate(registered_icds(default)):
        (vendors / f"{i}.icd").write_text(library + "\n")
    env = {**env, "OCL_ICD_VENDORS": str(vendors)}
    server = Server(env, tmp_path)
    try:
        assert _algcl(["render", "sphere", "--size", "8x8", "-o", "a.png"], tmp_path, env).returncode == 0
        assert server.line().startswith("algcl: served 'render sphere --size 8x8 -o a.png'")
        (vendors / "README").write_text("not an .icd: the loader passes over it, the name does not\n")
        began = time.monotonic()
        alone = _algcl(["render", "sphere", "--size", "8x8", "-o", "b.png"], tmp_path, env)
        assert alone.returncode == 0 and (tmp_path / "b.png").exists()
        assert server.line(timeout=CHECK_SECONDS + 60).startswith("algcl: the settings' files changed")
        assert server.proc.wait(60) == 0 and not os.path.exists(server.socket)
        assert time.monotonic() - began < CHECK_SECONDS + 60
    finally:
        server.close()
