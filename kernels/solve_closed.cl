// algcl solver: max degree 4; falls back on bernstein
/* Closed-form roots for degree <= 4, made robust, and checked.
 *
 * Cubic: Cardano with the trigonometric form for three real roots, the one-real-root case taken
 * from the cube root without cancellation (Blinn, "How to solve a cubic equation", IEEE CG&A 2006-07:
 * t = u + v when uv > 0, else t = -q / (u^2 + p/3 + v^2)). Quartic: Ferrari's factorisation into two
 * quadratics through the resolvent cubic's largest root, then refined by Newton's method on the
 * factors' coefficients until the product matches the quartic (the backward-stable step of Orellana
 * & De Michele, ACM TOMS 46(2), 2020, Algorithm 1010), and each quadratic solved in its stable form.
 * Each candidate is polished by Newton steps that must lower |p|; the smallest in (0, 1] wins (NaN,
 * a root that does not exist, never does).
 * Rounding can push a double root's discriminant just below zero (a ray tangent to the surface);
 * values within a few ulps of zero count as zero so such hits are kept.
 *
 * The answer is then checked, because formulas lose roots where two sheets cross (a double root
 * that rounding made complex): no complex pair within 4 lost_pair_width(DEG) of the axis may come
 * before it (for a miss: none in (0, 1]), and a root must be zero within rounding or within tol of p's
 * zero by a Newton step (a Descartes count on the interval before the answer would count the
 * complex pairs in a lens about the interval, far more than the lost ones). A ray that fails the
 * check, or whose leading coefficient is
 * negligible against the others (a ray along an asymptotic direction: a lower degree), goes to the
 * Bernstein isolator (solve_bernstein.cl), which finds such roots (docs/solvers.md has how often).
 *
 * Lane-generic (kernels/lanes.cl): every lane computes the same formulas at once; the branches
 * (one or three real roots of a cubic, a biquadratic) are taken where any lane needs them and
 * selected per lane, and the fallback runs on the packet when a lane needs it.
 */
#if DEG > 4
#error "the closed-form solver handles degree <= 4"
#endif

/* Newton steps from each candidate r[0..DEG-1], each kept only where it lowers |p| (polynomial.cl's
 * polish_root_lanes, in step). The candidates go side by side through Horner's rule, so that their chains
 * of multiply-adds overlap (one candidate after another, each step waits on the one before). In
 * double the refined factors' roots need one step (a second moves the certified suite's largest
 * errors by at most 1.5x); float takes two (one doubles Steiner's largest float error). */
#ifdef REAL_DOUBLE
#define POLISH_STEPS 1
#else
#define POLISH_STEPS 2
#endif
void SOLVER_FN(polish_candidates)(const realW *a, realW *r)
{
    UNROLL for (int it = 0; it < POLISH_STEPS; ++it) {
        realW v[DEG], dv[DEG], next[DEG], w[DEG];
        UNROLL for (int k = 0; k < DEG; ++k) {
            v[k] = a[DEG];
            dv[k] = 0;
        }
        for (int j = DEG - 1; j >= 0; --j)
            UNROLL for (int k = 0; k < DEG; ++k) {
                dv[k] = dv[k] * r[k] + v[k];
                v[k] = v[k] * r[k] + a[j];
            }
        UNROLL for (int k = 0; k < DEG; ++k) {
            next[k] = r[k] - v[k] / dv[k];
            w[k] = a[DEG];
        }
        for (int j = DEG - 1; j >= 0; --j)
            UNROLL for (int k = 0; k < DEG; ++k) w[k] = w[k] * next[k] + a[j];
        UNROLL for (int k = 0; k < DEG; ++k)
            r[k] = SELECT(r[k], next[k], dv[k] != 0 && v[k] != 0 && fabs(w[k]) < fabs(v[k]));
    }
}

/* sqrt that treats tiny negative arguments (rounding of a zero) as zero; negative: NaN. */
realW SOLVER_FN(sqrt_near_zero)(realW v, realW scale)
{
    return sqrt(SELECT(v, (realW)0, v < 0 && v > -64 * REAL_EPS * scale));
}

