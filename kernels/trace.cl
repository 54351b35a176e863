/* The first hit along a ray, shared by the render and intersect kernels; lane-generic (lanes.cl). */

/* The first root t in (t0, t1] of P(o + t d), or INFINITY; *part is the factor of P hit there.
 * The ray is re-expressed as o' = o + t0 d, d' = (t1 - t0) d so that the interval becomes s in (0, 1]:
 * the coefficients are then evaluated at a point near the surface on a short segment, and stay
 * well scaled however far away the camera is. Lane-generic: in a packet, lanes with an empty
 * interval get a constant polynomial (d' = 0), which every solver dismisses at once. */
realW first_hit(const realW *o, const realW *d, realW t0, realW t1, __global const real *prm, real tol,
                intW *part)
{
    realW os[N], ds[N];
    const maskW live = t1 > t0;
    t0 = SELECT((realW)0, t0, live);
    const realW w = SELECT((realW)0, t1 - t0, live);
    UNROLL for (int i = 0; i < N; ++i) {
        os[i] = o[i] + t0 * d[i];
        ds[i] = w * d[i];
    }
    realW s = surface_first_root(os, ds, prm, tol, part);
    return SELECT((realW)INFINITY, t0 + s * w, s <= 1 && live);
}

/* In the lanes of m, whether a root found at t on factor `part` is none: at x = o + t d, the
 * first-order distance to the factor's zero set, |P(x)| / |grad P(x)|, exceeds the length of the
 * segment [lo, hi] about t (where no root was found) or CONFIRM_DISTANCE of 1 + |x|. At a root,
 * simple or multiple, tangent or singular, rounding keeps |P| / |grad P| near a rounding's width
 * (a double root's split moves P by its rounding only) or leaves it 0 / 0 (not counted); a root
 * that cancellation on a long piece made up, or a complex pair a visible distance off the surface,
 * is where P is far from zero. */
#ifdef REAL_DOUBLE
#define CONFIRM_DISTANCE 1e-6
#else
#define CONFIRM_DISTANCE 1e-3
#endif
maskW no_root_near(const realW *o, const realW *d, realW lo, realW hi, realW t, intW part,
                   __global const real *prm, maskW m)
{
    realW x[N], still[N], g[N], a[MAXDEG + 1];
    UNROLL for (int i = 0; i < N; ++i) {
        x[i] = o[i] + t * d[i];
        still[i] = 0;
    }
    surface_gradient(part, x, prm, g);
    const realW slope = sqrt(dot_lanes(g, g));
    const realW span = fmin((hi - lo) * sqrt(dot_lanes(d, d)), (real)CONFIRM_DISTANCE * (1 + sqrt(dot_lanes(x, x))));
    maskW none = MASK_FALSE;
    for (int k = 0; k < NPARTS; ++k) {
        const maskW here = m && part == k;
        if (!ANY(here)) continue;
        surface_coefficients(k, x, still, prm, a); /* a[0] = P(x) */
        none = none || (here && fabs(a[0]) > span * slope);
    }
    return none;
}

/* The first root in (t0, t1] as first_hit finds it, the interval cut into `pieces` equal pieces
 * searched in order, each re-expressed about its own start: at high degree, the coefficients over
 * an interval much longer than the surface cancel past what the precision resolves. A lane stops
 * at the first piece holding a root; *part is the factor hit there.
 *
 * With `confirm`, a root found on a piece is sought again on a segment 2^-CONFIRM_LEVELS of the
 * piece wide on each side of it, whose coefficients are expanded next to the root: where the
 * piece's coefficients cancelled (a chord that nearly touches the surface, a distant start), the
 * root moves there to what the precision resolves about it. Where the segment shows no root, the
 * piece's root stands if it may be one (a double root that rounding splits into a complex pair,
 * finer than the segment's tolerance sees) and is dropped if it cannot (`no_root_near`); the
 * search then goes on past the segment, in the same piece up to CONFIRM_RETRIES times (a piece whose
 * coefficients make up one root after another is given up: the next piece starts afresh). */
