"""Predicted primary roots (render(predict=True), kernels/predict.cl) against the plain render.

    python benchmarks/predict.py                                  # 1024x1024, median of 7, five surfaces
    python benchmarks/predict.py --size 512 --runs 9 --surfaces barth-sextic endrass-octic

Each surface is rendered once each way to build and warm up; then, --runs times, a plain frame and
a predicted frame right after each other (double precision, auto solver, the device's packets). The
table gives the median wall time per frame of each (`render_seconds`), the median CPU time of the
process over the frame (time.process_time: PoCL's worker threads included) and the median of the
per-round CPU-time ratios plain / predicted, so the ratio is measured side by side on this shared
machine. The shares are of all pixels, from Scene.primary_hits at the same size: settled by the
coarse pass (the full solver on every 4th pixel of every 4th row), by a proven prediction (a hit, or
a miss where every coarse neighbour missed), by the full solver (after a failed proof, or with no
prediction: the coarse neighbours disagree), or outside the clip region. The answers agree: each
row also checks that the two renders' hit masks are the same.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import algcl
from algcl.bench import run_header

SURFACES = ["steiner", "kummer", "barth-sextic", "endrass-octic", "chmutov-16"]
STAGES = {"coarse": [0], "proven hit": [1], "proven miss": [5], "full, proof failed": [2],
          "full, unpredicted": [3], "outside": [4]}


def frame(scene, size: int, predict: bool) -> tuple[float, float, np.ndarray]:
    """Wall seconds (render_seconds), CPU seconds of the process and the hit mask of one frame."""
    cpu = time.process_time()
    img = scene.render(size, size, predict=predict, precision="double")
    return float(img.metadata["render_seconds"]), time.process_time() - cpu, img.hits


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--surfaces", nargs="+", default=SURFACES)
    args = ap.parse_args()

    print(run_header(None, f"{args.size}x{args.size} double, median of {args.runs}"))
    print("| surface | degree | plain ms/frame | predicted ms/frame | plain CPU ms | predicted CPU ms | "
          "CPU ratio | " + " | ".join(STAGES) + " |")
    print("| --- " * (7 + len(STAGES)) + "|")
    for name in args.surfaces:
        scene = algcl.load(name)
        for predict in (False, True):  # the builds and PoCL's specialisation for the launch size
            frame(scene, args.size, predict)
        wall: dict[bool, list[float]] = {False: [], True: []}
        cpu: dict[bool, list[float]] = {False: [], True: []}
        for _ in range(args.runs):
            masks = {}
            for predict in (False, True):
                w, c, masks[predict] = frame(scene, args.size, predict)
                wall[predict].append(w)
                cpu[predict].append(c)
            if not np.array_equal(masks[False], masks[True]):
                raise SystemExit(f"{name}: the predicted render's hits differ from the plain render's")
        ratio = statistics.median(p / q for p, q in zip(cpu[False], cpu[True]))
        _, stage = scene.primary_hits(args.size, args.size)
        shares = [np.isin(stage, codes).mean() for codes in STAGES.values()]
        print(f"| {name} | {scene.surface.degree} | {1e3 * statistics.median(wall[False]):.1f} | "
              f"{1e3 * statistics.median(wall[True]):.1f} | {1e3 * statistics.median(cpu[False]):.1f} | "
              f"{1e3 * statistics.median(cpu[True]):.1f} | {ratio:.2f} | "
              + " | ".join(f"{100 * s:.1f}%" for s in shares) + " |", flush=True)


if __name__ == "__main__":
    main()
