"""Fixtures shared by the test modules: the OpenCL devices and packet widths tests run on.

``device`` is the device a test runs on, as ``Scene.render(device=...)``, ``Scene.intersect`` and
``algcl.device.context_for`` take it: None for the device algcl picks by default (PoCL's CPU device,
or ``PYOPENCL_CTX``), else a "P:D" index. ``ALGCL_TEST_DEVICES`` chooses others: ``all`` for every
OpenCL device present, ``working`` for every device whose probe program builds and runs (as
``algcl devices --probe`` finds), or a comma-separated list of "P:D" indices (as ``algcl devices``
shows them) and parts of device or platform names (``pocl,intel``), each naming every device it
matches.

``lanes`` is the rays per work-item a test's intersections trace (1, 2, 4, 8 or 16; None: the
device's own choice, `algcl.program.lanes_for`); ``packet_width`` is a width above 1 that a test
compares with one ray a work-item. ``ALGCL_TEST_LANES`` chooses them: ``all`` (1, 2, 4, 8, 16) or a
comma-separated list of widths and ``auto`` (the device's choice); ``packet_width`` takes the widths
above 1 of it; the widths it names are all in the fast subset. Unset: ``lanes`` is 1 and auto,
``packet_width`` 2, 4, 8 and 16.

The three are module-scoped parameters, so pytest runs a module's tests grouped by device and
width without moving tests between modules (module fixtures such as a shared study are made once).

``pytest -m "not slow"`` is the fast subset: the tests and parameters marked slow left out (those
that build many programs, run many processes or long studies; of ``lanes`` only 1 and of
``packet_width`` only 4 are in it).
"""

from __future__ import annotations

import os

import pytest

# The session builds each of its programs once, so it keeps no program binaries (algcl.cache's
# ALGCL_NO_BINARIES): PoCL gives a binary only after compiling every kernel of the program once more,
# which costs more than the build itself (docs/performance.md). tests/test_cli_speed.py's processes
# keep and load binaries, as a render does by default. ALGCL_NO_BINARIES=0 keeps them here too.
os.environ.setdefault("ALGCL_NO_BINARIES", "1")
# Renders that name no width trace the device's preferred vector width (algcl.program.lanes_for's
# ALGCL_LANES): Intel's CPU runtime builds its default of 16 rays a work-item several times slower
# than one ray (docs/performance.md, "Lanes on Intel's CPU runtime"), and the session builds hundreds
# of programs. .ci/run's device stage sets ALGCL_LANES=auto, every device's own default, and names
# every width besides; ALGCL_LANES=auto here does the same for this session.
os.environ.setdefault("ALGCL_LANES", "preferred")
# No test's command is sent to an `algcl serve` the machine may run (tests/test_server.py starts its own).
os.environ["ALGCL_NO_SERVER"] = "1"

WIDTHS = (1, 2, 4, 8, 16)  # every packet width a program may trace (algcl.program.TILES)
# In the fast subset: the packet width compared with one ray, and the lanes of the certified suite.
FAST_PACKET_WIDTHS = (4,)
FAST_LANES = (1,)


def _all_devices(working: bool = False) -> list[tuple[str, str]]:
    """("P:D", what a name matches against) for every OpenCL device, as algcl numbers them
    (`algcl.device.list_devices`): the device's name, its platform's and its OpenCL version, which
    names the implementation ("PoCL"). With *working*, only the devices whose probe works."""
    from algcl.device import list_devices
    from algcl.errors import AlgclError

    try:
        found = list_devices(probe_all=working)
    except AlgclError:  # no OpenCL platform at all
        return []
    return [(d.index, f"{d.name} on {d.platform} ({d.opencl_version})") for d in found
            if not working or d.state == "works"]


def _devices() -> list:
    """The ``device`` fixture's parameters, from ``ALGCL_TEST_DEVICES``."""
    spec = os.environ.get("ALGCL_TEST_DEVICES", "").strip()
    if not spec:
        return [pytest.param(None, id="default-device")]
    present = _all_devices(working=spec.lower() == "working")
    if spec.lower() in ("all", "working"):
        chosen = present
    else:
        chosen = []
        for word in (w.strip() for w in spec.split(",") if w.strip()):
            index = f"{word}:0" if word.isdigit() else word
            matches = [(i, n) for i, n in present if i == index or word.lower() in n.lower()]
            if not matches:
                known = "; ".join(f"{i} {n}" for i, n in present) or "none"
                raise pytest.UsageError(f"ALGCL_TEST_DEVICES: no OpenCL device matches '{word}' "
                                        f"(devices: {known})")
            chosen += [m for m in matches if m not in chosen]
    if not chosen:
        raise pytest.UsageError(f"ALGCL_TEST_DEVICES={spec}: no such OpenCL device is present")
    return [pytest.param(index, id=f"cl{index}") for index, _ in chosen]


def _widths() -> list[int | None] | None:
    """The widths ``ALGCL_TEST_LANES`` names (None for auto), or None when it is unset."""
    spec = os.environ.get("ALGCL_TEST_LANES", "").strip().lower()
    if not spec:
        return None
    if spec == "all":
        return list(WIDTHS)
    out = []
    for word in (w.strip() for w in spec.split(",") if w.strip()):
        if word == "auto":
            value = None
        elif word.isdigit() and int(word) in WIDTHS:
            value = int(word)
        else:
            raise pytest.UsageError(f"ALGCL_TEST_LANES: '{word}' is not a packet width "
                                    f"({', '.join(map(str, WIDTHS))}, auto or all)")
        if value not in out:
            out.append(value)
    return out


