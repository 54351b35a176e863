"""`algcl serve` and the renders it runs (algcl.server): a served render writes what the render's own
process writes, says the same, ends with the same status; a client whose settings differ, or that
finds no live server, runs the command itself."""

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import pytest

pytestmark = pytest.mark.skipif(not hasattr(os, "getuid"), reason="Unix sockets and user ids")


@pytest.fixture
def env(tmp_path):
    """The environment of the test's processes: its own cache and a short temporary folder (a Unix
    socket's path has ~100 characters at most), so the server is the test's own."""
    short = tempfile.mkdtemp(prefix="s", dir="/tmp")
    environ = {k: v for k, v in os.environ.items() if k not in ("ALGCL_NO_SERVER", "XDG_RUNTIME_DIR")}
    yield {**environ, "ALGCL_CACHE_DIR": str(tmp_path / "cache"), "TMPDIR": short}
    shutil.rmtree(short, ignore_errors=True)


def _algcl(args, cwd, env, **extra):
    return subprocess.run([sys.executable, "-m", "algcl.cli", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300, env={**env, **extra})


class Server:
    """An `algcl serve` process; its log lines read as they come."""

    def __init__(self, env, cwd, idle=120):
        command = [sys.executable, "-m", "algcl.cli", "serve", "--idle", str(idle)]
        self.proc = subprocess.Popen(command, cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.PIPE, text=True)
        first = self.proc.stderr.readline()
        assert first.startswith("algcl: serving render at "), first + self.proc.stderr.read()
        self.socket = first.split(" at ")[1].split(" until ")[0]

    def line(self) -> str:
        return self.proc.stderr.readline().strip()

    def close(self):
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(30)
        self.proc.stderr.close()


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
