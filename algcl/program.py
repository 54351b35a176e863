"""Stage 3 (solve): what an OpenCL program holds, its text and its build.

A `Program` is a frozen description: the precision, the rays per work-item (LANES), the compiled
surface and the root finder for each degree of its factors, the render `Effects` and the platform
it is built for. From it come the ``#define`` lines, the build options (`PLATFORMS`), the kernel
files included, in order, and the solver copies, each specialised by macros: around a copy DEG is
its degree and ``SOLVER_FN(name)`` pastes the degree onto every name the solver file defines
(``kernels/solver.h``), so a program can hold one copy per degree. The text is never edited after
it is read: effect code is kept or dropped by ``#if SWITCH`` blocks on the defines, and a kernel
file is included only when the program uses it.

The program, in order: the defines; ``common.cl`` (the working precision), ``lanes.cl`` (the lane
types), ``maths.cl``, ``polynomial.cl``, ``lane_stack.cl``; the compiled surface; the solver copies;
the generated dispatch over the surface's factors; ``trace.cl`` (the first hit along a ray, the
``intersect`` kernel); the render pieces the effects need (`Effects.pieces`); further kernel files
(``mixed.cl``) and a caller's own entry text (a test's or a benchmark's kernel).

>>> from algcl.parse import parse_source
>>> from algcl.compiler import compile_surface
>>> program = Program("double", surface=compile_surface(parse_source("x^2+y^2+z^2-1")), solver="closed")
>>> program.defines()["MAXDEG"], program.solver_degrees(), program.files()[5:9]
(2, [2], ['solver.h', 'solve_bernstein', 'solver.h', 'solve_closed'])
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
import warnings
from dataclasses import dataclass, field
from functools import cached_property
from importlib import resources

from .compiler import MAX_DEGREE, CompiledSurface
from .errors import AlgclError
from .host import processor_identity

PRECISIONS = ("float", "double")
DEFAULT_TOLERANCE = {"float": 1e-6, "double": 1e-12}
MODES = ("shaded", "depth", "normals", "mask")
CLIP_SHAPES = ("sphere", "box", "none")
# The render pieces (kernels/*.cl), in program order; which of them a program holds: Effects.pieces.
PIECES = ("secondary", "scene", "clip", "shade", "layers", "mirror", "render", "predict", "encode")
# Rays per work-item -> the tile of pixels (columns, rows) they cover: neighbouring rays of a packet
# meet similar intervals and roots, so lanes stay in step (kernels/lanes.cl).
TILES = {1: (1, 1), 2: (2, 1), 4: (2, 2), 8: (4, 2), 16: (4, 4)}
# The coarse grid of a predicted render, in pixels (kernels/predict.cl's COARSE_STEP).
COARSE_STEP = 4
# The kernel files every program starts with, in order.
LAYERS = ("common", "lanes", "maths", "polynomial", "lane_stack")
# Work-items a work-group holds: at most MAX_GROUP_ITEMS, and no more than keep the group's isolator
# stacks (`Program.private_bytes`) within WORK_GROUP_BYTES. PoCL 7.1's CPU device crashes on a group
# whose items hold much more (Kummer in packets of 16 doubles at 1024 items a group; Chmutov's
# 16-ic at 64); a GPU spills past its registers long before.
WORK_GROUP_BYTES = 1 << 20
MAX_GROUP_ITEMS = 64
BISECTION_LEVELS = {"float": 23, "double": 52}  # common.cl's MAXDEPTH


@dataclass(frozen=True)
class Platform:
    """How programs are built for one OpenCL implementation: the build options and the switches
    of the kernels (``#define NAME value``) that hold for it, whatever the program."""

    options: tuple[str, ...] = ()
    defines: tuple[tuple[str, int], ...] = ()
    # Settings the implementation reads from the environment when it compiles: set by `build`
    # (whatever the process had), and each named in the program's text as ENV_<name> so that a
    # binary or kernel cached under other settings is never reused.
    environment: tuple[tuple[str, int], ...] = ()
    # Rays a work-item traces by default on a CPU device (`lanes_for`): 0 for the device's preferred
    # vector width for the precision; k > 0 for k times its native vector width.
    native_lanes: int = 0


# Per platform, in one table. ELEMENTWISE_BUILTINS (kernels/maths.cl): PoCL's fabs, fmin, fmax,
# isfinite and isinf are library calls; clang's element-wise builtins give the same results as
# instructions. Other implementations inline their own builtins.
# POCL_FORCE_PARALLEL_OUTER_LOOP 0: PoCL (4.0 and later; on by default) adds barriers to the loops of a
# kernel without barriers whose trip count its uniformity analysis takes to be the same in every
# work-item of a group, so that the group runs them in step. It takes the isolators' `while
# (ANY(active))` loops in packets for such loops, and a work-item whose search ends first then ends
# the others' too: PoCL 7.1 (LLVM 19) returned no root for rays whose packet shared a work-group
# with a packet of rays from inside a sphere (tests/test_packets.py). Off, each work-item runs its
# own loops; PoCL 3.0's frames take the same time either way.
PLATFORMS = {
    "pocl": Platform(defines=(("ELEMENTWISE_BUILTINS", 1),),
                     environment=(("POCL_FORCE_PARALLEL_OUTER_LOOP", 0),)),
    # Intel's CPU runtime prefers a vector width of 1 (it vectorises across work-items itself), but
    # the packets' lane-synchronous loops run faster as its explicit vectors: twice the native width,
    # at most 16 (16 doubles or floats on AVX-512, 8 doubles and 16 floats on AVX2). The widths side
    # by side: docs/performance.md, "Lanes on Intel's CPU runtime". Intel's compilers inline any(),
    # which then tests a packet's masks (ANY_BUILTIN, kernels/lanes.cl).
    "intel": Platform(native_lanes=2, defines=(("ANY_BUILTIN", 1),)),
    "nvidia": Platform(),
    "other": Platform(),
    "c++": Platform(),  # the host's C++ compiler: algcl.opcount counts a solver's operations
}
# Solvers whose programs compute the surface's coefficients with every operation rounded as written,
# whatever *contract* allows elsewhere, so that the coefficients are the same on every implementation.
# Yuksel's derivative chain at degree 16 depends on their last bits: with Intel's CPU runtime fusing
# the coefficient code it takes a later root or none on some of tests/test_certified.py's Chmutov-16
# rays, though fused and unfused coefficients are equally close to the exact ones (docs/devices.md,
# "Portable kernels"; why the chain is that sensitive is not known).
UNFUSED_COEFFICIENTS = ("yuksel",)
# Float programs: unsuffixed constants are float, so that no double arithmetic creeps in.
PRECISION_OPTIONS = {"float": ("-cl-single-precision-constant",), "double": ()}


def host_define() -> str:
    """The build option that names the host processor (`algcl.host.processor_identity`). No kernel
    reads it: it makes every cache of a built program, which all hash the options, one per
    processor.

    >>> host_define().startswith("-DALGCL_HOST_")
    True
    """
    return f"-DALGCL_HOST_{processor_identity()}"


def platform_of(context) -> str:
    """The `PLATFORMS` key of the context's OpenCL implementation.

    >>> class P: name = "Portable Computing Language"
    >>> class D: platform = P()
    >>> class C: devices = [D()]
    >>> platform_of(C())
    'pocl'
    """
    name = context.devices[0].platform.name.lower()
    for key, words in (("pocl", ("portable computing language", "pocl")), ("intel", ("intel",)),
                       ("nvidia", ("nvidia",))):
        if any(w in name for w in words):
            return key
    return "other"


def kernel_text(name: str) -> str:
    """The text of ``kernels/<name>`` (``.cl`` when no suffix is given) as installed with the package."""
    return resources.files("algcl.kernels").joinpath(name if "." in name else f"{name}.cl").read_text()


_SOLVER_LINE = re.compile(r"// algcl solver: max degree (\d+)(?:; falls back on ([\w-]+))?\s*")


def _solver_lines() -> dict[str, tuple[int, str | None]]:
    """Each solver file's first line (kernels/solver.h): its highest degree and its fallback."""
    found = {}
    for f in resources.files("algcl.kernels").iterdir():
        if f.name.startswith("solve_") and f.name.endswith(".cl"):
            first = f.read_text().split("\n", 1)[0]
            m = _SOLVER_LINE.fullmatch(first)
            if m is None:
                raise AssertionError(f"{f.name} does not start with '// algcl solver: max degree N' "
                                     "(and perhaps '; falls back on NAME')")
            found[f.name[len("solve_"):-len(".cl")]] = (min(int(m.group(1)), MAX_DEGREE), m.group(2))
    return dict(sorted(found.items()))


_SOLVER_LINES = _solver_lines()
SOLVERS = {name: degree for name, (degree, _) in _SOLVER_LINES.items()}  # name -> highest degree


def solver_for(solver: str | None, degree: int, precision: str = "double") -> str:
    """The concrete solver that *solver* ("auto" or a name) means for factors up to this degree
    at this precision.

    >>> solver_for("auto", 4), solver_for("auto", 4, "float"), solver_for("auto", 6)
    ('closed', 'bernstein', 'bernstein')
    """
    if solver in (None, "auto"):
        # Every solver meets the certified suite's bars in double (docs/solvers.md), so there the
        # pick is the fastest in the render's packets (docs/performance.md): the closed forms up to
        # degree 4, the Bernstein isolator above. In float the cubic and quartic formulas lose
        # more accuracy than the isolators (docs/accuracy.md): the chain at degree 3, the Bernstein
        # isolator from degree 4.
        if degree <= 2 or (degree <= 4 and precision != "float"):
            return "closed"
        return "yuksel" if degree == 3 else "bernstein"
    if solver not in SOLVERS:
        raise AlgclError(f"unknown solver '{solver}' (known: auto, {', '.join(SOLVERS)})")
    if degree > SOLVERS[solver]:
        raise AlgclError(f"the {solver} solver handles degree <= {SOLVERS[solver]}, "
                         f"this surface has a factor of degree {degree}")
    return solver


def _is_cpu(device) -> bool:
    import pyopencl as cl

    return bool(device.type & cl.device_type.CPU)


def lanes_for(context, precision: str) -> int:
    """Rays per work-item for this device and precision: its preferred vector width (PoCL on AVX2:
    8 floats, 4 doubles; GPUs prefer 1, their work-items already are SIMD lanes), or a multiple of
    its native width on a CPU where its implementation's `PLATFORMS` row says so (Intel's CPU
    runtime: twice the native width); a `TILES` width, at most 16. ``ALGCL_LANES`` overrides the
    choice: a width, or ``preferred`` for the preferred vector width whatever the row says."""
    device = context.devices[0]
    double = precision == "double"
    setting = os.environ.get("ALGCL_LANES", "").strip().lower()
    if setting not in ("", "auto", "preferred"):
        if not (setting.isdigit() and int(setting) in TILES):
            raise AlgclError(f"ALGCL_LANES must be one of {', '.join(map(str, TILES))}, auto or preferred, "
                             f"not '{setting}'")
        return int(setting)
    factor = 0 if setting == "preferred" else PLATFORMS[platform_of(context)].native_lanes
    if factor and _is_cpu(device):
        width = factor * (device.native_vector_width_double if double else device.native_vector_width_float)
    else:
        width = device.preferred_vector_width_double if double else device.preferred_vector_width_float
    return max((w for w in TILES if w <= width), default=1)


def intersect_pieces(degree: int) -> int:
    """How many pieces the ``intersect`` kernel cuts a ray's interval into (kernels/trace.cl's
    first_hit_in_pieces): one up to degree 4, 4 x degree above. The count is the least that
    gives every simple first root to 1e-6 on the measured families (docs/accuracy.md: Barth's
    sextic from 300 and 10^4 units, T_12 and T_16 Chebyshev surfaces from radius 4, (0, inf]);
    quartics need no cut.

    >>> intersect_pieces(4), intersect_pieces(6)
    (1, 24)
    """
    return 1 if degree <= 4 else 4 * degree


def predicts(surface, effects: Effects) -> bool:
    """Whether a render of *surface* with *effects* can predict its primary roots
    (kernels/predict.cl): one factor, one piece a chord (`render_pieces`) and one ray a pixel.

    >>> from algcl import load
    >>> barth = load("barth-sextic").surface
    >>> predicts(barth, Effects()), predicts(barth, Effects(aa=2))
    (True, False)
    """
    return (surface is not None and effects.aa == 1 and len(surface.part_degrees) == 1
            and render_pieces(surface.max_part_degree) == 1)


def render_pieces(degree: int) -> int:
    """How many pieces a render's rays cut their clipped chords into (kernels/render.cl for
    primary rays, kernels/secondary.cl for rays from the surface; `intersect_pieces` for
    Scene.intersect): one up to degree 16, where the chord of the clip region is short enough;
    above, the chord's coefficients span more than the precision resolves (a flat face of
    x^24 + y^24 + z^24 = 1 seen face on, in one piece: docs/accuracy.md), four up to degree 24 and
    one a degree above.

    >>> render_pieces(16), render_pieces(24), render_pieces(36)
    (1, 4, 36)
    """
    return 1 if degree <= 16 else 4 if degree <= 24 else degree


@dataclass(frozen=True)
class Effects:
    """The compile-time choices of a render: which effects its program holds, and their counts.

    A plain scene (the default) has two directional lights, the clip sphere, one ray per pixel and
    Blinn-Phong shading, and its program holds nothing else: no shadow rays, no reflection or
    layer loops, no sampling loop, no clip box or planes, no curve code. Outside the shaded mode
    there is no shading at all, so the shading effects are dropped (`normalised`).

    >>> Effects().describe(), Effects(shadows=True, aa=3).describe()
    ('2 directional lights', '2 directional lights, shadows, 3x3 samples')
    """

    dir_lights: int = 2
    point_lights: int = 0
    shadows: bool = False
    bounces: int = 0  # mirror reflections followed per ray; 0: none
    layers: int = 1  # surface layers a ray sees through; 1: opaque
    clip: str = "sphere"  # or "box", "none"
    cut_planes: int = 0
    clip_surface: bool = False  # draw the clip region's boundary as a film
    aa: int = 1  # aa x aa samples per pixel
    curves: int = 0  # planes whose intersection curves with the surface are drawn
    mode: str = "shaded"  # or "depth", "normals", "mask"
    predict: bool = False  # primary roots predicted from a coarse pass and proven (kernels/predict.cl)

    def normalised(self) -> Effects:
        """The same render with nothing its mode does not use."""
        if self.mode == "shaded":
            return self
        return Effects(dir_lights=0, clip=self.clip, cut_planes=self.cut_planes, aa=self.aa, mode=self.mode,
                       predict=self.predict)

    @property
    def secondary_rays(self) -> bool:
        """Whether rays start on the surface (shadows, reflections, layers)."""
        return self.shadows or self.bounces > 0 or self.layers > 1

    def counts(self) -> dict[str, int]:
        return {"DIR_LIGHTS": self.dir_lights, "POINT_LIGHTS": self.point_lights, "BOUNCES": self.bounces,
                "LAYERS": self.layers, "CUT_PLANES": self.cut_planes, "CURVES": self.curves, "AA": self.aa}

    def switches(self) -> dict[str, bool]:
        """The ``#if NAME`` switches of the render pieces (a count's switch: whether it is not 0)."""
        return {**{name: n > 0 for name, n in self.counts().items() if name != "AA"},
                "SHADOWS": self.shadows, "REFLECTION": self.bounces > 0, "TRANSPARENCY": self.layers > 1,
                "SUPERSAMPLE": self.aa > 1, "CLIP_SURFACE": self.clip_surface,
                **{f"CLIP_{shape.upper()}": self.clip == shape for shape in CLIP_SHAPES},
                **{f"MODE_{mode.upper()}": self.mode == mode for mode in MODES}}

    def defines(self) -> dict[str, int]:
        """The ``#define`` lines of the render pieces: every count, and every switch as 0 or 1."""
        return {**self.counts(), **{k: int(v) for k, v in self.switches().items() if k not in self.counts()}}

    def pieces(self) -> list[str]:
        """The render pieces this program holds, in order."""
        used = {"secondary": self.secondary_rays, "shade": self.mode == "shaded", "layers": self.layers > 1,
                "mirror": self.bounces > 0, "predict": self.predict}
        return [name for name in PIECES if used.get(name, True)]

    def describe(self) -> str:
        """The effects in words, for the program's first line and the image metadata."""
        def count(n, what):
            return f"{n} {what}{'s' * (n != 1)}" if n else ""

        words = [count(self.dir_lights, "directional light"), count(self.point_lights, "point light"),
                 "shadows" * self.shadows, count(self.bounces, "bounce"),
                 count(self.layers, "layer") * (self.layers > 1),
                 f"clip {self.clip}" * (self.clip != "sphere"), count(self.cut_planes, "cut plane"),
                 "clip surface drawn" * self.clip_surface,
                 f"{self.aa}x{self.aa} samples" * (self.aa > 1), count(self.curves, "curve"),
                 f"{self.mode} mode" * (self.mode != "shaded")]
        return ", ".join(w for w in words if w) or "none"


@dataclass(frozen=True)
class Program:
    """One OpenCL program: at *precision*, tracing *lanes* rays per work-item, for *platform* (a
    `PLATFORMS` key).

    With a *surface*: its coefficients and gradient, *solver* (a name or "auto") at each degree of
    its factors (and one less where rays start on the surface), the dispatch over its factors,
    ``trace.cl`` and, unless *effects* is None, the render pieces of *effects*. Without a surface:
    copies of *solver* at *degrees* only, in *dimension* coordinates (a solver's own tests and
    benchmarks). *kernels* names further kernel files to append and *entry* is C text appended
    last (a test's or a benchmark's own kernel). With *contract* False the program forbids the
    compiler to fuse a * b + c into one rounding (``#pragma OPENCL FP_CONTRACT OFF``; OpenCL C
    allows fusing by default, and implementations differ in where they do it): every operation
    then rounds as written, on every implementation. With *stack_path* the isolators' stacks keep
    each waiting interval's position and level only, and rebuild its coefficients when it is
    searched (lane_stack.cl's STACK_PATH): the same answers bit for bit in a fraction of the
    private memory (`private_bytes`), for devices whose private memory is registers (GPUs). With
    *confirm* (the default) the ``intersect`` kernel seeks each root again on a short segment about
    it (kernels/trace.cl's first_hit_in_pieces; docs/accuracy.md).
    """

    precision: str = "double"
    lanes: int = 1
    surface: CompiledSurface | None = field(default=None, compare=False, hash=False)
    solver: str | None = "auto"
    effects: Effects | None = Effects()
    platform: str = "pocl"
    degrees: tuple[int, ...] = ()
    dimension: int = 3
    kernels: tuple[str, ...] = ()
    entry: str = ""
    contract: bool = True
    stack_path: bool = False
    confirm: bool = True

    def __post_init__(self):
        if self.precision not in PRECISIONS:
            raise AlgclError(f"unknown precision '{self.precision}' (known: {', '.join(PRECISIONS)})")
        if self.lanes not in TILES:
            raise AlgclError(f"cannot trace {self.lanes} rays per work-item "
                             f"(known: {', '.join(map(str, TILES))})")
        if self.platform not in PLATFORMS:
            raise AlgclError(f"unknown platform '{self.platform}' (known: {', '.join(PLATFORMS)})")

    @property
    def max_degree(self) -> int:
        return self.surface.max_part_degree if self.surface is not None else max(self.degrees, default=1)

    @cached_property
    def concrete_solver(self) -> str | None:
        """The solver's name, "auto" resolved for the highest degree it solves."""
        if self.solver is None:
            return None
        return solver_for(self.solver, self.max_degree, self.precision)

    def solver_degrees(self) -> list[int]:
        """The degrees the program holds a solver copy for."""
        if self.surface is None:
            return sorted(set(self.degrees))
        degrees = set(self.surface.part_degrees)
        if self.effects is not None and self.effects.secondary_rays:
            # A ray from the surface solves its own factor at one degree less.
            degrees |= {d - 1 for d in degrees if d > 1}
        return sorted(degrees)

    def defines(self) -> dict[str, int]:
        """The program's ``#define`` lines, name -> value (REAL_DOUBLE is defined without one
        for double)."""
        values: dict[str, int] = {"N": self.surface.dimension if self.surface is not None else self.dimension,
                                  "MAXDEG": self.max_degree}
        if self.surface is not None:
            values["NPARTS"] = len(self.surface.part_degrees)
            values["INTERSECT_PIECES"] = intersect_pieces(self.max_degree)
            values["RENDER_PIECES"] = render_pieces(self.max_degree)
        tile_x, tile_y = TILES[self.lanes]
        values |= {"LANES": self.lanes, "TILE_X": tile_x, "TILE_Y": tile_y}
        if self.surface is not None and self.effects is not None:
            values |= self.effects.defines()
        if self.stack_path:
            values["STACK_PATH"] = 1
        if self.surface is not None:
            values["INTERSECT_CONFIRM"] = int(self.confirm)
        values |= dict(PLATFORMS[self.platform].defines)
        values |= {f"ENV_{name}": value for name, value in PLATFORMS[self.platform].environment}
        return values

    def build_options(self) -> list[str]:
        """The options the program is built with: the platform's, the precision's and the host
        processor's define (`host_define`)."""
        return [*PLATFORMS[self.platform].options, *PRECISION_OPTIONS[self.precision], host_define()]

    def files(self) -> list[str]:
        """The kernel files the program includes, in order (solver files once per copy)."""
        names = list(LAYERS)
        if self.solver is not None:
            fallback = _SOLVER_LINES[self.concrete_solver][1]
            copy = [*(["solver.h", f"solve_{fallback}"] if fallback else []), "solver.h",
                    f"solve_{self.concrete_solver}"]
            names += copy * len(self.solver_degrees())
        if self.surface is not None:
            names.append("trace")
            if self.effects is not None:
                names += self.effects.pieces()
        return names + list(self.kernels)

    def describe(self) -> str:
        """The program in words: its first line."""
        words = [f"{self.concrete_solver} solver" if self.solver is not None else "no solver",
                 f"{self.precision} precision"]
        if self.lanes > 1:
            words[-1] += f"; {self.lanes} rays per work-item"
        if not self.contract:
            words[-1] += "; no fused multiply-adds"
        if self.surface is not None and self.effects is not None:
            words[-1] += f"; effects: {self.effects.describe()}"
        return ", ".join(words)

    @cached_property
    def text(self) -> str:
        """The whole program text (cached: a program of a high-degree surface is ~60 KB)."""
        return self.source()

    def source(self) -> str:
        """The whole program text."""
        defines = "".join(f"#define {name} {value}\n" for name, value in self.defines().items())
        head = f"/* algcl: {self.describe()} */\n" + ("#define REAL_DOUBLE\n" if self.precision == "double"
                                                      else "") + defines
        if not self.contract and self.platform != "c++":  # C++ (count_ops.hpp) counts, never fuses
            head += "#pragma OPENCL FP_CONTRACT OFF\n"
        parts = [head]
        if self.platform == "c++":
            parts[0] += f"#define COUNTED_TYPE {self.precision}\n"
            parts.append(kernel_text("count_ops.hpp"))
        parts += [kernel_text(name) for name in LAYERS]
        if self.surface is not None:
            code = self.surface.code
            if self.contract and self.concrete_solver in UNFUSED_COEFFICIENTS:
                code = f"#pragma OPENCL FP_CONTRACT OFF\n{code}\n#pragma OPENCL FP_CONTRACT ON\n"
            parts.append(code)
        if self.solver is not None:
            parts += [self._solver_copy(d) for d in self.solver_degrees()]
        if self.surface is not None:
            parts.append(_dispatch(self.surface.part_degrees))
            if self.effects is not None and self.effects.secondary_rays:
                parts.append(_next_root_dispatch(self.surface.part_degrees))
            parts.append(kernel_text("trace"))
            if self.effects is not None:
                parts += [kernel_text(name) for name in self.effects.pieces()]
        parts += [kernel_text(name) for name in self.kernels]
        if self.entry:
            parts.append(self.entry)
        return "\n\n".join(parts)

    def _solver_copy(self, degree: int) -> str:
        """The solver at one degree, its fallback before it: each file inside its macros."""
        solver = self.concrete_solver
        fallback = _SOLVER_LINES[solver][1]
        header = kernel_text("solver.h")
        text = f"#define DEG {degree}\n"
        if fallback:
            text += (f"#define SOLVER_FN(name) fallback_##name##_d{degree}\n{header}\n"
                     f"{kernel_text(f'solve_{fallback}')}\n#undef SOLVER_FN\n"
                     f"#define FALLBACK_FN(name) fallback_##name##_d{degree}\n")
        text += f"#define SOLVER_FN(name) name##_d{degree}\n{header}\n{kernel_text(f'solve_{solver}')}\n"
        text += "#undef SOLVER_FN\n" + ("#undef FALLBACK_FN\n" if fallback else "") + "#undef DEG\n"
        return text

    def private_bytes(self) -> int:
        """An estimate of one work-item's private memory: the isolator's pending intervals, MAXDEPTH
        deep (the packet's positions, widths and levels, and each lane's coefficients of every pending
        interval, or with `stack_path` of its first interval only), and a coefficient array per
        level of work, a lane. (descartes-fixed's stack a lane, of 64-bit integers, is about as large.)

        >>> Program("double", 4, solver="bernstein", degrees=(16,)).private_bytes()
        38576
        >>> Program("double", 4, solver="bernstein", degrees=(16,), stack_path=True).private_bytes()
        10832
        """
        n, size = self.max_degree + 1, 8 if self.precision == "double" else 4
        depth = BISECTION_LEVELS[self.precision]
        pending = depth * (2 * size + 4)
        coefficients = n * size if self.stack_path else depth * n * size
        return pending + (coefficients + n * n * size) * self.lanes

    def group_items(self) -> int:
        """Work-items a work-group of this program holds: a power of two (`WORK_GROUP_BYTES`).

        >>> Program("double", 16, solver="bernstein", degrees=(16,)).group_items()
        4
        """
        items = min(MAX_GROUP_ITEMS, max(1, WORK_GROUP_BYTES // self.private_bytes()))
        return 1 << (items.bit_length() - 1)

    def key(self) -> str:
        """A content hash of what is built: the text and the options."""
        return hashlib.sha256("\0".join([self.text, *self.build_options()]).encode()).hexdigest()


def _dispatch(degrees: list[int]) -> str:
    """C that runs every factor's solver and reports the nearest root, and picks a factor's
    gradient or coefficients by number."""
    roots = "\n".join(
        f"    {{ realW a[{d + 1}]; part{k}_coefficients(o, d, prm, a);\n"
        f"      realW s = first_root_d{d}(a, tol);\n"
        f"      const maskW nearer = s < best;\n"
        f"      best = SELECT(best, s, nearer); *part = SELECT(*part, (intW){k}, nearer); }}"
        for k, d in enumerate(degrees))
    if len(degrees) == 1:
        gradients = "    part0_gradient(x, prm, g);"
    else:  # in a packet, each factor that some lane hit
        gradients = "    realW gk[N];\n" + "\n".join(
            f"    if (ANY(part == {k})) {{\n        part{k}_gradient(x, prm, gk);\n"
            f"        for (int i = 0; i < N; ++i) g[i] = SELECT(g[i], gk[i], part == {k});\n    }}"
            for k in range(len(degrees)))
    coefficients = "\n".join(f"    case {k}: part{k}_coefficients(o, d, prm, a); return {deg};"
                              for k, deg in enumerate(degrees))
    return f"""\
/* The smallest s in (0, 1] where a factor of P(o + s d) vanishes, or NO_ROOT; *part says which. */
realW surface_first_root(const realW *o, const realW *d, __global const real *prm, real tol, intW *part)
{{
    realW best = NO_ROOT;
{roots}
    return best;
}}

void surface_gradient(intW part, const realW *x, __global const real *prm, realW *g)
{{
{gradients}
}}

/* Factor *part*'s coefficients in a[0..MAXDEG]; returns its degree. */
int surface_coefficients(int part, const realW *o, const realW *d, __global const real *prm, realW *a)
{{
    for (int k = 0; k <= MAXDEG; ++k) a[k] = 0;
    switch (part) {{
{coefficients}
    }}
    return 0;
}}
"""


def _next_root_dispatch(degrees: list[int]) -> str:
    """C for rays that start on the surface (secondary.cl): like surface_first_root, but the
    factor the ray starts on has its root at s = 0 divided out (a_0 dropped, the solver run on
    a_1..a_n at one degree less; a plane's quotient is a constant, without roots). In a packet the
    lanes start on their own factors: a factor's solver runs in full for the live lanes that do not
    start on it and deflated for those that do, every other lane given a polynomial without roots
    (only_in_lanes), so that no lane keeps a packet's search going for an answer thrown away."""
    def deflated(d):  # a plane's quotient has no roots: its lanes keep NO_ROOT
        return (f"      if (ANY(on)) {{ only_in_lanes(a + 1, {d - 1}, on, p); "
                f"s = SELECT(s, first_root_d{d - 1}(p, tol), on); }}\n") if d > 1 else ""

    roots = "\n".join(
        f"    {{ realW a[{d + 1}], p[{d + 1}], s = NO_ROOT; part{k}_coefficients(o, d, prm, a);\n"
        f"      const maskW on = live && from == {k}, full = live && !on;\n"
        f"      if (ANY(full)) {{ only_in_lanes(a, {d}, full, p); s = first_root_d{d}(p, tol); }}\n"
        f"{deflated(d)}"
        f"      const maskW nearer = s < best;\n"
        f"      best = SELECT(best, s, nearer); *part = SELECT(*part, (intW){k}, nearer); }}"
        for k, d in enumerate(degrees))
    return f"""\
/* The smallest s in (0, 1] where a factor of P(o + s d) vanishes, o being a point on factor `from`
 * (its root at s = 0 not counted), or NO_ROOT, in the lanes of `live`; *part says which factor. */
realW surface_next_root(const realW *o, const realW *d, __global const real *prm, real tol, intW from,
                        maskW live, intW *part)
{{
    realW best = NO_ROOT;
{roots}
    return best;
}}
"""


def device_has_double(context) -> bool:
    return bool(context.devices[0].double_fp_config)


_built: dict[tuple[int, str], tuple[object, object]] = {}  # (id(context), key) -> (context, program)
_group_items: dict[int, int] = {}  # id(built program) -> Program.group_items
_kernels: dict[int, dict] = {}


def compiler_output_wanted() -> bool:
    """Whether the OpenCL compiler's warnings reach the user: ALGCL_VERBOSE or pyopencl's own
    PYOPENCL_COMPILER_OUTPUT set to something other than 0."""
    return any(os.environ.get(name, "0") not in ("", "0")
               for name in ("ALGCL_VERBOSE", "PYOPENCL_COMPILER_OUTPUT"))


def built_programs() -> int:
    """How many programs this process has built (a program built again on the same context is
    not counted: it comes from memory).

    >>> isinstance(built_programs(), int)
    True
    """
    return len(_built)


def build(context, program: Program):
    """The built *program* on *context* (kept per context and content hash); a failed build saves
    the source and says where. The compiler's warnings are shown only when
    `compiler_output_wanted`.

    A one-device context's build is kept on disk too (`binary_key`, in algcl's cache: see
    `algcl.cache`), so a later process loads the binary instead of building the source; a binary
    that does not load is dropped and the source built instead. Where the compiler's output is
    wanted the source is built whatever the cache holds (a driver need not log a binary's build)."""
    import pyopencl as cl

    key = (id(context), program.key())
    if key not in _built:
        for name, value in PLATFORMS[program.platform].environment:
            os.environ[name] = str(value)
        options = program.build_options()
        with warnings.catch_warnings():
            if not compiler_output_wanted():
                warnings.simplefilter("ignore", cl.CompilerWarning)
            built = None if compiler_output_wanted() else _from_binary(context, program, options)
            if built is None:
                built = _from_source(context, program, options)
                _store_binary(context, program, options, built)
        _built[key] = (context, built)  # the context is held so that its id is not reused
        _group_items[id(built)] = program.group_items()
    return _built[key][1]


_build_counts = {"source": 0, "binary": 0, "binary_failed": 0, "source_uncached": 0}


def build_counts() -> dict[str, int]:
    """How this process's `build` calls got their programs: "source" (built from the text),
    "binary" (loaded from algcl's binary cache) and "binary_failed" (a cached binary that the
    device refused, the source built instead); "source_uncached" counts the source builds among
    them that went round pyopencl's cache (`_built_from_text`). A program found in memory counts in
    none.

    >>> sorted(build_counts())
    ['binary', 'binary_failed', 'source', 'source_uncached']
    """
    return dict(_build_counts)


def binary_key(context, program: Program, options: list[str]) -> str | None:
    """What a built program's binary is kept under: a hash of the program's content hash, the build
    options, the device's name, its driver and OpenCL versions, its platform's name and version, and
    algcl's version; None for a context of more than one device (not kept)."""
    if len(context.devices) != 1:
        return None
    from .version import __version__

    device = context.devices[0]
    fields = [program.key(), *options, device.name, device.driver_version, device.version,
              device.platform.name, device.platform.version, f"algcl {__version__}"]
    return hashlib.sha256("\0".join(f.strip() for f in fields).encode()).hexdigest()


def _from_source(context, program: Program, options: list[str]):
    """The program built from its text; a failed build saves the text and says where."""
    import pyopencl as cl

    try:
        built = _built_from_text(cl, context, program.text, options)
    except cl.Error as exc:
        fd, path = tempfile.mkstemp(prefix="algcl-failed-", suffix=".cl")
        with os.fdopen(fd, "w") as f:
            f.write(program.text)
        raise AlgclError(f"the OpenCL build failed; the source is saved at {path}\n{exc}") from None
    _build_counts["source"] += 1
    return built


def _built_from_text(cl, context, text: str, options: list[str]):
    """*text* built through pyopencl's cache of built programs, and without that cache where the
    cache fails: a binary there that the device refuses (another processor's, another version's),
    or a cache folder that cannot be used. A build from the text itself gives neither error below.
    pyopencl (2026.1) reports such a failure as follows:

    * ``PYOPENCL_CACHE_FAILURE_FATAL`` unset: a `KeyError` for it (its fallback reads the variable
      without a default);
    * set to an empty value: a warning, then its own build without the cache;
    * set to anything else: the failure itself, the device's ``INVALID_BINARY`` for a refused
      binary, which is built without the cache here too. A render needs a program, not the
      cache, so algcl does not treat that failure as fatal.

    A refused entry stays in pyopencl's cache. algcl's own binary cache keeps the new build for later
    processes."""
    try:
        return cl.Program(context, text).build(options=options)
    except KeyError as exc:
        if exc.args != ("PYOPENCL_CACHE_FAILURE_FATAL",):
            raise
    except cl.Error as exc:
        if getattr(exc, "code", None) != cl.status_code.INVALID_BINARY:
            raise
    _build_counts["source_uncached"] += 1
    return cl.Program(context, text).build(options=options, cache_dir=False)


def _from_binary(context, program: Program, options: list[str]):
    """The program built from its cached binary, or None where there is none or it does not load
    (the entry is then removed)."""
    import pyopencl as cl

    from . import cache

    key = binary_key(context, program, options)
    binary = None if key is None else cache.load_bytes("program", key)
    if binary is None:
        return None
    try:
        with cache.trying_bytes("program", key):
            built = cl.Program(context, context.devices, [binary]).build(options=options)
    except cl.Error:
        cache.discard_bytes("program", key)
        _build_counts["binary_failed"] += 1
        return None
    _build_counts["binary"] += 1
    return built


def _store_binary(context, program: Program, options: list[str], built) -> None:
    """Keep a source build's binary in algcl's cache (nothing where the device gives none)."""
    import pyopencl as cl

    from . import cache

    key = binary_key(context, program, options)
    if key is None or not cache.binaries_enabled():
        return
    try:
        binaries = built.get_info(cl.program_info.BINARIES)
    except cl.Error:
        return
    if len(binaries) == 1 and binaries[0]:
        cache.store_bytes("program", key, bytes(binaries[0]))


def group_items(built, name: str) -> int:
    """Work-items per work-group for kernel *name* of a program `build` made: its description's
    `Program.group_items`, within the kernel's own limit on its device (a power of two)."""
    import pyopencl as cl

    knl = kernel(built, name)
    device = built.get_info(cl.program_info.DEVICES)[0]
    limit = knl.get_work_group_info(cl.kernel_work_group_info.WORK_GROUP_SIZE, device)
    items = max(1, min(_group_items.get(id(built), 1), limit))
    return 1 << (items.bit_length() - 1)


def kernel(built, name: str):
    """The built program's kernel *name*, made once (each ``program.name`` lookup makes a new one)."""
    made = _kernels.setdefault(id(built), {})
    if name not in made:
        made[name] = getattr(built, name)
    return made[name]

