"""The surface compiler: its coefficients and gradients against exact arithmetic, and its errors."""

import re
import subprocess
import sys
import time
from fractions import Fraction

import numpy as np
import pytest

import algcl
from algcl.compiler import compile_surface
from algcl.errors import AlgclError, EqError
from algcl.limits import MAX_WRITTEN_DEGREE
from algcl.parse import parse_source
from algcl.program import built_programs
from algcl.scene import Scene

KUMMER_FAMILY = """param mu = 1.3 in [0.5, 2.5]
(x^2 + y^2 + z^2 - mu^2)^2 - (3 mu^2 - 1)/(3 - mu^2) * (1 - z - sqrt(2) x) (1 - z + sqrt(2) x)
    * (1 + z + sqrt(2) y) (1 + z - sqrt(2) y)"""
FOUR_D = "vars x y z w\nparam c = 1/3\nx^4 + y^4 + z^4 + w^4 - c*(x^2 + y^2 + z^2 + w^2) + x*y*z*w - 1/2"
BARTH = """4 (((1 + sqrt(5))/2)^2 x^2 - y^2) (((1 + sqrt(5))/2)^2 y^2 - z^2) (((1 + sqrt(5))/2)^2 z^2 - x^2)
  - (1 + 2 (1 + sqrt(5))/2) (x^2 + y^2 + z^2 - 1)^2"""


def exact_value(poly: dict, point) -> Fraction:
    total = Fraction(0)
    for exps, coeff in poly.items():
        term = coeff
        for x, e in zip(point, exps):
            term *= x**e
        total += term
    return total


def exact_gradient(poly: dict, point) -> list[Fraction]:
    grad = []
    for i in range(len(point)):
        derivative = {}
        for exps, coeff in poly.items():
            if exps[i]:
                lowered = list(exps)
                lowered[i] -= 1
                derivative[tuple(lowered)] = derivative.get(tuple(lowered), 0) + coeff * exps[i]
        grad.append(exact_value(derivative, point))
    return grad


@pytest.mark.parametrize("text, params, form", [
    ("x^2*y^2 + y^2*z^2 + z^2*x^2 + x*y*z", {}, "expanded"),  # Steiner
    (KUMMER_FAMILY, {"mu": 1.7}, "tree"),  # parameters, a reciprocal, irrational constants
    (FOUR_D, {"c": 0.25}, "tree"),
    (BARTH, {}, "tree"),  # P is 1/16 of the factor drawn: the tree's values are scaled
    ("(x^2 + y)(x^2 - y) - x^4 + z", {}, "tree"),  # degree 2: products truncated, x^4 cancels
])
def test_coefficients_and_gradient_match_exact_arithmetic(text, params, form):
    scene = Scene(parse_source(text), coefficients=form)
    assert scene.surface.coefficient_forms == [form]
    n, degree = scene.surface.dimension, scene.surface.degree
    values = {**scene.params, **params}
    poly = scene.surface.exact_polynomial(list(values.values()), part=0)
    rng = np.random.default_rng(1)
    o, d = rng.normal(size=(20, n)), rng.normal(size=(20, n))
    a = scene.coefficients(o, d, params=params)
    assert a.shape == (20, degree + 1)
    for i in range(20):
        for t in (Fraction(-3, 2), Fraction(1, 3), Fraction(2)):
            point = [Fraction(oi) + t * Fraction(di) for oi, di in zip(o[i], d[i])]
            want = float(exact_value(poly, point))
            got = float(np.polyval(a[i][::-1], float(t)))
            scale = float(sum(abs(c) * abs(float(t)) ** k for k, c in enumerate(a[i])))
            assert abs(got - want) <= 1e-13 * scale, (i, t, got, want)
    g = scene.gradient(o, params=params)
    for i in range(20):
        want = [float(v) for v in exact_gradient(poly, [Fraction(v) for v in o[i]])]
        np.testing.assert_allclose(g[i], want, rtol=1e-12, atol=1e-12 * max(map(abs, want)))


def test_cse_removes_operations_for_steiner():
    counts = algcl.parse("x^2*y^2 + y^2*z^2 + z^2*x^2 + x*y*z").surface.counts
    assert counts["expanded"]["after"] < 0.7 * counts["expanded"]["before"]
    assert counts["gradient"]["after"] <= counts["gradient"]["before"]


def test_degree_12_compiles_in_seconds(monkeypatch):
    monkeypatch.setenv("ALGCL_NO_CACHE", "1")
    t12 = "(2048 {v}^12 - 6144 {v}^10 + 6912 {v}^8 - 3584 {v}^6 + 840 {v}^4 - 72 {v}^2 + 1)"
    start = time.perf_counter()
    surface = compile_surface(parse_source(" + ".join(t12.format(v=v) for v in "xyz")))
    assert surface.degree == 12
    assert time.perf_counter() - start < 20


