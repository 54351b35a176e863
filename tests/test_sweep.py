"""Sweeps: one program for all frames, contact sheets, animations, the command, the notebook
explorer, the example notebooks and the same sweep on a Dask cluster."""

import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import algcl
from algcl.program import built_programs
from algcl.sweep import contact_sheet, sweep_values, write_animation
from algcl.write import colour_and_alpha

ALGCL = [sys.executable, "-m", "algcl.cli"]
SIZE = 48  # small frames: the tests are about the plumbing; docs/images/kummer-sweep.png is 256x256


@pytest.fixture(scope="module")
def kummer():
    return algcl.load("kummer-family")


def test_a_sweep_of_24_frames_builds_one_program(kummer, monkeypatch):
    before = built_programs()
    frames = kummer.sweep("mu", sweep_values(0.9, 1.6, 24), SIZE, SIZE)
    assert built_programs() - before <= 1  # none when an earlier test built the same program
    assert [f.metadata["sweep"] for f in frames[:2]] == ["mu=0.9", "mu=0.9304"]
    # The frames differ (the parameter reached the kernel) and each says what it was.
    assert not np.array_equal(frames[0].rgba, frames[-1].rgba)
    assert frames[-1].metadata["parameters"] == "mu=1.6"


@pytest.mark.slow
def test_a_sweep_keeps_the_other_settings(kummer):
    a, = kummer.sweep("mu", [1.2], SIZE, SIZE, eye=(0, -9, 3), precision="float")
    b = kummer.render(SIZE, SIZE, params={"mu": 1.2}, eye=(0, -9, 3), precision="float")
    assert np.array_equal(a.rgba, b.rgba) and a.metadata["precision"] == "float"


@pytest.mark.parametrize("name, values, words", [
    ("nu", [1.0], "not a parameter of this surface (its parameters: mu)"),
    ("mu", [], "no values"),
    ("mu", [1.0, float("nan")], "must be finite"),
    ("mu", ["x"], "must be a number"),
    ("mu", 1.0, "must be a list of numbers"),
])
def test_bad_sweeps_fail_before_rendering(kummer, name, values, words):
    with pytest.raises(algcl.AlgclError, match=words.replace("(", r"\(").replace(")", r"\)")):
        kummer.sweep(name, values, SIZE, SIZE)


def test_a_sweep_refuses_params_that_set_the_swept_parameter(kummer):
    with pytest.raises(algcl.AlgclError, match="params also sets 'mu', the parameter being swept"):
        kummer.sweep("mu", [1.0, 1.2], SIZE, SIZE, params={"mu": 1.5})


@pytest.mark.parametrize("columns", [0, -2, 1.5, True])
def test_contact_sheet_refuses_columns_below_one(columns):
    frame = algcl.Image(np.zeros((4, 4, 4), np.float32), np.zeros((4, 4), np.float32),
                        np.zeros((4, 4, 3), np.float32))
    with pytest.raises(algcl.AlgclError, match="columns must be a whole number from 1"):
        contact_sheet([frame] * 3, columns=columns)


def test_out_of_range_values_warn_once(kummer):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        kummer.sweep("mu", [1.75, 1.78, 1.2], 8, 8)
    assert [str(w.message) for w in caught] == [
        "2 of the 3 values of 'mu' are outside its declared range [0.8, 1.7]; rendering anyway"]


def test_contact_sheet_lays_out_every_channel(kummer, tmp_path):
    frames = kummer.sweep("mu", [1.0, 1.3, 1.6], SIZE, SIZE)
    sheet = contact_sheet(frames, columns=2)
    cell = SIZE + algcl.sweep.LABEL_HEIGHT
    assert (sheet.height, sheet.width) == (2 * cell, 2 * SIZE)
    assert np.array_equal(sheet.rgba[cell:cell + SIZE, :SIZE], frames[2].rgba)
    assert np.array_equal(sheet.depth[:SIZE, SIZE:], frames[1].depth)
    assert not sheet.hits[cell:, SIZE:].any()  # the empty cell
    assert sheet.metadata["frames"] == "mu=1, mu=1.3, mu=1.6"
    # The label strip has text in it (brighter than the background), where a font is found.
    strip = sheet.rgba[SIZE:cell, :SIZE, :3]
    assert strip.max() > frames[0].rgba[0, 0, :3].max() + 0.3
    sheet.save(str(tmp_path / "sheet.png"))
    with pytest.raises(algcl.AlgclError, match="same size"):
        contact_sheet([frames[0], kummer.render(8, 8)])


