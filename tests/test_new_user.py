"""What a new user meets first: the examples in `algcl --help` and the README run as written, and
the mistakes and silent losses they could trip over are reported."""

from __future__ import annotations

import ast
import re
import shlex
from pathlib import Path

import pytest

import algcl
from algcl.cli import EXAMPLES, main
from algcl.errors import EqError

ROOT = Path(__file__).resolve().parent.parent
SMALL = "24x24"  # a size every example renders in well under a second


def _render_commands() -> list[str]:
    """Every `algcl render` and `algcl sweep` command line of `algcl --help`'s examples and of the
    README's ```sh blocks, comments dropped and `&&` chains split."""
    lines = [line for line in EXAMPLES.splitlines() if line.startswith("  algcl ")]
    readme = (ROOT / "README.md").read_text()
    for block in re.findall(r"```sh\n(.*?)```", readme, re.S):
        lines += block.splitlines()
    commands = []
    for line in lines:
        for part in line.split("#")[0].split("&&"):
            part = part.strip()
            if part.startswith(("algcl render ", "algcl sweep ")):
                commands.append(part)
    return list(dict.fromkeys(commands))


def _small(argv: list[str]) -> list[str]:
    """The command at a small size: its --size replaced, or one added."""
    if "--size" in argv:
        argv = list(argv)
        argv[argv.index("--size") + 1] = SMALL
        return argv
    return [*argv, "--size", SMALL]


def test_examples_are_found():
    commands = _render_commands()
    assert any(c.startswith("algcl sweep") for c in commands)
    assert sum(c.startswith("algcl render") for c in commands) >= 5


@pytest.mark.slow  # about 15 s in all on two cores, mostly building each surface's program
@pytest.mark.parametrize("command", _render_commands())
def test_example_runs_as_written(command, tmp_path, monkeypatch, capsys):
    """Run in an empty folder holding only the shipped surfaces, as a user's checkout would."""
    (tmp_path / "surfaces").symlink_to(ROOT / "surfaces")
    monkeypatch.chdir(tmp_path)
    argv = _small(shlex.split(command)[1:])
    assert main(argv) == 0, capsys.readouterr().err
    err = capsys.readouterr().err
    assert "error" not in err
    outputs = [argv[i + 1] for i, a in enumerate(argv) if a in ("-o", "--sheet", "--animation")]
    for out in outputs:
        if "{" in out:  # a frame pattern: its first frame
            out = out.format(i=0, value=0)
        assert (tmp_path / out).is_file(), (command, out)


@pytest.mark.slow
def test_readme_curve_example_draws_a_curve():
    """The README's effects line, as written, shows its curve (a plane that meets Kummer's surface
    only at nodes would draw nothing)."""
    import numpy as np

    import algcl

    readme = (ROOT / "README.md").read_text()
    curves = ast.literal_eval(re.search(r"curves=(\[[^\]]*\])", readme).group(1))
    scene = algcl.load("kummer")
    settings = {"opacity": (0.5, 0.8), "shadows": True, "aa": 3}
    plain, drawn = scene.render(64, 64, **settings), scene.render(64, 64, curves=curves, **settings)
    changed = np.abs(drawn.rgba[..., :3] - plain.rgba[..., :3]).max(axis=2) > 0.05
    assert changed.sum() >= 20


# --- .eq mistakes: each one line naming file:line:col ------------------------------------------
SPHERE = "x^2 + y^2 + z^2 = 1"
LIGHTS = "".join(f"light dir = 1, 0, {i}\n" for i in range(9))
CUTS = "".join(f"cut plane = 0, 0, 1, {i / 10}\n" for i in range(9))
CURVES = "".join(f"curve plane = 0, 0, 1, {i / 10}\n" for i in range(9))
PAPER = "view R = 0, -5, 0\nview U = 1, 0, 0\nview V = 1, 0, 1\nview E = 0, -10, 0\n"


