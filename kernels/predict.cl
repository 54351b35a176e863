/* Primary rays whose first root is predicted from neighbouring pixels, then proven: in the render
 * programs whose Effects predict (render(predict=True)); algcl/render.py runs the three passes.
 * Lane-generic (kernels/lanes.cl).
 *
 * Pass one (coarse_hits): the full solver on the coarse grid, every COARSE_STEP-th pixel of every
 * COARSE_STEP-th row plus the last column and row. Pass two (render_predicted): a coarse pixel takes
 * its root from pass one, the same number; every other pixel interpolates t^ from the four coarse
 * pixels around it and keeps it only with a proof, on the polynomial the full solver would see
 * (s in (0, 1] on the clipped chord, kernels/trace.cl):
 *   - no root in (0, s^ - delta]: its Bernstein coefficients there all of one sign, each beyond the
 *     rounding bound;
 *   - exactly one root in [s^ - delta, s^ + delta]: p beyond the bound with opposite signs at the
 *     ends and the derivative's Bernstein coefficients there all of one sign beyond the bound
 *     (p strictly monotonic), so the root is simple;
 *   - then a safeguarded Newton iteration inside that bracket, to the solver's tolerance.
 * A pixel whose four coarse neighbours all miss is a predicted miss, proven by Bernstein
 * coefficients of one sign beyond the bound on (0, 1], whole or in PREDICT_MISS_PIECES pieces.
 * Wherever the neighbours disagree, a test fails or the iteration does not settle within
 * PREDICT_STEPS steps, the ray is left to pass three (render_pending), which runs the plain render's
 * primary_ray on those rays gathered into full packets, so the answers are the plain render's.
 *
 * The bound, relative to S = sum |a_k| (which bounds |p| and every Bernstein coefficient on
 * [0, 1]): PREDICT_SLACK * S covers the rounding of the conversion to Bernstein form and of the two
 * de Casteljau splits here (each under 3 (MAXDEG + 1) REAL_EPS S), the full solver's own rounding in
 * its MAXDEPTH halvings (under MAXDEPTH MAXDEG REAL_EPS S) and its hidden double root test
 * (ZERO_SLACK REAL_EPS S), so the full solver can neither find a root where the proof excludes one
 * nor report a double root there.
 *
 * Used only where the program has one factor, one piece (RENDER_PIECES 1) and one ray a pixel.
 */

#define COARSE_STEP 4 /* the coarse grid's spacing in pixels */
#define PREDICT_STEPS 12 /* Newton steps before a lane gives up and runs the full solver */
#define PREDICT_WINDOW 1.0 /* delta: this times the corners' spread about t^ ... */
#define PREDICT_WINDOW_MIN 1e-6 /* ... plus this, in s */
#define PREDICT_PIECES 4 /* an interval without roots is tried whole, then in this many pieces */
#define PREDICT_MISS_PIECES 4 /* ... and a predicted miss's (0, 1] */
#define PREDICT_SLACK ((ZERO_SLACK + (MAXDEPTH + 8) * (MAXDEG + 1)) * REAL_EPS)

/* How a primary ray's root was found (primary_hits' stage output). */
#define STAGE_COARSE 0 /* a coarse pixel: the full solver in pass one */
#define STAGE_PROVEN 1 /* the prediction, proven */
#define STAGE_FAILED 2 /* the full solver, after a test failed */
#define STAGE_UNPREDICTED 3 /* the full solver, no prediction: a coarse neighbour missed */
#define STAGE_OUTSIDE 4 /* outside the clip region: nothing to solve */
#define STAGE_MISSED 5 /* a predicted miss (every corner missed), proven */

/* Coarse points along a side of `size` pixels: pixels 0, COARSE_STEP, 2 COARSE_STEP, ... and the
 * last pixel (the same count on the host: algcl/render.py's coarse_count). */
int coarse_count(int size)
{
    return (size - 1 + COARSE_STEP - 1) / COARSE_STEP + 1;
}

/* The pixel of coarse point i along a side of `size` pixels. */
intW coarse_pixel(intW i, int size)
{
    const intW p = i * COARSE_STEP;
    return SELECT(p, (intW)(size - 1), p > size - 1);
}

/* coarse[index] per lane. */
realW coarse_at(__global const real *coarse, intW index)
{
    realW v = 0;
    UNROLL for (int j = 0; j < LANES; ++j) SET_LANE(v, j, coarse[LANE_INT(index, j)]);
    return v;
}

