// algcl solver: max degree 4; falls back on bernstein
/* Closed-form roots for degree <= 4, made robust, and checked.
 *
 * Cubic: Cardano with the trigonometric form for three real roots, the one-real-root case taken
 * from the cube root without cancellation (Blinn, "How to solve a cubic equation", IEEE CG&A 2006-07:
 * t = u + v when uv > 0, else t = -q / (u^2 + p/3 + v^2)). Quartic: Ferrari's factorisation into two
 * quadratics through the resolvent cubic's largest root, then refined by Newton's method on the
 * factors' coefficients until the product matches the quartic (the backward-stable step of Orellana
 * & De Michele, ACM TOMS 46(2), 2020, Algorithm 1010), and each quadratic solved in its stable form.
 * Each candidate is polished by Newton steps that must lower |p|; the smallest in (0, 1] wins.
 * Rounding can push a double root's discriminant just below zero (a ray tangent to the surface);
 * values within a few ulps of zero count as zero so such hits are kept.
 *
 * The answer is then checked, because formulas lose roots where two sheets cross (a double root
 * that rounding made complex): no complex pair within LOST_PAIR_WIDTH of the axis may come before
 * it (for a miss: none in (0, 1]), and a root must be zero within rounding or within tol of p's
 * zero by a Newton step. (A Descartes count before the root was tried first: it counts the complex
 * pairs in a lens about the interval, and sent 12-42% of the rays of a plain render to the
 * fallback.)
 * When the check fails the ray goes to the Bernstein isolator (solve_bernstein.cl), which finds
 * such roots (docs/solvers.md has how often).
 */
#if DEG > 4
#error "the closed-form solver handles degree <= 4"
#endif

/* Keep the smallest candidate in (0, 1]. */
void consider_root(const real *a, real s, real *best)
{
    if (!isfinite(s)) return;
    s = polish_root(a, DEG, s);
    if (s > 0 && s <= 1 && s < *best) *best = s;
}

/* sqrt that treats tiny negative arguments (rounding of a zero) as zero; negative: NaN. */
real sqrt_near_zero(real v, real scale)
{
    if (v < 0 && v > -64 * REAL_EPS * scale) v = 0;
    return sqrt(v);
}

/* A complex pair re +- i im of p: keep in *lost the smallest real part in (0, 1] of a pair within
 * LOST_PAIR_WIDTH of the axis (a double root that rounding may have made complex). */
void note_pair(real re, real im, real *lost)
{
    if (fabs(im) <= (real)LOST_PAIR_WIDTH && re > 0 && re <= 1) *lost = fmin(*lost, re);
}

/* Real roots of c2 x^2 + c1 x + c0 (stable form: no cancellation). Returns their number; a complex
 * pair, shifted by *shift*, goes to note_pair. */
int quadratic_roots(real c2, real c1, real c0, real shift, real *r, real *lost)
{
    if (c2 == 0) {
        if (c1 == 0) return 0;
        r[0] = -c0 / c1;
        return 1;
    }
    real d2 = c1 * c1 - 4 * c2 * c0, disc = sqrt_near_zero(d2, c1 * c1 + fabs(4 * c2 * c0));
    if (isnan(disc)) {
        note_pair(-c1 / (2 * c2) + shift, sqrt(-d2) / (2 * fabs(c2)), lost);
        return 0;
    }
    real h = -(real)0.5 * (c1 + copysign(disc, c1));
    r[0] = h / c2;
    r[1] = h != 0 ? c0 / h : r[0];
    return 2;
}

