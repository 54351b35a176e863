"""Per-ray, packet and tile variants of the primary render side by side: the full solver one ray a
work-item (lanes = 1, what a GPU gets), the full solver in the device's packets (the default
render), and roots predicted from a coarse grid of tiles and proven (render(predict=True),
kernels/predict.cl, in the device's packets).

    python benchmarks/predict.py                                  # 1024x1024, median of 7, five surfaces
    python benchmarks/predict.py --size 512 --runs 9 --surfaces barth-sextic endrass-octic

Each surface is rendered once each way to build and warm up; then, --runs times, the three frames
right after each other (double precision, auto solver). The table gives the median wall time per
frame of each (`render_seconds`), the median CPU time of the process over the frame
(time.process_time: the device's worker threads included) and the medians of the per-round
CPU-time ratios per-ray / packet and packet / predicted (above 1: the second is faster), so each
ratio is measured side by side on this shared machine. The shares are of all pixels and say which
stage settles each ray: the per-ray and packet variants settle every pixel inside the clip region
with the full solver ("full" column); the predicted variant's, from Scene.primary_hits at the same
size, are the coarse pass (the full solver on every 4th pixel of every 4th row), a proven
prediction (a hit, or a miss where every coarse neighbour missed), the full solver (after a failed
proof, or with no prediction: the coarse neighbours disagree), and outside the clip region. The
answers agree: each round checks that the three hit masks are the same.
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
VARIANTS = {"per-ray": {"lanes": 1}, "packet": {}, "predicted": {"predict": True}}


def frame(scene, size: int, options: dict) -> tuple[float, float, np.ndarray]:
    """Wall seconds (render_seconds), CPU seconds of the process and the hit mask of one frame."""
    cpu = time.process_time()
    img = scene.render(size, size, precision="double", **options)
    return float(img.metadata["render_seconds"]), time.process_time() - cpu, img.hits


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--surfaces", nargs="+", default=SURFACES)
    args = ap.parse_args()

    print(run_header(None, f"{args.size}x{args.size} double, median of {args.runs}"))
    print("| surface | degree | " + " | ".join(f"{v} ms/frame" for v in VARIANTS) + " | "
          + " | ".join(f"{v} CPU ms" for v in VARIANTS)
          + " | per-ray / packet CPU | packet / predicted CPU | full (per-ray, packet) | "
          + " | ".join(f"predicted: {s}" for s in STAGES) + " |")
    print("| --- " * (5 + 2 * len(VARIANTS) + len(STAGES)) + "|")
    for name in args.surfaces:
        scene = algcl.load(name)
        for options in VARIANTS.values():  # the builds and the first launches
            frame(scene, args.size, options)
        wall: dict[str, list[float]] = {v: [] for v in VARIANTS}
        cpu: dict[str, list[float]] = {v: [] for v in VARIANTS}
        for _ in range(args.runs):
            masks = []
            for variant, options in VARIANTS.items():
                w, c, mask = frame(scene, args.size, options)
                wall[variant].append(w)
                cpu[variant].append(c)
                masks.append(mask)
            if not all(np.array_equal(masks[0], m) for m in masks[1:]):
                raise SystemExit(f"{name}: the variants' hit masks differ")
        per_ray = statistics.median(p / q for p, q in zip(cpu["per-ray"], cpu["packet"]))
        predicted = statistics.median(p / q for p, q in zip(cpu["packet"], cpu["predicted"]))
        _, stage = scene.primary_hits(args.size, args.size)
        shares = [np.isin(stage, codes).mean() for codes in STAGES.values()]
        full = 1 - shares[-1]
        print(f"| {name} | {scene.surface.degree} | "
              + " | ".join(f"{1e3 * statistics.median(wall[v]):.1f}" for v in VARIANTS) + " | "
              + " | ".join(f"{1e3 * statistics.median(cpu[v]):.1f}" for v in VARIANTS)
              + f" | {per_ray:.2f} | {predicted:.2f} | {100 * full:.1f}% | "
              + " | ".join(f"{100 * s:.1f}%" for s in shares) + " |", flush=True)


if __name__ == "__main__":
    main()
