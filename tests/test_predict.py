"""Primary roots predicted from neighbouring pixels and proven (kernels/predict.cl): the same hits and
depths as the plain render, and proofs that fail where they must."""

import numpy as np
import pytest

import algcl
from algcl.device import context_for
from algcl.errors import AlgclError
from algcl.program import Effects, Program, build, platform_of, predicts
from algcl.render import coarse_count, run_per_item

# (surface, view overrides): the brief's surfaces and a camera inside the clip region.
VIEWS = [
    ("steiner", {}),
    ("kummer", {}),
    ("barth-sextic", {}),
    ("endrass-octic", {}),
    ("chmutov-16", {}),
    ("cayley", {}),
    ("kummer", {"eye": (0.2, -0.3, 0.1), "look": (1, 1, 0.5)}),
]
SIZE = 160  # not a multiple of the coarse step's cells at its edge: 160 - 1 = 4 * 39 + 3


@pytest.mark.parametrize("name, view", VIEWS, ids=[f"{n}{'-inside' if v else ''}" for n, v in VIEWS])
def test_predicted_roots_are_the_full_solvers(name, view, device):
    """Every pixel's root in double, predicted against the full solver alone: exactly the same hits
    and depths within 1e-9 relative; some rays are settled by each stage that has work."""
    scene = algcl.load(name)
    plain, _ = scene.primary_hits(SIZE, SIZE, predict=False, device=device, **view)
    t, stage = scene.primary_hits(SIZE, SIZE, device=device, **view)
    hits = np.isfinite(plain)
    assert hits.any()
    np.testing.assert_array_equal(np.isfinite(t), hits)
    np.testing.assert_allclose(t[hits], plain[hits], rtol=1e-9, atol=0)
    assert (stage == 0).sum() == coarse_count(SIZE) ** 2  # the coarse pixels, by the full solver
    assert (stage == 1).any()  # some hits proven


@pytest.mark.parametrize("name, view", VIEWS[2:4] + VIEWS[6:], ids=["barth", "endrass", "kummer-inside"])
def test_predicted_render_is_the_plain_render(name, view, device):
    """A whole render with the prediction (three passes: coarse, predicted, the rest in dense
    packets) against the plain render: the same hit mask, the same colours and depths up to the
    float32 rounding of a root that differs within the tolerance."""
    scene = algcl.load(name)
    plain = scene.render(SIZE, SIZE, predict=False, device=device, **view)
    predicted = scene.render(SIZE, SIZE, predict=True, device=device, **view)
    assert plain.metadata["predict"] == "off" and predicted.metadata["predict"] == "on"
    np.testing.assert_array_equal(predicted.hits, plain.hits)
    np.testing.assert_allclose(predicted.depth[plain.hits], plain.depth[plain.hits], rtol=1e-6)
    np.testing.assert_allclose(predicted.rgba, plain.rgba, atol=1e-5)


def test_one_ray_a_work_item_predicts_the_same(device):
    """The scalar program (one ray a work-item, as a GPU runs it) gives the same answers."""
    scene = algcl.load("barth-sextic")
    plain, _ = scene.primary_hits(96, 96, predict=False, lanes=1, device=device)
    t, stage = scene.primary_hits(96, 96, lanes=1, device=device)
    np.testing.assert_array_equal(np.isfinite(t), np.isfinite(plain))
    hits = np.isfinite(plain)
    np.testing.assert_allclose(t[hits], plain[hits], rtol=1e-9, atol=0)
    assert (stage == 1).any()


def test_prediction_needs_one_factor_and_one_ray_a_pixel():
    barth = algcl.load("barth-sextic")
    assert predicts(barth.surface, Effects()) and not predicts(barth.surface, Effects(aa=2))
    two_factors = algcl.parse("(x^2 + y^2 + z^2 - 1) (x^2 + y^2 + z^2 - 4) = 0\nview clip = 3")
    assert not predicts(two_factors.surface, Effects())
    with pytest.raises(AlgclError, match="cannot predict"):
        two_factors.primary_hits(8, 8)
    assert two_factors.render(8, 8, predict=True).metadata["predict"] == "off"
    with pytest.raises(AlgclError, match="predict must be True or False"):
        barth.render(8, 8, predict="yes")


# --- the proof steps on constructed polynomials ------------------------------------------------
PROOF_KERNEL = """
/* For each polynomial (MAXDEG + 1 coefficients) and window (lo, hi, guess): whether a root is
 * proven and the root; whether (0, 1] is proven to hold no root, in PREDICT_MISS_PIECES pieces. */
__kernel void prove(__global const real *coefficients, __global const real *windows, __global real *out)
{
    const size_t i = get_global_id(0);
    realW a[MAXDEG + 1], b[MAXDEG + 1], size = 0, root = -1;
    for (int k = 0; k <= MAXDEG; ++k) {
        a[k] = coefficients[i * (MAXDEG + 1) + k];
        size += fabs(a[k]);
    }
    bernstein_of_power(a, b);
    const realW bound = PREDICT_SLACK * size;
    const maskW proven = proven_root(a, b, bound, windows[3 * i], windows[3 * i + 1], windows[3 * i + 2],
                                     (real)1e-12, MASK_TRUE, &root);
    out[3 * i] = proven ? 1 : 0;
    out[3 * i + 1] = root;
    out[3 * i + 2] = excluded_in_pieces(b, PREDICT_MISS_PIECES, bound, MASK_TRUE) ? 1 : 0;
}
"""


