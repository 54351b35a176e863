"""Certified ground truth for ray-surface intersections, and a comparison against `Scene.intersect`.

The truth for a ray is computed exactly: every float64 of the origin *o* and direction *d* is the
dyadic rational it is, the surface is `CompiledSurface.exact_polynomial` (the surface exactly as a
double kernel sees it; each irreducible factor the compiler draws separately is solved on its own,
as the kernels do), so P(o + t d) is a polynomial in t with rational coefficients. Its real roots
are isolated with FLINT/Arb (`fmpz_poly.complex_roots` on each square-free factor: disjoint,
certified balls, real roots with an exactly zero imaginary part), and refined until it is certain
which root comes first in (tmin, tmax].

The API, smallest first:

* `ray_polynomial(terms, o, d)` -> ``fmpz_poly``: an integer multiple of P(o + t d)
  (`ray_polynomials` for many rays).
* `certified_first_root(poly, tmin, tmax)` -> `Root` or None: the first root and its multiplicity.
* `root_condition(terms, o, d, t, t0)`: how many digits rounding can cost that root.
* `tangent_to_sphere`: rays exactly tangent to a sphere (exact lattice arithmetic); `Rays` and the
  other ray makers, `through_ball`, `aimed_at` and `from_camera`, are `algcl.rays`'s, named here too.
* `tangent_rays(terms, rng, count, ...)` -> `TangentRays`: rays exactly tangent to any surface at
  rational points (`surface_points` finds them on lines; `surface_tangent_rays` for a scene;
  `random_graph_surface` makes a random dense surface with its points); `TangentRays.first(truth)`
  says on which rays the tangency is the first root.
* `truth(scene, o, d, ...)` -> `Truth`: per-ray first roots, reusable across solvers
  (`factor_polynomials(scene)` gives the exact factors it solves).
* `compare(scene, o, d, solver, precision, ...)` -> `Comparison`: agreement, errors, `failures()`,
  `report()` (for assertion messages: surface, solver, precision and the failing rays).

>>> import flint
>>> t = flint.fmpz_poly([0, 1])
>>> certified_first_root((t - 2) ** 2 * (2 * t - 1), 0.0)
Root(t=0.5, multiplicity=1)
>>> certified_first_root((t - 2) ** 2 * (2 * t - 1), 0.5)
Root(t=2.0, multiplicity=2)
>>> ray_polynomial({(2, 0, 0): 1, (0, 2, 0): 1, (0, 0, 2): 1, (0, 0, 0): -1}, (0, 0, -5), (0, 0, 1))
x^2 + (-10)*x + 24
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import lru_cache
from typing import TYPE_CHECKING

import flint
import numpy as np
from numpy.typing import ArrayLike, DTypeLike

from .rays import Rays, representable
from .rays import aimed_at as aimed_at
from .rays import from_camera as from_camera
from .rays import through_ball as through_ball

if TYPE_CHECKING:
    from .scene import Scene

ON_SURFACE = -1  # the multiplicity reported when P(o + t d) is identically zero: the ray lies on the surface


# --- The exact polynomial along a ray ----------------------------------------------------------------

@dataclass(frozen=True)
class _Surface:
    """P prepared for many rays: homogenised to degree D in x_0..x_{n-1} and w, with integer
    coefficients (P's times their common denominator L); and |coefficients| by exponents."""

    poly: flint.fmpz_mpoly
    n: int
    degree: int
    denominator: int
    exponents: np.ndarray  # (terms, n)
    magnitudes: np.ndarray  # (terms,)


@lru_cache(maxsize=64)
def _prepare(terms: tuple[tuple[tuple[int, ...], Fraction], ...]) -> _Surface:
    n = len(terms[0][0])
    degree = max(sum(e) for e, _ in terms)
    denominator = math.lcm(*(c.denominator for _, c in terms))
    ctx = flint.fmpz_mpoly_ctx.get(tuple(f"x{i}" for i in range(n)) + ("w",), "lex")
    integer = {e + (degree - sum(e),): int(c * denominator) for e, c in terms}
    return _Surface(ctx.from_dict(integer), n, degree, denominator,
                    np.array([e for e, _ in terms], np.float64), np.array([abs(float(c)) for _, c in terms]))


def _prepared(exact_terms: Mapping[tuple[int, ...], Fraction | int]) -> _Surface:
    key = tuple(sorted((tuple(int(k) for k in e), Fraction(c)) for e, c in exact_terms.items() if c != 0))
    if not key:
        raise ValueError("the surface polynomial is zero")
    return _prepare(key)


_T = flint.fmpz_mpoly_ctx.get(("t",), "lex")


def _scaled(surface: _Surface, origin, direction) -> tuple[flint.fmpz_poly, Fraction]:
    """The primitive integer polynomial q and the factor K > 0 with q = K P(o + t d)."""
    n = surface.n
    values = [Fraction(float(v)) for v in origin] + [Fraction(float(v)) for v in direction]
    if len(values) != 2 * n:
        raise ValueError(f"need origin and direction of {n} coordinates, "
                         f"got {len(origin)} and {len(direction)}")
    scale = max(v.denominator for v in values)  # a power of two: every value times it is an integer
    ints = [int(v * scale) for v in values]
    t = _T.gen(0)
    lines = [ints[i] + ints[n + i] * t for i in range(n)] + [_T.constant(scale)]
    composed = surface.poly.compose(*lines, ctx=_T)  # L scale^D P(o + t d)
    coeffs = [0] * (surface.degree + 1)
    for (k,), c in composed.to_dict().items():
        coeffs[k] = int(c)
    result = flint.fmpz_poly(coeffs)
    content = int(result.content())
    if content > 1:
        result = flint.fmpz_poly([int(c) // content for c in result.coeffs()])
    return result, Fraction(surface.denominator * scale**surface.degree, max(content, 1))


def ray_polynomial(exact_terms: Mapping[tuple[int, ...], Fraction | int], origin: Sequence[float],
                   direction: Sequence[float]) -> flint.fmpz_poly:
    """A positive integer multiple of P(o + t d) as a polynomial in t, computed exactly.

    *exact_terms* maps exponent tuples of the coordinates to rational coefficients (the output of
    `CompiledSurface.exact_polynomial`); each float of *origin* and *direction* is taken as the exact
    dyadic rational it is. The scale (common denominators) does not change the roots. For many
    rays use `ray_polynomials`, which prepares the surface once.

    >>> ray_polynomial({(1, 1): 1, (0, 0): Fraction(-1, 4)}, (0.5, 0.0), (0.0, 1.0))
    2*x + (-1)
    """
    return _scaled(_prepared(exact_terms), origin, direction)[0]


def ray_polynomials(exact_terms: Mapping[tuple[int, ...], Fraction | int], origins: np.ndarray,
                    directions: np.ndarray) -> list[flint.fmpz_poly]:
    """`ray_polynomial` for each row of (N, n) arrays."""
    surface = _prepared(exact_terms)
    return [_scaled(surface, o, d)[0] for o, d in zip(np.asarray(origins, np.float64),
                                                       np.asarray(directions, np.float64))]


def _condition(surface: _Surface, q: flint.fmpz_poly, factor: Fraction, origin, direction, t: float,
               t0: float) -> float:
    slope_q = q.derivative()(flint.fmpq(*Fraction(t).as_integer_ratio()))
    slope = abs(Fraction(int(slope_q.p), int(slope_q.q)) / factor)
    if slope == 0:
        return math.inf
    o, d = np.asarray(origin, np.float64), np.asarray(direction, np.float64)
    base = np.abs(o + t0 * d) + abs(t - t0) * np.abs(d)
    size = float(np.sum(surface.magnitudes * np.prod(base ** surface.exponents, axis=1)))
    return size / (float(slope) * max(1.0, abs(t)))


def root_condition(exact_terms: Mapping[tuple[int, ...], Fraction | int], origin: Sequence[float],
                   direction: Sequence[float], t: float, t0: float = 0.0) -> float:
    """The relative condition number of the root *t* of P(o + t d) under rounding of the data:
    kappa = A / (|dP/dt| max(1, |t|)), A = sum_e |c_e| prod_i (|o'_i| + |t - t0| |d_i|)^(e_i), with
    o' = o + t0 d the point the polynomial is expanded about (a kernel expands about o + tmin d).
    Evaluating P's coefficients in floating point perturbs P(t) by about u A (u: unit roundoff), so a
    solver's relative error is about u kappa times a modest factor; inf at a multiple root.

    >>> sphere = {(2, 0, 0): 1, (0, 2, 0): 1, (0, 0, 2): 1, (0, 0, 0): -1}
    >>> root_condition(sphere, (0, 0, -5), (0, 0, 1), 4.0)  # A = (5 + 4)^2 + 1, |P'| = 2, t = 4
    10.25
    >>> root_condition(sphere, (0, 0, -1001), (0, 0, 1), 1000.0) > 500  # far away: cancellation
    True
    """
    surface = _prepared(exact_terms)
    q, factor = _scaled(surface, origin, direction)
    return _condition(surface, q, factor, origin, direction, t, t0)


# --- The certified first root -------------------------------------------------------------------------

@dataclass(frozen=True)
class Root:
    """A certified real root: *t* is the double nearest the enclosure's midpoint, *multiplicity* its
    multiplicity (`ON_SURFACE` when every t is a root); *lower* <= root <= *upper* exactly."""

    t: float
    multiplicity: int
    lower: Fraction | None = field(default=None, repr=False, compare=False)
    upper: Fraction | None = field(default=None, repr=False, compare=False)
    # The distance to the nearest other complex root (inf if none): small means ill-conditioned.
    separation: float = field(default=math.inf, repr=False, compare=False)

    @property
    def on_surface(self) -> bool:
        return self.multiplicity == ON_SURFACE


def _arb_interval(x: flint.arb) -> tuple[Fraction, Fraction]:
    """The exact endpoints of a real ball."""
    m, e = x.mid().man_exp()
    r, f = x.rad().man_exp()
    mid = Fraction(int(m)) * Fraction(2) ** int(e)
    rad = Fraction(int(r)) * Fraction(2) ** int(f)
    return mid - rad, mid + rad


def _without_root(poly: flint.fmpz_poly, root: Fraction) -> flint.fmpz_poly:
    """*poly* divided by its (simple, as *poly* is square-free) factor (den t - num)."""
    linear = flint.fmpz_poly([-root.numerator, root.denominator])
    quotient, remainder = divmod(poly, linear)
    assert remainder == 0
    return quotient


def certified_first_root(poly: flint.fmpz_poly | flint.fmpq_poly, tmin: float = 0.0,
                         tmax: float = math.inf, *, prec: int = 80) -> Root | None:
    """The first real root of *poly* in (tmin, tmax] and its multiplicity, or None if there is none.

    Certified: each square-free factor's roots are isolated in disjoint Arb balls (real roots have an
    exactly zero imaginary part), the working precision doubles until every ball lies clearly on one
    side of tmin and tmax and the first root's ball is separated from the others, and roots exactly at
    tmin or tmax are found by exact evaluation. The zero polynomial gives
    ``Root(nan, ON_SURFACE)``; a non-zero constant gives None. *prec* (bits) is the starting
    precision; the returned enclosure has at least that relative accuracy.

    >>> import flint
    >>> t = flint.fmpz_poly([0, 1])
    >>> certified_first_root((t**2 - 2) * (t - 1) ** 3, 1.0)
    Root(t=1.4142135623730951, multiplicity=1)
    >>> certified_first_root((t**2 - 2) * (t - 1) ** 3, -5, 1)
    Root(t=-1.4142135623730951, multiplicity=1)
    >>> certified_first_root(t**2 + 1) is None, certified_first_root(flint.fmpz_poly([0])).on_surface
    (True, True)
    """
    if isinstance(poly, flint.fmpq_poly):
        poly = poly.numer()
    if poly.is_zero():
        return Root(math.nan, ON_SURFACE)
    if poly.degree() == 0:
        return None
    if math.isnan(tmin) or math.isnan(tmax) or tmin == math.inf or tmax == -math.inf or not tmax > tmin:
        raise ValueError(f"need an interval tmin < tmax, not ({tmin}, {tmax}]")
    lo = None if tmin == -math.inf else Fraction(tmin)
    hi = None if tmax == math.inf else Fraction(tmax)

    exact: list[tuple[Fraction, Fraction, int, int]] = []  # (lower, upper, multiplicity, id): certain ones
    factors: list[tuple[flint.fmpz_poly, int]] = []
    for f, m in poly.factor_squarefree()[1]:
        # Roots exactly at the ends: drop the one at tmin (excluded), keep the one at tmax (included).
        for end, keep in ((lo, False), (hi, True)):
            if end is not None and f(flint.fmpq(end.numerator, end.denominator)) == 0:
                f = _without_root(f, end)
                if keep:
                    exact.append((end, end, m, -1))
        if f.degree() > 0:
            factors.append((f, m))

    old_prec = flint.ctx.prec
    try:
        while True:
            flint.ctx.prec = prec
            candidates, undecided = list(exact), False
            # Every distinct root, for the separation.
            everywhere = [(flint.acb(flint.fmpq(hi.numerator, hi.denominator)), -1)] if exact else []
            for f, m in factors:
                for z, _ in f.complex_roots():
                    everywhere.append((z, len(everywhere)))
                    if not z.imag.is_zero():
                        continue
                    a, b = _arb_interval(z.real)
                    if (lo is not None and b <= lo) or (hi is not None and a > hi):
                        continue  # certainly outside (no root equals tmin or tmax here)
                    if (lo is not None and a <= lo) or (hi is not None and b >= hi):
                        undecided = True
                        continue
                    candidates.append((a, b, m, everywhere[-1][1]))
            if not undecided:
                if not candidates:
                    return None
                first = min(candidates, key=lambda c: c[0])
                if all(first is c or first[1] < c[0] for c in candidates):
                    a, b, m, ident = first
                    mid = (a + b) / 2
                    at = flint.acb(flint.fmpq(mid.numerator, mid.denominator))
                    gaps = [float(abs(z - at).mid()) for z, i in everywhere if i != ident]
                    gap = min(gaps, default=math.inf)
                    return Root(float(mid), m, a, b, gap)
            if prec > 1 << 16:
                raise RuntimeError(f"could not separate the roots of {poly} at {prec} bits")
            prec *= 2
    finally:
        flint.ctx.prec = old_prec


# --- Ray sets -----------------------------------------------------------------------------------------

def _quadruple(rng: np.random.Generator, size: int) -> tuple[np.ndarray, int]:
    """A random primitive integer vector v with |v| = q an integer (a Pythagorean quadruple)."""
    while True:
        m, n, p, s = (int(k) for k in rng.integers(-size, size + 1, 4))
        v = np.array([m * m + n * n - p * p - s * s, 2 * (m * s + n * p), 2 * (n * s - m * p)], dtype=object)
        q = m * m + n * n + p * p + s * s
        g = math.gcd(*(int(x) for x in v), q)
        if q > 0 and g > 0:
            return v // g, q // g


def _solve_dot(v: np.ndarray) -> list[int]:
    """An integer vector u with u . v = gcd(v) (extended Euclid, one coordinate at a time)."""
    def ext(a: int, b: int) -> tuple[int, int, int]:
        if b == 0:
            return (abs(a), 1 if a >= 0 else -1, 0)
        g, x, y = ext(b, a % b)
        return g, y, x - (a // b) * y

    g, coeffs = int(v[0]), [1]
    if g < 0:
        g, coeffs = -g, [-1]
    for x in v[1:]:
        g, a, b = ext(g, int(x))
        coeffs = [c * a for c in coeffs] + [b]
    return coeffs


def tangent_to_sphere(rng: np.random.Generator, count: int, radius: float = 1.0,
                      center: Sequence[float] = (0, 0, 0), distance: float = 2.0, size: int = 12,
                      dtype: DTypeLike = np.float64) -> Rays:
    """Rays exactly tangent to the sphere |x - c| = r (c and r dyadic), exact in *dtype* (float64 or
    float32): P(o + t d) has an exact double root at the tangent point, t = *known_root*, and no
    other real root.

    The tangent point p = c + r v / q comes from a random Pythagorean quadruple |v| = q (entries up to
    about *size*^2): it is rational, and the tangent plane {x : (x - c) . v = r q} holds dyadic points.
    The origin is such a point about *distance* * r from p: u = (o - c) / r = q b + m1 L1 + m2 L2
    where b . v = 1 and L1, L2 are an LLL-reduced basis of the integer vectors orthogonal to v, with
    m1, m2 on a 2^-24 grid (2^-8 for float32); the direction is a power of two times q (p - o), so
    that |d| is about 1. Candidates not exact in *dtype* are drawn again. *known_root* is the double
    nearest the tangent point's t.

    >>> rays = tangent_to_sphere(np.random.default_rng(0), 3)
    >>> o, d = rays.origins[0], rays.directions[0]
    >>> from fractions import Fraction as F
    >>> od = sum(F(a) * F(b) for a, b in zip(o, d)); dd = sum(F(b) ** 2 for b in d)
    >>> od**2 == dd * (sum(F(a) ** 2 for a in o) - 1)  # the discriminant is exactly 0
    True
    """
    c = np.asarray(center, np.float64)
    if len(c) != 3:
        raise ValueError("tangent rays are made in 3 dimensions")
    r = Fraction(float(radius))
    cf = [Fraction(x) for x in c]
    origins, directions, known = [], [], []
    grid = Fraction(1, 2 ** (24 if np.dtype(dtype) == np.float64 else 8))
    while len(origins) < count:
        v, q = _quadruple(rng, size)
        vf = [Fraction(int(x)) for x in v]
        shift = [q * int(b) for b in _solve_dot(v)]  # shift . v = q
        crosses = [[int(v[1]) * e[2] - int(v[2]) * e[1], int(v[2]) * e[0] - int(v[0]) * e[2],
                    int(v[0]) * e[1] - int(v[1]) * e[0]] for e in np.eye(3, dtype=int).tolist()]
        reduced = flint.fmpz_mat(crosses).lll().tolist()
        basis = [[int(x) for x in row] for row in reduced if any(row)]  # two short vectors orthogonal to v
        # The ideal u* = v / q + distance * w for a random unit w in the tangent plane; m fits it.
        vv = np.array([float(x) for x in v])
        w = rng.standard_normal(3)
        w -= w.dot(vv) / vv.dot(vv) * vv
        target = vv / q + distance * w / np.linalg.norm(w) - np.array(shift, float)
        m, *_ = np.linalg.lstsq(np.array(basis, float).T, target, rcond=None)
        m = [round(Fraction(float(x)) / grid) * grid for x in m]
        u = [shift[i] + m[0] * basis[0][i] + m[1] * basis[1][i] for i in range(3)]  # u . v = q exactly
        o = [cf[i] + r * u[i] for i in range(3)]
        d = [r * (vf[i] - q * u[i]) for i in range(3)]
        norm = math.sqrt(sum(float(x) ** 2 for x in d))
        if norm == 0:
            continue
        scale = Fraction(2) ** -round(math.log2(norm))
        d = [x * scale for x in d]
        if not representable(o + d, dtype):
            continue  # not representable: try another
        origins.append([float(x) for x in o])
        directions.append([float(x) for x in d])
        known.append(float(1 / (q * scale)))  # o + d / (q scale) = c + r v / q
    label = f"{count} rays tangent to the sphere |x - {tuple(c.tolist())}| = {radius:g}"
    return Rays(np.array(origins), np.array(directions), label, np.array(known))


# --- Rays tangent to any surface ----------------------------------------------------------------------
# A tangent ray needs a rational point p with P(p) = 0 exactly and a direction d with grad P(p) . d = 0
# exactly, o = p - s d and d exact floats. Homogeneously, with p = A / b (A integer, b > 0) and P^h the
# homogenised P (`_Surface.poly`), the tangent plane is G . x = -H for (G, H) = grad P^h(A, b), made
# primitive; it holds dyadic points exactly when gcd(G) is a power of two, and then o is such a point
# and d = 2^-e q (A - b o), s = 2^e / (b q) for an odd q: p = o + s d exactly, and P(o + t d) has a
# double root at s.

def _line_polynomial(surface: _Surface, base: Sequence[int], step: Sequence[int], w: int) -> flint.fmpz_poly:
    """P^h(base + step t, w) = w^D P((base + step t) / w) as an integer polynomial in t."""
    t = _T.gen(0)
    lines = [int(a) + int(e) * t for a, e in zip(base, step)] + [_T.constant(int(w))]
    composed = surface.poly.compose(*lines, ctx=_T)
    coeffs = [0] * (surface.degree + 1)
    for (k,), c in composed.to_dict().items():
        coeffs[k] = int(c)
    return flint.fmpz_poly(coeffs)


def _as_integers(point: Sequence[Fraction]) -> tuple[list[int], int]:
    """(A, b) with point = A / b, b > 0 the least common denominator."""
    b = math.lcm(*(Fraction(x).denominator for x in point))
    return [int(Fraction(x) * b) for x in point], b


def _rational_roots(poly: flint.fmpz_poly) -> list[Fraction]:
    """The distinct rational roots of an integer polynomial (its linear factors over Q)."""
    if poly.is_zero() or poly.degree() < 1:
        return []
    return [Fraction(-int(f.coeffs()[0]), int(f.coeffs()[1])) for f, _ in poly.factor()[1] if f.degree() == 1]


def _tangent_plane(surface: _Surface, point: Sequence[Fraction]) -> tuple[list[int], int] | None:
    """(G, H), primitive, with the tangent plane at *point* being G . x = -H; None where the
    gradient is zero (a singular point)."""
    numer, b = _as_integers(point)
    values = numer + [b]
    grads = [int(surface.poly.derivative(i)(*values)) for i in range(surface.n + 1)]
    if not any(grads[:surface.n]):
        return None
    g = math.gcd(*grads)
    return [x // g for x in grads[:surface.n]], grads[surface.n] // g


def _dyadic_tangent_plane(plane: tuple[list[int], int]) -> bool:
    """Whether G . x = -H has dyadic solutions x: the odd part of gcd(G) divides H (which is
    prime to it), so the odd part must be 1."""
    g = math.gcd(*plane[0])
    while g % 2 == 0:
        g //= 2
    return g == 1


def surface_points(exact_terms: Mapping[tuple[int, ...], Fraction | int], rng: np.random.Generator,
                   count: int, radius: float = 1.0, center: Sequence[float] | None = None, *,
                   denominators: int = 8, max_denominator: int = 2**22,
                   lines: int = 4000) -> list[tuple[Fraction, ...]]:
    """Up to *count* distinct smooth rational points p with P(p) = 0 exactly, |p - c| <= *radius*,
    whose tangent plane holds dyadic points (what `tangent_rays` needs), found on lines.

    Two kinds of line, *lines* in all, each a rational polynomial in t whose linear factors over Q give
    rational points: lines parallel to an axis through a random rational point with coordinates of
    denominator at most *denominators* (rational x, y, and z solved for), and lines through a point
    already found with a random small integer direction, half of them in its tangent plane (on a
    cubic the tangent line meets the surface once more, always at a rational point). Points with a
    denominator above *max_denominator* are left out (the rays through them would not be exact
    floats). A surface may have no such points (most surfaces of general type have few): the list
    is then shorter than *count*, or empty.

    >>> sphere = {(2, 0, 0): 1, (0, 2, 0): 1, (0, 0, 2): 1, (0, 0, 0): -1}
    >>> pts = surface_points(sphere, np.random.default_rng(1), 5)
    >>> len(pts), all(sum(x * x for x in p) == 1 for p in pts)
    (5, True)
    """
    surface = _prepared(exact_terms)
    n = surface.n
    c = [Fraction(float(x)) for x in (center if center is not None else [0.0] * n)]
    r2 = Fraction(float(radius)) ** 2
    found: dict[tuple[Fraction, ...], None] = {}
    seeds: dict[tuple[Fraction, ...], None] = {}

    def keep(p: tuple[Fraction, ...]) -> None:
        if p in found or sum((x - y) ** 2 for x, y in zip(p, c)) > r2:
            return
        if math.lcm(*(x.denominator for x in p)) > max_denominator:
            return
        seeds[p] = None  # singular points too: lines through them meet the surface fewer times more
        plane = _tangent_plane(surface, p)
        if plane is not None and _dyadic_tangent_plane(plane):
            found[p] = None

    for k in range(lines):
        if len(found) >= count:
            break
        points = list(seeds)
        if points and k % 2:  # a line through a point found
            p = points[int(rng.integers(len(points)))]
            step = [int(v) for v in rng.integers(-3, 4, n)]
            if k % 4 == 1:  # in the tangent plane: the cross product with a random vector (3-d), or
                plane = _tangent_plane(surface, p)  # a projection in n-d, scaled to integers
                if plane is None:  # a singular point: every line through it is tangent
                    plane = ([1] * n, 0)
                G = plane[0]
                gg = sum(x * x for x in G)
                along = Fraction(sum(a * b for a, b in zip(step, G)), gg)
                proj = [Fraction(s) - along * g for s, g in zip(step, G)]
                den = math.lcm(*(x.denominator for x in proj))
                step = [int(x * den) for x in proj]
                common = math.gcd(*step)
                if common == 0:
                    continue
                step = [x // common for x in step]
            if not any(step):
                continue
            numer, b = _as_integers(p)
            roots = _rational_roots(_line_polynomial(surface, numer, [b * e for e in step], b))
            for t in roots:
                if t != 0:
                    keep(tuple(x + t * e for x, e in zip(p, step)))
        else:  # through a random rational point: parallel to an axis, or (one in four) on a coarse
            axis = int(rng.integers(n))  # grid in a random small integer direction
            coarse = k % 4 == 2
            dens = [int(rng.integers(1, (2 if coarse else denominators) + 1)) for _ in range(n)]
            base = [c[i] + Fraction(int(rng.integers(-q, q + 1)), q) * Fraction(float(radius))
                    for i, q in enumerate(dens)]
            step = [int(v) for v in rng.integers(-3, 4, n)] if coarse else [int(i == axis) for i in range(n)]
            if not any(step):
                continue
            numer, b = _as_integers(base)
            for t in _rational_roots(_line_polynomial(surface, numer, [b * e for e in step], b)):
                keep(tuple(x + t * e for x, e in zip(base, step)))
    return list(found)[:count]


@dataclass
class TangentRays(Rays):
    """`Rays` exactly tangent to a surface, each at a rational point: *tangent_t* is the exact t of
    the double root (*known_root* the double nearest it), *points* the tangent points."""

    tangent_t: list[Fraction] = field(default_factory=list)
    points: list[tuple[Fraction, ...]] = field(default_factory=list)

    def first(self, found: Truth) -> np.ndarray:
        """Per ray, whether the certified first root (`truth` for these rays) is the tangency: a
        double root whose enclosure holds *tangent_t*."""
        out = np.zeros(len(self), bool)
        for i, (r, s) in enumerate(zip(found.roots, self.tangent_t)):
            out[i] = (r is not None and r.multiplicity == 2 and r.lower is not None
                      and r.lower <= s <= r.upper)
        return out


def tangent_rays(exact_terms: Mapping[tuple[int, ...], Fraction | int], rng: np.random.Generator, count: int,
                 radius: float = 1.0, center: Sequence[float] | None = None, distance: float = 2.0,
                 points: Sequence[Sequence[Fraction]] | None = None, clip: float | None = None,
                 spread: bool = True, **search) -> TangentRays:
    """*count* rays exactly tangent to the surface P = 0 (*exact_terms*, as `ray_polynomial` takes
    them) at rational points within *radius* of *center*, exact in float64: P(o + t d) has a
    double root (or one of higher multiplicity, where the tangent line is an inflection line) at
    t = s exactly, s in *tangent_t*.

    The points are *points*, else `surface_points` (*search* goes to it); each ray takes the next one
    in turn. At p = A / b the tangent plane G . x = -H (see `_tangent_plane`) holds dyadic points;
    the origin o is one of them about *distance* from p in a random direction of the plane (a
    particular solution plus a grid multiple of an LLL-reduced basis of the integer vectors
    orthogonal to G), d = 2^-e q (A - b o) with |d| about 1 and s = 2^e / (b q), so o + s d = p and
    grad P(p) . d = 0 exactly; each ray is checked exactly (P(o + s d) = 0 and its t-derivative 0).
    The odd q is random in [513, 1023] with *spread*, else 1: a dyadic point p then has a power
    of two for s, a point where the isolators subdivide (0, 1] (a harder, special case).
    With *clip* (a radius about *center*), each ray is a chord of that sphere, as a render meets
    it: o lies near where the tangent line enters the sphere and |d| is the power of two that puts
    the exit in t in (1/2, 1], so that the interval (0, 1] holds the chord (tangent points farther
    than *clip* from the centre are skipped). Raises ValueError when the surface yields no point.

    >>> torus = {(4, 0, 0): 1, (0, 4, 0): 1, (0, 0, 4): 1, (2, 2, 0): 2, (2, 0, 2): 2, (0, 2, 2): 2,
    ...          (2, 0, 0): Fraction(-5, 2), (0, 2, 0): Fraction(-5, 2), (0, 0, 2): Fraction(3, 2),
    ...          (0, 0, 0): Fraction(9, 16)}  # (x^2 + y^2 + z^2 + 3/4)^2 - 4 (x^2 + y^2)
    >>> rays = tangent_rays(torus, np.random.default_rng(2), 4, radius=1.5)
    >>> f = ray_polynomial(torus, rays.origins[0], rays.directions[0])
    >>> s = flint.fmpq(*rays.tangent_t[0].as_integer_ratio())
    >>> f(s) == 0 and f.derivative()(s) == 0
    True
    """
    surface = _prepared(exact_terms)
    n = surface.n
    if points is None:
        points = surface_points(exact_terms, rng, max(1, min(count, 64)), radius, center, **search)
    points = [tuple(Fraction(x) for x in p) for p in points]
    if not points:
        raise ValueError("found no rational point on the surface to make tangent rays at")
    origins, directions, known, exact_t, used = [], [], [], [], []
    attempts = 0
    while len(origins) < count:
        attempts += 1
        if attempts > 50 * count:
            raise RuntimeError(f"made only {len(origins)} of {count} tangent rays")
        p = points[(attempts - 1) % len(points)]
        plane = _tangent_plane(surface, p)
        if plane is None or not _dyadic_tangent_plane(plane):
            continue
        G, H = plane
        g = math.gcd(*G)  # a power of two
        shift = [Fraction(-H * u, g) for u in _solve_dot(np.array(G, dtype=object))]  # G . shift = -H
        basis = _orthogonal_basis(G)
        numer, b = _as_integers(p)
        # An odd factor of d keeps s = 2^e / (b q) off the dyadic points where solvers subdivide.
        odd = int(rng.integers(256, 512)) * 2 + 1 if spread else 1
        # The grid of o: fine enough to land near the target, coarse enough that q b o has few bits.
        size = max(1, math.ceil(max(abs(float(x)) for x in p) + 2 * (distance if clip is None else 2 * clip)))
        bits = 51 - b.bit_length() - size.bit_length() - odd.bit_length()
        if bits < 4:
            continue  # b o would not fit a double
        grid = Fraction(1, 2**bits)
        pf = np.array([float(x) for x in p])
        Gf = np.array([float(x) for x in G])
        w = rng.standard_normal(n)
        w -= w.dot(Gf) / Gf.dot(Gf) * Gf
        w /= np.linalg.norm(w)
        cf = np.zeros(n) if center is None else np.asarray(center, float)
        reach = distance
        if clip is not None:  # back along the line to the sphere: |p - reach w - c| = clip
            pc = pf - cf
            disc = pc.dot(w) ** 2 - (pc.dot(pc) - clip**2)
            if disc <= 0 or pc.dot(pc) >= clip**2:
                continue
            reach = pc.dot(w) + math.sqrt(disc)
            if reach < 1e-3 * clip:
                continue
        target = pf - reach * w - np.array([float(x) for x in shift])
        m, *_ = np.linalg.lstsq(np.array(basis, float).T, target, rcond=None)
        m = [round(Fraction(float(x)) / grid) * grid for x in m]
        o = [shift[i] + sum(mj * row[i] for mj, row in zip(m, basis)) for i in range(n)]
        away = math.dist([float(x) for x in o], pf)
        miss = math.dist([float(x) for x in o], pf - reach * w)
        if miss > (reach / 4 if clip is None else 0.01 * clip):
            continue  # the grid is too coarse for this point's lattice to land near the target
        D = [odd * (numer[i] - b * o[i]) for i in range(n)]  # p - o = D / (b q)
        norm = math.sqrt(sum(float(x) ** 2 for x in D))
        if clip is None:
            e = round(math.log2(norm))
        else:  # |d| = |D| 2^-e in [chord, 2 chord), chord = |exit - o| along p - o = D / (b q)
            of = np.array([float(x) for x in o]) - cf
            u = (pf - cf - of) / away  # (|D| / (b q) = away)
            chord = -of.dot(u) + math.sqrt(max(of.dot(u) ** 2 - (of.dot(of) - clip**2), 0.0))
            e = math.floor(math.log2(norm / chord))
        d = [x * Fraction(2) ** -e for x in D]
        s = Fraction(2) ** e / (b * odd)
        if not representable(o + d, np.float64):
            continue
        f = _scaled(surface, [float(x) for x in o], [float(x) for x in d])[0]
        at = flint.fmpq(s.numerator, s.denominator)
        if f(at) != 0 or f.derivative()(at) != 0:
            raise AssertionError(f"not tangent at {p}: o={o} d={d} s={s}")
        origins.append([float(x) for x in o])
        directions.append([float(x) for x in d])
        known.append(float(s))
        exact_t.append(s)
        used.append(p)
    label = f"{count} rays tangent at {len(set(used))} rational points"
    return TangentRays(np.array(origins), np.array(directions), label, np.array(known), exact_t, used)


def _orthogonal_basis(G: Sequence[int]) -> list[list[int]]:
    """An LLL-reduced basis of the integer vectors orthogonal to the integer vector G (n - 1 of
    them): the kernel of G's 1 x n matrix, by LLL on [I | K G^T] with a large K."""
    n = len(G)
    big = 1 << (2 * max(abs(int(x)) for x in G).bit_length() + 4 * n)
    rows = [[int(i == j) for j in range(n)] + [big * int(G[i])] for i in range(n)]
    reduced = flint.fmpz_mat(rows).lll().tolist()
    basis = [[int(x) for x in row[:n]] for row in reduced if int(row[n]) == 0]
    assert len(basis) == n - 1 and all(sum(a * b for a, b in zip(v, G)) == 0 for v in basis)
    return basis


def random_graph_surface(rng: np.random.Generator, degree: int, count: int = 64, radius: float = 1.0,
                         grid: int | None = None) -> tuple[str, list[tuple[Fraction, ...]]]:
    """A random surface of *degree* in x, y, z, its monomials all present (up to degree 8), and *count*
    rational points on it: (the equation for `algcl.parse`, the points, within *radius* of the origin).

    P(x) = u_3 + F(u_1, u_2) with u = M x for a random unimodular integer matrix M and F a random
    polynomial of *degree* in two variables (dyadic coefficients, leading form nonzero). P is linear
    along the direction M^-1 e_3, so each dyadic (u_1, u_2) on a 1/*grid* grid gives the dyadic point
    x = M^-1 (u_1, u_2, -F(u_1, u_2)); the points are drawn in the ball and kept if there (the default
    grid, 2^max(1, 22 // degree), keeps their denominators below about 2^25). The
    polynomial looks generic to a solver: dense, the ray polynomials of full degree.

    >>> text, pts = random_graph_surface(np.random.default_rng(0), 5, 3)
    >>> import algcl
    >>> terms = factor_polynomials(algcl.parse(text))[0]
    >>> all(sum(c * math.prod(x**k for x, k in zip(p, e)) for e, c in terms.items()) == 0 for p in pts)
    True
    """
    n = 3
    # Above degree 8 a dense P in three variables passes algcl's limit on the work of its ray
    # coefficients: u_1, u_2 then mix x and y only (P is dense in x, y and linear in z).
    mixed = n if degree <= 8 else n - 1
    while True:  # a unimodular M with small entries: a product of elementary shears
        M = np.eye(n, dtype=np.int64)
        for _ in range(6):
            i, j = rng.choice(mixed, 2, replace=False)
            M[i] += int(rng.choice([-1, 1])) * M[j]
        if mixed < n:
            M[n - 1, :n - 1] = rng.integers(-1, 2, n - 1)
        if np.abs(M).max() <= 3:
            break
    Minv = np.rint(np.linalg.inv(M)).astype(np.int64)
    assert (Minv @ M == np.eye(n)).all()
    coeffs = {}
    for i in range(degree + 1):
        for j in range(degree + 1 - i):
            value = int(rng.integers(-8, 9))
            if i + j == degree and value == 0:
                value = 1
            if value:
                coeffs[(i, j)] = Fraction(value, 8)

    def F(u1: Fraction, u2: Fraction) -> Fraction:
        return sum(c * u1**i * u2**j for (i, j), c in coeffs.items())

    def linear(row) -> str:
        return "(" + " + ".join(f"{int(a)}*{v}" for a, v in zip(row, "xyz") if a) + ")"

    u1, u2, u3 = (linear(M[k]) for k in range(n))

    def horner(values: list[str], var: str) -> str:  # values[0] + var (values[1] + var (...))
        out = values[-1]
        for v in reversed(values[:-1]):
            out = f"{v} + {var}*({out})"
        return out

    inner = [horner([str(coeffs.get((i, j), 0)) for j in range(degree + 1 - i)], u2)
             for i in range(degree + 1)]
    text = f"{u3} + {horner([f'({c})' for c in inner], u1)} = 0"
    points: list[tuple[Fraction, ...]] = []
    r2 = Fraction(float(radius)) ** 2
    grid = grid or 2 ** max(1, 22 // degree)
    for _ in range(50 * count):
        if len(points) >= count:
            break
        a, b = (Fraction(int(v), grid) for v in rng.integers(-2 * grid, 2 * grid + 1, 2))
        u = [a, b, -F(a, b)]
        x = tuple(sum(int(Minv[i][k]) * u[k] for k in range(n)) for i in range(n))
        if sum(v * v for v in x) <= r2 and x not in points:
            points.append(x)
    return text, points


def surface_tangent_rays(scene: Scene, rng: np.random.Generator, count: int, radius: float | None = None,
                         params: dict | None = None, **options) -> TangentRays:
    """`tangent_rays` for *scene*'s surface (its largest irreducible factor, as the kernels draw
    it), about the centre of the scene's clip ball, within *radius* (default: the clip radius)."""
    view = scene.view("clip")
    clip = float(np.ravel(view)[0]) if view is not None else 1.0
    parts = factor_polynomials(scene, params)
    terms = max(parts, key=lambda t: max(sum(e) for e in t))
    center = options.pop("center", None)
    if center is None:
        c = scene.view("center")
        center = None if c is None else [float(x) for x in np.ravel(c)]
    return tangent_rays(terms, rng, count, clip if radius is None else radius, center, **options)


# --- Truth and comparison -----------------------------------------------------------------------------

def surface_name(scene: Scene) -> str:
    """A short name for messages: the file name, or the equation for inline text.

    >>> import algcl
    >>> surface_name(algcl.load("sphere")), surface_name(algcl.parse("# a ball\\nx^2 + y^2 + z^2 = 4"))
    ('sphere', 'x^2 + y^2 + z^2 = 4')
    """
    source = scene.source
    if source.filename and not source.filename.startswith("<"):
        return source.filename
    lines = [ln.strip() for ln in source.text.splitlines() if ln.strip() and not ln.strip().startswith("#")]
    return next((ln for ln in lines if not ln.startswith(("view", "param", "light", "vars"))), source.text)


@dataclass
class Truth:
    """Certified first roots for a set of rays: *t* (inf where there is no root in (tmin, tmax], nan
    where the ray lies on the surface), *multiplicity* (0 where none, `ON_SURFACE` on it),
    *separation* (`Root.separation`, within its factor: how far the nearest other root is; inf
    where none),
    *condition* (`root_condition` about o + tmin d; inf at multiple roots, nan where no root);
    *part*, the factor of P holding the first root (-1 where none)."""

    origins: np.ndarray
    directions: np.ndarray
    tmin: float
    tmax: float
    t: np.ndarray
    multiplicity: np.ndarray
    separation: np.ndarray
    condition: np.ndarray
    part: np.ndarray
    roots: list[Root | None]


def factor_polynomials(scene: Scene, params: dict | None = None, precision: str = "double") -> list[dict]:
    """The exact polynomial of each irreducible factor of P that the kernels draw separately (P
    itself for a compiler without factors), with the parameters as the kernel receives them."""
    surface = scene.surface
    values = scene._param_vector(params)[:len(surface.params)]
    if precision == "float":
        values = values.astype(np.float32).astype(np.float64)
    parts = range(len(surface.part_degrees)) if hasattr(surface, "part_degrees") else [None]
    return [surface.exact_polynomial(values.tolist()) if k is None else
            surface.exact_polynomial(values.tolist(), part=k) for k in parts]


def _first_of_parts(parts: list[_Surface], o, d, tmin: float, tmax: float) -> tuple[Root | None, int, float]:
    """The first root over the factors, the factor it is in, and its condition there. Its
    multiplicity is the largest within any factor having it (what a root finder meets)."""
    t0 = tmin if math.isfinite(tmin) else 0.0
    found = []
    for k, surface in enumerate(parts):
        q, factor = _scaled(surface, o, d)
        r = certified_first_root(q, tmin, tmax)
        if r is not None and r.on_surface:
            return r, k, math.nan
        if r is not None:
            found.append((r, k, surface, q, factor))
    if not found:
        return None, -1, math.nan
    first = min(found, key=lambda f: f[0].lower)
    shared = [f for f in found if f[0].lower <= first[0].upper]  # the same root in several factors
    best = max(shared, key=lambda f: f[0].multiplicity)
    r, k, surface, q, factor = best
    condition = math.inf if r.multiplicity > 1 else _condition(surface, q, factor, o, d, r.t, t0)
    return r, k, condition


def truth(scene: Scene, origins: ArrayLike, directions: ArrayLike, tmin: float = 0.0, tmax: float = math.inf,
          params: dict | None = None, precision: str = "double") -> Truth:
    """The certified first root in (tmin, tmax] of each ray, for *scene*'s surface with *params*.

    Each irreducible factor the compiler draws separately is solved on its own, as the kernels do
    (a double sphere is a sphere): the first root is the first over the factors, its multiplicity
    the one within its factor. With ``precision="float"`` the problem is first rounded as a float
    kernel receives it: rays, parameters, tmin and tmax to float32 (constants in the equation stay
    as double sees them).

    >>> import algcl
    >>> found = truth(algcl.load("sphere"), [[0, 0, -5], [0, 3, -5]], [[0, 0, 1], [0, 0, 1]])
    >>> found.t.tolist(), found.multiplicity.tolist()
    ([4.0, inf], [1, 0])
    """
    o = np.asarray(origins, np.float64).reshape(-1, scene.surface.dimension)
    d = np.asarray(directions, np.float64).reshape(o.shape)
    if precision == "float":
        o, d = o.astype(np.float32).astype(np.float64), d.astype(np.float32).astype(np.float64)
        tmin, tmax = float(np.float32(tmin)), float(np.float32(tmax))
    parts = [_prepared(terms) for terms in factor_polynomials(scene, params, precision)]
    roots, part, condition = [], [], []
    for oi, di in zip(o, d):
        r, k, c = _first_of_parts(parts, oi, di, tmin, tmax)
        roots.append(r)
        part.append(k)
        condition.append(c)
    t = np.array([math.inf if r is None else r.t for r in roots], np.float64)
    mult = np.array([0 if r is None else r.multiplicity for r in roots], np.int64)
    gap = np.array([math.inf if r is None else r.separation for r in roots], np.float64)
    return Truth(o, d, tmin, tmax, t, mult, gap, np.array(condition, np.float64), np.array(part), roots)


@dataclass(frozen=True)
class Failure:
    """One ray on which the solver disagrees with the truth."""

    index: int
    origin: tuple[float, ...]
    direction: tuple[float, ...]
    true_t: float
    multiplicity: int
    got_t: float
    reason: str
    condition: float = math.nan

    def __str__(self) -> str:
        return (f"ray {self.index}: origin={list(self.origin)!r} direction={list(self.direction)!r} "
                f"true t={self.true_t!r} (multiplicity {self.multiplicity}, condition {self.condition:.3g}) "
                f"got t={self.got_t!r}: {self.reason}")


@dataclass
class Comparison:
    """A solver's answers against the certified truth, for one surface, solver and precision."""

    surface: str
    solver: str
    precision: str
    truth: Truth
    got: np.ndarray  # the solver's t per ray (inf: no hit)

    @property
    def true_t(self) -> np.ndarray:
        return self.truth.t

    @property
    def multiplicity(self) -> np.ndarray:
        return self.truth.multiplicity

    @property
    def checked(self) -> np.ndarray:
        """Rays with a definite answer (not lying on the surface)."""
        return self.multiplicity != ON_SURFACE

    @property
    def true_hit(self) -> np.ndarray:
        return np.isfinite(self.true_t)

    @property
    def got_hit(self) -> np.ndarray:
        return np.isfinite(self.got)

    @property
    def both_hit(self) -> np.ndarray:
        return self.true_hit & self.got_hit

    @property
    def agreement(self) -> float:
        """The fraction of checked rays on which hit/miss agree (1.0 when there are none)."""
        checked = self.checked
        if not checked.any():
            return 1.0
        return float(np.mean((self.true_hit == self.got_hit)[checked]))

    @property
    def rel_errors(self) -> np.ndarray:
        """|t - t_true| / max(1, |t_true|) per ray: nan unless both hit."""
        err = np.full(len(self.got), np.nan)
        both = self.both_hit
        err[both] = np.abs(self.got[both] - self.true_t[both]) / np.maximum(1.0, np.abs(self.true_t[both]))
        return err

    def well_conditioned(self, max_condition: float = math.inf) -> np.ndarray:
        """Rays whose first root has `Truth.condition` <= *max_condition* (all rays if it is inf:
        near-tangent rays, roots in clusters and far expansion points give large conditions)."""
        if max_condition == math.inf:
            return np.ones(len(self.got), bool)
        return self.truth.condition <= max_condition

    def max_rel_error(self, multiplicity: int | None = 1, max_condition: float = math.inf) -> float:
        """The largest `rel_errors` over rays where both hit whose first root has this multiplicity
        (any, if None) and condition; 0.0 when there are none."""
        mask = self.both_hit & self.well_conditioned(max_condition)
        if multiplicity is not None:
            mask &= self.multiplicity == multiplicity
        return float(np.max(self.rel_errors[mask])) if mask.any() else 0.0

    def found(self, rtol: float) -> float:
        """The fraction of rays with a true root on which the solver hits within *rtol* of it."""
        mask = self.true_hit & self.checked
        if not mask.any():
            return 1.0
        return float(np.mean(self.rel_errors[mask] <= rtol))

    def failures(self, rtol: float = 1e-9, rtol_multiple: float | None = None,
                 max_condition: float = math.inf) -> list[Failure]:
        """Rays where hit/miss disagree, or the error exceeds *rtol* (simple first roots with a
        condition up to *max_condition*, see `well_conditioned`) or *rtol_multiple* (multiple first
        roots; unchecked if None). Rays on the surface, and the errors of simple roots worse
        conditioned than *max_condition*, are not checked."""
        out = []
        err = self.rel_errors
        conditioned = self.well_conditioned(max_condition)
        for i in np.flatnonzero(self.checked):
            m, true_t, got = int(self.multiplicity[i]), float(self.true_t[i]), float(self.got[i])
            if self.true_hit[i] != self.got_hit[i]:
                reason = "missed the surface" if self.true_hit[i] else "hit where there is no root"
            else:
                limit = (rtol if conditioned[i] else None) if m == 1 else rtol_multiple
                if not self.true_hit[i] or limit is None or err[i] <= limit:
                    continue
                reason = f"error {err[i]:.3g} > {limit:g} (relative to max(1, |t|))"
            out.append(Failure(int(i), tuple(self.truth.origins[i].tolist()),
                               tuple(self.truth.directions[i].tolist()), true_t, m, got, reason,
                               float(self.truth.condition[i])))
        return out

    def summary(self) -> str:
        """One line: surface, solver, precision, counts, agreement, the largest errors."""
        n, on = len(self.got), int(np.sum(~self.checked))
        multiple = int(np.sum(self.checked & (self.multiplicity > 1)))
        hits = int(np.sum(self.true_hit))
        return (f"{self.surface} [{self.solver}, {self.precision}]: {n} rays ({hits} hit, "
                f"{multiple} multiple first roots, {on} on the surface): agreement {self.agreement:.4%}, "
                f"max rel error {self.max_rel_error(1):.3g} (simple), {self.max_rel_error(None):.3g} (all)")

    def report(self, rtol: float = 1e-9, rtol_multiple: float | None = None,
               max_condition: float = math.inf, limit: int = 8) -> str:
        """`summary` and the first *limit* `failures`, for an assertion message."""
        fails = self.failures(rtol, rtol_multiple, max_condition)
        lines = [self.summary(), f"{len(fails)} failures (rtol {rtol:g}, multiple roots {rtol_multiple}, "
                                 f"max condition {max_condition:g}):"]
        lines += [f"  {f}" for f in fails[:limit]]
        if len(fails) > limit:
            lines.append(f"  ... and {len(fails) - limit} more")
        return "\n".join(lines)


def compare(scene: Scene, origins: ArrayLike, directions: ArrayLike, solver: str, precision: str = "double",
            tmin: float = 0.0, tmax: float = math.inf, params: dict | None = None, *,
            reference: Truth | None = None, **intersect_options) -> Comparison:
    """Run ``scene.intersect`` with this solver and precision and compare it with the certified truth.

    *reference* reuses a `truth` computed before for the same rays, interval and precision (truth is
    the slow part: share it across solvers). Other keywords go to ``scene.intersect`` (``tolerance``).

    >>> import algcl
    >>> c = compare(algcl.load("sphere"), [[0, 0, -5], [0, 3, -5]], [[0, 0, 1], [0, 0, 1]], "closed")
    >>> c.agreement, c.max_rel_error() < 1e-12, c.failures()
    (1.0, True, [])
    """
    if reference is None:
        reference = truth(scene, origins, directions, tmin, tmax, params, precision)
    got = scene.intersect(origins, directions, tmin=tmin, tmax=tmax, solver=solver, precision=precision,
                          params=params, **intersect_options)
    return Comparison(surface_name(scene), solver, precision, reference, np.asarray(got, np.float64))