/* The Bernstein coefficients on [0, 1] of sum a[k] s^k: b[i] = sum_{j<=i} C(i,j)/C(n,j) a[j]. */
void bernstein_of_power(const realW *a, realW *b)
{
    UNROLL for (int i = 0; i <= MAXDEG; ++i) {
        realW sum = 0;
        real c_ij = 1, c_nj = 1; /* C(i, j) and C(n, j), from j = 0 */
        UNROLL for (int j = 0; j <= i; ++j) {
            sum += c_ij / c_nj * a[j];
            c_ij = c_ij * (i - j) / (j + 1);
            c_nj = c_nj * (MAXDEG - j) / (j + 1);
        }
        b[i] = sum;
    }
}

/* de Casteljau at r in [0, 1]: Bernstein coefficients c on [lo, hi] to those on [lo, lo + r (hi - lo)]
 * (left) and on [lo + r (hi - lo), hi] (right). */
void split_bernstein(const realW *c, realW r, realW *left, realW *right)
{
    realW row[MAXDEG + 1];
    UNROLL for (int i = 0; i <= MAXDEG; ++i) row[i] = c[i];
    UNROLL for (int k = 0; k <= MAXDEG; ++k) {
        left[k] = row[0];
        right[MAXDEG - k] = row[MAXDEG - k];
        UNROLL for (int i = 0; i < MAXDEG - k; ++i) row[i] += r * (row[i + 1] - row[i]);
    }
}

/* Whether every c[0..MAXDEG] is beyond `bound` with one sign (per lane). */
maskW one_sign_beyond(const realW *c, realW bound)
{
    maskW above = MASK_TRUE, below = MASK_TRUE;
    UNROLL for (int k = 0; k <= MAXDEG; ++k) {
        above = above && c[k] > bound;
        below = below && c[k] < -bound;
    }
    return above || below;
}

/* Whether p, with Bernstein coefficients c on an interval, has no root there, each of `pieces`
 * equal pieces of it having its coefficients of one sign beyond `bound` (the whole interval first,
 * then the pieces where some lane of `todo` needs them); in the lanes of `todo`. */
maskW excluded_in_pieces(const realW *c, int pieces, realW bound, maskW todo)
{
    maskW clear = todo && one_sign_beyond(c, bound);
    const maskW split = todo && !clear;
    if (pieces == 1 || !ANY(split)) return clear;
    realW rest[MAXDEG + 1], piece[MAXDEG + 1], next[MAXDEG + 1];
    maskW all = split;
    UNROLL for (int k = 0; k <= MAXDEG; ++k) rest[k] = c[k];
    for (int k = 0; k < pieces - 1; ++k) {
        /* rest covers pieces k .. pieces - 1: its first 1 / (pieces - k). */
        split_bernstein(rest, (real)1 / (pieces - k), piece, next);
        all = all && one_sign_beyond(piece, bound);
        UNROLL for (int i = 0; i <= MAXDEG; ++i) rest[i] = next[i];
    }
    all = all && one_sign_beyond(rest, bound);
    return clear || all;
}

/* The proof and the refinement on p = sum a[k] s^k, whose Bernstein coefficients on [0, 1] are b,
 * in the lanes of `todo`: whether p has no root in (0, lo] and exactly one, simple, in [lo, hi]
 * (0 <= lo < hi <= 1), found to within tol from the guess s0 into *root. */