@pytest.fixture(scope="module")
def prove(device):
    """Run the proof steps of a degree-4 program on (coefficients of s^0..s^4, window) cases."""
    surface = algcl.parse("x^4 + y^4 + z^4 = 1\nview clip = 2").surface
    context = context_for(device)
    program = Program("double", 1, surface, "auto", Effects(predict=True), platform_of(context),
                      entry=PROOF_KERNEL)
    built = build(context, program)

    def run(cases):
        coefficients = np.array([np.real(np.polynomial.polynomial.polyfromroots(r))[:5] * scale
                                 for r, scale, _ in cases], float)
        coefficients = np.pad(coefficients, ((0, 0), (0, 5 - coefficients.shape[1])))
        windows = np.array([w for _, _, w in cases], float)
        out = run_per_item(context, built, "prove", np.float64, [coefficients, windows], [],
                           (len(cases), 3), rows=2)
        return out[:, 0] == 1, out[:, 1], out[:, 2] == 1

    return run


def quartic(real_roots, pair=None):
    """Roots of a quartic: the real ones and a complex pair (re, im) making up degree 4."""
    roots = list(real_roots)
    if pair is not None:
        roots += [complex(*pair), complex(pair[0], -pair[1])]
    return roots


def test_a_simple_root_in_the_window_is_proven_and_found(prove):
    proven, root, _ = prove([(quartic([0.55, 0.9], (0.3, 1.0)), 1.0, (0.5, 0.6, 0.56)),
                             (quartic([0.55, 0.9], (0.3, 1.0)), -3.0, (0.0, 0.6, 0.4))])
    assert proven.all()
    np.testing.assert_allclose(root, 0.55, atol=1e-12)


def test_a_root_just_outside_the_window_fails_the_proof(prove):
    """Before the window (the exclusion fails) and just past it (no sign change in it)."""
    proven, _, _ = prove([(quartic([0.499, 0.9], (0.3, 1.0)), 1.0, (0.5, 0.6, 0.55)),
                          (quartic([0.601, 0.9], (0.3, 1.0)), 1.0, (0.5, 0.6, 0.55))])
    assert not proven.any()


def test_two_or_three_roots_in_the_window_fail_the_proof(prove):
    proven, _, _ = prove([(quartic([0.54, 0.56], (0.3, 1.0)), 1.0, (0.5, 0.6, 0.55)),
                          (quartic([0.54, 0.55, 0.56, 2.0]), 1.0, (0.5, 0.6, 0.55)),
                          (quartic([0.55, 0.55 + 1e-9], (0.3, 1.0)), 1.0, (0.5, 0.6, 0.55))])
    assert not proven.any()


def test_a_double_root_at_the_prediction_fails_the_proof(prove):
    proven, _, excluded = prove([(quartic([0.55, 0.55], (0.3, 1.0)), 1.0, (0.5, 0.6, 0.55)),
                                 (quartic([0.55, 0.55], (0.3, 1.0)), 1.0, (0.54, 0.56, 0.55))])
    assert not proven.any() and not excluded.any()


def test_misses_are_proven_only_beyond_the_rounding_bound(prove):
    """No real root: (0, 1] is excluded; a complex pair nearer the axis than rounding resolves (which
    the full solver may report as a hidden double root) or a real root is not."""
    far_pair = [complex(2, 1), complex(2, -1)]
    window = (0.5, 0.6, 0.55)
    _, _, excluded = prove([(quartic([], (0.3, 0.1)) + far_pair, 1.0, window),
                            (quartic([1.5, 3.0], (0.5, 0.2)), 1.0, window),
                            (quartic([], (0.3, 1e-8)) + far_pair, 1.0, window),
                            (quartic([0.999, 3.0], (0.5, 0.2)), 1.0, window)])
    assert excluded.tolist() == [True, True, False, False]


def test_a_predicted_render_in_bands_is_the_plain_render(monkeypatch, device):
    """Bands of a few rows each (the pending pixels of each band are its own): the same picture."""
    import algcl.render

    scene = algcl.load("barth-sextic")
    plain = scene.render(96, 90, predict=False, device=device)
    monkeypatch.setattr(algcl.render, "RAYS_PER_LAUNCH", 96 * 6)  # bands of 6 rows
    predicted = scene.render(96, 90, predict=True, device=device)
    np.testing.assert_array_equal(predicted.hits, plain.hits)
    np.testing.assert_allclose(predicted.rgba, plain.rgba, atol=1e-5)
