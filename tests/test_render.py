"""Rendering: geometry of the picture, camera invariance, every shipped surface, image files."""

import math
import os

import numpy as np
import OpenImageIO as oiio
import pytest

import algcl
from algcl.errors import AlgclError
from algcl.write import colour_and_alpha

SPHERE = "x^2 + y^2 + z^2 = 1\nview clip = 1.5"
# The shipped surface the fast subset renders (each surface is a program to build; the others are slow).
FAST_SURFACE = "barth-sextic"


@pytest.fixture(scope="module")
def sphere():
    return algcl.parse(SPHERE)


def test_parallel_view_of_a_sphere_is_a_disc(sphere):
    img = sphere.render(64, 64, eye=(0, -5, 0), projection="parallel", extent=1.25)
    u = (2 * (np.arange(64) + 0.5) / 64 - 1) * 1.25
    disc = (u[None, :] ** 2 + u[:, None] ** 2) < 1
    differ = img.hits != disc
    assert differ.sum() <= 2, np.argwhere(differ)
    # Depth along the parallel rays: from the image plane y = -5 to the sphere's front.
    want = 5 - np.sqrt(np.clip(1 - u[None, :] ** 2 - u[:, None] ** 2, 0, None))
    np.testing.assert_allclose(img.depth[disc & img.hits], want[disc & img.hits], rtol=1e-6)


def test_normals_are_unit_and_face_the_viewer(sphere):
    img = sphere.render(48, 48, eye=(0, -4, 1))
    n = img.normal[img.hits]
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1, atol=1e-5)
    assert (n[:, 1] < 0.05).all()  # the camera is on the -y side
    assert np.isfinite(img.rgba).all()
    assert set(np.unique(img.rgba[..., 3])) == {0.0, 1.0}


def test_inside_is_drawn_in_the_back_colour(sphere):
    outside = sphere.render(16, 16, eye=(0, -4, 0), front=(1, 0, 0), back=(0, 0, 1), specular=0)
    inside = sphere.render(16, 16, eye=(0, 0, 0), look=(0, 1, 0), front=(1, 0, 0), back=(0, 0, 1),
                           specular=0)
    c_out, c_in = outside.rgba[8, 8, :3], inside.rgba[8, 8, :3]
    assert c_out[0] > 0 and c_out[1] == 0 and c_out[2] == 0
    assert c_in[2] > 0 and c_in[0] == 0 and c_in[1] == 0


@pytest.mark.parametrize("name", [pytest.param("kummer", marks=pytest.mark.slow), FAST_SURFACE])
def test_distant_cameras_see_the_same_surface(name):
    """Rays are re-expressed on their clipped interval, so distance does not spoil the picture: a
    parallel view from 10x, 100x and 1000x the distance is the same picture, and so is a perspective
    view from 1000x the distance with its field of view narrowed to match (it is then parallel to
    within a thousandth of a pixel)."""
    scene = algcl.load(name)
    camera, centre, radius = scene.camera(128, 128)
    eye, look = np.asarray(camera.E), np.asarray(centre)
    fov = scene.view("fov")
    half = math.tan(math.radians(fov) / 2) * np.linalg.norm(eye - look)
    base = scene.render(128, 128, eye=tuple(eye), projection="parallel", extent=half).hits
    assert 0.05 < base.mean() < 0.95
    for k in (10, 100, 1000):
        far = scene.render(128, 128, eye=tuple(look + k * (eye - look)), projection="parallel",
                           extent=half).hits
        assert (far == base).mean() >= 0.999, (name, k, (far != base).sum())
    far_fov = 2 * math.degrees(math.atan(math.tan(math.radians(fov) / 2) / 1000))
    far = scene.render(128, 128, eye=tuple(look + 1000 * (eye - look)), fov=far_fov).hits
    assert (far == base).mean() >= 0.999, (name, "perspective", (far != base).sum())