def test_parameters_never_recompile():
    scene = algcl.parse(KUMMER_FAMILY)
    scene.render(8, 8)
    built = built_programs()
    for mu in (0.8, 1.2, 2.0):
        scene.render(8, 8, params={"mu": mu}, eye=(3, 2, 1), lights=[(1, 0, 0), (0, 0, 1)])
    assert built_programs() == built


def test_square_of_a_sum_expands_exactly():
    poly = compile_surface(parse_source("(x + y/2)^2 - z")).exact_polynomial()
    assert poly == {(2, 0, 0): 1, (1, 1, 0): 1, (0, 2, 0): Fraction(1, 4), (0, 0, 1): -1}


@pytest.mark.parametrize("text, col, words", [
    ("x^2 + y/x", 9, "division by an expression of the coordinates"),
    ("x^-2 + y", 3, "negative"),
    ("x^(1/2) + y", 4, "non-negative integer"),
    ("x^y", 3, "non-negative integer"),
    ("sqrt(x) + y", 1, "not a polynomial operation"),
    ("x^2 + q", 7, "unknown name 'q'"),
    ("(x + y + z)^1000000", 13, "degree above"),
    ("(x^5)^9 * x^200", 13, "degree above"),
    ("(x^41 + y) * z", 2, "degree above"),
    ("z^2 - x^41 - y", 1, "degree above"),
    ("x - x", 1, "defines no surface"),
    ("1 = 2", 1, "does not depend on the coordinates"),
    ("x / (1 - 1)", 3, "division by zero"),
    ("x + ((99999^90)^90)^90", 16, "more than 4096 bits"),
])
def test_compile_errors_name_the_place(text, col, words):
    with pytest.raises(EqError) as info:
        compile_surface(parse_source(text, "bad.eq"))
    assert words in info.value.message
    assert info.value.col == col, str(info.value)


