"""OpenCL devices: which one a render runs on, and whether it can build algcl's programs.

The default device is the first CPU device, PoCL's first, that passes a probe: a small lane program
made by `algcl.program` (the Bernstein isolator at degree 4, at the device's lane width and
precision) built and run once on one polynomial whose first root is known. What a probe found is
remembered per device, driver version and algcl version (`probe`), so a process builds the probe
only on a device it has not met. A device named with ``--device`` or ``PYOPENCL_CTX`` is probed too:
one that cannot build is an `AlgclError` that names the reason and the remedy (`remedy`).

Intel's OpenCL CPU runtime installed as a Python package (``pip install intel-opencl-rt``) is found
without any setting: `register_bundled_icds` names its library to the ICD loader before pyopencl first
lists the platforms (docs/devices.md). A process that runs on the default device only (`algcl render`
without ``--device``) asks for that with `default_only`: where an earlier process found the default
on one of the system's own platforms, with the same OpenCL libraries (`icd_fingerprint`), the bundled
libraries are not loaded at all, since the default is the same device without them.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import re
import sys
import sysconfig
import tempfile
from pathlib import Path
from types import SimpleNamespace

from . import cache
from .errors import AlgclError
from .host import processor_identity

_contexts: dict[str, object] = {}
_probed: dict[str, Probe] = {}  # probe key -> what the probe found, in this process
_probe_hashes: dict[tuple, str] = {}  # (device, probe kernel) -> the probe program's hash, in this process
_defaults_remembered: set[str] = set()  # the defaults `_remember_default` recorded, in this process

# The OpenCL implementations that install as Python packages without an ICD file the loader can
# use: the library, relative to the install prefix -> the name of the platform it shows.
# intel-opencl-rt's own .icd file names a build machine's path, so the library is named to the
# loader directly.
# The variables the CPU implementations read for their thread count, each when its platform is first
# loaded: PoCL 3.x, PoCL 4 and later, and Intel's CPU runtime (either of its two limits its oneTBB
# workers; tests/test_sweep.py checks a worker's CPU time over its wall time).
THREAD_VARIABLES = ("POCL_MAX_PTHREAD_COUNT", "POCL_CPU_MAX_CU_COUNT", "CL_CONFIG_CPU_TBB_NUM_WORKERS",
                    "DPCPP_CPU_NUM_CUS")
BUNDLED_ICDS = {"lib/libintelocl.so": "Intel(R) OpenCL"}
_added_platforms: list[str] = []  # the platform names of the libraries named to the loader here
_default_only = False  # `default_only` was called: the default may be found without bundled libraries
_without_bundled: dict | None = None  # the remembered default this process looks for without them
# The vendor folder the ICD loader reads when OCL_ICD_VENDORS is unset.
SYSTEM_VENDORS = "/etc/OpenCL/vendors"

# The probe: the first root in (0, 1] of (s - 1/4)(s - 1/2)(s - 3/4)(s - 2), in every lane.
PROBE_ROOTS = (0.25, 0.5, 0.75, 2.0)
PROBE_KERNEL = """
__kernel void algcl_probe(__global const real *a, __global real *out)
{
    realW p[5];
    for (int k = 0; k < 5; ++k) p[k] = (realW)(a[k]);
    realW s = first_root_d4(p, (real)1e-5);
    for (int i = 0; i < LANES; ++i) out[i] = LANE(s, i);
}
"""
# How far the probe's root may be from 1/4: the tolerance it asks for, and float's rounding.
PROBE_TOLERANCE = 1e-4


@dataclasses.dataclass(frozen=True)
class Probe:
    """What the probe found on a device: *state* is "works", "cannot build" (its build failed;
    *reason* is the first error line of the build log) or "fails" (no context, a failed run or a
    wrong answer; *reason* says which).

    >>> Probe("cannot build", "error: unknown target CPU 'generic'").describe()
    "cannot build: error: unknown target CPU 'generic'"
    """

    state: str
    reason: str = ""

    @property
    def works(self) -> bool:
        return self.state == "works"

    def describe(self) -> str:
        return f"{self.state}: {self.reason}" if self.reason else self.state


@dataclasses.dataclass(frozen=True)
class DeviceInfo:
    """What ``algcl devices`` prints about one device. *state* is what its probe found ("works",
    "cannot build: ...", "fails: ...") or "not probed"."""

    index: str  # "platform:device", as --device takes it
    name: str
    platform: str
    opencl_version: str
    driver_version: str
    compute_units: int
    double: bool
    state: str = "not probed"
    default: bool = False


def _cl():
    cl = _pyopencl()
    register_bundled_icds()
    return cl


def _pyopencl():
    """pyopencl, imported (which sets ``PYOPENCL_HOME``, where its ICD loader finds its own PoCL)."""
    try:
        import pyopencl as cl
    except ImportError as exc:  # pragma: no cover - pyopencl is a dependency
        raise AlgclError(f"pyopencl is not installed ({exc}); run: pip install pyopencl") from None
    return cl


# ---- finding the OpenCL implementations that pip installs ------------------------------------------

def install_prefixes() -> list[str]:
    """The folders that pip installs a package's data files under, for this Python: the
    environment's prefix, the default scheme's data folder (``/usr/local`` for a system Python on
    Debian) and the user scheme's (``pip install --user``).

    >>> sys.prefix in install_prefixes()
    True
    """
    found = [sys.prefix, sysconfig.get_path("data")]
    try:
        found.append(sysconfig.get_path("data", f"{os.name}_user"))
    except KeyError:  # pragma: no cover - a Python without a user scheme
        pass
    return list(dict.fromkeys(p for p in found if p))


def registered_icds(environ: dict | None = None) -> list[str]:
    """The libraries that the ICD loader of pyopencl's wheel (ocl-icd) loads, as named: those in
    ``OCL_ICD_FILENAMES`` (colon-separated, loaded in addition to the rest), and those that the
    ``.icd`` files name in the folder ``OCL_ICD_VENDORS`` (which replaces the default search; a
    library path there is loaded itself) or, when it is unset, in ``/etc/OpenCL/vendors`` and in
    pyopencl's own ``.libs`` (``PYOPENCL_HOME``).

    >>> registered_icds({"OCL_ICD_FILENAMES": "/opt/a/libone.so:/opt/b/libtwo.so",
    ...                  "OCL_ICD_VENDORS": "/nonexistent"})
    ['/opt/a/libone.so', '/opt/b/libtwo.so']
    """
    environ = os.environ if environ is None else environ
    named = [n for n in environ.get("OCL_ICD_FILENAMES", "").split(":") if n]
    vendors = environ.get("OCL_ICD_VENDORS")
    if vendors:
        folders = [vendors]
    else:
        folders = [SYSTEM_VENDORS]
        if environ.get("PYOPENCL_HOME"):
            folders.append(os.path.join(environ["PYOPENCL_HOME"], ".libs"))
    for folder in folders:
        if os.path.isfile(folder) and not folder.endswith(".icd"):
            named.append(folder)
            continue
        files = [folder] if os.path.isfile(folder) else (
            sorted(str(p) for p in Path(folder).glob("*.icd")) if os.path.isdir(folder) else [])
        for icd in files:
            try:
                line = Path(icd).read_text().strip()
            except OSError:
                continue
            if line:
                # A bare name is loaded through the library search path, from the .icd's folder's
                # point of view as well (pyopencl's .libs holds its PoCL beside its .icd).
                named.append(line)
    return named


def _same_library(named: str, path: str) -> bool:
    """Whether the loader, given *named*, loads the file *path*: the same file, or a bare name
    (found through the library search path) equal to its file name."""
    if "/" not in named:
        return named == os.path.basename(path)
    try:
        return os.path.samefile(named, path)
    except OSError:
        return False


def bundled_icds(prefixes: list[str] | None = None, environ: dict | None = None) -> list[str]:
    """The OpenCL implementations installed as Python packages under *prefixes* (default:
    `install_prefixes`) that the ICD loader would not load by itself: Intel's CPU runtime,
    ``<prefix>/lib/libintelocl.so``, unless a registered ICD (`registered_icds`) already loads it.

    >>> bundled_icds(["/nonexistent"], {})
    []
    """
    environ = os.environ if environ is None else environ
    registered = registered_icds(environ)
    found = []
    for prefix in install_prefixes() if prefixes is None else prefixes:
        for relative in BUNDLED_ICDS:
            path = os.path.join(prefix, relative)
            if os.path.isfile(path) and not any(_same_library(n, path) for n in registered) \
                    and not any(os.path.samefile(path, f) for f in found):
                found.append(path)
    return found


_registered = False
_environ_before: dict | None = None  # os.environ as register_bundled_icds found it


def register_bundled_icds(environ: dict | None = None, prefixes: list[str] | None = None,
                          add: bool = True) -> list[str]:
    """Append `bundled_icds` to ``OCL_ICD_FILENAMES`` (after any value of the user's), so that the ICD
    loader lists them beside the system's own ICDs; returns those added. It takes effect only
    before pyopencl first lists the platforms (the loader reads its settings once), and is done
    once per process for `os.environ`. ``ALGCL_NO_BUNDLED_ICDS=1`` turns it off; *add* False only
    takes note of those a parent process named (``ALGCL_ADDED_ICDS``), adding none.

    >>> env = {}
    >>> register_bundled_icds(env, prefixes=["/nonexistent"]), env
    ([], {})
    """
    global _registered, _environ_before
    if environ is None:
        if _registered:
            return []
        _registered = True
        environ = os.environ
        _environ_before = dict(os.environ)
    if environ.get("ALGCL_NO_BUNDLED_ICDS", "") not in ("", "0"):
        return []
    added = bundled_icds(prefixes, environ) if add else []
    named = [n for n in environ.get("OCL_ICD_FILENAMES", "").split(":") if n]
    # A child process inherits the libraries its parent named (ALGCL_ADDED_ICDS lists them), and
    # lists their platforms last as the parent does, so that a "P:D" index means the same device.
    inherited = [n for n in environ.get("ALGCL_ADDED_ICDS", "").split(":") if n and n in named]
    if added:
        environ["OCL_ICD_FILENAMES"] = ":".join(named + added)
        environ["ALGCL_ADDED_ICDS"] = ":".join(inherited + added)
    if environ is os.environ:
        _added_platforms.extend(BUNDLED_ICDS[relative] for path in inherited + added
                                for relative in BUNDLED_ICDS if path.endswith("/" + relative))
    return added


# ---- the default device without the bundled libraries ------------------------------------------------

# Set (not empty, not 0): every process lists every platform, `default_only` or not.
EVERY_PLATFORM = "ALGCL_EVERY_PLATFORM"


class DefaultMoved(AlgclError):
    """The default device, looked for without the bundled libraries (`default_only`), is not the one
    an earlier process found with them: only a new process can list them now (the ICD loader reads
    its settings once). The remembered default is forgotten, so that the next process lists every
    platform."""


def icd_fingerprint(environ: dict | None = None) -> str:
    """What decides which platforms the ICD loader lists and what their devices' probes find, as far as
    it can be told without loading them: the loader's settings (``OCL_ICD_FILENAMES``,
    ``OCL_ICD_VENDORS``, ``PYOPENCL_HOME``, ``ALGCL_ADDED_ICDS``, ``ALGCL_NO_BUNDLED_ICDS``), the
    ``.icd`` files read, each library they and `bundled_icds` name (its path, size and modification
    time, a bare name looked up beside the ``.icd`` files), the processor (`algcl.host.processor_identity`)
    and algcl's version.

    >>> icd_fingerprint({"OCL_ICD_VENDORS": "/none"}) == icd_fingerprint({"OCL_ICD_VENDORS": "/none"})
    True
    """
    from .version import __version__

    environ = os.environ if environ is None else environ
    settings = [f"{k}={environ.get(k, '')}" for k in ("OCL_ICD_FILENAMES", "OCL_ICD_VENDORS", "PYOPENCL_HOME",
                                                     "ALGCL_ADDED_ICDS", "ALGCL_NO_BUNDLED_ICDS")]
    if environ.get("OCL_ICD_VENDORS"):
        folders = [environ["OCL_ICD_VENDORS"]]
    else:
        home = environ.get("PYOPENCL_HOME")
        folders = [SYSTEM_VENDORS, *([os.path.join(home, ".libs")] if home else [])]
    icds = [str(p) for f in folders if os.path.isdir(f) for p in sorted(Path(f).glob("*.icd"))]
    icds += [f for f in folders if os.path.isfile(f) and f.endswith(".icd")]
    libraries = []
    for named in [*registered_icds(environ), *bundled_icds(environ=environ)]:
        places = [named] if "/" in named else [os.path.join(os.path.dirname(i), named) for i in icds]
        found = next((p for p in places if os.path.isfile(p)), None)
        stat = os.stat(found) if found else None
        libraries.append(f"{named}:{found}:{stat.st_size}:{stat.st_mtime_ns}" if stat else f"{named}:?")
    return "|".join([*settings, *icds, *libraries, processor_identity(), f"algcl {__version__}"])


def default_only() -> None:
    """Say that this process runs on the default device only (no device named, no ``PYOPENCL_CTX``;
    `algcl render` without ``--device``): where an earlier process, with the same OpenCL libraries
    (`icd_fingerprint`), found the default on a platform of the system's own, the bundled libraries
    (`bundled_icds`) are not loaded and their platforms not listed in this process. The default is
    the same device without them: they are listed after the system's platforms, so they come last
    among the candidates (`default_candidates`). Where the default then found is another, the
    context is refused with `DefaultMoved`. It has effect only before algcl first lists the platforms,
    and none where ``ALGCL_EVERY_PLATFORM`` is set (not empty, not 0)."""
    global _default_only
    _default_only = os.environ.get(EVERY_PLATFORM, "") in ("", "0")


def _skip_bundled() -> None:
    """Before the first listing, in a `default_only` process: leave the bundled libraries out where a
    remembered default allows it (`default_only`)."""
    global _registered, _without_bundled
    if _registered or not _default_only or os.environ.get("ALGCL_NO_BUNDLED_ICDS", "") not in ("", "0"):
        return
    _pyopencl()  # its settings are part of the fingerprint
    fingerprint = icd_fingerprint()
    name = _cache_name("default device|" + fingerprint)
    record = cache.load("probe", name)
    if record is None or record.get("fingerprint") != fingerprint:
        return
    register_bundled_icds(os.environ, add=False)  # those a parent named stay last, as they were
    _registered = True
    _without_bundled = dict(record, name=name)


def _remember_default(entry: _Entry) -> None:
    """After a listing with the bundled libraries: remember a default found on a CPU device of a
    platform of the system's own, for `default_only` processes."""
    if _environ_before is None or _without_bundled is not None or not _added_platforms:
        return
    if entry.platform.name.strip() in _added_platforms or not _is_cpu(entry):
        return
    if entry.index in _defaults_remembered:  # the settings and the libraries are the process's own
        return
    fingerprint = icd_fingerprint(_environ_before)  # the settings the next process starts with
    record = {"fingerprint": fingerprint, "platform": entry.platform.name.strip(),
              "device": entry.device.name.strip()}
    name = _cache_name("default device|" + fingerprint)
    if cache.load("probe", name) != record:
        cache.store("probe", name, record)
    _defaults_remembered.add(entry.index)


