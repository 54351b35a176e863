"""8-bit sRGB: `algcl.write.srgb_bytes` (thresholds and a bucket table) gives the bytes of the sRGB
formula (`srgb_formula`, float64) on every input, checked at and around each of its 255 thresholds,
on random values and on the special values."""

from __future__ import annotations

import numpy as np
import pytest

from algcl.srgb import SRGB_BUCKETS, srgb_bytes, srgb_formula, srgb_thresholds


def _neighbours(values: np.ndarray, dtype, count: int) -> np.ndarray:
    """*values* in *dtype* with the *count* floats of that type on each side of each."""
    x = np.asarray(values, dtype)
    out, up, down = [x], x.copy(), x.copy()
    for _ in range(count):
        up, down = np.nextafter(up, dtype(np.inf)), np.nextafter(down, dtype(-np.inf))
        out += [up, down]
    return np.concatenate(out)


def test_the_thresholds_are_where_the_formula_steps():
    t = srgb_thresholds()
    assert t.shape == (255,) and np.all(np.diff(t) > 1 / SRGB_BUCKETS)
    assert srgb_formula(t).tolist() == list(range(1, 256))
    assert srgb_formula(np.nextafter(t, 0)).tolist() == list(range(255))


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_around_every_threshold_the_bytes_are_the_formulas(dtype):
    t = srgb_thresholds()
    # The thresholds, the bucket edges and 1, each with its 300 neighbours of the type either side.
    edges = np.arange(SRGB_BUCKETS + 1) / SRGB_BUCKETS
    x = _neighbours(np.concatenate([t, edges, [0.0, 0.0031308, 1.0]]), dtype, 300)
    assert srgb_bytes(x).dtype == np.uint8
    np.testing.assert_array_equal(srgb_bytes(x), srgb_formula(x))


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_random_values_and_shapes(dtype):
    rng = np.random.default_rng(19)
    x = np.concatenate([rng.uniform(-0.1, 1.1, 200_000), 10.0 ** rng.uniform(-40, 0, 50_000)]).astype(dtype)
    np.testing.assert_array_equal(srgb_bytes(x), srgb_formula(x))
    image = x[: 3 * 64 * 64].reshape(64, 64, 3)
    assert srgb_bytes(image).shape == (64, 64, 3)
    np.testing.assert_array_equal(srgb_bytes(image), srgb_formula(image))
    strided = np.stack([image, image], axis=2)[..., 0, :]  # not contiguous
    np.testing.assert_array_equal(srgb_bytes(strided), srgb_formula(strided))


def test_special_values():
    x = np.array([-np.inf, -1.0, -0.0, 0.0, 5e-324, 1.0, 1.5, np.inf])
    assert srgb_bytes(x).tolist() == srgb_formula(x).tolist() == [0, 0, 0, 0, 0, 255, 255, 255]
    assert srgb_bytes(np.array([np.nan])).tolist() == [0]


def test_the_formula_is_the_float64_srgb_encoding():
    x = np.array([0.001, 0.0031308, 0.01, 0.2, 0.5, 0.9])
    encoded = np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1 / 2.4) - 0.055)
    assert srgb_formula(x).tolist() == np.round(encoded * 255).astype(int).tolist()
    single = x.astype(np.float32)
    assert srgb_formula(single).tolist() == srgb_formula(single.astype(np.float64)).tolist()


def test_any_shape_and_type():
    assert srgb_bytes(np.float64(0.5)).shape == () and int(srgb_bytes(np.float64(0.5))) == 188
    assert srgb_bytes(np.zeros((0, 3))).shape == (0, 3)
    assert srgb_bytes([0, 1]).tolist() == [0, 255]
    x = np.linspace(0, 1, 3001).astype(np.float16)
    np.testing.assert_array_equal(srgb_bytes(x), srgb_formula(x))


