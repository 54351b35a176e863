"""A surface's view settings, read and checked: the camera with the clip centre and radius, the
`Effects` a program is written for, the `Shading` it renders with, and the root tolerance.

Each setting is a `Scene.render` override, else the ``.eq`` file's value (at the parameters'
values: view settings may follow parameters), else algcl's default (`DEFAULTS`). Every mistake is
one line naming the setting; `check_file` names the file setting at fault with its file:line:col.

>>> from algcl.parse import parse_source
>>> settings = ViewSettings(parse_source("view clip = 2\\nx^2 + y^2 + z^2 = 1"), 3, {"aa": 2})
>>> camera, centre, radius = settings.camera(64, 48)
>>> radius, settings.effects_and_shading(camera)[0].aa, settings.tolerance("double") > 0
(2.0, 2, True)
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .camera import Camera, embedded, explicit, framing_eye, length, look_at, orthonormal_basis
from .errors import AlgclError
from .params import declared_defaults
from .parse import SurfaceSource
from .program import CLIP_SHAPES, DEFAULT_TOLERANCE, MODES, Effects, solver_for
from .render import Shading

DEFAULTS = {
    "fov": 30.0, "projection": "perspective", "clip": 3.0, "front": (0.95, 0.66, 0.28),
    "back": (0.32, 0.56, 0.92), "background": (0.1, 0.1, 0.12), "ambient": 0.12, "specular": 0.35,
    "shininess": 40.0, "solver": "auto", "precision": None, "tolerance": None,
    # effects (algcl.render.Effects); these defaults are a plain render
    "shadows": "off", "reflectivity": (0.0, 0.0), "bounces": 2, "opacity": (1.0, 1.0), "layers": 4,
    "clip_shape": "sphere", "box": None, "clip_surface": "off", "clip_colour": (0.8, 0.85, 0.9),
    "clip_opacity": 0.15, "aa": 1, "curve_colour": (0.05, 0.05, 0.05), "curve_width": 1.5,
    "mode": "shaded",
}
VIEW_OVERRIDES = ("eye", "look", "up", "fov", "projection", "clip", "center", "front", "back",
                  "background", "ambient", "specular", "shininess", "extent", "lights",
                  "flat_point", "flat_basis", "R", "U", "V", "E", "D",
                  "shadows", "reflectivity", "bounces", "opacity", "layers", "clip_shape", "box",
                  "clip_surface", "clip_colour", "clip_opacity", "cuts", "aa", "curves", "curve_colour",
                  "curve_width", "mode")
# Sane limits on the compile-time counts: each light, plane, bounce, layer or sample costs every ray.
MAX_LIGHTS, MAX_PLANES, MAX_BOUNCES, MAX_LAYERS, MAX_AA = 8, 8, 8, 16, 16
# The Blinn-Phong exponent: the kernel raises to it as an int (kernels/shade.cl's pow_int).
MAX_SHININESS = 10000


@dataclass(frozen=True)
class ViewSettings:
    """The view settings of one render of *source*, a surface in *dimension* coordinates, with
    *overrides* (`Scene.render`'s keywords; ``overrides["params"]`` gives parameter values over
    the declared defaults). The file's settings named in *ignored* read as not set: `check_file`
    finds the setting at fault as the one whose default makes the checks pass.

    >>> from algcl.parse import parse_source
    >>> source = parse_source("param r = 1\\nview clip = 2 r\\nx^2 + y^2 + z^2 = r^2")
    >>> [ViewSettings(source, 3, o).get("clip") for o in ({}, {"params": {"r": 2}}, {"clip": 5})]
    [(2.0,), (4.0,), 5]
    >>> ViewSettings(source, 3, ignored=frozenset({"clip"})).get("clip")  # algcl's default
    3.0
    """

    source: SurfaceSource
    dimension: int
    overrides: Mapping = field(default_factory=dict)
    ignored: frozenset[str] = frozenset()

    def get(self, key: str) -> Any:
        """One setting: the override as given, else the file's value (a tuple of numbers, or a
        word), else `DEFAULTS`'s (None for the settings without a default, such as ``eye``)."""
        if self.overrides.get(key) is not None:
            return self.overrides[key]
        if key in self.source.view and key not in self.ignored:
            values = {**declared_defaults(self.source), **(self.overrides.get("params") or {})}
            return self.source.view[key].value_at(self.source, values)
        return DEFAULTS.get(key)

    def camera(self, width: int, height: int) -> tuple[Camera, np.ndarray, float]:
        """The camera, clip centre and clip radius for an image of this size.

        The paper's camera when R, U, V and E or D are set; otherwise a look-at camera (eye, look,
        up, fov) inside the 3-flat through ``flat_point`` spanned by ``flat_basis`` (default: the
        flat of the first three coordinates through the origin; for 3 coordinates, the space)."""
        n = self.dimension
        if n < 3:
            raise AlgclError(f"rendering needs at least 3 coordinates; this surface has {n} "
                             "(Scene.intersect works in any dimension)")
        get = lambda k, default=None: _given(self.get(k), default)  # noqa: E731
        radius = float(np.ravel(get("clip"))[0])
        if not (radius > 0 and math.isfinite(radius)):
            raise AlgclError(f"the clip radius must be positive, not {radius:g}")
        if any(get(k) is not None for k in ("R", "U", "V")):
            if any(get(k) is None for k in ("R", "U", "V")):
                raise AlgclError("the paper's camera needs all of R, U and V (and E or D)")
            camera = explicit(*(self._vector(get(k), k) for k in "RUV"),
                              E=None if get("E") is None else self._vector(get("E"), "E"),
                              D=None if get("D") is None else self._vector(get("D"), "D"))
            centre = self._vector(get("center", np.zeros(n)), "center")
            return camera, centre, radius
        point = self._vector(get("flat_point", np.zeros(n)), "flat_point")
        basis = np.eye(n)[:3] if get("flat_basis") is None else orthonormal_basis(
            np.reshape(np.asarray(get("flat_basis"), float), (3, n)), "flat_basis vectors")
        centre = self._vector(get("center", point), "center")
        fov = float(np.ravel(get("fov"))[0])
        look = np.asarray(get("look", basis @ (centre - point)), float)
        eye = get("eye")
        framed = self._framed_radius(radius)
        eye = framing_eye(look, framed, fov) if eye is None else np.asarray(eye, float)
        half = get("extent")
        if half is None and get("projection") == "parallel":
            half = framed * 1.02
        flat_camera = look_at(eye, look, get("up", (0.0, 0.0, 1.0)), fov, width / height, get("projection"),
                              None if half is None else float(np.ravel(half)[0]))
        return embedded(flat_camera, point, basis), centre, radius

    def _framed_radius(self, radius: float) -> float:
        """The radius of the sphere a default camera frames: the clip sphere's, or for a clip box
        its bounding sphere's (half its diagonal). A malformed box frames the clip sphere; its
        error comes from `effects_and_shading`."""
        if self.get("clip_shape") != "box":
            return radius
        box = self.get("box")
        try:
            half = np.broadcast_to(np.ravel(np.asarray(radius if box is None else box, float)),
                                   (self.dimension,))
        except ValueError:
            return radius
        diagonal = length(half)
        return diagonal if math.isfinite(diagonal) and diagonal > 0 else radius

    def _vector(self, value, what: str) -> np.ndarray:
        v = np.asarray(value, float).ravel()
        if v.shape != (self.dimension,) or not np.isfinite(v).all():
            raise AlgclError(f"'{what}' must be {self.dimension} finite numbers, not {value!r}")
        return v

    def lights(self, camera: Camera) -> tuple[list, list]:
        """The directional and the point lights, each a list of (vector, rgb): the overrides', else
        the file's, else a key light and a fill light placed from the *camera*.

        >>> from algcl.parse import parse_source
        >>> settings = ViewSettings(parse_source("x^2 + y^2 + z^2 = 1"), 3, {"lights": [(0, 0, 1)]})
        >>> settings.lights(settings.camera(8, 8)[0])
        ([(array([0., 0., 1.]), (1.0, 1.0, 1.0))], [])
        """
        lights = self.overrides.get("lights")
        if lights is None and self.source.lights:
            values = {**declared_defaults(self.source), **(self.overrides.get("params") or {})}
            lights = [{s.kind: s.value_at(self.source, values),
                       "colour": None if s.colour is None else s.colour.value_at(self.source, values)}
                      for s in self.source.lights]
        if lights is None:
            # A key light above-left of the viewer and a dimmer fill from the right.
            f = camera.forward()
            up = np.asarray(camera.V) / length(camera.V)
            right = np.asarray(camera.U) / length(camera.U)
            return [(-f + 0.9 * up - 0.6 * right, (0.8,) * 3), (-f - 0.2 * up + 1.0 * right, (0.35,) * 3)], []
        if isinstance(lights, (str, bytes, dict)) or not hasattr(lights, "__len__"):
            raise AlgclError(f"lights must be a list of lights, not {lights!r}")
        if not 1 <= len(lights) <= MAX_LIGHTS:
            raise AlgclError(f"a scene has 1 to {MAX_LIGHTS} lights, not {len(lights)}")
        white = (1 / len(lights) ** 0.5,) * 3  # lights without a colour share the light of one
        found: dict[str, list] = {"dir": [], "point": []}
        for light in lights:
            if not isinstance(light, dict):
                light = {"dir": light}
            kinds = [k for k in light if k in found]
            if len(kinds) != 1 or set(light) - {"dir", "point", "colour"}:
                raise AlgclError(f"a light is a direction, or a dict with 'dir' or 'point' and perhaps "
                                 f"'colour', not {light!r}")
            kind = kinds[0]
            v = self._vector(light[kind], f"light {kind}")
            if kind == "dir" and not v.any():
                raise AlgclError("a light direction cannot be zero")
            colour = white if light.get("colour") is None else _numbers(light["colour"], 3, "light colour")
            found[kind].append((v, colour))
        return found["dir"], found["point"]

    def planes(self, key: str) -> list[tuple[float, ...]]:
        """The cut planes (``cuts``) or curve planes (``curves``): n (one value per coordinate), c.

        >>> from algcl.parse import parse_source
        >>> ViewSettings(parse_source("cut plane = 0, 0, 1, 0.5\\nx^2 + y^2 + z^2 = 1"), 3).planes("cuts")
        [(0.0, 0.0, 1.0, 0.5)]
        """
        planes = self.overrides.get(key)
        if planes is None:
            values = {**declared_defaults(self.source), **(self.overrides.get("params") or {})}
            planes = [s.value_at(self.source, values) for s in getattr(self.source, key)]
        what = "cut" if key == "cuts" else "curve"
        if isinstance(planes, (str, bytes)) or not hasattr(planes, "__len__"):
            raise AlgclError(f"{key} must be a list of at most {MAX_PLANES} planes (n, c for n.x = c), "
                             f"not {planes!r}")
        if len(planes) > MAX_PLANES:
            raise AlgclError(f"a scene has at most {MAX_PLANES} {what} planes, not {len(planes)}")
        n = self.dimension
        out = [_numbers(p, n + 1, f"a plane in {key} (n, c for n.x = c)") for p in planes]
        if any(not any(p[:n]) for p in out):
            raise AlgclError(f"a plane in {key} has a zero normal")
        return out

    def effects_and_shading(self, camera: Camera) -> tuple[Effects, Shading]:
        """What the program holds (compile-time) and what it renders with (kernel arguments)."""
        get = self.get
        number = lambda k: _numbers(get(k), 1, k)[0]  # noqa: E731
        dir_lights, point_lights = self.lights(camera)
        cuts, curves = self.planes("cuts"), self.planes("curves")
        reflectivity, opacity = _sides(get("reflectivity"), "reflectivity"), _sides(get("opacity"), "opacity")
        mode, clip = _word(get("mode"), MODES, "mode"), _word(get("clip_shape"), CLIP_SHAPES, "clip_shape")
        box = get("box")
        if box is not None:
            n = self.dimension
            box = (_numbers(box, 1, "box")[0],) * n if np.size(box) == 1 else _numbers(
                box, n, "box (half-widths, one per coordinate)")
            if not all(h > 0 for h in box):
                raise AlgclError(f"the box's half-widths must be positive, not {box}")
        curve_width = number("curve_width")
        if not curve_width > 0:
            raise AlgclError(f"the curve width must be a positive number of pixels, not {curve_width:g}")
        # An effect is on when its values call for it: reflections when a side reflects, layers
        # when a side is not opaque. Its counts are checked either way, and used only then.
        bounces = _whole(get("bounces"), 1, MAX_BOUNCES, "bounces")
        layers = _whole(get("layers"), 2, MAX_LAYERS, "layers")
        effects = Effects(
            dir_lights=len(dir_lights), point_lights=len(point_lights),
            shadows=_switch(get("shadows"), "shadows"),
            bounces=bounces if max(reflectivity) > 0 else 0,
            layers=layers if min(opacity) < 1 else 1,
            clip=clip, cut_planes=len(cuts), clip_surface=_switch(get("clip_surface"), "clip_surface"),
            aa=_whole(get("aa"), 1, MAX_AA, "aa"), curves=len(curves), mode=mode).normalised()
        colour = lambda k: _numbers(get(k), 3, k)  # noqa: E731
        shading = Shading(
            tuple((tuple(v), c) for v, c in dir_lights), colour("front"), colour("back"),
            colour("background"), number("ambient"), number("specular"),
            _whole(get("shininess"), 0, MAX_SHININESS, "shininess"),
            point_lights=tuple((tuple(v), c) for v, c in point_lights), reflectivity=reflectivity,
            opacity=opacity, clip_colour=colour("clip_colour"),
            clip_opacity=_fraction(number("clip_opacity"), "clip_opacity"),
            curve_colour=colour("curve_colour"), curve_width=curve_width, box=box,
            cut_planes=tuple(cuts), curves=tuple(curves))
        return effects, shading

    def tolerance(self, precision: str) -> float:
        """The root tolerance (relative to the clipped ray) for a render in *precision*."""
        tol = self.get("tolerance")
        tol = DEFAULT_TOLERANCE[precision] if tol is None else float(np.ravel(tol)[0])
        if not (0 < tol < 1):
            raise AlgclError(f"the tolerance must be between 0 and 1, not {tol:g}")
        return tol


