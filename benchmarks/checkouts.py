"""Two checkouts' frames side by side: a change measured against the code before it.

    git worktree add /tmp/algcl-before HEAD~1
    python benchmarks/checkouts.py /tmp/algcl-before .                      # barth, endrass, chmutov-16
    python benchmarks/checkouts.py /tmp/algcl-before . --surfaces kummer --precision float --rounds 6

Each round runs, for each surface, one process per checkout (in turns, the first checkout first in
even rounds and second in odd ones), each importing that checkout's algcl (first on ``sys.path``),
rendering the surface twice to warm up (the build, PoCL's specialisation for the launch) and then
--frames frames at --size, and reporting the device and the median frame's wall-clock and CPU time
(``time.process_time``: every thread of the process, PoCL's workers included). The table gives each
checkout's median over the rounds and the ratio second / first: CPU time is the steadier figure on a
shared machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

from algcl.bench import run_header

SURFACES = ["barth-sextic", "endrass-octic", "chmutov-16"]

CHILD = r"""
import json, statistics, sys, time
sys.path.insert(0, sys.argv[5])  # ahead of the current folder and of an installed algcl
import algcl
from algcl.device import context_for
name, size, frames, options = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), json.loads(sys.argv[4])
scene = algcl.load(name)
for _ in range(2):
    scene.render(size, size, **options)
wall, cpu = [], []
for _ in range(frames):
    c0, w0 = time.process_time(), time.perf_counter()
    scene.render(size, size, **options)
    wall.append(time.perf_counter() - w0)
    cpu.append(time.process_time() - c0)
device = context_for(None).devices[0]
print(json.dumps([statistics.median(wall), statistics.median(cpu), algcl.__file__,
                  f"{device.name.strip()} ({device.platform.name.strip()} {device.driver_version})"]))
"""


def frame_seconds(checkout: str, name: str, size: int, frames: int,
                  options: dict) -> tuple[float, float, str]:
    """The median frame's wall-clock and CPU seconds in a new process of *checkout*'s algcl, and the
    device it rendered on."""
    root = os.path.abspath(checkout)
    argv = [sys.executable, "-c", CHILD, name, str(size), str(frames), json.dumps(options), root]
    proc = subprocess.run(argv, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": root})
    if proc.returncode:
        raise SystemExit(f"{checkout}: the render of {name} failed:\n{proc.stderr[-3000:]}")
    wall, cpu, where, device = json.loads(proc.stdout.splitlines()[-1])
    if not os.path.abspath(where).startswith(root + os.sep):
        raise SystemExit(f"{checkout}: the process imported another algcl ({where})")
    return wall, cpu, device


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("first", help="a checkout (the code before)")
    ap.add_argument("second", help="another checkout (the change)")
    ap.add_argument("--surfaces", nargs="+", default=SURFACES)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--frames", type=int, default=5, help="timed frames a process (its median is kept)")
    ap.add_argument("--precision")
    ap.add_argument("--solver")
    args = ap.parse_args()
    for checkout in (args.first, args.second):
        if not os.path.isfile(os.path.join(checkout, "algcl", "__init__.py")):
            raise SystemExit(f"{checkout}: not an algcl checkout (no algcl/__init__.py)")
    if os.path.realpath(args.first) == os.path.realpath(args.second):
        raise SystemExit(f"{args.first} and {args.second} are the same checkout")
    options = {k: v for k, v in (("precision", args.precision), ("solver", args.solver)) if v}
    print(run_header(None, f"{args.size}x{args.size}, {options or 'defaults'}; median of {args.rounds} "
                     f"rounds of a process a checkout, each the median of {args.frames} frames"))
    print("| surface | first ms wall | first ms CPU | second ms wall | second ms CPU | CPU second / first "
          "| wall second / first |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    seen: set[str] = set()
    for name in args.surfaces:
        times: dict[str, list[tuple[float, float, str]]] = {args.first: [], args.second: []}
        for r in range(args.rounds):
            for checkout in (args.first, args.second) if r % 2 == 0 else (args.second, args.first):
                times[checkout].append(frame_seconds(checkout, name, args.size, args.frames, options))
        devices = {d for k in times for _, _, d in times[k]}
        if len(devices) != 1:
            raise SystemExit(f"{name}: the two checkouts rendered on different devices: {sorted(devices)}")
        seen |= devices
        wall = [statistics.median(w for w, _, _ in times[c]) for c in (args.first, args.second)]
        cpu = [statistics.median(c for _, c, _ in times[k]) for k in (args.first, args.second)]
        ms = " | ".join(f"{x * 1e3:.1f}" for x in (wall[0], cpu[0], wall[1], cpu[1]))
        print(f"| {name} | {ms} | {cpu[1] / cpu[0]:.3f} | {wall[1] / wall[0]:.3f} |", flush=True)
    print(f"# both checkouts' processes rendered on: {', '.join(sorted(seen))}")


if __name__ == "__main__":
    main()
