/* Polynomials sum a[k] s^k on the lane types (lanes.cl): evaluation, Newton polishing, sign
 * variations, a bracketed root and a hidden double root, shared by the solvers and the render. */

/* p(s) = sum a[k] s^k by Horner's rule. */
realW horner_lanes(const realW *a, int degree, realW s)
{
    realW v = a[degree];
    for (int k = degree - 1; k >= 0; --k)
        v = v * s + a[k];
    return v;
}

/* p(s) and p'(s) together. */
realW horner_with_derivative_lanes(const realW *a, int degree, realW s, realW *dp)
{
    realW v = a[degree], dv = 0;
    for (int k = degree - 1; k >= 0; --k) {
        dv = dv * s + v;
        v = v * s + a[k];
    }
    *dp = dv;
    return v;
}

/* Whether p(s) is zero as far as rounding in p's coefficients can tell. */
maskW zero_within_rounding_lanes(const realW *a, int degree, realW s)
{
    realW size = 0, power = 1;
    for (int k = 0; k <= degree; ++k, power *= s) size += fabs(a[k]) * power;
    return fabs(horner_lanes(a, degree, s)) <= ZERO_SLACK * REAL_EPS * size;
}

/* Up to two Newton steps from s, each kept only where it lowers |p|, so that a good root is never
 * made worse (a lane whose first step is refused refuses the second, from the same s, too). */
realW polish_root_lanes(const realW *a, int degree, realW s)
{
    for (int it = 0; it < 2; ++it) {
        realW dp;
        const realW v = horner_with_derivative_lanes(a, degree, s, &dp);
        const realW next = s - v / dp;
        s = SELECT(s, next, dp != 0 && v != 0 && fabs(horner_lanes(a, degree, next)) < fabs(v));
    }
    return s;
}

/* Sign changes along c[0..n] per lane, zeros skipped: Descartes' rule bounds the roots by this count.
 * Where no lane has a zero coefficient (the usual case), the count is that of neighbours of
 * opposite signs; a zero in any lane sends the packet through the count that skips zeros. Both give
 * every lane the same count. */
intW sign_variations_lanes(const realW *c, int n)
{
    maskW zero = c[0] == 0, below = c[0] < 0;
    intW changes = 0;
    for (int k = 1; k <= n; ++k) {
        const maskW negative = c[k] < 0;
        zero = zero || c[k] == 0;
        changes = SELECT(changes, changes + 1, negative != below);
        below = negative;
    }
    if (!ANY(zero)) return changes;
    intW count = 0;
    realW last = 0;
    for (int k = 0; k <= n; ++k) {
        const maskW nonzero = c[k] != 0;
        count = SELECT(count, count + 1, nonzero && last != 0 && (c[k] < 0) != (last < 0));
        last = SELECT(last, c[k], nonzero);
    }
    return count;
}

/* The root of p in (lo, hi), given p(lo) = flo and p(hi) = fhi of opposite signs: Illinois
 * regula falsi (the paper found regula falsi faster than bisection inside an isolating interval;
 * the Illinois rule halves a stale end's value so convergence stays superlinear).
 * In the lanes of `todo`, every lane stepping at once. */
realW illinois_root_lanes(const realW *a, int degree, realW lo, realW hi, realW flo, realW fhi, realW tol,
                          maskW todo)
{
    intW side = 0;
    realW exact = 0;
    maskW running = todo && hi - lo > tol, found = MASK_FALSE;
    for (int it = 0; it < 100 && ANY(running); ++it) {
        realW s = (lo * fhi - hi * flo) / (fhi - flo);
        s = SELECT((real)0.5 * (lo + hi), s, s > lo && s < hi);
        const realW fs = horner_lanes(a, degree, s);
        const maskW zero = running && fs == 0;
        exact = SELECT(exact, s, zero);
        found = found || zero;
        running = running && !zero;
        const maskW same = (fs < 0) == (flo < 0), left = running && same, right = running && !same;
        lo = SELECT(lo, s, left);
        flo = SELECT(flo, fs, left);
        fhi = SELECT(fhi, fhi * (real)0.5, left && side == -1);
        hi = SELECT(hi, s, right);
        fhi = SELECT(fhi, fs, right);
        flo = SELECT(flo, flo * (real)0.5, right && side == 1);
        side = SELECT(SELECT(side, (intW)-1, left), (intW)1, right);
        running = running && hi - lo > tol;
    }
    return SELECT((real)0.5 * (lo + hi), exact, found);
}

