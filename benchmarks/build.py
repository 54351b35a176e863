"""What a new program costs, with PoCL's cache and algcl's empty, with program binaries kept (the
default) and without (``ALGCL_NO_BINARIES=1``); and what the next process pays for the same program.

    python benchmarks/build.py                           # the five surfaces, median of 3 rounds
    python benchmarks/build.py --runs 5 --surfaces kummer barth-sextic --json build.json

Each round, for each surface and each way, taking turns: a fresh PoCL cache (POCL_CACHE_DIR) and a
fresh algcl cache holding only the compiled surface (made by an untimed first run); then two child
processes on those caches, each timing inside itself `algcl.program.build` of the surface's render
program (the source build, and where binaries are kept, the binary's query: PoCL then compiles every
kernel of the program once more, for a work-group size left open) and the first frame at --size (the
kernel's first launch, which compiles it for the launch's work-group size). The first child is a
new surface's first render, the second a later process's: from algcl's binary, or without binaries
from PoCL's own cache. Figures are medians of wall-clock seconds.
"""

from __future__ import annotations

import argparse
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
WAYS = {"binaries kept": {}, "no binaries": {"ALGCL_NO_BINARIES": "1"}}

CHILD = r"""
import json, sys, time
import algcl
from algcl.device import context_for
from algcl.program import build, build_counts
scene = algcl.load(sys.argv[1])
context = context_for(None)
program = scene.render_program()
mark = time.perf_counter()
build(context, program)
built = time.perf_counter() - mark
mark = time.perf_counter()
scene.render(int(sys.argv[2]), int(sys.argv[2]))
frame = time.perf_counter() - mark
print(json.dumps({"build": built, "first frame": frame, "counts": build_counts()}))
"""


def _child(name: str, size: int, env: dict) -> dict:
    proc = subprocess.run([sys.executable, "-c", CHILD, name, str(size)], capture_output=True, text=True,
                          env=env, timeout=600)
    if proc.returncode != 0:
        raise SystemExit(f"{name}: the child failed ({proc.returncode}):\n{proc.stderr.strip()[-2000:]}")
    return json.loads(proc.stdout.splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--surfaces", nargs="+", default=SURFACES)
    ap.add_argument("--json", help="add the run to this file (created if absent)")
    args = ap.parse_args()
    if args.runs < 1 or args.size < 1:
        raise SystemExit("--runs and --size must be at least 1")

    import algcl
    from algcl.device import context_for
    from algcl.errors import AlgclError

    dev = context_for(None).devices[0]
    machine = (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores; {dev.name.strip()} "
               f"({dev.platform.name.strip()} {dev.driver_version}); Python {platform.python_version()}")
    started = time.strftime("%Y-%m-%d %H:%M")
    print(f"# {started}, {machine}; first frame {args.size}x{args.size}, median of {args.runs} rounds "
          "(wall-clock seconds)")
    base = {k: v for k, v in os.environ.items() if k not in ("ALGCL_NO_BINARIES", "ALGCL_NO_CACHE")}
    rows = []
    with tempfile.TemporaryDirectory(prefix="algcl-build-") as work:
        surfaces = os.path.join(work, "surfaces")
        for name in args.surfaces:
            try:
                algcl.load(name)
            except AlgclError as exc:
                raise SystemExit(f"benchmarks/build.py: {exc}") from None
            # untimed: the compiled surface (and the device probe) into a cache the rounds copy
            _child(name, 8, {**base, "ALGCL_CACHE_DIR": surfaces, "ALGCL_NO_BINARIES": "1"})
            times = {(way, stage): [] for way in WAYS for stage in ("new", "next")}
            for _ in range(args.runs):
                for way, extra in WAYS.items():
                    pocl = tempfile.mkdtemp(dir=work)
                    cache = os.path.join(tempfile.mkdtemp(dir=work), "cache")
                    shutil.copytree(surfaces, cache)
                    shutil.rmtree(os.path.join(cache, "binaries"), ignore_errors=True)
                    env = {**base, **extra, "POCL_CACHE_DIR": pocl, "ALGCL_CACHE_DIR": cache}
                    for stage in ("new", "next"):
                        times[(way, stage)].append(_child(name, args.size, env))
            row = {"surface": name}
            for (way, stage), runs in times.items():
                for key in ("build", "first frame"):
                    row[f"{way}, {stage} process: {key}"] = statistics.median(r[key] for r in runs)
            rows.append(row)
            if len(rows) == 1:
                print("| surface | " + " | ".join(k for k in row if k != "surface") + " |")
                print("| --- " * len(row) + "|")
            print(f"| {name} | " + " | ".join(f"{v:.3f}" for k, v in row.items() if k != "surface") + " |",
                  flush=True)
    if args.json:
        runs = []
        if os.path.exists(args.json):
            with open(args.json) as f:
                runs = json.load(f)
        runs.append({"date": started, "machine": machine, "size": args.size, "runs": args.runs,
                     "rows": rows})
        with open(args.json, "w") as f:
            json.dump(runs, f, indent=1)


if __name__ == "__main__":
    main()