@pytest.mark.parametrize("text, place, message", [
    ("view layers = 17\n", "1:6", "'layers' must be a whole number from 2 to 16, not 17"),
    ("view bounces = 9\n", "1:6", "'bounces' must be a whole number from 1 to 8, not 9"),
    ("view clip = 2\nview fov = 20\nview clip = 3\n", "3:6",
     "the view setting 'clip' is given twice (first at s.eq:1:6); give it once"),
    ("param mu = 5 in [0, 1]\n", "1:7", "the default of 'mu', 5, is outside its range [0, 1]"),
    (LIGHTS, "9:7", "a scene has at most 8 lights; this is number 9"),
    (CUTS, "9:5", "a scene has at most 8 cut planes; this is number 9"),
    (CURVES, "9:7", "a scene has at most 8 curve planes; this is number 9"),
    (PAPER, "3:6", "the camera's U and V must be orthogonal (U.V = 1)"),
])
def test_eq_mistakes_name_their_place(text, place, message):
    import algcl

    with pytest.raises(algcl.EqError) as info:
        algcl.parse(text + SPHERE, "s.eq")
    assert str(info.value).splitlines()[0] == f"s.eq:{place}: {message}"


def test_counts_in_range_pass_whether_or_not_their_effect_is_on():
    import algcl

    algcl.parse("view layers = 16\nview bounces = 8\n" + SPHERE)


@pytest.mark.parametrize("overrides, message", [
    ({"eye": (1, 2, float("nan"))}, "the camera's eye must be finite, not (1, 2, nan)"),
    ({"look": (0, float("inf"), 0)}, "the camera's look must be finite, not (0, inf, 0)"),
    ({"cuts": [(0, 0, 1, 0)] * 9}, "a scene has at most 8 cut planes, not 9"),
    ({"layers": 17}, "'layers' must be a whole number from 2 to 16, not 17"),
])
def test_render_mistakes_are_plain(overrides, message):
    import algcl

    with pytest.raises(algcl.AlgclError) as info:
        algcl.load("sphere").render(8, 8, **overrides)
    assert str(info.value) == message


# --- framing: a default camera shows the whole clip box ----------------------------------------
@pytest.mark.parametrize("view", [
    "view box = 1.5, 1.5, 1.2\nview clip = 2.1\n",
    "view clip = 2.1\n",  # the box defaults to the clip radius in each coordinate
    "view box = 1.5, 1.5, 1.2\nview clip = 2.1\nview projection = parallel\n",
])
def test_default_camera_frames_the_clip_box(view):
    """The planes z = +-1 fill the box across: no hit on the image's border means the box's
    cross-sections are all in the picture."""
    import algcl

    hits = algcl.parse("view clip_shape = box\n" + view + "z^2 = 1 + 0 x").render(64, 64, mode="mask").hits
    assert hits.mean() > 0.1
    assert not (hits[0].any() or hits[-1].any() or hits[:, 0].any() or hits[:, -1].any())


# --- float above the degree it is trusted at warns, once -----------------------------------------
@pytest.mark.slow
def test_float_warns_above_the_trusted_degree():
    import warnings

    import algcl
    from algcl.scene import FLOAT_TRUSTED_DEGREE

    octic = algcl.parse("x^8 + y^8 + z^8 = 1")
    assert octic.surface.max_part_degree > FLOAT_TRUSTED_DEGREE
    with pytest.warns(UserWarning, match="float precision loses hits on a surface of degree 8"):
        octic.render(8, 8, precision="float")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        octic.render(8, 8, precision="float")  # once a scene, not once a frame
        octic.render(8, 8, precision="double")
        algcl.parse("x^6 + y^6 + z^6 = 1").render(8, 8, precision="float")


def test_the_cli_says_it_in_one_line(tmp_path, capsys):
    (tmp_path / "octic.eq").write_text("x^8 + y^8 + z^8 = 1\n")
    argv = ["render", str(tmp_path / "octic.eq"), "-o", str(tmp_path / "o.png"), "--size", "8x8"]
    assert main([*argv, "--precision", "float"]) == 0
    warned = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert len(warned) == 1 and warned[0].startswith("algcl: warning: float precision loses hits")
    assert main(argv) == 0
    assert "warning" not in capsys.readouterr().err


# --- alpha: premultiplied EXR, straight or opaque PNG ----------------------------------------------
def _read(path, unassociated: bool = False):
    import OpenImageIO as oiio

    config = oiio.ImageSpec()
    if unassociated:
        config.attribute("oiio:UnassociatedAlpha", 1)
    file = oiio.ImageInput.open(str(path), config)
    pixels = file.read_image(oiio.FLOAT if str(path).endswith(".exr") else oiio.UINT8)
    spec = file.spec()
    file.close()
    return pixels, spec


def _linear(srgb):
    import numpy as np

    c = srgb / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


