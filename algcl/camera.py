"""The camera: the paper's image plane R + uU + vV, with an eye point E (perspective) or a common
direction D (parallel projection), in any number of dimensions. u and v run over [-1, 1] across the
image. The rays of an image span a 3-flat; its orthonormal `basis` is where shading happens (for a
slice of a hypersurface, the 3-D surface it is) and gives the coordinates of the normals written out.

>>> cam = look_at(eye=(0, -5, 0), look=(0, 0, 0), up=(0, 0, 1), fov=40, aspect=1.0)
>>> cam.perspective, cam.E
(True, (0.0, -5.0, 0.0))
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .errors import AlgclError


@dataclass(frozen=True)
class Camera:
    """The image plane R + uU + vV (u, v in [-1, 1]) and the rays through it: from the eye E when
    *perspective*, else along D; *basis* spans the 3-flat the rays lie in.

    >>> explicit(R=(0, 0, 0), U=(1, 0, 0), V=(0, 1, 0), D=(0, 0, 2)).forward().tolist()
    [0.0, 0.0, 1.0]
    """

    R: tuple[float, ...]  # a point on the image plane
    U: tuple[float, ...]  # half the image's width, as a vector in the plane
    V: tuple[float, ...]  # half the image's height, orthogonal to U
    E: tuple[float, ...]  # the eye (perspective)
    D: tuple[float, ...]  # the common ray direction (parallel)
    perspective: bool
    basis: tuple[tuple[float, ...], ...]  # orthonormal basis of the 3-flat the rays span

    def forward(self) -> np.ndarray:
        """The unit vector along the view's centre ray."""
        f = np.subtract(self.R, self.E) if self.perspective else np.asarray(self.D, float)
        return f / length(f)


def length(v) -> float:
    """The Euclidean length of *v*; inf, without numpy's warning, where it overflows a double (the
    callers refuse or replace a length that is not finite).

    >>> length([3, 4]), length([1e200, 1e200])
    (5.0, inf)
    """
    with np.errstate(over="ignore"):
        return float(np.linalg.norm(v))


def _unit(v, what: str, zero: str = "") -> np.ndarray:
    """*v* over its length; an error naming *what* (and *zero*, what a zero vector means) where it has
    no direction or its length overflows a double."""
    v = np.asarray(v, dtype=float)
    n = length(v)
    if np.isfinite(v).all() and n == math.inf:
        raise AlgclError(f"the camera's {what} is too long: its length overflows a double")
    if not (n > 0 and math.isfinite(n)):
        named = f"{what} ({zero})" if zero else what
        raise AlgclError(f"the camera's {named} has no direction (it is zero or not finite)")
    return v / n


def look_at(eye: ArrayLike, look: ArrayLike, up: ArrayLike, fov: float, aspect: float,
            projection: str = "perspective", half_height: float | None = None) -> Camera:
    """A camera at *eye* looking at *look*; *fov* is the vertical field of view in degrees and
    *half_height* the half-height of a parallel view (default: what *fov* shows at *look*).

    >>> cam = look_at((0, -5, 0), (0, 0, 0), (0, 0, 1), fov=90, aspect=2.0)
    >>> [np.round(v, 9).tolist() for v in (cam.R, cam.U, cam.V)]  # tan(45 degrees) = 1
    [[0.0, -4.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    """
    eye, look = np.asarray(eye, float), np.asarray(look, float)
    if len(eye) != 3:
        raise AlgclError(f"the look-at camera needs 3 coordinates, not {len(eye)}")
    for value, what in ((look, "look"), (eye, "eye"), (up, "up")):  # a framed eye follows look
        if not np.isfinite(np.asarray(value, float)).all():
            shown = ", ".join(f"{x:g}" for x in np.ravel(np.asarray(value, float)))
            raise AlgclError(f"the camera's {what} must be finite, not ({shown})")
    f = _unit(look - eye, "view direction", "eye and look are the same point")
    up = _unit(up, "up vector")
    v = up - f * (up @ f)
    if length(v) < 1e-9:
        raise AlgclError("the camera's up vector is parallel to its view direction")
    v /= length(v)
    right = np.cross(f, v)
    _check_fov(fov)
    if projection not in ("perspective", "parallel"):
        raise AlgclError(f"unknown projection '{projection}' (known: perspective, parallel)")
    tangent = math.tan(math.radians(fov) / 2)
    if projection == "perspective":
        R, h = eye + f, tangent
    else:
        R, h = eye, half_height if half_height is not None else tangent * length(look - eye)
    return Camera(_tuple(R), _tuple(right * h * aspect), _tuple(v * h), _tuple(eye), _tuple(f),
                  projection == "perspective", tuple(_tuple(r) for r in np.eye(3)))


