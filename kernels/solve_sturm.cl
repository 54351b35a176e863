// algcl solver: max degree 24; falls back on bernstein
/* Sturm sequences with bisection, then regula falsi: the method of POV-Ray's `sturm` option.
 *
 * p0 = p, p1 = p', p(k+1) = -rem(p(k-1), p(k)). The number of sign changes V(x) of the sequence at x
 * drops by the number of distinct real roots in (a, b] between a and b, multiple roots counted once.
 * Bisection keeps the leftmost half that still holds a root until one simple root is bracketed, then
 * Illinois regula falsi refines it. A remainder whose coefficients are all below STURM_ZERO of the
 * dividend's is taken as zero: the sequence then ends at gcd(p, p'), which keeps counting multiple
 * roots (tangent rays) once each. The sequence is computed in the working precision; it is the
 * numerically weakest of the isolators at high degree (see docs/solvers.md), and near a close pair
 * of simple roots a remainder below STURM_ZERO makes it count them once. A count that p's own signs
 * contradict (p changes sign between 0 and the interval taken as the first root's, or between 0
 * and 1 when the counts say no root) sends the ray to the Bernstein isolator (solve_bernstein.cl).
 * So does a count of no root where Descartes' rule on (0, 1) leaves room for some, and a root s found
 * where the rule leaves room for some in (0, s): rounding can turn a double root into a complex pair
 * whose remainder is above STURM_ZERO (tangent rays at degree 16: 36% of them were lost so), and the
 * isolator's search for hidden double roots finds it.
 *
 * Lane-synchronous (kernels/lanes.cl): every lane builds its own sequence and bisects its own
 * interval at once, until the packet's last lane has its answer. The lanes' sequences differ in
 * length and in their degrees, so each p_k is kept leading coefficient first with zeros after it:
 * a division step then eliminates index 0 in every lane whatever its degrees, and p_k(x) is Horner's
 * rule stopped at each lane's degree. Each lane does the scalar method's operations on its values, so
 * a packet's answers are the scalar ones; the lanes that need the Bernstein isolator call it together.
 */
#ifdef REAL_DOUBLE
#define STURM_ZERO 1e-10
#else
#define STURM_ZERO 1e-5
#endif

/* In the lanes of m: u loses its leading coefficient (each coefficient moves up one place). */
void SOLVER_FN(drop_leading)(realW *u, maskW m)
{
    UNROLL for (int j = 0; j < DEG; ++j) u[j] = SELECT(u[j], u[j + 1], m);
    u[DEG] = SELECT(u[DEG], (realW)0, m);
}

/* Builds the sequence in seq (row k: the coefficients of p_k, leading first, of degree deg[k]);
 * returns its length. Rows past a lane's length hold zeros up to the packet's longest. */
