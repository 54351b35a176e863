"""Rays exactly tangent to surfaces of degree 3 to 16 (`algcl.certify.tangent_rays`): the share of
rays whose first root is the exact double root of the tangency that each solver finds to 1e-4
(|t - t_true| <= 1e-4 max(1, |t_true|), `Comparison.rel_errors`), in double precision, with
Scene.intersect's default interval (0, inf] from origins 2 units from the tangent point and on the
clip sphere's chord (t in (0, 1]), as a render meets it. Rays on which another root comes first
are counted apart (a double root elsewhere, and simple roots): the share whose first root is found
to 1e-4, a miss counting as found where there is no root.

    python benchmarks/tangents.py                      # every surface below, 200 rays a set
    python benchmarks/tangents.py --surfaces torus kummer --solvers bernstein --rays 500

Surfaces: the shipped ones on which `certify.surface_points` finds rational points (cusp, Cayley's
cubic, the torus, Steiner's, Kummer's quartic, Chmutov's octic and 16-ic) and random dense surfaces
of degree 6, 8, 12 and 16 made with their rational points (`certify.random_graph_surface`).
"""

from __future__ import annotations

import argparse
import time
import zlib

import numpy as np

import algcl
from algcl import certify
from algcl.bench import run_header
from algcl.program import SOLVERS

SURFACES = ["cusp", "cayley", "torus", "steiner", "kummer", "random-6", "chmutov-octic", "random-8",
            "random-12", "chmutov-16", "random-16"]
RANDOM_RADIUS = 1.5  # the random surfaces' points and clip ball


def rng(*key) -> np.random.Generator:
    return np.random.default_rng(zlib.crc32(repr(key).encode()))


def tangent_case(name: str, count: int, clip: bool) -> tuple[algcl.Scene, certify.TangentRays, float]:
    """The scene, *count* tangent rays and tmax: from 2 units away on (0, inf], or chords of the
    clip sphere on (0, 1]."""
    if name.startswith("random-"):
        degree = int(name.split("-")[1])
        text, points = certify.random_graph_surface(rng("surface", degree), degree, 64, RANDOM_RADIUS)
        scene = algcl.parse(text, name)
        terms = certify.factor_polynomials(scene)[0]
        rays = certify.tangent_rays(terms, rng("rays", name, clip), count, RANDOM_RADIUS, points=points,
                                    clip=RANDOM_RADIUS if clip else None)
    else:
        scene = algcl.load(name)
        view = scene.view("clip")
        radius = float(np.ravel(view)[0])
        rays = certify.surface_tangent_rays(scene, rng("rays", name, clip), count,
                                            clip=radius if clip else None)
    return scene, rays, 1.0 if clip else float("inf")


def solvers_for(scene: algcl.Scene) -> list[str]:
    degree = scene.surface.max_part_degree
    return ["auto"] + [s for s, top in SOLVERS.items() if top >= degree]


def measure(name: str, count: int, solvers: list[str] | None, lanes: int | None) -> list[tuple]:
    """(surface, degree, set, solver, then rays and share found for: the tangency first, another
    double root first, a simple root first)."""
    out = []
    for clip in (False, True):
        scene, rays, tmax = tangent_case(name, count, clip)
        truth = certify.truth(scene, rays.origins, rays.directions, 0.0, tmax)
        first = rays.first(truth)
        for solver in solvers or solvers_for(scene):
            if solver != "auto" and SOLVERS[solver] < scene.surface.max_part_degree:
                continue
            c = certify.compare(scene, rays.origins, rays.directions, solver, "double", 0.0, tmax,
                                reference=truth, lanes=lanes)
            close = c.rel_errors <= 1e-4
            close |= ~c.true_hit & ~c.got_hit
            multiple = ~first & c.checked & (c.multiplicity >= 2)  # a double root elsewhere comes first
            simple = c.checked & ~first & ~multiple
            row = [name, scene.surface.max_part_degree, "clip chord" if clip else "(0, inf]", solver]
            for mask in (first, multiple, simple):
                row += [int(mask.sum()), float(close[mask].mean()) if mask.any() else float("nan")]
            out.append(tuple(row))
            print(f"| {' | '.join(_cells(out[-1]))} |", flush=True)
    return out


def _cells(row) -> list[str]:
    name, degree, kind, solver, *counts = row
    cells = [name, str(degree), kind, solver]
    for n, share in zip(counts[::2], counts[1::2]):
        cells += [str(n), "-" if n == 0 else f"{100 * share:.1f}%"]
    return cells


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rays", type=int, default=200)
    ap.add_argument("--surfaces", nargs="*", default=SURFACES)
    ap.add_argument("--solvers", nargs="*", default=None)
    ap.add_argument("--lanes", type=int, default=None, help="rays per work-item (default: the device's)")
    args = ap.parse_args()
    print(run_header(detail=f"{args.rays} tangent rays a set, double, lanes {args.lanes or 'auto'}"))
    print("| surface | degree | interval | solver | tangency first | found to 1e-4 | other double first "
          "| found | simple first | found |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    start = time.process_time()
    for name in args.surfaces:
        measure(name, args.rays, args.solvers, args.lanes)
    print(f"# {time.process_time() - start:.0f} s CPU")


if __name__ == "__main__":
    main()
