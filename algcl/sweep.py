"""Parameter sweeps: one frame per value of a parameter, all from one built program (parameters are
kernel arguments), laid out as a contact sheet or written as an animation; on a Dask cluster when a
sweep outgrows one machine.

>>> from algcl import parse
>>> scene = parse("param r = 1 in [0.5, 2]\\nx^2 + y^2 + z^2 = r^2")
>>> frames = sweep(scene, "r", [0.8, 1.2], 16, 16)
>>> [f.metadata["sweep"] for f in frames], int(frames[0].hits.sum()) < int(frames[1].hits.sum())
(['r=0.8', 'r=1.2'], True)
>>> contact_sheet(frames, columns=2).rgba.shape  # two tiles side by side, a label strip below
(38, 32, 4)
"""

from __future__ import annotations

import math
import os
import tempfile
import warnings
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from .errors import AlgclError
from .image import Image
from .params import parameter_value
from .parse import SurfaceSource, parse_source

if TYPE_CHECKING:
    from distributed import Client

ANIMATION_FORMATS = (".gif", ".mp4")
LABEL_HEIGHT = 22  # pixels under each tile of a contact sheet for its label
LABEL_COLOUR = (0.8, 0.8, 0.8)


class Sweepable(Protocol):
    """What a sweep needs of its scene (an `algcl.Scene`): the source it was made from (a cluster's
    workers make their own scene from its text) and `render`."""

    source: SurfaceSource

    def render(self, width: int, height: int, **overrides: Any) -> Image: ...


def sweep_values(start: float, stop: float, count: int) -> list[float]:
    """*count* evenly spaced values from *start* to *stop*, both included.

    >>> sweep_values(0.9, 1.6, 3)
    [0.9, 1.25, 1.6]
    """
    if not (isinstance(count, (int, np.integer)) and count >= 1):
        raise AlgclError(f"a sweep needs at least one frame, not {count!r}")
    if count == 1:
        return [float(start)]
    return [float(v) for v in np.linspace(start, stop, count)]


def _check(scene: Sweepable, name: str, values: Iterable[float], overrides: dict) -> list[float]:
    """The values as floats, after the checks a render would make, so a bad sweep fails before its
    first frame (and on a cluster, before anything is sent)."""
    declared = scene.source.params
    if name not in declared:
        known = ", ".join(declared) or "none"
        raise AlgclError(f"cannot sweep '{name}': it is not a parameter of this surface "
                         f"(its parameters: {known})")
    if isinstance(values, (str, bytes)) or not isinstance(values, Iterable):
        raise AlgclError(f"the values to sweep '{name}' over must be a list of numbers, not {values!r}")
    out = [parameter_value(name, v) for v in values]
    if not out:
        raise AlgclError(f"no values to sweep '{name}' over")
    if "params" in overrides and not isinstance(overrides["params"], dict):
        raise AlgclError(f"params must be a dict of parameter values, not {overrides['params']!r}")
    if name in (overrides.get("params") or {}):
        raise AlgclError(f"params also sets '{name}', the parameter being swept; give it only as the "
                         "sweep's values")
    p = declared[name]
    outside = [v for v in out if p.low is not None and not p.low <= v <= p.high]
    if outside:
        # Once for the sweep, not once per frame.
        warnings.warn(f"{len(outside)} of the {len(out)} values of '{name}' are outside its declared "
                      f"range [{p.low:g}, {p.high:g}]; rendering anyway", stacklevel=3)
    return out


def _frame(scene: Sweepable, name: str, value: float, width: int, height: int, overrides: dict) -> Image:
    params = {**(overrides.get("params") or {}), name: value}
    with warnings.catch_warnings():
        # _check already warned about the range for the whole sweep.
        warnings.filterwarnings("ignore", message=f"parameter '{name}' = .* outside its declared range")
        image = scene.render(width, height, **{**overrides, "params": params})
    image.metadata["sweep"] = f"{name}={value:.4g}"
    return image


def iter_sweep(scene: Sweepable, name: str, values: Iterable[float], width: int = 256, height: int = 256, *,
               client: Client | None = None, **overrides: Any) -> Iterator[Image]:
    """The frames of `sweep`, one at a time and in order, so a long sweep can be written as it
    goes instead of held in memory.

    >>> from algcl import load
    >>> frames = iter_sweep(load("kummer-family"), "mu", [1.0, 1.5], 8, 8)
    >>> next(frames).metadata["sweep"], next(frames).metadata["sweep"]
    ('mu=1', 'mu=1.5')
    """
    values = _check(scene, name, values, overrides)
    if client is None:
        for v in values:
            yield _frame(scene, name, v, width, height, overrides)
    else:
        yield from _on_cluster(client, scene, name, values, width, height, overrides)


def sweep(scene: Sweepable, name: str, values: Iterable[float], width: int = 256, height: int = 256, *,
          client: Client | None = None, **overrides: Any) -> list[Image]:
    """One frame per value of the parameter *name*, rendered at *width* x *height* with the other
    *overrides* of `Scene.render`; the program is built once. With a Dask ``client`` the frames
    are rendered by the cluster's workers. Each frame's ``metadata["sweep"]`` reads ``name=value``.

    >>> from algcl import load
    >>> [f.metadata["sweep"] for f in sweep(load("kummer-family"), "mu", [1.0, 1.5], 8, 8)]
    ['mu=1', 'mu=1.5']
    """
    return list(iter_sweep(scene, name, values, width, height, client=client, **overrides))


