"""The result of a render: RGBA, depth and normals as numpy arrays, and how they were made.

Writing files is `algcl.write`'s: it sets `Image.writer` when it is imported, and `Image.save` and
`Image._repr_png_` go through that writer, loading algcl.write by name at their first use (it
imports this module, so this one never imports it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from .errors import AlgclError


@dataclass(frozen=True)
class Writer:
    """How an `Image` is written to a file (*save*: image, path) and encoded as PNG (*png*)."""

    save: Callable[[Image, str, str | None], None]  # image, path, alpha (None: the format's default)
    png: Callable[[Image], bytes]


@dataclass(repr=False)  # the generated repr would print every array in full
class Image:
    """A rendered picture. ``rgba`` is linear float RGB plus coverage (1 where a ray hit);
    ``depth`` the distance along each ray (``inf`` on a miss); ``normal`` the unit normal facing
    the viewer. Notebooks show it inline.

    >>> img = Image(np.zeros((2, 3, 4), np.float32), np.full((2, 3), np.inf, np.float32),
    ...             np.zeros((2, 3, 3), np.float32))
    >>> img.width, img.height
    (3, 2)
    >>> img
    <algcl.Image 3x2: 0.0% of pixels hit>
    """

    rgba: np.ndarray
    depth: np.ndarray
    normal: np.ndarray
    metadata: dict[str, str] = field(default_factory=dict)
    # The colour a missed sample contributes to ``rgba``'s RGB (the view's background; black in
    # the depth, normals and mask modes): what a premultiplied or straight write takes out.
    background: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # The render's device encoder (algcl.render.srgb_encoder: RGBA to the 8-bit sRGB of its RGB, the
    # bytes of algcl.srgb.srgb_bytes), which 8-bit writes use; None: numpy's. Not pickled (a device's
    # context cannot be): a copy elsewhere encodes with numpy.
    encoder: Callable[[np.ndarray], np.ndarray] | None = field(default=None, compare=False)
    # What `save` and `_repr_png_` call: algcl.write's, which sets it (not a field of an image).
    writer: ClassVar[Writer | None] = None

    def __getstate__(self) -> dict:
        return {**self.__dict__, "encoder": None}

    def srgb(self) -> np.ndarray:
        """The 8-bit sRGB of the RGB (H, W, 3): `algcl.srgb.srgb_bytes`' bytes, by the render's
        device where it left its encoder.

        >>> Image(np.full((1, 2, 4), 0.5, np.float32), np.zeros((1, 2)), np.zeros((1, 2, 3))).srgb().tolist()
        [[[188, 188, 188], [188, 188, 188]]]
        """
        if self.encoder is not None:
            return self.encoder(self.rgba)
        from .srgb import srgb_bytes

        return srgb_bytes(self.rgba[..., :3])

    @property
    def width(self) -> int:
        """Pixels across."""
        return self.rgba.shape[1]

    @property
    def height(self) -> int:
        """Pixels down."""
        return self.rgba.shape[0]

    @property
    def hits(self) -> np.ndarray:
        """Where a ray met the surface (a boolean mask)."""
        return np.isfinite(self.depth)

    def __repr__(self) -> str:
        """One line: the size, the share of pixels hit and, where the metadata says, what was
        rendered and how (the arrays are ``rgba``, ``depth`` and ``normal``)."""
        m = {str(k): str(v) for k, v in dict(self.metadata or {}).items()}
        where = " ".join(filter(None, [
            f"from {m['file']}" if m.get("file", "<text>") != "<text>" else "",  # not algcl.parse's
            f"({m.get('sweep') or m.get('parameters')})" if m.get("sweep") or m.get("parameters") else "",
            f"(a contact sheet of {m['frames'].count(', ') + 1} frames)" if m.get("frames") else ""]))
        how = [f"{m['solver']} solver" if m.get("solver") else "", m.get("precision", ""),
               f"effects: {m['effects']}" if m.get("effects", "none") != "none" else "",
               f"{float(m['render_seconds']):.3f} s" if _is_number(m.get("render_seconds")) else "",
               f"on {m['device']}" if m.get("device") else ""]
        hit = f"{self.hits.mean():.1%} of pixels hit" if self.depth.size else "no pixels"
        text = f"<algcl.Image {self.width}x{self.height}{' ' + where if where else ''}: {hit}"
        return ", ".join([text, *filter(None, how)]) + ">"

    def save(self, path: str, alpha: str | None = None) -> None:
        """Write the image; the format follows the extension (``.exr`` keeps every channel;
        `algcl.write.write_image`). *alpha* is ``premultiplied`` (EXR's default), ``straight`` or
        ``opaque`` (composited over the background, the default of 8-bit formats); see
        `algcl.write.ALPHAS`.

        >>> import os, tempfile
        >>> path = os.path.join(tempfile.mkdtemp(), "blank.png")
        >>> Image(np.zeros((2, 3, 4)), np.full((2, 3), np.inf), np.zeros((2, 3, 3))).save(path)
        >>> os.path.getsize(path) > 0
        True
        """
        self._writer().save(self, path, alpha)

    def _repr_png_(self) -> bytes:
        """The image as PNG, for notebooks."""
        return self._writer().png(self)

    def _writer(self) -> Writer:
        if self.writer is None:
            import importlib

            importlib.import_module("algcl.write")  # sets Image.writer
        if self.writer is None:
            raise AlgclError("images are written by algcl.write, which set no writer")
        return self.writer


def _is_number(text) -> bool:
    try:
        float(text)
    except (TypeError, ValueError):
        return False
    return True