/* The root of p in (lo, hi), given p(lo) = flo and p(hi) = fhi of opposite signs, to within tol:
 * Newton's method from the secant's point, kept inside the bracket that each value of p narrows (a
 * step that would leave it, or a flat p, bisects instead, except a step of tol / 2 or less from a
 * point that p's sign tol inside the bracket shows to be within tol of the root). Stops where a step
 * moves s by tol / 2 or less, or the bracket is tol wide (then at its middle). In the lanes of
 * `todo`. */
realW newton_root_lanes(const realW *a, int degree, realW lo, realW hi, realW flo, realW fhi, realW tol,
                        maskW todo)
{
    realW s = (lo * fhi - hi * flo) / (fhi - flo);
    s = SELECT((real)0.5 * (lo + hi), s, s > lo && s < hi);
    maskW running = todo && hi - lo > tol, bracket_only = MASK_FALSE;
    for (int it = 0; it < 100 && ANY(running); ++it) {
        realW dp;
        const realW fs = horner_with_derivative_lanes(a, degree, s, &dp);
        const maskW zero = running && fs == 0;
        running = running && !zero;
        const maskW left = running && (fs < 0) == (flo < 0), right = running && !left;
        lo = SELECT(lo, s, left);
        flo = SELECT(flo, fs, left);
        hi = SELECT(hi, s, right);
        const realW newton = s - fs / dp, middle = (real)0.5 * (lo + hi);
        const maskW inside = newton > lo && newton < hi; /* false for NaN */
        /* A step of tol / 2 or less that leaves the bracket from s, now one of its ends: where p
         * changes sign (or vanishes) between s and the point tol inside the bracket from it, the
         * root is within tol of s, which stays; the bracket's middle would be tens of halvings away.
         * Where it does not, the step points at a root outside the bracket, and the middle is
         * taken. */
        const maskW outward = running && !inside && fabs(newton - s) <= (real)0.5 * tol;
        maskW settled = MASK_FALSE;
        if (ANY(outward)) {
            const realW probe = horner_lanes(a, degree, SELECT(s - tol, s + tol, left));
            settled = outward && (probe == 0 || (probe < 0) != (fs < 0));
        }
        const realW next = SELECT(SELECT(middle, s, settled), newton, inside);
        const maskW small = fabs(next - s) <= (real)0.5 * tol;
        s = SELECT(s, next, running);
        bracket_only = bracket_only || (running && hi - lo <= tol);
        running = running && !small && hi - lo > tol;
    }
    return SELECT(s, (real)0.5 * (lo + hi), bracket_only);
}

/* How far off the real axis rounding may move a double root of a polynomial of this degree, in
 * the units of its interval (0, 1]: LOST_PAIR_WIDTH at degree 4 and below. In double the
 * coefficients a ray yields carry rounding that grows like 2^degree against their values (the
 * Taylor expansion's binomial sums, and P's terms cancelling where a ray starts near the surface),
 * and a double root's pair moves by its square root: 2^((degree - 4) / 2) LOST_PAIR_WIDTH, up to
 * degree 16 (6.4e-5). Measured on exactly tangent rays (algcl.certify.tangent_rays), the pair's
 * width in a kernel's interval reaches 2.1e-7 at degree 3, 1.1e-6 at 4, 1.4e-6 at 6 to 12 and
 * 2.3e-5 at 16 (Chmutov's 16-ic on chords of its clip sphere). In float the width stays
 * LOST_PAIR_WIDTH (wider ones took near misses for hits). */
real lost_pair_width(int degree)
{
#ifdef REAL_DOUBLE
    const int above = (degree < 4 ? 4 : degree > 16 ? 16 : degree) - 4; /* 0 to 12 */
    return (real)LOST_PAIR_WIDTH * sqrt((real)(1 << above));
#else
    return (real)LOST_PAIR_WIDTH;
#endif
}