def _check_without_bundled(entry: _Entry | None, failure: AlgclError | None) -> None:
    """In a process that left the bundled libraries out: the default found must be the remembered one,
    on a CPU device; otherwise the record is dropped and `DefaultMoved` raised."""
    if _without_bundled is None:
        return
    if entry is not None and _is_cpu(entry) and entry.platform.name.strip() == _without_bundled["platform"] \
            and entry.device.name.strip() == _without_bundled["device"]:
        return
    cache.store("probe", _without_bundled["name"], {})
    found = _label(entry) if entry is not None else f"none ({failure})"
    raise DefaultMoved(f"the default OpenCL device remembered, {_without_bundled['device']} "
                       f"({_without_bundled['platform']}), is not the default now without the bundled "
                       f"OpenCL libraries (found: {found}); run the command again, listing every platform")


# ---- the devices -------------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class _Entry:
    index: str
    platform: object
    device: object


def _platforms():
    cl = _cl()
    try:
        platforms = cl.get_platforms()
    except cl.Error:
        platforms = []
    if not platforms:
        raise AlgclError("no OpenCL platform found; install PoCL's CPU device with: "
                         "pip install pocl-binary-distribution")
    return _added_last(platforms, _added_platforms)


def _added_last(platforms: list, added: list[str]) -> list:
    """*platforms* with those of the libraries algcl named to the loader (by their platform names)
    moved last: the loader lists OCL_ICD_FILENAMES' libraries first, and the system's own platforms
    keep the indices they have without them. Of several platforms of one name, the first is moved.

    >>> class P:
    ...     def __init__(self, name): self.name = name
    >>> [p.name for p in _added_last([P("Intel(R) OpenCL"), P("Portable Computing Language")],
    ...                              ["Intel(R) OpenCL"])]
    ['Portable Computing Language', 'Intel(R) OpenCL']
    """
    platforms, moved = list(platforms), []
    for name in added:
        ours = next((p for p in platforms if p.name.strip() == name), None)
        if ours is not None:
            platforms.remove(ours)
            moved.append(ours)
    return platforms + moved


