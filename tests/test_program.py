"""Program assembly (algcl/program.py): what a program holds follows from its description alone,
every solver copy is specialised by macros (no text edited), and the build options come from the
platform table."""

import re
import warnings

import numpy as np
import pytest

import algcl
from algcl import program as programs
from algcl.errors import AlgclError
from algcl.program import LAYERS, PLATFORMS, SOLVERS, Effects, Program, host_define


@pytest.fixture(scope="module")
def torus():
    return algcl.load("torus").surface


def test_the_kernel_files_are_included_unedited(torus):
    """Every file a program names appears in its text verbatim, in the order `files` gives."""
    program = Program("double", 4, torus, "sturm", Effects(shadows=True, aa=2, clip="box"))
    text, at = program.text, 0
    for name in program.files():
        found = text.find(programs.kernel_text(name), at)
        assert found >= at, name
        at = found + 1
    assert program.files()[:len(LAYERS)] == list(LAYERS)


@pytest.mark.parametrize("solver", list(SOLVERS))
def test_every_solver_file_names_its_functions_through_the_macros(solver):
    """Outside comments, a solver file defines functions only as SOLVER_FN(name) and calls its
    fallback only as FALLBACK_FN(name): copies at several degrees then never clash."""
    text = re.sub(r"/\*.*?\*/|//[^\n]*", "", programs.kernel_text(f"solve_{solver}"), flags=re.S)
    definitions = re.findall(r"^[A-Za-z_]\w*\s+\**([A-Za-z_]\w*)\s*\(", text, flags=re.M)
    assert definitions and all(d == "SOLVER_FN" for d in definitions), definitions
    assert "fallback_" not in text
    defined = re.findall(r"^#define (\w+)", text, flags=re.M)
    assert all(f"#undef {name}" in text for name in defined), defined


def test_solver_copies_at_several_degrees_build_and_agree(context):
    """One program holding a solver and its fallback at degrees 2, 3 and 4 builds (no name clashes),
    and each copy finds the first root of a polynomial of its degree."""
    entry = """
__kernel void roots(__global const real *a2, __global const real *a3, __global const real *a4,
                    __global real *out)
{
    realW p2[3], p3[4], p4[5];
    for (int k = 0; k < 3; ++k) p2[k] = a2[k];
    for (int k = 0; k < 4; ++k) p3[k] = a3[k];
    for (int k = 0; k < 5; ++k) p4[k] = a4[k];
    out[0] = LANE(first_root_d2(p2, 1e-12), 0);
    out[1] = LANE(first_root_d3(p3, 1e-12), 0);
    out[2] = LANE(first_root_d4(p4, 1e-12), 0);
}
"""
    import pyopencl as cl

    program = Program("double", 1, solver="closed", degrees=(2, 3, 4),
                      platform=programs.platform_of(context), entry=entry)
    assert program.files().count("solve_bernstein") == 3  # the fallback, once per degree
    built = programs.build(context, program)
    queue = cl.CommandQueue(context)
    roots = [[0.25, 3.0], [0.5, 2.0, -1.0], [0.125, 0.75, 1.5, 4.0]]
    buffers = [cl.Buffer(context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR,
                         hostbuf=np.polynomial.polynomial.polyfromroots(r)) for r in roots]
    out = np.zeros(3)
    out_buf = cl.Buffer(context, cl.mem_flags.WRITE_ONLY, out.nbytes)
    cl.Kernel(built, "roots")(queue, (1,), None, *buffers, out_buf)
    cl.enqueue_copy(queue, out, out_buf)
    queue.finish()
    assert np.allclose(out, [0.25, 0.5, 0.125], rtol=0, atol=1e-12), out


def test_defines_follow_the_description(torus):
    plain = Program("float", 8, torus, "auto")
    assert plain.defines()["LANES"] == 8 and (plain.defines()["TILE_X"], plain.defines()["TILE_Y"]) == (4, 2)
    assert plain.defines()["SHADOWS"] == 0 and plain.defines()["MODE_SHADED"] == 1
    assert "#define REAL_DOUBLE" not in plain.text
    assert "#define REAL_DOUBLE" in Program("double", 1, torus).text
    assert plain.concrete_solver == "bernstein"  # auto at degree 4 in float
    assert Program("double", 1, torus).concrete_solver == "closed"
    shadowed = Program("double", 1, torus, "descartes", Effects(shadows=True))
    assert shadowed.defines()["SHADOWS"] == 1 and shadowed.solver_degrees() == [3, 4]
    assert "secondary" in shadowed.files() and "secondary" not in plain.files()
    intersect_only = Program("double", 1, torus, "closed", effects=None)
    assert "render" not in intersect_only.files() and "SHADOWS" not in intersect_only.defines()


