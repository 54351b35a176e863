"""Scene.intersect with its default interval, (0, inf], from origins inside, near and around closed
surfaces: every ray's first root against roots certified by python-flint (algcl.certify).

The kernel narrows (tmin, tmax] to where roots can be, about the ray's point nearest the origin; a
ray whose nearest point lies behind its start (every ray leaving the region, as most rays from
inside do) keeps its start."""

import zlib

import numpy as np
import pytest

import algcl
from algcl.program import SOLVERS

certify = pytest.importorskip("algcl.certify")

CLOSED = {"sphere": 0.9, "torus": 1.2, "kummer": 1.0, "barth-sextic": 1.3}  # name -> a radius inside


def _rays(name: str, n: int, count: int = 150):
    """Origins in the ball of radius CLOSED[name] (most inside the surface or near it) and on
    spheres of radius 1.5 and 4, with random directions; the last ray from each group exactly
    along an axis."""
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    u = rng.normal(size=(count, n))
    u /= np.linalg.norm(u, axis=1)[:, None]
    radius = np.concatenate([CLOSED[name] * rng.uniform(0, 1, count // 3) ** (1 / n),
                             np.full(count // 3, 1.5), np.full(count - 2 * (count // 3), 4.0)])
    o, d = u * radius[:, None], rng.normal(size=(count, n))
    o[0], d[0] = [0.5, 0, 0], [1, 0, 0]
    return o, d


def _wrong(scene, o, d, t) -> np.ndarray:
    """Rays whose first root is simple and not found to 1e-6 relative (a miss for a hit included)."""
    truth = certify.truth(scene, o, d)
    simple = truth.multiplicity <= 1
    hit = np.isfinite(truth.t)
    close = np.zeros(len(t), bool)
    close[hit] = np.abs(t[hit] - truth.t[hit]) <= 1e-6 * np.abs(truth.t[hit])
    close[~hit] = np.isinf(t[~hit])
    return simple & ~close


@pytest.mark.parametrize("name", [n if n == "sphere" else pytest.param(n, marks=pytest.mark.slow)
                                  for n in CLOSED])
def test_origins_inside_find_the_root_ahead(name, device, lanes):
    scene = algcl.load(name)
    o, d = _rays(name, scene.surface.dimension)
    t = scene.intersect(o, d, lanes=lanes, device=device)
    wrong = _wrong(scene, o, d, t)
    assert not wrong.any(), [(o[i].round(3).tolist(), d[i].round(3).tolist(), t[i])
                             for i in np.flatnonzero(wrong)[:3]]


FAR = [("barth-sextic", "auto"), ("kummer", "auto"),
       *[(name, solver) for name in ("endrass-octic", "chmutov-16")
         for solver in ("bernstein", "descartes", "sturm")]]


@pytest.mark.slow
@pytest.mark.parametrize("name, solver", FAR)
def test_far_origins_find_the_first_root(name, solver, device):
    """Rays from 300, 1000 and 10^4 units aimed near the surface: the interval's pieces keep the
    coefficients well conditioned however far the start, and each root is confirmed where it lies."""
    scene = algcl.load(name)
    rng = np.random.default_rng(zlib.crc32(f"far {name}".encode()))
    for distance in (300.0, 1000.0, 1e4):
        u = rng.normal(size=(150, 3))
        o = u / np.linalg.norm(u, axis=1)[:, None] * distance
        d = -o + rng.normal(size=(150, 3)) * 2
        t = scene.intersect(o, d, solver=solver, lanes=None, device=device)
        wrong = _wrong(scene, o, d, t)
        assert not wrong.any(), (distance, [(o[i].round(3).tolist(), t[i])
                                            for i in np.flatnonzero(wrong)[:3]])


@pytest.mark.slow
@pytest.mark.parametrize("k", [12, 16])
def test_high_degree_unbounded_rays(k, device):
    """T_k(x) + T_k(y) + T_k(z) + 1 = 0 (Chebyshev, expanded) from radius 4, (0, inf]."""
    from numpy.polynomial import chebyshev

    c = chebyshev.cheb2poly([0] * k + [1])
    term = lambda v: " + ".join(f"({int(x)}) {v}^{i}" for i, x in enumerate(c) if x)  # noqa: E731
    scene = algcl.parse(f"{term('x')} + {term('y')} + {term('z')} + 1 = 0")
    rng = np.random.default_rng(k)
    u = rng.normal(size=(200, 3))
    o = u / np.linalg.norm(u, axis=1)[:, None] * 4
    d = -o + rng.normal(size=(200, 3))
    t = scene.intersect(o, d, lanes=None, device=device)
    wrong = _wrong(scene, o, d, t)
    assert not wrong.any(), [(o[i].round(3).tolist(), t[i]) for i in np.flatnonzero(wrong)[:3]]


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CLOSED))
@pytest.mark.parametrize("solver", list(SOLVERS))
def test_origins_inside_every_solver(name, solver, device):
    scene = algcl.load(name)
    if SOLVERS[solver] < scene.surface.max_part_degree:
        pytest.skip(f"{solver} handles degree <= {SOLVERS[solver]}")
    o, d = _rays(name, scene.surface.dimension)
    t = scene.intersect(o, d, solver=solver, lanes=None, device=device)
    wrong = _wrong(scene, o, d, t)
    assert not wrong.any(), [(o[i].round(3).tolist(), d[i].round(3).tolist(), t[i])
                             for i in np.flatnonzero(wrong)[:3]]


@pytest.mark.slow
@pytest.mark.parametrize("k", [36, 40])
def test_past_povrays_degree(k, device):
    """x^k + y^k + z^k = 1 at degree 36 and 40 (POV-Ray stops at 35): certified first roots from
    radius 3 on (0, inf], and a render that sees the surface's silhouette."""
    scene = algcl.parse(f"x^{k} + y^{k} + z^{k} = 1")
    assert scene.surface.max_part_degree == k
    rng = np.random.default_rng(k)
    u = rng.normal(size=(150, 3))
    o = u / np.linalg.norm(u, axis=1)[:, None] * 3
    d = -o + rng.normal(size=(150, 3)) * 0.7
    t = scene.intersect(o, d, lanes=None, device=device)
    wrong = _wrong(scene, o, d, t)
    assert not wrong.any(), [(o[i].round(3).tolist(), t[i]) for i in np.flatnonzero(wrong)[:3]]
    img = scene.render(48, 48, eye=(0, -6, 0), device=device)
    # Nearly a cube of half-width 1 seen face on from 6 units: hits fill the middle, not the corners.
    assert img.hits[24, 24] and img.hits[14:34, 14:34].all() and not img.hits[0, 0]


@pytest.mark.parametrize("k", [8, pytest.param(12, marks=pytest.mark.slow), 20])
def test_a_loose_root_bound_still_finds_the_roots_near_the_origin(k, device):
    """x^k + y^(k-2) + z^k + xyz = 1: along directions of small x and z components the leading
    coefficient, d_x^k + d_z^k, is tiny against the others, so Fujiwara's bound reaches hundreds of
    units past a surface of radius 1, and equal pieces over all of it are each longer than the
    surface, whose coefficients then cancel (kernels/trace.cl searches such an interval in three
    parts). Every ray of a view, against certified roots."""
    scene = algcl.parse(f"x^{k} + y^{k - 2} + z^{k} + x*y*z = 1")
    from algcl.rays import pixel_rays

    o, d = pixel_rays(scene, 40)
    t = scene.intersect(o, d, lanes=None, device=device)
    assert np.isfinite(t).sum() > 100
    wrong = _wrong(scene, o, d, t)
    assert not wrong.any(), [(o[i].round(3).tolist(), d[i].round(3).tolist(), t[i])
                             for i in np.flatnonzero(wrong)[:3]]


def test_a_power_of_a_sphere_is_the_sphere():
    """(x^2 + y^2 + z^2 - 1)^13, degree 26 as written: its square-free part, the sphere, is drawn."""
    scene = algcl.parse("(x^2 + y^2 + z^2 - 1)^13")
    assert scene.surface.part_degrees == [2]
    assert scene.intersect([[0, 0, -5]], [[0, 0, 1]]).round(12).tolist() == [4.0]


# (surface, origin, direction): a chord from 1000 units that nearly touches Endrass's octic (two
# roots 8e-6 apart in t), and a ray from 300 units past Chmutov-16's cube, where a long piece's
# cancelling coefficients show a root at t = 0.99846 with P = 3854 there.
UNCONFIRMED = [
    ("endrass-octic", [489.40199435301355, 481.9195985182458, 726.8006525088606],
     [-488.5257548798178, -481.3183798588522, -726.8398885974577]),
    ("chmutov-16", [101.05366367948925, 165.44997847407598, 228.9420487369685],
     [-100.05955988641146, -164.58596712014221, -229.9720959278899]),
]


@pytest.mark.parametrize("solver", list(SOLVERS))
def test_roots_are_confirmed_where_they_lie(solver, device):
    """Each root `Scene.intersect` finds is sought again next to itself: the near-tangent chord
    gets its certified first root, the made-up one is dropped (the ray misses), every solver."""
    for name, o, d in UNCONFIRMED:
        scene = algcl.load(name)
        if SOLVERS[solver] < scene.surface.max_part_degree:
            continue
        t = scene.intersect([o], [d], solver=solver, device=device)
        assert not _wrong(scene, np.array([o]), np.array([d]), t).any(), (name, t)
