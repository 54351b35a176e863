"""Scene.intersect against certified ground truth (algcl/certify.py): every solver that handles the
degree, in double and float precision, on a sphere, a torus and Steiner's surface; and the harness.

The truth is exact: rays as the dyadic rationals their floats are, P(o + t d) with rational
coefficients, roots isolated by FLINT/Arb. Each (surface, solver, precision, lanes) builds one
OpenCL program, so the surfaces and ray sets are few and shared (`scene`, `rays`, `reference` cache
them, across devices and packet widths). The intersections run on each test device (the `device`
fixture) at each packet width (`lanes`: one ray a work-item and the device's packets by default;
tests/conftest.py), every width held to the same bars. The figures in comments were measured with
PoCL's CPU device.
"""

import doctest
import functools
import math
import zlib
from fractions import Fraction

import flint
import numpy as np
import pytest
import sympy

import algcl
from algcl import certify
from algcl.certify import ON_SURFACE, Rays, certified_first_root, ray_polynomial
from algcl.program import SOLVERS

# A torus about the z axis: R = 1, r = 1/2, so R^2 - r^2 = 3/4 is exact and the kernel sees the same
# surface as the truth.
TORUS = "(x^2 + y^2 + z^2 + 1 - 1/4)^2 - 4 (x^2 + y^2) = 0"
SURFACES = {  # name: (how to make the scene, radius of a ball holding the interesting part)
    "sphere": (lambda: algcl.load("sphere"), 1.0),
    "torus": (lambda: algcl.parse(TORUS), 1.5),
    "steiner": (lambda: algcl.load("steiner"), 0.75),  # the real surface lies in |x|, |y|, |z| <= 1/2
}
CAMERA = 1000.0  # distance of the far camera from the surface's centre

# The double-precision bars: hit/miss agreement, and |t - t_true| <= RTOL max(1, |t|)
# on rays whose first root is simple and not ill-conditioned: `certify.root_condition` kappa <=
# CONDITION. Measured, the closed solver's error is at most 16 u kappa (u = 2^-53) on every ray set,
# so kappa <= 1e5 means errors below ~2e-10 from a sound solver; beyond it, near-tangent rays and
# root clusters lose digits whatever the solver (a Steiner ray with roots 2.24880, 2.25325, 2.25420,
# kappa 1.8e7, got errors of 1.4e-9 from all). This excludes 17 of Steiner's 1079 hits, none elsewhere.
AGREEMENT = 0.9999
RTOL = 1e-9
CONDITION = 1e5


@functools.cache
def scene(name: str):
    return SURFACES[name][0]()


def _q(x) -> sympy.Rational:
    """The exact rational value of a float or Fraction, for SymPy."""
    f = Fraction(x)
    return sympy.Rational(f.numerator, f.denominator)


def _rng(*key) -> np.random.Generator:
    return np.random.default_rng(zlib.crc32(repr(key).encode()))


@functools.cache
def rays(kind: str, name: str = "sphere") -> Rays:
    """The shared ray sets, seeded by their name."""
    radius, rng = SURFACES[name][1], _rng(kind, name)
    if kind == "ball":
        return certify.through_ball(rng, 2000, radius)
    if kind == "camera":
        return certify.from_camera(rng, 500, CAMERA, radius)
    if kind == "tangent":
        return certify.tangent_to_sphere(rng, 1000)
    if kind == "tangent32":  # exact in float32 too, so both precisions see the same tangent rays
        return certify.tangent_to_sphere(rng, 1000, dtype=np.float32)
    if kind == "triple point":
        return certify.aimed_at(rng, [(0, 0, 0)], 300)
    if kind == "double lines":
        return certify.aimed_at(rng, [(0.25, 0, 0), (0, -0.125, 0), (0, 0, 0.375)], 100)
    raise KeyError(kind)


def interval(kind: str, name: str) -> tuple[float, float]:
    if kind == "camera":  # a bracket around the surface, as render's clip sphere gives
        radius = SURFACES[name][1]
        return CAMERA - 2 * radius, CAMERA + 2 * radius
    return 0.0, math.inf


@functools.cache
def reference(kind: str, name: str, precision: str, tmin: float = 0.0,
              tmax: float = math.inf) -> certify.Truth:
    r = rays(kind, name)
    return certify.truth(scene(name), r.origins, r.directions, tmin, tmax, precision=precision)


def compare(kind: str, name: str, solver: str, precision: str, tmin: float = 0.0,
            tmax: float = math.inf, *, device=None, lanes: int | None = 1,
            **options) -> certify.Comparison:
    surface = scene(name).surface
    degree = getattr(surface, "max_part_degree", surface.degree)  # the largest factor drawn
    if SOLVERS[solver] < degree:
        pytest.skip(f"the {solver} solver handles degree <= {SOLVERS[solver]}, {name} has degree {degree}")
    r = rays(kind, name)
    return certify.compare(scene(name), r.origins, r.directions, solver, precision, tmin, tmax,
                           reference=reference(kind, name, precision, tmin, tmax), device=device, lanes=lanes,
                           **options)


def cases(names, known: dict | None = None, fast=()):
    """(surface, solver) for every solver; *known* maps (surface, solver) to the reason of a known
    failure (an xfail: strict, so a fix shows up as XPASS and the mark must go); the pairs not in
    *fast* are marked slow (each builds a program: the fast subset keeps a few)."""
    out = []
    for name in names:
        for solver in SOLVERS:
            reason = (known or {}).get((name, solver))
            marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
            if (name, solver) not in fast:
                marks.append(pytest.mark.slow)
            out.append(pytest.param(name, solver, marks=marks, id=f"{name}-{solver}"))
    return out


# --- The harness itself -----------------------------------------------------------------------------

@pytest.mark.slow
def test_harness_docstring_examples():
    result = doctest.testmod(certify)
    assert result.attempted > 10 and result.failed == 0


