/* Mixed precision (algcl/mixed.py). Appended to a float program, `intersect_trust` finds the first
 * hit in float and says whether it can vouch for the answer; appended to a double program, `polish`
 * takes the hits it vouched for to double accuracy with Newton steps, and `first_hits` redoes the
 * rays it could not vouch for. `first_hits` is also the plain float and double pass that
 * `algcl accuracy` times: first_hit on (tmin, tmax], as a render calls it on its clipped rays.
 * Uses only first_hit, surface_coefficients and the helpers of polynomial.cl and lane_stack.cl.
 *
 * Lane-generic (kernels/lanes.cl), LANES rays a work-item as a render's packets: each lane does the
 * operations a LANES 1 build does on its ray, so its t, factor and verdict are the same bit for bit
 * at every LANES (tests/test_accuracy.py); a lane whose verdict is settled is masked off, and work no
 * lane needs is skipped. */

#define MIXED_DEPTH 12       /* exclusion: pieces down to 2^-12 of the interval, near a root only */
#define MIXED_MAX_ERROR 1e-3 /* a float root estimated worse than this (of the interval) is redone */
#define MIXED_MAX_LOSS 1e-3  /* coefficients with less than ~10 good bits left are redone */
#define MIXED_NOISE 2        /* coefficient rounding, in REAL_EPS of their size (1, 2 and 8 measured alike) */
/* The pieces mixed_root_free has still to look at: one per level at most, as the left half is
 * searched first and each split pushes one right half. */
LANE_STACK(PieceStack, realW, realW, real, real, LANE, LANE, SET_LANE, SET_LANE, MIXED_DEPTH)

/* Whether every Bernstein coefficient is beyond the noise, all of one sign. */
maskW mixed_one_sign(const realW *b, int n, realW noise)
{
    maskW above = MASK_TRUE, below = MASK_TRUE;
    for (int i = 0; i <= n; ++i) {
        above = above && b[i] > noise;
        below = below && b[i] < -noise;
    }
    return above || below;
}

/* In the lanes of `todo`, whether p (a[0..n] in s) certainly has no root in [0, h], its
 * coefficients being uncertain by `noise` in all (a bound on the noise polynomial's Bernstein
 * coefficients on any part of [0, 1]): Bernstein coefficients of one sign on [0, h], or on each of
 * up to 2^MIXED_DEPTH pieces; true in the other lanes. Each lane searches its own pieces (the one in
 * b, the others on its stack: one a level, at most MIXED_DEPTH) until the packet's last lane is done;
 * the order of a lane's pieces does not change its answer. */
maskW mixed_root_free(const realW *a, int n, realW h, realW noise, maskW todo)
{
    if (!ANY(todo)) return MASK_TRUE;
    /* Bernstein coefficients on [0, h]: b_i = sum_k C(i, k) q_k with q_k = a_k h^k / C(n, k). */
    realW b[MAXDEG + 1], power = 1;
    real choose = 1;
    for (int k = 0; k <= n; ++k) {
        b[k] = a[k] * power / choose;
        power *= h;
        choose = choose * (n - k) / (k + 1);
    }
    for (int i = 1; i <= n; ++i)
        for (int k = n; k >= i; --k) b[k] += b[k - 1];
    PieceStack stack; /* position: unused */
    intW top = 0, level = 0;
    realW unused = 0;
    maskW excluded = MASK_TRUE, searching = todo;
    while (ANY(searching)) {
        const maskW clear = searching && mixed_one_sign(b, n, noise);
        const maskW deepest = searching && !clear && level == MIXED_DEPTH;
        excluded = excluded && !deepest;
        searching = searching && !deepest;
        const maskW split = searching && !clear;
        if (ANY(split)) {
            /* de Casteljau at the middle: the left half stays in b, the right waits on the stack.
             * (solve_bernstein.cl's split, at a degree known only here at run time: that one is
             * unrolled over its DEG, the render's hot loop.) */
            realW row[MAXDEG + 1], left[MAXDEG + 1], right[MAXDEG + 1];
            for (int i = 0; i <= n; ++i) row[i] = b[i];
            for (int r = 0; r <= n; ++r) {
                left[r] = row[0];
                right[n - r] = row[n - r];
                for (int i = 0; i < n - r; ++i) row[i] = (real)0.5 * (row[i] + row[i + 1]);
            }
            push_PieceStack(&stack, split, &top, right, n, unused, level + 1);
            for (int k = 0; k <= n; ++k) b[k] = SELECT(b[k], left[k], split);
            level = SELECT(level, level + 1, split);
        }
        searching = next_from_PieceStack(&stack, searching, clear, &top, b, n, &unused, &level);
    }
    return excluded;
}

