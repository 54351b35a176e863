"""The command line, run as a user would: from a folder that is not the checkout."""

import os
import signal
import subprocess
import sys
import time

import pytest

ALGCL = [sys.executable, "-m", "algcl.cli"]
SLOW = pytest.mark.slow  # each command is a process (~2 s): the fast subset runs a few


def fast_first(count: int, cases: list) -> list:
    """The cases, all but the first *count* marked slow."""
    return [case if i < count else pytest.param(*case, marks=SLOW) for i, case in enumerate(cases)]


def run(args, cwd, **kw):
    return subprocess.run(ALGCL + args, cwd=cwd, capture_output=True, text=True, timeout=300, **kw)


def test_render_a_shipped_surface_from_any_folder(tmp_path):
    r = run(["render", "sphere", "-o", "out.png", "--size", "32x24"], tmp_path)
    assert r.returncode == 0, r.stderr
    import OpenImageIO as oiio

    spec = oiio.ImageInput.open(str(tmp_path / "out.png")).spec()
    assert (spec.width, spec.height) == (32, 24)
    assert "of pixels hit" in r.stderr
    assert "sRGB" in _png_chunks(tmp_path / "out.png")  # the colour space the bytes are in


def _png_chunks(path) -> list[str]:
    """The chunk types of a PNG file, in order."""
    data, at, found = path.read_bytes(), 8, []
    while at < len(data):
        length = int.from_bytes(data[at:at + 4], "big")
        found.append(data[at + 4:at + 8].decode("ascii"))
        at += 12 + length
    return found


@SLOW
def test_installed_package_carries_kernels_and_surfaces(tmp_path):
    code = ("import algcl, algcl.program as k; print(sorted(k.SOLVERS)); "
            "print(len(algcl.shipped_surfaces()))")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "descartes" in r.stdout and int(r.stdout.split()[-1]) >= 12


def test_parse_error_is_one_clear_message(tmp_path):
    (tmp_path / "bad.eq").write_text("# a typo\nx^2 + y^2 +\n   sin(z) = 1\n")
    r = run(["render", "bad.eq", "-o", "bad.png"], tmp_path)
    assert r.returncode == 1
    assert r.stderr.startswith("algcl: error: bad.eq:3:4: 'sin'")
    assert "Traceback" not in r.stderr
    assert not (tmp_path / "bad.png").exists()


@SLOW
def test_parse_error_caret_under_a_tab_indented_line(tmp_path):
    (tmp_path / "tabs.eq").write_text("# tab-indented\n\tx^2 + y^2 +\n\t\tsin(z) = 1\n")
    r = run(["render", "tabs.eq", "-o", "tabs.png"], tmp_path)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    first, shown, caret = r.stderr.splitlines()
    assert first.startswith("algcl: error: tabs.eq:3:3: 'sin'")  # column 3: two tabs, then 's'
    assert shown == "    \t\tsin(z) = 1" and caret == "    \t\t^"
    assert not (tmp_path / "tabs.png").exists()


@pytest.mark.parametrize("args, code, words", fast_first(1, [
    (["render", "nothing-here.eq", "-o", "x.png"], 1, "no such file"),
    (["render", "sphere", "-o", "x.unknownformat"], 1, "cannot write"),
    (["render", "sphere", "-o", "no/such/dir/x.png"], 1, "does not exist"),
    (["render", "sphere", "-o", "x.png", "--param", "mu=1"], 1, "unknown parameter 'mu'"),
    (["render", "sphere", "-o", "x.png", "--param", "mu=nan"], 2, "finite number"),
    (["render", "kummer-family", "-o", "x.png", "--param", "mu=1", "--param", "mu=1.2"], 1,
     "parameter 'mu' is given twice (--param mu=1 and --param mu=1.2)"),
    (["render", "sphere", "-o", "x.png", "--size", "0x5"], 2, "from 1 to 32768"),
    (["render", "sphere", "-o", "x.png", "--solver", "newton"], 2, "invalid choice"),
    (["render", "sphere", "-o", "x.png", "--device", "no-such-device"], 1, "no OpenCL device matches"),
    (["render", "sphere", "-o", "x.png", "--tolerance", "2"], 1, "tolerance"),
]))
def test_user_mistakes(tmp_path, args, code, words):
    r = run(args, tmp_path)
    assert r.returncode == code, r.stderr
    assert words in r.stderr and "Traceback" not in r.stderr
    assert os.listdir(tmp_path) == []


