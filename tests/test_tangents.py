"""Rays exactly tangent to surfaces of degree 3 to 16, made generically (`algcl.certify.tangent_rays`):
a rational point p on the surface, a direction in its tangent plane, o and d exact doubles with
o + s d = p, so that P(o + t d) has an exact double root at t = s. Every solver that handles the
degree finds the tangency, where it is the ray's first root, to 1e-4 (relative to max(1, |t|), as
`certify.Comparison.rel_errors` measures) on >= 99% of the rays, in double, with Scene.intersect's
default interval (0, inf] and on chords of the clip sphere ((0, 1], as a render meets the rays); the
rays on which another root comes first are held to the same bar; and rays moved off the tangency
along the normal (clear misses and crossings) keep their certified hit or miss.

The surfaces are the shipped ones on which `certify.surface_points` finds rational points and random
dense surfaces of degree 6, 8, 12 and 16 built with theirs (`certify.random_graph_surface`); the
ray sets and truths are shared through functools caches, and each (surface, solver) pair builds one
program, so the pairs outside `FAST` are marked slow. Measured figures: docs/accuracy.md,
"Tangent rays on any surface" (`python benchmarks/tangents.py`).
"""

import functools
import math
import zlib
from fractions import Fraction

import flint
import numpy as np
import pytest

import algcl
from algcl import certify
from algcl.program import SOLVERS

SHIPPED = {"cusp": 3, "cayley": 3, "torus": 4, "steiner": 4, "kummer": 4, "chmutov-octic": 8,
           "chmutov-16": 16}
RANDOM = (6, 8, 12, 16)  # random dense surfaces of these degrees
RANDOM_RADIUS = 1.5
RAYS = 200
BAR = 0.99  # the share of exact multiple first roots found to RTOL
RTOL = 1e-4
# (surface, solver) pairs in the fast subset: one program each.
FAST = {("cusp", "bernstein"), ("torus", "closed"), ("random-6", "yuksel")}


def _rng(*key) -> np.random.Generator:
    return np.random.default_rng(zlib.crc32(repr(key).encode()))


@functools.cache
def scene(name: str) -> algcl.Scene:
    if name.startswith("random-"):
        degree = int(name.split("-")[1])
        text, _ = certify.random_graph_surface(_rng("surface", degree), degree, 64, RANDOM_RADIUS)
        return algcl.parse(text, name)
    return algcl.load(name)


@functools.cache
def points(name: str) -> tuple:
    """The rational points the rays touch: a random surface's own, else a search on lines."""
    if name.startswith("random-"):
        degree = int(name.split("-")[1])
        return tuple(certify.random_graph_surface(_rng("surface", degree), degree, 64, RANDOM_RADIUS)[1])
    s = scene(name)
    terms = certify.factor_polynomials(s)[0]
    return tuple(certify.surface_points(terms, _rng("points", name), 64, _clip(s)[0], _clip(s)[1]))


def _clip(s: algcl.Scene) -> tuple[float, list[float] | None]:
    if s.source.filename.startswith("random-"):
        return RANDOM_RADIUS, None
    centre = s.view("center")
    radius = float(np.ravel(s.view("clip"))[0])
    return radius, None if centre is None else [float(x) for x in np.ravel(centre)]


@functools.cache
def case(name: str, clip: bool) -> tuple[certify.TangentRays, float, certify.Truth]:
    """The rays (from 2 units away, or chords of the clip sphere), tmax and the certified truth."""
    s = scene(name)
    radius, centre = _clip(s)
    terms = certify.factor_polynomials(s)[0]
    rays = certify.tangent_rays(terms, _rng("rays", name, clip), RAYS, radius, centre, points=points(name),
                                clip=radius if clip else None)
    tmax = 1.0 if clip else math.inf
    return rays, tmax, certify.truth(s, rays.origins, rays.directions, 0.0, tmax)


def names() -> list[str]:
    return list(SHIPPED) + [f"random-{n}" for n in RANDOM]


def degree(name: str) -> int:
    return int(name.split("-")[1]) if name.startswith("random-") else SHIPPED[name]


def solver_cases() -> list:
    out = []
    for name in names():
        for solver in ["auto", *SOLVERS]:
            if solver != "auto" and SOLVERS[solver] < degree(name):
                continue
            marks = [] if (name, solver) in FAST else [pytest.mark.slow, pytest.mark.exhaustive]
            out.append(pytest.param(name, solver, marks=marks, id=f"{name}-{solver}"))
    return out


def found(c: certify.Comparison, mask: np.ndarray) -> float:
    """The share of the rays in *mask* whose first root is found to RTOL (a miss where there is none)."""
    close = (c.rel_errors <= RTOL) | (~c.true_hit & ~c.got_hit)
    return float(close[mask].mean())


# --- The generator ------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["cusp", "torus", "steiner", "kummer", "chmutov-16", "random-12"])
def test_points_lie_on_the_surface_exactly(name):
    terms = certify.factor_polynomials(scene(name))[0]
    pts = points(name)
    assert len(pts) >= 5
    radius, centre = _clip(scene(name))
    c = [Fraction(x) for x in (centre or [0, 0, 0])]
    for p in pts:
        assert sum(k * math.prod(x**e for x, e in zip(p, exps)) for exps, k in terms.items()) == 0
        assert sum((x - y) ** 2 for x, y in zip(p, c)) <= Fraction(radius) ** 2


