"""Stage 5: write images through OpenImageIO, atomically (temporary file, then rename).

``.exr`` keeps float RGBA, ``Z`` (depth along the ray) and ``N.X N.Y N.Z``, with the render's
settings as metadata attributes ``algcl:*``. Every other format gets 8-bit sRGB colour. Importing
this module makes it `Image`'s writer (`Image.save`, `Image._repr_png_`).

>>> srgb_bytes(np.array([0.0, 0.5, 1.0])).tolist()
[0, 188, 255]
"""

from __future__ import annotations

import functools
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from .errors import AlgclError
from .image import Image, Writer

FLOAT_FORMATS = (".exr",)
# How the alpha channel is written. A render's RGB is each pixel's samples averaged, the missed ones
# showing the background; A is the coverage (the share of samples that hit).
#   premultiplied: RGB with the background taken out, (1 - A) background less; OpenEXR's convention,
#                  EXR's default: composited over the background it gives the opaque colours again
#   straight:      the premultiplied RGB divided by A (0 where A = 0), as PNG stores alpha
#   opaque:        RGB over the background and no alpha channel (A = 1 in an EXR); 8-bit formats'
#                  default
ALPHAS = ("premultiplied", "straight", "opaque")


def _oiio():
    import OpenImageIO as oiio

    return oiio


def srgb_formula(linear: np.ndarray) -> np.ndarray:
    """Linear values in [0, 1] encoded as 8-bit sRGB by the sRGB formula itself, in float64: the
    definition that `srgb_bytes` computes faster (NaN is left to the platform's cast; float32
    values are converted first, not encoded in float32).

    >>> srgb_formula(np.array([0.0, 0.5, 1.0])).tolist()
    [0, 188, 255]
    """
    c = np.clip(np.asarray(linear, np.float64), 0.0, 1.0)
    encoded = np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)
    return np.round(encoded * 255).astype(np.uint8)


# srgb_bytes' buckets: [0, 1] cut into this many equal parts. A power of two, so that c * SRGB_BUCKETS
# is exact and a value falls in the bucket its real value does; at most 1/3.3e-4 = 3294 (the closest
# two thresholds of srgb_formula are 3.035e-4 apart, at the bottom of its linear part), so that no
# bucket holds two thresholds.
SRGB_BUCKETS = 4096


@functools.cache
def srgb_thresholds() -> np.ndarray:
    """The 255 thresholds of `srgb_formula`: element k - 1 is the least float64 in [0, 1] that it
    encodes as k or more (found by bisection on the floats' bit patterns, which sort as the floats
    do). The bisection needs the formula non-decreasing: it is, around every threshold
    (tests/test_srgb.py) and over every float32 in [0, 1] (tests/test_srgb.py's slow test).

    >>> t = srgb_thresholds()[187:188]
    >>> srgb_formula(t).tolist(), srgb_formula(np.nextafter(t, 0)).tolist()
    ([188], [187])
    """
    wanted = np.arange(1, 256)
    low = np.zeros(255, np.int64)  # encodes below k
    high = np.full(255, np.array(1.0).view(np.int64))  # encodes as k or more
    while np.any(high - low > 1):
        mid = low + (high - low) // 2
        reached = srgb_formula(mid.view(np.float64)) >= wanted
        high, low = np.where(reached, mid, high), np.where(reached, low, mid)
    return high.view(np.float64)


# srgb_bytes works through its input this many values at a time, so that its temporary arrays stay
# in the processor's cache.
SRGB_CHUNK = 1 << 16


