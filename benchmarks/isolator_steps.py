"""What the Bernstein isolator's steps would be with hull clipping: a step-count model, not a timing.

    python benchmarks/isolator_steps.py                        # 64x64, barth, endrass, chmutov-16, kummer
    python benchmarks/isolator_steps.py --size 96 --surfaces barth-sextic

The render solves each pixel's ray on its clip-sphere chord (s in (0, 1]) by kernels/solve_bernstein.cl:
each loop trip counts the sign variations of the interval's Bernstein coefficients and then settles
the interval (none: pop the next right half; one, bracketed by p's values: Newton's method kept in
the bracket) or bisects it (the left half goes on, the right half onto the stack). This script runs
that search in Python on the kernel's own coefficients of every pixel ray (`Scene.coefficients` on
`algcl.rays.chords`), and beside it two variants that use the convex hull of the control points
(i/n, b_i), which holds the graph of p on the interval, so p has no root where the hull does not
meet the axis:

* ``skip``: where an interval would be bisected and the hull proves one half root-free, go on with
  the other half alone (no push, no later pop);
* ``clip``: Bézier clipping: where the hull's crossing of the axis, [s_min, s_max], is less than half
  the interval, cut the interval to it (two de Casteljau splits at s_min and s_max) and look again;
  bisect otherwise.

and the kernel's packet, which walks one tree of intervals for its lanes (``one walk a packet``:
split where some lane needs it, a lane quiet below an interval without sign variations), against the
slowest lane's own search.

It counts per ray the loop trips, the subdivisions (one bisection's halves, or one split of a clip:
the same n(n + 1) / 2 averages or interpolations) and Newton's steps; and per packet (the 2x2 pixel
tile of a double render's 4 lanes; the tiles with a ray in the clip sphere) the most of each over its
lanes: for a packet of lane-by-lane searches, which steps until its slowest lane is done, the trips
it takes, and at least the subdivisions and Newton steps it takes (a lane-synchronous packet halves
at every trip where some lane bisects and runs Newton's steps at every trip where some lane
isolates a root). The walk's row counts what the walk takes, and checks every lane's root against
the lane's own search. The model leaves out the kernel's search for a double root hidden by
rounding (it runs on intervals narrower than 4e-6 g^2 only) and the roots exactly at an interval's
end; its halvings and basis conversion round as written here, close to the kernel's; the hit masks of
the three variants are compared with each other.
"""

from __future__ import annotations

import argparse
import math
from math import comb

import numpy as np

import algcl
from algcl.rays import chords, pixel_rays

SURFACES = ["barth-sextic", "endrass-octic", "chmutov-16", "kummer"]
VARIANTS = ("bisect", "skip", "clip")
TOLERANCE = 1e-12
CLIP_SLACK = 1e-9  # the hull's crossing widened by this, in the interval's units, for rounding


def bernstein(a: list[float]) -> list[float]:
    """Power coefficients on (0, 1] to Bernstein ones: b_i = sum_{j<=i} C(i,j)/C(n,j) a_j."""
    n = len(a) - 1
    return [sum(comb(i, j) / comb(n, j) * a[j] for j in range(i + 1)) for i in range(n + 1)]


def split(b: list[float], s: float) -> tuple[list[float], list[float]]:
    """de Casteljau at s: the coefficients on [0, s] and on [s, 1]."""
    n = len(b) - 1
    row, left, right = list(b), [0.0] * (n + 1), [0.0] * (n + 1)
    for r in range(n + 1):
        left[r], right[n - r] = row[0], row[n - r]
        row = [row[i] + s * (row[i + 1] - row[i]) for i in range(n - r)]
    return left, right


def sign_variations(b: list[float]) -> int:
    count, last = 0, 0.0
    for x in b:
        if x != 0:
            count += last != 0 and (x < 0) != (last < 0)
            last = x
    return count


def hull_crossing(b: list[float]) -> tuple[float, float]:
    """[s_min, s_max] holding every point where the control points' convex hull meets the axis:
    from each end, the steepest line to another control point bounds the hull's chain there."""
    n = len(b) - 1
    s_min = 0.0
    if b[0] != 0:
        s_min = min([j / n * b[0] / (b[0] - b[j]) for j in range(1, n + 1) if (b[0] - b[j]) * b[0] > 0],
                    default=1.0)
    s_max = 1.0
    if b[n] != 0:
        s_max = max([1 - (n - j) / n * b[n] / (b[n] - b[j]) for j in range(n) if (b[n] - b[j]) * b[n] > 0],
                    default=0.0)
    return s_min, s_max