def _enumerate() -> list[_Entry]:
    """Every device, with its ``P:D`` index, in the ICD loader's order."""
    return [_Entry(f"{pi}:{di}", p, d)
            for pi, p in enumerate(_platforms()) for di, d in enumerate(p.get_devices())]


def _is_pocl(entry: _Entry) -> bool:
    return _platform_key(entry.device) == "pocl"


def _is_cpu(entry: _Entry) -> bool:
    try:
        return bool(entry.device.type & _cl().device_type.CPU)
    except Exception:  # noqa: BLE001 - a driver that cannot say is not counted as a CPU
        return False


def is_gpu(context) -> bool:
    """Whether the context's device is a GPU, whose private memory is registers: its programs keep
    the isolators' stacks small (`algcl.program.Program`'s stack_path)."""
    try:
        return bool(context.devices[0].type & _cl().device_type.GPU)
    except Exception:  # noqa: BLE001 - a driver that cannot say is taken for a CPU
        return False


def _platform_key(device) -> str:
    from .program import platform_of

    return platform_of(SimpleNamespace(devices=[device]))


def _label(entry: _Entry) -> str:
    return f"{entry.index} {entry.device.name.strip()} ({entry.platform.name.strip()})"


def list_devices(probe_all: bool = False) -> list[DeviceInfo]:
    """Every OpenCL device on this machine, with what its probe found: run now where *probe_all* is
    true, else as remembered ("not probed" where nothing is).

    >>> any(d.double for d in list_devices())  # PoCL's CPU device has double precision
    True
    """
    return [_info(entry, probe(entry.device) if probe_all else remembered(entry.device))
            for entry in _enumerate()]