intW SOLVER_FN(sturm_sequence)(const realW *a, realW seq[DEG + 1][DEG + 1], intW *deg)
{
    realW big = 0;
    UNROLL for (int k = 0; k <= DEG; ++k) big = fmax(big, fabs(a[k]));
    const maskW nonzero = big != 0;
    const realW unit = SELECT((realW)1, big, nonzero);
    UNROLL for (int j = 0; j <= DEG; ++j) seq[0][j] = a[DEG - j] / unit;
    UNROLL for (int k = 0; k <= DEG; ++k) deg[k] = 0;
    deg[0] = DEG;
    for (;;) { /* a leading coefficient at rounding level: p is of lower degree */
        const maskW lower = nonzero && deg[0] > 0 && fabs(seq[0][0]) <= REAL_EPS;
        if (!ANY(lower)) break;
        SOLVER_FN(drop_leading)(seq[0], lower);
        deg[0] = SELECT(deg[0], deg[0] - 1, lower);
    }
    intW count = SELECT((intW)0, SELECT((intW)2, (intW)1, deg[0] == 0), nonzero);
    deg[1] = SELECT((intW)0, deg[0] - 1, count == 2);
    UNROLL for (int j = 0; j <= DEG; ++j) /* p' */
        seq[1][j] = SELECT((realW)0, TO_REALW(deg[0] - j) * seq[0][j], count == 2 && j < deg[0]);
    maskW building = count == 2;
    for (int c = 2; c <= DEG; ++c) {
        building = building && deg[c - 1] > 0;
        if (!ANY(building)) break;
        /* r = rem(p_(c-2), p_(c-1)): one step per degree that p_(c-2) has above p_(c-1). */
        const intW du = deg[c - 2], dv = deg[c - 1];
        const realW *v = seq[c - 1];
        realW r[DEG + 1];
        UNROLL for (int j = 0; j <= DEG; ++j) r[j] = seq[c - 2][j];
        for (int i = 0; ANY(building && i <= du - dv); ++i) {
            const maskW step = building && i <= du - dv;
            const realW q = r[0] / v[0];
            UNROLL for (int j = 0; j <= DEG; ++j) r[j] = SELECT(r[j], r[j] - q * v[j], step && j <= dv);
            SOLVER_FN(drop_leading)(r, step);
        }
        realW scale = 0, rbig = 0;
        UNROLL for (int j = 0; j <= DEG; ++j) scale = fmax(scale, fabs(seq[c - 2][j]));
        UNROLL for (int j = 0; j <= DEG; ++j) rbig = fmax(rbig, fabs(r[j]));
        building = building && !(rbig <= STURM_ZERO * scale); /* zero remainder: p has a multiple root */
        intW dr = dv - 1;
        for (;;) {
            const maskW lower = building && dr > 0 && fabs(r[0]) <= STURM_ZERO * rbig;
            if (!ANY(lower)) break;
            SOLVER_FN(drop_leading)(r, lower);
            dr = SELECT(dr, dr - 1, lower);
        }
        UNROLL for (int j = 0; j <= DEG; ++j) seq[c][j] = SELECT((realW)0, -r[j] / rbig, building);
        deg[c] = SELECT((intW)0, dr, building);
        count = SELECT(count, (intW)(c + 1), building);
    }
    return count;
}

/* p(x) by Horner's rule for p of at most `most` coefficients after its leading one, `degree` per
 * lane: each lane does horner_lanes()'s operations on its own coefficients. */
realW SOLVER_FN(leading_first_value)(const realW *p, intW degree, int most, realW x)
{
    realW v = p[0];
    for (int j = 1; j <= most; ++j) v = SELECT(v, v * x + p[j], j <= degree);
    return v;
}

intW SOLVER_FN(sturm_sign_changes)(realW seq[DEG + 1][DEG + 1], const intW *deg, intW count, realW x)
{
    intW changes = 0;
    realW last = 0;
    for (int k = 0; k <= DEG && ANY(k < count); ++k) {
        const realW v = SOLVER_FN(leading_first_value)(seq[k], deg[k], DEG - k, x); /* deg[k] <= DEG - k */
        const maskW counted = k < count && v != 0;
        changes = SELECT(changes, changes + 1, counted && last != 0 && (v < 0) != (last < 0));
        last = SELECT(last, v, counted);
    }
    return changes;
}

/* Whether Descartes' rule of signs leaves room for roots of p in (0, 1): the transform
 * (x+1)^n p(1/(x+1)) (reversal, then a Taylor shift: n(n+1)/2 additions) has a sign variation. A
 * complex pair near the real axis inside (0, 1) (in Obreschkoff's lens) gives two: a double root
 * that rounding made complex, which the sequence counts as no root at all. */
maskW SOLVER_FN(may_hold_roots)(const realW *a)
{
    realW b[DEG + 1];
    UNROLL for (int k = 0; k <= DEG; ++k) b[k] = a[DEG - k];
    UNROLL for (int i = 0; i < DEG; ++i)
        UNROLL for (int j = DEG - 1; j >= i; --j)
            b[j] += b[j + 1];
    return sign_variations_lanes(b, DEG) > 0;
}