@pytest.mark.parametrize("alpha", ["opaque", "straight"])
def test_a_png_holds_the_formulas_bytes(tmp_path, alpha):
    import OpenImageIO as oiio

    from algcl.image import Image
    from algcl.write import colour_and_alpha

    rng = np.random.default_rng(5)
    rgba = rng.uniform(-0.05, 1.05, (40, 50, 4)).astype(np.float32)
    rgba[..., 3] = np.clip(rgba[..., 3], 0, 1)
    image = Image(rgba, np.ones((40, 50), np.float32), np.zeros((40, 50, 3), np.float32))
    path = str(tmp_path / "random.png")
    image.save(path, alpha)
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)  # the stored values, not multiplied by alpha on reading
    found = oiio.ImageInput.open(path, config)
    pixels = found.read_image(format=oiio.UINT8)
    found.close()
    rgb, _ = colour_and_alpha(image, alpha)
    np.testing.assert_array_equal(pixels[..., :3], srgb_formula(rgb))


@pytest.mark.slow
@pytest.mark.exhaustive
def test_every_float32_from_0_to_1():
    """The bytes of every float32 in [0, 1], about 10^9 of them (a minute of CPU)."""
    end = int(np.array(1.0, np.float32).view(np.uint32)) + 1
    step = 1 << 23
    for first in range(0, end, step):
        x = np.arange(first, min(first + step, end), dtype=np.uint32).view(np.float32)
        mismatched = np.flatnonzero(srgb_bytes(x) != srgb_formula(x))
        assert mismatched.size == 0, f"{x[mismatched[:5]].tolist()}: bytes differ from the formula's"


@pytest.fixture(scope="module")
def rendered(device):
    """A small render in each precision on the device: its image carries the device's encoder."""
    from algcl import load

    return {p: load("sphere").render(8, 8, device=device, precision=p) for p in ("float", "double")}


@pytest.mark.parametrize("precision", ["float", "double"])
def test_the_devices_bytes_are_the_formulas(rendered, precision):
    """kernels/encode.cl, in a float and a double program, on the float32 values at and around every
    threshold and bucket edge, random values, and the special ones (NaN, infinities, -0, subnormals)."""
    image = rendered[precision]
    assert image.encoder is not None
    t = srgb_thresholds()
    edges = np.arange(SRGB_BUCKETS + 1) / SRGB_BUCKETS
    rng = np.random.default_rng(23)
    x = np.concatenate([_neighbours(np.concatenate([t, edges, [0.0, 0.0031308, 1.0]]), np.float32, 40),
                        rng.uniform(-0.1, 1.1, 30_000).astype(np.float32),
                        np.array([np.nan, -np.inf, np.inf, -0.0, 1e-45, -1e-45, 3.0, -2.0], np.float32)])
    x = np.resize(x, -(-len(x) // 3) * 3).reshape(1, -1, 3)
    rgba = np.concatenate([x, np.ones_like(x[..., :1])], axis=2)
    encoded = image.encoder(rgba)
    assert encoded.dtype == np.uint8 and encoded.shape == x.shape
    np.testing.assert_array_equal(encoded, srgb_formula(np.where(np.isnan(x), 0, x)))  # NaN is 0
    np.testing.assert_array_equal(encoded, srgb_bytes(x))
    np.testing.assert_array_equal(image.srgb(), srgb_bytes(image.rgba[..., :3]))
    assert image.encoder(np.zeros((0, 4, 4), np.float32)).shape == (0, 4, 3)


def test_an_image_pickles_without_its_encoder(rendered):
    import pickle

    copy = pickle.loads(pickle.dumps(rendered["double"]))
    assert copy.encoder is None
    np.testing.assert_array_equal(copy.srgb(), rendered["double"].srgb())


def test_a_rendered_png_holds_the_formulas_bytes(rendered, tmp_path):
    """A render's PNG, encoded by its device: the formula's bytes of its RGB."""
    import OpenImageIO as oiio

    image = rendered["double"]
    path = str(tmp_path / "sphere.png")
    image.save(path)
    found = oiio.ImageInput.open(path)
    pixels = found.read_image(format=oiio.UINT8)
    found.close()
    np.testing.assert_array_equal(pixels, srgb_formula(image.rgba[..., :3]))
