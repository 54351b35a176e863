"""What the `algcl render NAME --size 1024x1024 -o out.png` process spends its time on, stage by stage,
with algcl's and PoCL's caches warm; and the whole process against surf's.

    python benchmarks/cli.py                                   # the five surfaces, median of 5 rounds
    python benchmarks/cli.py --runs 3 --surfaces steiner kummer --json cli.json
    python benchmarks/cli.py --baseline /tmp/algcl-before      # also an older checkout's process
    python benchmarks/cli.py --baseline /tmp/algcl-before --processes-only --runs 15   # only the two

Each round runs, for each surface, taking turns:

* ``python -c pass``: the interpreter's start;
* a child process that goes through the command line's stages one at a time, timing each inside
  itself: ``import algcl``; ``import pyopencl`` and the device (`algcl.device.context_for` after
  `algcl.device.default_only`, as the command asks: the platforms, the context, the cached probe);
  ``algcl.load(NAME)`` (parse, the compiled surface from algcl's cache); the program build
  (`algcl.program.build`), once from algcl's binary cache (hit) and, in a second child, with the
  binary cache emptied (miss: the source build, from PoCL's own cache); the first ``Scene.render``
  at the size (the kernel's first launch) and a second one; and ``Image.save`` as PNG;
* the whole ``algcl render`` process, with the binary cache (hit) and without (miss), and with the
  hit writing a binary PPM instead of the PNG (surf's own output format: no compression), each in
  its own process (ALGCL_NO_SERVER); the same command as a user runs it, served by the server that
  the benchmark's first renders started (`peers.start_server`, stopped at the end); with
  --baseline, the same command run by the algcl of another checkout (``python -m algcl.cli`` in
  that folder) on the same caches, and by this checkout's the same way (``python -m``), one after
  the other in each round, with the median of the rounds' ratios (``/ baseline``); with
  --processes-only, those two alone;
* the stack's floor: a process that only imports numpy, pyopencl and OpenImageIO and lists the
  OpenCL platforms (`FLOOR`), the least any process on the libraries the design fixes takes;
* with surf installed (Debian's ``surf-alggeo-nox``): surf's whole process on the same surface,
  size and view, as benchmarks/peers.py draws it (its default root finder; threads = the cores).

Figures are medians over the rounds of wall-clock seconds. The miss children and processes use a
cache folder of their own holding the surface and the device probe (made by an untimed first run),
its program binaries removed before each run; PoCL's cache (POCL_CACHE_DIR) stays as it is.
Every child runs with bytecode caching on (PYTHONDONTWRITEBYTECODE removed), as a user's does.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

SURFACES = ["steiner", "kummer", "barth-sextic", "endrass-octic", "chmutov-16"]

# The child: the command line's stages, one at a time, each timed; prints one JSON line.
CHILD = r"""
import time
began = time.perf_counter()
import json, sys
t = {}
mark = time.perf_counter()
import algcl
t["import algcl"] = time.perf_counter() - mark
mark = time.perf_counter()
import pyopencl
from algcl.device import context_for, default_only
default_only()  # as `algcl render` without --device asks
context = context_for(None)
t["pyopencl + device"] = time.perf_counter() - mark
mark = time.perf_counter()
scene = algcl.load(sys.argv[1])
t["load surface"] = time.perf_counter() - mark
from algcl.program import build, build_counts
program = scene.render_program()
mark = time.perf_counter()
build(context, program)
t["build"] = time.perf_counter() - mark
size = int(sys.argv[2])
mark = time.perf_counter()
image = scene.render(size, size)
t["first frame"] = time.perf_counter() - mark
t["first frame, kernel"] = float(image.metadata["render_seconds"])
mark = time.perf_counter()
later = scene.render(size, size)
t["later frame"] = time.perf_counter() - mark
t["later frame, kernel"] = float(later.metadata["render_seconds"])
mark = time.perf_counter()
image.save(sys.argv[3])
t["write PNG"] = time.perf_counter() - mark
t["stages in all (child)"] = time.perf_counter() - began
print(json.dumps({"t": t, "counts": build_counts(), "sympy": "sympy" in sys.modules}))
"""

STAGES = ["python start", "import algcl", "pyopencl + device", "load surface", "build (binary cache hit)",
          "build (miss: source)", "first frame", "first frame, kernel", "later frame", "later frame, kernel",
          "write PNG", "stages in all (child)", "algcl render process (hit)", "algcl render process (miss)",
          "algcl render process (hit), PPM", "algcl render process, served",
          "python -m algcl.cli process (hit)", "baseline process", "stack floor process", "surf process",
          "algcl render (hit) / surf", "algcl render PPM / surf", "stack floor / surf",
          "algcl render served / surf", "python -m algcl.cli / baseline"]
# The least any process on algcl's stack takes: Python, the three libraries the design fixes
# (numpy, pyopencl, OpenImageIO) imported and the OpenCL platforms listed, nothing rendered.
FLOOR = "import numpy, pyopencl, OpenImageIO; pyopencl.get_platforms()"


def _environment(**extra: str) -> dict[str, str]:
    """The children's environment: this one's, with bytecode caching on (as a user's Python has it;
    PYTHONDONTWRITEBYTECODE would make every child compile algcl's modules again), every command in
    its own process (ALGCL_NO_SERVER: neither served nor starting a server) and *extra*."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return {**env, "ALGCL_NO_SERVER": "1", **extra}


def _wall(command: list[str], cwd: str, env: dict | None = None) -> tuple[float, str]:
    start = time.perf_counter()
    proc = subprocess.run(command, cwd=cwd, capture_output=True, text=True, env=env or _environment(),
                          timeout=600)
    elapsed = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(command)} failed ({proc.returncode}):\n{proc.stderr.strip()[-2000:]}")
    return elapsed, proc.stdout