#define CONFIRM_LEVELS 10
#define CONFIRM_RETRIES 4
realW first_hit_in_pieces(const realW *o, const realW *d, realW t0, realW t1, __global const real *prm,
                          real tol, int pieces, int confirm, intW *part)
{
    if (pieces == 1 && !confirm) return first_hit(o, d, t0, t1, prm, tol, part);
    realW t = INFINITY, from = t0;
    maskW open = t1 > t0;
    intW retries = 0;
    const realW step = (t1 - t0) / pieces, h = step * (real)(1.0 / (1 << CONFIRM_LEVELS));
    for (int k = 0; k < pieces && ANY(open);) {
        const realW a = fmax(t0 + k * step, from), b = k == pieces - 1 ? t1 : t0 + (k + 1) * step;
        const maskW search = open && a < b;
        intW at = 0;
        realW found = first_hit(o, d, SELECT(b, a, search), b, prm, tol, &at);
        maskW hit = search && isfinite(found);
        maskW again = MASK_FALSE;
        if (confirm && ANY(hit)) {
            intW near = 0;
            const realW lo = fmax(found - h, t0), hi = fmin(found + h, t1);
            const realW close = first_hit(o, d, SELECT(hi, lo, hit), hi, prm, tol, &near);
            const maskW moved = hit && isfinite(close);
            const maskW made_up = hit && !moved && no_root_near(o, d, lo, hi, found, at, prm, hit && !moved);
            found = SELECT(found, close, moved);
            at = SELECT(at, near, moved);
            from = SELECT(from, hi, made_up);
            again = made_up && hi < b && retries < CONFIRM_RETRIES;
            retries = SELECT(retries, retries + 1, again);
            hit = hit && !made_up;
        }
        t = SELECT(t, found, hit);
        *part = SELECT(*part, at, hit);
        open = open && !hit;
        /* A lane whose made-up root is dropped searches the rest of the same piece; the others
         * find again what they found there. */
        if (!ANY(again)) {
            ++k;
            retries = 0;
        }
    }
    return t;
}

/* Fujiwara's bound: every root of P(o + t d) has |t| <= the returned value. */
realW root_bound(const realW *o, const realW *d, __global const real *prm)
{
    realW a[MAXDEG + 1], bound = 0;
    for (int part = 0; part < NPARTS; ++part) {
        const int n = surface_coefficients(part, o, d, prm, a);
        /* Over each lane's own degree m: its highest non-zero coefficient. */
        maskW higher = MASK_FALSE;
        for (int m = n; m > 0; --m) {
            const maskW top = !higher && a[m] != 0;
            higher = higher || top;
            if (!ANY(top)) continue;
            for (int k = 1; k <= m; ++k) {
                realW ratio = fabs(a[m - k] / a[m]);
                if (k == m) ratio *= (real)0.5;
                bound = SELECT(bound, fmax(bound, 2 * pow(ratio, (realW)1 / k)), top);
            }
        }
    }
    return bound;
}