def _lane_id(width: int | None) -> str:
    return "lanes-auto" if width is None else f"lanes{width}"


def _lanes() -> list:
    """Widths ALGCL_TEST_LANES names are all in the fast subset; by default only FAST_LANES."""
    widths, fast = _widths(), FAST_LANES
    if widths is None:
        widths = [1, None]
    else:
        fast = widths
    return [pytest.param(w, id=_lane_id(w), marks=[] if w in fast else [pytest.mark.slow]) for w in widths]


def _packet_widths() -> list:
    widths, fast = _widths(), FAST_PACKET_WIDTHS
    if widths is None:
        widths = WIDTHS
    else:
        fast = widths
    widths = [w for w in widths if w is not None and w > 1]
    return [pytest.param(w, id=_lane_id(w), marks=[] if w in fast else [pytest.mark.slow]) for w in widths]


@pytest.fixture(scope="module", params=_devices())
def device(request):
    """The OpenCL device to run on: None (algcl's default) or a "P:D" index."""
    return request.param


@pytest.fixture(scope="module", params=_lanes())
def lanes(request):
    """Rays per work-item: 1, 2, 4, 8, 16, or None for the device's own choice."""
    return request.param


@pytest.fixture(scope="module", params=_packet_widths())
def packet_width(request):
    """A packet width above 1, to compare with one ray per work-item."""
    return request.param


@pytest.fixture(scope="module")
def context(device):
    """The device's (cached) OpenCL context, for programs a test builds itself."""
    from algcl.device import context_for

    return context_for(device)


@pytest.fixture
def needs_double(context):
    """Skips the test on a device without double precision."""
    from algcl.program import device_has_double

    if not device_has_double(context):
        pytest.skip(f"the device '{context.devices[0].name.strip()}' has no double precision")


@pytest.fixture
def cxx():
    """The C++ compiler algcl.opcount builds with; skips the test where there is none."""
    from algcl.opcount import compiler

    found = compiler()
    if found is None:
        pytest.skip("no C++ compiler (c++, g++, clang++ or $CXX): algcl.opcount cannot count")
    return found


@pytest.fixture
def device_lanes(context):
    """The rays per work-item a render on the device traces by default, per precision it has,
    worked out here apart from algcl.program.lanes_for: the largest power of two up to the device's
    preferred vector width for the precision (on Intel's CPU runtime, twice its native width, unless
    ALGCL_LANES says ``preferred``; a width it names), at most 16."""
    from algcl.program import device_has_double

    dev = context.devices[0]
    setting = os.environ.get("ALGCL_LANES", "auto")
    if setting.isdigit():
        return dict.fromkeys(["float", "double"] if device_has_double(context) else ["float"], int(setting))
    if setting == "auto" and "intel" in dev.platform.name.lower() and dev.type & 2:  # CL_DEVICE_TYPE_CPU
        widths = {"float": 2 * dev.native_vector_width_float, "double": 2 * dev.native_vector_width_double}
    else:
        widths = {"float": dev.preferred_vector_width_float, "double": dev.preferred_vector_width_double}
    if not device_has_double(context):
        del widths["double"]
    return {p: min(16, 1 << (max(int(w), 1).bit_length() - 1)) for p, w in widths.items()}


@pytest.fixture
def launches(monkeypatch):
    """(global size, work-group size) of each kernel launched through
    pyopencl.enqueue_nd_range_kernel (renders launch that way), recorded while the launches go
    ahead; the work-group size is None where the launch leaves it to the device."""
    import pyopencl as cl

    enqueue, seen = cl.enqueue_nd_range_kernel, []

    def recorded(queue, kernel, global_size, local_size=None, *args, **kwargs):
        seen.append((tuple(global_size), None if local_size is None else tuple(local_size)))
        return enqueue(queue, kernel, global_size, local_size, *args, **kwargs)

    monkeypatch.setattr(cl, "enqueue_nd_range_kernel", recorded)
    return seen


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist's ``--dist loadgroup`` (the README's test command), a worker runs a test
    file's tests on one device together, so that the module's fixtures and the programs its tests
    share are made once: each test goes in the group of its file and its ``device`` parameter."""
    if not config.pluginmanager.hasplugin("xdist"):
        return
    for item in items:
        params = getattr(item, "callspec", None)
        device = params.params.get("device") if params is not None else None
        item.add_marker(pytest.mark.xdist_group(item.path.name + (f"@{device}" if device else "")))


# `-n auto`'s workers: one a core, at most this many. The longest group (test_certified.py on one
# device) takes about a quarter of a one-worker session, so more workers than this finish no sooner,
# and each holds its built programs and starts a PoCL thread a core.
MAX_TEST_WORKERS = 6


@pytest.hookimpl(tryfirst=True, optionalhook=True)
def pytest_xdist_auto_num_workers(config):
    """Workers for ``-n auto``: the cores this process may run on, at most `MAX_TEST_WORKERS`;
    PYTEST_XDIST_AUTO_NUM_WORKERS, where set, decides instead (pytest-xdist's own rule)."""
    if os.environ.get("PYTEST_XDIST_AUTO_NUM_WORKERS"):
        return None
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return max(1, min(cores, MAX_TEST_WORKERS))