maskW proven_root(const realW *a, const realW *b, realW bound, realW lo, realW hi, realW s0, real tol,
                  maskW todo, realW *root)
{
    realW before[MAXDEG + 1], after[MAXDEG + 1], window[MAXDEG + 1], rest[MAXDEG + 1];
    split_bernstein(b, lo, before, after);
    maskW proven = excluded_in_pieces(before, PREDICT_PIECES, bound, todo);
    if (!ANY(proven)) return proven;
    split_bernstein(after, (hi - lo) / (1 - lo), window, rest);
    /* p's values at the window's ends, beyond the bound with opposite signs ... */
    const realW p_lo = window[0], p_hi = window[MAXDEG];
    proven = proven && ((p_lo > bound && p_hi < -bound) || (p_lo < -bound && p_hi > bound));
    /* ... and p' of one sign: its Bernstein coefficients are MAXDEG (w[i+1] - w[i]) / (hi - lo). */
    realW slope[MAXDEG + 1];
    UNROLL for (int k = 0; k < MAXDEG; ++k) slope[k] = window[k + 1] - window[k];
    slope[MAXDEG] = slope[MAXDEG - 1]; /* MAXDEG coefficients, the last repeated */
    proven = proven && one_sign_beyond(slope, 2 * bound);
    if (!ANY(proven)) return proven;
    /* Newton's method kept inside the bracket [lo, hi], where p changes sign once: a step that
     * leaves the bracket is replaced by a halving. Done when a Newton step is under tol. */
    const maskW rising = p_lo < 0;
    realW s = SELECT((real)0.5 * (lo + hi), s0, s0 > lo && s0 < hi);
    maskW running = proven, settled = MASK_FALSE;
    for (int it = 0; it < PREDICT_STEPS && ANY(running); ++it) {
        realW dp;
        const realW v = horner_with_derivative_lanes(a, MAXDEG, s, &dp);
        const maskW exact = running && v == 0;
        settled = settled || exact;
        running = running && !exact;
        const maskW root_above = (v < 0) == rising;
        lo = SELECT(lo, s, running && root_above);
        hi = SELECT(hi, s, running && !root_above);
        const realW newton = s - v / dp;
        const maskW inside = newton > lo && newton < hi;
        const realW next = SELECT((real)0.5 * (lo + hi), newton, inside);
        const maskW done = running && ((inside && fabs(newton - s) <= tol) || hi - lo <= tol);
        s = SELECT(s, next, running);
        settled = settled || done;
        running = running && !done;
    }
    *root = s;
    return proven && settled;
}

/* The first hit t of each primary ray of pixel (px, py) in its clip interval (t0, t1] (`inside`:
 * whether the ray meets the clip region), by the prediction where it is proven, and *pending: the
 * lanes whose t the full solver must still find (INFINITY here); *stage is how t was found
 * (STAGE_ names; STAGE_FAILED or STAGE_UNPREDICTED for the pending lanes). The factor hit is 0:
 * the program has one. */
realW predicted_hit(const Scene *s, const realW *o, const realW *d, realW t0, realW t1, maskW inside, intW px,
                    intW py, int width, int height, int nx, int ny, __global const real *coarse, maskW *pending,
                    intW *stage)
{
    /* The coarse cell around the pixel: columns xl <= px <= xr, rows yl <= py <= yr. */
    const intW ix = SELECT(px / COARSE_STEP, (intW)(nx - 2), px / COARSE_STEP > nx - 2);
    const intW iy = SELECT(py / COARSE_STEP, (intW)(ny - 2), py / COARSE_STEP > ny - 2);
    const intW cx = SELECT(ix, (intW)0, ix < 0), cy = SELECT(iy, (intW)0, iy < 0);
    const intW cx1 = nx == 1 ? cx : cx + 1, cy1 = ny == 1 ? cy : cy + 1; /* a one-point side: the same point */
    const intW xl = coarse_pixel(cx, width), xr = coarse_pixel(cx1, width);
    const intW yl = coarse_pixel(cy, height), yr = coarse_pixel(cy1, height);
    const realW t00 = coarse_at(coarse, cy * nx + cx), t10 = coarse_at(coarse, cy * nx + cx1);
    const realW t01 = coarse_at(coarse, cy1 * nx + cx), t11 = coarse_at(coarse, cy1 * nx + cx1);
    /* A coarse pixel's own root. */
    const maskW at_left = px == xl, at_top = py == yl;
    const maskW on_grid = (at_left || px == xr) && (at_top || py == yr);
    const realW grid_t = SELECT(SELECT(t11, t01, at_left), SELECT(t10, t00, at_left), at_top);
    /* The prediction: bilinear in the pixel's place in the cell. */
    const realW fx = SELECT(TO_REALW(px - xl) / TO_REALW(xr - xl), (realW)0, xr == xl);
    const realW fy = SELECT(TO_REALW(py - yl) / TO_REALW(yr - yl), (realW)0, yr == yl);
    const realW predicted = (1 - fy) * ((1 - fx) * t00 + fx * t10) + fy * ((1 - fx) * t01 + fx * t11);
    const realW spread = fmax(fmax(fabs(t00 - predicted), fabs(t10 - predicted)),
                              fmax(fabs(t01 - predicted), fabs(t11 - predicted)));
    const maskW corners_hit = isfinite(t00) && isfinite(t10) && isfinite(t01) && isfinite(t11);
    /* The ray's chord as first_hit (trace.cl) re-expresses it: s in (0, 1]. */
    const maskW live = inside && t1 > t0 && !on_grid;
    const realW start = SELECT((realW)0, t0, live), w = SELECT((realW)0, t1 - t0, live);
    const realW s_hat = (predicted - start) / w;
    const realW delta = (real)PREDICT_WINDOW * spread / w + (real)PREDICT_WINDOW_MIN;
    const maskW attempt = live && corners_hit && s_hat - delta < 1 && s_hat + delta > 0;
    /* A miss predicted where every corner misses: no root in (0, 1]. */
    const maskW attempt_miss = live && !isfinite(t00) && !isfinite(t10) && !isfinite(t01) && !isfinite(t11);
    maskW proven = MASK_FALSE, missed = MASK_FALSE;
    realW t = INFINITY;
    if (ANY(attempt || attempt_miss)) {
        realW os[N], ds[N], a[MAXDEG + 1], b[MAXDEG + 1], root, size = 0;
        UNROLL for (int i = 0; i < N; ++i) {
            os[i] = o[i] + start * d[i];
            ds[i] = w * d[i];
        }
        part0_coefficients(os, ds, s->prm, a);
        UNROLL for (int k = 0; k <= MAXDEG; ++k) size += fabs(a[k]);
        const realW bound = PREDICT_SLACK * size;
        bernstein_of_power(a, b);
        missed = excluded_in_pieces(b, PREDICT_MISS_PIECES, bound, attempt_miss);
        if (ANY(attempt)) {
            const realW lo = SELECT(fmax(s_hat - delta, (realW)0), (realW)0, !attempt);
            const realW hi = SELECT(fmin(s_hat + delta, (realW)1), (realW)1, !attempt);
            proven = proven_root(a, b, bound, lo, hi, s_hat, s->tol, attempt, &root);
            t = SELECT(t, start + root * w, proven);
        }
    }
    *pending = inside && !on_grid && !proven && !missed;
    t = SELECT(t, grid_t, on_grid);
    *stage = SELECT(SELECT(SELECT(SELECT((intW)STAGE_OUTSIDE, (intW)STAGE_UNPREDICTED, inside),
                                  (intW)STAGE_FAILED, attempt || attempt_miss),
                           (intW)STAGE_PROVEN, proven),
                    (intW)STAGE_COARSE, on_grid);
    *stage = SELECT(*stage, (intW)STAGE_MISSED, missed);
    return t;
}