/* Real roots of x^3 + b x^2 + c x + d. Returns their number; a complex pair goes to note_pair. */
int monic_cubic_roots(real b, real c, real d, real *r, real *lost)
{
    real p = c - b * b / 3, q = 2 * b * b * b / 27 - b * c / 3 + d, shift = -b / 3;
    real disc = q * q / 4 + p * p * p / 27;
    real scale = q * q / 4 + fabs(p * p * p / 27);
    if (disc > 64 * REAL_EPS * scale || p == 0) {
        /* One real root t = u + v, u^3 = -q/2 - sign(q) sqrt(disc) (no cancellation), v = -p/(3u). */
        real sq = sqrt(fmax(disc, (real)0));
        real u = cbrt(-q / 2 - copysign(sq, q));
        real v = u != 0 ? -p / (3 * u) : 0;
        real t = p >= 0 && u != 0 ? -q / (u * u + p / 3 + v * v) : u + v;
        r[0] = t + shift;
        note_pair(-t / 2 + shift, (real)0.8660254037844386 * fabs(u - v), lost); /* sqrt(3)/2 */
        return 1;
    }
    /* Three real roots (or a double one): trigonometric form. */
    real m = 2 * sqrt(-p / 3);
    real arg = clamp(3 * q / (p * m), (real)-1, (real)1);
    real theta = acos(arg) / 3;
    const real third = 2.0943951023931957; /* 2 pi / 3 */
    for (int k = 0; k < 3; ++k) r[k] = m * cos(theta - k * third) + shift;
    return 3;
}

/* How far (x^2 + f0 x + f1)(x^2 + f2 x + f3) is from x^4 + b x^3 + c x^2 + d x + e, per coefficient. */
void factor_residual(real b, real c, real d, real e, const real *f, real *res)
{
    res[0] = f[0] + f[2] - b;
    res[1] = f[1] + f[0] * f[2] + f[3] - c;
    res[2] = f[0] * f[3] + f[2] * f[1] - d;
    res[3] = f[1] * f[3] - e;
}

real residual_size(const real *res)
{
    return fabs(res[0]) + fabs(res[1]) + fabs(res[2]) + fabs(res[3]);
}

/* Newton's method on the factors' coefficients f (Orellana & De Michele's refinement): each step
 * solves J df = -residual, J the Jacobian of the product's coefficients, by Gaussian elimination
 * with partial pivoting, and is kept only while the residual shrinks. Ferrari's factors can be
 * far off when m or w is small or cancels; the refined ones are backward stable. */
void refine_quadratic_factors(real b, real c, real d, real e, real *f)
{
    real res[4];
    factor_residual(b, c, d, e, f, res);
    real size = residual_size(res), good = 4 * REAL_EPS * (fabs(b) + fabs(c) + fabs(d) + fabs(e));
    for (int it = 0; it < 4 && size > good; ++it) { /* most rays: none needed */
        real m[4][5] = {{1, 0, 1, 0, -res[0]},
                        {f[2], 1, f[0], 1, -res[1]},
                        {f[3], f[2], f[1], f[0], -res[2]},
                        {0, f[3], 0, f[1], -res[3]}};
        bool singular = false;
        for (int col = 0; col < 4 && !singular; ++col) {
            int pivot = col;
            for (int row = col + 1; row < 4; ++row)
                if (fabs(m[row][col]) > fabs(m[pivot][col])) pivot = row;
            for (int k = 0; k < 5; ++k) { real t = m[col][k]; m[col][k] = m[pivot][k]; m[pivot][k] = t; }
            singular = m[col][col] == 0;
            for (int row = col + 1; row < 4 && !singular; ++row) {
                real ratio = m[row][col] / m[col][col];
                for (int k = col; k < 5; ++k) m[row][k] -= ratio * m[col][k];
            }
        }
        if (singular) return;
        real step[4], next[4], next_res[4];
        for (int row = 3; row >= 0; --row) {
            real v = m[row][4];
            for (int k = row + 1; k < 4; ++k) v -= m[row][k] * step[k];
            step[row] = v / m[row][row];
        }
        for (int k = 0; k < 4; ++k) next[k] = f[k] + step[k];
        factor_residual(b, c, d, e, next, next_res);
        real next_size = residual_size(next_res);
        if (!(next_size < size)) return;
        for (int k = 0; k < 4; ++k) { f[k] = next[k]; res[k] = next_res[k]; }
        size = next_size;
    }
}