def test_animation_gif_and_mp4(kummer, tmp_path):
    iio = pytest.importorskip("imageio.v3")
    frames = kummer.sweep("mu", [1.0, 1.3, 1.6], 32, 32)
    write_animation(frames, str(tmp_path / "a.gif"), fps=5)
    back = iio.imread(tmp_path / "a.gif")
    assert back.shape[:3] == (3, 32, 32)
    with pytest.raises(algcl.AlgclError, match="an animation is .gif or .mp4"):
        write_animation(frames, str(tmp_path / "a.avi"))
    assert sorted(os.listdir(tmp_path)) == ["a.gif"]  # nothing half-written
    pytest.importorskip("imageio_ffmpeg")
    write_animation(frames, str(tmp_path / "a.mp4"), fps=5)
    assert (tmp_path / "a.mp4").stat().st_size > 0


def run(args, cwd):
    return subprocess.run(ALGCL + args, cwd=cwd, capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_sweep_command_writes_frames_and_a_sheet(tmp_path):
    (tmp_path / "frames").mkdir()
    r = run(["sweep", "kummer-family", "--param", "mu=0.9:1.6:4", "-o", "frames/mu_{i:03d}_{value:.2f}.exr",
             "--sheet", "sheet.png", "--size", f"{SIZE}x{SIZE}"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(tmp_path / "frames")) == [
        "mu_000_0.90.exr", "mu_001_1.13.exr", "mu_002_1.37.exr", "mu_003_1.60.exr"]
    import OpenImageIO as oiio

    frame = oiio.ImageInput.open(str(tmp_path / "frames" / "mu_003_1.60.exr"))
    assert frame.spec().getattribute("algcl:sweep") == "mu=1.6" and "Z" in frame.spec().channelnames
    sheet = oiio.ImageInput.open(str(tmp_path / "sheet.png")).spec()
    assert (sheet.width, sheet.height) == (2 * SIZE, 2 * (SIZE + algcl.sweep.LABEL_HEIGHT))
    assert "4 frames" in r.stderr and "ms a frame" in r.stderr
    # The summary names the files written, not the pattern.
    assert r.stderr.startswith("frames/mu_000_0.90.exr ... frames/mu_003_1.60.exr (4 files), sheet.png: ")
    assert "{i" not in r.stderr


@pytest.mark.parametrize("args, code, words", [
    (["-o", "mu_{i}.png", "--sheet", "nope/sheet.png"], 1, "the folder nope does not exist"),
    (["-o", "mu.png"], 1, "several frames the same file; put {i} in it"),
    (["-o", "mu_{j}.png"], 1, "not a usable output pattern (KeyError: 'j')"),
    (["-o", "mu_{i}.unknownformat"], 1, "cannot write"),
    (["--sheet", "no/sheet.png"], 1, "does not exist"),
    (["--animation", "a.avi"], 1, "an animation is .gif or .mp4"),
    ([], 1, "nothing to write"),
    (["--sheet", "s.png", "--param", "mu=1"], 1, "exactly one parameter to sweep"),
    (["--sheet", "s.png", "--param", "nu=1:2:3"], 1, "cannot sweep 'nu'"),
    (["--sheet", "s.png", "--param", "mu=1:2:0"], 2, "NAME=START:STOP:COUNT"),
    (["--sheet", "s.png", "--param", "mu=1:2:3", "--param", "mu=1"], 1,
     "parameter 'mu' is given twice (--param mu=1:2:3 and --param mu=1)"),
    (["--sheet", "s.png", "--param", "mu=1", "--param", "mu=1:2:3"], 1, "parameter 'mu' is given twice"),
    (["--sheet", "s.png", "--columns", "0"], 2, "columns must be a whole number from 1, not '0'"),
    (["--sheet", "s.png", "--columns", "-3"], 2, "columns must be a whole number from 1, not '-3'"),
    (["--sheet", "s.png", "--columns", "two"], 2, "columns must be a whole number from 1, not 'two'"),
])
def test_sweep_command_mistakes_fail_before_rendering(tmp_path, monkeypatch, capsys, args, code, words):
    from algcl.cli import main

    swept = [] if any(a.startswith("mu=") or a.startswith("nu=") for a in args) else ["--param", "mu=1:1.5:3"]
    monkeypatch.chdir(tmp_path)
    with warnings.catch_warnings():  # main() sets how warnings show; keep that to this test
        try:
            status = main(["sweep", "kummer-family", *swept, *args])
        except SystemExit as exc:  # argparse's own errors
            status = exc.code
    err = capsys.readouterr().err
    assert status == code, err
    assert words in err and "Traceback" not in err
    assert os.listdir(tmp_path) == []


@pytest.mark.slow
def test_the_core_imports_none_of_the_extras(tmp_path):
    code = ("import sys, algcl, algcl.sweep, algcl.notebook; from algcl.cli import main; "
            "assert main(['sweep', 'kummer-family', '--param', 'mu=1:1.5:2', '--size', '8x8', "
            "'--sheet', 's.png', '--quiet']) == 0; "
            "print(sorted(m for m in ('ipywidgets', 'dask', 'distributed', 'imageio') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


def test_explorer_rerenders_on_each_control(kummer):
    pytest.importorskip("ipywidgets")
    from algcl.notebook import explore

    ex = explore(kummer, SIZE, SIZE)
    assert list(ex.controls) == ["mu", "azimuth", "elevation", "solver", "precision"]
    mu = ex.controls["mu"]
    assert (mu.min, mu.max, mu.value) == (0.8, 1.7, 1.3) and not mu.continuous_update
    first = ex.image
    # The untouched orbit is the file's own view.
    assert np.array_equal(first.rgba, kummer.render(SIZE, SIZE).rgba)
    for name, value in [("mu", 1.6), ("azimuth", 0.0), ("elevation", 40.0), ("precision", "float")]:
        before = ex.picture.value
        ex.controls[name].value = value
        assert ex.picture.value != before, name
        assert ex.seconds < 1.0 or name == "precision"  # a new precision builds a new program
    assert ex.image.metadata["parameters"] == "mu=1.6" and ex.image.metadata["precision"] == "float"
    ex.controls["mu"].value = 1.5
    assert ex.seconds < 1.0, "a preview re-render takes well under a second"
    # Keeping the distance: the orbit moves the eye on a sphere around the look point.
    eye = np.asarray(ex.settings()["eye"])
    assert np.linalg.norm(eye) == pytest.approx(np.linalg.norm((0, -7.3, 1.8)))


def _worker_report():
    """On a worker that rendered: its thread settings, and the CPU time over the wall time of frames
    of its scene on the default device (near 1 where the device runs one thread, near the cores where
    it runs one a core, whatever it reports as its compute units)."""
    import time

    import algcl.device
    import algcl.sweep

    if not algcl.sweep._worker_scenes:
        return None  # it rendered nothing (asking the platforms now would load them with every thread)
    scene = next(iter(algcl.sweep._worker_scenes.values()))
    scene.render(64, 64)
    wall, cpu = time.perf_counter(), time.process_time()
    for _ in range(4):
        scene.render(384, 384)
    ratio = (time.process_time() - cpu) / (time.perf_counter() - wall)
    return tuple(os.environ[v] for v in algcl.device.THREAD_VARIABLES), ratio


@pytest.mark.slow
def test_a_sweep_on_a_dask_cluster_gives_the_local_frames(kummer, tmp_path, monkeypatch, capsys):
    distributed = pytest.importorskip("distributed")
    from algcl.cli import main

    values = sweep_values(0.9, 1.6, 6)
    local = kummer.sweep("mu", values, SIZE, SIZE)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        remote = kummer.sweep("mu", values, SIZE, SIZE, client=client)
        reports = [r for r in client.run(_worker_report).values() if r is not None]
        # The command line's --scheduler path, to EXR files.
        monkeypatch.chdir(tmp_path)
        with warnings.catch_warnings():
            status = main(["sweep", "kummer-family", "--param", "mu=0.9:1.6:6", "--size", f"{SIZE}x{SIZE}",
                           "-o", "mu_{i}.exr", "--scheduler", cluster.scheduler_address])
        assert status == 0, capsys.readouterr().err
    for a, b in zip(local, remote, strict=True):
        assert a.metadata["sweep"] == b.metadata["sweep"]
        assert np.array_equal(a.rgba, b.rgba) and np.array_equal(a.normal, b.normal)
        assert np.array_equal(a.depth, b.depth)
    # Each worker that rendered gave the CPU device its one thread.
    assert reports and all(names == ("1",) * 4 and ratio < 1.4 for names, ratio in reports), reports
    import OpenImageIO as oiio

    for i, a in enumerate(local):
        pixels = oiio.ImageBuf(str(tmp_path / f"mu_{i}.exr")).get_pixels(oiio.FLOAT)
        rgb, alpha = colour_and_alpha(a, "premultiplied")  # EXR's convention
        assert np.array_equal(pixels[..., :3], rgb.astype(np.float32))
        assert np.array_equal(pixels[..., 3], alpha.astype(np.float32))
        assert np.array_equal(pixels[..., 4], a.depth)


EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.ipynb"))


@pytest.mark.slow
@pytest.mark.parametrize("notebook", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_notebook_runs(notebook, tmp_path, monkeypatch):
    nbclient = pytest.importorskip("nbclient")
    import nbformat

    monkeypatch.setenv("ALGCL_EXAMPLE_SIZE", str(SIZE))  # the kernel inherits it: small frames
    book = nbformat.read(notebook, as_version=4)
    nbclient.NotebookClient(book, timeout=120, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    outputs = [o for cell in book.cells for o in cell.get("outputs", [])]
    assert not [o for o in outputs if o.output_type == "error"]
    assert any({"image/png", "text/markdown"} & set(o.get("data", {})) for o in outputs)  # it showed results


def test_there_are_the_three_examples():
    assert [p.stem for p in EXAMPLES] == ["cusp-catastrophe", "kummer-sweep", "solver-shootout"]