/* In the lanes of `pair`, a complex pair re +- i im of p: keep in *lost the smallest real part in
 * (0, 1] of a pair within 4 lost_pair_width(DEG) of the axis (a double root rounding may have made
 * complex; the isolator it goes to applies polynomial.cl's rule, double_root_within_rounding_lanes,
 * whose pair bound a flat tangency's value bound can pass: Kummer's tangent rays had pairs at
 * 1.04-1.13 widths). */
void SOLVER_FN(note_pair)(realW re, realW im, maskW pair, realW *lost)
{
    *lost = SELECT(*lost, fmin(*lost, re), pair && fabs(im) <= 4 * lost_pair_width(DEG) && re > 0 && re <= 1);
}

/* The roots of c2 x^2 + c1 x + c0 (c2 != 0), shifted by *shift*, in r[0..1] (stable form: no
 * cancellation); NaN where they are complex, and the pair goes to note_pair. */
void SOLVER_FN(quadratic_roots)(realW c2, realW c1, realW c0, realW shift, realW *r, realW *lost)
{
    const realW d2 = c1 * c1 - 4 * c2 * c0, disc = SOLVER_FN(sqrt_near_zero)(d2, c1 * c1 + fabs(4 * c2 * c0));
    const maskW complex_pair = !(disc >= 0);
    SOLVER_FN(note_pair)(-c1 / (2 * c2) + shift, sqrt(fabs(d2)) / (2 * fabs(c2)), complex_pair, lost);
    const realW h = (real)-0.5 * (c1 + SELECT(disc, -disc, c1 < 0));
    r[0] = h / c2 + shift;
    r[1] = SELECT(r[0], c0 / h + shift, h != 0);
}

/* The real roots of x^3 + b x^2 + c x + d in r[0..2], NaN for those that do not exist; the complex
 * pair of a one-real-root cubic goes to note_pair. */
void SOLVER_FN(monic_cubic_roots)(realW b, realW c, realW d, realW *r, realW *lost)
{
    const realW p = c - b * b / 3, q = 2 * b * b * b / 27 - b * c / 3 + d, shift = -b / 3;
    const realW disc = q * q / 4 + p * p * p / 27, scale = q * q / 4 + fabs(p * p * p / 27);
    const maskW one = disc > 64 * REAL_EPS * scale || p == 0;
    UNROLL for (int k = 0; k < 3; ++k) r[k] = NAN;
    if (ANY(one)) {
        /* One real root t = u + v, u^3 = -q/2 - sign(q) sqrt(disc) (no cancellation), v = -p/(3u). */
        const realW sq = sqrt(fmax(disc, (realW)0));
        const realW u = cbrt_newton(-q / 2 - SELECT(sq, -sq, q < 0));
        const realW v = SELECT((realW)0, -p / (3 * u), u != 0);
        const realW t = SELECT(u + v, -q / (u * u + p / 3 + v * v), p >= 0 && u != 0);
        r[0] = SELECT(r[0], t + shift, one);
        SOLVER_FN(note_pair)(-t / 2 + shift, (real)0.8660254037844386 * fabs(u - v), one, lost); /* sqrt(3)/2 */
    }
    if (ANY(!one)) {
        /* Three real roots (or a double one): trigonometric form, m cos(theta - 2 pi k / 3) with
         * cos(theta) = cos(acos(x) / 3) (maths.cl, no trigonometric builtins) and theta in
         * [0, pi / 3]; r[0] is the largest. */
        const realW m = 2 * sqrt(fmax(-p / 3, (realW)0));
        const realW c = cos_third_acos(fmin(fmax(3 * q / (p * m), (realW)-1), (realW)1));
        const realW sn = (real)0.8660254037844386 * sqrt(fmax(1 - c * c, (realW)0)); /* sqrt(3)/2 sin */
        r[0] = SELECT(m * c + shift, r[0], one);
        r[1] = SELECT(m * (sn - c / 2) + shift, r[1], one);
        r[2] = SELECT(m * (-sn - c / 2) + shift, r[2], one);
    }
}

/* How far (x^2 + f0 x + f1)(x^2 + f2 x + f3) is from x^4 + b x^3 + c x^2 + d x + e, per coefficient;
 * returns the sum of the magnitudes. */