/* Every root of P(c + u d) has |u| <= the returned value (Cauchy's bound, over the factors;
 * INFINITY when a leading coefficient vanishes). */
realW mixed_reach(const realW *c, const realW *d, __global const real *prm)
{
    realW a[MAXDEG + 1], reach = 0;
    maskW unbounded = MASK_FALSE;
    for (int part = 0; part < NPARTS; ++part) {
        const int n = surface_coefficients(part, c, d, prm, a);
        unbounded = unbounded || a[n] == 0;
        realW m = 0;
        for (int k = 0; k < n; ++k) m = fmax(m, fabs(a[k] / a[n]));
        reach = fmax(reach, 1 + m);
    }
    return SELECT(reach, (realW)INFINITY, unbounded);
}

/* The ray's interval: (tmin, tmax], an unbounded one narrowed by Cauchy's bound about the ray's
 * point nearest the origin. */
void mixed_interval(const realW *o, const realW *d, __global const real *prm, real tmin, real tmax,
                    realW *t0, realW *t1)
{
    *t0 = tmin;
    *t1 = tmax;
    if (isinf(tmax)) {
        const realW dd = dot_lanes(d, d);
        const realW tc = SELECT((realW)tmin, fmax(-dot_lanes(o, d) / dd, (realW)tmin), dd > 0);
        realW centre[N];
        UNROLL for (int i = 0; i < N; ++i) centre[i] = o[i] + tc * d[i];
        const realW reach = mixed_reach(centre, d, prm) * (1 + (real)1e-3);
        *t0 = fmax((realW)tmin, tc - reach);
        *t1 = tc + reach;
    }
}

/* Rays ray .. ray + LANES - 1, one a lane. */
void mixed_ray(__global const real *origins, __global const real *directions, size_t ray, realW *o, realW *d)
{
    UNROLL for (int i = 0; i < N; ++i) {
        o[i] = load_lanes(origins + i, ray, N);
        d[i] = load_lanes(directions + i, ray, N);
    }
}

/* The first root in (tmin, tmax] per ray, INFINITY where none (first_hit's answer on an empty
 * interval). */
__kernel void first_hits(__global const real *origins, __global const real *directions,
                         __global const real *prm, real tmin, real tmax, real tol, __global real *t_out)
{
    const size_t ray = get_global_id(0) * LANES;
    realW o[N], d[N], t0, t1;
    intW part = 0;
    mixed_ray(origins, directions, ray, o, d);
    mixed_interval(o, d, prm, tmin, tmax, &t0, &t1);
    store_lanes(t_out, ray, 1, first_hit(o, d, t0, t1, prm, tol, &part));
}

/* The first root in (tmin, tmax], its factor (-1: none), and trust[ray] = 1 when the answer holds:
 * the coefficients kept their bits (P and P' at the far end of the interval, recomputed from there,
 * agree with the coefficients' values), the root is a clear one (its estimated error (noise + |p|) / |p'|
 * below MIXED_MAX_ERROR: near-multiple roots, small |P'| and a tolerance not reached all fail it),
 * and no factor has a root before it (Bernstein exclusion on [0, s - margin]; on all of the
 * interval for a miss). */