/* Pass one: the first hit t of the ray of coarse point k, point k = iy nx + ix at pixel
 * (coarse_pixel(ix), coarse_pixel(iy)), found as the plain render finds it. */
__kernel void coarse_hits(int width, int height, int nx, int ny, __global const real *camera,
                          __global const real *prm, real tol, __global const real *lights,
                          __global const real *material, __global const real *planes, __global real *coarse)
{
    const int first = get_global_id(0) * LANES, count = nx * ny;
    if (first >= count) return;
    const Scene s = {camera, prm, lights, material, planes, tol};
    intW k = first + LANE_INDEX;
    k = SELECT(k, (intW)(count - 1), k > count - 1); /* lanes past the last point repeat it */
    realW u, v, o[N], d[N], t0, t1;
    pixel_point(TO_REALW(coarse_pixel(k % nx, width)), TO_REALW(coarse_pixel(k / nx, height)), width, height,
                &u, &v);
    camera_ray(&s, u, v, o, d);
    intW part = 0;
    const maskW inside = clip_ray(&s, o, d, &t0, &t1);
    const realW t = primary_hit(&s, o, d, t0, t1, inside, &part);
    UNROLL for (int i = 0; i < LANES; ++i)
        if (first + i < count) coarse[first + i] = LANE(t, i);
}

/* Pass two: the render kernel (render.cl) with each ray's first hit from predicted_hit; a pixel
 * whose ray needs the full solver is marked in `pending` (1, else 0) and left to pass three. */
__kernel void render_predicted(int width, int height, int row0, __global const real *camera,
                               __global const real *prm, real tol, __global const real *lights,
                               __global const real *material, __global const real *planes,
                               __global const real *coarse, int nx, int ny, __global uchar *pending,
                               __global float *rgba, __global float *depth, __global float *normal)
{
    const int x0 = get_global_id(0) * TILE_X, y0 = get_global_id(1) * TILE_Y;
    if (x0 >= width || row0 + y0 >= height) return;
    const Scene s = {camera, prm, lights, material, planes, tol};
    const intW px = x0 + LANE_INDEX % TILE_X, py = row0 + y0 + LANE_INDEX / TILE_X;
    realW u, v, o[N], d[N], t0, t1, rgb[3], dist, nrm[3];
    pixel_point(TO_REALW(px), TO_REALW(py), width, height, &u, &v);
    camera_ray(&s, u, v, o, d);
    const maskW inside = clip_ray(&s, o, d, &t0, &t1);
    maskW later;
    intW stage;
    const realW t = predicted_hit(&s, o, d, t0, t1, inside, px, py, width, height, nx, ny, coarse, &later, &stage);
    shade_primary(&s, o, d, t, (intW)0, t0, t1, inside, rgb, &dist, nrm);
    write_tile(width, height, row0, x0, y0, rgb, SELECT((realW)0, (realW)1, isfinite(dist)), dist, nrm, rgba,
               depth, normal);
    UNROLL for (int i = 0; i < LANES; ++i) {
        const int x = x0 + i % TILE_X, y = y0 + i / TILE_X;
        if (x < width && row0 + y < height) pending[(size_t)y * width + x] = LANE_INT(later, i) != 0;
    }
}

