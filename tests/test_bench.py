"""``algcl bench`` on a tiny size: the structure of what it reports, not how fast anything is."""

import json
import math
import subprocess
import sys

import pytest

from algcl import bench
from algcl.errors import AlgclError


@pytest.fixture(scope="module")
def result():  # a run in processes with empty caches: the tests that use it are slow
    return bench.bench(["sphere", "kummer"], size=16, runs=2, precisions=["float", "double"],
                       threads=(1,), degree_sweep=False)


@pytest.mark.slow
def test_rows_cover_every_surface_and_precision(result):
    rows = result["rows"]
    assert {(r["surface"], r["precision"]) for r in rows} == {
        (s, p) for s in ("sphere", "kummer") for p in ("float", "double")}
    for r in rows:
        assert r["runs"] == 2 and r["threads"] == 1
        assert 0 < r["min_s"] <= r["median_s"] <= r["max_s"]
        assert r["mrays_s_min"] <= r["mrays_s"] <= r["mrays_s_max"]
        assert r["build_cold_s"] > 0 and r["build_warm_s"] > 0 and r["coefficient_ops"] > 0
        assert 0 < r["solved_share"] <= 1
    assert result["facts"]["compute_units"] >= 1 and result["facts"]["driver"]
    assert result["peak_gflops"]["float"] > 0


@pytest.mark.slow
def test_rows_count_the_solvers_operations(result, cxx):
    """With a C++ compiler, every row has the solver's counted operations per solved ray."""
    assert all(r["solver_ops"] > 0 for r in result["rows"])


def test_without_a_compiler_the_count_is_left_out(monkeypatch):
    """Without a C++ compiler the solver's operations are unknown (None, "?" in the table, the
    bound counting the coefficients alone) and the share of solved rays is still counted."""
    from algcl import load, opcount

    monkeypatch.setenv("CXX", "/nonexistent/c++")
    monkeypatch.setattr(opcount, "_libraries", {})
    ops, share = bench.solver_operations(load("sphere"), "closed", "double", size=16)
    assert ops is None and 0 < share < 1
    row = {"surface": "sphere", "degree": 2, "solver": "closed", "precision": "double", "threads": 1,
           "mrays_s": 10.0, "mrays_s_min": 9.0, "mrays_s_max": 11.0, "median_s": 0.1, "build_cold_s": 1.0,
           "build_warm_s": 0.1, "first_frame_s": 0.2, "coefficient_ops": 20, "solver_ops": None,
           "solved_share": 0.5}
    line = bench.table([row], {"double": 100.0}).splitlines()[-1]
    # 20 operations a solved ray, half the pixels solved: 10 a pixel, 100 GFLOP/s give 10000 Mrays/s.
    assert "| 20 (20 + ?) | 50% | 10000 (0.1%) |" in line, line


@pytest.mark.slow
def test_report_is_a_markdown_table(result):
    text = bench.report(result)
    assert "| surface | deg | solver |" in text
    assert text.count("| sphere |") == 2 and "measured peak" in text
    assert "ops/solved ray (coeff + solver)" in text and "% reached" in text


def test_chebyshev_family_has_the_right_degree():
    import algcl

    for k in (2, 5, 8):
        assert algcl.parse(bench.chebyshev_surface(k)).surface.degree == k