__kernel void intersect_trust(__global const real *origins, __global const real *directions,
                              __global const real *prm, real tmin, real tmax, real tol,
                              __global real *t_out, __global int *part_out, __global int *trust_out)
{
    const size_t ray = get_global_id(0) * LANES;
    realW o[N], d[N], os[N], ds[N], back[N], rev[N], t0, t1;
    mixed_ray(origins, directions, ray, o, d);
    mixed_interval(o, d, prm, tmin, tmax, &t0, &t1);
    intW part = -1;
    const realW w = t1 - t0;
    maskW trusted = isfinite(w) && w > 0;
    /* An untrusted lane gets an empty interval, which first_hit dismisses at once. */
    realW t = SELECT((realW)INFINITY, first_hit(o, d, t0, SELECT(t0, t1, trusted), prm, tol, &part), trusted);
    part = SELECT(part, (intW)-1, !isfinite(t));
    const realW s = SELECT((realW)1, (t - t0) / w, part >= 0);
    UNROLL for (int i = 0; i < N; ++i) {
        os[i] = o[i] + t0 * d[i];
        ds[i] = w * d[i];
        back[i] = os[i] + ds[i];
        rev[i] = -ds[i];
    }
    /* The verdict is a conjunction over the factors of checks that each depend on that factor alone
     * and on `end`, where the exclusion stops: the hit factor's clear-root test gives a hit its end,
     * a miss keeps end = 1. So the factors can be checked in any order once every lane has its end,
     * and stopping where a check fails saves work without changing the verdict. Here, first every factor's coefficients, what they
     * lost, and in the lanes that hit it the clear-root test; then the exclusion. */
    realW a[NPARTS][MAXDEG + 1], noise[NPARTS], end = s;
    int degree[NPARTS];
    for (int k = 0; k < NPARTS && ANY(trusted); ++k) {
        realW c[MAXDEG + 1], slope;
        const int n = degree[k] = surface_coefficients(k, os, ds, prm, a[k]);
        /* c: the same factor from the far end, c(u) = p(1 - u) in exact arithmetic. */
        surface_coefficients(k, back, rev, prm, c);
        const realW far = horner_with_derivative_lanes(a[k], n, (realW)1, &slope);
        realW size = 0;
        const realW lost = fabs(c[0] - far) + fabs(c[1] + slope);
        for (int i = 0; i <= n; ++i) size += fabs(a[k][i]);
        noise[k] = MIXED_NOISE * REAL_EPS * size + lost;
        trusted = trusted && lost <= MIXED_MAX_LOSS * size;
        const maskW hit = trusted && part == k;
        if (ANY(hit)) {
            realW dp, size_s = 0, bend = 0, power = 1;
            const realW v = horner_with_derivative_lanes(a[k], n, s, &dp);
            for (int i = 0; i <= n; ++i, power *= s) {
                size_s += fabs(a[k][i]) * power;
                if (i >= 2) bend += i * (i - 1) * fabs(a[k][i]) * power / (s * s);
            }
            /* Noise over |p'| is what no float can do better; the Newton step |p| / |p'| is what
             * the tolerance left, which polish removes, so it may be as large as the tolerance.
             * |p''| <= bend on [0, s], so p is monotonic on [s - reach, s]: no other root there. */
            const realW error = (MIXED_NOISE * REAL_EPS * size_s + lost) / fabs(dp), step = fabs(v / dp);
            const realW reach = SELECT(s, fmin(fabs(dp) / bend, s), bend > 0);
            const maskW clear = error <= MIXED_MAX_ERROR && step <= fmax((real)MIXED_MAX_ERROR, 2 * tol)
                                && 4 * (error + step) + 2 * tol < reach;
            trusted = trusted && !(hit && !clear);
            end = SELECT(end, s - (real)0.5 * reach, hit);
        }
    }
    for (int k = 0; k < NPARTS && ANY(trusted); ++k)
        trusted = trusted && mixed_root_free(a[k], degree[k], end, noise[k], trusted && end > 0);
    store_lanes(t_out, ray, 1, t);
    UNROLL for (int j = 0; j < LANES; ++j) {
        part_out[ray + j] = LANE_INT(part, j);
        trust_out[ray + j] = LANE_INT(trusted, j) ? 1 : 0;
    }
}

/* Newton steps on P(x + u d) about the hit x = o + t d (where its expansion is best conditioned),
 * each kept only when it lowers |p|; for the rays with a hit (part >= 0), each lane on its factor. */
__kernel void polish(__global const real *origins, __global const real *directions, __global const int *part,
                     __global const real *prm, __global real *t)
{
    const size_t ray = get_global_id(0) * LANES;
    intW factor = 0;
    UNROLL for (int j = 0; j < LANES; ++j) SET_LANE_INT(factor, j, part[ray + j]);
    realW o[N], d[N], x[N], a[MAXDEG + 1], hit = load_lanes(t, ray, 1);
    mixed_ray(origins, directions, ray, o, d);
    UNROLL for (int i = 0; i < N; ++i) x[i] = o[i] + hit * d[i];
    for (int k = 0; k < NPARTS; ++k) {
        const maskW on = factor == k;
        if (!ANY(on)) continue;
        const int n = surface_coefficients(k, x, d, prm, a);
        hit = SELECT(hit, hit + polish_root_lanes(a, n, (realW)0), on);
    }
    store_lanes(t, ray, 1, hit);
}