/* Pass three: the plain render's rays (primary_ray) of the `count` pixels listed in `pixels`
 * (indices within this band, row-major), LANES of them a work-item: the rays pass two left to the
 * full solver, gathered into full packets. */
__kernel void render_pending(int width, int height, int row0, __global const real *camera,
                             __global const real *prm, real tol, __global const real *lights,
                             __global const real *material, __global const real *planes,
                             __global const int *pixels, int count,
                             __global float *rgba, __global float *depth, __global float *normal)
{
    const int first = get_global_id(0) * LANES;
    if (first >= count) return;
    const Scene s = {camera, prm, lights, material, planes, tol};
    intW k = first + LANE_INDEX;
    k = SELECT(k, (intW)(count - 1), k > count - 1); /* lanes past the last pixel repeat it */
    intW pixel = 0;
    UNROLL for (int j = 0; j < LANES; ++j) SET_LANE_INT(pixel, j, pixels[LANE_INT(k, j)]);
    realW u, v, rgb[3], dist, nrm[3];
    pixel_point(TO_REALW(pixel % width), TO_REALW(row0 + pixel / width), width, height, &u, &v);
    primary_ray(&s, u, v, rgb, &dist, nrm);
    const realW coverage = SELECT((realW)0, (realW)1, isfinite(dist));
    UNROLL for (int i = 0; i < LANES; ++i) {
        if (first + i < count)
            write_lane((size_t)LANE_INT(pixel, i), i, rgb, coverage, dist, nrm, rgba, depth, normal);
    }
}

/* Each pixel's first hit t in double or float as the kernel has it (not the picture's float32
 * distance) and how it was found (STAGE_ names), by the prediction (predict 1, after coarse_hits)
 * or by the full solver alone (predict 0: STAGE_FAILED or STAGE_OUTSIDE), for tests and benchmarks;
 * the band of rows from row0, as render. */
__kernel void primary_hits(int width, int height, int row0, __global const real *camera,
                           __global const real *prm, real tol, __global const real *lights,
                           __global const real *material, __global const real *planes,
                           __global const real *coarse, int nx, int ny, int predict,
                           __global real *t_out, __global int *stage_out)
{
    const int x0 = get_global_id(0) * TILE_X, y0 = get_global_id(1) * TILE_Y;
    if (x0 >= width || row0 + y0 >= height) return;
    const Scene s = {camera, prm, lights, material, planes, tol};
    const intW px = x0 + LANE_INDEX % TILE_X, py = row0 + y0 + LANE_INDEX / TILE_X;
    realW u, v, o[N], d[N], t0, t1, t;
    pixel_point(TO_REALW(px), TO_REALW(py), width, height, &u, &v);
    camera_ray(&s, u, v, o, d);
    const maskW inside = clip_ray(&s, o, d, &t0, &t1);
    intW part = 0, stage;
    if (predict) {
        maskW later;
        t = predicted_hit(&s, o, d, t0, t1, inside, px, py, width, height, nx, ny, coarse, &later, &stage);
        if (ANY(later)) t = SELECT(t, primary_hit(&s, o, d, t0, t1, later, &part), later);
    } else {
        t = primary_hit(&s, o, d, t0, t1, inside, &part);
        stage = SELECT((intW)STAGE_OUTSIDE, (intW)STAGE_FAILED, inside);
    }
    UNROLL for (int i = 0; i < LANES; ++i) {
        const int x = x0 + i % TILE_X, y = y0 + i / TILE_X;
        if (x >= width || row0 + y >= height) continue;
        const size_t pixel = (size_t)y * width + x;
        t_out[pixel] = LANE(t, i);
        stage_out[pixel] = (int)LANE_INT(stage, i);
    }
}
