"""Ray packets (kernels/lanes.cl): renders and intersections in packets against one ray a work-item,
at each packet width (the `packet_width` fixture, tests/conftest.py) on each test device, and the
maths layer's error bounds (kernels/maths.cl). The certified suite (tests/test_certified.py) runs
its cases in packets too, through its `lanes` fixture.
"""

import numpy as np
import pytest

import algcl
from algcl.errors import AlgclError
from algcl.program import TILES, Program, build, device_has_double, platform_of


def test_rays_past_the_last_whole_packet(device, packet_width):
    """Ray counts that are not a multiple of the lanes: the last packet, part full, repeats the
    last ray, and each ray gets its own answer."""
    s = algcl.load("sphere")
    for count in (packet_width - 1, packet_width + 1, 2 * packet_width + 1):
        origins = [(0, 0, -5 - k) for k in range(count - 1)] + [(0, 0, 0)]
        directions = [(0, 0, 1)] * (count - 1) + [(1, 0, 0)]
        t = s.intersect(origins, directions, solver="yuksel", lanes=packet_width, device=device)
        np.testing.assert_allclose(t, [4.0 + k for k in range(count - 1)] + [1.0], rtol=1e-12)


def _tiles(width: int, height: int, lanes: int, launch) -> tuple:
    """The launch a render of one band should make, given the work-group size it chose: one
    work-item a tile of `TILES` [lanes] pixels, the image's rows of tiles, its columns of tiles
    filled out to whole work-groups of whole rows."""
    tile_x, tile_y = TILES[lanes]
    _, (group, _) = launch
    return (-(-width // (tile_x * group)) * group, -(-height // tile_y)), (group, 1)


SLOW = pytest.mark.slow


@pytest.mark.parametrize("options", [
    pytest.param({}, id="plain", marks=SLOW), pytest.param({"aa": 2}, id="aa", marks=SLOW),
    pytest.param({"curves": [(0, 0, 1, 0), (1, 0, 0, 0.3)]}, id="curves", marks=SLOW),
    pytest.param({"clip_shape": "none"}, id="no clip", marks=SLOW),
    pytest.param({"shadows": True}, id="shadows", marks=SLOW),
    pytest.param({"reflectivity": 0.5, "bounces": 2}, id="mirror", marks=SLOW),
    pytest.param({"opacity": 0.5, "layers": 3}, id="layers", marks=SLOW),
    pytest.param({"shadows": True, "reflectivity": 0.3, "opacity": 0.6, "aa": 2}, id="all effects")])
def test_packet_render_matches_the_scalar_render(device, packet_width, launches, options):
    """The render path in packets against one ray per work-item, on a size no tile divides: one
    work-item a tile of pixels, the same pixels, effects with rays that start on the surface
    (shadow, reflected and seen-through rays, each lane on its own factor and bounce) included."""
    s = algcl.load("kummer")
    scalar = s.render(37, 23, lanes=1, solver="yuksel", device=device, **options)
    packet = s.render(37, 23, lanes=packet_width, solver="yuksel", device=device, **options)
    assert len(launches) == 2
    assert launches == [_tiles(37, 23, 1, launches[0]), _tiles(37, 23, packet_width, launches[1])]
    assert packet.metadata["lanes"] == str(packet_width) and scalar.metadata["lanes"] == "1"
    assert 0.1 < scalar.hits.mean() < 0.9
    np.testing.assert_allclose(packet.rgba, scalar.rgba, atol=1e-6)
    np.testing.assert_allclose(packet.depth, scalar.depth, rtol=1e-6)


def test_effects_render_in_the_devices_packets_by_default(device, device_lanes, launches):
    """A render with shadows, reflection and transparency traces the device's packets, the largest
    tile width up to its preferred vector width (PoCL on AVX2: 4 doubles, 8 floats; 1 on a device
    that prefers scalars), one work-item a tile (a wide image, so that the tile's width shows in the
    launch's columns, whole work-groups included); an impossible lane count is refused."""
    s = algcl.load("sphere")
    for precision, lanes in device_lanes.items():
        image = s.render(600, 5, shadows=True, reflectivity=0.4, opacity=0.5, precision=precision,
                         device=device)
        assert image.metadata["lanes"] == str(lanes)
        launch = launches.pop()
        assert launch == _tiles(600, 5, lanes, launch), (precision, launch)
    with pytest.raises(AlgclError, match="rays per work-item"):
        s.render(8, 8, lanes=3, device=device)


# --- The maths layer --------------------------------------------------------------------------------

def _maths(precision: str, x: np.ndarray, lanes: int = 1,
           device=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """cbrt_newton(x), pow_int(x, 7) and cos_third_acos(x) on *device* (None: algcl's default),
    *lanes* values a work-item."""
    import pyopencl as cl

    from algcl.device import context_for

    dtype = np.float64 if precision == "double" else np.float32
    entry = """
__kernel void maths(__global const real *x, __global real *root, __global real *power, __global real *third)
{
    const size_t i = get_global_id(0) * LANES;
    const realW v = load_lanes(x, i, 1);
    store_lanes(root, i, 1, cbrt_newton(v));
    store_lanes(power, i, 1, pow_int(v, 7));
    store_lanes(third, i, 1, cos_third_acos(fmin(fmax(v, (realW)-1), (realW)1)));
}
"""
    context = context_for(device)
    program = build(context, Program(precision, lanes, solver=None, platform=platform_of(context),
                                     entry=entry))
    queue = cl.CommandQueue(context)
    count = len(x)
    x = np.ascontiguousarray(np.concatenate([x, np.zeros(-count % lanes)]), dtype)  # whole packets
    src = cl.Buffer(context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR, hostbuf=x)
    outs = [np.empty_like(x) for _ in range(3)]
    bufs = [cl.Buffer(context, cl.mem_flags.WRITE_ONLY, x.nbytes) for _ in outs]
    cl.Kernel(program, "maths")(queue, (len(x) // lanes,), None, src, *bufs)
    for host, dev in zip(outs, bufs):
        cl.enqueue_copy(queue, host, dev)
    queue.finish()
    return tuple(out[:count] for out in outs)


def _width(request, precision: str, lanes) -> int:
    """The values a work-item for the `lanes` fixture's value (None: the device's packets for the
    precision); skips double on a device without it."""
    if precision == "double":
        request.getfixturevalue("needs_double")
    return request.getfixturevalue("device_lanes")[precision] if lanes is None else lanes


@pytest.mark.parametrize("precision, exponent, bound", [("double", 30, 1.0), ("float", 12, 1.0)])
def test_maths_layer_error_bounds(request, device, lanes, precision, exponent, bound):
    """cbrt_newton within `bound` ulp of the true cube root over normal arguments of both signs
    (kernels/maths.cl states 0.8 and 0.75 ulp), exact at 0, inf and NaN; pow_int(x, 7) within
    2 log2(7) ulp (about 6) of x^7; at each packet width."""
    lanes = _width(request, precision, lanes)
    rng = np.random.default_rng(10)
    x = 10.0 ** rng.uniform(-exponent, exponent, 20000) * rng.choice([-1, 1], 20000)
    dtype = np.float64 if precision == "double" else np.float32
    x = x.astype(dtype)
    root, _, _ = _maths(precision, x, lanes, device)
    exact = np.cbrt(x.astype(np.longdouble))
    ulps = np.abs(root - exact) / np.spacing(np.abs(exact.astype(dtype)))
    assert ulps.max() <= bound, ulps.max()
    special = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, 8.0, -27.0, 1.0], dtype)
    root, _, _ = _maths(precision, special, lanes, device)
    assert np.array_equal(root[:5], special[:5], equal_nan=True)
    assert np.signbit(root[1]) and np.allclose(root[5:], [2, -3, 1])
    y = rng.uniform(0.5, 2, 2000).astype(dtype)
    _, power, _ = _maths(precision, y, lanes, device)
    exact = y.astype(np.longdouble) ** 7
    assert (np.abs(power - exact) / np.spacing(exact.astype(dtype))).max() <= 6


@pytest.mark.parametrize("precision", ["double", "float"])
def test_cos_third_acos_error_bound(request, device, lanes, precision):
    """cos_third_acos(x) against cos(acos(x) / 3) over [-1, 1], densest near x = -1 where the
    triple-angle equation has its double root: within the bounds kernels/maths.cl states (double
    1.6e-15 + 2 eps / (12c^2 - 3); float 1.2e-7), with a little slack for the device's own rounding
    and contractions; exact at x = -1 (c = 1/2); at each packet width."""
    lanes = _width(request, precision, lanes)
    rng = np.random.default_rng(11)
    x = np.concatenate([rng.uniform(-1, 1, 20000), -1 + 10.0 ** rng.uniform(-16, -1, 20000), [-1.0, 1.0]])
    dtype = np.float64 if precision == "double" else np.float32
    x = x.astype(dtype)
    _, _, c = _maths(precision, x, lanes, device)
    exact = np.cos(np.arccos(x.astype(np.float64)) / 3)
    error = np.abs(c - exact)
    if precision == "double":
        allowed = 2e-15 + 2 * np.finfo(dtype).eps / np.maximum(12 * exact**2 - 3, 1e-300)
        assert (error <= allowed).all(), (error / allowed).max()
    else:
        assert error.max() <= 1.5e-7, error.max()
    assert c[-2] == 0.5


STACK_FAST = (("kummer", "bernstein"), ("torus", "descartes"))
STACK_CASES = [*STACK_FAST, ("sphere", "descartes"), ("barth-sextic", "bernstein"),
               ("chmutov-16", "bernstein")]


EXHAUSTIVE = [SLOW, pytest.mark.exhaustive]


@pytest.mark.parametrize("name, solver", [c if c in STACK_FAST else pytest.param(*c, marks=EXHAUSTIVE)
                                          for c in STACK_CASES])
def test_a_stack_of_positions_gives_the_same_bits(name, solver, device, context, packet_width):
    """The isolators' stacks of positions only (`Program.stack_path`, a GPU's choice) rebuild each
    waiting interval by the search's own bisections: every t is the stack of coefficients' bit for
    bit, for rays from inside, near and far, tangent and grazing, in float and double, and a
    program's stack is its device's choice unless asked for."""
    scene = algcl.load(name)
    rng = np.random.default_rng(len(name))
    o = np.concatenate([rng.normal(size=(300, 3)) * 0.5, rng.normal(size=(300, 3)) * 4,
                        rng.normal(size=(100, 3)) * 300])
    d = np.concatenate([rng.normal(size=(600, 3)), -o[600:] + rng.normal(size=(100, 3))])
    d[:50] = np.cross(o[:50], [0, 0, 1])  # sideways from a point near the centre
    for precision in ("float", "double"):
        if precision == "double" and not device_has_double(context):
            continue
        args = dict(solver=solver, precision=precision, lanes=packet_width, device=device)
        copies = scene.intersect(o, d, stack_path=False, **args)
        path = scene.intersect(o, d, stack_path=True, **args)
        assert np.isfinite(copies).sum() > 50
        np.testing.assert_array_equal(path, copies)
    assert "STACK_PATH" not in scene.render_program(lanes=1, stack_path=False).defines()
    assert scene.render_program(lanes=1, stack_path=True).defines()["STACK_PATH"] == 1
    with pytest.raises(AlgclError, match="stack_path must be"):
        scene.intersect(o[:1], d[:1], stack_path="yes")



PACKET_CASES = [("kummer", "bernstein"), ("barth-sextic", "bernstein"),
                *(pytest.param(*c, marks=SLOW) for c in [("xyz", "bernstein"), ("kummer", "descartes"),
                                                          ("barth-sextic", "descartes"),
                                                          ("chmutov-16", "bernstein")])]
KUMMER_NODES = [(1, 1, 0), (-1, 0, 1), (0, 1, -1), (1, 0, -1)]


@pytest.mark.parametrize("name, solver", PACKET_CASES)
def test_a_packet_s_answers_are_the_one_ray_answers(name, solver, device, context, packet_width):
    """The bernstein and descartes isolators' packets walk one tree of intervals, each lane deciding
    on its own search's intervals only (quiet below one where it has no root): every t is the
    one-ray program's bit for bit, in packets of unrelated rays mixed in random order: from inside,
    near and far, tangent to a sphere about the centre, aimed at the centre, and on Kummer's surface
    through its nodes exactly and a hair beside them (double roots, found at the bottom of the walk
    or by the hidden double root search), next to rays that split little."""
    from algcl.rays import aimed_at

    scene = algcl.parse("x y z = 0\n") if name == "xyz" else algcl.load(name)
    rng = np.random.default_rng(len(name) + len(solver))
    o = np.concatenate([rng.normal(size=(400, 3)) * 0.5, rng.normal(size=(400, 3)) * 4,
                        rng.normal(size=(200, 3)) * 300])
    d = np.concatenate([rng.normal(size=(800, 3)), -o[800:] + rng.normal(size=(200, 3))])
    d[:100] = np.cross(o[:100], [0, 0, 1])
    near = np.linspace(-1, 1, 64)
    o = np.concatenate([o, np.stack([near, np.full(64, -5.0), np.full(64, 0.25)], axis=1)])
    d = np.concatenate([d, np.tile([0.0, 1.0, 0.0], (64, 1))])
    if name == "kummer":
        nodes = aimed_at(rng, KUMMER_NODES, 32)
        beside = nodes.origins + 1e-9 * rng.normal(size=nodes.origins.shape)
        o = np.concatenate([o, nodes.origins, beside])
        d = np.concatenate([d, nodes.directions, nodes.directions])
    order = rng.permutation(len(o))
    o, d = o[order], d[order]
    for precision in ("float", "double"):
        if precision == "double" and not device_has_double(context):
            continue
        args = dict(solver=solver, precision=precision, device=device)
        one = scene.intersect(o, d, lanes=1, **args)
        packets = scene.intersect(o, d, lanes=packet_width, **args)
        assert np.isfinite(one).sum() > 200
        np.testing.assert_array_equal(packets, one)


@pytest.mark.parametrize("solver", ["bernstein", "descartes", "sturm", "closed"])
def test_work_items_whose_searches_end_first_leave_the_others_be(solver, device, packet_width):
    """A work-group's work-items search for as long as their own rays need: packets of rays from
    outside a sphere (two roots, found after bisections) followed in the same work-groups by packets
    from its centre (one root, found at once) get t = 4 and t = 1 alike, in either order. (PoCL's
    implicit loop barriers ended every work-item's search with the group's last one: `PLATFORMS`.)"""
    scene = algcl.load("sphere")
    k = 64 * packet_width  # a work-group's rays at most
    outside, centre = ([0, 0, -5], [0, 0, 1]), ([0, 0, 0], [1, 0, 0])
    for first, then, want in ((outside, centre, (4.0, 1.0)), (centre, outside, (1.0, 4.0))):
        o = [first[0]] * (k // 2) + [then[0]] * (k - k // 2)
        d = [first[1]] * (k // 2) + [then[1]] * (k - k // 2)
        t = scene.intersect(o, d, solver=solver, lanes=packet_width, device=device)
        np.testing.assert_allclose(t, [want[0]] * (k // 2) + [want[1]] * (k - k // 2), rtol=1e-12)


def _variations(rows: np.ndarray, precision: str, lanes: int, device=None, platform=None) -> np.ndarray:
    """sign_variations_lanes (kernels/polynomial.cl) of each row on *device*, *lanes* rows a
    work-item (the rows a whole number of packets), built as for *platform* (a `PLATFORMS` key;
    None: the device's own)."""
    import pyopencl as cl

    from algcl.device import context_for

    n = rows.shape[1] - 1
    entry = f"""
__kernel void variations(__global const real *c, __global real *out)
{{
    const size_t i = get_global_id(0) * LANES;
    realW v[{n + 1}];
    for (int k = 0; k <= {n}; ++k) v[k] = load_lanes(c + k, i, {n + 1});
    store_lanes(out, i, 1, TO_REALW(sign_variations_lanes(v, {n})));
}}
"""
    context = context_for(device)
    program = build(context, Program(precision, lanes, solver=None, platform=platform or platform_of(context),
                                     entry=entry))
    queue = cl.CommandQueue(context)
    dtype = np.float64 if precision == "double" else np.float32
    rows = np.ascontiguousarray(rows, dtype)
    src = cl.Buffer(context, cl.mem_flags.READ_ONLY | cl.mem_flags.COPY_HOST_PTR, hostbuf=rows)
    out = np.empty(len(rows), dtype)
    dst = cl.Buffer(context, cl.mem_flags.WRITE_ONLY, out.nbytes)
    cl.Kernel(program, "variations")(queue, (len(rows) // lanes,), None, src, dst)
    cl.enqueue_copy(queue, out, dst)
    queue.finish()
    return out


@pytest.mark.parametrize("precision", ["double", "float"])
def test_sign_variations_skip_zeros_in_every_packet(request, device, packet_width, precision):
    """Descartes' count on coefficients with and without zeros (+0 and -0), in packets whose lanes
    all lack zeros, all have them, or are mixed (a zero in one lane takes the packet through the
    count that skips zeros, kernels/polynomial.cl): every lane gets the sign changes of its own
    nonzero coefficients, whatever its neighbours hold; one value a work-item too, and with ANY as
    any()."""
    if precision == "double":
        request.getfixturevalue("needs_double")
    rng = np.random.default_rng(7)
    values = np.array([-3.0, -1e-30, 1e-30, 2.5, 1e30, -1e30])
    packets = []
    for kind in ("none", "all", "mixed", "one lane") * 40:
        rows = rng.choice(values, size=(packet_width, 9))
        zeros = rng.random((packet_width, 9)) < 0.3
        if kind == "none":
            zeros[:] = False
        elif kind == "one lane":
            zeros[:] = False
            zeros[rng.integers(packet_width), rng.integers(9)] = True
        elif kind == "all":
            zeros[:, rng.integers(9)] = True
        rows[zeros] = rng.choice([0.0, -0.0], size=int(zeros.sum()))
        packets.append(rows)
    rows = np.concatenate(packets + [np.zeros((packet_width, 9)), np.full((packet_width, 9), -1.0)])
    want = [sum(1 for x, y in zip(nz, nz[1:]) if (x < 0) != (y < 0)) for nz in ([x for x in r if x != 0]
                                                                              for r in rows)]
    for lanes in (1, packet_width):
        np.testing.assert_array_equal(_variations(rows, precision, lanes, device), want)
    # the packet's ANY as OpenCL's any() (ANY_BUILTIN: Intel's row of PLATFORMS), on any device
    np.testing.assert_array_equal(_variations(rows, precision, packet_width, device, "intel"), want)