def _info(entry: _Entry, found: Probe | None) -> DeviceInfo:
    dev = entry.device
    return DeviceInfo(entry.index, dev.name.strip(), entry.platform.name.strip(), dev.version.strip(),
                      dev.driver_version.strip(), dev.max_compute_units, bool(dev.double_fp_config),
                      found.describe() if found is not None else "not probed")


def named_devices(spec: str = "all") -> list[DeviceInfo]:
    """The devices *spec* names, each probed: ``all`` for every device, else a comma-separated list
    of what ``--device`` takes (``P:D`` indices and names, each naming one device), in the order
    given, each device once. A name that fits no device, or several, is an `AlgclError`.

    >>> [d.index for d in named_devices("0:0,0")]
    ['0:0']
    """
    entries = _enumerate()
    if spec.strip().lower() == "all":
        chosen = entries
    else:
        words = [w.strip() for w in spec.split(",")]
        if not all(words):
            raise AlgclError(f"--device '{spec}': an empty name in the list; give indices or names "
                             "separated by commas, such as 0:0,1:0, or all")
        chosen = []
        for word in words:
            entry = _match(word, entries)
            if all(entry.index != e.index for e in chosen):
                chosen.append(entry)
    return [_info(entry, probe(entry.device)) for entry in chosen]