def test_first_root_of_a_polynomial_with_known_roots():
    t = flint.fmpz_poly([0, 1])
    p = 7 * (3 * t - 1) * (t - 2) ** 2 * (t + 1) * (t**2 + 1) * (t - 5) ** 3
    first = certified_first_root(p, 0.0)
    assert (first.t, first.multiplicity) == (1 / 3, 1)
    assert first.lower <= Fraction(1, 3) <= first.upper and first.upper - first.lower < Fraction(1, 2**70)
    assert certified_first_root(p, 1 / 3) == certify.Root(1 / 3, 1)  # float(1/3) < 1/3: the root is in
    assert certified_first_root(p, math.nextafter(1 / 3, 1)) == certify.Root(2.0, 2)
    assert certified_first_root(p, 2.0) == certify.Root(5.0, 3)  # a root at tmin is excluded
    assert certified_first_root(p, 2.0, 5.0) == certify.Root(5.0, 3)  # ... and at tmax included
    assert certified_first_root(p, 2.0, 4.999) is None
    assert certified_first_root(p, -math.inf, 0.0) == certify.Root(-1.0, 1)
    assert certified_first_root(p, -1.0, 0.0) is None
    assert certified_first_root(flint.fmpq_poly([flint.fmpq(-1, 3), 1]), 0.0) == certify.Root(1 / 3, 1)
    with pytest.raises(ValueError):
        certified_first_root(p, 1.0, 1.0)


def test_first_root_at_the_resolution_of_doubles():
    t = flint.fmpz_poly([0, 1])
    p = t**2 - 2
    sqrt2 = math.sqrt(2)  # 1.4142135623730951 > sqrt(2)
    assert certified_first_root(p, math.nextafter(sqrt2, 0)) == certify.Root(sqrt2, 1)
    assert certified_first_root(p, sqrt2) is None
    assert certified_first_root(p, -2.0, -sqrt2) is None  # -1.4142135623730951 < -sqrt(2)
    # Two simple roots 2^-60 apart: told apart, in order, with their separation.
    q = (t - 1) * (2**60 * t - (2**60 + 1))
    first = certified_first_root(q, 0.0)
    assert (first.t, first.multiplicity) == (1.0, 1) and first.separation == pytest.approx(2.0**-60)
    assert certified_first_root(q, 1.0) == certify.Root(1.0 + 2.0**-60, 1)
    # A simple root next to a double one: all three counted right.
    r = (t - 1) ** 2 * (2**40 * t - (2**40 - 1))
    assert certified_first_root(r, 0.0) == certify.Root(1 - 2.0**-40, 1)
    assert certified_first_root(r, 1 - 2.0**-40) == certify.Root(1.0, 2)


def test_first_root_of_degenerate_polynomials():
    assert certified_first_root(flint.fmpz_poly([0])).on_surface
    assert certified_first_root(flint.fmpz_poly([0])).multiplicity == ON_SURFACE
    assert certified_first_root(flint.fmpz_poly([5])) is None
    assert certified_first_root(flint.fmpz_poly([1, 0, 1])) is None  # t^2 + 1: no real root


@pytest.mark.parametrize("n", [2, 3, 4])
def test_ray_polynomial_is_exact(n):
    """Against SymPy's exact expansion, on a random polynomial of degree 7 with rational
    coefficients and rays with floats of very different sizes."""
    rng = _rng("ray polynomial", n)
    exponents = {tuple(int(k) for k in rng.integers(0, 4, n)) for _ in range(12)}
    exponents |= {(0,) * n, (7,) + (0,) * (n - 1)}
    terms = {e: Fraction(int(rng.integers(-50, 50)) or 1, int(rng.integers(1, 30))) for e in exponents}
    tsym = sympy.Symbol("t")
    for _ in range(4):
        o = rng.standard_normal(n) * 10.0 ** rng.integers(-8, 9, n)
        d = rng.standard_normal(n) * 10.0 ** rng.integers(-3, 4, n)
        line = [_q(a) + _q(b) * tsym for a, b in zip(o, d)]
        want = sympy.Poly(sum(_q(c) * sympy.Mul(*[x**k for x, k in zip(line, e)]) for e, c in terms.items()),
                          tsym)
        got = ray_polynomial(terms, o, d)
        ratio = sympy.Rational(int(got.coeffs()[-1])) / want.LC()
        assert ratio > 0
        assert [sympy.Rational(int(c)) for c in got.coeffs()][::-1] == [ratio * c for c in want.all_coeffs()]


def test_ray_polynomial_of_a_parsed_surface_with_parameters():
    s = algcl.parse("param a = 0.3\nx^2 + a*y^2 + z^3/3 - sqrt(2)")
    o, d = (0.5, -1.25, 2.0), (1.0, 0.1, -0.5)
    terms = s.surface.exact_polynomial([0.7])
    got = ray_polynomial(terms, o, d)
    x, y, z = (_q(a) + _q(b) * sympy.Symbol("t") for a, b in zip(o, d))
    want = sympy.Poly(x**2 + _q(0.7) * y**2 + z**3 / 3 - _q(math.sqrt(2)), sympy.Symbol("t"))
    assert sympy.Poly(list(map(int, got.coeffs()))[::-1], sympy.Symbol("t")).monic() == want.monic()


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_tangent_rays_have_an_exact_double_root(dtype):
    sphere = algcl.parse("(x - 1/2)^2 + (y + 1/4)^2 + (z - 1)^2 = 9/4")
    r = certify.tangent_to_sphere(_rng("tangent", dtype.__name__), 200, 1.5, (0.5, -0.25, 1.0), dtype=dtype)
    for a in (r.origins, r.directions):
        assert np.array_equal(a.astype(dtype), a)
    truth = certify.truth(sphere, r.origins, r.directions)
    assert (truth.multiplicity == 2).all()
    assert np.array_equal(truth.t, r.known_root)
    # About distance * r = 3 from the tangent point (the grid moves it a little).
    assert np.all(np.abs(np.linalg.norm(r.origins - (0.5, -0.25, 1.0), axis=1) - 1.5 * math.sqrt(5)) < 0.5)


