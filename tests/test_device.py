"""The device layer (algcl/device.py): the default device is one that passes the probe, a device that
cannot build is named with its reason and remedy, a name that fits several devices is refused, what
a probe found is remembered per driver version, and Intel's CPU runtime installed by pip is named
to the ICD loader without hiding the system's ICDs.

Failures are simulated: a fake device beside the real default one whose probe fails, or the real
device with the probe's source made invalid."""

import ast
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from algcl import device
from algcl.cli import main
from algcl.errors import AlgclError

UNKNOWN_CPU = device.Probe("cannot build", "error: unknown target CPU 'generic'")


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    """The real default device; then an empty probe cache and nothing probed in this process."""
    monkeypatch.delenv("ALGCL_NO_CACHE", raising=False)
    monkeypatch.delenv("PYOPENCL_CTX", raising=False)
    monkeypatch.setenv("ALGCL_CACHE_DIR", str(tmp_path / "finding-the-default"))
    monkeypatch.setattr(device, "_probed", {})
    real = device._default()
    monkeypatch.setenv("ALGCL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(device, "_probed", {})
    return real


class FakePlatform:
    def __init__(self, name):
        self.name = name


class FakeDevice:
    """A device as pyopencl shows it, enough for listing, matching and the probe's key."""

    def __init__(self, name, platform, cpu=True):
        import pyopencl as cl

        self.name, self.platform = name, FakePlatform(platform)
        self.type = cl.device_type.CPU if cpu else cl.device_type.GPU
        self.version, self.driver_version = "OpenCL 3.0 fake", "1.0"
        self.max_compute_units, self.double_fp_config = 4, 1
        self.preferred_vector_width_double, self.preferred_vector_width_float = 4, 8
        self.int_ptr = id(self)


class Renamed:
    """A real device with some of its properties replaced (another driver version, say)."""

    def __init__(self, real, **replaced):
        self._real, self._replaced = real, replaced

    def __getattr__(self, name):
        return self._replaced[name] if name in self._replaced else getattr(self._real, name)


@pytest.fixture
def broken_first(fresh, monkeypatch):
    """A PoCL CPU device that cannot build listed first (0:0), the real default device second (1:0)."""
    fake = FakeDevice("pthread-AMD Ryzen 9 9950X", "Portable Computing Language")
    entries = [device._Entry("0:0", fake.platform, fake), device._Entry("1:0", fresh.platform, fresh.device)]
    monkeypatch.setattr(device, "_enumerate", lambda: entries)
    run = device._run_probe
    monkeypatch.setattr(device, "_run_probe", lambda d: UNKNOWN_CPU if d is fake else run(d))
    return fake, fresh.device


def _intel_remedy(real) -> str:
    """Words of the remedy for PoCL 3.0 on an unknown CPU, where *real* is the only other device: with
    Intel's runtime among the platforms it is named as there; otherwise how to install it."""
    return ("is installed: --device intel" if device._platform_key(real) == "intel"
            else "pip install intel-opencl-rt intel-cmplr-lib-rt")


def test_the_default_skips_a_device_that_cannot_build(broken_first):
    fake, real = broken_first
    assert device.context_for(None).devices[0] == real
    assert device.remembered(fake) == UNKNOWN_CPU
    report = device.devices_report()
    assert "0:0  pthread-AMD Ryzen 9 9950X\n" in report
    assert "state: cannot build: error: unknown target CPU 'generic'" in report
    assert "1:0  " in report and "(the default)" in report.split("1:0  ")[1].split("\n")[0]
    assert _intel_remedy(real) in report  # the remedy, after the list


def test_no_working_device_is_one_clear_error(broken_first, monkeypatch):
    monkeypatch.setattr(device, "_run_probe", lambda d: UNKNOWN_CPU)
    with pytest.raises(AlgclError) as raised:
        device.context_for(None)
    text = str(raised.value)
    assert text.startswith("no OpenCL device here can run algcl's programs (0:0 pthread-AMD Ryzen 9 9950X "
                           "(Portable Computing Language): cannot build: error: unknown target CPU "
                           "'generic'; 1:0 ")
    assert _intel_remedy(broken_first[1]) in text and "LLVM 19.1" in text and "\n" not in text


def test_a_named_device_that_cannot_build_is_an_error_with_the_reason_and_the_remedy(
        broken_first, monkeypatch, capsys, tmp_path):
    with pytest.raises(AlgclError) as raised:
        device.context_for("0:0")
    text = str(raised.value)
    assert text.startswith("OpenCL device 0:0 pthread-AMD Ryzen 9 9950X (Portable Computing Language) cannot "
                           "build algcl's programs: error: unknown target CPU 'generic'. PoCL 3.0, which pip "
                           "installs")
    assert "Zen 5" in text and _intel_remedy(broken_first[1]) in text and "\n" not in text
    monkeypatch.setenv("PYOPENCL_CTX", "Ryzen")
    with pytest.raises(AlgclError, match="^OpenCL device 0:0 pthread-AMD Ryzen 9 9950X"):
        device.context_for(None)
    monkeypatch.delenv("PYOPENCL_CTX")
    # The command line: one line on stderr, no traceback, nothing written.
    assert main(["render", "sphere", "-o", str(tmp_path / "x.png"), "--size", "8x8", "--device", "0:0"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("algcl: error: OpenCL device 0:0 ") and err.count("\n") == 1
    assert "Traceback" not in err and not (tmp_path / "x.png").exists()


def test_where_intel_s_runtime_is_listed_the_remedy_names_it(broken_first, monkeypatch):
    fake, real = broken_first
    intel = FakeDevice("AMD Ryzen 9 9950X", "Intel(R) OpenCL")
    entries = device._enumerate() + [device._Entry("2:0", intel.platform, intel)]
    monkeypatch.setattr(device, "_enumerate", lambda: entries)
    text = device.remedy(fake, UNKNOWN_CPU)
    assert "is installed: --device intel" in text and "pip install intel" not in text and "PoCL 7.0" in text


def test_a_name_that_fits_several_devices_is_refused_listing_them(fresh, monkeypatch):
    intel = FakeDevice("AMD EPYC", "Intel(R) OpenCL")
    pocl = FakeDevice("pthread-AMD EPYC", "Portable Computing Language")
    entries = [device._Entry("0:0", intel.platform, intel), device._Entry("1:0", pocl.platform, pocl)]
    with pytest.raises(AlgclError) as raised:
        device._match("amd", entries)
    assert str(raised.value) == ("'amd' fits 2 OpenCL devices: 0:0 AMD EPYC (Intel(R) OpenCL); "
                                 "1:0 pthread-AMD EPYC (Portable Computing Language); name one by its index "
                                 "(--device 0:0) or by more of its name")
    assert device._match("AMD EPYC", entries).device is intel  # a whole name is that device
    assert device._match("pthread", entries).device is pocl
    assert device._match("pocl", entries).device is pocl  # the platform's key
    assert device._match("intel", entries).device is intel
    assert device._match("1", entries).device is pocl
    with pytest.raises(AlgclError, match="no OpenCL device matches 'nvidia'"):
        device._match("nvidia", entries)


def test_the_default_prefers_pocl_among_the_cpu_devices(fresh):
    gpu = FakeDevice("A GPU", "NVIDIA CUDA", cpu=False)
    intel = FakeDevice("AMD EPYC", "Intel(R) OpenCL")
    pocl = FakeDevice("pthread-AMD EPYC", "Portable Computing Language")
    entries = [device._Entry(f"{i}:0", d.platform, d) for i, d in enumerate((gpu, intel, pocl))]
    assert [e.device for e in device.default_candidates(entries)] == [pocl, intel]
    assert [e.device for e in device.default_candidates(entries[:1])] == [gpu]  # no CPU device at all


def test_a_failed_probe_build_names_the_first_error_line_and_leaves_no_source(fresh, monkeypatch):
    typo = device.PROBE_KERNEL.replace("first_root_d4(p,", "first_root_d4(oops,")
    monkeypatch.setattr(device, "PROBE_KERNEL", typo)
    saved = set(Path(tempfile.gettempdir()).glob("*.cl"))
    found = device.probe(fresh.device)
    assert found == device.Probe("cannot build", "error: use of undeclared identifier 'oops'")
    assert set(Path(tempfile.gettempdir()).glob("*.cl")) <= saved
    assert device.remedy(fresh.device, found).startswith("Name another device with --device")


def test_the_probe_is_remembered_in_the_cache_and_keyed_by_driver_version(fresh, tmp_path, monkeypatch):
    real = fresh.device
    key = device.probe_key(real)
    assert device.probe(real).works
    entries = list((tmp_path / "cache").glob("probe-*.json"))
    assert len(entries) == 1 and key in entries[0].read_text()
    assert all(part in key for part in (real.name.strip(), real.driver_version.strip(), "algcl 0."))

    # A new process (nothing in memory) takes the cached answer and builds nothing.
    monkeypatch.setattr(device, "_probed", {})
    monkeypatch.setattr(device, "_run_probe", lambda d: pytest.fail("probed again"))
    assert device.probe(real).works

    # Another driver version is another key: probed anew.
    updated = Renamed(real, driver_version="99.0")
    assert device.probe_key(updated) != key
    monkeypatch.setattr(device, "_run_probe", lambda d: UNKNOWN_CPU)
    assert device.probe(updated) == UNKNOWN_CPU
    assert len(list((tmp_path / "cache").glob("probe-*.json"))) == 2
    assert device.probe(real).works


def test_an_unusable_cache_folder_means_probing_in_each_process(fresh, tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setenv("ALGCL_CACHE_DIR", str(blocker / "algcl"))
    calls = []
    monkeypatch.setattr(device, "_run_probe", lambda d: calls.append(d) or device.Probe("works"))
    assert device.probe(fresh.device).works and device.probe(fresh.device).works
    monkeypatch.setattr(device, "_probed", {})
    assert device.probe(fresh.device).works
    assert len(calls) == 2  # once per "process"


def test_a_failed_run_is_not_cached(fresh, tmp_path, monkeypatch):
    monkeypatch.setattr(device, "_run_probe", lambda d: device.Probe("fails", "the probe kernel did not run"))
    assert not device.probe(fresh.device).works
    assert not list((tmp_path / "cache").glob("probe-*.json"))


def test_algcl_devices_shows_each_state_and_the_default(fresh, capsys):
    assert main(["devices"]) == 0
    out = capsys.readouterr().out
    assert "(the default)" in out and "state: works" in out
    blocks = re.split(r"\n(?=\d+:\d+  )", out.strip())
    assert len(blocks) == len(device.list_devices()) and all("\n      state: " in b for b in blocks), out


# ---- Intel's CPU runtime from pip: naming it to the ICD loader -----------------------------------

@pytest.fixture
def venv(tmp_path):
    """A fake environment with Intel's runtime installed, and an empty vendor folder."""
    (tmp_path / "venv" / "lib").mkdir(parents=True)
    library = tmp_path / "venv" / "lib" / "libintelocl.so"
    library.write_bytes(b"")
    (tmp_path / "vendors").mkdir()
    return tmp_path / "venv", str(library), {"OCL_ICD_VENDORS": str(tmp_path / "vendors")}


def test_the_bundled_runtime_is_appended_to_ocl_icd_filenames(venv):
    prefix, library, env = venv
    assert device.bundled_icds([str(prefix)], env) == [library]
    assert device.register_bundled_icds(env, [str(prefix)]) == [library]
    assert env["OCL_ICD_FILENAMES"] == library
    assert device.register_bundled_icds(env, [str(prefix)]) == []  # already named: not twice
    user = dict(env, OCL_ICD_FILENAMES="/opt/other/libother.so")
    device.register_bundled_icds(user, [str(prefix)])
    assert user["OCL_ICD_FILENAMES"] == f"/opt/other/libother.so:{library}"  # after the user's own


def test_a_runtime_a_registered_icd_already_loads_is_not_added(venv, tmp_path):
    prefix, library, env = venv
    icd = tmp_path / "vendors" / "intel.icd"
    icd.write_text(library + "\n")
    assert device.bundled_icds([str(prefix)], env) == []
    icd.write_text("libintelocl.so\n")  # a bare name: through the library search path
    assert device.bundled_icds([str(prefix)], env) == []
    icd.write_text("/opt/anaconda1anaconda2anaconda3/lib/libintelocl.so\n")  # the wheel's own .icd
    assert device.bundled_icds([str(prefix)], env) == [library]
    # Without OCL_ICD_VENDORS the loader of pyopencl's wheel also reads pyopencl's .libs.
    (tmp_path / "pyopencl" / ".libs").mkdir(parents=True)
    (tmp_path / "pyopencl" / ".libs" / "x.icd").write_text(library)
    assert device.bundled_icds([str(prefix)], {"PYOPENCL_HOME": str(tmp_path / "pyopencl")}) == []
    assert device.bundled_icds([str(tmp_path / "elsewhere")], env) == []  # nothing installed there
    assert device.register_bundled_icds(dict(env, ALGCL_NO_BUNDLED_ICDS="1"), [str(prefix)]) == []


@pytest.mark.skipif(not any(os.path.isfile(os.path.join(p, "lib", "libintelocl.so"))
                            for p in device.install_prefixes()),
                    reason="Intel's OpenCL CPU runtime is not installed in this environment")
def test_an_installed_intel_runtime_is_listed_beside_the_system_icds(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("OCL_ICD_FILENAMES", "OCL_ICD_VENDORS")}
    code = "from algcl.device import list_devices; print([d.platform for d in list_devices()])"
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    platforms = ast.literal_eval(r.stdout.strip())
    # Listed after the system's own platforms, whose indices stay what they are without it.
    assert platforms.index("Portable Computing Language") < platforms.index("Intel(R) OpenCL")


@pytest.mark.slow
def test_a_child_process_numbers_the_devices_as_its_parent(tmp_path):
    """A process started by algcl (bench's workers, a sweep's) inherits the libraries algcl named
    to the ICD loader and lists their platforms last too: "P:D" means the same device in both."""
    import subprocess
    import sys

    code = "import algcl.device as d; print([(x.index, x.name, x.platform) for x in d.list_devices()])"
    from algcl import device

    fresh = {k: v for k, v in os.environ.items() if k not in ("OCL_ICD_FILENAMES", "ALGCL_ADDED_ICDS")}
    inherited = dict(fresh)
    device.register_bundled_icds(inherited)  # what a process of algcl's hands its children
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, env=e)
            for e in (fresh, inherited)]
    assert all(r.returncode == 0 for r in runs), [r.stderr for r in runs]
    assert runs[0].stdout == runs[1].stdout


# ---- a render on the default device: the bundled libraries left out where they cannot be it ------

INTEL_HERE = any(os.path.isfile(os.path.join(p, "lib", "libintelocl.so")) for p in device.install_prefixes())

# A child running the command as its own process does (`algcl.cli.run`), saying at its end whether
# Intel's library was loaded.
CLI = """
import json, os, sys
from algcl import cli
end = os._exit
def report(status):
    with open("/proc/self/maps") as f:
        print(json.dumps({"status": status, "intel": "libintelocl" in f.read()}), flush=True)
    end(status)
os._exit = report
sys.argv = ["algcl", *sys.argv[1:]]
cli.run()
"""


def _cli_child(args: list[str], cwd, cache_dir) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("OCL_ICD_FILENAMES", "ALGCL_ADDED_ICDS", "PYOPENCL_CTX", device.EVERY_PLATFORM)}
    r = subprocess.run([sys.executable, "-c", CLI, *args], cwd=cwd, capture_output=True, text=True,
                       timeout=300, env={**env, "ALGCL_CACHE_DIR": str(cache_dir)})
    assert r.returncode == 0, r.stderr
    import json

    # Nothing on stdout: the command ran again in the child's place (`python -m algcl.cli`).
    return {**(json.loads(r.stdout.splitlines()[-1]) if r.stdout.strip() else {}), "stderr": r.stderr}


def _records(cache_dir) -> list[Path]:
    import json

    return [p for p in Path(cache_dir).glob("probe-*.json") if "fingerprint" in json.loads(p.read_text())]


def test_the_fingerprint_follows_the_libraries(tmp_path):
    vendors = tmp_path / "vendors"
    vendors.mkdir()
    library = tmp_path / "libsome.so"
    library.write_bytes(b"one")
    (vendors / "some.icd").write_text(f"{library}\n")
    env = {"OCL_ICD_VENDORS": str(vendors)}
    first = device.icd_fingerprint(env)
    assert first == device.icd_fingerprint(dict(env))
    library.write_bytes(b"two, longer")
    assert device.icd_fingerprint(env) != first
    named = dict(env, OCL_ICD_FILENAMES="/opt/x/libx.so")
    assert device.icd_fingerprint(named) != device.icd_fingerprint(env)


def _skip_where_the_default_is_bundled() -> None:
    """Only a default on one of the system's own platforms is remembered for leaving the bundled ones
    out: where the default is itself the bundled runtime's (pip's PoCL 3.0 cannot build on this CPU),
    every process lists them."""
    real = device.context_for(None).devices[0]
    if real.platform.name.strip() in device._added_platforms:
        pytest.skip(f"the default device is on a bundled platform ({real.platform.name.strip()})")


@pytest.mark.skipif(not INTEL_HERE, reason="Intel's OpenCL CPU runtime is not installed in this environment")
def test_a_default_render_leaves_the_bundled_runtime_out_once_the_default_is_known(tmp_path):
    _skip_where_the_default_is_bundled()
    cache_dir = tmp_path / "cache"
    args = ["render", "steiner", "--size", "16x16", "-o", str(tmp_path / "s.png")]
    first = _cli_child(args, tmp_path, cache_dir)  # every platform listed: the default remembered
    assert first["intel"] and len(_records(cache_dir)) == 1
    second = _cli_child(args, tmp_path, cache_dir)
    assert not second["intel"]
    device_of = lambda r: re.search(r" on (.*)$", r["stderr"].strip()).group(1)  # noqa: E731
    assert device_of(second) == device_of(first)
    # A device named, or the device list: every platform, as without the record.
    assert _cli_child([*args, "--device", "0:0"], tmp_path, cache_dir)["intel"]
    listed = subprocess.run([sys.executable, "-m", "algcl.cli", "devices"], cwd=tmp_path, capture_output=True,
                            text=True, timeout=300, env={**os.environ, "ALGCL_CACHE_DIR": str(cache_dir)})
    assert "Intel(R) OpenCL" in listed.stdout, listed.stderr


@pytest.mark.skipif(not INTEL_HERE, reason="Intel's OpenCL CPU runtime is not installed in this environment")
def test_a_remembered_default_that_is_no_longer_the_default_means_the_command_again(tmp_path):
    import json

    _skip_where_the_default_is_bundled()
    cache_dir = tmp_path / "cache"
    args = ["render", "steiner", "--size", "16x16", "-o", str(tmp_path / "s.png")]
    first = _cli_child(args, tmp_path, cache_dir)
    (record,) = _records(cache_dir)
    kept = json.loads(record.read_text())
    record.write_text(json.dumps(dict(kept, device="An imaginary CPU")))
    (tmp_path / "s.png").unlink()
    again = _cli_child(args, tmp_path, cache_dir)
    assert "status" not in again  # the command ran again in the child's place, listing every platform
    assert (tmp_path / "s.png").stat().st_size > 0
    assert again["stderr"].split(" on ")[-1] == first["stderr"].split(" on ")[-1]
    assert json.loads(record.read_text()) == kept  # the default found remembered again


def test_main_in_a_process_of_its_own_caller_lists_every_platform(tmp_path, monkeypatch):
    """`main` called in-process (a notebook, a test) leaves the platforms alone: only the command's own
    process (`algcl.cli.run`) may leave some out, since only it ends with the command."""
    monkeypatch.delenv("PYOPENCL_CTX", raising=False)
    monkeypatch.setattr(device, "_default_only", False)
    assert main(["render", "steiner", "--size", "8x8", "-o", str(tmp_path / "s.png"), "--quiet"]) == 0
    assert not device._default_only
