"""A `Scene`: a parsed and compiled surface with its view, ready to `render` or `intersect`.

`load` and `parse` make one (`algcl.sources` finds a surface by name); its view settings are read
and checked by `algcl.view`, its parameters by `algcl.params`.

>>> scene = parse("x^2 + y^2 + z^2 = 1")
>>> img = scene.render(32, 32)
>>> bool(img.hits[16, 16]), bool(img.hits[0, 0])
(True, False)
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from . import device as devices
from . import write as write  # algcl.write sets Image.writer: the images a scene makes can be saved
from .camera import Camera
from .compiler import CompiledSurface, compile_surface
from .errors import AlgclError
from .image import Image
from .params import declared_defaults, parameter_value
from .parse import SurfaceSource, parse_source
from .program import (
    TILES,
    Effects,
    Program,
    build,
    device_has_double,
    lanes_for,
    platform_of,
    predicts,
    solver_for,
)
from .render import Shading, band_rows, primary_hits, render_pixels, run_per_item, srgb_encoder
from .sources import shipped_surfaces as shipped_surfaces
from .sources import source_at
from .view import DEFAULTS as DEFAULTS
from .view import VIEW_OVERRIDES, ViewSettings, check_file

# Whether renders predict their primary roots unless told (render(predict=...)): measured slower or
# no faster on this machine (docs/performance.md, "Predicted primary roots").
PREDICT_DEFAULT = False
RUN_OVERRIDES = ("params", "solver", "precision", "tolerance", "device", "progress", "lanes", "contract",
                 "stack_path", "predict")
# The highest degree (of P's largest irreducible factor, what a root finder sees) that float renders
# without visible loss: in docs/accuracy.md's figures float's image error is at most 0.02% of the
# pixels through degree 6 (Steiner, Kummer, the cusp, Barth's sextic), and 1.1% at degree 8
# (Endrass's octic), 4.6% at 12 (Chmutov's dodecic); Chmutov's 16-ic misses or gains 6.7% of its
# hits at 256x256. A float render above it warns.
FLOAT_TRUSTED_DEGREE = 6


def load(path: str | Path, coefficients: str = "auto") -> Scene:
    """The scene in an ``.eq`` file (a path, or the name of a shipped surface such as ``kummer``);
    *coefficients* is the compiler's coefficient form (`compile_surface`).

    >>> load("sphere").surface.degree
    2
    """
    return Scene(source_at(path), coefficients)


def parse(text: str, filename: str = "<text>") -> Scene:
    """The scene described by *text*, in the ``.eq`` format.

    >>> parse("x*y*z = 1").surface.degree
    3
    """
    return Scene(parse_source(text, filename))


class Scene:
    """A surface, its parameters and its view. Rendering never recompiles for new parameters,
    camera or lights: those are kernel arguments.

    >>> scene = Scene(parse_source("param r = 1 in [0.5, 2]\\nx^2 + y^2 + z^2 = r^2"))
    >>> scene.params, scene.surface.degree
    ({'r': 1.0}, 2)
    """

    def __init__(self, source: SurfaceSource, coefficients: str = "auto"):
        self.source = source
        self.surface: CompiledSurface = compile_surface(source, coefficients)
        check_file(source, self.surface.dimension, self.surface.max_part_degree)
        # Programs by (solver, precision, effects, lanes, platform), each keeping its text: a
        # frame of a small sweep takes less time than writing a program's text again.
        self._programs: dict[tuple, Program] = {}
        self._warned_float = False  # the float warning comes once a scene, not once a frame

    def __repr__(self) -> str:
        """One line: where the surface comes from, its degree, coordinates and parameters.

        >>> load("kummer-family")
        <algcl.Scene kummer-family: degree 4 in x, y, z; parameters: mu=1.3 in [0.8, 1.7]>
        >>> parse("x y z = 1")
        <algcl.Scene <text>: degree 3 in x, y, z; no parameters>
        """
        s = self.surface
        params = ", ".join(f"{p.name}={p.default:g}"
                           + (f" in [{p.low:g}, {p.high:g}]" if p.low is not None else "")
                           for p in self.source.params.values())
        return (f"<algcl.Scene {self.source.filename}: degree {s.degree} in "
                f"{', '.join(s.variables)}; {'parameters: ' + params if params else 'no parameters'}>")

    @property
    def params(self) -> dict[str, float]:
        """Each parameter's default value, in the order of declaration.

        >>> load("kummer-family").params
        {'mu': 1.3}
        """
        return declared_defaults(self.source)

    def view(self, key: str, overrides: dict | None = None) -> Any:
        """A view setting: an override, else the file's value (following the parameters' values in
        ``overrides["params"]``), else algcl's default (`algcl.view.ViewSettings.get`).

        >>> scene = parse("view fov = 20\\nx^2 + y^2 + z^2 = 1")
        >>> scene.view("fov"), scene.view("fov", {"fov": 50}), scene.view("clip")
        ((20.0,), 50, 3.0)
        """
        return self._view_settings(overrides).get(key)

    def _view_settings(self, overrides: dict | None) -> ViewSettings:
        return ViewSettings(self.source, self.surface.dimension, overrides or {})

    def _param_vector(self, params: dict | None) -> np.ndarray:
        values = self.params
        for name, value in (params or {}).items():
            if name not in values:
                known = ", ".join(values) or "none"
                raise AlgclError(f"unknown parameter '{name}' (this surface's parameters: {known})")
            value = parameter_value(name, value)
            p = self.source.params[name]
            if p.low is not None and not p.low <= value <= p.high:
                warnings.warn(f"parameter '{name}' = {value:g} is outside its declared range "
                              f"[{p.low:g}, {p.high:g}]; rendering anyway", stacklevel=3)
            values[name] = value
        return np.array(list(values.values()) or [0.0], dtype=np.float64)

    def _program(self, solver, precision, device, effects: Effects | None = None, lanes: int | None = 1,
                 contract: bool = True, stack_path: bool | None = None, confirm: bool = True):
        """The built program, its context, solver and precision; *lanes* rays per work-item (None:
        the device's choice); *contract*: whether the compiler may fuse multiply-adds; *stack_path*:
        the isolators' stacks of positions only (`Program`; None: on GPUs); *confirm*: intersect's
        roots sought again next to themselves (`Program`)."""
        context, program = self._program_for(solver, precision, device, effects, lanes, contract, stack_path,
                                             confirm)
        return context, build(context, program), program.solver, program.precision, program.lanes

    def _program_for(self, solver, precision, device, effects: Effects | None,
                     lanes: int | None, contract: bool = True,
                     stack_path: bool | None = None, confirm: bool = True) -> tuple[object, Program]:
        """The device's context and the `Program` for these choices, unbuilt."""
        context = devices.context_for(device)
        if precision is None:
            precision = "double" if device_has_double(context) else "float"
        elif precision == "double" and not device_has_double(context):
            name = context.devices[0].name.strip()
            raise AlgclError(f"the device '{name}' has no double precision; use --precision float")
        if lanes is None:
            lanes = lanes_for(context, precision)
        solver = solver_for(solver, self.surface.max_part_degree, precision)
        if not isinstance(contract, bool):
            raise AlgclError(f"contract must be True or False, not {contract!r}")
        if stack_path is None:
            stack_path = devices.is_gpu(context)
        elif not isinstance(stack_path, bool):
            raise AlgclError(f"stack_path must be True, False or None, not {stack_path!r}")
        if not isinstance(confirm, bool):
            raise AlgclError(f"confirm must be True or False, not {confirm!r}")
        key = (solver, precision, effects or Effects(), lanes, platform_of(context), contract, stack_path,
               confirm)
        if key not in self._programs:
            self._programs[key] = Program(precision, lanes, self.surface, solver, key[2], key[4],
                                          contract=contract, stack_path=stack_path, confirm=confirm)
        return context, self._programs[key]

    def render_program(self, **overrides) -> Program:
        """The program `render` builds with these *overrides* (the same settings: the file's view,
        effects, solver, precision and the device's packets), unbuilt; its ``text`` is what the
        device compiles.

        >>> print(load("sphere").render_program(shadows=True, lanes=1).describe())
        closed solver, double precision; effects: 2 directional lights, shadows
        """
        camera = self.camera(64, 64, overrides)[0]
        effects, _ = self._settings(camera, overrides)
        return self._program_for(self.view("solver", overrides), self.view("precision", overrides),
                                 overrides.get("device"), effects, overrides.get("lanes"),
                                 overrides.get("contract", True), overrides.get("stack_path"))[1]

    def camera(self, width: int, height: int,
               overrides: dict | None = None) -> tuple[Camera, np.ndarray, float]:
        """The camera, clip centre and clip radius for an image of this size.

        The paper's camera when R, U, V and E or D are set; otherwise a look-at camera (eye, look,
        up, fov) inside the 3-flat through ``flat_point`` spanned by ``flat_basis`` (default: the
        flat of the first three coordinates through the origin; for 3 coordinates, the space).

        >>> camera, centre, radius = load("sphere").camera(64, 64)
        >>> camera.perspective, centre.tolist(), radius
        (True, [0.0, 0.0, 0.0], 1.5)
        """
        return self._view_settings(overrides).camera(width, height)

    def _settings(self, camera: Camera, overrides: dict) -> tuple[Effects, Shading]:
        """What the program holds (compile-time) and what it renders with (kernel arguments); the
        effects predict primary roots (kernels/predict.cl) where ``predict`` (default
        `PREDICT_DEFAULT`) asks and the render can (`algcl.program.predicts`)."""
        effects, shading = self._view_settings(overrides).effects_and_shading(camera)
        predict = overrides.get("predict", PREDICT_DEFAULT)
        if not isinstance(predict, bool):
            raise AlgclError(f"predict must be True or False, not {predict!r}")
        if predict and predicts(self.surface, effects):
            effects = dataclasses.replace(effects, predict=True)
        return effects, shading

    def render(self, width: int = 512, height: int = 512, **overrides: Any) -> Image:
        """Render the surface; *overrides* replace view settings (``eye``, ``fov``, ``clip``, ...,
        the effects ``shadows``, ``aa``, ``mode``, ...: see docs/eq-format.md) or set ``params``
        (a dict), ``solver``, ``precision``, ``tolerance``, ``device``, ``progress``, ``lanes``,
        ``contract`` (False: no fused multiply-adds, as `intersect`), ``stack_path`` (as
        `intersect`) and ``predict`` (True: primary roots predicted from a coarse pass and proven,
        the same answers: kernels/predict.cl; default `PREDICT_DEFAULT`, off: no faster on this
        machine, docs/performance.md). ``lights``
        is a list of direction vectors or dicts such as ``{"point": (2, 0, 3), "colour": (1, 1, 1)}``;
        ``cuts`` and ``curves`` are lists of planes (n, c) meaning n.x = c.

        >>> load("sphere").render(16, 16, params={}).rgba.shape
        (16, 16, 4)
        """
        unknown = set(overrides) - set(VIEW_OVERRIDES) - set(RUN_OVERRIDES)
        if unknown:
            raise AlgclError(f"unknown render setting(s): {', '.join(sorted(unknown))} "
                             f"(known: {', '.join(VIEW_OVERRIDES + RUN_OVERRIDES)})")
        for value, what in ((width, "width"), (height, "height")):
            if not isinstance(value, (int, np.integer)) or not 1 <= value <= 32768:
                raise AlgclError(f"the image {what} must be a whole number from 1 to 32768, not {value!r}")
        params = self._param_vector(overrides.get("params"))
        camera, centre, radius = self.camera(width, height, overrides)
        effects, shading = self._settings(camera, overrides)
        context, program, solver, precision, lanes = self._program(
            self.view("solver", overrides), self.view("precision", overrides), overrides.get("device"),
            effects, overrides.get("lanes"), overrides.get("contract", True), overrides.get("stack_path"))
        tolerance = self._tolerance(overrides, precision)
        degree = self.surface.max_part_degree
        if precision == "float" and degree > FLOAT_TRUSTED_DEGREE and not self._warned_float:
            self._warned_float = True
            warnings.warn(f"float precision loses hits on a surface of degree {degree} (trusted up to "
                          f"degree {FLOAT_TRUSTED_DEGREE}: docs/accuracy.md); the picture may be "
                          "speckled: use double", stacklevel=2)
        dtype = np.float64 if precision == "double" else np.float32
        # A progress bar only where there is progress to show: a render of more than one band.
        samples = effects.aa ** 2
        progress = bool(overrides.get("progress")) and height > band_rows(width, TILES[lanes][1], samples)
        start = time.perf_counter()
        rgba, depth, normal = render_pixels(context, program, dtype, camera, centre, radius, shading,
                                            params, width, height, tolerance, progress, lanes, samples,
                                            effects.predict)
        elapsed = time.perf_counter() - start
        metadata = {
            "equation": self.source.text, "file": self.source.filename,
            "parameters": ", ".join(f"{k}={v:g}" for k, v in zip(self.surface.params, params)),
            "solver": solver, "precision": precision, "tolerance": f"{tolerance:g}",
            "device": context.devices[0].name.strip(), "render_seconds": f"{elapsed:.4f}",
            "effects": effects.describe(), "lanes": str(lanes), "predict": "on" if effects.predict else "off",
        }
        # A missed sample shows the background in the shaded mode, black in the others.
        background = shading.background if effects.mode == "shaded" else (0.0, 0.0, 0.0)
        return Image(rgba, depth, normal, metadata, tuple(background), srgb_encoder(context, program))

    def primary_hits(self, width: int = 512, height: int = 512,
                     **overrides: Any) -> tuple[np.ndarray, np.ndarray]:
        """Each pixel's first hit t along its primary ray, in the render's precision (not the
        picture's float32 distance), inf on a miss, and the stage that found it (0 a coarse pixel,
        1 a proven predicted hit, 2 the full solver after a failed proof, 3 the full solver with no
        prediction, 4 outside the clip region, 5 a proven predicted miss); with ``predict=False``
        the full solver everywhere.
        The render's *overrides*; only for a render that can predict (`algcl.program.predicts`).

        >>> t, stage = load("barth-sextic").primary_hits(16, 16)
        >>> t.shape, set(stage.ravel().tolist()) <= {0, 1, 2, 3, 4, 5}
        ((16, 16), True)
        """
        predict = overrides.pop("predict", True)
        if not isinstance(predict, bool):
            raise AlgclError(f"predict must be True or False, not {predict!r}")
        params = self._param_vector(overrides.get("params"))
        camera, centre, radius = self.camera(width, height, overrides)
        effects, shading = self._settings(camera, {**overrides, "predict": True})
        if not effects.predict:
            raise AlgclError("this render cannot predict its roots: it needs one factor, one ray a pixel "
                             "and a degree whose chord is one piece")
        context, program, _, precision, lanes = self._program(
            self.view("solver", overrides), self.view("precision", overrides), overrides.get("device"),
            effects, overrides.get("lanes"), overrides.get("contract", True))
        dtype = np.float64 if precision == "double" else np.float32
        return primary_hits(context, program, dtype, camera, centre, radius, shading, params, width, height,
                            self._tolerance(overrides, precision), lanes, predict)

    def sweep(self, name: str, values: Iterable[float], width: int = 256, height: int = 256, *,
              client: Any = None, **overrides: Any) -> list[Image]:
        """One frame per value of the parameter *name*, all from one built program; see
        `algcl.sweep.sweep` (a Dask ``client`` renders them on its cluster).

        >>> [f.metadata["sweep"] for f in load("kummer-family").sweep("mu", [1.0, 1.5], 8, 8)]
        ['mu=1', 'mu=1.5']
        """
        from .sweep import sweep

        return sweep(self, name, values, width, height, client=client, **overrides)

    def _tolerance(self, overrides: dict, precision: str) -> float:
        return self._view_settings(overrides).tolerance(precision)

    def intersect(self, origins: ArrayLike, directions: ArrayLike, *, tmin: float = 0.0,
                  tmax: float = math.inf, solver: str = "auto", precision: str = "double",
                  params: dict | None = None, tolerance: float | None = None, device: str | None = None,
                  lanes: int = 1, contract: bool = True, stack_path: bool | None = None,
                  confirm: bool = True) -> np.ndarray:
        """The first root t in (tmin, tmax] of P(o + t d) for each ray, ``inf`` where none.

        *origins* and *directions* have shape (N, n); directions are not normalised and no clip
        is applied. This runs the kernels' own first-hit code, *lanes* rays per work-item as a
        render's packets do (1, 2, 4, 8 or 16; None: the device's choice). *precision* "mixed"
        is float with the rays it cannot vouch for redone in double (`algcl.mixed`; in the
        device's packets, *lanes* ignored). *contract* False forbids the OpenCL compiler to fuse
        a * b + c into one rounding (it may by default, and implementations differ in where): every
        operation rounds as written, a little slower (docs/devices.md, "Portable kernels").
        *stack_path* True keeps the isolators' stacks as positions only, as on GPUs (None: the
        device's choice); the answers are the same bit for bit. *confirm* (the default) seeks each
        root again on a short segment about it, expanded there, and drops one that cannot be a root
        (docs/accuracy.md, "Each root is confirmed where it lies"): the t returned is where P
        vanishes within rounding on that segment, or inf; a ray closer to tangency than the
        precision resolves may report the closest approach.

        >>> load("sphere").intersect([[0, 0, -5]], [[0, 0, 1]]).round(12).tolist()
        [4.0]
        """
        o, d = self._rays(origins, "origins"), self._rays(directions, "directions")
        if o.shape != d.shape:
            raise AlgclError(f"origins {o.shape} and directions {d.shape} must have the same shape")
        if not (math.isfinite(tmin) and tmax > tmin):
            raise AlgclError(f"need a finite tmin below tmax, not ({tmin}, {tmax}]")
        if precision not in (None, "float", "double", "mixed"):
            raise AlgclError(f"unknown precision '{precision}' (known: float, double, mixed)")
        if precision == "mixed":  # float, and the rays it cannot vouch for again in double
            from .mixed import intersect

            return intersect(self, o, d, tmin=tmin, tmax=tmax, solver=solver, params=params,
                             tolerance=tolerance, device=device)
        context, program, _, precision, lanes = self._program(solver, precision, device, None, lanes,
                                                              contract, stack_path, confirm)
        tol = self._tolerance({"tolerance": tolerance}, precision)
        dtype = np.float64 if precision == "double" else np.float32
        if dtype is np.float32:
            _check_float_range(o, "origins")
            _check_float_range(d, "directions")
        return run_per_item(context, program, "intersect", dtype, [o, d, self._param_vector(params)],
                            [dtype(tmin), dtype(tmax), dtype(tol)], (len(o),), lanes, rows=2)

    def coefficients(self, origins: ArrayLike, directions: ArrayLike, *, part: int = 0,
                     precision: str = "double", params: dict | None = None,
                     device: str | None = None) -> np.ndarray:
        """The coefficients a_0..a_deg of f(o + t d) per ray, f being the irreducible factor *part*
        of P (most surfaces have just one: P itself), as the compiled kernel computes them.

        >>> load("sphere").coefficients([[0, 0, -5]], [[0, 0, 1]]).tolist()
        [[24.0, -10.0, 1.0]]
        """
        o, d = self._rays(origins, "origins"), self._rays(directions, "directions")
        context, program, _, precision, _ = self._program(None, precision, device)
        dtype = np.float64 if precision == "double" else np.float32
        if dtype is np.float32:
            _check_float_range(o, "origins")
            _check_float_range(d, "directions")
        a = run_per_item(context, program, "coefficients", dtype, [o, d, self._param_vector(params)],
                         [np.int32(self._part(part))], (len(o), self.surface.max_part_degree + 1))
        return a[:, :self.surface.part_degrees[part] + 1]

    def gradient(self, points: ArrayLike, *, part: int = 0, precision: str = "double",
                 params: dict | None = None, device: str | None = None) -> np.ndarray:
        """The gradient of P's factor *part* at each point (shape (N, n)), as the kernel computes it.

        >>> load("sphere").gradient([[1, 2, 3]]).tolist()
        [[2.0, 4.0, 6.0]]
        """
        x = self._rays(points, "points")
        context, program, _, precision, _ = self._program(None, precision, device)
        dtype = np.float64 if precision == "double" else np.float32
        if dtype is np.float32:
            _check_float_range(x, "points")
        return run_per_item(context, program, "gradient", dtype, [x, self._param_vector(params)],
                            [np.int32(self._part(part))], x.shape)

    def _part(self, part: int) -> int:
        if not 0 <= part < len(self.surface.part_degrees):
            raise AlgclError(f"this surface has {len(self.surface.part_degrees)} factor(s); no part {part}")
        return part

    def _rays(self, values: ArrayLike, what: str) -> np.ndarray:
        """*values* as an (N, n) array of finite floats, or an error naming *what* and, for a value
        that is not finite (which the kernels would turn into a silent ``inf``), the first bad row."""
        n = self.surface.dimension
        try:
            a = np.asarray(values, np.float64)
        except (TypeError, ValueError):
            raise AlgclError(f"{what}: expected an array of numbers of shape (N, {n})") from None
        if a.size == 0:
            return np.zeros((0, n))
        if a.ndim != 2 or a.shape[1] != n:
            raise AlgclError(f"{what}: expected an array of shape (N, {n}), got {a.shape}")
        bad = ~np.isfinite(a)
        if bad.any():
            raise _bad_row(a, bad, what, "is not finite", "every value must be a finite number")
        return a


def _check_float_range(a: np.ndarray, what: str) -> None:
    """A finite double past float's range would become inf unnoticed in a float kernel."""
    big = np.abs(a) > np.finfo(np.float32).max
    if big.any():
        raise _bad_row(a, big, what, "is too large for float precision", "use precision='double'")


def _bad_row(a: np.ndarray, bad: np.ndarray, what: str, problem: str, advice: str) -> AlgclError:
    """The error naming the first row of *a* with a *bad* value."""
    i = int(np.flatnonzero(bad.any(axis=1))[0])
    row = ", ".join(f"{x:g}" for x in a[i])
    return AlgclError(f"{what}[{i}] = [{row}] {problem} (row {i} of {len(a)}, the first such); {advice}")
