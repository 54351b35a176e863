/* Mixed precision (algcl/mixed.py). Appended to a float program, `intersect_trust` finds the first
 * hit in float and says whether it can vouch for the answer; appended to a double program, `polish`
 * takes the hits it vouched for to double accuracy with Newton steps, and `first_hits` redoes the
 * rays it could not vouch for. `first_hits` is also the plain float and double pass that
 * `algcl accuracy` times: first_hit on (tmin, tmax], as a render calls it on its clipped rays.
 * Uses only first_hit, surface_coefficients and the helpers of common.cl. */

#define MIXED_DEPTH 12       /* exclusion: pieces down to 2^-12 of the interval, near a root only */
#define MIXED_MAX_ERROR 1e-3 /* a float root estimated worse than this (of the interval) is redone */
#define MIXED_MAX_LOSS 1e-3  /* coefficients with less than ~10 good bits left are redone */
#define MIXED_NOISE 2        /* coefficient rounding, in REAL_EPS of their size (1, 2 and 8 measured alike) */

/* Whether every Bernstein coefficient is beyond the noise, all of one sign. */
bool mixed_one_sign(const real *b, int n, real noise)
{
    bool above = true, below = true;
    for (int i = 0; i <= n; ++i) {
        above = above && b[i] > noise;
        below = below && b[i] < -noise;
    }
    return above || below;
}

/* Whether p (a[0..n] in s) certainly has no root in [0, h], its coefficients being uncertain by
 * `noise` in all (a bound on the noise polynomial's Bernstein coefficients on any part of [0, 1]):
 * Bernstein coefficients of one sign on [0, h], or on each of up to 2^MIXED_DEPTH pieces. */
bool mixed_root_free(const real *a, int n, real h, real noise)
{
    real stack[MIXED_DEPTH + 1][MAXDEG + 1], w[MAXDEG + 1];
    int level[MIXED_DEPTH + 1];
    /* Bernstein coefficients on [0, h]: b_i = sum_k C(i, k) q_k with q_k = a_k h^k / C(n, k). */
    real power = 1, choose = 1;
    for (int k = 0; k <= n; ++k) {
        stack[0][k] = a[k] * power / choose;
        power *= h;
        choose = choose * (n - k) / (k + 1);
    }
    for (int i = 1; i <= n; ++i)
        for (int k = n; k >= i; --k) stack[0][k] += stack[0][k - 1];
    level[0] = 0;
    int top = 1;
    while (top > 0) {
        --top;
        if (mixed_one_sign(stack[top], n, noise)) continue;
        if (level[top] == MIXED_DEPTH) return false;
        /* de Casteljau at the middle: the left half replaces this piece, the right goes above. */
        real *left = stack[top], *right = stack[top + 1];
        for (int i = 0; i <= n; ++i) w[i] = left[i];
        right[n] = w[n];
        for (int r = 1; r <= n; ++r) {
            for (int i = 0; i <= n - r; ++i) w[i] = (real)0.5 * (w[i] + w[i + 1]);
            left[r] = w[0];
            right[n - r] = w[n - r];
        }
        level[top + 1] = ++level[top];
        top += 2;
    }
    return true;
}

/* Every root of P(c + u d) has |u| <= the returned value (Cauchy's bound, over the factors;
 * INFINITY when a leading coefficient vanishes). */
real mixed_reach(const real *c, const real *d, __global const real *prm)
{
    real a[MAXDEG + 1], reach = 0;
    for (int part = 0; part < NPARTS; ++part) {
        int n = surface_coefficients(part, c, d, prm, a);
        if (a[n] == 0) return INFINITY;
        real m = 0;
        for (int k = 0; k < n; ++k) m = fmax(m, fabs(a[k] / a[n]));
        reach = fmax(reach, 1 + m);
    }
    return reach;
}

/* The ray's interval: (tmin, tmax], an unbounded one narrowed by Cauchy's bound about the ray's
 * point nearest the origin. */
void mixed_interval(const real *o, const real *d, __global const real *prm, real tmin, real tmax,
                    real *t0, real *t1)
{
    *t0 = tmin;
    *t1 = tmax;
    if (isinf(tmax)) {
        real dd = dot_n(d, d);
        real tc = dd > 0 ? fmax(-dot_n(o, d) / dd, tmin) : tmin;
        real centre[N];
        for (int i = 0; i < N; ++i) centre[i] = o[i] + tc * d[i];
        real reach = mixed_reach(centre, d, prm) * (1 + (real)1e-3);
        *t0 = fmax(tmin, tc - reach);
        *t1 = tc + reach;
    }
}

