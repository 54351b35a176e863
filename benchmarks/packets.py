"""Scalar against packet programs: primary rays, Mrays/s, for every solver and precision.

    python benchmarks/packets.py                          # 1024x1024, kummer and barth-sextic, 3 runs
    python benchmarks/packets.py --size 512 --runs 5 --surfaces kummer --solvers yuksel closed
    python benchmarks/packets.py --widths 1 4 8 16 --runs 5 --surfaces steiner barth-sextic   # every width

"scalar" is one ray per work-item (lanes = 1, what a
GPU gets); "packet" is the device's lane count for the precision (`algcl.program.lanes_for`: 4
doubles or 8 floats on AVX2). Each (surface, solver, precision, lanes) is built and rendered once to
warm up; then, --runs times, a scalar frame and a packet frame right after each other, so the ratio
(the median of the per-round ratios) is measured side by side on this shared, noisy machine. Every
solver is lane-synchronous in packets.

With --widths, the auto solver only, each width a column: milliseconds a frame (the median) and, in
parentheses, the median of the per-round ratios to the first width's frame, the widths taking turns
within each round; the last column is the width `lanes_for` picks on this device.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import algcl
from algcl.bench import commit, run_header
from algcl.device import context_for
from algcl.program import SOLVERS, lanes_for

SURFACES = ["kummer", "barth-sextic"]


def frame(scene, size: int, **options) -> float:
    """Seconds of one size x size render (the kernels and copies, as Scene.render times them)."""
    return float(scene.render(size, size, **options).metadata["render_seconds"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--surfaces", nargs="+", default=SURFACES)
    ap.add_argument("--solvers", nargs="+", default=list(SOLVERS))
    ap.add_argument("--precisions", nargs="+", default=["double", "float"])
    ap.add_argument("--device")
    ap.add_argument("--widths", nargs="+", type=int,
                    help="rays a work-item to set side by side (auto solver)")
    ap.add_argument("--json", help="with --widths: add the run to this file (created if absent)")
    args = ap.parse_args()

    context = context_for(args.device)
    if args.widths:
        widths(args, context)
        return
    print(run_header(args.device, f"{args.size}x{args.size} primary rays, median of {args.runs}"))
    print("| surface | degree | solver | precision | lanes | scalar Mrays/s | packet | ratio |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in args.surfaces:
        scene = algcl.load(name)
        degree = scene.surface.max_part_degree
        for solver in args.solvers:
            if SOLVERS[solver] < degree:
                continue
            for precision in args.precisions:
                lanes = {"scalar": 1, "packet": lanes_for(context, precision)}
                seconds: dict[str, list[float]] = {kind: [] for kind in lanes}
                options = {"solver": solver, "precision": precision, "device": args.device}
                for kind in lanes:  # the build and PoCL's specialisation for the launch size
                    frame(scene, args.size, lanes=lanes[kind], **options)
                for _ in range(args.runs):
                    for kind in lanes:
                        seconds[kind].append(frame(scene, args.size, lanes=lanes[kind], **options))
                rate = {kind: args.size ** 2 / statistics.median(s) / 1e6 for kind, s in seconds.items()}
                ratio = statistics.median(s / p for s, p in zip(seconds["scalar"], seconds["packet"]))
                print(f"| {name} | {degree} | {solver} | {precision} | {lanes['packet']} | "
                      f"{rate['scalar']:.2f} | {rate['packet']:.2f} | {ratio:.2f} |", flush=True)


def widths(args, context) -> None:
    """Each of args.widths side by side, per surface and precision, the auto solver."""
    size = f"{args.size}x{args.size}"
    print(run_header(args.device, f"{size} primary rays, auto solver, median of {args.runs}"))
    heads = [f"{w} ms (/ {args.widths[0]})" for w in args.widths]
    print("| surface | degree | precision | " + " | ".join(heads) + " | lanes_for |")
    print("| --- | --- | --- | " + " | ".join("---" for _ in args.widths) + " | --- |")
    rows = []
    for precision in args.precisions:
        for name in args.surfaces:
            scene = algcl.load(name)
            options = {"precision": precision, "device": args.device}
            for w in args.widths:
                frame(scene, args.size, lanes=w, **options)
            seconds: dict[int, list[float]] = {w: [] for w in args.widths}
            for _ in range(args.runs):
                for w in args.widths:
                    seconds[w].append(frame(scene, args.size, lanes=w, **options))
            first = seconds[args.widths[0]]
            cells = [f"{statistics.median(s) * 1e3:.1f} "
                     f"({statistics.median(a / b for a, b in zip(s, first)):.2f})" for s in seconds.values()]
            print(f"| {name} | {scene.surface.max_part_degree} | {precision} | " + " | ".join(cells)
                  + f" | {lanes_for(context, precision)} |", flush=True)
            rows.append({"surface": name, "precision": precision, "lanes_for": lanes_for(context, precision),
                         "seconds": {str(w): s for w, s in seconds.items()}})
    if args.json:
        path = Path(args.json)
        runs = json.loads(path.read_text()) if path.exists() else []
        runs.append({"date": time.strftime("%Y-%m-%d %H:%M"), "commit": commit(),
                     "command": " ".join(sys.argv), "machine": run_header(args.device), "rows": rows})
        path.write_text(json.dumps(runs, indent=1) + "\n")


if __name__ == "__main__":
    main()
