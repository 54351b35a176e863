"""Render effects: each one draws what the geometry or the compositing formula says, and a scene's
program holds only the effects the scene asks for.

Most pictures are parallel views, where each pixel's ray is known exactly (`rays`), so the
expected image is computed here in numpy and compared pixel by pixel. Scenes are shared through
module fixtures and the effect sets are few: each distinct program is a PoCL build (about 1 s).
"""

import difflib
import re
import shutil
import subprocess

import numpy as np
import pytest

import algcl
from algcl.errors import AlgclError, EqError
from algcl.program import LAYERS, Effects, Program, built_programs

SPHERE = "x^2 + y^2 + z^2 = 1\nview clip = 1.5"
# A ball of radius 1/2 centred at (0, 0, 1), above the plane z = 0: two factors of one equation.
BALL_ON_PLANE = "(x^2 + y^2 + (z - 1)^2 - 1/4) z = 0\nview clip = 2.5\nview center = 0, 0, 0.5"
BALL, BALL_RADIUS = np.array([0.0, 0.0, 1.0]), 0.5

SIDE = dict(eye=(0, -5, 0), look=(0, 0, 0), up=(0, 0, 1), projection="parallel", extent=1.25)
ABOVE = dict(eye=(0, 0, 5), look=(0, 0, 0), up=(0, 1, 0), projection="parallel", extent=2.0)
# White on both sides, no highlight: a pixel's colour is ambient + sum of light colour * (L . n).
MATTE = dict(front=(1, 1, 1), back=(1, 1, 1), ambient=0.1, specular=0)
BACKGROUND = np.array([0.1, 0.1, 0.12])


@pytest.fixture(scope="module")
def sphere():
    return algcl.parse(SPHERE)


@pytest.fixture(scope="module")
def ball():
    return algcl.parse(BALL_ON_PLANE)


def rays(scene, size: int, view: dict) -> tuple[np.ndarray, np.ndarray]:
    """Each pixel's ray origin (size, size, 3) and the common unit direction of a parallel view."""
    camera, _, _ = scene.camera(size, size, view)
    u = 2 * (np.arange(size) + 0.5) / size - 1
    v = 1 - 2 * (np.arange(size) + 0.5) / size
    R, U, V = (np.asarray(a) for a in (camera.R, camera.U, camera.V))
    o = R + u[None, :, None] * U + v[:, None, None] * V
    return o, np.asarray(camera.D) / np.linalg.norm(camera.D)