/* Whether p's values contradict "no root of p in (0, x)": its sign at 0 and at x differ. */
maskW SOLVER_FN(sign_change_before)(const realW *a, realW x)
{
    const realW fx = horner_lanes(a, DEG, x);
    return a[0] != 0 && fx != 0 && (a[0] < 0) != (fx < 0);
}

realW SOLVER_FN(first_root)(const realW *a, real tol)
{
    realW seq[DEG + 1][DEG + 1];
    intW deg[DEG + 1];
    const intW count = SOLVER_FN(sturm_sequence)(a, seq, deg);
    realW lo = 0, hi = 1, result = NO_ROOT;
    intW vlo = SOLVER_FN(sturm_sign_changes)(seq, deg, count, lo), vhi = SOLVER_FN(sturm_sign_changes)(seq, deg, count, hi);
    /* Per lane: still without an answer, still bisecting, and for the Bernstein isolator. */
    maskW active = count >= 2;
    const maskW none = active && vlo - vhi <= 0;
    maskW fallback = none && SOLVER_FN(sign_change_before)(a, (realW)1);
    /* No root counted and none contradicting it: a hidden double root is still possible where
     * Descartes' rule cannot exclude roots; the Bernstein isolator searches for it. */
    const maskW unsure = none && !fallback;
    if (ANY(unsure)) fallback = fallback || (unsure && SOLVER_FN(may_hold_roots)(a));
    active = active && !none;
    maskW bisecting = active;
    for (int it = 0; it < 200 && ANY(bisecting); ++it) {
        maskW bracketed = bisecting && vlo - vhi == 1;
        if (ANY(bracketed)) {
            const realW flo = horner_lanes(a, DEG, lo), fhi = horner_lanes(a, DEG, hi);
            bracketed = bracketed && flo != 0 && fhi != 0 && (flo < 0) != (fhi < 0);
            if (ANY(bracketed)) {
                const maskW contradicted = bracketed && SOLVER_FN(sign_change_before)(a, lo);
                const maskW refine = bracketed && !contradicted;
                fallback = fallback || contradicted;
                const realW s = illinois_root_lanes(a, DEG, lo, hi, flo, fhi, (realW)tol, refine);
                result = SELECT(result, s, refine);
                active = active && !bracketed;
                bisecting = bisecting && !bracketed;
            }
        }
        bisecting = bisecting && hi - lo > tol; /* else a root of even multiplicity, or a cluster */
        const realW mid = (real)0.5 * (lo + hi);
        const intW vmid = SOLVER_FN(sturm_sign_changes)(seq, deg, count, mid);
        const maskW left = bisecting && vlo - vmid >= 1, right = bisecting && !(vlo - vmid >= 1);
        hi = SELECT(hi, mid, left);
        vhi = SELECT(vhi, vmid, left);
        lo = SELECT(lo, mid, right);
        vlo = SELECT(vlo, vmid, right);
    }
    /* Lanes that bisected down to the tolerance (or for 200 steps) without a bracket. */
    const maskW contradicted = active && SOLVER_FN(sign_change_before)(a, lo);
    fallback = fallback || contradicted;
    result = SELECT(result, (real)0.5 * (lo + hi), active && !contradicted);
    /* A root found at s: the counts say none before it, but a double root there may have been lost
     * to rounding as above; where Descartes' rule on (0, r), r = (1 - 2^-10) s (p(r x) on (0, 1),
     * the interval ending short of s so that s's own sign change does not count), leaves room for
     * roots, the isolator decides. */
    const maskW found = result <= 1 && !fallback;
    if (ANY(found)) {
        realW q[DEG + 1], power = 1;
        const realW r = result * (1 - (real)0.0009765625);
        UNROLL for (int k = 0; k <= DEG; ++k, power *= r) q[k] = a[k] * power;
        fallback = fallback || (found && SOLVER_FN(may_hold_roots)(q));
    }
    if (ANY(fallback)) {
        realW p[DEG + 1];
        only_in_lanes(a, DEG, fallback, p);
        result = SELECT(result, FALLBACK_FN(first_root)(p, tol), fallback);
    }
    return result;
}
#undef STURM_ZERO
