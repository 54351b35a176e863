"""``algcl bench``: benchmark OpenCL devices on a fixed suite of surfaces.

Each thread count runs in its own process, so that the CPU device's thread cap
(`algcl.device.THREAD_VARIABLES`: PoCL's and Intel's runtime's) and a fresh, empty PoCL kernel cache (for
"cold" build times) are in force from the start. Within a process, for every device x solver x
precision x surface: build the program cold (empty cache) and warm (from PoCL's cache, in a new
context), time the first launch, then render the frame several times and report the median, min and
max. Precisions alternate inside each round so they are compared side by side on a noisy machine.

>>> rows = run_suite(["sphere"], size=16, runs=1, precisions=["float"])
>>> rows[0]["surface"], rows[0]["solver"], rows[0]["mrays_s"] > 0
('sphere', 'closed', True)
"""

from __future__ import annotations

import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from types import SimpleNamespace

import numpy as np

from .errors import AlgclError
from .rays import clipped_camera_rays
from .scene import Scene
from .sources import chebyshev_surface as chebyshev_surface
from .sources import named_source

SUITE = ["steiner", "kummer", "cusp", "barth-sextic", "endrass-octic", "chmutov-dodecic"]
POCL_VARIABLES = ("POCL_MAX_PTHREAD_COUNT", "POCL_CPU_MAX_CU_COUNT", "POCL_CACHE_DIR",
                  "POCL_KERNEL_CACHE", "POCL_WORK_GROUP_METHOD", "POCL_AFFINITY", "POCL_DEVICES")

# Peak arithmetic: independent chains of multiply-adds, vectorised (2 flops each). Written as
# x * a + b, not fma(): PoCL's fma() builtin is several times slower and would understate the peak.
# The FMA chains of `peak_gflops`, on the lane types: four independent chains a work-item.
_PEAK_ENTRY = """
__kernel void peak(__global real *out, real a, real b, int rounds)
{
    realW x0 = (realW)(get_global_id(0)), x1 = x0 + (real)1, x2 = x0 + (real)2, x3 = x0 + (real)3;
    for (int i = 0; i < rounds; ++i) {
        x0 = x0 * a + b; x1 = x1 * a + b; x2 = x2 * a + b; x3 = x3 * a + b;
        x0 = x0 * a + b; x1 = x1 * a + b; x2 = x2 * a + b; x3 = x3 * a + b;
    }
    const realW s = x0 + x1 + x2 + x3;
    out[get_global_id(0)] = LANE(s, 0) + LANE(s, LANES - 1);
}
"""


# A median frame under this is too short to time: launch overhead and the timer's steps dominate.
SHORT_FRAME_S = 0.005


def device_facts(device: str | None = None) -> dict:
    """The device's name, compute units, OpenCL and driver versions, and the PoCL settings in force."""
    from .device import context_for

    dev = context_for(device).devices[0]
    return {"device": dev.name.strip(), "platform": dev.platform.name.strip(),
            "platform_version": dev.platform.version.strip(), "opencl": dev.version.strip(),
            "driver": dev.driver_version.strip(), "compute_units": dev.max_compute_units,
            "pocl_env": {k: os.environ[k] for k in POCL_VARIABLES if k in os.environ}}


def run_header(device: str | None = None, detail: str = "") -> str:
    """One line for the top of a benchmark's output: date, device, driver, Python, and *detail*."""
    import platform

    from .device import context_for

    dev = context_for(device).devices[0]
    return (f"# {time.strftime('%Y-%m-%d')}, {dev.name.strip()} ({dev.max_compute_units} compute units, "
            f"{dev.platform.name.strip()} {dev.driver_version}), Python {platform.python_version()}"
            + (f", {detail}" if detail else ""))