@functools.cache
def _srgb_buckets() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per bucket i of `SRGB_BUCKETS` (and i = SRGB_BUCKETS, for 1.0): the byte at its start,
    i / SRGB_BUCKETS; the one threshold that may follow within it (+inf past the last); and that
    threshold rounded up to float32, which a float32 value reaches exactly when it reaches the
    threshold."""
    thresholds = srgb_thresholds()
    if np.diff(thresholds).min() <= 1 / SRGB_BUCKETS:
        raise AssertionError("SRGB_BUCKETS puts two sRGB thresholds in one bucket")
    start = np.searchsorted(thresholds, np.arange(SRGB_BUCKETS + 1) / SRGB_BUCKETS, side="right")
    following = np.append(thresholds, np.inf)[start]
    single = following.astype(np.float32)
    single = np.where(single < following, np.nextafter(single, np.float32(np.inf)), single)
    return start.astype(np.uint8), following, single


def srgb_bytes(linear: np.ndarray) -> np.ndarray:
    """Linear values in [0, 1] encoded as 8-bit sRGB: the bytes of `srgb_formula`, correctly rounded,
    from its thresholds (`srgb_thresholds`) through a table of `SRGB_BUCKETS` buckets (a value's
    bucket gives the byte at its start and the one threshold that may follow in it), without a power
    per value. Below 0 is 0, above 1 is 255, NaN is 0. float32 values are taken as they are (each
    is a float64 exactly).

    >>> srgb_bytes(np.array([0.0, 0.5, 1.0])).tolist()
    [0, 188, 255]
    """
    start, following, single = _srgb_buckets()
    linear = np.asarray(linear)
    if linear.dtype == np.float32:
        following = single
    shaped = linear.reshape(1) if linear.ndim == 0 else linear
    out = np.empty(shaped.shape, np.uint8)
    rows = max(1, SRGB_CHUNK // max(1, math.prod(shaped.shape[1:])))  # leading indices per chunk
    for r in range(0, shaped.shape[0], rows):
        c = np.fmax(shaped[r:r + rows], 0.0)  # fmax and fmin take NaN to the bound
        np.fmin(c, 1.0, out=c)
        i = (c * SRGB_BUCKETS).astype(np.int32)
        part = out[r:r + rows]
        np.take(start, i, out=part)
        part += c >= following[i]
    return out.reshape(linear.shape)


def publish(tmp: str, path: str | Path) -> None:
    """Move a finished temporary file into place, with the permissions a plain open() would give
    (mkstemp makes it private, 0600)."""
    umask = os.umask(0)  # reading the umask means setting it; put it straight back
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, path)


def check_folder(path: str) -> None:
    """Fail early if *path* is a folder, or its folder does not exist or cannot take a new file
    (tried with a temporary file: permissions alone do not tell, e.g. on /proc or a full disk)."""
    folder = Path(path).parent if str(Path(path).parent) else Path(".")
    if Path(path).is_dir():
        raise AlgclError(f"{path}: is a folder; give a file name")
    if not folder.is_dir():
        raise AlgclError(f"{path}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise AlgclError(f"{path}: the folder {folder} is not writable")
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".algcl-probe-"):
            pass
    except OSError as exc:
        raise AlgclError(f"{path}: cannot write in the folder {folder} ({exc.strerror})") from None


def check_writable(path: str) -> None:
    """Fail before rendering if *path* cannot be written or its format is unknown.

    >>> check_writable("picture")
    Traceback (most recent call last):
    ...
    algcl.errors.AlgclError: picture: give the output a file extension (.exr, .png, ...) to choose its format
    """
    check_format(path)
    check_folder(path)


def check_format(path: str) -> None:
    """Fail if *path* has no extension or one OpenImageIO cannot write (its folder unchecked).

    >>> check_format("picture.xyz")
    Traceback (most recent call last):
    ...
    algcl.errors.AlgclError: picture.xyz: OpenImageIO cannot write '.xyz' files
    """
    p = Path(path)
    if not p.suffix:
        raise AlgclError(f"{path}: give the output a file extension (.exr, .png, ...) to choose its format")
    if _oiio().ImageOutput.create(str(p)) is None:
        _oiio().geterror()  # consume it, or OIIO prints it again at exit
        raise AlgclError(f"{path}: OpenImageIO cannot write '{p.suffix}' files")


def default_alpha(path: str | Path) -> str:
    """The alpha a file gets unless told: premultiplied for EXR, opaque for 8-bit formats.

    >>> default_alpha("k.exr"), default_alpha("k.png")
    ('premultiplied', 'opaque')
    """
    return "premultiplied" if Path(path).suffix.lower() in FLOAT_FORMATS else "opaque"


def check_alpha(path: str | Path, alpha: str | None) -> str:
    """*alpha* for the file *path* (None: its default), or an error for one it cannot store.

    >>> check_alpha("k.png", "premultiplied")
    Traceback (most recent call last):
    ...
    algcl.errors.AlgclError: k.png: an 8-bit image stores straight alpha, not premultiplied (use .exr)
    """
    if alpha is None:
        return default_alpha(path)
    if alpha not in ALPHAS:
        raise AlgclError(f"unknown alpha '{alpha}' (known: {', '.join(ALPHAS)})")
    if alpha == "premultiplied" and Path(path).suffix.lower() not in FLOAT_FORMATS:
        raise AlgclError(f"{path}: an 8-bit image stores straight alpha, not premultiplied (use .exr)")
    return alpha


def colour_and_alpha(image: Image, alpha: str) -> tuple[np.ndarray, np.ndarray]:
    """The RGB (H, W, 3) and A (H, W) to write for *alpha* (`ALPHAS`).

    >>> img = Image(np.array([[[0.3, 0.3, 0.3, 0.5]]]), np.zeros((1, 1)), np.zeros((1, 1, 3)),
    ...             background=(0.2, 0.2, 0.2))
    >>> [np.round(c, 6).ravel().tolist() for c in colour_and_alpha(img, "straight")]
    [[0.4, 0.4, 0.4], [0.5]]
    """
    rgb, a = image.rgba[..., :3].astype(np.float64), image.rgba[..., 3].astype(np.float64)
    if alpha == "opaque":
        return rgb, np.ones_like(a)
    # The background as the float32 pixels hold it, so a plain miss comes out exactly 0.
    background = np.asarray(image.background, np.float32).astype(np.float64)
    premultiplied = rgb - (1 - a)[..., None] * background
    if alpha == "premultiplied":
        return premultiplied, a
    covered = a > 0
    straight = np.zeros_like(rgb)
    straight[covered] = premultiplied[covered] / a[covered, None]
    return straight, a


def _pixels_and_spec(image: Image, suffix: str, alpha: str):
    oiio = _oiio()
    if alpha == "opaque" and suffix.lower() not in FLOAT_FORMATS:
        # colour_and_alpha's opaque RGB is the pixels' own: encoded as they are, without a copy
        spec = oiio.ImageSpec(image.width, image.height, 3, oiio.UINT8)
        spec.attribute("oiio:ColorSpace", "sRGB")
        return _with_attributes(image, suffix, alpha, srgb_bytes(image.rgba[..., :3]), spec)
    rgb, a = colour_and_alpha(image, alpha)
    if suffix.lower() in FLOAT_FORMATS:
        pixels = np.concatenate([rgb, a[..., None], image.depth[..., None], image.normal],
                                axis=2).astype(np.float32)
        spec = oiio.ImageSpec(image.width, image.height, pixels.shape[2], oiio.FLOAT)
        spec.channelnames = ("R", "G", "B", "A", "Z", "N.X", "N.Y", "N.Z")
        spec.alpha_channel, spec.z_channel = 3, 4
    else:  # straight: the values as they are, not divided by alpha again on the way out
        coverage = np.round(np.clip(a, 0, 1) * 255).astype(np.uint8)
        pixels = np.concatenate([srgb_bytes(rgb), coverage[..., None]], axis=2)
        spec = oiio.ImageSpec(image.width, image.height, 4, oiio.UINT8)
        spec.alpha_channel = 3
        spec.attribute("oiio:ColorSpace", "sRGB")
        spec.attribute("oiio:UnassociatedAlpha", 1)
    if alpha == "straight" and suffix.lower() in FLOAT_FORMATS:
        spec.attribute("oiio:UnassociatedAlpha", 1)
    return _with_attributes(image, suffix, alpha, pixels, spec)


# How PNG files are compressed: zlib's default level (6) on rows left unfiltered (libpng's
# PNG_FILTER_NONE). libpng's default tries every row filter on every row and keeps the best, most of
# the encoder's time; on algcl's renders unfiltered rows encode several times faster for files of
# about the same size (docs/performance.md, "The command-line process": the levels and filters
# measured).
PNG_SETTINGS = {"png:compressionLevel": 6, "png:filter": 8}


def _with_attributes(image: Image, suffix: str, alpha: str, pixels: np.ndarray, spec):
    """*pixels* and *spec* with the image's metadata (``algcl:*``), its alpha and, for PNG, the
    compression (`PNG_SETTINGS`)."""
    if suffix.lower() == ".png":
        for key, value in PNG_SETTINGS.items():
            spec.attribute(key, value)
    for key, value in image.metadata.items():
        spec.attribute(f"algcl:{key}", str(value))
    spec.attribute("algcl:alpha", alpha)
    return pixels, spec


def write_image(image: Image, path: str, alpha: str | None = None) -> None:
    """Write *image* to *path* with *alpha* (`ALPHAS`; None: `default_alpha`); a failure leaves
    no file behind (nor a half-written one).

    >>> import os, tempfile
    >>> image = Image(np.ones((2, 2, 4)), np.ones((2, 2)), np.zeros((2, 2, 3)))
    >>> path = os.path.join(tempfile.mkdtemp(), "one.exr")
    >>> write_image(image, path); sorted(os.listdir(os.path.dirname(path)))
    ['one.exr']
    """
    check_writable(path)
    alpha = check_alpha(path, alpha)
    p = Path(path)
    pixels, spec = _pixels_and_spec(image, p.suffix, alpha)
    try:
        fd, tmp = tempfile.mkstemp(dir=p.parent if str(p.parent) else ".", prefix=f".{p.stem}-",
                                   suffix=p.suffix)
        os.close(fd)
    except OSError as exc:
        raise AlgclError(f"{path}: cannot write it ({exc.strerror})") from None
    try:
        out = _oiio().ImageOutput.create(tmp)
        if out is None or not out.open(tmp, spec) or not out.write_image(pixels) or not out.close():
            message = out.geterror() if out is not None else _oiio().geterror()
            raise AlgclError(f"{path}: could not write the image: {message}")
        publish(tmp, p)
    except OSError as exc:
        raise AlgclError(f"{path}: cannot write it ({exc.strerror})") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def png_bytes(image: Image) -> bytes:
    """The image encoded as PNG, for notebooks.

    >>> png_bytes(Image(np.zeros((2, 2, 4)), np.zeros((2, 2)), np.zeros((2, 2, 3))))[:4]
    b'\\x89PNG'
    """
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "image.png")
        write_image(image, path)
        return Path(path).read_bytes()


def atomic_text(path: str, text: str) -> None:
    """Write a text file atomically (temporary file in the same folder, then rename)."""
    check_folder(path)
    p = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=p.parent if str(p.parent) else ".", prefix=f".{p.name}-")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        publish(tmp, p)
    except OSError as exc:
        raise AlgclError(f"{path}: cannot write it ({exc.strerror})") from None


Image.writer = Writer(save=write_image, png=png_bytes)