def check_file(source: SurfaceSource, dimension: int, max_part_degree: int) -> None:
    """Refuse a view setting of the file that a render could not use, naming its place in the
    file, when the scene is made rather than at its first render. The settings are checked
    together, as a render uses them; on a failure, the setting whose default makes the checks pass
    is the one named.

    >>> from algcl.parse import parse_source
    >>> check_file(parse_source("view aa = 0\\nx^2 + y^2 + z^2 = 1", "s.eq"), 3, 2)
    Traceback (most recent call last):
    ...
    algcl.errors.EqError: s.eq:1:6: 'aa' must be a whole number from 1 to 16, not 0
    ...
    """
    _check_directives(source)
    if dimension < 3:  # no render; Scene.intersect takes no view settings
        return

    def check(ignored: frozenset[str]) -> None:
        settings = ViewSettings(source, dimension, {}, ignored)
        camera = settings.camera(64, 64)[0]
        settings.effects_and_shading(camera)
        settings.tolerance("double")
        solver_for(settings.get("solver"), max_part_degree)
        if settings.get("precision") not in (None, "float", "double"):
            raise AlgclError(f"unknown precision '{settings.get('precision')}' "
                             "(known: float, double)")

    try:
        check(frozenset())
    except AlgclError as exc:
        for key, setting in source.view.items():
            try:
                check(frozenset({key}))
            except AlgclError:
                continue
            raise source.error(str(exc), setting) from None
        # The paper's camera is whole or not at all (without U it lacks U, it is not mended):
        # where leaving all of it out passes, the fault is named at the last of its lines in the
        # file among those the message names (U and V; E and D), else at its last line.
        camera = {k: source.view[k] for k in PAPER_CAMERA if k in source.view}
        if camera:
            try:
                check(frozenset(PAPER_CAMERA))
            except AlgclError:
                raise exc from None
            words = set(re.findall(r"\b[A-Z]\b", str(exc)))
            named = [s for k, s in camera.items() if k in words] or list(camera.values())
            raise source.error(str(exc), max(named, key=lambda s: (s.line, s.col))) from None
        raise