def test_build_options_and_switches_come_from_the_platform_table(torus):
    for name, platform in PLATFORMS.items():
        program = Program("float", 1, torus, platform=name)
        assert program.build_options() == [*platform.options, "-cl-single-precision-constant", host_define()]
        assert all(program.defines()[k] == v for k, v in platform.defines)
    # PoCL's builtins are library calls; the element-wise forms are for it alone.
    assert Program("double", 1, torus, platform="pocl").defines()["ELEMENTWISE_BUILTINS"] == 1
    assert "ELEMENTWISE_BUILTINS" not in Program("double", 1, torus, platform="intel").defines()


def test_a_description_that_cannot_be_built_is_refused(torus):
    with pytest.raises(AlgclError, match="unknown precision 'half'"):
        Program("half", 1, torus)
    with pytest.raises(AlgclError, match="cannot trace 3 rays per work-item"):
        Program("double", 3, torus)
    with pytest.raises(AlgclError, match="unknown platform 'cuda'"):
        Program("double", 1, torus, platform="cuda")
    with pytest.raises(AlgclError, match="the closed solver handles degree <= 4"):
        Program("double", 1, algcl.load("barth-sextic").surface, "closed").concrete_solver  # noqa: B018


def test_compiler_warnings_are_quiet_unless_asked_for(context, monkeypatch):
    """A build whose log holds a warning (a #warning line) warns the user only with ALGCL_VERBOSE."""
    import pyopencl as cl

    for verbose in ("0", "1"):
        monkeypatch.setenv("ALGCL_VERBOSE", verbose)
        monkeypatch.delenv("PYOPENCL_COMPILER_OUTPUT", raising=False)
        entry = (f'#warning "algcl test {verbose}"\n'
                 "__kernel void noisy(__global real *out) { out[0] = 1; }\n")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            programs.build(context, Program("double", solver=None, platform=programs.platform_of(context),
                                            entry=entry))
        noise = [w for w in caught if issubclass(w.category, cl.CompilerWarning)]
        assert bool(noise) == (verbose == "1"), [str(w.message)[:200] for w in noise]


def test_work_groups_keep_their_stacks_bounded():
    """A work-group's estimated isolator stacks stay within WORK_GROUP_BYTES, at most
    MAX_GROUP_ITEMS items, a power of two; wide packets of high degree take fewer items a group."""
    for precision in ("float", "double"):
        for lanes in (1, 2, 4, 8, 16):
            for degree in (2, 4, 8, 16, 24):
                program = Program(precision, lanes, solver="bernstein", degrees=(degree,))
                items = program.group_items()
                assert items & (items - 1) == 0 and 1 <= items <= programs.MAX_GROUP_ITEMS
                assert items == 1 or items * program.private_bytes() <= programs.WORK_GROUP_BYTES
    assert Program("double", 16, solver="bernstein", degrees=(16,)).group_items() < \
        Program("double", 4, solver="bernstein", degrees=(16,)).group_items()


@pytest.mark.parametrize("count", [1, 7, 65, 1000])
def test_rays_padded_to_whole_work_groups_give_each_rays_answer(count, device):
    """However many rays, each gets the answer it gets alone (the padding to whole packets and
    work-groups repeats real rays and is dropped)."""
    scene = algcl.load("kummer")
    rng = np.random.default_rng(count)
    o, d = rng.normal(size=(count, 3)) * 3, rng.normal(size=(count, 3))
    together = scene.intersect(o, d, lanes=None, device=device)
    alone = np.array([scene.intersect(o[i:i + 1], d[i:i + 1], lanes=None, device=device)[0]
                      for i in range(min(count, 8))])
    assert together.shape == (count,)
    assert np.array_equal(together[:len(alone)], alone)


