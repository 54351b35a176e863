"""Stage 4: run the kernels. Renders go in bands of rows so a long render shows progress and stops
cleanly between bands on Ctrl-C; `run_per_item` runs a kernel over rows of rays (``intersect``,
``coefficients``, ``gradient``).

What a render's program holds is an `algcl.program.Effects` (compile-time: which effects, how many
lights, planes, bounces, layers, samples); the values it renders with are a `Shading` (kernel
arguments: changing them never rebuilds the program).

>>> band_rows(1024, 2)
1024
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from .camera import Camera, length
from .errors import AlgclError
from .program import COARSE_STEP, TILES, group_items, kernel

# A band a launch, counted in primary rays (pixels x samples): big enough that launching costs little
# against the band's work, small enough that progress shows and Ctrl-C is seen between bands.
RAYS_PER_LAUNCH = 1 << 20
# The layout of the material buffer (kernels/scene.cl's M_ names), filled from a Shading.
MATERIAL = ("front", "back", "background", "ambient", "specular", "shininess", "reflectivity",
            "opacity", "clip_colour", "clip_opacity", "curve_colour", "curve_width")


@dataclass(frozen=True)
class Shading:
    """The values a render's kernel takes: lights (directional: the direction towards each; point:
    its position; each with an RGB colour), colours (linear RGB), per-side pairs (front, back) and
    planes (n, c for n.x = c)."""

    dir_lights: tuple[tuple[tuple[float, ...], tuple[float, float, float]], ...]
    front: tuple[float, float, float]
    back: tuple[float, float, float]
    background: tuple[float, float, float]
    ambient: float
    specular: float
    shininess: float
    point_lights: tuple[tuple[tuple[float, ...], tuple[float, float, float]], ...] = ()
    reflectivity: tuple[float, float] = (0.0, 0.0)
    opacity: tuple[float, float] = (1.0, 1.0)
    clip_colour: tuple[float, float, float] = (0.8, 0.85, 0.9)
    clip_opacity: float = 0.15
    curve_colour: tuple[float, float, float] = (0.05, 0.05, 0.05)
    curve_width: float = 1.5
    box: tuple[float, ...] | None = None  # half-widths of the clip box, one per coordinate
    cut_planes: tuple[tuple[float, ...], ...] = ()
    curves: tuple[tuple[float, ...], ...] = ()

    def material(self) -> list[float]:
        return [float(x) for name in MATERIAL for x in np.ravel(getattr(self, name))]


def input_buffer(context, array: np.ndarray):
    """A read-only device buffer holding a copy of *array*."""
    import pyopencl as cl

    return cl.Buffer(context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR, hostbuf=array)


def render_inputs(context, dtype, camera: Camera, clip_centre, clip_radius: float, shading: Shading,
                  params: np.ndarray, width: int, height: int) -> list:
    """The render kernels' input buffers, in their order: camera, parameters, lights, material, planes
    (kernels/scene.cl's layouts)."""
    n = len(camera.R)
    box = shading.box if shading.box is not None else [clip_radius] * n
    cam = np.concatenate([camera.R, camera.U, camera.V, camera.E, camera.D, clip_centre,
                          [clip_radius, 1.0 if camera.perspective else 0.0],
                          np.ravel(camera.basis), box]).astype(dtype)
    lights = [[*_towards_in_flat(camera.basis, v), *c] for v, c in shading.dir_lights] + [
        [*v, *c] for v, c in shading.point_lights]
    planes = [list(p) for p in shading.cut_planes + shading.curves]
    # Depth mode maps the clip region's near and far side, seen from the camera, to white and black.
    eye = np.asarray(camera.E if camera.perspective else camera.R)
    forward = camera.forward()
    along = length(np.subtract(clip_centre, eye)) if camera.perspective else float(
        np.subtract(clip_centre, eye) @ forward)
    material = shading.material() + [2 / width, 2 / height, along - clip_radius, along + clip_radius]
    # (OpenCL has no empty buffers: a scene without lights or planes passes one unused value.)
    return [input_buffer(context, np.array(np.ravel(a) if len(a) else [0.0], dtype))
            for a in (cam, params, lights, material, planes)]


def srgb_encoder(context, built):
    """The *built* render program's ``srgb_bytes`` kernel (kernels/encode.cl) as a function of
    float32 RGBA (H, W, 4) giving the 8-bit sRGB of its RGB (H, W, 3): `algcl.srgb.srgb_bytes`'
    bytes, from the same tables, on the device."""

    def encode(rgba: np.ndarray) -> np.ndarray:
        import pyopencl as cl

        from .srgb import SRGB_BUCKETS, srgb_tables

        rgba = np.ascontiguousarray(rgba, np.float32)
        out = np.empty((*rgba.shape[:2], 3), np.uint8)
        count = rgba.shape[0] * rgba.shape[1]
        if count == 0:
            return out
        start, following = srgb_tables()
        flags = cl.mem_flags
        queue = cl.CommandQueue(context)
        src = cl.Buffer(context, flags.READ_ONLY | flags.USE_HOST_PTR, hostbuf=rgba)
        dst = cl.Buffer(context, flags.WRITE_ONLY | flags.USE_HOST_PTR, hostbuf=out)
        group = group_items(built, "srgb_bytes")
        kernel(built, "srgb_bytes")(queue, (-(-count // group) * group,), (group,), src, np.int64(count),
                                    np.int32(SRGB_BUCKETS), input_buffer(context, start),
                                    input_buffer(context, following), dst)
        view, _ = cl.enqueue_map_buffer(queue, dst, cl.map_flags.READ, 0, out.shape, out.dtype)
        if not np.shares_memory(view, out):  # a device that kept its own copy
            out[...] = view
        del view
        queue.finish()
        return out

    return encode


def coarse_count(size: int) -> int:
    """Points of the coarse grid along a side of *size* pixels (kernels/predict.cl's coarse_count):
    every `COARSE_STEP`-th pixel from the first, and the last.

    >>> coarse_count(1024), coarse_count(1021), coarse_count(1)
    (257, 256, 1)
    """
    return (size - 1 + COARSE_STEP - 1) // COARSE_STEP + 1


def coarse_pass(queue, context, program, dtype, inputs: list, width: int, height: int, tolerance: float,
                lanes: int):
    """Pass one of a predicted render (kernels/predict.cl's coarse_hits): the first hit of every
    coarse pixel's ray, by the full solver. Returns the device buffer of coarse points (row-major,
    `coarse_count` of each side) and the counts (nx, ny); the caller finishes the queue."""
    import pyopencl as cl

    nx, ny = coarse_count(width), coarse_count(height)
    coarse = cl.Buffer(context, cl.mem_flags.READ_WRITE, nx * ny * np.dtype(dtype).itemsize)
    knl = kernel(program, "coarse_hits")
    group = group_items(program, "coarse_hits")
    items = -(-(nx * ny) // (lanes * group)) * group
    knl(queue, (items,), (group,), np.int32(width), np.int32(height), np.int32(nx), np.int32(ny), inputs[0],
        inputs[1], dtype(tolerance), *inputs[2:], coarse)
    return coarse, nx, ny


def render_pixels(context, program, dtype, camera: Camera, clip_centre, clip_radius: float,
                  shading: Shading, params: np.ndarray, width: int, height: int, tolerance: float,
                  progress: bool = False, lanes: int = 1, samples: int = 1,
                  predict: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """RGBA (H, W, 4), depth (H, W) and normals (H, W, 3), all float32; the *program* traces
    *lanes* rays per work-item, a tile of `TILES` [lanes] pixels, and *samples* rays per pixel.
    With *predict* (a program whose `Effects` predict) the roots come from a coarse pass and proven
    predictions (kernels/predict.cl), the same answers as without."""
    import pyopencl as cl

    queue = cl.CommandQueue(context)
    inputs = render_inputs(context, dtype, camera, clip_centre, clip_radius, shading, params, width, height)
    _check_memory(width, height)
    rgba = np.empty((height, width, 4), np.float32)
    depth = np.empty((height, width), np.float32)
    normal = np.empty((height, width, 3), np.float32)
    # The device holds one band of rows at a time, so image size is bounded by host memory only.
    # Bands are whole rows of tiles: only the image's edges cut a tile.
    tile_x, tile_y = TILES[lanes]
    rows = band_rows(width, tile_y, samples)
    name = "render_predicted" if predict else "render"
    knl = kernel(program, name)
    group = group_items(program, name)
    # Keep the input buffers referenced until the kernel is done: set_args does not.
    coarse = []
    if predict:
        buf, nx, ny = coarse_pass(queue, context, program, dtype, inputs, width, height, tolerance, lanes)
        pending = np.empty(min(rows, height) * width, np.uint8)
        pending_buf = cl.Buffer(context, cl.mem_flags.READ_WRITE | cl.mem_flags.USE_HOST_PTR, hostbuf=pending)
        coarse = [buf, np.int32(nx), np.int32(ny), pending_buf]
        gather = kernel(program, "render_pending")
        gather_group = group_items(program, "render_pending")
    knl.set_args(np.int32(width), np.int32(height), np.int32(0), inputs[0], inputs[1], dtype(tolerance),
                 *inputs[2:], *coarse, None, None, None)
    bands = range(0, height, rows)
    if progress:
        from tqdm import tqdm

        bands = tqdm(bands, total=len(bands), unit="band", leave=False, desc="rendering")
    try:
        for row0 in bands:
            knl.set_arg(2, np.int32(row0))
            band = slice(row0, min(row0 + rows, height))
            # The kernel writes into the host arrays themselves (a CPU device copies nothing);
            # mapping them back makes the writes visible.
            out = [cl.Buffer(context, cl.mem_flags.WRITE_ONLY | cl.mem_flags.USE_HOST_PTR, hostbuf=a[band])
                   for a in (rgba, depth, normal)]
            for k, buf in enumerate(out, start=knl.num_args - 3):  # the last three: rgba, depth, normal
                knl.set_arg(k, buf)
            # Work-groups of whole rows of tiles; the columns past the image's edge do nothing.
            tiles = (-(-width // (tile_x * group)) * group, -(-(band.stop - band.start) // tile_y))
            cl.enqueue_nd_range_kernel(queue, knl, tiles, (group, 1))
            if predict:  # pass three: the rays left to the full solver, in full packets
                count = (band.stop - band.start) * width
                view, _ = cl.enqueue_map_buffer(queue, pending_buf, cl.map_flags.READ, 0, (count,), np.uint8)
                pixels = np.flatnonzero(view).astype(np.int32)
                del view
                if len(pixels):
                    items = -(-len(pixels) // (lanes * gather_group)) * gather_group
                    gather(queue, (items,), (gather_group,), np.int32(width), np.int32(height),
                           np.int32(row0), inputs[0], inputs[1], dtype(tolerance), *inputs[2:],
                           input_buffer(context, pixels), np.int32(len(pixels)), *out)
            for host, buf in zip((rgba, depth, normal), out):
                shape = host[band].shape
                view, _ = cl.enqueue_map_buffer(queue, buf, cl.map_flags.READ, 0, shape, host.dtype)
                if not np.shares_memory(view, host):  # a device that kept its own copy
                    host[band] = view
                del view  # unmaps
            queue.finish()
    finally:
        queue.finish()  # a Ctrl-C between bands leaves no kernel running
    return rgba, depth, normal


def primary_hits(context, program, dtype, camera: Camera, clip_centre, clip_radius: float, shading: Shading,
                 params: np.ndarray, width: int, height: int, tolerance: float, lanes: int = 1,
                 predict: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Each pixel's first hit t along its primary ray (H, W) in the program's precision, as float64
    (inf on a miss), and how it was found (H, W) int8: 0 a coarse pixel, 1 a proven predicted hit,
    2 the full solver after a failed proof, 3 the full solver unpredicted, 4 outside the clip
    region, 5 a proven predicted miss (kernels/predict.cl's STAGE_ names). Without *predict*, the
    full solver on every ray (2 or 4).
    The *program* must hold the predict piece (`Effects` predict)."""
    import pyopencl as cl

    queue = cl.CommandQueue(context)
    inputs = render_inputs(context, dtype, camera, clip_centre, clip_radius, shading, params, width, height)
    if predict:
        coarse, nx, ny = coarse_pass(queue, context, program, dtype, inputs, width, height, tolerance, lanes)
    else:  # an unused buffer
        coarse, nx, ny = input_buffer(context, np.zeros(1, dtype)), 1, 1
    t = np.empty((height, width), dtype)
    stage = np.empty((height, width), np.int32)
    t_buf = cl.Buffer(context, cl.mem_flags.WRITE_ONLY, t.nbytes)
    stage_buf = cl.Buffer(context, cl.mem_flags.WRITE_ONLY, stage.nbytes)
    tile_x, tile_y = TILES[lanes]
    knl = kernel(program, "primary_hits")
    group = group_items(program, "primary_hits")
    tiles = (-(-width // (tile_x * group)) * group, -(-height // tile_y))
    knl(queue, tiles, (group, 1), np.int32(width), np.int32(height), np.int32(0), inputs[0], inputs[1],
        dtype(tolerance), *inputs[2:], coarse, np.int32(nx), np.int32(ny), np.int32(predict), t_buf,
        stage_buf)
    cl.enqueue_copy(queue, t, t_buf)
    cl.enqueue_copy(queue, stage, stage_buf)
    queue.finish()
    return t.astype(np.float64), stage.astype(np.int8)


def _towards_in_flat(basis, towards) -> list[float]:
    """A directional light as the kernel takes it: the unit direction towards it seen within the
    flat of the image (an n-dimensional light at full strength; none where it is perpendicular to
    the flat, to within rounding), padded to n values. The same at every pixel, so found here once."""
    v = np.asarray(towards, float)
    v = v / np.abs(v).max()  # so that a light given as (1e200, ...) has a finite length
    flat = np.asarray(basis) @ v
    length = float(np.linalg.norm(flat))
    # The basis is orthonormal, so |flat| <= |v|; a projection of rounding's size is no light.
    unit = flat / length if length > 1e-9 * float(np.linalg.norm(v)) else np.zeros(3)
    return [*unit, *[0.0] * (len(v) - 3)]


def band_rows(width: int, tile_y: int, samples: int = 1) -> int:
    """Rows of pixels a launch renders: whole rows of tiles, about `RAYS_PER_LAUNCH` primary rays.

    >>> band_rows(1024, 2), band_rows(1024, 2, samples=16), band_rows(10 ** 7, 2)
    (1024, 64, 2)
    """
    return max(1, RAYS_PER_LAUNCH // (width * samples) // tile_y) * tile_y


def _check_memory(width: int, height: int) -> None:
    """Refuse an image whose pixels (32 bytes each) would not fit in the free memory."""
    need = width * height * 32
    try:
        free = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return
    if need > free:
        raise AlgclError(f"a {width}x{height} image needs {need / 2**30:.1f} GiB for its pixels; "
                         f"{free / 2**30:.1f} GiB of memory is free: render a smaller size")


def whole_packets(rows: np.ndarray, lanes: int) -> np.ndarray:
    """*rows* padded to a whole number of packets of *lanes* rows: the lanes past the last row
    repeat it, real rays, so that no lane meets NaNs or loops long."""
    return np.concatenate([rows, np.repeat(rows[-1:], -len(rows) % lanes, axis=0)])


def run_per_item(context, program, name: str, dtype, inputs: list, scalars: list, out_shape,
                 lanes: int = 1, rows: int = 0) -> np.ndarray:
    """Run a kernel over rows of data, *lanes* rows per work-item: its arguments are the *inputs*
    arrays (as buffers; the first *rows* of them are per-row data), then the *scalars*, then the
    output; returns the output as float64."""
    import pyopencl as cl

    count = out_shape[0]
    if count == 0 or np.prod(out_shape) == 0:
        return np.empty(out_shape, np.float64)
    group = group_items(program, name)
    padded = -(-count // (lanes * group)) * lanes * group  # whole work-groups of whole packets
    inputs = [whole_packets(a, lanes * group) if i < rows else a
              for i, a in enumerate(np.asarray(a) for a in inputs)]
    out = np.empty((padded, *out_shape[1:]), dtype)
    queue = cl.CommandQueue(context)
    buffers = [input_buffer(context, np.ascontiguousarray(a, dtype)) for a in inputs]
    out_buf = cl.Buffer(context, cl.mem_flags.WRITE_ONLY, out.nbytes)
    kernel(program, name)(queue, (padded // lanes,), (group,), *buffers, *scalars, out_buf)
    cl.enqueue_copy(queue, out, out_buf)
    queue.finish()
    return out[:count].astype(np.float64)