def peak_gflops(device=None, precision: str = "float") -> float:
    """The device's measured arithmetic throughput (FMA chains), GFLOP/s, median of 3."""
    import pyopencl as cl

    from .device import context_for
    from .program import Program, build, platform_of

    context = context_for(device)
    width = 4 if precision == "double" else 8
    program = Program(precision, width, solver=None, platform=platform_of(context), entry=_PEAK_ENTRY)
    knl = cl.Kernel(build(context, program), "peak")
    queue = cl.CommandQueue(context)
    dtype = np.float64 if precision == "double" else np.float32
    items, rounds = 1 << 14, 2000
    out = cl.Buffer(context, cl.mem_flags.WRITE_ONLY, items * np.dtype(dtype).itemsize)
    knl.set_args(out, dtype(0.999), dtype(1e-3), np.int32(rounds))
    times = []
    for _ in range(4):
        start = time.perf_counter()
        cl.enqueue_nd_range_kernel(queue, knl, (items,), None)
        queue.finish()
        times.append(time.perf_counter() - start)
    flops = items * rounds * 8 * width * 2
    return flops / statistics.median(times[1:]) / 1e9


def scene_named(name: str) -> Scene:
    """The `Scene` of a suite entry: a path, a shipped surface's name or ``chebyshev-K``
    (`algcl.sources.named_source`).

    >>> scene_named("chebyshev-6").surface.degree, scene_named("kummer").surface.degree
    (6, 4)
    """
    return Scene(named_source(name))


def solver_operations(scene: Scene, solver: str, precision: str, device: str | None = None,
                      size: int = 128) -> tuple[float | None, float]:
    """The arithmetic operations per ray of the solver, counted (`algcl.opcount`) on the
    coefficients of the render's own clipped rays at size x size (None without a C++ compiler),
    and the fraction of pixels whose ray reaches a solver (the others miss the clip sphere).

    >>> from algcl import load
    >>> ops, share = solver_operations(load("sphere"), "closed", "double", size=16)
    >>> ops > 0 and 0 < share <= 1
    True
    """
    from .opcount import compiler
    from .opcount import solver_operations as counted

    o, d = clipped_camera_rays(scene, size)
    share = len(o) / (size * size)
    if compiler() is None:
        return None, share
    total = 0.0
    for part, degree in enumerate(scene.surface.part_degrees):
        a = scene.coefficients(o, d, part=part, precision=precision, device=device)
        total += counted(solver, degree, precision, a)[0]
    return total, share


def check_suite(surfaces: list[str], solvers: Sequence[str] | None,
                precisions: Sequence[str] = ("float", "double"), size: int = 1, runs: int = 1,
                known_precisions: Sequence[str] = ("float", "double")) -> None:
    """Fail before any work on what a run over these surfaces cannot do: an unknown surface, solver
    or precision, a size or run count below 1, or a solver that handles none of the surfaces'
    degrees (one that handles some of them skips the others)."""
    from .program import SOLVERS, solver_for

    if runs < 1 or size < 1:
        raise AlgclError("--runs and --size must be at least 1")
    for p in precisions:
        if p not in known_precisions:
            raise AlgclError(f"unknown precision '{p}' (known: {', '.join(known_precisions)})")
    degrees = {name: scene_named(name).surface.max_part_degree for name in surfaces}
    for solver in solvers or ():
        if solver == "auto":
            continue
        solver_for(solver, 1)  # an unknown name
        if all(SOLVERS[solver] < d for d in degrees.values()):
            shown = ", ".join(f"{name}: {d}" for name, d in degrees.items())
            raise AlgclError(f"the {solver} solver handles degree <= {SOLVERS[solver]}; "
                             f"none of these surfaces is (degrees {shown})")