@pytest.mark.parametrize("precision", ["double", "float"])
def test_a_program_that_forbids_contraction_rounds_each_operation(context, precision):
    """a * b + c with a = 1 + 2^-p, b = 1 - 2^-p, c = -1, so a b = 1 - 2^-2p: rounded apart, a b is 1
    and the sum 0; fused, the sum is -2^-2p. With ``contract=False`` every device must give 0 (by
    default the compiler chooses: PoCL fuses); the lanes of a packet too."""
    import pyopencl as cl

    from algcl.program import device_has_double

    if precision == "double" and not device_has_double(context):
        pytest.skip("no double precision")
    p = 27 if precision == "double" else 13  # 1 - 2^-2p lies between the precision's numbers
    entry = """
__kernel void fused(__global const real *abc, __global real *out)
{
    const realW a = abc[0], b = abc[1], c = abc[2];
    const realW s = a * b + c;
    out[0] = LANE(s, 0);
    out[1] = LANE(s, LANES - 1);
}
"""
    dtype = np.float64 if precision == "double" else np.float32
    abc = np.array([1 + 2.0**-p, 1 - 2.0**-p, -1.0], dtype=dtype)
    got = {}
    for contract in (True, False):
        program = Program(precision, 4, solver=None, platform=programs.platform_of(context),
                          entry=entry, contract=contract)
        assert ("FP_CONTRACT OFF" in program.text) is (not contract)
        built = programs.build(context, program)
        queue = cl.CommandQueue(context)
        buf = cl.Buffer(context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR, hostbuf=abc)
        out = np.full(2, np.nan, dtype=dtype)
        out_buf = cl.Buffer(context, cl.mem_flags.WRITE_ONLY, out.nbytes)
        cl.Kernel(built, "fused")(queue, (1,), None, buf, out_buf)
        cl.enqueue_copy(queue, out, out_buf)
        queue.finish()
        got[contract] = out.tolist()
    assert got[False] == [0.0, 0.0], got
    assert all(v in (0.0, -(2.0**(-2 * p))) for v in got[True]), got  # fused or not, nothing else


@pytest.mark.parametrize("solver", ["yuksel", "bernstein"])
def test_yuksel_programs_compute_the_coefficients_unfused(solver):
    """`UNFUSED_COEFFICIENTS`: in a yuksel program, and only there, the surface's code lies between
    ``FP_CONTRACT OFF`` and ``ON``, whatever *contract* allows in the rest of the program."""
    from algcl.program import UNFUSED_COEFFICIENTS

    surface = algcl.load("chmutov-16").surface
    text = Program("double", 1, surface=surface, solver=solver, effects=None).text
    code = surface.code
    at = text.index(code)
    unfused = text[:at].endswith("#pragma OPENCL FP_CONTRACT OFF\n")
    assert unfused is (solver in UNFUSED_COEFFICIENTS)
    if unfused:
        assert text[at + len(code):].startswith("\n#pragma OPENCL FP_CONTRACT ON\n")


def test_algcl_lanes_sets_the_default_width_or_is_refused(context, monkeypatch):
    """``ALGCL_LANES``: a width is the default for every precision; ``preferred`` the device's preferred
    vector width; anything else a clear error."""
    from algcl.program import TILES, lanes_for

    for width in TILES:
        monkeypatch.setenv("ALGCL_LANES", str(width))
        assert lanes_for(context, "float") == lanes_for(context, "double") == width
    monkeypatch.setenv("ALGCL_LANES", "preferred")
    preferred = context.devices[0].preferred_vector_width_float
    assert lanes_for(context, "float") == max(w for w in TILES if w <= max(preferred, 1))
    for bad in ("3", "32", "many"):
        monkeypatch.setenv("ALGCL_LANES", bad)
        with pytest.raises(AlgclError, match="ALGCL_LANES must be one of 1, 2, 4, 8, 16"):
            lanes_for(context, "float")


class _Refusing:
    """A stand-in for pyopencl whose cached build fails as *failure* says, and whose build without
    the cache works."""

    class Error(Exception):
        def __init__(self, code):
            super().__init__(f"code {code}")
            self.code = code

    class status_code:  # noqa: N801 - pyopencl's name
        INVALID_BINARY = -42
        BUILD_PROGRAM_FAILURE = -11

    def __init__(self, failure):
        self.failure, self.calls = failure, []
        outer = self

        class Program:
            def __init__(self, context, text):
                self.text = text

            def build(self, options, cache_dir=None):
                outer.calls.append(cache_dir)
                if cache_dir is not False:
                    raise outer.failure
                return "built"

        self.Program = Program


@pytest.mark.parametrize("failure, recovered", [
    (KeyError("PYOPENCL_CACHE_FAILURE_FATAL"), True),  # pyopencl's fallback, the variable unset
    (_Refusing.Error(_Refusing.status_code.INVALID_BINARY), True),  # the variable set
    (KeyError("SOMETHING_ELSE"), False),
    (_Refusing.Error(_Refusing.status_code.BUILD_PROGRAM_FAILURE), False),  # the text itself fails
])
def test_a_refused_cached_binary_is_built_from_the_text_and_nothing_else_is(failure, recovered, monkeypatch):
    monkeypatch.setattr(programs, "_build_counts", dict(programs._build_counts))
    cl = _Refusing(failure)
    if recovered:
        assert programs._built_from_text(cl, None, "text", []) == "built"
        assert cl.calls == [None, False]
    else:
        with pytest.raises(type(failure)):
            programs._built_from_text(cl, None, "text", [])
        assert cl.calls == [None]