# The paper's n-dimensional camera: image plane R + uU + vV, and an eye E or a direction D.
PAPER_CAMERA = ("R", "U", "V", "E", "D")


def _check_directives(source: SurfaceSource) -> None:
    """Refuse, at its place in the file, a view setting given twice (one would silently win), a
    light, cut or curve plane past the limit on their number, and a parameter's default outside
    its declared range."""
    from .parse import tokens_of

    first: dict[str, Any] = {}
    line: list = []
    for tok in tokens_of(source.text, source.filename):
        if tok.kind not in ("newline", "end"):
            line.append(tok)
            continue
        if len(line) >= 2 and line[0].text == "view" and line[0].kind == "name":
            key = line[1]
            if key.text in first:
                earlier = first[key.text]
                raise source.error(f"the view setting '{key.text}' is given twice (first at "
                                   f"{source.filename}:{earlier.line}:{earlier.col}); give it once", key)
            first[key.text] = key
        line = []
    for settings, limit, what in ((source.lights, MAX_LIGHTS, "lights"),
                                  (source.cuts, MAX_PLANES, "cut planes"),
                                  (source.curves, MAX_PLANES, "curve planes")):
        if len(settings) > limit:
            raise source.error(f"a scene has at most {limit} {what}; this is number {limit + 1}",
                               settings[limit])
    for p in source.params.values():
        if p.low is not None and not p.low <= p.default <= p.high:
            raise source.error(f"the default of '{p.name}', {p.default:g}, is outside its range "
                               f"[{p.low:g}, {p.high:g}]", p)