def test_aimed_rays_pass_through_their_point_with_its_multiplicity():
    steiner = scene("steiner")
    terms = steiner.surface.exact_polynomial()
    for kind, multiplicity in (("triple point", 3), ("double lines", 2)):
        r = rays(kind, "steiner")
        for o, d, t in zip(r.origins[:40], r.directions[:40], r.known_root[:40]):
            p = ray_polynomial(terms, o, d)
            root = certified_first_root(p, math.nextafter(t, 0), t)
            assert root == certify.Root(t, multiplicity), (kind, o, d)


def test_truth_solves_each_factor_as_the_kernels_do():
    """A double sphere is drawn as a sphere (simple roots); a product's first root is the first over
    its factors, and a root shared by two factors is simple in each."""
    double = algcl.parse("(x^2 + y^2 + z^2 - 1)^2")
    truth = certify.truth(double, [(0, 0, -5)], [(0, 0, 1)])
    assert (truth.t[0], truth.multiplicity[0]) == (4.0, 1)
    two = algcl.parse("(x^2 + y^2 + z^2 - 1) * ((x - 3/2)^2 + y^2 + z^2 - 1)")
    unit = next(k for k, terms in enumerate(certify.factor_polynomials(two)) if terms.get((1, 0, 0)) is None)
    origins, directions = [(-5, 0, 0), (5, 0, 0), (0.75, -5, 0)], [(1, 0, 0), (-1, 0, 0), (0, 1, 0)]
    truth = certify.truth(two, origins, directions)
    assert truth.t[:2].tolist() == [4.0, 2.5] and truth.part[0] == unit and truth.part[1] != unit
    # x = 3/4 is the plane of the circle where the spheres meet: both factors have the root there.
    assert truth.t[2] == pytest.approx(5 - math.sqrt(7) / 4, rel=1e-15) and truth.multiplicity[2] == 1
    plane = algcl.parse("(x^2 + y^2 + z^2 - 1)^2 * (x - 1/2)")
    truth = certify.truth(plane, [(-5, 0, 0), (3, 0, 2)], [(1, 0, 0), (-1, 0, 0)])
    assert truth.t.tolist() == [4.0, 2.5] and truth.multiplicity.tolist() == [1, 1]
    assert truth.part[0] != truth.part[1]
    assert certify.truth(plane, [(0.5, -5, 0)], [(0, 1, 0)]).multiplicity[0] == ON_SURFACE  # in the plane


def test_comparison_bookkeeping():
    origins, directions = np.zeros((4, 3)), np.tile([0.0, 0.0, 1.0], (4, 1))
    truth = certify.Truth(origins, directions, 0.0, math.inf, np.array([1.0, 2.0, math.inf, math.nan]),
                          np.array([1, 2, 0, ON_SURFACE]), np.array([1.0, 0.0, math.inf, math.inf]),
                          np.array([10.0, math.inf, math.nan, math.nan]), np.array([0, 0, -1, 0]), [None] * 4)
    got = np.array([1.0 + 1e-6, math.inf, 3.0, 0.5])
    c = certify.Comparison("a surface", "a solver", "double", truth, got)
    assert c.agreement == pytest.approx(1 / 3)  # the ray on the surface is not counted
    assert c.max_rel_error() == pytest.approx(1e-6)
    fails = c.failures(rtol=1e-9)
    assert [f.index for f in fails] == [0, 1, 2]
    assert "missed the surface" in str(fails[1]) and "no root" in str(fails[2])
    report = c.report()
    for part in ("a surface [a solver, double]", "ray 1: origin=[0.0, 0.0, 0.0]", "got t=inf"):
        assert part in report


# --- Double precision ------------------------------------------------------------------------------