@pytest.mark.parametrize("clip", [False, True], ids=["open", "clip"])
@pytest.mark.parametrize("name", ["cayley", "torus", "kummer", "chmutov-octic", "random-8"])
def test_rays_have_an_exact_double_root_at_their_point(name, clip):
    """o, d are doubles, o + s d is the tangent point and P(o + t d) = (t - s)^2 q(t) exactly; on the
    chords, o lies on the clip sphere to 1% of its radius and the exit is in t in (1/2, 1]."""
    rays, tmax, truth = case(name, clip)
    terms = certify.factor_polynomials(scene(name))[0]
    for o, d, s, p in zip(rays.origins[:50], rays.directions[:50], rays.tangent_t, rays.points):
        assert all(Fraction(float(o[i])) + s * Fraction(float(d[i])) == p[i] for i in range(3))
        f = certify.ray_polynomial(terms, o, d)
        at = flint.fmpq(s.numerator, s.denominator)
        assert f(at) == 0 and f.derivative()(at) == 0
    assert len(set(rays.points)) >= 5
    first = rays.first(truth)
    assert first.sum() >= RAYS / 4  # the tangency comes first on most rays
    assert (truth.multiplicity[first] == 2).all()
    if clip:
        radius, centre = _clip(scene(name))
        c = np.zeros(3) if centre is None else np.array(centre)
        oc = rays.origins - c
        assert np.all(np.abs(np.linalg.norm(oc, axis=1) - radius) <= 0.01 * radius)
        end = rays.origins + rays.directions
        assert np.all(np.linalg.norm(end - c, axis=1) >= radius * (1 - 1e-9))  # t = 1 is outside


def test_the_generator_on_a_given_polynomial():
    """From the exact terms alone: the unit sphere, its points found on lines."""
    sphere = {(2, 0, 0): 1, (0, 2, 0): 1, (0, 0, 2): 1, (0, 0, 0): -1}
    rays = certify.tangent_rays(sphere, _rng("sphere"), 30, 1.0)
    for o, d, s in zip(rays.origins, rays.directions, rays.tangent_t):
        f = certify.ray_polynomial(sphere, o, d)
        assert f.degree() == 2 and f.discriminant() == 0
        assert certify.certified_first_root(f) == certify.Root(float(s), 2)
    # x^2 + y^2 + z^2 = 7 has no rational point: 7 d^2 is no sum of three squares.
    none = {(2, 0, 0): 1, (0, 2, 0): 1, (0, 0, 2): 1, (0, 0, 0): -7}
    with pytest.raises(ValueError):
        certify.tangent_rays(none, _rng("none"), 3, 3.0, lines=200)


# --- The solvers --------------------------------------------------------------------------------------

@pytest.mark.usefixtures("needs_double")
@pytest.mark.parametrize("clip", [False, True], ids=["open", "clip"])
@pytest.mark.parametrize("name, solver", solver_cases())
def test_tangent_rays_find_the_double_root(name, solver, clip, device, lanes):
    """The tangency, where it is the first root, found to 1e-4 on >= 99% of the rays, and so every
    multiple first root (the tangency, or a double root elsewhere: a bitangent, a double curve); the
    rays whose first root is simple held to the same bar."""
    rays, tmax, truth = case(name, clip)
    s = scene(name)
    c = certify.compare(s, rays.origins, rays.directions, solver, "double", 0.0, tmax, reference=truth,
                        device=device, lanes=lanes)
    first = rays.first(truth)
    multiple = first | (c.checked & (c.multiplicity >= 2))
    simple = c.checked & ~multiple
    message = c.report(RTOL, RTOL)
    for label, mask in (("tangency first", first), ("multiple first roots", multiple),
                        ("simple first roots", simple)):
        if mask.any():
            assert found(c, mask) >= BAR, f"{label}: {found(c, mask):.1%} of {mask.sum()} found\n{message}"


@pytest.mark.usefixtures("needs_double")
@pytest.mark.parametrize("name, solver", [p for p in solver_cases() if p.values[0] in ("torus", "random-6")
                                          or p.values[1] == "bernstein"])
def test_rays_moved_off_the_tangency_keep_their_hit_or_miss(name, solver, device, lanes):
    """The chords moved along the surface normal at the tangent point by 1e-5 and 1e-3 of the clip
    radius, to either side: each ray then clearly misses there or crosses twice, and the certified hit
    or miss (of the rounded ray) is what the solver says, on >= 99.5% of the rays."""
    rays, tmax, _ = case(name, True)
    s = scene(name)
    radius, _ = _clip(s)
    grads = s.gradient(np.array([[float(x) for x in p] for p in rays.points]))
    normals = grads / np.linalg.norm(grads, axis=1)[:, None]
    origins = np.concatenate([rays.origins + sign * shift * radius * normals
                              for shift in (1e-5, 1e-3) for sign in (1, -1)])
    directions = np.tile(rays.directions, (4, 1))
    c = certify.compare(s, origins, directions, solver, "double", 0.0, tmax, device=device, lanes=lanes)
    assert c.agreement >= 0.995, c.report(RTOL, RTOL)