def first_ball_hit(p: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """The distance from each point p along the unit direction(s) to the ball, inf if it misses."""
    oc = p - BALL
    b = (oc * direction).sum(-1)
    disc = b * b - ((oc * oc).sum(-1) - BALL_RADIUS**2)
    s = -b - np.sqrt(np.where(disc > 0, disc, 0))
    return np.where((disc > 0) & (s > 0), s, np.inf)


def plane_points(ball, img, size: int, view: dict):
    """Where each ray meets z = 0, and which pixels show the plane (not the ball, inside the clip)."""
    o, d = rays(ball, size, view)
    t = -o[..., 2] / d[2]
    return o + t[..., None] * d, np.abs(img.depth - t) < 1e-6 * t


# --- lights and shadows -----------------------------------------------------------------------
@pytest.mark.parametrize("light", [{"dir": (1.0, 0.5, 2.0)}, {"point": (1.0, 0.5, 2.5)}])
def test_the_shadow_of_a_ball_falls_where_the_geometry_says(ball, light):
    """Seen from above, a plane point is in shadow exactly when the way to the light meets the
    ball; elsewhere it is lit by the light's colour times cos(angle), over the ambient term."""
    colour = np.array([1.0, 0.5, 0.25])
    img = ball.render(96, 96, shadows=True, lights=[{**light, "colour": tuple(colour)}], **ABOVE, **MATTE)
    p, on_plane = plane_points(ball, img, 96, ABOVE)
    if "point" in light:
        towards = np.asarray(light["point"]) - p
        distance = np.linalg.norm(towards, axis=-1)
    else:
        towards, distance = np.broadcast_to(light["dir"], p.shape), np.inf
    L = towards / np.linalg.norm(towards, axis=-1, keepdims=True)
    blocked = first_ball_hit(p, L) < distance
    want = np.where(blocked[..., None], 0.1, 0.1 + colour * L[..., 2:3])
    rgb = img.rgba[..., :3]
    assert on_plane.sum() > 4000 and (blocked & on_plane).sum() > 150
    wrong = on_plane & (np.abs(rgb - want).max(axis=-1) > 1e-5)
    assert wrong.sum() <= 2, np.argwhere(wrong)


def test_shadow_rays_do_not_hit_their_own_start():
    """With the light straight behind the camera, a visible point sees the light along its own ray
    reversed, so no visible point is in shadow: shadows on and off give the same picture. A shadow
    ray that found the root at its start (POV-Ray's acne on Barth's sextic) would darken half."""
    barth = algcl.load("barth-sextic")
    camera, centre, radius = barth.camera(96, 96)
    back = np.subtract(camera.E, centre)
    view = dict(eye=tuple(camera.E), projection="parallel", extent=1.02 * radius, lights=[tuple(back)])
    plain, shadowed = barth.render(96, 96, **view), barth.render(96, 96, shadows=True, **view)
    assert plain.hits.mean() > 0.2
    np.testing.assert_array_equal(shadowed.rgba, plain.rgba)


# --- reflection, transparency -----------------------------------------------------------------
def test_a_mirror_shows_the_ball_where_reflection_says(ball):
    """A mirror plane (reflectivity 1, one bounce) seen obliquely shows, at each point, what the
    reflected ray d - 2 (d.n) n meets: the ball, shaded as at that point of the ball, else the
    background."""
    view = dict(eye=(0, -4, 3), look=(0, 0, 0.3), up=(0, 0, 1), projection="parallel", extent=2.0)
    L = np.array([0.3, -1.0, 1.0])
    img = ball.render(96, 96, reflectivity=1, bounces=1, lights=[{"dir": tuple(L), "colour": (1, 1, 1)}],
                      **view, **MATTE)
    p, on_plane = plane_points(ball, img, 96, view)
    _, d = rays(ball, 96, view)
    r = d * (1, 1, -1)
    s = first_ball_hit(p, r)
    sees_ball = np.isfinite(s)
    q = p + np.where(sees_ball, s, 0)[..., None] * r
    normal = (q - BALL) / BALL_RADIUS
    want = np.where(sees_ball[..., None], 0.1 + np.clip(normal @ (L / np.linalg.norm(L)), 0, None)[..., None],
                    BACKGROUND)
    assert on_plane.sum() > 3000 and (sees_ball & on_plane).sum() > 150
    wrong = on_plane & (np.abs(img.rgba[..., :3] - want).max(axis=-1) > 1e-4)
    assert wrong.sum() <= 2, np.argwhere(wrong)


def test_two_layers_of_a_sphere_composite_as_the_formula_says(sphere):
    """Opacity a_f in front and a_b behind: a_f c_f + (1 - a_f) (a_b c_b + (1 - a_b) background),
    where the far layer is the second root along the ray, seen from inside (the back side)."""
    a_f, a_b = 0.4, 0.7
    front, back = np.array([0.9, 0.5, 0.2]), np.array([0.2, 0.4, 0.9])
    img = sphere.render(64, 64, opacity=(a_f, a_b), front=tuple(front), back=tuple(back), ambient=0.1,
                        specular=0, lights=[{"dir": (0, -1, 0), "colour": (1, 1, 1)}], **SIDE)
    o, _ = rays(sphere, 64, SIDE)
    r2 = o[..., 0] ** 2 + o[..., 2] ** 2
    s = np.sqrt(np.clip(1 - r2, 0, None))[..., None]  # L . n at both layers, for a light at the eye
    want = a_f * front * (0.1 + s) + (1 - a_f) * (a_b * back * (0.1 + s) + (1 - a_b) * BACKGROUND)
    inside, outside = r2 < 0.98, r2 > 1.02
    np.testing.assert_allclose(img.rgba[inside][:, :3], want[inside], atol=1e-5)
    np.testing.assert_allclose(img.rgba[outside][:, :3], np.broadcast_to(BACKGROUND, (outside.sum(), 3)),
                               atol=1e-6)


def test_changing_values_never_rebuilds(sphere):
    """Opacities, colours, light directions are kernel arguments; only effects and counts compile."""
    light = [{"dir": (0, -1, 0), "colour": (1, 1, 1)}]
    sphere.render(8, 8, opacity=(0.4, 0.7), lights=light, **SIDE)
    built = built_programs()
    sphere.render(8, 8, opacity=(0.1, 0.9), front=(1, 0, 0), lights=[{"dir": (1, -2, 0)}], **SIDE)
    assert built_programs() == built


# --- clipping -----------------------------------------------------------------------------------
def test_a_cut_plane_removes_exactly_its_half_space(sphere):
    """Cut by z <= 0.3 and seen from above, a ray meets the top of the sphere where that is below
    the cut, and otherwise, through the opening, the inside of the bottom."""
    img = sphere.render(64, 64, cuts=[(0, 0, 1, 0.3)], **dict(ABOVE, extent=1.25))
    o, _ = rays(sphere, 64, dict(ABOVE, extent=1.25))
    r2 = o[..., 0] ** 2 + o[..., 1] ** 2
    top = np.sqrt(np.clip(1 - r2, 0, None))
    z = np.where(top <= 0.3, top, -top)
    hits = r2 < 1
    assert (img.hits != hits).sum() <= 2
    both = hits & img.hits & (np.abs(top - 0.3) > 1e-3)
    np.testing.assert_allclose(img.depth[both], (5 - z)[both], rtol=1e-6)


def test_the_box_clip_keeps_exactly_the_box(sphere):
    """Half-widths (0.7, 0.8, 0.9): from the side, a ray at (x, z) inside the box's face meets the
    sphere's front y = -sqrt(1 - x^2 - z^2) only when that is within |y| <= 0.8; otherwise the back
    root is outside the box too, and the ray misses."""
    img = sphere.render(64, 64, clip_shape="box", box=(0.7, 0.8, 0.9), **SIDE)
    o, _ = rays(sphere, 64, SIDE)
    x, z = o[..., 0], o[..., 2]
    s = np.sqrt(np.clip(1 - x**2 - z**2, 0, None))
    hits = (x**2 + z**2 < 1) & (np.abs(x) < 0.7) & (np.abs(z) < 0.9) & (s <= 0.8)
    assert hits.sum() > 200 and (img.hits != hits).sum() <= 2
    both = hits & img.hits
    np.testing.assert_allclose(img.depth[both], (5 - s)[both], rtol=1e-6)


def test_no_clip_draws_an_unbounded_surface_whole():
    cylinder = algcl.parse("x^2 + y^2 = 1\nview clip = 1")
    view = dict(SIDE, extent=3.0)
    img = cylinder.render(48, 48, clip_shape="none", **view)
    x = rays(cylinder, 48, view)[0][..., 0]
    assert (img.hits == (np.abs(x) < 1)).all()
    np.testing.assert_allclose(img.depth[img.hits], 5 - np.sqrt(1 - x[img.hits] ** 2), rtol=1e-6)


def test_the_clip_surface_is_a_film_over_the_picture(sphere):
    colour, alpha = np.array([1.0, 0.0, 0.0]), 0.25
    plain = sphere.render(48, 48, **SIDE)
    img = sphere.render(48, 48, clip_surface=True, clip_colour=tuple(colour), clip_opacity=alpha, **SIDE)
    o, _ = rays(sphere, 48, SIDE)
    r = np.hypot(o[..., 0], o[..., 2])
    enters = r < 1.5  # the clip sphere's radius
    under = plain.rgba[..., :3]
    want = np.where(enters[..., None], (1 - alpha) * under + alpha * colour, under)
    sure = np.abs(r - 1.5) > 0.02
    np.testing.assert_allclose(img.rgba[sure][:, :3], want[sure], atol=1e-6)
    np.testing.assert_array_equal(img.depth, plain.depth)


# --- antialiasing, curves, output modes ----------------------------------------------------------
def test_antialiased_edges_have_the_coverage_of_the_disc(sphere):
    """4 x 4 stratified samples: alpha is the fraction of a pixel the disc covers, to within the
    strata the edge crosses; inside 1, outside 0, and in total the disc's area."""
    size, n = 48, 4
    img = sphere.render(size, size, aa=n, **SIDE)
    # The coverage, from a 32 x 32 grid in each pixel; wholly inside: all four corners are.
    k = 32
    f = (np.arange(size * k) + 0.5) / (size * k)
    x, z = (2 * f - 1) * 1.25, (1 - 2 * f) * 1.25
    exact = (x[None, :] ** 2 + z[:, None] ** 2 < 1).reshape(size, k, size, k).mean(axis=(1, 3))
    edges = np.abs(2 * np.arange(size + 1) / size - 1) * 1.25
    near, far = np.minimum(edges[:-1], edges[1:]), np.maximum(edges[:-1], edges[1:])
    near[size // 2 - 1:size // 2 + 1] = 0  # the middle pixels reach the axis
    inside = far[:, None] ** 2 + far[None, :] ** 2 < 1
    outside = near[:, None] ** 2 + near[None, :] ** 2 > 1
    alpha = img.rgba[..., 3]
    assert (alpha[inside] == 1).all() and (alpha[outside] == 0).all()
    edge = ~inside & ~outside
    partly = (exact > 0.2) & (exact < 0.8)
    assert partly.sum() > 30 and ((alpha[partly] > 0) & (alpha[partly] < 1)).all()  # not 0 or 1
    assert np.abs(alpha[edge] - exact[edge]).max() <= (2 * n - 1) / n**2 + 0.05
    assert np.abs(alpha[edge] - exact[edge]).mean() < 0.06
    assert alpha.sum() == pytest.approx(np.pi / (2.5 / size) ** 2, rel=0.01)
    # Colours are blends too: a half-covered pixel is neither the background nor the surface.
    half = edge & (np.abs(exact - 0.5) < 0.2)
    assert (np.abs(img.rgba[half][:, :3] - BACKGROUND).max(axis=1) > 1e-3).all()


def test_bands_count_samples_and_join_into_the_whole_frame(sphere, monkeypatch):
    """A launch holds about RAYS_PER_LAUNCH primary rays, samples counted (so Ctrl-C and progress
    are seen between the bands of an antialiased frame too); the bands, each a launch from its own
    first row, make the frame that one launch makes."""
    import pyopencl as cl

    from algcl import render

    whole = sphere.render(48, 48, aa=4, **SIDE)
    assert render.band_rows(48, 2, samples=16) >= 48  # 36 864 rays: one band
    monkeypatch.setattr(render, "RAYS_PER_LAUNCH", 48 * 16 * 3)  # three rows of 4 x 4 samples
    assert render.band_rows(48, 1, samples=16) == 3 and render.band_rows(48, 2, samples=16) == 2
    launches, enqueue = [], cl.enqueue_nd_range_kernel
    monkeypatch.setattr(cl, "enqueue_nd_range_kernel", lambda *a, **k: launches.append(a) or enqueue(*a, **k))
    banded = sphere.render(48, 48, aa=4, **SIDE)
    assert len(launches) >= 16
    for field in ("rgba", "depth", "normal"):
        np.testing.assert_array_equal(getattr(banded, field), getattr(whole, field))


def test_intersection_curves_are_bands_of_constant_screen_width(sphere):
    """Curves with z = 0 and with y = -1/2, 2 pixels wide. Seen from the side z = 0 is a straight
    band of two pixel rows; y = -1/2 is the circle of radius sqrt(3)/2 on screen, where the sphere
    slopes at 60 degrees, and it too is a band 2 pixels wide on screen (not in space)."""
    size, pixel = 64, 2.5 / 64
    magenta = (1.0, 0.0, 1.0)
    img = sphere.render(size, size, curves=[(0, 0, 1, 0), (0, 1, 0, -0.5)], curve_width=2,
                        curve_colour=magenta, **SIDE)
    o, _ = rays(sphere, size, SIDE)
    r = np.hypot(o[..., 0], o[..., 2])
    from_line, from_circle = np.abs(o[..., 2]) / pixel, np.abs(r - np.sqrt(0.75)) / pixel
    want = (r < 1) & ((from_line <= 1) | (from_circle <= 1))
    drawn = (img.rgba[..., :3] == magenta).all(axis=-1)
    assert want.sum() > 200
    # The band's edges are where the first-order screen distance meets one pixel: allow a tenth.
    unsure = (np.abs(from_circle - 1) < 0.1) | (np.abs(r - 1) < 0.05)
    assert not (drawn != want)[~unsure].any(), np.argwhere((drawn != want) & ~unsure)


def test_output_modes_write_their_channel_and_skip_shading(sphere):
    shaded = sphere.render(32, 32, **SIDE)
    depth, normals, mask = (sphere.render(32, 32, mode=m, **SIDE) for m in ("depth", "normals", "mask"))
    hit = shaded.hits
    for img in (depth, normals, mask):
        np.testing.assert_array_equal(img.depth, shaded.depth)
        np.testing.assert_array_equal(img.rgba[..., 3], hit)
        assert (img.rgba[~hit][:, :3] == 0).all()
    # depth: the clip sphere's near side (5 - 1.5 from the image plane) white, its far side black
    np.testing.assert_allclose(depth.rgba[hit][:, 0], (6.5 - shaded.depth[hit]) / 3, atol=1e-6)
    np.testing.assert_array_equal(normals.normal, shaded.normal)
    np.testing.assert_allclose(normals.rgba[..., :3], np.where(hit[..., None], 0.5 + 0.5 * shaded.normal, 0),
                               atol=1e-7)
    assert (mask.rgba[hit][:, :3] == 1).all() and (depth.normal == 0).all()


# --- what each program holds --------------------------------------------------------------------
# Code that only an effect brings (function calls and uses of its values).
# What each effect's own code names: the functions it calls and the values of the scene that only
# it reads (kernels/*.cl).
MARKERS = {
    "shadows": ["in_shadow("], "point lights": ["POINT_LIGHTS"],
    "reflection": ["mirror(", "M_REFLECT"], "transparency": ["see_through(", "M_OPACITY"],
    "box": ["clip_to_box("], "no clip": ["clip_to_bound("],
    "cut planes": ["cut_by_plane("], "clip surface": ["M_CLIP_OPACITY"],
    "antialiasing": ["supersample(", "jitter("],
    "curves": ["on_curve("], "depth mode": ["M_DEPTH_RANGE"], "normals mode": ["normal_colours("],
}
SECONDARY = ["next_hit(", "surface_next_root("]  # rays from the surface: shadows, reflection, layers
TURNED_ON = {
    "shadows": Effects(shadows=True), "point lights": Effects(point_lights=1),
    "reflection": Effects(bounces=2), "transparency": Effects(layers=4), "cut planes": Effects(cut_planes=1),
    "clip surface": Effects(clip_surface=True), "curves": Effects(curves=1), "antialiasing": Effects(aa=3),
}
INSTEAD = {"box": Effects(clip="box"), "no clip": Effects(clip="none"),
           "depth mode": Effects(mode="depth").normalised(),
           "normals mode": Effects(mode="normals").normalised()}
needs_cpp = pytest.mark.skipif(shutil.which("cpp") is None, reason="needs a C preprocessor (cpp)")


def live_lines(program: Program) -> list[str]:
    """The lines of the program's text that the compiler sees: those the C preprocessor keeps
    (cpp's line markers map its output back to the text), directives and comments dropped."""
    text = program.text
    out = subprocess.run(["cpp", "-undef", "-w"], input=text, capture_output=True, text=True,
                         check=True).stdout
    source, kept, line = text.splitlines(), [], 1
    for row in out.splitlines():
        marker = re.match(r'# (\d+) "<stdin>"', row)
        if marker:
            line = int(marker.group(1))
            continue
        if row.startswith("# "):  # another file's marker (cpp's own built-ins)
            continue
        if row.strip():
            kept.append(source[line - 1])
        line += 1
    return kept


def sphere_program(sphere, effects: Effects | None = None) -> Program:
    return Program("double", 1, sphere.surface, "closed", effects or Effects())


@needs_cpp
def test_a_plain_program_holds_no_effect_code(sphere):
    plain = "\n".join(live_lines(sphere_program(sphere)))
    for effect, markers in {**MARKERS, "secondary rays": SECONDARY}.items():
        assert not any(m in plain for m in markers), effect
    # The same markers are found where the effect is on (so their absence above means something).
    for effect, effects in {**TURNED_ON, **INSTEAD}.items():
        live = "\n".join(live_lines(sphere_program(sphere, effects)))
        assert all(m in live for m in MARKERS[effect]), effect
    # One light loop of a compile-time length, and the root finder at the sphere's degree only.
    assert "    for (int l = 0; l < DIR_LIGHTS; ++l) { /* not unrolled: with shadows each holds a solve */" \
        in plain and sphere_program(sphere).defines()["DIR_LIGHTS"] == 2
    assert "first_root_d2(" in plain and "first_root_d1(" not in plain and "first_root_d3(" not in plain


def test_a_program_holds_a_solver_copy_per_degree_it_solves():
    barth = algcl.load("barth-sextic").surface
    plain = Program("double", 1, barth, "auto")
    shadowed = Program("double", 1, barth, "auto", Effects(shadows=True))
    assert plain.solver_degrees() == [6] and shadowed.solver_degrees() == [5, 6]
    assert "#define SOLVER_FN(name) name##_d6" in plain.text and "_d5" not in plain.text
    assert "only_in_lanes(a + 1, 5, on, p)" in shadowed.text and "first_root_d5(p, tol)" in shadowed.text
    # The closed forms fall back on the Bernstein isolator: a copy of it under its own names.
    kummer = Program("double", 1, algcl.load("kummer").surface, "closed")
    assert kummer.files()[len(LAYERS):] == ["solver.h", "solve_bernstein", "solver.h", "solve_closed",
                                             "trace", "scene", "clip", "shade", "render", "encode"]
    assert "#define SOLVER_FN(name) fallback_##name##_d4" in kummer.text


@needs_cpp
@pytest.mark.parametrize("effect", list(TURNED_ON) + list(INSTEAD))
def test_an_effect_adds_only_its_own_code(sphere, effect):
    """Turning an effect on only inserts lines into the plain program (antialiasing replaces the
    lines of the single sample), and what it inserts is its own code: no other effect's."""
    plain = live_lines(sphere_program(sphere))
    changed = live_lines(sphere_program(sphere, {**TURNED_ON, **INSTEAD}[effect]))
    ops = difflib.SequenceMatcher(None, plain, changed, autojunk=False).get_opcodes()
    removed = [line for tag, i1, i2, _, _ in ops if tag in ("delete", "replace") for line in plain[i1:i2]]
    added = "\n".join(line for tag, _, _, j1, j2 in ops if tag in ("insert", "replace")
                      for line in changed[j1:j2])
    if effect in TURNED_ON:
        assert len(removed) <= (4 if effect == "antialiasing" else 0), removed
    assert all(m in added for m in MARKERS[effect]), effect
    for other, markers in MARKERS.items():
        if other != effect:
            assert not any(m in added for m in markers), (effect, other)
    uses_secondary = effect in ("shadows", "reflection", "transparency")
    assert [m in added for m in SECONDARY] == [uses_secondary] * len(SECONDARY), effect


@needs_cpp
def test_modes_other_than_shaded_hold_no_shading(sphere):
    shaded = "\n".join(live_lines(sphere_program(sphere)))
    depth = "\n".join(live_lines(sphere_program(sphere, Effects(mode="depth").normalised())))
    for name in ("surface_colour(", "pow_int(hn / sqrt(hh), shininess)", "add_light("):
        assert name in shaded and name not in depth, name


# --- settings: the .eq file, overrides, mistakes --------------------------------------------------
EFFECTS_EQ = """x^2 + y^2 + z^2 = 1
view shadows = on
view aa = 2
view opacity = 0.5, 1
light point = 2, -2, 3 colour 1, 0.9, 0.8
light dir = 0, -1, 1
cut plane = 0, 0, 1, 0.5
curve plane = 1, 0, 0, 0
"""


def test_effects_are_set_in_the_eq_file_and_overridden_in_render():
    scene = algcl.parse(EFFECTS_EQ)
    camera = scene.camera(8, 8)[0]
    effects, shading = scene._settings(camera, {})
    assert effects == Effects(dir_lights=1, point_lights=1, shadows=True, layers=4, cut_planes=1, aa=2,
                              curves=1)
    assert shading.point_lights == (((2.0, -2.0, 3.0), (1.0, 0.9, 0.8)),)
    assert shading.opacity == (0.5, 1.0) and shading.cut_planes == ((0.0, 0.0, 1.0, 0.5),)
    overridden, _ = scene._settings(camera, {"shadows": False, "aa": 1, "opacity": 1, "cuts": [],
                                             "mode": "mask"})
    assert overridden == Effects(clip="sphere", mode="mask", dir_lights=0)


@pytest.mark.parametrize("text, words", [
    ("light point = 1, 2\nx", "a light position takes 3 values, not 2"),
    ("light spot = 1, 2, 3\nx", "unknown light kind 'spot'"),
    ("light dir = 1, 0, 0 colour 1, 1\nx", "colour takes 3 values"),
    ("cut plane = 0, 0, 0, 1\nx", "normal cannot be zero"),
    ("curve plane = 0, 0, 1\nx", "a plane takes 4 values"),
    ("cut line = 0, 0, 1, 0\nx", "unknown cut kind 'line'"),
])
def test_effect_directives_with_mistakes(text, words):
    with pytest.raises(EqError, match=words):
        algcl.parse(text)


@pytest.mark.parametrize("overrides, words", [
    ({"aa": 0}, "'aa' must be a whole number from 1 to 16"), ({"aa": 2.5}, "whole number"),
    ({"mode": "fancy"}, "unknown mode 'fancy'"), ({"clip_shape": "cube"}, "unknown clip_shape"),
    ({"opacity": 1.5}, "'opacity' must be from 0 to 1"), ({"opacity": (0.1, 0.2, 0.3)}, "2 finite"),
    ({"reflectivity": 0.5, "bounces": 0}, "'bounces' must be a whole number from 1"),
    ({"opacity": 0.5, "layers": 1}, "'layers' must be a whole number from 2"),
    ({"shadows": "maybe"}, "on or off"), ({"lights": [(1, 0, 0)] * 9}, "1 to 8 lights"),
    ({"lights": [{"spot": (1, 2, 3)}]}, "a light is a direction, or a dict"),
    ({"lights": [{"point": (1, 2)}]}, "'light point' must be 3 finite"),
    ({"cuts": [(0, 0, 1)]}, "must be 4 finite"), ({"cuts": [(0, 0, 0, 1)]}, "zero normal"),
    ({"curves": "z = 0"}, "list of at most 8 planes"), ({"box": (1, 2)}, "box"), ({"box": -1}, "positive"),
    ({"curve_width": 0}, "curve width"), ({"clip_opacity": 2}, "'clip_opacity' must be from 0 to 1"),
])
def test_bad_effect_settings_are_one_line_errors(sphere, overrides, words):
    with pytest.raises(AlgclError, match=words) as info:
        sphere.render(8, 8, **overrides)
    assert "\n" not in str(info.value)
