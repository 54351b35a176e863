"""Stage 5: write images through OpenImageIO, atomically (temporary file, then rename).

``.exr`` keeps float RGBA, ``Z`` (depth along the ray) and ``N.X N.Y N.Z``, with the render's
settings as metadata attributes ``algcl:*``. Every other format gets 8-bit sRGB colour. Importing
this module makes it `Image`'s writer (`Image.save`, `Image._repr_png_`). The 8-bit colour is
`algcl.srgb`'s; an image whose render left a device encoder (`Image.encoder`) is encoded there.

>>> default_alpha("k.png"), default_alpha("k.exr")
('opaque', 'premultiplied')
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from .errors import AlgclError
from .image import Image, Writer
from .srgb import srgb_bytes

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


def _say_srgb(spec, suffix: str) -> None:
    """Mark 8-bit pixels as sRGB. OpenImageIO 3 writes a PNG's sRGB chunks unless told otherwise, and
    looking up a colour space by name loads its colour configuration (docs/performance.md), so a
    PNG is told only where an older OpenImageIO needs it (tests/test_cli.py reads the chunks)."""
    oiio = _oiio()
    if suffix.lower() != ".png" or oiio.VERSION < 30000:
        spec.attribute("oiio:ColorSpace", "sRGB")


def _pixels_and_spec(image: Image, suffix: str, alpha: str):
    oiio = _oiio()
    if alpha == "opaque" and suffix.lower() not in FLOAT_FORMATS:
        # colour_and_alpha's opaque RGB is the pixels' own: encoded as they are, without a copy
        spec = oiio.ImageSpec(image.width, image.height, 3, oiio.UINT8)
        _say_srgb(spec, suffix)
        return _with_attributes(image, suffix, alpha, image.srgb(), spec)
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
        _say_srgb(spec, suffix)
        spec.attribute("oiio:UnassociatedAlpha", 1)
    if alpha == "straight" and suffix.lower() in FLOAT_FORMATS:
        spec.attribute("oiio:UnassociatedAlpha", 1)
    return _with_attributes(image, suffix, alpha, pixels, spec)


# How PNG files are compressed: zlib's level 3 on rows left unfiltered (libpng's PNG_FILTER_NONE).
# libpng's default tries every row filter on every row and keeps the best, most of the encoder's
# time; on algcl's renders unfiltered rows encode several times faster for files of about the same
# size. Level 3 writes a 1024x1024 frame in about 0.6 of level 6's time, in files 1.15-1.6x larger
# (docs/performance.md, "The command-line process": the levels and filters measured); a smaller
# file is one optimiser run away, a render's time is not.
PNG_SETTINGS = {"png:compressionLevel": 3, "png:filter": 8}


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