def _tuple(a) -> tuple[float, ...]:
    return tuple(float(x) for x in a)


def orthonormal_basis(vectors: ArrayLike, what: str) -> np.ndarray:
    """Gram-Schmidt on the rows of *vectors*; an error names *what* if they are dependent.

    >>> orthonormal_basis([[2, 0, 0], [1, 3, 0]], "vectors").tolist()
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    """
    out: list[np.ndarray] = []
    for v in np.asarray(vectors, float):
        for b in out:
            v = v - (v @ b) * b
        norm = length(v)
        if not norm > 1e-9 * max(1.0, float(np.abs(vectors).max())):
            raise AlgclError(f"the {what} do not span a 3-flat (they are linearly dependent)")
        out.append(v / norm)
    return np.array(out)


def embedded(camera: Camera, point: ArrayLike, basis: ArrayLike) -> Camera:
    """A 3-D *camera* placed in the 3-flat through *point* with orthonormal *basis* (3 x n).

    >>> cam = embedded(look_at((0, -5, 0), (0, 0, 0), (0, 0, 1), 40, 1.0), (0, 0, 0, 0.5), np.eye(4)[:3])
    >>> cam.E
    (0.0, -5.0, 0.0, 0.5)
    """
    point, basis = np.asarray(point, float), np.asarray(basis, float)
    to_point = lambda p: _tuple(point + np.asarray(p) @ basis)  # noqa: E731
    to_vector = lambda v: _tuple(np.asarray(v) @ basis)  # noqa: E731
    return Camera(to_point(camera.R), to_vector(camera.U), to_vector(camera.V), to_point(camera.E),
                  to_vector(camera.D), camera.perspective, tuple(_tuple(b) for b in basis))


def explicit(R: ArrayLike, U: ArrayLike, V: ArrayLike, E: ArrayLike | None = None,
             D: ArrayLike | None = None) -> Camera:
    """The paper's camera in n dimensions: image plane R + uU + vV (U orthogonal to V, u and v in
    [-1, 1]), rays through the eye E (perspective) or along D (parallel): give one of E and D.

    >>> explicit(R=(0, 0, 0, 1), U=(1, 0, 0, 0), V=(0, 1, 0, 0), E=(0, 0, -5, 1)).perspective
    True
    """
    R, U, V = (np.asarray(a, float) for a in (R, U, V))
    if (E is None) == (D is None):
        raise AlgclError("the camera needs exactly one of E (perspective) and D (parallel)")
    for name, vec in (("U", U), ("V", V)):
        if not length(vec) > 0:
            raise AlgclError(f"the camera's {name} is zero")
    if abs(U @ V) > 1e-9 * length(U) * length(V):
        raise AlgclError("the camera's U and V must be orthogonal (U.V = %g)" % (U @ V))
    n = len(R)
    E_ = np.asarray(E if E is not None else np.zeros(n), float)
    D_ = np.asarray(D if D is not None else np.zeros(n), float)
    third = R - E_ if E is not None else D_
    basis = orthonormal_basis([U, V, third], "camera's U, V and view direction")
    return Camera(_tuple(R), _tuple(U), _tuple(V), _tuple(E_), _tuple(D_), E is not None,
                  tuple(_tuple(b) for b in basis))


def _check_fov(fov: float) -> None:
    # Below 1e-6 degrees the eye would sit farther than doubles can place it from the clip sphere.
    if not 1e-6 <= fov < 180:
        raise AlgclError(f"the field of view must be between 0 and 180 degrees, not {fov:g}")


def framing_eye(centre: ArrayLike, radius: float, fov: float,
                direction: ArrayLike = (1.0, -1.6, 0.9)) -> np.ndarray:
    """An eye point from which the clip sphere fills the view (vertical fov, degrees), seen from
    *direction*.

    >>> framing_eye((0, 0, 0), 1.0, 60, direction=(0, 0, 1)).round(9).tolist()  # 1 / sin(30 deg), 2% more
    [0.0, 0.0, 2.04]
    """
    _check_fov(fov)
    distance = radius / math.sin(math.radians(fov) / 2) * 1.02
    return np.asarray(centre, float) + _unit(direction, "framing direction") * distance
