"""The warm `algcl render` process: a surface from algcl's cache needs no SymPy, and a program built
once is loaded from algcl's binary cache by later processes (`algcl.program.build`), a damaged or
refused binary falling back to a source build."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys

import pytest

from algcl import cache

# A child process: renders steiner small, saves it, prints what it imported and how it built.
RENDER = """
import json, sys
import algcl
from algcl.program import build_counts
scene = algcl.load("steiner")
image = scene.render(24, 24)
image.save("steiner.png")
print(json.dumps({"sympy": "sympy" in sys.modules, "counts": build_counts(),
                  "hits": float(image.hits.mean())}))
"""


def _child(code: str, cwd, cache_dir, **env) -> subprocess.CompletedProcess:
    """*code* in a new process with the cache at *cache_dir* and binaries kept (the default, which
    the test session turns off: tests/conftest.py), *env* on top."""
    default = {k: v for k, v in os.environ.items() if k != "ALGCL_NO_BINARIES"}
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True,
                          timeout=300, env={**default, "ALGCL_CACHE_DIR": str(cache_dir), **env})


def _render(cwd, cache_dir, **env) -> dict:
    r = _child(RENDER, cwd, cache_dir, **env)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.splitlines()[-1])


def _binaries(cache_dir) -> list:
    folder = cache_dir / cache.BINARIES
    return sorted(folder.glob("program-*.bin")) if folder.is_dir() else []


def test_import_algcl_leaves_sympy_out(tmp_path):
    r = _child("import sys, algcl; assert 'sympy' not in sys.modules, 'import algcl imported sympy'",
               tmp_path, tmp_path / "cache")
    assert r.returncode == 0, r.stderr


def test_a_cached_surface_renders_and_saves_without_sympy(tmp_path):
    first = _render(tmp_path, tmp_path / "cache")
    assert first["sympy"]  # compiling the surface needs it: the check below can see it
    second = _render(tmp_path, tmp_path / "cache")
    assert not second["sympy"]
    assert second["hits"] == first["hits"]


def test_the_command_line_renders_a_cached_surface_without_sympy(tmp_path):
    _render(tmp_path, tmp_path / "cache")
    code = ("import sys\nfrom algcl.cli import main\n"
            "assert main(['render', 'steiner', '--size', '24x24', '-o', 'cli.png', '--quiet']) == 0\n"
            "assert 'sympy' not in sys.modules, 'the render imported sympy'\n")
    r = _child(code, tmp_path, tmp_path / "cache")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "cli.png").is_file()


def test_a_second_process_loads_the_program_binary(tmp_path):
    first = _render(tmp_path, tmp_path / "cache")
    assert first["counts"]["source"] >= 1 and first["counts"]["binary"] == 0
    assert _binaries(tmp_path / "cache")
    second = _render(tmp_path, tmp_path / "cache")
    assert second["counts"] == {"source": 0, "binary": second["counts"]["binary"], "binary_failed": 0,
                                "source_uncached": 0}
    assert second["counts"]["binary"] >= 1
    assert second["hits"] == first["hits"]


def test_a_damaged_binary_is_dropped_and_the_source_built(tmp_path):
    first = _render(tmp_path, tmp_path / "cache")
    for path in _binaries(tmp_path / "cache"):
        data = bytearray(path.read_bytes())
        data[len(data) // 2] ^= 0xFF
        path.write_bytes(bytes(data))
    again = _render(tmp_path, tmp_path / "cache")
    assert again["counts"]["binary"] == 0 and again["counts"]["source"] >= 1
    assert again["hits"] == first["hits"]
    assert _render(tmp_path, tmp_path / "cache")["counts"]["source"] == 0  # stored again


def test_a_binary_the_device_refuses_falls_back_to_the_source(tmp_path):
    first = _render(tmp_path, tmp_path / "cache")
    junk = b"not an OpenCL binary " * 64
    for path in _binaries(tmp_path / "cache"):
        path.write_bytes(hashlib.sha256(junk).digest() + junk)  # a sound entry of a useless binary
    again = _render(tmp_path, tmp_path / "cache")
    assert again["counts"]["binary_failed"] >= 1 and again["counts"]["source"] >= 1
    assert again["hits"] == first["hits"]


def test_a_binary_pyopencl_s_cache_holds_that_the_device_refuses_falls_back_to_the_text(tmp_path):
    """pyopencl keeps built programs in a cache of its own (on devices other than PoCL's), looked up
    on a miss of algcl's. A binary there that the device refuses (another processor's, another
    version's: here junk) leaves the program to be built from its text, not a traceback
    (`algcl.program._built_from_text`)."""
    env = {"XDG_CACHE_HOME": str(tmp_path / "home-cache"), "ALGCL_NO_BINARIES": "1"}
    first = _render(tmp_path, tmp_path / "cache", **env)
    kept = sorted((tmp_path / "home-cache").rglob("binary"))
    if not kept:
        pytest.skip("pyopencl keeps no binaries for this device (PoCL)")
    junk = b"not an OpenCL binary " * 64
    for path in kept:
        path.write_bytes(junk)
    assert first["counts"]["source_uncached"] == 0
    again = _render(tmp_path, tmp_path / "cache", **env)
    assert again["counts"]["source_uncached"] >= 1  # the junk was read, and refused
    assert again["hits"] == first["hits"]


@pytest.mark.parametrize("switch", ["ALGCL_NO_CACHE", "ALGCL_NO_BINARIES"])
def test_no_cache_or_no_binaries_keeps_and_loads_no_binaries(tmp_path, switch):
    counts = _render(tmp_path, tmp_path / "cache", **{switch: "1"})["counts"]
    assert counts["binary"] == 0 and counts["source"] >= 1
    assert not _binaries(tmp_path / "cache")
    _render(tmp_path, tmp_path / "cache")  # keeps the binary
    assert _binaries(tmp_path / "cache")
    again = _render(tmp_path, tmp_path / "cache", **{switch: "1"})["counts"]
    assert again["binary"] == 0 and again["source"] >= 1


def test_no_binaries_keeps_the_compiled_surface(tmp_path):
    _render(tmp_path, tmp_path / "cache", ALGCL_NO_BINARIES="1")
    assert not _render(tmp_path, tmp_path / "cache", ALGCL_NO_BINARIES="1")["sympy"]


def test_bytes_entries_round_trip_and_refuse_damage(tmp_path, monkeypatch):
    monkeypatch.setenv("ALGCL_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("ALGCL_NO_CACHE", raising=False)
    monkeypatch.delenv("ALGCL_NO_BINARIES", raising=False)
    cache.store_bytes("program", "k", b"\x00binary\xff")
    assert cache.load_bytes("program", "k") == b"\x00binary\xff"
    path = cache.bytes_path("program", "k")
    path.write_bytes(path.read_bytes()[:-1])  # truncated
    assert cache.load_bytes("program", "k") is None
    assert not path.exists()
    assert cache.load_bytes("program", "absent") is None
    assert not [p for p in path.parent.iterdir() if p.name.endswith(".tmp")]


def test_an_entry_whose_trial_crashed_is_dropped(tmp_path, monkeypatch):
    monkeypatch.setenv("ALGCL_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("ALGCL_NO_CACHE", raising=False)
    monkeypatch.delenv("ALGCL_NO_BINARIES", raising=False)
    cache.store_bytes("program", "k", b"binary")
    with cache.trying_bytes("program", "k"):  # a trial that ends leaves no mark
        pass
    assert cache.load_bytes("program", "k") == b"binary"
    gone = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True, check=True)
    path = cache.bytes_path("program", "k")
    mark = cache.trial_mark(path, int(gone.stdout.strip()))
    mark.parent.mkdir(exist_ok=True)
    mark.touch()  # its process died trying it
    assert cache.load_bytes("program", "k") is None
    assert not path.exists() and list(mark.parent.iterdir()) == []


@pytest.mark.slow
def test_a_binary_that_crashes_the_driver_crashes_one_process_only(tmp_path):
    """A sound entry holding half of a real binary: a driver may refuse it or crash on it; either
    way the next process builds the source and renders."""
    first = _render(tmp_path, tmp_path / "cache")
    for path in _binaries(tmp_path / "cache"):
        half = path.read_bytes()[32:]
        half = half[:len(half) // 2]
        path.write_bytes(hashlib.sha256(half).digest() + half)
    _child(RENDER, tmp_path, tmp_path / "cache")  # may crash
    again = _render(tmp_path, tmp_path / "cache")
    assert again["hits"] == first["hits"]


def test_asking_for_the_compiler_output_builds_the_source(tmp_path):
    _render(tmp_path, tmp_path / "cache")
    counts = _render(tmp_path, tmp_path / "cache", ALGCL_VERBOSE="1")["counts"]
    assert counts["binary"] == 0 and counts["source"] >= 1


# ---- the command's process ------------------------------------------------------------------------

# Modules a render has no use for: the compiler's SymPy (the surface is cached), the progress bars,
# and the other commands' modules.
NOT_FOR_A_RENDER = ("sympy", "tqdm", "algcl.sweep", "algcl.bench", "algcl.accuracy", "algcl.certify",
                    "algcl.notebook", "algcl.cprint", "algcl.tree_code")


def test_a_cached_render_imports_nothing_it_does_not_need(tmp_path):
    _render(tmp_path, tmp_path / "cache")
    code = ("import json, sys\nfrom algcl.cli import main\n"
            "assert main(['render', 'steiner', '--size', '24x24', '-o', 'cli.png', '--quiet']) == 0\n"
            f"print(json.dumps([m for m in {NOT_FOR_A_RENDER!r} if m in sys.modules]))\n")
    r = _child(code, tmp_path, tmp_path / "cache")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout.splitlines()[-1]) == []


def test_the_process_ends_with_the_command_s_status_and_all_its_output(tmp_path):
    from algcl.sources import shipped_surfaces

    env = {**os.environ, "ALGCL_CACHE_DIR": str(tmp_path / "c")}

    def command(*args):
        return subprocess.run([sys.executable, "-m", "algcl.cli", *args], cwd=tmp_path, capture_output=True,
                              text=True, timeout=300, env=env)

    done = command("render", "steiner", "--size", "24x24", "-o", "s.png")
    assert done.returncode == 0 and (tmp_path / "s.png").stat().st_size > 0, done.stderr
    assert done.stderr.startswith("s.png: 24x24, ")
    failed = command("render", "no-such-surface", "-o", "s.png")
    assert failed.returncode == 1 and failed.stderr.startswith("algcl: error: no-such-surface")
    listed = command("surfaces")
    assert listed.returncode == 0 and len(listed.stdout.splitlines()) == len(shipped_surfaces())


def test_while_a_thread_runs_the_interpreter_ends_the_process(monkeypatch):
    import threading

    from algcl import cli

    release = threading.Event()
    worker = threading.Thread(target=release.wait)
    worker.start()
    try:
        monkeypatch.setattr(cli, "main", lambda: 3)
        monkeypatch.setattr(cli, "_own_process", False)  # run sets it: this process is pytest's
        with pytest.raises(SystemExit) as ended:
            cli.run()  # os._exit here would end pytest itself
        assert ended.value.code == 3
    finally:
        release.set()
        worker.join()