realW SOLVER_FN(factor_residual)(realW b, realW c, realW d, realW e, const realW *f, realW *res)
{
    res[0] = f[0] + f[2] - b;
    res[1] = f[1] + f[0] * f[2] + f[3] - c;
    res[2] = f[0] * f[3] + f[2] * f[1] - d;
    res[3] = f[1] * f[3] - e;
    return fabs(res[0]) + fabs(res[1]) + fabs(res[2]) + fabs(res[3]);
}

/* Newton's method on the factors' coefficients f (Orellana & De Michele's refinement): each step
 * solves J df = -residual, J the Jacobian of the product's coefficients, and is kept only where the
 * residual shrinks. J's first two columns have pivots 1 whatever f is, so elimination needs no
 * pivoting and leaves a 2 x 2 system (a singular one gives no step). Ferrari's factors can be far
 * off when m or w is small or cancels; the refined ones are backward stable. */
void SOLVER_FN(refine_quadratic_factors)(realW b, realW c, realW d, realW e, realW *f)
{
    realW res[4];
    realW size = SOLVER_FN(factor_residual)(b, c, d, e, f, res);
    const realW good = 4 * REAL_EPS * (fabs(b) + fabs(c) + fabs(d) + fabs(e));
    maskW active = size > good; /* most rays: no step needed */
    for (int it = 0; it < 4 && ANY(active); ++it) {
        /* Rows of J | -res: [1 0 1 0], [f2 1 f0 1], [f3 f2 f1 f0], [0 f3 0 f1]. Eliminate the first
         * two columns, then solve for (df2, df3) by Cramer's rule and substitute back. */
        const realW r0 = -res[0], r1 = -res[1] - f[2] * r0, g = f[0] - f[2];
        const realW r2 = -res[2] - f[3] * r0 - f[2] * r1, r3 = -res[3] - f[3] * r1;
        const realW A = f[1] - f[3] - f[2] * g, B = g, C = -f[3] * g, D = f[1] - f[3];
        const realW det = A * D - B * C;
        const realW df2 = (r2 * D - B * r3) / det, df3 = (A * r3 - C * r2) / det;
        const realW df1 = r1 - g * df2 - df3, df0 = r0 - df2;
        realW next[4] = {f[0] + df0, f[1] + df1, f[2] + df2, f[3] + df3}, next_res[4];
        const realW next_size = SOLVER_FN(factor_residual)(b, c, d, e, next, next_res);
        const maskW better = active && next_size < size;
        UNROLL for (int k = 0; k < 4; ++k) {
            f[k] = SELECT(f[k], next[k], better);
            res[k] = SELECT(res[k], next_res[k], better);
        }
        size = SELECT(size, next_size, better);
        active = better && size > good;
    }
}

/* The real roots of x^4 + b x^3 + c x^2 + d x + e in r[0..3], NaN for those that do not exist;
 * complex pairs go to note_pair. */