# --- on a Dask cluster ------------------------------------------------------------------------
# OpenCL contexts and built programs do not pickle, so a worker gets the scene's class, the .eq
# text and the settings, parses and compiles the scene itself (once per worker: _worker_scenes)
# and builds its own context and program the first time it renders.
_worker_scenes: dict[tuple[str, str], object] = {}
_threads_limited = False


def _limit_threads() -> None:
    """Give the CPU device the worker's share of the cores (its nthreads; Dask splits a machine's
    cores among its workers) before the worker's first context, so the workers on one machine do not
    oversubscribe it: every variable of `THREAD_VARIABLES`, which PoCL and Intel's runtime read when
    the platform is first loaded, hence before any context (a worker that shares its process with a
    platform already loaded, as with ``LocalCluster(processes=False)``, keeps its count)."""
    global _threads_limited
    if _threads_limited:
        return
    from distributed import get_worker

    threads = str(max(1, int(get_worker().state.nthreads)))
    from .device import THREAD_VARIABLES

    for name in THREAD_VARIABLES:
        os.environ[name] = threads
    _threads_limited = True


def _render_task(scene_class: type, text: str, filename: str, width: int, height: int, overrides: dict,
                 name: str, value: float) -> Image:
    """One frame, on a Dask worker: the scene is *scene_class* made from the parsed *text*."""
    _limit_threads()
    key = (text, filename)
    if key not in _worker_scenes:
        _worker_scenes[key] = scene_class(parse_source(text, filename))
    return _frame(_worker_scenes[key], name, value, width, height, overrides)


def _on_cluster(client: Client, scene: Sweepable, name: str, values: list[float], width: int, height: int,
                overrides: dict) -> Iterator[Image]:
    text, filename = scene.source.text, scene.source.filename
    futures = [client.submit(_render_task, type(scene), text, filename, width, height, overrides, name, v)
               for v in values]
    try:
        for future in futures:
            yield future.result()
            future.release()  # the worker may drop the frame once we have it
    finally:
        client.cancel([f for f in futures if not f.done()])


def connect(address: str) -> Client:
    """A Dask ``distributed.Client`` for the scheduler at *address* (``tcp://host:8786``); a clear
    error when Dask is not installed or the scheduler does not answer.

    >>> connect("tcp://127.0.0.1:1")  # doctest: +SKIP
    Traceback (most recent call last):
    ...
    algcl.errors.AlgclError: cannot reach the Dask scheduler at tcp://127.0.0.1:1: ...
    """
    try:
        from distributed import Client
    except ImportError:
        raise AlgclError("--scheduler needs Dask distributed: pip install 'algcl[distributed]'") from None
    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise AlgclError(f"cannot reach the Dask scheduler at {address}: {exc}") from None


# --- contact sheets and animations ------------------------------------------------------------
def contact_sheet(frames: list[Image], labels: list[str] | None = None, columns: int | None = None) -> Image:
    """The *frames* in a grid, row by row, each with its label centred below it (by default the
    frame's ``sweep`` metadata, else its number). The sheet is an `Image` itself: depth and normals
    are laid out too, so ``.save("sheet.exr")`` keeps every channel, and a notebook shows it.

    >>> sheet = contact_sheet([Image(np.zeros((4, 4, 4), np.float32), np.zeros((4, 4), np.float32),
    ...                              np.zeros((4, 4, 3), np.float32))] * 3, labels=["a", "b", "c"])
    >>> sheet.width, sheet.height
    (8, 52)
    """
    frames = list(frames)
    if not frames:
        raise AlgclError("a contact sheet needs at least one frame")
    h, w = frames[0].height, frames[0].width
    if any((f.height, f.width) != (h, w) for f in frames):
        raise AlgclError("the frames of a contact sheet must all have the same size")
    if labels is None:
        labels = [f.metadata.get("sweep", str(i)) for i, f in enumerate(frames)]
    if len(labels) != len(frames):
        raise AlgclError(f"{len(labels)} labels for {len(frames)} frames")
    columns = math.ceil(math.sqrt(len(frames))) if columns is None else columns
    if not (isinstance(columns, (int, np.integer)) and not isinstance(columns, bool) and columns >= 1):
        raise AlgclError(f"columns must be a whole number from 1, not {columns!r}")
    rows = math.ceil(len(frames) / columns)
    cell_h = h + LABEL_HEIGHT
    rgba = np.zeros((rows * cell_h, columns * w, 4), np.float32)
    # The gaps take the frames' own background (a missed pixel's colour), so the tiles blend in.
    missed = frames[0].rgba[~frames[0].hits]
    rgba[..., :3] = missed[0, :3] if len(missed) else (0.1, 0.1, 0.12)
    rgba[..., 3] = 1  # the gaps and labels are part of the picture; each tile brings its own alpha
    depth = np.full(rgba.shape[:2], np.inf, np.float32)
    normal = np.zeros(rgba.shape[:2] + (3,), np.float32)
    for i, f in enumerate(frames):
        r, c = divmod(i, columns)
        tile = np.s_[r * cell_h:r * cell_h + h, c * w:(c + 1) * w]
        rgba[tile], depth[tile], normal[tile] = f.rgba, f.depth, f.normal
    _draw_labels(rgba, labels, w, h, columns)
    metadata = {k: v for k, v in frames[0].metadata.items() if k in ("equation", "file")}
    metadata["frames"] = ", ".join(labels)
    return Image(rgba, depth, normal, metadata, frames[0].background)