def default_candidates(entries: list[_Entry] | None = None) -> list[_Entry]:
    """The devices the default is chosen from, in order: the CPU devices, PoCL's first (every device
    where there is no CPU device)."""
    entries = _enumerate() if entries is None else entries
    cpus = [e for e in entries if _is_cpu(e)] or entries
    return [e for e in cpus if _is_pocl(e)] + [e for e in cpus if not _is_pocl(e)]


def _default() -> _Entry:
    """The first candidate that passes its probe; an `AlgclError` naming each failure otherwise."""
    _skip_bundled()
    try:
        entry = _first_working()
    except DefaultMoved:
        raise
    except AlgclError as exc:
        _check_without_bundled(None, exc)
        raise
    _check_without_bundled(entry, None)
    _remember_default(entry)
    return entry


def _first_working() -> _Entry:
    candidates = default_candidates()
    if not candidates:
        raise AlgclError("the OpenCL platforms here have no devices; install PoCL's CPU device with: "
                         "pip install pocl-binary-distribution")
    failures = []
    for entry in candidates:
        found = probe(entry.device)
        if found.works:
            return entry
        failures.append((entry, found))
    listed = "; ".join(f"{_label(e)}: {p.describe()}" for e, p in failures)
    raise AlgclError(f"no OpenCL device here can run algcl's programs ({listed}). "
                     f"{_remedies(failures, none_works=True)}")


