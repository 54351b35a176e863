// algcl solver: max degree 24
/* Roots by the derivative chain: Cem Yuksel, "High-Performance Polynomial Root Finding for Graphics",
 * Proc. ACM Comput. Graph. Interact. Tech. 5(3), article 7 (HPG 2022).
 *
 * The roots of p' (the critical points) split (0, 1] into intervals on which p is monotonic, so each
 * holds at most one root, and it is there exactly when p changes sign between the ends; a Newton
 * iteration kept inside the shrinking bracket (bisection when a step leaves it) finds it. The
 * critical points are found the same way from p'', and so on down the chain to a quadratic, solved
 * in closed form. Level k holds p^(k)/k! (coefficients a[j+k] C(j+k, k): the 1/k! keeps them near
 * the size of a's), of degree n - k; level n - 2 is the quadratic.
 *
 * As in the paper's first-root variant, the chain is lazy: a level finds its roots from the left
 * only as far as the level above needs them, and p's first root ends the search. Lane-synchronous
 * (kernels/lanes.cl): every lane of a packet works on the same level and the same interval at once.
 * Level k's roots are kept one slot per interval of level k+1's (a monotonic interval holds at
 * most one root), NO_ROOT in an empty slot, so no lane ever indexes by its own count, and slot j
 * of level k needs only slots <= j below it: the slots are taken column by column (see
 * first_root). No recursion; DEG is
 * fixed at compile time and the chain's arrays are sized exactly (n+1 + n + ... + 3 values).
 *
 * Two additions to the paper's method. Misses first: when Descartes' rule excludes roots in (0, 1)
 * (the transform (x+1)^n p(1/(x+1)) has no sign variation: one Taylor shift) the chain is not built;
 * a miss otherwise costs every critical point down the chain. And critical points are refined to
 * CRITICAL_TOL rather than tol: p' is zero there, so an error e moves p's value by only ~p'' e^2 / 2
 * (1e-7 in double measured no change on the certified suite; in float tol itself is used, as 1e-4
 * cost 0.1% of the ball's agreement on Steiner's surface).
 *
 * Limits. The method sees a root of p only as a sign change between critical points. A root of even
 * multiplicity (a tangent ray, a ray through a double curve) has none: it is a critical point where
 * p is zero, and rounding makes it a near miss about as often as a crossing pair. Such a critical
 * point is reported as a root by the isolators' rule (double_root_within_rounding_lanes in
 * polynomial.cl: the complex pair it stands for lies within lost_pair_width(DEG) of the real axis,
 * and, in float, p there is zero within rounding; in double either suffices), in lost_double_root;
 * a true near miss that close is reported as a hit. Other multiplicities: a
 * triple root has a sign change and is found like a simple one, to ~ eps^(1/3). A close pair of
 * simple roots needs the critical point between them resolved, two critical points too close to tell
 * apart can merge two monotonic intervals (a tiny wiggle of p is then not resolved), and a simple
 * root is refined by Newton until a step is below tol (in s): to about what its condition allows.
 *
 * Cost: docs/solvers.md. At high degree the chain finds several roots a level before the first
 * root of p, each by several Newton steps, where the isolators need a few Taylor shifts.
 */

/* How far off the real axis a double root of the quadratic (DEG 2) may be pushed and still be
 * reported; higher degrees take lost_pair_width (polynomial.cl). Measured on the certified suite:
 * in double, 1e-7 finds 95.9% of the rays through Steiner's double lines, 1e-6 to 1e-2 100%, with
 * no false hit; in float, 3e-4 keeps the ball's agreement at 99.5% on Steiner, 1e-3 drops it to
 * 98.5%. */
#ifdef REAL_DOUBLE
#define YUKSEL_PAIR_WIDTH 1e-6
#define CRITICAL_TOL 1e-7
#else
#define YUKSEL_PAIR_WIDTH 3e-4
#define CRITICAL_TOL 1e-6
#endif

/* Where level k's coefficients start in the chain (levels 0 .. k-1 before it: n+1, n, ... terms). */
#define LEVEL_START(k) ((k) * (DEG + 1) - (k) * ((k) - 1) / 2)

/* In the lanes of `todo`: the root in (lo, hi) of c (degree d) whose values at lo and hi differ in
 * sign, flo having the sign at lo. Newton steps from the midpoint, kept while they stay inside the
 * bracket that each new value shrinks; bisection otherwise. A lane stops when a step is at most tol,
 * or the bracket is that narrow, or, once steps are below near = sqrt(tol), at the second value below
 * eps sum |c_j| x^j (about the rounding in Horner's rule: the steps are then noise; in float at
 * Chmutov's degree 16 they wandered for 5 to 7 more iterations a root in a band wider than tol.
 * Stopping at the first such value cost accuracy: 2.6e-4 to 5.2e-4 in the 99th percentile error of
 * float on Steiner's surface). */