/* Whether p (value v at its critical point x, where p'' is d2) has a double root there as far as
 * rounding can tell. Two bounds: the complex pair x +- sqrt(-v / c2), c2 = d2 / 2, lies within
 * lost_pair_width(degree) of the real axis (two real roots that close count too), and p is zero
 * within the rounding of evaluating it (zero_within_rounding_lanes). In float both must hold (the
 * pair test alone took shallow extrema for roots, the value test alone 10% of Steiner's random
 * rays). In double either suffices: the rounding of the coefficients themselves (eps times P's
 * terms along the ray, which the solver does not see) exceeds the rounding of evaluating p by up
 * to 1e7 on tangent rays (a_0 = P(o) cancels where a ray starts near the surface), so a pair that
 * close is a tangency whatever p's value; and where p is flat (p'' small against p's terms, near a
 * parabolic point) rounding moves a pair whose value it cannot tell from zero farther than that. A
 * ray passing that close to a tangency is reported as touching it. */
maskW double_root_within_rounding_lanes(const realW *a, int degree, realW x, realW v, realW d2)
{
    const real w = lost_pair_width(degree);
    const maskW near = fabs(v) <= (real)0.5 * fabs(d2) * w * w;
#ifdef REAL_DOUBLE
    return near || zero_within_rounding_lanes(a, degree, x);
#else
    return near && zero_within_rounding_lanes(a, degree, x);
#endif
}

/* A double root of p in [lo, hi] that rounding hid (Descartes' rule then counts no sign change
 * there), or NO_ROOT. Rounding either splits a double root into two real roots closer than the
 * transforms can resolve or turns it into a complex pair a hair off the axis; either way p has a
 * critical point x (a sign change of p'), found by regula falsi, where the rule of
 * double_root_within_rounding_lanes holds. Only intervals narrower than HIDDEN_ROOT_SPAN g^2 are
 * searched, g = lost_pair_width(degree) / LOST_PAIR_WIDTH (1 up to degree 4, 64 at 16): a pair is
 * lost from the counts at about its distance from the axis where the transformed coefficients are
 * exact, and wider searches took near misses for hits (measured on the certified suite at degree
 * <= 4: in float, 1.2e-3 lost 0.3% of Steiner's random rays and 1.5e-4 two thirds of the tangent
 * rays; in double, 5e-7 missed Steiner's double lines, 4e-6 finds them all); above degree 4 the
 * subdivided coefficients' own rounding hides a pair on intervals wider than that (at degree 16, one
 * tangent ray in 66 with a span of 4e-6 g on chords of Chmutov's clip sphere). In the lanes of
 * `todo`. */
realW hidden_double_root_lanes(const realW *a, int degree, realW lo, realW hi, real tol, maskW todo)
{
    const real growth = lost_pair_width(degree) / (real)LOST_PAIR_WIDTH;
    const real span = (real)HIDDEN_ROOT_SPAN * growth * growth;
    const maskW narrow = todo && !(hi - lo > span) && degree >= 2;
    if (!ANY(narrow)) return NO_ROOT;
    realW da[MAXDEG];
    for (int k = 0; k < degree; ++k) da[k] = (k + 1) * a[k + 1];
    const realW flo = horner_lanes(da, degree - 1, lo), fhi = horner_lanes(da, degree - 1, hi);
    const maskW search = narrow && flo != 0 && fhi != 0 && (flo < 0) != (fhi < 0);
    if (!ANY(search)) return NO_ROOT;
    realW d2;
    const realW x = illinois_root_lanes(da, degree - 1, lo, hi, flo, fhi, (realW)tol, search);
    horner_with_derivative_lanes(da, degree - 1, x, &d2);
    const realW v = horner_lanes(a, degree, x);
    return SELECT((realW)NO_ROOT, x, search && double_root_within_rounding_lanes(a, degree, x, v, d2));
}

/* p = a[0..degree] in the lanes of m, the constant 1 elsewhere: a polynomial without roots, which
 * every solver dismisses at once, for a solver run on a whole packet on behalf of some lanes. */
void only_in_lanes(const realW *a, int degree, maskW m, realW *p)
{
    for (int k = 0; k <= degree; ++k) p[k] = SELECT((realW)(k == 0 ? 1 : 0), a[k], m);
}