def _remedies(failures: list[tuple[_Entry, Probe]], none_works: bool = False) -> str:
    """The remedies for these failed probes, each once."""
    found = list(dict.fromkeys(remedy(e.device, p) for e, p in failures))
    if none_works and found == [_OTHER_REMEDY]:
        return _NONE_WORKS_REMEDY
    return " ".join(found)


def _match(spec: str, entries: list[_Entry]) -> _Entry:
    """The device *spec* names: an index ``P:D`` (``P`` alone is ``P:0``), a device's whole name, or
    a part of its name, its platform's name or its platform's key (``pocl``, ``intel``). A name
    that fits several devices is refused, listing them."""
    if spec.isdigit():
        spec = f"{spec}:0"
    for entry in entries:
        if entry.index == spec:
            return entry
    wanted = spec.strip().lower()
    exact = [e for e in entries if e.device.name.strip().lower() == wanted]
    matches = exact or [e for e in entries if wanted in " ".join(
        (e.device.name, e.platform.name, _platform_key(e.device))).lower()]
    if len(matches) == 1:
        return matches[0]
    if matches:
        raise AlgclError(f"'{spec}' fits {len(matches)} OpenCL devices: "
                         f"{'; '.join(_label(e) for e in matches)}; name one by its index "
                         f"(--device {matches[0].index}) or by more of its name")
    known = "; ".join(_label(e) for e in entries)
    raise AlgclError(f"no OpenCL device matches '{spec}' (devices: {known})")


def _pick(spec: str | None):
    """The device for *spec* (or ``PYOPENCL_CTX``), probed: the default when neither names one."""
    if spec is None:
        spec = os.environ.get("PYOPENCL_CTX") or None
    if spec is None:
        return _default().device
    entry = _match(spec, _enumerate())
    found = probe(entry.device)
    if not found.works:
        verb = "cannot build" if found.state == "cannot build" else "fails to run"
        raise AlgclError(f"OpenCL device {_label(entry)} {verb} algcl's programs: {found.reason}. "
                         f"{remedy(entry.device, found)}")
    return entry.device


def default_device() -> DeviceInfo:
    """The device a render runs on when none is named (probing devices as needed).

    >>> default_device().state
    'works'
    """
    chosen = _default()
    info = next(d for d in list_devices() if d.index == chosen.index)
    return dataclasses.replace(info, default=True)


def devices_report(probe_all: bool = False) -> str:
    """What ``algcl devices`` prints: each device with its versions and its state (what its probe
    found, or "not probed"), the default marked, then what to do about each device that cannot
    run algcl's programs. The default is found first (probing devices until one works); with
    *probe_all* every device is probed.

    >>> "state: works" in devices_report()
    True
    """
    try:
        default = _default().index
        problem = ""
    except AlgclError as exc:
        default, problem = None, str(exc)
    lines, failures = [], []
    for entry, info in zip(_enumerate(), list_devices(probe_all)):
        mark = "  (the default)" if entry.index == default else ""
        lines.append(f"{info.index}  {info.name}{mark}\n      platform: {info.platform}\n"
                     f"      OpenCL: {info.opencl_version}; driver: {info.driver_version}; "
                     f"compute units: {info.compute_units}; double: {'yes' if info.double else 'no'}\n"
                     f"      state: {info.state}")
        found = remembered(entry.device)
        if found is not None and not found.works:
            failures.append((entry, found))
    if problem:
        lines.append(problem)
    elif failures:
        lines.append(_remedies(failures))
    return "\n".join(lines)


def context_for(spec: str | None = None):
    """A (cached) OpenCL context on one device, chosen by index ``P:D`` or by part of its name, or the
    default device (`_default`) when *spec* and ``PYOPENCL_CTX`` name none.

    >>> len(context_for(None).devices)
    1
    """
    return _context(_pick(spec))