def test_cache_survives_corruption(tmp_path, monkeypatch):
    monkeypatch.setenv("ALGCL_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("ALGCL_NO_CACHE", raising=False)
    first = compile_surface(parse_source("x^3 + y^3 + z^3 - 1"))
    (entry,) = tmp_path.glob("surface-*.json")
    entry.write_text("{ not json")
    again = compile_surface(parse_source("x^3 + y^3 + z^3 - 1"))
    assert again.code == first.code
    assert entry.read_text().startswith("{")  # rebuilt


def test_square_free_factors_are_drawn_separately():
    double_sphere = algcl.parse("(x^2 + y^2 + z^2 - 1)^2")
    assert double_sphere.surface.part_degrees == [2] and double_sphere.surface.multiplicities == [2]
    product = algcl.parse("(x^2 + y^2 + z^2 - 1) * (z - 1/2) * (3 - 2)")
    assert product.surface.part_degrees == [1, 2] and product.surface.degree == 3
    o = [[0, 0, -5], [0, 0, 5], [3, 0, 0.75], [0, 0, 0]]
    d = [[0, 0, 1], [0, 0, -1], [-1, 0, 0], [0, 0, 1]]
    for solver in ("closed", "descartes"):
        sphere_t = [4, 4, 3 - 0.4375**0.5, 1]
        np.testing.assert_allclose(double_sphere.intersect(o, d, solver=solver), sphere_t)
        np.testing.assert_allclose(product.intersect(o, d, solver=solver), sphere_t[:3] + [0.5])
    img = double_sphere.render(32, 32, eye=(0, -4, 0))
    assert img.hits[16, 16] and np.isfinite(img.normal).all()


@pytest.mark.parametrize("power", [13, 20, 40, 80])
def test_the_degree_limit_applies_to_the_factors_not_to_the_powers_written(power):
    """A power of a sphere, alone or times a plane to another power, is drawn as the sphere and the
    plane at any written degree up to 4 x MAX_DEGREE: factored from the written product, never
    expanded to be factored (the 80th power is not expanded at all). The same rays meet the same
    points. The product keeps to the written limit: its powers are at most a third of it."""
    sphere = algcl.parse(f"(x^2 + y^2 + z^2 - 1)^{power}")
    assert (sphere.surface.part_degrees, sphere.surface.multiplicities) == ([2], [power])
    assert sphere.surface.degree == 2 * power
    e = min(power, MAX_WRITTEN_DEGREE // 3)
    both = algcl.parse(f"-(x^2 + y^2 + z^2 - 1)^{e} * (z - 1/2)^{e} * 7 = 0")
    assert (both.surface.part_degrees, both.surface.multiplicities) == ([1, 2], [e, e])
    o = [[0, 0, -5], [0, 0, 5], [3, 0, 0.75], [0.5, 0, 0], [0, 3, 5]]
    d = [[0, 0, 1], [0, 0, -1], [-1, 0, 0], [1, 0, 0], [0, 0, -1]]
    np.testing.assert_allclose(sphere.intersect(o, d), [4, 4, 3 - 0.4375**0.5, 0.5, np.inf])
    np.testing.assert_allclose(both.intersect(o, d), [4, 4, 3 - 0.4375**0.5, 0.5, 4.5])
    img = both.render(24, 24, eye=(0, -4, 0))
    assert img.hits.any() and np.isfinite(img.normal[img.hits]).all()


def test_factors_found_in_several_places_of_the_product_are_one():
    """(x - y)(y - x) z^2 is -(x - y)^2 z^2: two factors, each twice; and x^50 - y^50, one subtree of
    degree 50, factors into pieces of degree 1 to 20 that are all drawn."""
    s = compile_surface(parse_source("(x - y) * (y - x) * z^2"))
    assert (s.part_degrees, s.multiplicities) == ([1, 1], [2, 2])
    assert sorted(compile_surface(parse_source("x^50 - y^50")).part_degrees) == [1, 1, 4, 4, 20, 20]


def test_expansion_is_bounded_before_the_work():
    """The tree alone bounds the expansion's work: (9 terms)^24 - 1 in 8 coordinates is refused at
    once, at its power, naming the work."""
    start = time.perf_counter()
    with pytest.raises(EqError, match="could take up to 252439200 products of two terms, above algcl's "
                                      "limit of 10000000") as info:
        compile_surface(parse_source("vars a b c d k f g h\n(a + b + c + d + k + f + g + h + 1)^24 - 1"))
    assert (info.value.line, info.value.col) == (2, 36)
    assert time.perf_counter() - start < 5


def test_coefficient_form_is_chosen_by_cost_and_recorded(tmp_path, monkeypatch):
    monkeypatch.setenv("ALGCL_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("ALGCL_NO_CACHE", raising=False)
    barth = compile_surface(parse_source(BARTH))  # auto: factored products are far cheaper
    assert barth.coefficient_forms == ["tree"] and barth.coefficients == "auto"
    assert barth.counts["tree"]["after"] < barth.counts["expanded"]["after"] / 10
    assert barth.counts["coefficients"] == barth.counts["tree"]
    assert "v1 = x^2" in barth.code and "a[6] =" in barth.code  # a comment names each value
    t16 = "32768 {v}^16 - 131072 {v}^14 + 212992 {v}^12 - 180224 {v}^10 + 84480 {v}^8 - 21504 {v}^6"
    chmutov = compile_surface(parse_source(" + ".join(t16.format(v=v) for v in "xyz") + " - 1"))
    assert chmutov.coefficient_forms == ["expanded"]  # monomials: the CSE'd expansion is cheaper
    assert chmutov.counts["coefficients"] == chmutov.counts["expanded"]
    forced = compile_surface(parse_source(BARTH), coefficients="expanded")
    assert forced.coefficient_forms == ["expanded"] and forced.code != barth.code
    assert len(list(tmp_path.glob("surface-*.json"))) == 3  # the form is part of the cache key
    with pytest.raises(AlgclError, match="unknown coefficient form 'horner'"):
        compile_surface(parse_source(BARTH), coefficients="horner")


@pytest.mark.parametrize("text", [
    "(x^2 + y^2 + z^2 - 1) * (z - 1/2)",  # two factors
    "(x^2 + y^2 + z^2 - 1)^2",  # a square
    "param mu = 2\nmu * (x^2 + y^2 + z^2 - 1)",  # a constant that depends on a parameter
])
def test_tree_form_needs_p_to_be_its_only_factor(text):
    surface = compile_surface(parse_source(text), coefficients="tree")
    assert set(surface.coefficient_forms) == {"expanded"} and "tree" not in surface.counts


@pytest.mark.slow
def test_compile_command_shows_the_form_and_both_counts(tmp_path):
    command = [sys.executable, "-m", "algcl.cli", "compile", "barth-sextic", "--coefficients", "tree"]
    r = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "P's own expression tree" in r.stdout and "v11 = (x^2 + y^2 + z^2 - 1)^2" in r.stdout
    assert "coefficient form: tree (asked for with --coefficients tree); operations: expanded" in r.stdout


def test_a_number_to_a_high_power_is_a_number():
    """2^200 has no degree, so no power above the degree limit: past exact arithmetic's limit on
    exponents (4 x MAX_DEGREE) a number to a power is a double constant, a scalar; below it, exact."""
    from algcl.limits import MAX_DEGREE

    e = 4 * MAX_DEGREE + 40
    surface = compile_surface(parse_source(f"2^{e} x^2 + y^2 + z^2 - 1"))
    assert surface.degree == 2 and list(surface.scalars.values()) == [repr(2.0**e)]
    assert compile_surface(parse_source(f"2^{4 * MAX_DEGREE} x^2 + y^2 + z^2 - 1")).scalars == {}


@pytest.mark.parametrize("text", [pytest.param("x y z + 1e-400", marks=pytest.mark.slow),
                                  "x^2 + y^2 + z^2 - 1e400"])
def test_coefficients_beyond_doubles_are_refused(text):
    """Made primitive, these have integer coefficients near 10^400: a kernel would get inf (and
    draw nothing) instead of the surface."""
    with pytest.raises(EqError, match="coefficients span more than doubles can hold"):
        compile_surface(parse_source(text))


@pytest.mark.parametrize("text, form", [
    (KUMMER_FAMILY, "expanded"),  # a parameter, a reciprocal and sqrt(2): scalars in the prologue
    (KUMMER_FAMILY, "tree"),
    (FOUR_D, "tree"),
    ("(x^2 + y^2 + z^2 - 1) * (z - 1/2)", "auto"),  # two factors: two pairs of functions
])
def test_the_code_is_written_on_the_lane_types(text, form):
    """Every value the surface's C computes is per ray, a realW (LANES values in a packet); only the
    parameters, one per scene, are read as real through the prm pointer."""
    code = compile_surface(parse_source(text), coefficients=form).code
    assert code.count("real") == code.count("realW") + code.count("__global const real *prm")
    assert code.count("__global const real *prm") == 2 * code.count("_coefficients(")
    declared = re.findall(r"^    const (\w+) \w+ =", code, re.MULTILINE)
    assert declared and set(declared) == {"realW"}
    for k in range(code.count("_coefficients(")):
        assert (f"void part{k}_coefficients(const realW *o, const realW *d, __global const real *prm, "
                f"realW *a)") in code
        assert f"void part{k}_gradient(const realW *x, __global const real *prm, realW *g)" in code
    assert "const realW o0 = o[0], d0 = d[0];" in code and "const realW x0 = x[0];" in code


@pytest.mark.parametrize("name", ["barth-sextic", "endrass-octic", "togliatti", "torus", "kummer-family",
                                  "kummer-4d"])
def test_the_tree_forms_gradient_is_the_exact_gradient_within_rounding(name):
    """Where the coefficients take the tree form (every shipped surface that does: degrees 4 to 8, a
    parameter, four coordinates), the gradient is the tree's forward derivative (`_tree_gradient`),
    cheaper than the expanded one's and, at random points near the origin, in the clip region and far
    out, the exact gradient of the factor the kernel solves to 1e-11 of its length: the normal's
    direction to 1e-11. Measured: at most 4.5e-13 (Kummer's surfaces within 1e-3 of the origin, where
    the tree's O(1) parts cancel to the gradient's O(x); the expanded form's 6.4e-16), 3e-15 elsewhere."""
    scene = algcl.load(name)
    assert scene.surface.coefficient_forms == ["tree"]
    assert scene.surface.counts["gradient"]["after"] < scene.surface.counts["expanded"]["after"] / 2
    n = scene.surface.dimension
    rng = np.random.default_rng(7)
    points = np.concatenate([rng.uniform(-r, r, (100, n)) for r in (1e-3, 1.5, 1e3)])
    got = scene.gradient(points)
    exact, size = np.zeros_like(got), np.zeros_like(got)  # dP/dx_i, and the size of its terms
    for exps, c in scene.surface.exact_polynomial(list(scene.params.values())).items():
        e = np.array(exps)
        for i in range(n):
            if e[i]:
                term = float(c) * e[i] * np.prod(points ** (e - np.eye(n, dtype=int)[i]), axis=1)
                exact[:, i] += term
                size[:, i] += np.abs(term)
    big = np.abs(exact) > 1e-3 * size
    scale = np.median(got[big] / exact[big])  # the kernel's factor is P over its rational content
    expanded = algcl.load(name, coefficients="expanded").gradient(points)  # the same factor's, expanded
    assert scale == pytest.approx(np.median(expanded[big] / exact[big]), rel=1e-12)
    error = np.linalg.norm(got - scale * exact, axis=1)
    assert np.all(error <= 1e-11 * abs(scale) * np.linalg.norm(exact, axis=1))