def run_suite(surfaces: list[str], size: int = 1024, runs: int = 5, solvers: Sequence[str] = ("auto",),
              precisions: Sequence[str] = ("float", "double"), device: str | None = None) -> list[dict]:
    """One row per surface x solver x precision: build times, first launch, frame times."""
    from .program import SOLVERS

    if runs < 1 or size < 1:
        raise AlgclError("--runs and --size must be at least 1")
    facts = device_facts(device)
    rows = []
    for name in surfaces:
        scene = scene_named(name)
        for solver in solvers:
            if solver != "auto" and SOLVERS.get(solver, 0) < scene.surface.max_part_degree:
                continue
            entries = {}
            for precision in precisions:
                entries[precision] = _prepared(scene, solver, precision, device, size)
                if "error" in entries[precision]:
                    raise AlgclError(f"{name}, {solver} solver, {precision}: {entries[precision]['error']}")
            for _ in range(runs):
                for precision in precisions:
                    img = scene.render(size, size, solver=solver, precision=precision, device=device)
                    entries[precision]["times"].append(float(img.metadata["render_seconds"]))
            for precision, e in entries.items():
                med = statistics.median(e["times"])
                counts = scene.surface.counts["coefficients"]["after"]
                solver_ops, solved_share = solver_operations(scene, e["solver"], precision, device)
                rows.append({
                    "surface": name, "degree": scene.surface.degree, "solver": e["solver"],
                    "precision": precision, "size": size, "runs": runs,
                    "median_s": med, "min_s": min(e["times"]), "max_s": max(e["times"]),
                    "mrays_s": size * size / med / 1e6,
                    "mrays_s_min": size * size / max(e["times"]) / 1e6,
                    "mrays_s_max": size * size / min(e["times"]) / 1e6,
                    "build_cold_s": e["build_cold_s"], "build_warm_s": e["build_warm_s"],
                    "first_frame_s": e["first_frame_s"], "coefficient_ops": counts,
                    "solver_ops": solver_ops, "solved_share": solved_share,
                    "threads": int(os.environ.get("POCL_MAX_PTHREAD_COUNT", "0")) or None,
                    "device": facts["device"], "compute_units": facts["compute_units"],
                })
    return rows


def table(rows: list[dict], peaks: dict | None = None) -> str:
    """The rows as a markdown table, with a roofline when peaks are known: the arithmetic of a ray
    that reaches a solver (the compiler's coefficient operations plus the solver's counted ones,
    `solver_operations`; "?" where they could not be counted), times the share of pixels whose
    ray does (the others miss the clip sphere), against the measured peak gives the rate the
    device could reach at most; the last column is how much of it the kernel gets. Camera,
    clipping and shading arithmetic are not counted."""
    head = ("| surface | deg | solver | precision | threads | Mrays/s (median) | min | max | ms/frame | "
            "build cold s | warm s | first frame s | ops/solved ray (coeff + solver) | pixels solved | "
            "bound Mrays/s (% reached) |")
    lines = [head, "|" + " --- |" * 15]
    for r in rows:
        solver_ops = r.get("solver_ops")
        per_ray = r["coefficient_ops"] + (solver_ops or 0)
        ops = r["solved_share"] * per_ray
        peak = (peaks or {}).get(r["precision"])
        bound = f"{peak * 1e3 / ops:.0f} ({100 * r['mrays_s'] * ops / (peak * 1e3):.1f}%)" if peak else "-"
        counted = f"{solver_ops:.0f}" if solver_ops is not None else "?"
        lines.append(
            f"| {r['surface']} | {r['degree']} | {r['solver']} | {r['precision']} | "
            f"{r['threads'] or 'all'} | "
            f"{r['mrays_s']:.2f} | {r['mrays_s_min']:.2f} | {r['mrays_s_max']:.2f} | "
            f"{1e3 * r['median_s']:.1f} | {r['build_cold_s']:.2f} | {r['build_warm_s']:.2f} | "
            f"{r['first_frame_s']:.2f} | {per_ray:.0f} ({r['coefficient_ops']} + {counted}) | "
            f"{r['solved_share']:.0%} | {bound} |")
    return "\n".join(lines)