@pytest.mark.usefixtures("needs_double")
@pytest.mark.parametrize("solver", list(SOLVERS))
def test_sphere_exactly_known_roots(solver, device, lanes):
    """From (0,0,-5) along the axes t = 4 (t = 2 for a direction of length 2); from the centre t = 1."""
    s = scene("sphere")
    origins = [(0, 0, -5), (0, 0, 5), (5, 0, 0), (0, -5, 0), (0, 0, -5)] + [(0, 0, 0)] * 6
    directions = [(0, 0, 1), (0, 0, -1), (-1, 0, 0), (0, 1, 0), (0, 0, 2),
                  (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    want = [4.0, 4.0, 4.0, 4.0, 2.0] + [1.0] * 6
    c = certify.compare(s, origins, directions, solver, "double", device=device, lanes=lanes)
    assert c.true_t.tolist() == want and (c.multiplicity == 1).all()
    # Measured: closed exact; descartes within 3e-16.
    np.testing.assert_allclose(c.got, want, rtol=1e-12, err_msg=c.report())


@pytest.mark.parametrize("name, solver", cases(SURFACES))
@pytest.mark.usefixtures("needs_double")
def test_random_rays_through_the_surface(name, solver, device, lanes):
    """2000 rays through the ball. Measured max errors (kappa <= 1e5), agreement 100%: sphere
    6.7e-15 closed, 2.4e-12 descartes, bernstein and sturm; torus 6.5e-13 closed, 5.6e-12 to 5.9e-12
    the others; steiner 5.2e-12 closed, 5.3e-12 descartes, 6.1e-12 bernstein, sturm within bars."""
    c = compare("ball", name, solver, "double", device=device, lanes=lanes)
    assert c.agreement >= AGREEMENT, c.report(RTOL, None, CONDITION)
    assert not c.failures(RTOL, None, CONDITION), c.report(RTOL, None, CONDITION)


@pytest.mark.parametrize("name, solver", cases(["torus", "steiner"], fast={("steiner", "bernstein")}))
@pytest.mark.usefixtures("needs_double")
def test_answers_do_not_depend_on_fused_multiply_adds(name, solver, device, lanes):
    """The same 2000 rays with the compiler free to fuse a * b + c (OpenCL C's default, which PoCL
    takes) and forbidden to (``contract=False``): both meet the bars, they agree on every hit and
    miss, and their roots differ by no more than the bars allow either."""
    fused = compare("ball", name, solver, "double", device=device, lanes=lanes)
    plain = compare("ball", name, solver, "double", device=device, lanes=lanes, contract=False)
    for c in (fused, plain):
        assert c.agreement >= AGREEMENT, c.report(RTOL, None, CONDITION)
        assert not c.failures(RTOL, None, CONDITION), c.report(RTOL, None, CONDITION)
    assert np.array_equal(np.isfinite(fused.got), np.isfinite(plain.got))
    hit = np.isfinite(fused.got) & (fused.truth.condition <= CONDITION)
    np.testing.assert_allclose(plain.got[hit], fused.got[hit], rtol=2 * RTOL, atol=2 * RTOL)


@pytest.mark.parametrize("name, solver", cases(SURFACES, fast={("torus", "closed")}))
@pytest.mark.usefixtures("needs_double")
def test_far_camera_with_a_bracketing_interval(name, solver, device, lanes):
    """500 rays from 1000 units away with (tmin, tmax] around the surface (as render's clip gives):
    measured max errors 1e-16 to 3e-15 (1.2e-14 counting ill-conditioned roots), agreement 100%, for
    all four solvers."""
    c = compare("camera", name, solver, "double", *interval("camera", name), device=device, lanes=lanes)
    assert c.agreement >= AGREEMENT, c.report(RTOL, None, CONDITION)
    assert not c.failures(RTOL, None, CONDITION), c.report(RTOL, None, CONDITION)


@pytest.mark.parametrize("name, solver", cases(SURFACES))
@pytest.mark.usefixtures("needs_double")
def test_far_camera_with_tmin_0_and_tmax_inf(name, solver, device, lanes):
    """The same 500 rays with the default interval (0, inf]: intersect narrows it to where roots
    can be, and expands about a point there rather than about the far eye. Measured: agreement 100%
    and max errors 1.1e-16 to 3.2e-15 (sphere), 2.2e-15 to 5.6e-15 (torus), 1.8e-14 to 2.6e-14
    (Steiner) for closed, descartes, bernstein and sturm."""
    c = compare("camera", name, solver, "double", device=device, lanes=lanes)
    assert c.agreement >= AGREEMENT, c.report(RTOL)
    assert not c.failures(RTOL), c.report(RTOL)  # no exemption: the kernel picks the expansion point


@pytest.mark.parametrize("tmax", [math.inf, 10.0])
@pytest.mark.parametrize("name, solver", cases(["sphere"]))
@pytest.mark.usefixtures("needs_double")
def test_tangent_rays_find_the_double_root(name, solver, tmax, device, lanes):
    """1000 rays exactly tangent to the unit sphere (a double root at t in [1.4, 4.3], no other):
    found within 1e-6 on >= 99%. Measured: 100% for all four solvers with either tmax (descartes and
    bernstein report a double root that rounding turned into a complex pair: see LOST_PAIR_WIDTH in
    solve_descartes.cl)."""
    c = compare("tangent", name, solver, "double", 0.0, tmax, device=device, lanes=lanes)
    assert (c.multiplicity == 2).all()
    assert c.found(1e-6) >= 0.99, c.report(RTOL, 1e-6)


@pytest.mark.parametrize("name, solver", cases(["steiner"]))
@pytest.mark.usefixtures("needs_double")
def test_steiner_triple_point(name, solver, device, lanes):
    """300 rays through the triple point at the origin (t = 2): where it is the first root (147
    rays, multiplicity 3) it is found within 1e-3 (measured max error 4.2e-5 closed, 5.4e-5
    descartes: ~ eps^(1/3)); hit/miss agrees on all rays."""
    c = compare("triple point", name, solver, "double", device=device, lanes=lanes)
    at_point = c.true_t == rays("triple point", name).known_root
    assert at_point.sum() > 100 and (c.multiplicity[at_point] == 3).all()
    assert c.agreement >= AGREEMENT, c.report(RTOL, 1e-3, CONDITION)
    assert np.all(c.rel_errors[at_point] <= 1e-3), c.report(RTOL, 1e-3, CONDITION)


@pytest.mark.parametrize("name, solver", cases(["steiner"]))
@pytest.mark.usefixtures("needs_double")
def test_steiner_double_lines(name, solver, device, lanes):
    """300 rays through points of the double lines on the axes (t = 2, multiplicity 2 where first,
    145 rays): the same bar as tangent rays, found within 1e-6 on >= 99% of those. Measured: 100%
    for every solver, max error 4e-7 to 9e-7."""
    c = compare("double lines", name, solver, "double", device=device, lanes=lanes)
    at_point = c.true_t == rays("double lines", name).known_root
    assert at_point.sum() > 100 and (c.multiplicity[at_point] == 2).all()
    assert np.mean(c.rel_errors[at_point] <= 1e-6) >= 0.99, c.report(RTOL, 1e-6, CONDITION)


@functools.cache
def two_spheres():
    """A product of two spheres, 1000 rays through both and their certified truth."""
    two = algcl.parse("(x^2 + y^2 + z^2 - 1) * ((x - 3/2)^2 + y^2 + z^2 - 1)")
    r = certify.through_ball(_rng("two spheres"), 1000, 1.8, (0.75, 0, 0))
    return two, r, certify.truth(two, r.origins, r.directions)


@pytest.mark.slow
@pytest.mark.usefixtures("needs_double")
@pytest.mark.parametrize("solver", ["auto", "bernstein"])
def test_a_product_of_two_spheres(solver, device, lanes):
    """Each factor is intersected on its own and the first hit wins, per lane in a packet: 1000 rays
    through both spheres, with the default solver (the closed forms) and an isolator. Measured:
    agreement 100%, max error 1.0e-14 (closed)."""
    two, r, truth = two_spheres()
    c = certify.compare(two, r.origins, r.directions, solver, "double", reference=truth, device=device,
                        lanes=lanes)
    assert set(c.truth.part[c.true_hit].tolist()) == {0, 1}
    assert c.agreement >= AGREEMENT, c.report(RTOL, None, CONDITION)
    assert not c.failures(RTOL, None, CONDITION), c.report(RTOL, None, CONDITION)


# --- Float precision: what it achieves --------------------------------------------------------------
# The truth is for the problem as a float kernel receives it (rays and interval rounded to float32).
# Errors are taken on simple first roots with kappa <= FLOAT_CONDITION (u kappa <= 6e-4 for
# u = 2^-24); the bars are a little worse than the measured figures in the comments.

FLOAT_CONDITION = 1e4
FLOAT_BARS = {  # (rays, surface, solver): (min agreement, max 99th percentile error, max error)
    ("ball", "sphere", "closed"): (0.9999, 3e-6, 1e-5),  # 100%, p99 8.5e-7, max 2.0e-6
    ("ball", "sphere", "descartes"): (0.9999, 1e-5, 1e-5),  # 100%, p99 2.8e-6, max 3.3e-6
    ("ball", "torus", "closed"): (0.99, 3e-3, 0.5),  # 99.3%, p99 9.8e-4, max 0.29 (a wrong root)
    ("ball", "torus", "descartes"): (0.999, 3e-4, 3e-3),  # 100%, p99 9e-5, max 8.3e-4
    ("ball", "steiner", "closed"): (0.99, 0.35, 1.0),  # 99.2%, max 0.94 (wrong roots)
    # Ray 196 (o = (-0.364, 0.561, -2.148)) gets a root at t = 1.71 from every solver in float: its
    # float coefficients over the narrowed interval have one there (true t = 2.37); hence max 0.36.
    ("ball", "steiner", "descartes"): (0.995, 1e-3, 0.4),  # 99.75%, max 0.36 (ray 196)
    ("camera", "sphere", "closed"): (0.9999, 1e-7, 1e-7),  # 100%, p99 3.0e-8, max 3.1e-8 (bracketed)
    ("camera", "sphere", "descartes"): (0.9999, 1e-7, 1e-7),  # 100%, p99 3.0e-8, max 3.2e-8
    ("camera", "torus", "closed"): (0.9999, 5e-7, 1e-6),  # 100%, p99 9.0e-8, max 1.4e-7
    ("camera", "torus", "descartes"): (0.9999, 5e-7, 1e-6),  # 100%, p99 9.8e-8, max 1.9e-7
    ("camera", "steiner", "closed"): (0.985, 3e-6, 1e-5),  # 99.2%, p99 6.9e-7, max 1.5e-6
    ("camera", "steiner", "descartes"): (0.99, 3e-6, 1e-5),  # 99.6%, p99 5.7e-7, max 1.9e-6
    ("ball", "sphere", "bernstein"): (0.9999, 1e-5, 1e-5),  # 100%, p99 2.8e-6, max 3.3e-6
    ("ball", "torus", "bernstein"): (0.999, 3e-4, 3e-3),  # 100%, p99 9.6e-5, max 7.7e-4
    ("ball", "steiner", "bernstein"): (0.995, 1e-3, 0.4),  # 99.7%, max 0.36 (ray 196)
    ("camera", "sphere", "bernstein"): (0.9999, 1e-7, 1e-7),  # 100%, p99 3.0e-8, max 3.2e-8
    ("camera", "torus", "bernstein"): (0.9999, 5e-7, 1e-6),  # 100%, p99 9.0e-8, max 1.4e-7
    ("camera", "steiner", "bernstein"): (0.99, 3e-6, 1e-5),  # 99.6%, p99 6.0e-7, max 1.6e-6
    ("ball", "sphere", "sturm"): (0.9999, 1e-5, 1e-5),  # 100%, p99 2.8e-6, max 3.3e-6
    ("ball", "torus", "sturm"): (0.99, 0.35, 0.8),  # 99.55%, max 0.44 (wrong roots)
    ("ball", "steiner", "sturm"): (0.95, 0.35, 0.6),  # 95.75%, max 0.36
    ("camera", "sphere", "sturm"): (0.9999, 1e-7, 1e-7),  # 100%, p99 3.0e-8, max 3.2e-8
    ("camera", "torus", "sturm"): (0.9999, 3e-3, 5e-3),  # 100%, p99 8.7e-4, max 1.2e-3
    ("camera", "steiner", "sturm"): (0.97, 1e-4, 1e-3),  # 97.4%, max 2.3e-4
    ("ball", "sphere", "descartes-fixed"): (0.9999, 3e-6, 3e-6),  # 100%, p99 1.6e-6, max 1.9e-6
    ("ball", "torus", "descartes-fixed"): (0.999, 2e-4, 5e-4),  # 100%, p99 1.0e-4, max 2.1e-4
    ("ball", "steiner", "descartes-fixed"): (0.995, 1e-3, 0.4),  # 99.5%, max 0.28 (ray 196, as the others)
    ("camera", "sphere", "descartes-fixed"): (0.9999, 1e-7, 1e-7),  # 100%, p99 3.0e-8, max 3.2e-8
    ("camera", "torus", "descartes-fixed"): (0.9999, 2e-7, 5e-7),  # 100%, p99 9.0e-8, max 1.4e-7
    ("camera", "steiner", "descartes-fixed"): (0.99, 2e-6, 5e-6),  # 99.6%, p99 6.0e-7, max 1.6e-6
    ("ball", "sphere", "yuksel"): (0.9999, 2e-6, 3e-6),  # 100%, p99 7.2e-7, max 2.0e-6
    ("ball", "torus", "yuksel"): (0.999, 2e-4, 5e-4),  # 100%, p99 1.1e-4, max 2.4e-4
    ("ball", "steiner", "yuksel"): (0.99, 5e-4, 3e-3),  # 99.5%, p99 2.6e-4, max 9.8e-4
    ("camera", "sphere", "yuksel"): (0.9999, 1e-7, 1e-7),  # 100%, p99 3.0e-8, max 3.1e-8
    ("camera", "torus", "yuksel"): (0.9999, 2e-7, 5e-7),  # 100%, p99 9.2e-8, max 1.4e-7
    ("camera", "steiner", "yuksel"): (0.99, 2e-6, 5e-6),  # 99.6%, p99 8.1e-7, max 1.9e-6
}


@pytest.mark.parametrize("kind", [pytest.param("ball", marks=pytest.mark.slow), "camera"])
@pytest.mark.parametrize("name, solver", cases(SURFACES, fast={("sphere", "closed")}))
def test_float_precision(kind, name, solver, device, lanes):
    """The ball's 2000 rays and the far camera's 500 (with the bracketing interval) in float."""
    c = compare(kind, name, solver, "float", *interval(kind, name), device=device, lanes=lanes)
    agreement, p99, worst = FLOAT_BARS.get((kind, name, solver), (0.99, 1e-2, 1.0))  # a new solver
    errors = c.rel_errors[c.both_hit & (c.multiplicity == 1) & c.well_conditioned(FLOAT_CONDITION)]
    message = c.report(worst, None, FLOAT_CONDITION)
    message += f"\n99th percentile error {np.quantile(errors, 0.99):.3g}"
    assert c.agreement >= agreement, message
    assert errors.size > 0 and np.quantile(errors, 0.99) <= p99, message
    assert errors.max() <= worst, message


# Found within 2e-3, measured: closed 100%, descartes 99.3%, bernstein 99.4%, sturm 100%.
FLOAT_TANGENT_BARS = {"closed": 0.99, "descartes": 0.985, "bernstein": 0.985, "sturm": 0.99,
                      "descartes-fixed": 0.985, "yuksel": 0.99}  # descartes-fixed 99.4%, yuksel 100%


@pytest.mark.parametrize("name, solver", cases(["sphere"]))
def test_float_tangent_rays(name, solver, device, lanes):
    """1000 tangent rays exact in float32: found within 2e-3 (double roots: ~ sqrt(float eps); max
    errors measured 5.1e-4 to 5.3e-4)."""
    c = compare("tangent32", name, solver, "float", device=device, lanes=lanes)
    assert (c.multiplicity == 2).all()
    assert c.found(2e-3) >= FLOAT_TANGENT_BARS.get(solver, 0.99), c.report(RTOL, 2e-3)


# --- Higher degree: every solver that handles the degree, in double -----------------------
# Rays as a render meets them: from random points of the clip sphere towards random points of its
# ball, (tmin, tmax] = (0, 2 r] (the chord is at most the diameter), so the kernels expand about a
# point on the clip sphere, as render's clip does. (From 3 r away, as the ball's rays above start,
# Chmutov's huge alternating coefficients cancel: every root has kappa > 1e10 and all solvers miss a
# quarter of the hits at degree 16.)

HIGH_DEGREE = {"barth-sextic": 6, "endrass-octic": 8, "chmutov-dodecic": 12, "chmutov-16": 16}
HIGH_RAYS = 300


@functools.cache
def high_degree_rays(name: str):
    """The scene, its rays and tmax for one high-degree surface."""
    s = algcl.load(name)
    radius = float(np.ravel(s.view("clip"))[0])
    return s, certify.through_ball(_rng("high degree", name), HIGH_RAYS, radius, start=1.0), 2 * radius


@functools.cache
def high_degree_case(name: str):
    """... and the certified truth."""
    s, r, tmax = high_degree_rays(name)
    return s, r, tmax, certify.truth(s, r.origins, r.directions, 0.0, tmax)


def high_degree_cases():
    return [pytest.param(name, solver, id=f"{name}-{solver}", marks=pytest.mark.slow)
            for name, degree in HIGH_DEGREE.items() for solver, top in SOLVERS.items() if top >= degree]


@pytest.mark.usefixtures("needs_double")
@pytest.mark.parametrize("name, solver", high_degree_cases())
def test_higher_degree_random_rays(name, solver, device, lanes):
    """300 rays through the clip ball of surfaces of degree 6, 8, 12 and 16, with the bars of the
    ball's rays (agreement >= 99.99%, error <= 1e-9 on simple roots with kappa <= 1e5). Measured
    (double, tol 1e-12): agreement 100% for every solver on every surface; max errors (kappa <= 1e5):
    barth-sextic (168 hits, none with kappa > 1e5) 1.5e-12, yuksel 2.3e-12; endrass-octic (234
    hits, 32 with kappa > 1e5) 1.1e-11 to 1.2e-11; chmutov-dodecic (280 hits, 57) 4.0e-12 to 4.2e-12,
    yuksel 3.7e-12; chmutov-16 (293 hits, 210) 2.0e-12, yuksel 2.1e-12. The certified truth is
    ~5 ms a ray at degree 16."""
    s, r, tmax, truth = high_degree_case(name)
    assert s.surface.max_part_degree == HIGH_DEGREE[name]
    c = certify.compare(s, r.origins, r.directions, solver, "double", 0.0, tmax, reference=truth,
                        device=device, lanes=lanes)
    assert c.true_hit.sum() > HIGH_RAYS / 2
    assert c.agreement >= AGREEMENT, c.report(RTOL, None, CONDITION)
    assert not c.failures(RTOL, None, CONDITION), c.report(RTOL, None, CONDITION)


# --- descartes-fixed: its integer steps and its quantisation bound -----------------------------------

def _fixed_steps_program(n: int, device=None):
    """The descartes-fixed solver at degree n, with a kernel returning per row of
    coefficients: q (quantised), its left half, the right half, their sign variations, and whether
    quantise_fixed accepted the row."""

    from algcl.device import context_for
    from algcl.program import Program, build, platform_of

    m = n + 1
    entry = f"""
__kernel void fixed_steps(__global const double *coefficients, __global long *out)
{{
    const size_t row = get_global_id(0);
    real a[{m}];
    long q[{m}], left[{m}], right[{m}];
    for (int k = 0; k < {m}; ++k) a[k] = coefficients[row * {m} + k];
    __global long *o = out + row * {3 * m + 4};
    o[{3 * m + 3}] = quantise_fixed_d{n}(a, q);
    for (int k = 0; k < {m}; ++k) left[k] = q[k];
    halve_fixed_d{n}(left);
    for (int k = 0; k < {m}; ++k) right[k] = left[k];
    taylor_shift1_fixed_d{n}(right);
    normalise_fixed_d{n}(right);
    for (int k = 0; k < {m}; ++k) {{ o[k] = q[k]; o[{m} + k] = left[k]; o[{2 * m} + k] = right[k]; }}
    o[{3 * m}] = fixed_variations_d{n}(q);
    o[{3 * m + 1}] = fixed_variations_d{n}(left);
    o[{3 * m + 2}] = fixed_variations_d{n}(right);
}}
"""
    context = context_for(device)
    return context, build(context, Program("double", solver="descartes-fixed", degrees=(n,),
                                           platform=platform_of(context), entry=entry))


def _fixed_steps(rows: np.ndarray, device=None) -> np.ndarray:
    import pyopencl as cl

    rows = np.ascontiguousarray(rows, np.float64)
    context, program = _fixed_steps_program(rows.shape[1] - 1, device)
    queue = cl.CommandQueue(context)
    flags = cl.mem_flags
    src = cl.Buffer(context, flags.READ_ONLY | flags.COPY_HOST_PTR, hostbuf=rows)
    out = np.empty((len(rows), 3 * rows.shape[1] + 4), np.int64)
    dst = cl.Buffer(context, flags.WRITE_ONLY, out.nbytes)
    cl.Kernel(program, "fixed_steps")(queue, (len(rows),), None, src, dst)
    cl.enqueue_copy(queue, out, dst)
    queue.finish()
    return out


class _FixedReference:
    """solve_descartes-fixed.cl's integer steps in Python integers (no overflow possible), recording
    the largest intermediate magnitude of every Taylor shift."""

    def __init__(self, n: int):
        self.n, self.bits, self.peak = n, 62 - n, 0

    @staticmethod
    def shifted(x: int, s: int) -> int:
        if s >= 0:
            return x << s
        m = (abs(x) + (1 << (-s - 1))) >> -s  # to nearest, ties away from zero
        return -m if x < 0 else m

    def quantise(self, a) -> tuple[list[int], int]:
        e = self.bits - math.frexp(max(abs(float(x)) for x in a))[1]  # 2^(B-1) <= max|a| 2^e < 2^B
        return [round(math.ldexp(float(x), e)) for x in a], e

    def normalise(self, q: list[int]) -> list[int]:
        s = self.bits - max(abs(x) for x in q).bit_length()
        return [self.shifted(x, s) for x in q]

    def halve(self, q: list[int]) -> list[int]:
        top = self.n + max(abs(x) >> k for k, x in enumerate(q)).bit_length()
        return [self.shifted(x, self.n - k - (top - self.bits)) for k, x in enumerate(q)]

    def taylor(self, c: list[int]) -> list[int]:
        c = list(c)
        for i in range(self.n):
            for j in range(self.n - 1, i - 1, -1):
                c[j] += c[j + 1]
                self.peak = max(self.peak, abs(c[j]))
        return c

    def variations(self, q: list[int]) -> int:
        b = [x for x in self.taylor(q[::-1]) if x != 0]
        return sum((x < 0) != (y < 0) for x, y in zip(b, b[1:]))


def _exact(poly, x: Fraction) -> Fraction:
    v = flint.fmpq(poly(flint.fmpq(x.numerator, x.denominator)))
    return Fraction(int(v.p), int(v.q))


def _fixed_rows(n: int, count: int) -> np.ndarray:
    """Polynomials of degree n with roots in (0, 1), complex pairs and roots outside, scaled over 12
    orders of magnitude; and three with the Taylor shifts' worst growth (all coefficients equal)."""
    rng = _rng("fixed rows", n)
    rows = []
    for _ in range(count):
        roots = list(rng.random(int(rng.integers(1, n + 1))))
        while len(roots) < n:
            if n - len(roots) >= 2 and rng.random() < 0.5:
                z = complex(rng.normal(), rng.normal())
                roots += [z, z.conjugate()]
            else:
                roots.append(3 * rng.normal())
        rows.append(np.real(np.polynomial.polynomial.polyfromroots(roots)) * 10.0 ** rng.uniform(-6, 6))
    return np.array(rows + [np.ones(n + 1), (-1.0) ** np.arange(n + 1), np.full(n + 1, -7.0)])


@pytest.mark.slow
@pytest.mark.usefixtures("needs_double")
@pytest.mark.parametrize("n, count", [(4, 40), (8, 30), (16, 20), (24, 12), ("chmutov-16", 40)])
def test_descartes_fixed_integers_and_quantisation_bound(n, count, device):
    """The kernel's quantisation, halving, right half and sign counts equal Python's big-integer
    version bit for bit; no Taylor-shift intermediate reaches 2^63 (measured peaks 2^57.2 on the
    Chmutov rays to 2^61.1 at degree 4, the all-equal rows: the headroom of B = 62 - n bits); and the
    stated bound holds on the kernel's own quantised polynomial p_q: |a_k - 2^-e q_k| <= 2^-B max|a|,
    so |p - p_q| <= E = (n+1) 2^-B max|a| on [0, 1], and for each simple root r of p in (0, 1) with
    delta = 2 E / |p'(r)|, where p has opposite signs beyond E at r +- delta (so the bound applies),
    p_q changes sign on [r - delta, r + delta] (18 to 185 roots checked per case). Random
    polynomials, and the first 40 rays of the degree-16 test above. (Measured apart: p_q's nearest
    root was at most 0.17 E / |p'(r)| away on those rays, up to 1.4 E / |p'(r)| on random degree 24,
    where |p'| varies over the interval: hence delta = 2 E / |p'(r)|.)"""
    if n == "chmutov-16":
        s, r, tmax = high_degree_rays(n)
        rows = s.coefficients(r.origins[:count], r.directions[:count] * tmax, device=device)
    else:
        rows = _fixed_rows(n, count)
    degree = rows.shape[1] - 1
    ref, out, checked = _FixedReference(degree), _fixed_steps(rows, device), 0
    for row, got in zip(rows, out):
        q, e = ref.quantise(row)
        left = ref.halve(q)
        right = ref.normalise(ref.taylor(left))
        want = q + left + right + [ref.variations(q), ref.variations(left), ref.variations(right), 1]
        assert got.tolist() == want, row.tolist()
        big = max(abs(Fraction(float(x))) for x in row)
        bound = Fraction(2) ** -ref.bits * big
        assert all(abs(Fraction(float(x)) - k * Fraction(2) ** -e) <= bound for x, k in zip(row, q))
        E = (degree + 1) * bound
        p = flint.fmpq_poly([flint.fmpq(*Fraction(float(x)).as_integer_ratio()) for x in row])
        pq, dp = flint.fmpz_poly(q), p.derivative()
        for z, multiplicity in p.numer().complex_roots():
            root = Fraction(float(z.real.mid()))
            if not z.imag.is_zero() or multiplicity > 1 or not 0 < root < 1 or _exact(dp, root) == 0:
                continue
            delta = 2 * E / abs(_exact(dp, root))
            lo, hi = _exact(p, root - delta), _exact(p, root + delta)
            if abs(lo) > E and abs(hi) > E and (lo < 0) != (hi < 0):
                assert (_exact(pq, root - delta) < 0) != (_exact(pq, root + delta) < 0), (row.tolist(), root)
                checked += 1
    assert ref.peak < 2**63 and checked >= count / 2


# --- Exact zeros at subdivision points -----------------------------------------------------------------

def _first_roots(solver: str, rows: np.ndarray, tol: float = 1e-12, device=None) -> np.ndarray:
    """A solver's ``first_root`` in double on each row of coefficients, called directly, on *device*
    (None: algcl's default)."""
    import pyopencl as cl

    from algcl.device import context_for
    from algcl.program import Program, build, platform_of

    rows = np.ascontiguousarray(rows, np.float64)
    n = rows.shape[1] - 1
    entry = f"""
__kernel void solve(__global const double *coefficients, double tol, __global double *out)
{{
    const size_t row = get_global_id(0);
    real a[{n + 1}];
    for (int k = 0; k <= {n}; ++k) a[k] = coefficients[row * {n + 1} + k];
    out[row] = first_root_d{n}(a, tol);
}}
"""
    context = context_for(device)
    program = build(context, Program("double", solver=solver, degrees=(n,), platform=platform_of(context),
                                     entry=entry))
    queue = cl.CommandQueue(context)
    flags = cl.mem_flags
    src = cl.Buffer(context, flags.READ_ONLY | flags.COPY_HOST_PTR, hostbuf=rows)
    out = np.empty(len(rows))
    dst = cl.Buffer(context, flags.WRITE_ONLY, out.nbytes)
    cl.Kernel(program, "solve")(queue, (len(rows),), None, src, np.float64(tol), dst)
    cl.enqueue_copy(queue, out, dst)
    queue.finish()
    return out


@pytest.mark.usefixtures("needs_double")
@pytest.mark.parametrize("solver", ["bernstein", "descartes", "sturm"])
def test_a_root_just_past_an_isolating_interval_is_not_taken(solver, device):
    """A root r inside an isolating interval whose end e (1, or 1/2 after a bisection) has another
    root a hair past it, e + delta with delta from 1e-15 to 1e-12, at degree 4 and 8 (the rest of the
    roots real or complex, outside (0, 1]): the refinement, drawn towards the outer root, reports r
    (Newton's step of tol / 2 or less out of the bracket keeps its point only where p changes sign
    tol inside the bracket from it; here it does not, so the search goes on inside)."""
    poly = np.polynomial.polynomial
    for rest in ([2.0, 3.0], [2.0, 3.0, 4.5, -1.5, 6.0, 2.5]):  # degree 4, then 8
        cases = []
        for r in (0.1, 0.3, 0.45):
            for end in (1.0, 0.5):
                for delta in (1e-15, 5e-14, 2e-13, 4e-13, 1e-12):
                    real = poly.polyfromroots([r, end + delta] + rest)  # the rest real
                    pairs = poly.polyfromroots([r, end + delta])  # the rest complex pairs x^2 + 1
                    for _ in range(len(rest) // 2):
                        pairs = poly.polymul(pairs, [1.0, 0.0, 1.0])
                    cases += [(r, real), (r, pairs)]
        got = _first_roots(solver, np.array([p for _, p in cases]), device=device)
        bad = [(r, g) for (r, _), g in zip(cases, got) if not abs(g - r) <= 1e-11]
        assert not bad, (len(cases[0][1]) - 1, bad)


@pytest.mark.slow
@pytest.mark.usefixtures("needs_double")
@pytest.mark.parametrize("solver", [s for s in SOLVERS if SOLVERS[s] >= 6])
def test_roots_exactly_at_subdivision_points(solver, device):
    """47 polynomials of degree 6 whose roots in (0, 1] are multiples of 1/16 (exact coefficients,
    so p is exactly zero at bisection points such as 1/2 and at s = 1), the rest outside: the first
    root is found, not a later one at a bisection point or at 1 (cases such as roots 1/2, 1, 11/4,
    where an isolator that mishandles p(hi) = 0 answers 1.0, or 3/8, 1/2, 2, where it answers 0.5).
    Measured: every isolator 47 of 47."""
    rng = _rng("dyadic roots")
    cases = [[0.25, 0.5, 2.0], [0.25, 0.5, 0.75, 3.0], [0.375, 0.5, 2.0], [0.5, 0.75, 5.0],
             [0.125, 0.25, 0.5, 1.0, 2.0], [0.5, 1.0], [0.75, 1.0, 1.5]]
    cases += [sorted({int(rng.integers(1, 17)) / 16 for _ in range(int(rng.integers(2, 6)))} | {2.5})
              for _ in range(40)]
    cases = [c + [2.75, 3.0, 3.25, 3.5][:6 - len(c)] for c in cases]  # all of degree 6: one build
    rows = np.array([np.polynomial.polynomial.polyfromroots(c) for c in cases])
    got = _first_roots(solver, rows, device=device)
    want = np.array([min(r for r in c if 0 < r <= 1) for c in cases])
    assert np.allclose(got, want, rtol=0, atol=1e-12), [(c, g) for c, g, w in zip(cases, got, want) if g != w]