realW SOLVER_FN(bracketed_newton)(const realW *c, int d, realW lo, realW hi, realW flo, real tol, real near,
                       maskW todo)
{
    realW x = (real)0.5 * (lo + hi), root = x;
    intW noisy = 0;
    maskW running = todo;
    for (int it = 0; it < 200 && ANY(running); ++it) {
        realW dv, v = horner_with_derivative_lanes(c, d, x, &dv);
        const maskW left_side = (v < 0) == (flo < 0);
        lo = SELECT(lo, x, left_side);
        hi = SELECT(hi, x, !left_side);
        const maskW done = v == 0 || hi - lo <= tol;
        const realW xn = x - v / dv, mid = (real)0.5 * (lo + hi);
        const maskW inside = xn > lo && xn < hi;
        const realW step = fabs(xn - x);
        const maskW converged = !done && inside && step <= tol;
        maskW noise = running && !done && inside && !converged && step <= near;
        if (ANY(noise)) {
            realW size = 0;
            for (int j = d; j >= 0; --j) size = size * x + fabs(c[j]);
            noise = noise && fabs(v) <= REAL_EPS * size;
            noisy = SELECT(noisy, noisy + 1, noise);
            noise = noise && noisy == 2;
        }
        const maskW stuck = !done && !inside && (mid <= lo || mid >= hi);
        const realW out = SELECT(SELECT(SELECT(mid, x, noise), xn, converged), x, done);
        const maskW finished = running && (done || converged || noise || stuck);
        root = SELECT(root, out, finished);
        running = running && !finished;
        x = SELECT(mid, xn, inside);
    }
    return SELECT(root, x, running);
}

/* The roots of c[0] + c[1] x + c[2] x^2 strictly inside (0, 1), ascending, in r[0] and r[1]
 * (NO_ROOT in a slot without one). */
void SOLVER_FN(quadratic_roots_inside)(const realW *c, realW *r)
{
    const maskW linear = c[2] == 0;
    const realW x = -c[0] / c[1];
    const realW disc = c[1] * c[1] - 4 * c[2] * c[0];
    const realW h = (real)-0.5 * (c[1] + copysign(sqrt(disc), c[1]));
    const realW x1 = h / c[2], x2 = SELECT(x1, c[0] / h, h != 0);
    const realW lo = fmin(x1, x2), hi = fmax(x1, x2);
    const maskW real_pair = !linear && disc >= 0;
    r[0] = SELECT((realW)NO_ROOT, lo, real_pair && lo > 0 && lo < 1);
    r[0] = SELECT(r[0], x, linear && c[1] != 0 && x > 0 && x < 1);
    r[1] = SELECT((realW)NO_ROOT, hi, real_pair && hi > 0 && hi < 1 && hi != lo);
}

/* Whether p (value v at its critical point x; dp: the coefficients of p') has a double root there
 * that rounding turned into a complex pair or a near miss: double_root_within_rounding_lanes
 * (polynomial.cl) with p''(x) from dp. */
maskW SOLVER_FN(lost_double_root)(const realW *a, const realW *dp, realW x, realW v)
{
    realW d2;
    horner_with_derivative_lanes(dp, DEG - 1, x, &d2);
    return double_root_within_rounding_lanes(a, DEG, x, v, d2);
}

/* Whether Descartes' rule of signs excludes roots of p in (0, 1): the transform (x+1)^n p(1/(x+1))
 * (reversal, then a Taylor shift: n(n+1)/2 additions) has no sign variation. A pair of complex roots
 * close to the real axis inside (0, 1) (in Obreschkoff's lens) gives two, so a double root that
 * rounding made complex is not excluded. */
maskW SOLVER_FN(no_sign_variation)(const realW *a)
{
    realW b[DEG + 1];
    for (int k = 0; k <= DEG; ++k) b[k] = a[DEG - k];
    for (int i = 0; i < DEG; ++i)
        for (int j = DEG - 1; j >= i; --j)
            b[j] += b[j + 1];
    maskW positive = MASK_FALSE, negative = MASK_FALSE;
    for (int k = 0; k <= DEG; ++k) {
        positive = positive || b[k] > 0;
        negative = negative || b[k] < 0;
    }
    return !(positive && negative);
}

