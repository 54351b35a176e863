"""Issue 18's bar family by family: the share of rays whose simple first root `Scene.intersect`
(its defaults: (0, inf], double) gets wrong, to 1e-6 relative with misses included, against roots
certified by python-flint, for every solver that takes the surface's degree, with each root
confirmed next to itself (the default) and without, and the CPU time of each.

    python benchmarks/families.py                                 # the surfaces and families below
    python benchmarks/families.py --surfaces chmutov-16 --families far-300 --rays 1000 --json out.json

Families: "far-300" and "far-1000", origins on spheres of those radii aimed within 2 units of the
centre; "near", origins at radius 0.8 to 2 with random directions; "inside", uniform in the unit
ball with random directions. Surfaces: shipped names, or chebyshev-K for T_K(x) + T_K(y) + T_K(z)
+ 1 = 0 (expanded).
"""

from __future__ import annotations

import argparse
import json
import time
import zlib

import numpy as np

import algcl
from algcl import certify
from algcl.bench import run_header
from algcl.program import SOLVERS

SURFACES = ["steiner", "kummer", "barth-sextic", "endrass-octic", "chmutov-16", "chebyshev-16"]
FAMILIES = ["far-300", "far-1000", "near", "inside"]


def scene_of(name: str):
    if name.startswith("chebyshev-"):
        k = int(name.split("-")[1])
        c = np.polynomial.chebyshev.cheb2poly([0] * k + [1])
        term = lambda v: " + ".join(f"({int(x)}) {v}^{i}" for i, x in enumerate(c) if x)  # noqa: E731
        return algcl.parse(f"{term('x')} + {term('y')} + {term('z')} + 1 = 0", name)
    return algcl.load(name)


def rays(family: str, n: int, count: int, rng) -> tuple[np.ndarray, np.ndarray]:
    u = rng.normal(size=(count, n))
    u /= np.linalg.norm(u, axis=1)[:, None]
    if family == "inside":
        return u * rng.uniform(0, 1, (count, 1)) ** (1 / n), rng.normal(size=(count, n))
    if family == "near":
        return u * rng.uniform(0.8, 2.0, (count, 1)), rng.normal(size=(count, n))
    o = u * float(family.split("-")[1])
    return o, -o + rng.normal(size=(count, n)) * 2


def wrong(truth, t: np.ndarray) -> np.ndarray:
    """Rays whose first root is simple (or that miss) and that are not answered to 1e-6."""
    simple, hit = truth.multiplicity <= 1, np.isfinite(truth.t)
    close = np.zeros(len(t), bool)
    close[hit] = np.abs(t[hit] - truth.t[hit]) <= 1e-6 * np.abs(truth.t[hit])
    close[~hit] = np.isinf(t[~hit])
    return simple & ~close


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--surfaces", nargs="*", default=SURFACES)
    ap.add_argument("--families", nargs="*", default=FAMILIES)
    ap.add_argument("--rays", type=int, default=300)
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args()
    print(run_header(detail="python benchmarks/families.py"))
    print("| surface | family | simple | solver | wrong, confirmed | wrong, not confirmed | CPU s confirmed "
          "| CPU s not |\n| --- | --- | --- | --- | --- | --- | --- | --- |")
    rows = []
    for name in args.surfaces:
        scene = scene_of(name)
        degree = scene.surface.max_part_degree
        for family in args.families:
            rng = np.random.default_rng(zlib.crc32(f"{name} {family}".encode()))
            o, d = rays(family, scene.surface.dimension, args.rays, rng)
            truth = certify.truth(scene, o, d)
            simple = int((truth.multiplicity <= 1).sum())
            for solver in [s for s in SOLVERS if SOLVERS[s] >= degree]:
                row = {"surface": name, "family": family, "rays": args.rays, "simple": simple,
                       "solver": solver}
                for confirm in (True, False):
                    scene.intersect(o[:1], d[:1], solver=solver, confirm=confirm)  # built before the clock
                    start = time.process_time()
                    t = scene.intersect(o, d, solver=solver, confirm=confirm)
                    seconds = time.process_time() - start
                    key = "confirmed" if confirm else "not"
                    row[f"wrong_{key}"], row[f"cpu_{key}"] = int(wrong(truth, t).sum()), seconds
                rows.append(row)
                print(f"| {name} | {family} | {simple} | {solver} | {row['wrong_confirmed']} "
                      f"| {row['wrong_not']} | {row['cpu_confirmed']:.3f} | {row['cpu_not']:.3f} |",
                      flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"command": "python benchmarks/families.py", "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