@pytest.fixture(scope="module")
def antialiased():
    import algcl

    image = algcl.load("kummer").render(48, 48, aa=3)
    edge = (image.rgba[..., 3] > 0) & (image.rgba[..., 3] < 1)
    assert edge.sum() > 50 and max(image.background) > 0  # edges that mix in a background
    return image


def test_premultiplied_exr_over_the_background_is_the_opaque_png(antialiased, tmp_path):
    import numpy as np

    from algcl.srgb import srgb_bytes

    antialiased.save(str(tmp_path / "k.exr"))  # premultiplied: EXR's default
    antialiased.save(str(tmp_path / "k.png"))  # opaque: PNG's default
    exr, spec = _read(tmp_path / "k.exr")
    png, png_spec = _read(tmp_path / "k.png")
    assert spec.get_string_attribute("algcl:alpha") == "premultiplied" and png_spec.nchannels == 3
    colour, a = exr[..., :3], exr[..., 3:4]
    assert (colour[a[..., 0] == 0] == 0).all()  # a miss holds no colour
    over = colour + (1 - a) * np.asarray(antialiased.background)
    assert np.abs(srgb_bytes(over).astype(int) - png.astype(int)).max() <= 1


def test_straight_png_and_opaque_exr(antialiased, tmp_path):
    import numpy as np

    from algcl.cli import alpha_for

    path = tmp_path / "s.png"
    antialiased.save(str(path), alpha_for(str(path), "channel"))  # a bare --alpha: PNG's straight
    png, spec = _read(path, unassociated=True)
    assert spec.nchannels == 4
    a = png[..., 3:4] / 255
    over = _linear(png[..., :3].astype(float)) * a + (1 - a) * np.asarray(antialiased.background)
    # Within 8-bit colour and alpha, where nothing was clipped to 1 (highlights pass it)
    unclipped = (png[..., :3] < 255).all(axis=2)
    assert unclipped.mean() > 0.9
    assert np.abs(over - antialiased.rgba[..., :3])[unclipped].max() < 0.01
    antialiased.save(str(tmp_path / "o.exr"), "opaque")
    exr, _ = _read(tmp_path / "o.exr")
    assert (exr[..., 3] == 1).all()
    np.testing.assert_allclose(exr[..., :3], antialiased.rgba[..., :3], atol=1e-6)


def test_alpha_mistakes(tmp_path, capsys):
    import algcl

    image = algcl.load("sphere").render(4, 4)
    with pytest.raises(algcl.AlgclError, match="stores straight alpha, not premultiplied"):
        image.save(str(tmp_path / "p.png"), "premultiplied")
    with pytest.raises(algcl.AlgclError, match="unknown alpha 'pre'"):
        image.save(str(tmp_path / "p.exr"), "pre")
    argv = ["render", "sphere", "-o", str(tmp_path / "s.png"), "--size", "8x8"]
    assert main([*argv, "--alpha"]) == 0
    assert _read(tmp_path / "s.png")[1].nchannels == 4
    with pytest.raises(SystemExit):
        main([*argv, "--alpha", "pre"])
    assert "--alpha is one of premultiplied, straight, opaque" in capsys.readouterr().err


def test_scene_repr_says_what_it_is(tmp_path):
    import algcl

    path = tmp_path / "s.eq"
    path.write_text("vars x y z w\nparam r = 1 in [0.5, 2]\nparam s = 3\nx^2 + y^2 + z^2 + w^2 = r^2\n")
    assert repr(algcl.load(path)) == (f"<algcl.Scene {path}: degree 2 in x, y, z, w; "
                                      "parameters: r=1 in [0.5, 2], s=3>")


# --- algcl bench's report ---------------------------------------------------------------------
def _bench_result(median_s: float) -> dict:
    row = {"surface": "sphere", "degree": 2, "solver": "closed", "precision": "double", "threads": None,
           "median_s": median_s, "mrays_s": 1.0, "mrays_s_min": 1.0, "mrays_s_max": 1.0, "build_cold_s": 0.1,
           "build_warm_s": 0.1, "first_frame_s": 0.1, "coefficient_ops": 10, "solver_ops": 10,
           "solved_share": 0.5}
    facts = {"device": "cpu", "platform": "Portable Computing Language",
             "platform_version": "OpenCL 3.0 PoCL 3.0", "opencl": "OpenCL 3.0 PoCL HSTR", "driver": "3.0",
             "compute_units": 2, "pocl_env": {}}
    return {"date": "2026-12-21", "facts": facts, "peak_gflops": {"double": 10.0}, "rows": [row]}