def _draw_labels(rgba: np.ndarray, labels: list[str], w: int, h: int, columns: int) -> None:
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(np.ascontiguousarray(rgba[..., :3]))
    size = max(8, min(16, LABEL_HEIGHT - 6, w // 6))  # small tiles get small labels
    for i, text in enumerate(labels):
        r, c = divmod(i, columns)
        x, y = c * w + w // 2, r * (h + LABEL_HEIGHT) + h + LABEL_HEIGHT - 7
        if not oiio.ImageBufAlgo.render_text(buf, x, y, text, size, textcolor=LABEL_COLOUR, alignx="center"):
            why = buf.geterror() or oiio.geterror() or "no font"
            warnings.warn(f"the contact sheet has no labels ({why})", stacklevel=3)
            return
    rgba[..., :3] = buf.get_pixels(oiio.FLOAT)


def _imageio():
    try:
        import imageio.v3 as iio
    except ImportError:
        raise AlgclError("animations need imageio: pip install 'algcl[animation]'") from None
    return iio


def check_animation(path: str) -> None:
    """Fail before rendering if *path* cannot take an animation.

    >>> check_animation("sweep.avi")
    Traceback (most recent call last):
    ...
    algcl.errors.AlgclError: sweep.avi: an animation is .gif or .mp4, not '.avi'
    """
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    suffix = p.suffix.lower()
    if suffix not in ANIMATION_FORMATS:
        kinds = " or ".join(ANIMATION_FORMATS)
        raise AlgclError(f"{path}: an animation is {kinds}, not '{suffix or 'no extension'}'")
    if not folder.is_dir():
        raise AlgclError(f"{path}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise AlgclError(f"{path}: the folder {folder} is not writable")
    _imageio()
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise AlgclError(f"{path}: MP4 needs imageio-ffmpeg: pip install 'algcl[animation]'") from None


def write_animation(frames: list[Image], path: str, fps: float = 12.0) -> tuple[int, int]:
    """The *frames* as an animated GIF (looping) or an MP4 video, chosen by the extension, in 8-bit
    sRGB; written atomically like `Image.save`.

    The encoding goes through imageio (the optional extra ``pip install 'algcl[animation]'``):
    a widely used, well-kept library that writes GIF through Pillow and MP4 through
    imageio-ffmpeg's bundled ffmpeg, so algcl carries no encoder of its own and the core install
    needs neither. An MP4 (H.264 in 4:2:0, which needs even sizes) of an odd width or height is
    padded by one column or row repeating the last, never scaled; returns the size written
    (width, height).

    >>> import tempfile, os
    >>> frames = [Image(np.full((4, 4, 4), v, np.float32), np.zeros((4, 4), np.float32),
    ...                 np.zeros((4, 4, 3), np.float32)) for v in (0.0, 1.0)]
    >>> path = os.path.join(tempfile.mkdtemp(), "a.gif")
    >>> write_animation(frames, path), os.path.getsize(path) > 0
    ((4, 4), True)
    """
    from .write import publish

    check_animation(path)
    frames = list(frames)
    if not frames:
        raise AlgclError("an animation needs at least one frame")
    if any((f.height, f.width) != (frames[0].height, frames[0].width) for f in frames):
        raise AlgclError("the frames of an animation must all have the same size")
    if not (fps > 0 and math.isfinite(fps)):
        raise AlgclError(f"the frame rate must be positive, not {fps:g}")
    stack = np.stack([f.srgb() for f in frames])  # each frame's device encodes it where it can
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".mp4":
        stack = np.pad(stack, ((0, 0), (0, stack.shape[1] % 2), (0, stack.shape[2] % 2), (0, 0)), mode="edge")
    fd, tmp = tempfile.mkstemp(dir=p.parent if str(p.parent) else ".", prefix=f".{p.stem}-", suffix=suffix)
    os.close(fd)
    try:
        if suffix == ".gif":
            _imageio().imwrite(tmp, stack, extension=".gif", duration=1000 / fps, loop=0)
        else:
            # macro_block_size 2: the padded size as it is (imageio would scale to multiples of 16)
            _imageio().imwrite(tmp, stack, extension=".mp4", fps=fps, macro_block_size=2)
        publish(tmp, p)
    except (OSError, ValueError, RuntimeError) as exc:
        raise AlgclError(f"{path}: could not write the animation: {exc}") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return stack.shape[2], stack.shape[1]