/* Real roots of x^4 + b x^3 + c x^2 + d x + e (Ferrari, through the resolvent cubic). */
int monic_quartic_roots(real b, real c, real d, real e, real *r, real *lost)
{
    real shift = -b / 4, b2 = b * b;
    real p = c - 3 * b2 / 8, q = d - b * c / 2 + b2 * b / 8;
    real s = e - b * d / 4 + b2 * c / 16 - 3 * b2 * b2 / 256;
    int n = 0;
    real scale = fabs(p) + fabs(q) + fabs(s) + 1;
    if (fabs(q) <= 64 * REAL_EPS * scale) {
        /* Biquadratic: y^4 + p y^2 + s, y^2 = z. */
        real z[2], zpair = NO_ROOT;
        int nz = quadratic_roots(1, p, s, 0, z, &zpair);
        for (int k = 0; k < nz; ++k) {
            real y = sqrt_near_zero(z[k], scale);
            if (!isnan(y)) { r[n++] = y + shift; r[n++] = -y + shift; }
            else note_pair(shift, sqrt(-z[k]), lost);
        }
        if (nz == 0) { /* z = -p/2 +- i zi: y = +-(x + i zi / (2x)), x = sqrt((|z| - p/2) / 2) */
            real zi = (real)0.5 * sqrt(fmax(4 * s - p * p, (real)0));
            real x = sqrt((real)0.5 * (hypot(p / 2, zi) - p / 2));
            note_pair(x + shift, zi / (2 * x), lost);
            note_pair(-x + shift, zi / (2 * x), lost);
        }
        return n;
    }
    /* Resolvent: m^3 + p m^2 + (p^2/4 - s) m - q^2/8 = 0 has a positive root m. */
    real m3[3], ignored = NO_ROOT;
    int nm = monic_cubic_roots(p, p * p / 4 - s, -q * q / 8, m3, &ignored);
    real m = m3[0];
    for (int k = 1; k < nm; ++k) m = fmax(m, m3[k]);
    if (!(m > 0)) return 0;
    real w = sqrt(2 * m);
    /* y^4 + p y^2 + q y + s = (y^2 + w y + p/2 + m - q/(2w)) (y^2 - w y + p/2 + m + q/(2w)) */
    real f[4] = {w, p / 2 + m - q / (2 * w), -w, p / 2 + m + q / (2 * w)};
    refine_quadratic_factors(0, p, q, s, f);
    real z[2];
    int nz = quadratic_roots(1, f[0], f[1], shift, z, lost);
    for (int k = 0; k < nz; ++k) r[n++] = z[k] + shift;
    nz = quadratic_roots(1, f[2], f[3], shift, z, lost);
    for (int k = 0; k < nz; ++k) r[n++] = z[k] + shift;
    return n;
}

/* Whether the formulas' answer s stands: no complex pair near the axis comes before it (*lost*,
 * note_pair: for a miss, none in (0, 1]), and a root is zero within rounding or within tol of p's
 * zero by a Newton step. */
bool trusted(const real *a, real s, real lost, real tol)
{
    if (lost < s) return false;
    if (s == NO_ROOT) return true;
    real dp, v = horner_with_derivative(a, DEG, s, &dp);
    return zero_within_rounding(a, DEG, s) || fabs(v) <= fabs(dp) * tol;
}

/* The smallest root in (0, 1] of sum a[k] s^k, or NO_ROOT. A leading coefficient that is
 * negligible against the others lowers the degree (rays along an asymptotic direction). */
real first_root(const real *a, real tol)
{
    real big = 0;
    for (int k = 0; k <= DEG; ++k) big = fmax(big, fabs(a[k]));
    int degree = DEG;
    while (degree > 0 && fabs(a[degree]) <= REAL_EPS * big) --degree;
    real r[4], best = NO_ROOT, lost = NO_ROOT;
    int n = 0;
    if (degree == 1) {
        r[0] = -a[0] / a[1];
        n = 1;
    } else if (degree == 2) {
        n = quadratic_roots(a[2], a[1], a[0], 0, r, &lost);
#if DEG >= 3
    } else if (degree == 3) {
        n = monic_cubic_roots(a[2] / a[3], a[1] / a[3], a[0] / a[3], r, &lost);
#endif
#if DEG >= 4
    } else if (degree == 4) {
        n = monic_quartic_roots(a[3] / a[4], a[2] / a[4], a[1] / a[4], a[0] / a[4], r, &lost);
#endif
    }
    for (int k = 0; k < n; ++k) consider_root(a, r[k], &best);
    return trusted(a, best, lost, tol) ? best : fallback_first_root(a, tol);
}