def horner(a: list[float], s: float) -> float:
    v = 0.0
    for c in reversed(a):
        v = v * s + c
    return v


def newton(a: list[float], lo: float, hi: float, flo: float, fhi: float) -> tuple[float, int]:
    """polynomial.cl's newton_root_lanes for one lane: the root and the steps taken."""
    da = [(k + 1) * a[k + 1] for k in range(len(a) - 1)]
    s = (lo * fhi - hi * flo) / (fhi - flo)
    s = s if lo < s < hi else 0.5 * (lo + hi)
    steps = 0
    while hi - lo > TOLERANCE and steps < 100:
        steps += 1
        fs, dp = horner(a, s), horner(da, s)
        if fs == 0:
            break
        went_left = (fs < 0) == (flo < 0)
        if went_left:
            lo, flo = s, fs
        else:
            hi = s
        step = s - fs / dp if dp != 0 else math.nan
        inside = lo < step < hi
        settled = False
        if not inside and abs(step - s) <= 0.5 * TOLERANCE:  # out of the bracket from its end s:
            probe = horner(a, s + TOLERANCE if went_left else s - TOLERANCE)  # a sign change within tol?
            settled = probe == 0 or (probe < 0) != (fs < 0)
        following = step if inside else s if settled else 0.5 * (lo + hi)
        done = abs(following - s) <= 0.5 * TOLERANCE
        s = following
        if hi - lo <= TOLERANCE:  # the bracket is the tolerance wide: its middle, as the kernel's
            return 0.5 * (lo + hi), steps
        if done:
            break
    return s, steps


def first_root(a: list[float], variant: str) -> tuple[float | None, int, int, int]:
    """The first root in (0, 1] (None: none) and the loop trips, subdivisions and Newton steps."""
    b, lo, width, stack = bernstein(a), 0.0, 1.0, []
    trips = subdivisions = newton_steps = 0
    while True:
        trips += 1
        v = sign_variations(b)
        if v == 1:
            flo, fhi = horner(a, lo), horner(a, lo + width)
            if flo != 0 and fhi != 0 and (flo < 0) != (fhi < 0):
                root, steps = newton(a, lo, lo + width, flo, fhi)
                return root, trips, subdivisions, newton_steps + steps
        if v >= 1 and width <= TOLERANCE:
            return lo + width / 2, trips, subdivisions, newton_steps
        if v >= 1:
            s_min, s_max = hull_crossing(b)
            if variant == "clip":
                s_min, s_max = max(0.0, s_min - CLIP_SLACK), min(1.0, s_max + CLIP_SLACK)
                if s_min < s_max and s_max - s_min < 0.5:
                    if s_min > 0:
                        b = split(b, s_min)[1]
                        subdivisions += 1
                    if s_max < 1:
                        b = split(b, (s_max - s_min) / (1 - s_min))[0]
                        subdivisions += 1
                    lo, width = lo + s_min * width, (s_max - s_min) * width
                    continue
            left, right = split(b, 0.5)
            subdivisions += 1
            if variant == "skip" and s_min >= 0.5:
                b, lo, width = right, lo + width / 2, width / 2
                continue
            if variant == "skip" and s_max <= 0.5:
                b, width = left, width / 2
                continue
            stack.append((right, lo + width / 2, width / 2))
            b, width = left, width / 2
            continue
        if not stack:
            return None, trips, subdivisions, newton_steps
        b, lo, width = stack.pop()