void mixed_ray(__global const real *origins, __global const real *directions, size_t ray, real *o, real *d)
{
    for (int i = 0; i < N; ++i) {
        o[i] = origins[ray * N + i];
        d[i] = directions[ray * N + i];
    }
}

/* The first root in (tmin, tmax] per ray, INFINITY where none. */
__kernel void first_hits(__global const real *origins, __global const real *directions,
                         __global const real *prm, real tmin, real tmax, real tol, __global real *t_out)
{
    const size_t ray = get_global_id(0);
    real o[N], d[N], t0, t1;
    int part;
    mixed_ray(origins, directions, ray, o, d);
    mixed_interval(o, d, prm, tmin, tmax, &t0, &t1);
    t_out[ray] = t1 > t0 ? first_hit(o, d, t0, t1, prm, tol, &part) : INFINITY;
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
    const size_t ray = get_global_id(0);
    real o[N], d[N], os[N], ds[N], back[N], rev[N], t0, t1;
    mixed_ray(origins, directions, ray, o, d);
    mixed_interval(o, d, prm, tmin, tmax, &t0, &t1);
    int part = -1;
    real w = t1 - t0;
    bool trusted = isfinite(w) && w > 0;
    real t = trusted ? first_hit(o, d, t0, t1, prm, tol, &part) : INFINITY;
    if (!isfinite(t)) part = -1;
    real s = part >= 0 ? (t - t0) / w : 1;
    for (int i = 0; i < N; ++i) {
        os[i] = o[i] + t0 * d[i];
        ds[i] = w * d[i];
        back[i] = os[i] + ds[i];
        rev[i] = -ds[i];
    }
    real end = s;
    /* The factor hit first, then the others in order. */
    for (int j = 0; j < NPARTS && trusted; ++j) {
        int k = part < 0 ? j : j == 0 ? part : j <= part ? j - 1 : j;
        real a[MAXDEG + 1], c[MAXDEG + 1], slope;
        int n = surface_coefficients(k, os, ds, prm, a);
        /* c: the same factor from the far end, c(u) = p(1 - u) in exact arithmetic. */
        surface_coefficients(k, back, rev, prm, c);
        real far = horner_with_derivative(a, n, 1, &slope);
        real size = 0, lost = fabs(c[0] - far) + fabs(c[1] + slope);
        for (int i = 0; i <= n; ++i) size += fabs(a[i]);
        real noise = MIXED_NOISE * REAL_EPS * size + lost;
        if (!(lost <= MIXED_MAX_LOSS * size)) trusted = false;
        if (trusted && k == part) {
            real dp, v = horner_with_derivative(a, n, s, &dp);
            real size_s = 0, bend = 0, power = 1;
            for (int i = 0; i <= n; ++i, power *= s) {
                size_s += fabs(a[i]) * power;
                if (i >= 2) bend += i * (i - 1) * fabs(a[i]) * power / (s * s);
            }
            /* Noise over |p'| is what no float can do better; the Newton step |p| / |p'| is what
             * the tolerance left, which polish removes, so it may be as large as the tolerance.
             * |p''| <= bend on [0, s], so p is monotonic on [s - reach, s]: no other root there. */
            real error = (MIXED_NOISE * REAL_EPS * size_s + lost) / fabs(dp), step = fabs(v / dp);
            real reach = bend > 0 ? fmin(fabs(dp) / bend, s) : s;
            if (!(error <= MIXED_MAX_ERROR && step <= fmax((real)MIXED_MAX_ERROR, 2 * tol)
                  && 4 * (error + step) + 2 * tol < reach)) trusted = false;
            end = s - (real)0.5 * reach;
        }
        if (trusted && end > 0 && !mixed_root_free(a, n, end, noise)) trusted = false;
    }
    t_out[ray] = t;
    part_out[ray] = part;
    trust_out[ray] = trusted ? 1 : 0;
}

/* Newton steps on P(x + u d) about the hit x = o + t d (where its expansion is best conditioned),
 * each kept only when it lowers |p|; for the rays with a hit (part >= 0). */
__kernel void polish(__global const real *origins, __global const real *directions,
                     __global const real *prm, __global const int *part, __global real *t)
{
    const size_t ray = get_global_id(0);
    if (part[ray] < 0) return;
    real o[N], d[N], x[N], a[MAXDEG + 1];
    mixed_ray(origins, directions, ray, o, d);
    for (int i = 0; i < N; ++i) x[i] = o[i] + t[ray] * d[i];
    int n = surface_coefficients(part[ray], x, d, prm, a);
    t[ray] += polish_root(a, n, 0);
}