def _context(device):
    cl = _cl()
    key = f"{device.platform.name}|{device.name}|{device.int_ptr}"
    if key not in _contexts:
        _contexts[key] = cl.Context([device])
    return _contexts[key]


# ---- the probe ---------------------------------------------------------------------------------------

def probe_program(device):
    """The probe's `Program` for *device*: the Bernstein isolator at degree 4 and the probe kernel,
    at the device's lane width, in double where the device has it.

    >>> probe_program(context_for(None).devices[0]).solver_degrees()
    [4]
    """
    from .program import Program, lanes_for

    shim = SimpleNamespace(devices=[device])
    precision = "double" if device.double_fp_config else "float"
    return Program(precision, lanes_for(shim, precision), solver="bernstein", degrees=(4,),
                   platform=_platform_key(device), entry=PROBE_KERNEL)


def probe_key(device) -> str:
    """What a probe's result is remembered by: the platform, the device's name, its driver and OpenCL
    versions, algcl's version and the probe program's content hash."""
    from .version import __version__

    made = (device.int_ptr, PROBE_KERNEL)
    if made not in _probe_hashes:
        _probe_hashes[made] = probe_program(device).key()[:16]
    fields = [device.platform.name, device.name, device.driver_version, device.version,
              f"algcl {__version__}", _probe_hashes[made]]
    return "|".join(f.strip() for f in fields)


def _cache_name(key: str) -> str:
    return hashlib.sha256(key.encode()).hexdigest()[:32]


def remembered(device) -> Probe | None:
    """What an earlier probe of *device* found, in this process or in the cache; None if nothing."""
    key = probe_key(device)
    if key in _probed:
        return _probed[key]
    entry = cache.load("probe", _cache_name(key))
    if entry is None or entry.get("key") != key or entry.get("state") not in ("works", "cannot build"):
        return None
    _probed[key] = Probe(entry["state"], entry.get("reason", ""))
    return _probed[key]


def probe(device) -> Probe:
    """Whether *device* builds and runs algcl's programs: the probe program (`probe_program`) built
    and run once on one row. Remembered by `probe_key`, in this process and in the cache folder
    (``ALGCL_CACHE_DIR``, else ``$XDG_CACHE_HOME/algcl`` or ``~/.cache/algcl``; one without write
    access means probing in each process). A "fails" result (no context, a failed run) may be
    passing, so it is kept in this process only.

    >>> probe(context_for(None).devices[0])
    Probe(state='works', reason='')
    """
    found = remembered(device)
    if found is not None:
        return found
    key = probe_key(device)
    found = _run_probe(device)
    _probed[key] = found
    if found.state != "fails":
        cache.store("probe", _cache_name(key), {"key": key, "state": found.state, "reason": found.reason})
    return found


def _run_probe(device) -> Probe:
    import numpy as np

    from .program import build, kernel

    cl = _cl()
    try:
        context = _context(device)
    except cl.Error as exc:
        return Probe("fails", f"no OpenCL context: {_first_line(str(exc))}")
    program = probe_program(device)
    try:
        built = build(context, program)
    except AlgclError as exc:
        _remove_saved_source(str(exc))
        return Probe("cannot build", build_failure_reason(str(exc)))
    dtype = np.float64 if program.precision == "double" else np.float32
    coefficients = np.polynomial.polynomial.polyfromroots(PROBE_ROOTS).astype(dtype)
    out = np.zeros(program.lanes, dtype)
    try:
        queue = cl.CommandQueue(context)
        mf = cl.mem_flags
        a = cl.Buffer(context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=coefficients)
        result = cl.Buffer(context, mf.WRITE_ONLY, out.nbytes)
        kernel(built, "algcl_probe")(queue, (1,), None, a, result)
        cl.enqueue_copy(queue, out, result)
        queue.finish()
    except cl.Error as exc:
        return Probe("fails", f"the probe kernel did not run: {_first_line(str(exc))}")
    if not np.all(np.abs(out - PROBE_ROOTS[0]) <= PROBE_TOLERANCE):
        return Probe("fails", f"the probe found the root {out.tolist()} where it is {PROBE_ROOTS[0]}")
    return Probe("works")