def _given(value, default):
    return default if value is None else value


# --- checking render settings: each mistake is one line naming the setting ---------------------
def _numbers(value, count: int, what: str) -> tuple[float, ...]:
    try:
        v = np.asarray(value, float).ravel()
    except (TypeError, ValueError):
        v = np.array([np.nan])
    if v.shape != (count,) or not np.isfinite(v).all():
        raise AlgclError(f"'{what}' must be {count} finite number(s), not {value!r}")
    return tuple(float(x) for x in v)


def _fraction(value: float, what: str) -> float:
    if not 0 <= value <= 1:
        raise AlgclError(f"'{what}' must be from 0 to 1, not {value:g}")
    return value


def _sides(value, what: str) -> tuple[float, float]:
    """A value per side (front, back); one value means both."""
    if np.size(value) == 1:
        value = np.ravel(value).tolist() * 2
    pair = _numbers(value, 2, f"{what} (front, back)")
    return (_fraction(pair[0], what), _fraction(pair[1], what))


def _whole(value, low: int, high: int, what: str) -> int:
    v = _numbers(value, 1, what)[0]
    if v != int(v) or not low <= v <= high:
        raise AlgclError(f"'{what}' must be a whole number from {low} to {high}, not {v:g}")
    return int(v)


def _word(value, known: tuple[str, ...], what: str) -> str:
    if value not in known:
        raise AlgclError(f"unknown {what} {value!r} (known: {', '.join(known)})")
    return value


def _switch(value, what: str) -> bool:
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if value in ("on", "off"):
        return value == "on"
    raise AlgclError(f"'{what}' is on or off (True or False), not {value!r}")