/* The smallest root in (0, 1] of sum a[k] s^k, or NO_ROOT. */
realW SOLVER_FN(first_root)(const realW *a, real tol)
{
#if DEG == 1
    const realW s = -a[0] / a[1];
    return SELECT((realW)NO_ROOT, s, a[1] != 0 && s > 0 && s <= 1);
#elif DEG == 2
    const realW linear = -a[0] / a[1];
    const realW disc = a[1] * a[1] - 4 * a[2] * a[0];
    /* A double root that rounding made complex: the vertex, as lost_double_root. */
    const realW vertex = -a[1] / (2 * a[2]);
    const maskW lost = vertex > 0 && vertex <= 1 && sqrt(-disc) <= 2 * fabs(a[2]) * (real)YUKSEL_PAIR_WIDTH
                       && zero_within_rounding_lanes(a, DEG, vertex);
    const realW h = (real)-0.5 * (a[1] + copysign(sqrt(disc), a[1]));
    const realW x1 = h / a[2], x2 = SELECT(x1, a[0] / h, h != 0);
    const realW lo = fmin(x1, x2), hi = fmax(x1, x2);
    realW s = SELECT(SELECT((realW)NO_ROOT, hi, hi > 0 && hi <= 1), lo, lo > 0 && lo <= 1);
    s = SELECT(s, SELECT((realW)NO_ROOT, vertex, lost), disc < 0);
    return SELECT(s, SELECT((realW)NO_ROOT, linear, a[1] != 0 && linear > 0 && linear <= 1), a[2] == 0);
#else
    /* The chain: level k (0 <= k <= n-2) is p^(k)/k!, coefficients a[j+k] C(j+k, k), each level
     * from the one above by c'/(k+1) (multiplications only: a level's scaling is its own, rounding
     * it costs an ulp per level). */
    realW chain[LEVEL_START(DEG - 1)];
    maskW nonzero = MASK_FALSE;
    for (int j = 0; j <= DEG; ++j) {
        chain[j] = a[j];
        nonzero = nonzero || a[j] != 0;
    }
    /* Lanes that Descartes' rule settles: a root at s = 1 at most. */
    const maskW open = nonzero && !SOLVER_FN(no_sign_variation)(a);
    realW result = SELECT((realW)NO_ROOT, (realW)1, nonzero && !open && horner_lanes(a, DEG, 1) == 0);
    if (!ANY(open)) return result;
    for (int k = 0; k < DEG - 2; ++k) {
        const realW *c = chain + LEVEL_START(k);
        realW *next = chain + LEVEL_START(k + 1);
        const real inverse = (real)1 / (real)(k + 1);
        for (int j = 0; j < DEG - k; ++j) next[j] = c[j + 1] * ((real)(j + 1) * inverse);
    }

    /* Level k's roots, one slot per interval of level k+1's (slot j ends at k+1's slot j root;
     * its last slot, DEG-1-k, at s = 1). Slot j of level k needs slots <= j of level k+1 only, so
     * the slots are taken column by column: slot j of every level, from the quadratic's up to p's,
     * then slot j+1; each level hands its root up as it goes, keeping the left end and the sign
     * there of its current interval. A packet stops once p's first root is found in every lane:
     * the lazy chain, in step. */
    realW quadratic[2], value[DEG - 2], left[DEG - 2];
    maskW split[DEG - 2];
    SOLVER_FN(quadratic_roots_inside)(chain + LEVEL_START(DEG - 2), quadratic);
    for (int level = 0; level < DEG - 2; ++level) {
        const realW *c = chain + LEVEL_START(level);
        /* The sign just right of s = 0: the first non-zero coefficient (none: the level is zero,
         * the one above constant, and nothing is split). */
        value[level] = 0;
        for (int j = DEG - level; j >= 0; --j) value[level] = SELECT(value[level], c[j], c[j] != 0);
        left[level] = 0;
        split[level] = open && value[level] != 0;
    }
    /* Critical points need less (see the top of the file). */
    const real tol_critical = fmax(tol, CRITICAL_TOL), near = sqrt(tol), near_critical = sqrt(tol_critical);
    maskW searching = open; /* lanes without p's first root yet */
    for (int slot = 0; slot < DEG; ++slot) {
        realW point = slot < 2 ? quadratic[slot] : (realW)NO_ROOT;
        for (int level = DEG - 3; level >= 0; --level) {
            /* The interval (left, x]: up to the point handed up, or to s = 1 in the last slot. */
            const int last = DEG - 1 - level;
            const realW x = slot == last ? (realW)1 : point;
            /* (A lane with p's root needs no more critical points.) */
            const maskW here = searching && (level == 0 || split[level]) && x <= 1 && slot <= last;
            point = NO_ROOT;
            if (!ANY(here)) continue;
            const realW *c = chain + LEVEL_START(level);
            const int d = DEG - level;
            const realW v = horner_lanes(c, d, x);
            const maskW zero = v == 0, change = !zero && (v < 0) != (value[level] < 0);
            realW root = x;
            if (ANY(here && change)) {
                const bool own = level == 0; /* p's root, or a critical point */
                const realW inner = SOLVER_FN(bracketed_newton)(c, d, left[level], x, value[level],
                                                     own ? tol : tol_critical, own ? near : near_critical,
                                                     here && change);
                root = SELECT(x, inner, change);
            }
            maskW is_root = here && (zero || change);
            /* No sign change at one of p's own critical points: a double root turned into a near
             * miss by rounding (see the top of the file)? */
            const maskW flat = here && !zero && !change;
            if (level == 0 && slot < last && ANY(flat))
                is_root = is_root || (flat && SOLVER_FN(lost_double_root)(a, chain + LEVEL_START(1), x, v));
            value[level] = SELECT(value[level], v, here && !zero); /* at a zero the sign is kept */
            left[level] = SELECT(left[level], x, here);
            point = SELECT((realW)NO_ROOT, root, is_root);
        }
        result = SELECT(result, point, searching && point <= 1);
        searching = searching && !(point <= 1);
        if (!ANY(searching)) break;
    }
    return result;
#endif
}
#undef YUKSEL_PAIR_WIDTH
#undef CRITICAL_TOL
#undef LEVEL_START