void SOLVER_FN(monic_quartic_roots)(realW b, realW c, realW d, realW e, realW *r, realW *lost)
{
    const realW shift = -b / 4, b2 = b * b;
    const realW p = c - 3 * b2 / 8, q = d - b * c / 2 + b2 * b / 8;
    const realW s = e - b * d / 4 + b2 * c / 16 - 3 * b2 * b2 / 256;
    const realW scale = fabs(p) + fabs(q) + fabs(s) + 1;
    const maskW biquadratic = fabs(q) <= 64 * REAL_EPS * scale;
    UNROLL for (int k = 0; k < 4; ++k) r[k] = NAN;
    if (ANY(biquadratic)) {
        /* y^4 + p y^2 + s, y^2 = z. */
        realW z[2], ignored = NO_ROOT;
        SOLVER_FN(quadratic_roots)((realW)1, p, s, (realW)0, z, &ignored);
        UNROLL for (int k = 0; k < 2; ++k) {
            const realW y = SOLVER_FN(sqrt_near_zero)(z[k], scale);
            r[2 * k] = SELECT(r[2 * k], y + shift, biquadratic);
            r[2 * k + 1] = SELECT(r[2 * k + 1], -y + shift, biquadratic);
            SOLVER_FN(note_pair)(shift, sqrt(fabs(z[k])), biquadratic && z[k] < 0, lost);
        }
        /* z complex, -p/2 +- i zi: y = +-(x + i zi / (2x)), x = sqrt((|z| - p/2) / 2) */
        const maskW complex_z = biquadratic && !(z[0] == z[0]);
        const realW zi = (real)0.5 * sqrt(fmax(4 * s - p * p, (realW)0));
        const realW x = sqrt((real)0.5 * (hypot(p / 2, zi) - p / 2));
        SOLVER_FN(note_pair)(x + shift, zi / (2 * x), complex_z, lost);
        SOLVER_FN(note_pair)(-x + shift, zi / (2 * x), complex_z, lost);
    }
    if (ANY(!biquadratic)) {
        /* Resolvent: m^3 + p m^2 + (p^2/4 - s) m - q^2/8 = 0 has a positive root m. */
        realW m3[3], ignored = NO_ROOT;
        SOLVER_FN(monic_cubic_roots)(p, p * p / 4 - s, -q * q / 8, m3, &ignored);
        const realW m = fmax(m3[0], fmax(m3[1], m3[2])); /* fmax ignores the NaN of a missing root */
        const realW w = sqrt(2 * m);
        /* y^4 + p y^2 + q y + s = (y^2 + w y + p/2 + m - q/(2w)) (y^2 - w y + p/2 + m + q/(2w)) */
        realW f[4] = {w, p / 2 + m - q / (2 * w), -w, p / 2 + m + q / (2 * w)};
        SOLVER_FN(refine_quadratic_factors)((realW)0, p, q, s, f);
        realW z[4], lost_here = NO_ROOT;
        SOLVER_FN(quadratic_roots)((realW)1, f[0], f[1], shift, z, &lost_here);
        SOLVER_FN(quadratic_roots)((realW)1, f[2], f[3], shift, z + 2, &lost_here);
        const maskW use = !biquadratic && m > 0;
        UNROLL for (int k = 0; k < 4; ++k) r[k] = SELECT(r[k], z[k], use);
        *lost = SELECT(*lost, fmin(*lost, lost_here), use);
    }
}

/* Where the formulas' answer s stands: no complex pair near the axis comes before it (*lost*,
 * note_pair: for a miss, none in (0, 1]), and a root is zero within rounding or within tol of p's
 * zero by a Newton step. */
maskW SOLVER_FN(trusted)(const realW *a, realW s, realW lost, real tol)
{
    realW dp;
    const realW v = horner_with_derivative_lanes(a, DEG, s, &dp);
    const maskW root = zero_within_rounding_lanes(a, DEG, s) || fabs(v) <= fabs(dp) * tol;
    return !(lost < s) && (s == NO_ROOT || root);
}

/* The smallest root in (0, 1] of sum a[k] s^k, or NO_ROOT. */
realW SOLVER_FN(first_root)(const realW *a, real tol)
{
    realW big = 0;
    UNROLL for (int k = 0; k <= DEG; ++k) big = fmax(big, fabs(a[k]));
    const maskW full_degree = fabs(a[DEG]) > REAL_EPS * big; /* else a lower degree: the fallback */
    realW r[4], best = NO_ROOT, lost = NO_ROOT;
#if DEG == 1
    r[0] = -a[0] / a[1];
#elif DEG == 2
    SOLVER_FN(quadratic_roots)(a[2], a[1], a[0], (realW)0, r, &lost);
#elif DEG == 3
    SOLVER_FN(monic_cubic_roots)(a[2] / a[3], a[1] / a[3], a[0] / a[3], r, &lost);
#else
    SOLVER_FN(monic_quartic_roots)(a[3] / a[4], a[2] / a[4], a[1] / a[4], a[0] / a[4], r, &lost);
#endif
    SOLVER_FN(polish_candidates)(a, r);
    UNROLL for (int k = 0; k < DEG; ++k) best = SELECT(best, r[k], r[k] > 0 && r[k] <= 1 && r[k] < best);
    const maskW fallback = !(full_degree && SOLVER_FN(trusted)(a, best, lost, tol));
    if (ANY(fallback)) {
        realW p[DEG + 1];
        only_in_lanes(a, DEG, fallback, p);
        best = SELECT(best, FALLBACK_FN(first_root)(p, tol), fallback);
    }
    return best;
}
#undef POLISH_STEPS