def _first_line(text: str) -> str:
    return next((line.strip() for line in text.splitlines() if line.strip()), "")[:200]


def build_failure_reason(message: str) -> str:
    """The first error line of a failed build's message (the build log within it), without the
    source position compilers put around it; the message's first line where no line says "error".

    >>> build_failure_reason("clBuildProgram failed\\n\\nBuild on <dev>:\\n\\n"
    ...                      "error: unknown target CPU 'generic'\\nnote: valid target CPU values are: ...")
    "error: unknown target CPU 'generic'"
    >>> build_failure_reason("error: /tmp/tempfile_x.cl:601:29: use of undeclared identifier 'q'")
    "error: use of undeclared identifier 'q'"
    >>> build_failure_reason("1:600:29: error: use of undeclared identifier 'q'")
    "error: use of undeclared identifier 'q'"
    """
    for line in message.splitlines():
        if line.startswith("the OpenCL build failed"):  # algcl.program.build's own first line
            continue
        m = re.search(r"\berror\b\s*:\s*(.*)", line, flags=re.IGNORECASE)
        if m:
            # PoCL writes "error: FILE:LINE:COL: what", clang "FILE:LINE:COL: error: what", and an
            # error without a place "error: <invalid loc>: what".
            what = re.sub(r"^(<invalid loc>|\S+:\d+:\d+):\s*", "", m.group(1).strip())
            return f"error: {what}"[:200]
    return _first_line(message)


def _remove_saved_source(message: str) -> None:
    """A failed probe build leaves no source behind: algcl.program.build and pyopencl each save a
    failed build's source in the temporary folder and name it in the message."""
    for m in re.finditer(r"(?:the source is saved at|source saved as) (\S+?)\)?$", message, flags=re.M):
        path = Path(m.group(1))
        if path.parent == Path(tempfile.gettempdir()) and path.suffix == ".cl":
            try:
                path.unlink()
            except OSError:
                pass


_POCL_CPU = ("PoCL 3.0, which pip installs (pocl-binary-distribution, built on LLVM 14), cannot build for "
             "CPUs that LLVM 14 does not know: AMD's family 26 (Zen 5) and later, and any x86-64 family "
             "newer than 2022.")
_NEWER_POCL = ("a PoCL built on an LLVM that knows the CPU (for Zen 5, PoCL 7.0 or newer on LLVM 19.1 or "
               "newer): conda-forge's pocl, a distribution's pocl package where it is that new, or PoCL "
               "built from source. See docs/devices.md.")
_POCL_CPU_REMEDY = (f"{_POCL_CPU} Either use Intel's OpenCL CPU runtime, which runs on any x86-64 CPU, AMD's "
                    "included: pip install intel-opencl-rt intel-cmplr-lib-rt (algcl finds it by itself, as "
                    f"--device intel); or use {_NEWER_POCL}")
_POCL_CPU_INTEL_HERE = (f"{_POCL_CPU} Intel's OpenCL CPU runtime, which runs on any x86-64 CPU, is "
                        f"installed: --device intel. For PoCL on this CPU, use {_NEWER_POCL}")
_NONE_WORKS_REMEDY = ("Install an OpenCL implementation that runs on this machine: on x86-64, Intel's CPU "
                      "runtime (pip install intel-opencl-rt intel-cmplr-lib-rt). See docs/devices.md.")
_OTHER_REMEDY = ("Name another device with --device (see `algcl devices`), or update this device's "
                 "OpenCL driver. See docs/devices.md.")


def remedy(device, found: Probe, intel_here: bool | None = None) -> str:
    """What to do about a device whose probe failed, in one short paragraph; *intel_here* says
    whether Intel's CPU runtime is among the platforms (default: look).

    >>> class P: name = "Portable Computing Language"
    >>> class D: platform = P()
    >>> remedy(D(), Probe("cannot build", "error: unknown target CPU 'generic'"), False).split(",")[0]
    'PoCL 3.0'
    """
    if _platform_key(device) == "pocl" and "target cpu" in found.reason.lower():
        if intel_here is None:
            intel_here = any(_platform_key(e.device) == "intel" for e in _enumerate())
        return _POCL_CPU_INTEL_HERE if intel_here else _POCL_CPU_REMEDY
    return _OTHER_REMEDY
