"""Where a render's CPU time goes, function by function: Linux perf's samples of a process that renders
a surface several times, by shared object and symbol (PoCL's kernels are shared objects of its cache,
``render.so``, whose functions keep their names: first_root_d6, primary_ray, write_tile, ...).

    python benchmarks/profile.py                                   # barth-sextic, 10 frames at 1024x1024
    python benchmarks/profile.py chmutov-16 --frames 5 --rows 25
    python benchmarks/profile.py kummer --size 512 --render mode=mask

Needs ``perf`` (Debian's linux-perf) with sampling allowed (perf_event_paranoid, or root). Samples
are of the CPU clock (``cpu-clock``: no hardware counters needed) at 2 kHz, every thread of the
process: PoCL's worker threads, Python's, numpy's OpenBLAS threads. The process's start (imports, the
build, a first frame) is sampled too; with 10 frames it is a few percent of the samples, under
python and the dynamic loader. Shares are of all samples; a function that the kernel compiler
inlined counts in its caller.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

CHILD = r"""
import sys
import algcl
name, size, frames = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
settings = dict(kv.split("=", 1) for kv in sys.argv[4:])
scene = algcl.load(name)
scene.render(size, size, **settings)
for _ in range(frames):
    scene.render(size, size, **settings)
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("surface", nargs="?", default="barth-sextic")
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--frames", type=int, default=10)
    ap.add_argument("--rows", type=int, default=15, help="symbols to list (default: 15)")
    ap.add_argument("--render", nargs="*", default=[], metavar="KEY=VALUE",
                    help="render settings as words (mode=mask, solver=descartes, ...)")
    args = ap.parse_args()
    perf = shutil.which("perf")
    if perf is None:
        raise SystemExit("perf is not installed (Debian: apt-get install linux-perf)")
    with tempfile.TemporaryDirectory() as work:
        data = os.path.join(work, "perf.data")
        command = [perf, "record", "-q", "-F", "2000", "-e", "cpu-clock", "-o", data, "--",
                   sys.executable, "-c", CHILD, args.surface, str(args.size), str(args.frames), *args.render]
        began = time.perf_counter()
        run = subprocess.run(command, capture_output=True, text=True)
        if run.returncode != 0:
            raise SystemExit(f"perf record failed: {run.stderr.strip()[-500:]}")
        seconds = time.perf_counter() - began
        report = subprocess.run([perf, "report", "-i", data, "--stdio", "--no-children", "--sort", "dso,sym",
                                 "-g", "none"], capture_output=True, text=True)
    rows = []
    for line in report.stdout.splitlines():
        words = line.split()
        if len(words) >= 4 and words[0].endswith("%") and words[2] in ("[.]", "[k]"):
            rows.append((float(words[0][:-1]), words[1], " ".join(words[3:])))
    print(f"# {time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()}, {os.cpu_count()} cores; "
          f"{args.surface} {args.size}x{args.size}, {args.frames} frames after a first "
          f"({' '.join(args.render) or 'the file view'}), {seconds:.1f} s under perf")
    print("| share of samples | object | function |")
    print("| --- | --- | --- |")
    for share, dso, sym in rows[:args.rows]:
        print(f"| {share:.1f}% | {dso} | {sym} |")
    by_object: dict[str, float] = {}
    for share, dso, _ in rows:
        by_object[dso] = by_object.get(dso, 0.0) + share
    print("\n| share of samples | object |")
    print("| --- | --- |")
    for dso, share in sorted(by_object.items(), key=lambda kv: -kv[1])[:8]:
        print(f"| {share:.1f}% | {dso} |")


if __name__ == "__main__":
    main()