def packet_walk(lanes: list[list[float] | None]) -> tuple[list[float | None], int, int, int]:
    """kernels/solve_bernstein.cl's packet (one walk of the intervals for all lanes, a lane quiet
    below an interval where it has no root, pending halves no searching lane holds skipped): each
    lane's first root (None: none), and the walk's loop trips, subdivisions and Newton steps (at each
    trip where some lanes isolate their roots, the most of theirs: the packet steps together)."""
    b = [bernstein(a) if a is not None else None for a in lanes]
    active = [a is not None for a in lanes]
    roots: list[float | None] = [None] * len(lanes)
    quiet_from = [math.inf] * len(lanes)
    lo, level, stack, trips, subdivisions, newton_steps = 0.0, 0, [], 0, 0, 0
    while any(active):
        trips += 1
        width, split_here, newton_here = 0.5 ** level, False, 0
        for i, a in enumerate(lanes):
            if not active[i] or quiet_from[i] < level:
                continue
            v = sign_variations(b[i])
            if v == 1:
                flo, fhi = horner(a, lo), horner(a, lo + width)
                if flo != 0 and fhi != 0 and (flo < 0) != (fhi < 0):
                    roots[i], steps = newton(a, lo, lo + width, flo, fhi)
                    active[i], newton_here = False, max(newton_here, steps)
                    continue
            if v >= 1 and width <= TOLERANCE:
                roots[i], active[i] = lo + width / 2, False
            elif v >= 1:
                split_here = True
            else:
                quiet_from[i] = level
        newton_steps += newton_here
        if not any(active):
            break
        if split_here:
            halves = [split(c, 0.5) if c is not None else (None, None) for c in b]
            stack.append(([h[1] for h in halves], lo + width / 2, level + 1))
            b, level, subdivisions = [h[0] for h in halves], level + 1, subdivisions + 1
            continue
        while stack and not any(active[i] and quiet_from[i] >= stack[-1][2] for i in range(len(lanes))):
            stack.pop()
        if not stack:
            break
        b, lo, level = stack.pop()
        quiet_from = [math.inf if q >= level else q for q in quiet_from]
    return roots, trips, subdivisions, newton_steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=64, help="pixels a side (even)")
    ap.add_argument("--surfaces", nargs="+", default=SURFACES)
    args = ap.parse_args()
    size = args.size + args.size % 2
    print(f"# {size}x{size} pixel rays on their clip-sphere chords, double, tolerance {TOLERANCE:g}; "
          "per ray: mean over the rays in the clip sphere; per packet: mean over the 2x2 tiles with such "
          "a ray of the most over its lanes")
    print("| surface | variant | trips per ray | subdivisions | Newton steps | trips per packet "
          "| subdivisions | Newton steps | trips vs bisect | subdivisions vs bisect | hit mask vs bisect |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in args.surfaces:
        scene = algcl.load(name)
        _, centre, radius = scene.camera(size, size)
        o, d, inside = chords(*pixel_rays(scene, size), centre, radius)
        coefficients = scene.coefficients(o, d)
        rows = np.flatnonzero(inside)
        base = None
        for variant in VARIANTS:
            counts, hits = np.zeros((size * size, 3)), np.zeros(size * size, bool)
            for a, pixel in zip(coefficients, rows):
                root, *steps = first_root([float(c) for c in a], variant)
                counts[pixel], hits[pixel] = steps, root is not None
            tiles = counts.reshape(size // 2, 2, size // 2, 2, 3).transpose(0, 2, 1, 3, 4).reshape(-1, 4, 3)
            solving = inside.reshape(size // 2, 2, size // 2, 2).transpose(0, 2, 1, 3).reshape(-1, 4).any(1)
            ray, packet = counts[rows].mean(axis=0), tiles[solving].max(axis=1).mean(axis=0)
            if base is None:
                base = packet, hits
            print(f"| {name} | {variant} | " + " | ".join(f"{x:.2f}" for x in (*ray, *packet))
                  + f" | {packet[0] / base[0][0]:.2f} | {packet[1] / base[0][1]:.2f} | "
                  f"{int((hits != base[1]).sum())} differ |", flush=True)
        full: list[list[float] | None] = [None] * (size * size)
        for a, pixel in zip(coefficients, rows):
            full[pixel] = [float(c) for c in a]
        walks, differ = [], 0
        for ty in range(size // 2):
            for tx in range(size // 2):
                pixels = [(2 * ty + dy) * size + 2 * tx + dx for dy in (0, 1) for dx in (0, 1)]
                roots, *steps = packet_walk([full[p] for p in pixels])
                walks.append(steps)
                differ += sum(r != (first_root(full[p], "bisect")[0] if full[p] else None)
                              for r, p in zip(roots, pixels))
        walk = np.array([w for w, tile in zip(walks, solving) if tile]).mean(axis=0)
        print(f"| {name} | one walk a packet | | | | " + " | ".join(f"{x:.2f}" for x in walk)
              + f" | {walk[0] / base[0][0]:.2f} | {walk[1] / base[0][1]:.2f} | {differ} roots differ |",
              flush=True)


if __name__ == "__main__":
    main()