@SLOW
@pytest.mark.parametrize("eq, words", [
    ("view clip = 1e400\nx^2 + y^2 + z^2 - 1\n", "f.eq:1:13: the number is too large for a double"),
    ("param mu = 1e400\nx^2 + y^2 + z^2 - mu\n", "f.eq:1:12: the number is too large for a double"),
    ("2^100000 x^2 + y^2 + z^2 - 1\n", "f.eq:1:2: the value is too large or not real"),
    ("view fov = 0\nx^2 + y^2 + z^2 - 1\n", "the field of view must be between 0 and 180 degrees"),
])
def test_impossible_values_are_clear_errors(tmp_path, eq, words):
    (tmp_path / "f.eq").write_text(eq)
    r = run(["render", "f.eq", "-o", "f.png", "--size", "8x8"], tmp_path)
    assert r.returncode == 1 and words in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert not (tmp_path / "f.png").exists()


@SLOW
@pytest.mark.parametrize("setting, words", [
    ("clip = -1", "the clip radius must be positive"), ("fov = 200", "the field of view"),
    ("solver = nope", "unknown solver 'nope'"), ("tolerance = 5", "the tolerance must be between 0 and 1"),
    ("mode = foo", "unknown mode 'foo'"), ("box = 1, 0, 1", "the box's half-widths must be positive"),
    ("shininess = 2.5", "'shininess' must be a whole number from 0 to 10000, not 2.5"),
    ("shininess = -1", "'shininess' must be a whole number from 0 to 10000, not -1"),
])
def test_a_bad_view_setting_is_named_at_its_place(tmp_path, setting, words):
    (tmp_path / "v.eq").write_text(f"# a sphere\nview {setting}\nx^2 + y^2 + z^2 - 1\n")
    r = run(["render", "v.eq", "-o", "v.png", "--size", "8x8"], tmp_path)
    assert r.returncode == 1 and r.stderr.startswith("algcl: error: v.eq:2:6: " + words), r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "v.png").exists()


@SLOW
def test_outputs_that_cannot_be_written_are_refused_first(tmp_path):
    (tmp_path / "d.png").mkdir()
    r = run(["render", "sphere", "-o", "d.png"], tmp_path)
    assert r.returncode == 1 and "d.png: is a folder" in r.stderr and "Traceback" not in r.stderr
    r = run(["render", "sphere", "-o", "/proc/x.png"], tmp_path)  # writable to root by permissions
    assert r.returncode == 1 and "cannot write in the folder /proc" in r.stderr, r.stderr


@SLOW
def test_compile_prints_code_and_counts(tmp_path):
    r = run(["compile", "steiner"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "part0_coefficients" in r.stdout and "after CSE" in r.stdout
    r = run(["compile", "steiner", "--kernel", "--solver", "descartes"], tmp_path)
    assert "__kernel void render" in r.stdout and "descartes_variations" in r.stdout


@SLOW
def test_devices_and_surfaces_and_help(tmp_path):
    r = run(["devices"], tmp_path)
    assert r.returncode == 0 and "OpenCL" in r.stdout and "double: yes" in r.stdout
    r = run(["surfaces"], tmp_path)
    assert r.returncode == 0 and "steiner" in r.stdout
    r = run(["--help"], tmp_path)
    assert r.returncode == 0 and "examples:" in r.stdout


@SLOW
def test_ctrl_c_stops_without_output(tmp_path):
    proc = subprocess.Popen(ALGCL + ["render", "steiner", "-o", "big.exr", "--size", "8000x8000",
                                     "--solver", "descartes"],
                            cwd=tmp_path, stderr=subprocess.PIPE, text=True)
    time.sleep(4)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert os.listdir(tmp_path) == []


def test_version(tmp_path, monkeypatch):
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as installed

    import algcl
    import algcl.cli

    r = run(["--version"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout == f"algcl {installed('algcl')}\n" and installed("algcl") == algcl.__version__

    def missing(name):
        raise PackageNotFoundError(name)

    monkeypatch.setattr("importlib.metadata.version", missing)  # a checkout that was never installed
    assert algcl.cli.version() == f"{algcl.__version__} (not installed)"
    monkeypatch.setattr("importlib.metadata.version", lambda name: "0.0.1")
    assert algcl.cli.version() == f"{algcl.__version__} (the installed algcl's metadata says 0.0.1)"