def _clear_binaries(cache_dir: str) -> None:
    shutil.rmtree(os.path.join(cache_dir, "binaries"), ignore_errors=True)


def _surf_tool(name: str, size: int, work: str, threads: int):
    """A function timing surf's process on *name* as benchmarks/peers.py draws it, or the reason
    there is none."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import peers

    import algcl

    binary = peers.peers_available()["surf"]
    if binary is None:
        return "surf is not installed (apt-get install surf-alggeo-nox)"
    scene = algcl.load(name)
    view = peers.View(scene, size)
    poly = peers.exact_polynomial(scene)
    if max(sum(e) for e in poly) > peers.SURF_MAX_DEGREE or not view.look_at:
        return "surf cannot draw this surface or view"
    out, script = os.path.join(work, f"{name}-surf.ppm"), os.path.join(work, f"{name}-surf.pic")
    with open(script, "w") as f:
        f.write(peers.surf_script(peers.surf_frame(poly, view), view, None, out))
    env = _environment(SURFALGGEO_NPROCESSORS=str(threads))
    return lambda: _wall([binary, "-q", script], work, env)[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--surfaces", nargs="+", default=SURFACES)
    ap.add_argument("--baseline", help="a checkout of another algcl whose `python -m algcl.cli render` "
                                       "is timed too")
    ap.add_argument("--processes-only", action="store_true",
                    help="with --baseline: time only its and this checkout's `python -m algcl.cli` "
                         "processes, taking turns (more rounds in the same time)")
    ap.add_argument("--no-surf", action="store_true", help="leave surf out")
    ap.add_argument("--threads", type=int, default=os.cpu_count(), help="surf's SURFALGGEO_NPROCESSORS")
    ap.add_argument("--json", help="add the run to this file (created if absent)")
    args = ap.parse_args()
    if args.runs < 1 or args.size < 1:
        raise SystemExit("--runs and --size must be at least 1")
    if args.baseline and not os.path.isfile(os.path.join(args.baseline, "algcl", "cli.py")):
        raise SystemExit(f"--baseline {args.baseline}: not an algcl checkout (no algcl/cli.py)")
    if args.processes_only and not args.baseline:
        raise SystemExit("--processes-only needs --baseline")
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # this checkout
    cli = shutil.which("algcl") or os.path.join(os.path.dirname(sys.executable), "algcl")
    if not os.path.exists(cli):
        raise SystemExit("the algcl command is not on PATH: pip install -e . first")

    import algcl
    from algcl.device import context_for
    from algcl.errors import AlgclError

    dev = context_for(None).devices[0]
    machine = (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores; {dev.name.strip()} "
               f"({dev.max_compute_units} compute units, {dev.platform.name.strip()} {dev.driver_version}); "
               f"Python {platform.python_version()}")
    print(f"# {time.strftime('%Y-%m-%d %H:%M')}, {machine}; {args.size}x{args.size}, median of {args.runs} "
          "rounds (wall-clock seconds)")
    size = f"{args.size}x{args.size}"
    started, rows = time.strftime("%Y-%m-%d %H:%M"), []
    with tempfile.TemporaryDirectory(prefix="algcl-cli-") as work, contextlib.ExitStack() as stack:
        if not args.processes_only:  # the server a user's renders start, for the served rows
            sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
            import peers

            stack.callback(peers.start_server(cli, work)[1])
        miss_cache = os.path.join(work, "cache")
        miss_env = _environment(ALGCL_CACHE_DIR=miss_cache)
        for name in args.surfaces:
            try:
                algcl.load(name)  # an unknown name fails here, before any timing
            except AlgclError as exc:
                raise SystemExit(f"benchmarks/cli.py: {exc}") from None
            out = os.path.join(work, f"{name}.png")
            child = [sys.executable, "-c", CHILD, name, str(args.size), out]
            render = [cli, "render", name, "--size", size, "-o", out, "--quiet"]
            ppm = [cli, "render", name, "--size", size, "-o", out[:-4] + ".ppm", "--quiet"]
            module = [sys.executable, "-m", "algcl.cli", *render[1:]]
            _wall(child, work)  # untimed: every cache warm, the miss folder's surface and probe too
            _wall(child, work, miss_env)
            if args.baseline:
                for folder in (args.baseline, here):
                    _wall(module, folder)  # untimed: each checkout's binaries in the cache
            surf = None if args.no_surf or args.processes_only else _surf_tool(name, args.size, work,
                                                                                   args.threads)
            if isinstance(surf, str):
                print(f"# {name}: surf left out: {surf}")
                surf = None
            times: dict[str, list[float]] = {s: [] for s in STAGES}
            for _ in range(args.runs):
                if not args.processes_only:
                    times["python start"].append(_wall([sys.executable, "-c", "pass"], work)[0])
                    report = json.loads(_wall(child, work)[1].splitlines()[-1])
                    if report["counts"]["binary"] < 1 or report["counts"]["source"] or report["sympy"]:
                        raise SystemExit(f"{name}: the warm child built from source or imported SymPy: "
                                         f"{report}")
                    for stage, seconds in report["t"].items():
                        key = "build (binary cache hit)" if stage == "build" else stage
                        times.setdefault(key, []).append(seconds)
                    _clear_binaries(miss_cache)
                    missed = json.loads(_wall(child, work, miss_env)[1].splitlines()[-1])
                    times["build (miss: source)"].append(missed["t"]["build"])
                    times["algcl render process (hit)"].append(_wall(render, work)[0])
                    _clear_binaries(miss_cache)
                    times["algcl render process (miss)"].append(_wall(render, work, miss_env)[0])
                    times["algcl render process (hit), PPM"].append(_wall(ppm, work)[0])
                    served = _wall(render, work, _environment(ALGCL_NO_SERVER="0"))[0]
                    times["algcl render process, served"].append(served)
                    times["stack floor process"].append(_wall([sys.executable, "-c", FLOOR], work)[0])
                if args.baseline:
                    times["baseline process"].append(_wall(module, args.baseline)[0])
                    times["python -m algcl.cli process (hit)"].append(_wall(module, here)[0])
                if surf is not None:
                    times["surf process"].append(surf())
            medians = {s: statistics.median(v) for s, v in times.items() if v}
            if args.baseline:  # the median of the rounds' ratios: each pair run one after the other
                pairs = zip(times["python -m algcl.cli process (hit)"], times["baseline process"])
                medians["python -m algcl.cli / baseline"] = statistics.median(a / b for a, b in pairs)
            if "surf process" in medians:
                for ratio, stage in (("algcl render (hit) / surf", "algcl render process (hit)"),
                                     ("algcl render PPM / surf", "algcl render process (hit), PPM"),
                                     ("algcl render served / surf", "algcl render process, served"),
                                     ("stack floor / surf", "stack floor process")):
                    medians[ratio] = medians[stage] / medians["surf process"]
            for stage in [s for s in STAGES if s in medians] + [s for s in medians if s not in STAGES]:
                v = times.get(stage) or []
                row = {"surface": name, "stage": stage, "median_s": round(medians[stage], 4)}
                if stage.endswith(("/ surf", "/ baseline")):
                    row = {"surface": name, "stage": stage, "ratio": round(medians[stage], 3)}
                else:
                    row.update(min_s=round(min(v), 4), max_s=round(max(v), 4), runs=len(v))
                rows.append(row)
            print(f"# {name} done", file=sys.stderr, flush=True)
    table(rows, args.surfaces)
    if args.json:
        write_json(args.json, rows, machine, args, started)


def table(rows: list[dict], surfaces: list[str]) -> None:
    """Stages down, surfaces across: median seconds (a ratio where the stage is one)."""
    by = {(r["surface"], r["stage"]): r for r in rows}
    stages = list(dict.fromkeys(r["stage"] for r in rows))
    print("| stage | " + " | ".join(surfaces) + " |")
    print("| --- |" + " --- |" * len(surfaces))
    for stage in stages:
        cells = []
        for s in surfaces:
            r = by.get((s, stage))
            cells.append("" if r is None else f"{r['ratio']:.2f}" if "ratio" in r else f"{r['median_s']:.3f}")
        print(f"| {stage} | " + " | ".join(cells) + " |")


def write_json(path: str, rows: list[dict], machine: str, args, started: str) -> None:
    """Add this run to *path* in docs/results' form: what, machine, runs (date, commit, command, rows)."""
    try:
        data = json.loads(open(path).read()) if os.path.exists(path) else {}
    except (OSError, ValueError) as exc:
        raise SystemExit(f"{path}: cannot add to it ({exc})") from None
    data.setdefault("what", "The `algcl render NAME --size WxH -o out.png` process by stage, warm caches "
                            "(benchmarks/cli.py): median wall-clock seconds per stage and surface.")
    data.setdefault("machine", machine)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                            cwd=os.path.dirname(os.path.abspath(__file__))).stdout.strip()
    data.setdefault("runs", []).append({
        "date": started, "commit": commit,
        "command": "python benchmarks/cli.py " + " ".join(sys.argv[1:]), "size": args.size,
        "runs": args.runs, "rows": rows})
    with open(path, "w") as f:
        json.dump(data, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
