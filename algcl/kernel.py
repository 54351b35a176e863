"""Stage 3 (solve): assemble the OpenCL program for a surface and a root finder, and build it.

The program is plain text: a few ``#define`` lines, then ``kernels/common.cl``, ``lanes.cl``, the
compiled surface, one solver file, ``trace.cl`` (the first hit along a ray, and the ``intersect``
kernel) and the render pieces (``render.cl`` and the effects it uses, see `algcl.render.Effects`).
A program traces LANES rays per work-item as OpenCL vectors (`lanes_for`; ``kernels/lanes.cl``):
the surface, the solvers (every one lane-synchronous: its lanes step through their searches
together), ``trace.cl`` and every render piece, effects included, are written once on the lane
types and are the scalar code at LANES 1. A program holds only the effects its scene asks for: their
``#if SWITCH`` blocks are resolved here (`with_switches`) and their files included only when used.
Built programs are kept per context in memory; PoCL caches the binaries on disk.

>>> from algcl.parse import parse_source
>>> from algcl.compiler import compile_surface
>>> "first_root" in program_source(compile_surface(parse_source("x^2+y^2+z^2-1")), "descartes", "double")
True
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
from importlib import resources

from .compiler import MAX_DEGREE, CompiledSurface
from .errors import AlgclError
from .render import TILES, Effects

PRECISIONS = ("float", "double")
DEFAULT_TOLERANCE = {"float": 1e-6, "double": 1e-12}

_programs: dict[tuple[int, str], object] = {}


def kernel_text(name: str) -> str:
    """The text of ``kernels/<name>.cl`` as installed with the package."""
    return resources.files("algcl.kernels").joinpath(f"{name}.cl").read_text()


def _solvers() -> dict[str, int]:
    """Each solver is one file ``kernels/solve_<name>.cl`` defining
    ``realW first_root(const realW *a, real tol)`` on the lane types of kernels/lanes.cl (so that
    one text serves scalar and packet programs): the smallest root in (0, 1] of sum a[k] s^k, or
    NO_ROOT, per lane, every lane stepping at once. Its first line says the highest degree it
    handles, ``// algcl solver: max degree 24``, and ends in ``; falls back on NAME`` if it calls
    another solver's ``first_root`` as ``fallback_first_root`` (`solver_at_degree` pastes that one
    in)."""
    found = {}
    for f in resources.files("algcl.kernels").iterdir():
        if f.name.startswith("solve_") and f.name.endswith(".cl"):
            first = f.read_text().split("\n", 1)[0]
            m = re.fullmatch(r"// algcl solver: max degree (\d+)(?:; falls back on [\w-]+)?\s*", first)
            if m is None:
                raise AssertionError(f"{f.name} does not start with '// algcl solver: max degree N' "
                                     "(and perhaps '; falls back on NAME'; there is no '; lanes' marker "
                                     "any more: every solver is written on the lane types)")
            found[f.name[len("solve_"):-len(".cl")]] = min(int(m.group(1)), MAX_DEGREE)
    return dict(sorted(found.items()))


SOLVERS = _solvers()  # name -> the highest degree it handles


def lanes_for(context, precision: str) -> int:
    """Rays per work-item for this device and precision: its preferred vector width (PoCL on AVX2:
    8 floats, 4 doubles; GPUs prefer 1, their work-items already are SIMD lanes)."""
    device = context.devices[0]
    width = (device.preferred_vector_width_double if precision == "double"
             else device.preferred_vector_width_float)
    return max((w for w in TILES if w <= width), default=1)


def solver_for(solver: str | None, degree: int, precision: str = "double") -> str:
    """The concrete solver that *solver* ("auto" or a name) means for factors up to this degree
    at this precision."""
    if solver in (None, "auto"):
        # Every solver passes the certified suite's bars in double (docs/solvers.md), so there this
        # is speed in the render's packets (benchmarks/packets.py): the closed forms up to degree 4
        # (Kummer 19.4 Mrays/s against 10.2-13.4 for the chain and the isolators), the Bernstein
        # isolator above (Barth, Endrass, Chmutov 12 and 16: 1.14-1.25x less CPU than the paper's
        # Descartes isolator, 1.5-2.7x less than the chain). In float the cubic and quartic
        # formulas lose more (Steiner: 0.18% of a picture's pixels differ from the double
        # reference, against 0.02% for the chain and the isolators; `algcl accuracy`), so at
        # degree 3 the chain (the cusp: 1.15x the isolators' speed) and from 4 the isolator
        # (Kummer, Steiner, torus: 1.2-1.7x the chain; bernstein and descartes within 10%).
        if degree <= 2 or (degree <= 4 and precision != "float"):
            return "closed"
        return "yuksel" if degree == 3 else "bernstein"
    if solver not in SOLVERS:
        raise AlgclError(f"unknown solver '{solver}' (known: auto, {', '.join(SOLVERS)})")
    if degree > SOLVERS[solver]:
        raise AlgclError(f"the {solver} solver handles degree <= {SOLVERS[solver]}, "
                         f"this surface has a factor of degree {degree}")
    return solver


_DEFINITION = re.compile(r"^(?:realW|maskW|intW|longW|ulongW|real|int|void|bool|ulong|uint)\s+\**(\w+)\s*\(",
                         re.MULTILINE)


def solver_at_degree(solver: str, degree: int) -> str:
    """The solver's text for polynomials of one degree: DEG fixed, and every function it defines
    suffixed with the degree (``first_root`` -> ``first_root_d4``), so a program can hold one copy
    per degree of its factors."""
    text = kernel_text(f"solve_{solver}")
    fallback = re.search(r"; falls back on ([\w-]+)", text.split("\n", 1)[0])
    if fallback:  # the other solver comes first, every name it defines prefixed with fallback_
        other = kernel_text(f"solve_{fallback.group(1)}")
        for name in sorted(set(_DEFINITION.findall(other)), key=len, reverse=True):
            other = re.sub(rf"\b{name}\b", f"fallback_{name}", other)
        text = other + "\n" + text
    for name in sorted(set(_DEFINITION.findall(text)), key=len, reverse=True):
        text = re.sub(rf"\b{name}\b", f"{name}_d{degree}", text)
    # The solver brings its lane and maths layers, so that common.cl and the solver build alone;
    # their include guards keep one copy in a program.
    lanes = kernel_text("maths") + "\n" + kernel_text("lanes") + "\n"
    return f"{lanes}#define DEG {degree}\n{text}\n#undef DEG\n"


def on_lanes(code: str) -> str:
    """The compiled surface's C on the lane types: its coefficients and gradient are straight-line
    arithmetic, so each value becomes a vector of LANES values; the parameters stay one per scene."""
    code = re.sub(r"\breal\b", "realW", code)
    return re.sub(r"__global const realW \*prm\b", "__global const real *prm", code)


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


_SWITCH = re.compile(r"#\s*if\s+(!?)\s*([A-Z_][A-Z0-9_]*)")


def with_switches(text: str, switches: dict[str, bool]) -> str:
    """*text* with every ``#if NAME`` / ``#if !NAME`` block (and its ``#else``) on one of the
    *switches* resolved, so that the code of effects that are off is not in the program at all;
    other preprocessor lines are left to the compiler.

    >>> with_switches("a\\n#if SHADOWS\\nb\\n#else\\nc\\n#endif\\n", {"SHADOWS": False})
    'a\\nc\\n'
    """
    out, blocks = [], []  # per open #if: None if left to the compiler, else [wanted, in #else]
    for line in text.splitlines():
        directive = line.strip()
        m = _SWITCH.fullmatch(directive)
        if m and m.group(2) in switches:
            blocks.append([switches[m.group(2)] != bool(m.group(1)), False])
            continue
        if directive.startswith("#if"):
            blocks.append(None)
        elif directive.startswith("#el") and blocks and blocks[-1] is not None:
            if directive != "#else":
                raise AssertionError(f"an effect switch takes #else, not {directive!r}")
            blocks[-1][1] = True
            continue
        elif directive.startswith("#endif") and blocks and blocks.pop() is not None:
            continue
        if all(b is None or b[0] != b[1] for b in blocks):
            out.append(line)
    return "\n".join(out) + "\n"


def program_source(surface: CompiledSurface, solver: str, precision: str,
                   effects: Effects | None = None, lanes: int = 1) -> str:
    """The whole OpenCL C program for *surface* with one solver, at one precision, holding the
    render *effects* (default: a plain render, `Effects()`), tracing *lanes* rays per work-item."""
    if precision not in PRECISIONS:
        raise AlgclError(f"unknown precision '{precision}' (known: {', '.join(PRECISIONS)})")
    effects = effects or Effects()
    if lanes not in TILES:
        raise AlgclError(f"cannot trace {lanes} rays per work-item (known: {', '.join(map(str, TILES))})")
    solver = solver_for(solver, surface.max_part_degree, precision)
    packets = f"; {lanes} rays per work-item" if lanes > 1 else ""
    header = f"/* algcl: {solver} solver, {precision} precision{packets}; effects: {effects.describe()} */\n"
    if precision == "double":
        header += "#define REAL_DOUBLE\n"
    tile_x, tile_y = TILES[lanes]
    header += (f"#define N {surface.dimension}\n#define MAXDEG {surface.max_part_degree}\n"
               f"#define NPARTS {len(surface.part_degrees)}\n"
               f"#define LANES {lanes}\n#define TILE_X {tile_x}\n#define TILE_Y {tile_y}\n")
    header += "".join(f"#define {name} {value}\n" for name, value in effects.defines().items())
    degrees = set(surface.part_degrees)
    if effects.secondary_rays:  # a ray from the surface solves its own factor at one degree less
        degrees |= {d - 1 for d in degrees if d > 1}
    parts = [header, *(kernel_text(name) for name in ("common", "maths", "lanes")), on_lanes(surface.code)]
    parts += [solver_at_degree(solver, d) for d in sorted(degrees)]
    parts.append(_dispatch(surface.part_degrees))
    if effects.secondary_rays:
        parts.append(_next_root_dispatch(surface.part_degrees))
    parts.append(kernel_text("trace"))
    parts += [with_switches(kernel_text(name), effects.switches()) for name in effects.pieces()]
    return "\n\n".join(parts)


def device_has_double(context) -> bool:
    return bool(context.devices[0].double_fp_config)


def build_program(context, source: str):
    """The built program for *source* (cached per context); a failed build saves the source."""
    import pyopencl as cl

    key = (id(context), hashlib.sha256(source.encode()).hexdigest())
    if key not in _programs:
        options = ["-cl-single-precision-constant"] if "#define REAL_DOUBLE" not in source else []
        try:
            _programs[key] = cl.Program(context, source).build(options=options)
        except cl.Error as exc:
            fd, path = tempfile.mkstemp(prefix="algcl-failed-", suffix=".cl")
            with os.fdopen(fd, "w") as f:
                f.write(source)
            raise AlgclError(f"the OpenCL build failed; the source is saved at {path}\n{exc}") from None
    return _programs[key]