def _worker(args: dict, function: str = "run_suite") -> list[dict]:
    """Run `run_suite` (or another function of this module named by *function*) on *args* in a child
    process with its own PoCL settings and empty build caches; returns its rows."""
    env = dict(os.environ)
    env["ALGCL_NO_CACHE"] = "1"
    if args.get("threads"):
        from .device import THREAD_VARIABLES

        env.update(dict.fromkeys(THREAD_VARIABLES, str(args["threads"])))
    code = (f"import json, sys; from algcl.bench import {function}; a = json.loads(sys.argv[1]); "
            f"a.pop('threads', None); print(json.dumps({function}(**a)))")
    # Surface files by absolute path, and the child in a neutral folder: run from a checkout, the
    # checkout's own (uninstalled) algcl/ would otherwise shadow the installed package.
    args = {**args, "surfaces": [os.path.abspath(s) if os.path.exists(s) else s for s in args["surfaces"]]}
    # Cold builds: PoCL's cache and pyopencl's binary cache (which serves the implementations that
    # keep none of their own, Intel's runtime among them; it lives under XDG_CACHE_HOME) both empty.
    with tempfile.TemporaryDirectory(prefix="algcl-bench-pocl-") as cache:
        env["POCL_CACHE_DIR"] = cache
        env["XDG_CACHE_HOME"] = os.path.join(cache, "xdg")
        proc = subprocess.run([sys.executable, "-c", code, json.dumps(args)], env=env, capture_output=True,
                              text=True, cwd=tempfile.gettempdir())
    if proc.returncode != 0:
        lines = proc.stderr.strip().splitlines()
        last = lines[-1] if lines else f"exit status {proc.returncode}, nothing on stderr"
        raise AlgclError(f"a benchmark process failed: {last.removeprefix('algcl.errors.AlgclError: ')}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def bench(surfaces: Sequence[str] | None = None, size: int = 1024, runs: int = 5,
          solvers: Sequence[str] = ("auto",), precisions: Sequence[str] = ("float", "double"),
          device: str | None = None, threads: Sequence[int | None] = (None,), degree_sweep: bool = False,
          resolution_sweep: bool = False) -> dict:
    """The whole benchmark: device facts, peaks, the suite per thread count, optional sweeps.

    >>> result = bench(["sphere"], size=16, runs=1, precisions=["float"])
    >>> result["rows"][0]["surface"], result["rows"][0]["mrays_s"] > 0
    ('sphere', True)
    """
    check_suite(list(surfaces or SUITE), solvers, precisions, size, runs)
    facts = device_facts(device)
    result = {"date": time.strftime("%Y-%m-%d %H:%M"), "facts": facts,
              "peak_gflops": {p: peak_gflops(device, p) for p in precisions}, "rows": []}
    for t in threads:
        result["rows"] += _worker({"surfaces": list(surfaces or SUITE), "size": size, "runs": runs,
                                   "solvers": list(solvers), "precisions": list(precisions),
                                   "device": device, "threads": t})
    if degree_sweep:
        result["degree_sweep"] = _worker({"surfaces": [f"chebyshev-{k}" for k in range(2, 17)],
                                          "size": min(size, 256), "runs": max(1, runs // 2),
                                          "solvers": ["descartes"], "precisions": ["double"],
                                          "device": device, "threads": None})
    if resolution_sweep:
        result["resolution_sweep"] = sum((_worker({"surfaces": ["kummer"], "size": s, "runs": runs,
                                                   "solvers": ["auto"], "precisions": ["double"],
                                                   "device": device, "threads": None})
                                          for s in (128, 256, 512, 1024, 2048)), [])
    return result


def report(result: dict) -> str:
    """The benchmark result as markdown: facts, peaks, the suite table, and the sweeps."""
    f = result["facts"]
    lines = [f"# algcl bench, {result['date']}",
             f"device: {f['device']} ({f['platform']}, {f['platform_version']}); "
             f"OpenCL {f['opencl'].removeprefix('OpenCL ')}; "
             f"driver {f['driver']}; {f['compute_units']} compute units; PoCL settings: "
             f"{f['pocl_env'] or 'none'}",
             "measured peak: " + ", ".join(f"{p} {v:.1f} GFLOP/s" for p, v in result["peak_gflops"].items()),
             "", table(result["rows"], result["peak_gflops"])]
    short = [r for r in result["rows"] if r["median_s"] < SHORT_FRAME_S]
    if short:
        shortest = 1e3 * min(r["median_s"] for r in short)
        lines += ["", f"note: {len(short)} of {len(result['rows'])} cases take under "
                  f"{1e3 * SHORT_FRAME_S:g} ms a frame (the shortest {shortest:.2f} ms): a frame too short "
                  "to time well, its figures are mostly launch overhead and timer steps; use a larger --size"]
    if "degree_sweep" in result:
        lines += ["", "Degree sweep (T_k(x) + T_k(y) + T_k(z), descartes, double):", "",
                  "| degree | ns/ray | Mrays/s |", "| --- | --- | --- |"]
        lines += [f"| {r['degree']} | {1e3 / r['mrays_s']:.0f} | {r['mrays_s']:.2f} |"
                  for r in result["degree_sweep"]]
    if "resolution_sweep" in result:
        lines += ["", "Resolution sweep (kummer, double):", "", "| size | ms/frame | Mrays/s |",
                  "| --- | --- | --- |"]
        lines += [f"| {r['size']} | {1e3 * r['median_s']:.1f} | {r['mrays_s']:.2f} |"
                  for r in result["resolution_sweep"]]
    return "\n".join(lines)


def parse_threads(text: str) -> list[int]:
    """``1,2,4`` -> [1, 2, 4], with a clear error for anything else.

    >>> parse_threads("1,2")
    [1, 2]
    """
    try:
        values = [int(v) for v in text.split(",")]
    except ValueError:
        values = []
    if not values or min(values) < 1 or not all(math.isfinite(v) for v in values):
        raise AlgclError(f"--threads takes whole numbers like 1,2,4, not '{text}'")
    return values


# ---- devices side by side ------------------------------------------------------------------------------

# What ``--device all`` runs by default: the suite and the degree-16 surface, at a size that keeps a
# run of two devices within a few minutes on two cores.
DEVICE_SUITE = [*SUITE, "chmutov-16"]
DEVICE_SIZE = 512
PEAK_ROUNDS = 3  # rounds of `peak_gflops` per device and precision (each the median of 3 launches)


def _failure(exc: Exception) -> str:
    """An AlgclError's or OpenCL error's message in one line, for a row that could not be measured."""
    from .device import build_failure_reason

    return build_failure_reason(str(exc)) if "build failed" in str(exc) else " ".join(str(exc).split())[:300]


def _prepared(scene: Scene, solver: str, precision: str, device: str, size: int) -> dict:
    """A case's builds and first frame on *device*: the build cold (the program's first, with its
    first 8x8 frame), warm (the same program in a new context, from the implementation's or
    pyopencl's cache) and the first frame at *size*; the reason where it cannot be measured."""
    import pyopencl as cl

    from .device import context_for
    from .program import build

    try:
        start = time.perf_counter()
        first = scene.render(8, 8, solver=solver, precision=precision, device=device)
        cold = time.perf_counter() - start
        program = scene.render_program(solver=solver, precision=precision, device=device)
        fresh = cl.Context(context_for(device).devices)
        start = time.perf_counter()
        build(fresh, program)
        warm = time.perf_counter() - start
        start = time.perf_counter()
        scene.render(size, size, solver=solver, precision=precision, device=device)
        first_frame = time.perf_counter() - start
    except (AlgclError, cl.Error) as exc:
        return {"error": _failure(exc)}
    return {"solver": first.metadata["solver"], "lanes": int(first.metadata["lanes"]),
            "build_cold_s": cold, "build_warm_s": warm, "first_frame_s": first_frame, "times": []}


def _ratios(mine: list[float], first: list[float]) -> float:
    """The median over the rounds of mine / first, round by round (both measured in each round)."""
    return statistics.median(a / b for a, b in zip(mine, first))


def run_devices(surfaces: list[str], size: int = DEVICE_SIZE, runs: int = 5,
                solvers: Sequence[str] = ("auto",), precisions: Sequence[str] = ("float", "double"),
                devices: Sequence[str] | None = None) -> list[dict]:
    """The devices side by side: rows of the arithmetic peak per precision and of the suite's
    measures per surface x solver x precision, one row per device, the devices interleaved round by
    round (A, B, A, B, ...) so that the machine's slow spells fall on all of them. Each row is
    compared with the first device (the reference) that measured the same case: ``ratio`` is the
    median of the per-round ratios (time / the reference's for renders, GFLOP/s / the reference's
    for the peak) and ``differing_pixels`` the pixels whose hit or miss differs from the reference's
    last frame. A case a device cannot build or run gives a row with its ``error``. *devices* are
    indices such as ``"0:0"``; by default the default device alone.

    >>> rows = run_devices(["sphere"], size=8, runs=1, precisions=["float"])
    >>> [(r["case"], r["ratio"]) for r in rows]
    [('peak', 1.0), ('render', 1.0)]
    """
    import pyopencl as cl

    from .device import default_device
    from .program import SOLVERS

    if devices is None:
        devices = [default_device().index]

    if runs < 1 or size < 1:
        raise AlgclError("--runs and --size must be at least 1")
    rows: list[dict] = []
    peaks = {(p, d): {"case": "peak", "precision": p, "device": d, "rounds": []}
             for p in precisions for d in devices}
    for _ in range(PEAK_ROUNDS):
        for precision in precisions:
            for d in devices:
                row = peaks[(precision, d)]
                if "error" not in row:
                    try:
                        row["rounds"].append(peak_gflops(d, precision))
                    except (AlgclError, cl.Error) as exc:
                        row["error"] = _failure(exc)
    for precision in precisions:
        measured = [r for d in devices if "error" not in (r := peaks[(precision, d)])]
        for r in measured:
            r["gflops"] = statistics.median(r["rounds"])
            r["reference"] = measured[0]["device"]
            r["ratio"] = _ratios(r["rounds"], measured[0]["rounds"])
        rows += [peaks[(precision, d)] for d in devices]
    peak_of = {(r["precision"], r["device"]): r.get("gflops") for r in rows}

    for name in surfaces:
        scene = scene_named(name)
        degree = scene.surface.max_part_degree
        for solver in solvers:
            if solver != "auto" and SOLVERS.get(solver, 0) < degree:
                continue
            cases = {(p, d): _prepared(scene, solver, p, d, size) for p in precisions for d in devices}
            last_hits: dict[tuple[str, str], np.ndarray] = {}
            for _ in range(runs):
                for precision in precisions:
                    for d in devices:
                        case = cases[(precision, d)]
                        if "error" in case:
                            continue
                        try:
                            img = scene.render(size, size, solver=solver, precision=precision, device=d)
                        except (AlgclError, cl.Error) as exc:
                            case.clear()
                            case["error"] = _failure(exc)
                            continue
                        case["times"].append(float(img.metadata["render_seconds"]))
                        last_hits[(precision, d)] = img.hits
            for precision in precisions:
                measured = [d for d in devices if "error" not in cases[(precision, d)]]
                solver_ops, solved_share = None, None
                if measured:
                    solved = cases[(precision, measured[0])]["solver"]
                    solver_ops, solved_share = solver_operations(scene, solved, precision, measured[0])
                for d in devices:
                    case = cases[(precision, d)]
                    row = {"case": "render", "surface": name, "degree": scene.surface.degree,
                           "solver": solver, "precision": precision, "size": size, "runs": runs, "device": d}
                    if "error" in case:
                        rows.append({**row, "error": case["error"]})
                        continue
                    ref = measured[0]
                    times, med = case["times"], statistics.median(case["times"])
                    ops = solved_share * (scene.surface.counts["coefficients"]["after"] + (solver_ops or 0))
                    peak = peak_of.get((precision, d))
                    rows.append({
                        **row, "solver": case["solver"], "lanes": case["lanes"], "median_s": med,
                        "min_s": min(times), "max_s": max(times), "times": times,
                        "mrays_s": size * size / med / 1e6, "build_cold_s": case["build_cold_s"],
                        "build_warm_s": case["build_warm_s"], "first_frame_s": case["first_frame_s"],
                        "coefficient_ops": scene.surface.counts["coefficients"]["after"],
                        "solver_ops": solver_ops, "solved_share": solved_share,
                        "bound_mrays_s": peak * 1e3 / ops if peak and ops else None,
                        "hit_pixels": int(last_hits[(precision, d)].sum()), "reference": ref,
                        "ratio": _ratios(times, cases[(precision, ref)]["times"]),
                        "differing_pixels": int((last_hits[(precision, d)]
                                                 != last_hits[(precision, ref)]).sum()),
                    })
    return rows


def machine() -> str:
    """This machine in one line: the CPU's model, the cores, the memory, the system and Python.

    >>> "Python" in machine()
    True
    """
    import platform

    model = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            model = next((line.split(":", 1)[1].strip() for line in f
                          if line.startswith("model name")), model)
    except OSError:
        pass
    try:
        memory = f", {os.sysconf('SC_PAGE_SIZE') * os.sysconf('SC_PHYS_PAGES') / 2**30:.0f} GiB"
    except (ValueError, OSError, AttributeError):
        memory = ""
    return (f"{model}, {os.cpu_count()} cores{memory}, {platform.system()} {platform.release()}, "
            f"Python {platform.python_version()}")


def commit() -> str | None:
    """The git commit of the algcl source that runs (``-dirty`` with uncommitted changes), or None
    where it is not a git checkout."""
    folder = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    try:
        proc = subprocess.run(["git", "-C", folder, "describe", "--always", "--dirty", "--abbrev=7"],
                              capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return proc.stdout.strip() or None if proc.returncode == 0 else None


def _load() -> float | None:
    """The 1-minute load average (how busy the machine is: cores' worth of runnable work), if known."""
    try:
        return os.getloadavg()[0]
    except (OSError, AttributeError):
        return None


def bench_devices(surfaces: Sequence[str] | None = None, size: int = DEVICE_SIZE, runs: int = 5,
                  solvers: Sequence[str] = ("auto",), precisions: Sequence[str] = ("float", "double"),
                  devices: str = "all", cold: bool = True, command: str | None = None) -> dict:
    """Every device *devices* names (``all``, or a list such as ``pocl,intel``: see
    `algcl.device.named_devices`) probed, and the ones that work measured side by side
    (`run_devices`); a device that fails its probe is listed with its reason. *cold* runs the
    measures in a child process with empty build caches (cold build times); without it they run
    in this process. Returns the date, commit, *command*, machine, devices and rows.

    >>> result = bench_devices(["sphere"], size=8, runs=1, precisions=["float"], cold=False)
    >>> sorted(result), "works" in [d["state"] for d in result["devices"]]  # doctest: +NORMALIZE_WHITESPACE
    (['command', 'commit', 'date', 'devices', 'load_average', 'machine', 'rows', 'seconds'], True)
    """
    from .device import named_devices

    surfaces = list(surfaces or DEVICE_SUITE)
    check_suite(surfaces, solvers, precisions, size, runs)
    found = named_devices(devices)
    working = [d.index for d in found if d.state == "works"]
    if not working:
        listed = "; ".join(f"{d.index} {d.name} ({d.platform}): {d.state}" for d in found)
        raise AlgclError(f"none of the devices '{devices}' names can run algcl's programs ({listed}); "
                         "`algcl devices` says what to do about each")
    args = {"surfaces": surfaces, "size": size, "runs": runs, "solvers": list(solvers),
            "precisions": list(precisions), "devices": working}
    # The commit of the code that runs: read before the run, which may last minutes.
    date, source, began, load = time.strftime("%Y-%m-%d %H:%M"), commit(), time.perf_counter(), _load()
    rows = _worker(args, "run_devices") if cold else run_devices(**args)
    return {"date": date, "commit": source, "command": command, "machine": machine(),
            "seconds": time.perf_counter() - began, "load_average": [load, _load()],
            "devices": [{"index": d.index, "name": d.name, "platform": d.platform, "opencl": d.opencl_version,
                         "driver": d.driver_version, "compute_units": d.compute_units, "double": d.double,
                         "state": d.state} for d in found],
            "rows": rows}


def _label(device: dict) -> str:
    """A device's column heading: its index and its implementation's key (pocl, intel, ...)."""
    from .program import platform_of

    platform = SimpleNamespace(name=device["platform"])
    return f"{device['index']} {platform_of(SimpleNamespace(devices=[SimpleNamespace(platform=platform)]))}"


def devices_table(result: dict) -> str:
    """A `bench_devices` result as markdown: the devices with their versions and states, then the
    peak, the renders (lanes, ms/frame, ratios to the first device, Mrays/s, the share of the
    arithmetic bound, differing pixels) and the builds, one column per working device and measure."""
    working = [d for d in result["devices"] if d["state"] == "works"]
    labels = {d["index"]: _label(d) for d in working}
    order = [d["index"] for d in working]
    first, others = order[0], order[1:]
    load = [f"{v:.1f}" for v in result["load_average"] if v is not None]
    lines = [f"# {result['command'] or 'algcl bench --device'}, {result['date']}, "
             f"commit {result['commit'] or 'unknown'}",
             f"machine: {result['machine']}; {result['seconds']:.0f} s"
             + (f"; load average {' to '.join(load)}" if load else ""), "",
             "| device | name | platform | OpenCL | driver | compute units | state |", "|" + " --- |" * 7]
    lines += [f"| {d['index']} | {d['name']} | {d['platform']} | {d['opencl']} | {d['driver']} | "
              f"{d['compute_units']} | {d['state']} |" for d in result["devices"]]

    def cells(values: dict, fmt) -> list[str]:
        return [fmt(values[i]) if values.get(i) is not None else "-" for i in order]

    def versus(rows: dict, key: str = "ratio", fmt: str = ".2f") -> list[str]:
        return [format(rows[i][key], fmt) if key in rows.get(i, {}) else "-" for i in others]

    by_case: dict[tuple, dict[str, dict]] = {}
    for r in result["rows"]:
        key = ("peak", r["precision"]) if r["case"] == "peak" else (
            r["surface"], r["degree"], r["precision"], r["size"])
        by_case.setdefault(key, {})[r["device"]] = r
    errors = [(labels.get(r["device"], r["device"]), r) for r in result["rows"] if "error" in r]

    lines += ["", "Arithmetic peak, GFLOP/s (FMA chains; x first: GFLOP/s over the first device's):", "",
              "| precision | " + " | ".join(labels[i] for i in order) +
              "".join(f" | {labels[i]} x {labels[first]}" for i in others) + " |",
              "|" + " --- |" * (1 + len(order) + len(others))]
    for key, rows in by_case.items():
        if key[0] == "peak":
            gflops = {i: r.get("gflops") for i, r in rows.items()}
            cols = cells(gflops, lambda v: f"{v:.1f}") + versus(rows)
            lines.append(f"| {key[1]} | " + " | ".join(cols) + " |")

    renders = {k: v for k, v in by_case.items() if k[0] != "peak"}
    size = next(iter(renders))[3] if renders else 0
    head = (["surface", "deg", "solver", "precision", "lanes"]
            + [f"ms/frame {labels[i]}" for i in order] + [f"{labels[i]} / {labels[first]}" for i in others]
            + [f"Mrays/s {labels[i]}" for i in order] + [f"% of bound {labels[i]}" for i in order]
            + [f"pixels differing {labels[i]}" for i in others])
    lines += ["", f"Renders at {size}x{size}, median of the rounds (lanes: rays a work-item, per device; "
              f"{len(others) and 'ratio: time over the first device, median of the rounds; '}"
              "pixels differing: hit or miss unlike the first device's):", "",
              "| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for (surface, degree, precision, _), rows in renders.items():
        ok = {i: r for i, r in rows.items() if "error" not in r}
        solver = next((r["solver"] for r in ok.values()), "-")
        lanes = ", ".join(str(ok[i]["lanes"]) if i in ok else "-" for i in order)
        lines.append("| " + " | ".join(
            [surface, str(degree), solver, precision, lanes]
            + cells({i: r.get("median_s") for i, r in ok.items()}, lambda v: f"{1e3 * v:.1f}") + versus(ok)
            + cells({i: r.get("mrays_s") for i, r in ok.items()}, lambda v: f"{v:.2f}")
            + [f"{100 * ok[i]['mrays_s'] / ok[i]['bound_mrays_s']:.1f}%"
               if ok.get(i, {}).get("bound_mrays_s") else "-" for i in order]
            + versus(ok, "differing_pixels", "d")) + " |")

    head = (["surface", "precision"] + [f"build cold s {labels[i]}" for i in order]
            + [f"warm s {labels[i]}" for i in order] + [f"first frame s {labels[i]}" for i in order])
    lines += ["", "Builds (cold: the program's first build and 8x8 frame; warm: the same program in a new "
              "context, from the implementation's or pyopencl's cache; first frame: the first at the size):",
              "", "| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for (surface, _, precision, _), rows in renders.items():
        ok = {i: r for i, r in rows.items() if "error" not in r}
        lines.append("| " + " | ".join(
            [surface, precision]
            + [c for key in ("build_cold_s", "build_warm_s", "first_frame_s")
               for c in cells({i: r[key] for i, r in ok.items()}, lambda v: f"{v:.2f}")]) + " |")
    if errors:
        lines += ["", "Not measured:", ""]
        lines += [f"* {label}: " + (f"{r['surface']} {r['precision']}" if r["case"] == "render"
                                    else f"peak {r['precision']}") + f": {r['error']}" for label, r in errors]
    failed = [d for d in result["devices"] if d["state"] != "works"]
    if failed:
        lines += ["", "Devices left out (their probe failed; `algcl devices` says what to do):", ""]
        lines += [f"* {d['index']} {d['name']} ({d['platform']}): {d['state']}" for d in failed]
    return "\n".join(lines)