/* The middle part's length, in units of 1 + |centre| (the intersect kernel). */
#define NEAR_REACH 4
/* The first root t in (tmin, tmax] along each ray; LANES rays a work-item, one after another. */
__kernel void intersect(__global const real *origins, __global const real *directions,
                        __global const real *prm, real tmin, real tmax, real tol,
                        __global real *t_out)
{
    const size_t ray = get_global_id(0) * LANES;
    realW o[N], d[N];
    UNROLL for (int i = 0; i < N; ++i) {
        o[i] = load_lanes(origins + i, ray, N);
        d[i] = load_lanes(directions + i, ray, N);
    }
    /* No clip sphere here: narrow (tmin, tmax] to where roots can be, measured from the ray's point
     * tc nearest the origin (where surfaces usually are). When the start is far away compared with
     * that region (a distant camera), also start nearer, so that the coefficients are expanded about
     * a point near the surface rather than about the far start, where they cancel. A start that is
     * not far stays exact: moving it rounds the ray, and a ray exactly tangent would be lost. */
    realW dd = dot_lanes(d, d), od = dot_lanes(o, d);
    realW tc = fmax(SELECT((realW)tmin, -od / dd, dd > 0), (realW)tmin); /* in [tmin, tmax] */
    if (!isinf(tmax)) tc = fmin(tc, (realW)tmax);
    realW centre[N], start[N];
    UNROLL for (int i = 0; i < N; ++i) {
        centre[i] = o[i] + tc * d[i];
        start[i] = o[i] + tmin * d[i];
    }
    realW reach = root_bound(centre, d, prm) * (1 + 16 * REAL_EPS);
    reach += (real)1e-3 * (reach + fabs(tc)) + (real)1e-6 / sqrt(dd); /* a root at tc stays inside */
    realW region = sqrt(dot_lanes(centre, centre)) + reach * sqrt(dd);
    maskW far_start = sqrt(dot_lanes(start, start)) > 8 * region;
    realW t0 = SELECT((realW)tmin, fmax(tc - reach, (realW)tmin), far_start);
    /* Past the bound, some slack: a root near tc (say, of a tangent ray) then lies inside the
     * interval, away from its end and from the first bisection point. */
    realW t1 = fmin(tc + reach + (real)0.75 * (tc - t0), (realW)tmax);
    /* Where the bound is loose, (t0, t1] more than 4 NEAR_REACH (1 + |centre|) long (a leading
     * coefficient small against the others: a direction along which P's highest terms nearly
     * vanish), its equal pieces are long against the region about the origin, where a surface of
     * the origin's scale lies, and their coefficients cancel there: (t0, t1] is then searched in
     * three parts, each in INTERSECT_PIECES pieces, the middle one NEAR_REACH (1 + |centre|) long
     * about tc. */
    const realW near = (real)NEAR_REACH * (1 + sqrt(dot_lanes(centre, centre))) / sqrt(dd);
    const maskW loose = t1 - t0 > 4 * near;
    const realW a = SELECT(t1, fmin(fmax(tc - near / 2, t0), t1), loose);
    const realW b = SELECT(t1, fmax(fmin(tc + near / 2, t1), a), loose);
    /* One call site in a loop that is not unrolled: the search's code once in the kernel. */
    realW t = INFINITY, lo = t0, hi = a;
    maskW open = MASK_TRUE;
    intW part = 0;
#pragma unroll 1
    for (int k = 0; k < 3 && ANY(open); ++k) {
        const realW found = first_hit_in_pieces(o, d, SELECT(hi, lo, open), hi, prm, tol, INTERSECT_PIECES,
                                                INTERSECT_CONFIRM, &part);
        t = SELECT(t, found, open);
        open = open && loose && !isfinite(found);
        lo = hi;
        hi = k == 0 ? b : t1;
    }
    store_lanes(t_out, ray, 1, t);
}

/* The compiled surface on its own, for tests and studies: a[k] of one factor f(o + t d) per ray ... */
__kernel void coefficients(__global const real *origins, __global const real *directions,
                           __global const real *prm, int part, __global real *out)
{
    const size_t ray = get_global_id(0) * LANES;
    realW o[N], d[N], a[MAXDEG + 1];
    UNROLL for (int i = 0; i < N; ++i) {
        o[i] = load_lanes(origins + i, ray, N);
        d[i] = load_lanes(directions + i, ray, N);
    }
    surface_coefficients(part, o, d, prm, a);
    UNROLL for (int k = 0; k <= MAXDEG; ++k) store_lanes(out + k, ray, MAXDEG + 1, a[k]);
}

/* ... and the gradient dP/dx per point. */
__kernel void gradient(__global const real *points, __global const real *prm, int part,
                       __global real *out)
{
    const size_t point = get_global_id(0) * LANES;
    realW x[N], g[N];
    UNROLL for (int i = 0; i < N; ++i) x[i] = load_lanes(points + i, point, N);
    surface_gradient((intW)part, x, prm, g);
    UNROLL for (int i = 0; i < N; ++i) store_lanes(out + i, point, N, g[i]);
}