def test_bench_report_says_opencl_once_and_notes_short_frames():
    from algcl.bench import report

    short, long = report(_bench_result(0.0004)), report(_bench_result(0.05))
    assert "OpenCL OpenCL" not in short and "; OpenCL 3.0 PoCL HSTR;" in short
    assert "1 of 1 cases take under 5 ms a frame (the shortest 0.40 ms): a frame too short to time" in short
    assert "too short" not in long


def test_progress_shows_only_for_renders_of_several_bands(capsys):
    import algcl
    from algcl.program import TILES
    from algcl.render import band_rows

    sphere = algcl.load("sphere")
    image = sphere.render(32, 32, progress=True)
    assert capsys.readouterr().err == ""  # one band: no bar, not even a 0% one left behind
    lanes = int(image.metadata["lanes"])
    height = band_rows(64, TILES[lanes][1], 16 * 16) * 2
    sphere.render(64, height, progress=True, aa=16)
    assert "rendering" in capsys.readouterr().err


def test_render_summary_separates_the_frame_from_the_build(tmp_path, capsys):
    assert main(["render", "sphere", "-o", str(tmp_path / "s.png"), "--size", "16x16"]) == 0
    summary = capsys.readouterr().err.strip().splitlines()[-1]
    pattern = r"\d\.\d{3} s the frame \(a first one\), \d+\.\d{2} s in all with the build, on "
    assert re.search(pattern, summary)


def test_an_odd_sized_mp4_is_padded_and_says_so(tmp_path, capsys):
    pytest.importorskip("imageio_ffmpeg")
    iio = pytest.importorskip("imageio.v3")
    out = tmp_path / "mu.mp4"
    argv = ["sweep", "kummer-family", "--param", "mu=1.0:1.5:2", "--size", "21x15", "--animation", str(out)]
    assert main(argv) == 0
    err = capsys.readouterr().err
    assert "warning" not in err.lower() and "resiz" not in err.lower()
    assert f"{out} (padded to 22x16: H.264 needs even sizes)" in err
    assert iio.imread(out).shape[1:3] == (16, 22)


def test_a_sweep_makes_its_frames_folder_only_when_all_else_passes(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.eq").write_text("x^2 + y^2 + $\n")
    sweep = ["--param", "mu=1.0:1.5:2", "--size", "8x8", "-o", "frames/deeper/mu_{i}.exr"]
    assert main(["sweep", "bad.eq", *sweep]) == 1
    assert main(["sweep", "kummer-family", *sweep, "--sheet", "nope/sheet.png"]) == 1
    assert main(["sweep", "kummer-family", *sweep[:-1], "frames/mu_{i}.xyz"]) == 1
    assert not (tmp_path / "frames").exists()
    assert main(["sweep", "kummer-family", *sweep]) == 0
    assert sorted(p.name for p in (tmp_path / "frames" / "deeper").iterdir()) == ["mu_0.exr", "mu_1.exr"]


@pytest.mark.parametrize("word", ["inf", "infinity", "NaN"])
def test_a_view_value_that_is_not_finite_says_so(word):
    with pytest.raises(EqError, match=rf"<text>:1:13: '{word}' is not a number: a value here must be"):
        algcl.parse(f"view clip = {word}\nx^2 + y^2 + z^2 = 1")


def test_compile_kernel_shows_the_program_the_render_builds(tmp_path, capsys):
    """`algcl compile FILE --kernel` prints the program `algcl render FILE` builds: the file's solver,
    precision and effects, not the defaults."""
    path = tmp_path / "settings.eq"
    path.write_text("x^2 + y^2 + z^2 = 1\nview solver = descartes\nview precision = float\n"
                    "view shadows = on\nview clip_shape = box\nview aa = 2\ncut plane = 0, 0, 1, 0.5\n")
    assert main(["compile", str(path), "--kernel"]) == 0
    text = capsys.readouterr().out
    scene = algcl.load(str(path))
    assert text.startswith(scene.render_program(lanes=None).text)
    for line in ("#define SHADOWS 1", "#define CLIP_BOX 1", "#define CUT_PLANES 1", "#define AA 2"):
        assert line + "\n" in text, line
    assert "descartes solver, float precision" in text.splitlines()[0] and "#define REAL_DOUBLE" not in text