def test_a_ray_from_far_away_finds_the_same_point():
    """The same ray lines, their origins moved 1000 clip radii back: t moves by exactly that."""
    scene = algcl.load("kummer")
    rng = np.random.default_rng(7)
    o = rng.uniform(-0.5, 0.5, size=(500, 3))
    d = rng.normal(size=(500, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    near = scene.intersect(o - 5 * d, d, tmax=10)
    far = scene.intersect(o - 5000 * d, d, tmin=4995, tmax=5005)
    hit = np.isfinite(near)
    assert hit.mean() > 0.5 and (np.isfinite(far) == hit).all()
    np.testing.assert_allclose(far[hit] - 4995, near[hit], atol=1e-8)


def _shipped():
    return [pytest.param(p.stem, marks=[] if p.stem == FAST_SURFACE else [pytest.mark.slow])
            for p in algcl.shipped_surfaces()]


# x^k + y^k + z^k = 1 for even k: convex, nearly the cube of half-width 1 at high k, whose flat faces
# seen face on make the longest cancellation a chord of the clip region can give at its degree. The
# fast subset takes the degree where the chords are cut into pieces and the one below (render_pieces).
SUPERCUBE_DEGREES = [pytest.param(k, marks=[] if k in (16, 24) else [pytest.mark.slow])
                     for k in (8, 16, 18, 20, 22, 24, 26, 30)]


@pytest.mark.parametrize("k", SUPERCUBE_DEGREES)
def test_a_flat_face_seen_face_on_is_hit_everywhere(k):
    scene = algcl.parse(f"x^{k} + y^{k} + z^{k} = 1")
    for distance in (3, 6):
        img = scene.render(48, 48, eye=(0, -distance, 0))
        centre = img.hits[18:30, 18:30]  # within the face y = -1 from either distance
        assert centre.all(), (k, distance, int((~centre).sum()))


@pytest.mark.parametrize("k", SUPERCUBE_DEGREES)
def test_a_convex_surface_casts_no_shadow_on_itself(k):
    """Every shadow ray from a lit point of a convex surface leaves it: the picture with shadows is
    the picture without, from face on and from a corner's side, where the lights graze the faces."""
    scene = algcl.parse(f"x^{k} + y^{k} + z^{k} = 1")
    for eye in ((0, -6, 0), (3, -4, 2.5)):
        plain = scene.render(48, 48, eye=eye)
        shadowed = scene.render(48, 48, eye=eye, shadows=True)
        wrong = np.abs(plain.rgba - shadowed.rgba).max(axis=2) > 1e-6
        assert not wrong.any(), (k, eye, int(wrong.sum()))


@pytest.mark.parametrize("name", _shipped())
def test_every_shipped_surface_renders(name):
    img = algcl.load(name).render(64, 64)
    assert np.isfinite(img.rgba).all()
    assert 0.02 < img.hits.mean() < 0.98, f"{name}: {img.hits.mean():.1%} of pixels hit"
    shade = img.rgba[img.hits][:, :3].sum(axis=1)
    assert (shade > 0).mean() > 0.95, f"{name}: black pixels on the surface"


def test_exr_round_trip(sphere, tmp_path):
    img = sphere.render(40, 30, eye=(0, -4, 0))
    path = tmp_path / "sphere.exr"
    img.save(str(path))
    inp = oiio.ImageInput.open(str(path))
    spec = inp.spec()
    assert tuple(spec.channelnames) == ("R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z")
    assert (spec.width, spec.height) == (40, 30)
    assert spec.getattribute("algcl:solver") == "closed"
    assert spec.getattribute("algcl:lanes") == img.metadata["lanes"]
    assert spec.getattribute("algcl:precision") == "double"
    assert "x^2 + y^2 + z^2 = 1" in spec.getattribute("algcl:equation")
    assert float(spec.getattribute("algcl:render_seconds")) > 0
    pixels = inp.read_image(format="float")
    inp.close()
    rgb, alpha = colour_and_alpha(img, "premultiplied")  # EXR's convention: colour times coverage
    np.testing.assert_array_equal(pixels[..., :3], rgb.astype(np.float32))
    np.testing.assert_array_equal(pixels[..., 3], alpha.astype(np.float32))
    np.testing.assert_array_equal(pixels[..., 4], img.depth)
    np.testing.assert_array_equal(pixels[..., 5:], img.normal)
    assert os.listdir(tmp_path) == ["sphere.exr"]  # no temporary file left


def test_png_is_8_bit_srgb(sphere, tmp_path):
    img = sphere.render(20, 20, background=(0.5, 0.5, 0.5))
    img.save(str(tmp_path / "s.png"))
    buf = oiio.ImageBuf(str(tmp_path / "s.png"))
    assert buf.spec().format == oiio.UINT8 and buf.spec().nchannels == 3
    corner = buf.get_pixels(oiio.UINT8)[0, 0]
    assert tuple(corner) == (188, 188, 188)  # sRGB encoding of linear 0.5
    assert img._repr_png_().startswith(b"\x89PNG")


def test_failed_write_leaves_nothing(sphere, tmp_path):
    img = sphere.render(8, 8)
    with pytest.raises(AlgclError, match="cannot write"):
        img.save(str(tmp_path / "s.unknownformat"))
    with pytest.raises(AlgclError, match="does not exist"):
        img.save(str(tmp_path / "missing" / "s.png"))
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("overrides, words", [
    ({"eye": (0, 0, 0), "look": (0, 0, 0)}, "same point"),
    ({"eye": (0, 0, 5), "up": (0, 0, 1)}, "parallel"),
    ({"eye": (1e200, 0, 0)}, "view direction is too long: its length overflows a double"),
    ({"eye": (1e160, 1e160, 1e160)}, "view direction is too long"),
    ({"up": (1e300, 1e300, 0)}, "up vector is too long"),
    ({"clip": 0}, "clip radius"),
    ({"fov": 180}, "field of view"),
    ({"params": {"nope": 1}}, "unknown parameter 'nope'"),
    ({"params": {}, "solver": "newton"}, "unknown solver"),
    ({"precision": "half"}, "unknown precision"),
    ({"colour": 1}, "unknown render setting"),
    ({"tolerance": 0}, "tolerance"),
    ({"projection": "fisheye"}, "unknown projection"),
    ({"lights": []}, "1 to 8 lights"),
    ({"shininess": 2.5}, "'shininess' must be a whole number from 0 to 10000, not 2.5"),
    ({"shininess": 1e9}, "'shininess' must be a whole number from 0 to 10000"),
])
def test_bad_render_settings_are_clear_errors(sphere, overrides, words):
    with pytest.raises(AlgclError, match=words):
        sphere.render(8, 8, **overrides)


HUGE_VIEWS = [{"look": (1e300, 0, 0)}, {"clip_shape": "box", "box": (1e200,) * 3},
              {"eye": (1e150, 0, 0), "look": (1e150, 1, 0)}] + [
    {name: tuple(sign * size * np.array(axes))} for name, axes in
    (("eye", (1, -1, 1)), ("look", (0, 1, 1)), ("up", (1, 1, 0)), ("center", (1, 0, 0)))
    for size in (1e155, 1e200, 1.7e308) for sign in (1, -1)]


@pytest.mark.parametrize("overrides", HUGE_VIEWS)
def test_huge_finite_view_settings_render_without_numpy_s_warnings(sphere, overrides):
    """Lengths that overflow a double are refused or replaced by algcl's own rules, never reported as
    numpy's overflow warning."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        try:
            image = sphere.render(8, 8, **overrides)
        except AlgclError:
            return
    assert not np.isnan(image.rgba).any()


@pytest.mark.parametrize("size", [(0, 8), (8, -1), (2.5, 8)])
def test_bad_sizes(sphere, size):
    with pytest.raises(AlgclError, match="whole number"):
        sphere.render(*size)


def test_parameter_outside_its_range_warns():
    scene = algcl.parse("param r = 1 in [0.5, 2]\nx^2 + y^2 + z^2 - r^2")
    with pytest.warns(UserWarning, match="outside its declared range"):
        scene.render(8, 8, params={"r": 3})
    with pytest.raises(AlgclError, match="finite"):
        scene.render(8, 8, params={"r": float("nan")})


def test_renders_trace_the_devices_packets(sphere, device, device_lanes, launches):
    """A render traces the device's packets: the largest tile width up to its preferred vector
    width (PoCL on AVX2: 4 doubles, 8 floats; 1 on a device preferring scalars), one work-item a
    tile of pixels: the launch has the image's rows of tiles and its columns of tiles filled out to
    whole work-groups (a wide image, so that the tile's width shows; renders with effects:
    tests/test_packets.py)."""
    from algcl.program import TILES

    for precision, lanes in device_lanes.items():
        tile_x, tile_y = TILES[lanes]
        image = sphere.render(600, 5, precision=precision, device=device)
        assert image.metadata["lanes"] == str(lanes), precision
        (columns, rows), (group, one) = launch = launches.pop()
        assert (rows, one) == (-(-5 // tile_y), 1), (precision, launch)
        assert columns == -(-600 // (tile_x * group)) * group, (precision, launch)


def test_an_image_repr_is_one_short_line(sphere):
    img = sphere.render(32, 24, precision="double")
    text = repr(img)
    assert text.startswith("<algcl.Image 32x24: ") and text.endswith(">"), text  # algcl.parse: no file
    assert repr(algcl.load("sphere").render(8, 8)).startswith("<algcl.Image 8x8 from sphere: ")
    assert f"{img.hits.mean():.1%} of pixels hit" in text
    assert f"{img.metadata['solver']} solver, double" in text and img.metadata["device"] in text
    assert "\n" not in text and "array" not in text and len(text) < 200
    assert str(img) == text
    assert img._repr_png_().startswith(b"\x89PNG")  # notebooks still show the picture
    bare = algcl.Image(np.zeros((2, 3, 4)), np.full((2, 3), np.inf), np.zeros((2, 3, 3)), {"frames": 1})
    assert repr(bare) == "<algcl.Image 3x2 (a contact sheet of 1 frames): 0.0% of pixels hit>"


@pytest.mark.parametrize("precision", ["double", "float", "mixed"])
def test_rays_that_are_not_finite_are_refused(sphere, precision):
    o = np.tile([0.0, 0.0, -5.0], (6, 1))
    d = np.tile([0.0, 0.0, 1.0], (6, 1))
    assert np.isfinite(sphere.intersect(o, d, precision=precision)).all()
    bad = o.copy()
    bad[4, 1], bad[5, 0] = np.nan, np.inf
    with pytest.raises(AlgclError, match=r"^origins\[4\] = \[0, nan, -5\] is not finite \(row 4 of 6, "):
        sphere.intersect(bad, d, precision=precision)
    bad = d.copy()
    bad[2, 0] = -np.inf
    with pytest.raises(AlgclError, match=r"^directions\[2\] = \[-inf, 0, 1\] is not finite"):
        sphere.intersect(o, bad, precision=precision)


def test_points_and_coefficient_rays_that_are_not_finite_are_refused(sphere):
    with pytest.raises(AlgclError, match=r"^points\[1\] = \[1, nan, 0\] is not finite"):
        sphere.gradient([[0, 0, 1], [1, np.nan, 0]])
    with pytest.raises(AlgclError, match=r"^origins\[0\] = \[inf, 0, 0\] is not finite"):
        sphere.coefficients([[np.inf, 0, 0]], [[0, 0, 1]])


def test_rays_too_large_for_float_are_refused_in_float(sphere):
    o, d = [[0, 0, -5], [0, 1e39, -5]], [[0, 0, 1], [0, 0, 1]]
    assert sphere.intersect(o, d, precision="double")[1] == np.inf  # a finite ray that misses
    with pytest.raises(AlgclError, match=r"^origins\[1\] = \[0, 1e\+39, -5\] is too large for float"):
        sphere.intersect(o, d, precision="float")
    with pytest.raises(AlgclError, match=r"^origins\[1\] = \[0, 1e\+39, -5\] is too large for float"):
        sphere.coefficients(o, d, precision="float")
    with pytest.raises(AlgclError, match=r"^points\[0\] = \[1e\+39, 0, 0\] is too large for float"):
        sphere.gradient([[1e39, 0, 0]], precision="float")