@pytest.mark.slow
def test_cli_bench_writes_json(tmp_path):
    out = tmp_path / "bench.json"
    r = subprocess.run([sys.executable, "-m", "algcl.cli", "bench", "sphere", "--size", "8", "--runs", "1",
                        "--precisions", "float", "--json", str(out)], capture_output=True, text=True,
                       timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    assert data["rows"][0]["surface"] == "sphere" and "Mrays/s" in r.stdout


@pytest.mark.slow  # a process each
@pytest.mark.parametrize("args, words", [
    (["--threads", "0"], "whole numbers"), (["--solvers", "newton"], "unknown solver"),
    (["--precisions", "half"], "unknown precision"), (["--json", "/no/such/dir/x.json"], "does not exist"),
    (["--size", "0"], "--runs and --size must be at least 1"),
])
def test_cli_bench_mistakes(args, words, tmp_path):
    r = subprocess.run([sys.executable, "-m", "algcl.cli", "bench", "sphere", "--size", "8", *args],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 1 and words in r.stderr and "Traceback" not in r.stderr


def test_a_solver_for_none_of_the_surfaces_is_refused_before_the_work():
    with pytest.raises(AlgclError, match="the closed solver handles degree <= 4; none of these surfaces"):
        bench.check_suite(["barth-sextic"], ["closed"])
    bench.check_suite(["barth-sextic", "sphere"], ["closed"])  # the sextic is skipped, the sphere run


# ---- algcl bench --device all: the devices side by side -------------------------------------------------

class _Platform:
    name = "Portable Computing Language"


class _BrokenDevice:
    """A device as pyopencl shows it, enough for listing and matching; its probe is made to fail."""

    name, platform = "pthread-AMD Ryzen 9 9950X", _Platform()
    version, driver_version, max_compute_units, double_fp_config = "OpenCL 3.0 fake", "9.9", 4, 1


SIMULATED = "error: unknown target CPU 'generic'"


@pytest.fixture
def broken_device(monkeypatch):
    """The machine's devices and, listed last, a device that cannot build (its probe fails)."""
    from algcl import device

    fake = _BrokenDevice()
    entries = device._enumerate()
    index = f"{int(entries[-1].index.split(':')[0]) + 1}:0"
    entries = [*entries, device._Entry(index, fake.platform, fake)]
    monkeypatch.setattr(device, "_enumerate", lambda: entries)
    real, failed = device.probe, device.Probe("cannot build", SIMULATED)
    monkeypatch.setattr(device, "probe", lambda d: failed if d is fake else real(d))
    return index


def _working() -> list[str]:
    from algcl.device import named_devices

    return [d.index for d in named_devices("all") if d.state == "works"]


@pytest.fixture(scope="module")
def side_by_side():  # in this process, the build caches as they are: fast
    return bench.bench_devices(["sphere"], size=8, runs=1, precisions=["float"], cold=False, command="test")


def test_every_working_device_gets_a_column_and_its_rows(side_by_side):
    working = _working()
    assert [d["index"] for d in side_by_side["devices"] if d["state"] == "works"] == working
    text = bench.devices_table(side_by_side)
    head = next(line for line in text.splitlines() if line.startswith("| surface | deg |"))
    assert head.count("| ms/frame ") == len(working) and head.count("| pixels differing ") == len(working) - 1
    renders = [r for r in side_by_side["rows"] if r["case"] == "render"]
    peaks = [r for r in side_by_side["rows"] if r["case"] == "peak"]
    assert [r["device"] for r in renders] == working and [r["device"] for r in peaks] == working
    for r in renders:
        assert r["lanes"] in (1, 2, 4, 8, 16) and r["median_s"] > 0 and r["build_cold_s"] > 0
        assert r["reference"] == working[0] and 0 <= r["differing_pixels"] <= 64 and r["ratio"] > 0
    assert renders[0]["ratio"] == 1 and renders[0]["differing_pixels"] == 0
    assert all(r["gflops"] > 0 for r in peaks) and peaks[0]["ratio"] == 1


def test_the_json_has_the_run_s_facts_and_rows(side_by_side):
    data = json.loads(json.dumps(side_by_side))
    assert {"date", "commit", "command", "machine", "devices", "rows"} <= set(data)
    assert data["command"] == "test" and "cores" in data["machine"]
    for d in data["devices"]:
        assert d["name"] and d["platform"] and d["driver"] and d["state"]


def test_the_devices_take_turns_round_by_round(monkeypatch):
    """The timed frames go A, B, A, B, ... within each precision, after every build: here with the
    same device named twice ("P:0" and its short index "P"), so on any machine."""
    from algcl.scene import Scene

    first = _working()[0]
    if not first.endswith(":0"):
        pytest.skip(f"the first working device {first} has no short index")
    devices = [first, first.split(":")[0]]
    seen, render = [], Scene.render

    def logged(self, width, height, **kw):
        seen.append((width, kw["precision"], kw["device"]))
        return render(self, width, height, **kw)

    monkeypatch.setattr(Scene, "render", logged)
    rows = bench.run_devices(["sphere"], size=12, runs=3, precisions=["float", "double"], devices=devices)
    precisions = ("float", "double")
    builds = [(w, p, d) for p in precisions for d in devices for w in (8, 12)]  # build, first frame
    timed = [(12, p, d) for _ in range(3) for p in precisions for d in devices]
    assert seen == builds + timed
    assert [r["device"] for r in rows if r["case"] == "render"] == devices * 2


def test_pixels_differing_from_the_first_device_are_counted(monkeypatch):
    """One pixel flipped on the second device (the first under its short index) is counted."""
    from algcl.scene import Scene

    first = _working()[0]
    if not first.endswith(":0"):
        pytest.skip(f"the first working device {first} has no short index")
    short, render = first.split(":")[0], Scene.render

    def flipped(self, width, height, **kw):
        img = render(self, width, height, **kw)
        if kw["device"] == short:
            img.depth[0, 0] = 1.0 if math.isinf(img.depth[0, 0]) else math.inf
        return img

    monkeypatch.setattr(Scene, "render", flipped)
    rows = bench.run_devices(["sphere"], size=8, runs=1, precisions=["float"], devices=[first, short])
    renders = {r["device"]: r for r in rows if r["case"] == "render"}
    assert renders[first]["differing_pixels"] == 0 and renders[short]["differing_pixels"] == 1


def test_a_case_a_device_cannot_run_is_a_row_with_its_reason(monkeypatch):
    from algcl.scene import Scene

    first = _working()[0]
    render = Scene.render

    def failing(self, width, height, **kw):
        if kw["precision"] == "double":
            raise AlgclError("the OpenCL build failed; the source is saved at /tmp/x.cl\nerror: simulated")
        return render(self, width, height, **kw)

    monkeypatch.setattr(Scene, "render", failing)
    result = bench.bench_devices(["sphere"], size=8, runs=1, devices=first, cold=False)
    rows = {r["precision"]: r for r in result["rows"] if r["case"] == "render"}
    assert rows["double"]["error"] == "error: simulated" and rows["float"]["median_s"] > 0
    assert f"* {first} " in bench.devices_table(result) and "sphere double: error: simulated" in \
        bench.devices_table(result)


def test_a_device_that_cannot_build_is_listed_with_its_reason_not_fatal(broken_device):
    result = bench.bench_devices(["sphere"], size=8, runs=1, precisions=["float"], cold=False)
    states = {d["index"]: d["state"] for d in result["devices"]}
    assert states[broken_device] == f"cannot build: {SIMULATED}"
    assert {r["device"] for r in result["rows"]} == set(_working()) and broken_device not in _working()
    text = bench.devices_table(result)
    assert f"* {broken_device} pthread-AMD Ryzen 9 9950X (Portable Computing Language): cannot build" in text
    assert f"ms/frame {broken_device}" not in text


def test_one_device_named_gives_one_column(device):
    """A list naming the test's device (twice: once by index, once as all of the list) measures it once."""
    from algcl.device import context_for, named_devices

    dev = context_for(device).devices[0]
    index = next(d.index for d in named_devices("all") if (d.name, d.platform) ==
                 (dev.name.strip(), dev.platform.name.strip()))
    result = bench.bench_devices(["sphere"], size=8, runs=1, precisions=["float"], devices=f"{index},{index}",
                                 cold=False)
    assert [d["index"] for d in result["devices"]] == [index]
    assert bench.devices_table(result).count("| ms/frame ") == 1


def test_no_working_device_is_one_clear_error(broken_device, capsys):
    from algcl.cli import main

    assert main(["bench", "sphere", "--size", "8", "--device", broken_device + "," + broken_device]) == 1
    err = capsys.readouterr().err
    listed = f"{broken_device},{broken_device}"
    assert err.startswith(f"algcl: error: none of the devices '{listed}' names can run")
    assert SIMULATED in err and "Traceback" not in err and err.count("\n") == 1


@pytest.mark.parametrize("args, words", [
    (["--device", "all", "--threads", "1"], "--threads works on one device only"),
    (["--device", "all", "--degree-sweep", "--resolution-sweep"],
     "--degree-sweep and --resolution-sweep work"),
    (["--device", "0,no-such-device"], "no OpenCL device matches 'no-such-device'"),
    (["--device", "0:0,"], "an empty name in the list"),
])
def test_cli_bench_devices_mistakes(args, words, capsys):
    from algcl.cli import main

    assert main(["bench", "sphere", "--size", "8", *args]) == 1
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err


@pytest.mark.slow  # a process with empty caches
def test_cli_bench_device_all_writes_json(tmp_path):
    out = tmp_path / "devices.json"
    r = subprocess.run([sys.executable, "-m", "algcl.cli", "bench", "sphere", "--device", "all", "--size",
                        "8", "--runs", "1", "--precisions", "float", "--json", str(out)],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    data = json.loads(out.read_text())
    assert data["command"].startswith("algcl bench sphere --device all") and data["devices"]
    assert {r["device"] for r in data["rows"]} == set(_working()) and "| ms/frame " in r.stdout
