/* The clip region: the part of space where the surface is drawn. A sphere, a box, or none (then
 * wherever roots can be), less the half-spaces the cut planes remove. Each is convex, so the part
 * of a ray inside is one interval (t0, t1], and every ray of a render (primary, shadow, reflected,
 * seen-through) is narrowed to it. Lane-generic (kernels/lanes.cl); a lane outside the sphere gets
 * t0 = t1.
 */

#if CLIP_SPHERE
/* The parameter interval (t0, t1) where the ray is inside the clip sphere; false if it misses. */
maskW clip_to_sphere(const realW *o, const realW *d, __global const real *centre, real radius, realW *t0,
                     realW *t1)
{
    realW a = 0, b = 0, c = -radius * radius;
    UNROLL for (int i = 0; i < N; ++i) {
        realW oc = o[i] - centre[i];
        a += d[i] * d[i];
        b += d[i] * oc;
        c += oc * oc;
    }
    realW disc = b * b - a * c;
    maskW inside = disc > 0 && a != 0;
    if (!ANY(inside)) return inside;
    realW h = -(b + copysign(sqrt(disc), b)); /* stable: no cancellation */
    realW r0 = h / a, r1 = c / h;
    *t0 = fmax(fmin(r0, r1), (realW)0);
    *t1 = fmax(r0, r1);
    inside = inside && *t1 > *t0;
    *t1 = SELECT(*t0, *t1, inside);
    return inside;
}
#endif

#if CLIP_BOX
/* The interval where the ray is inside the box centre +- half_width (slabs, one per coordinate). */
maskW clip_to_box(const realW *o, const realW *d, __global const real *centre,
                  __global const real *half_width, realW *t0, realW *t1)
{
    realW lo = 0, hi = INFINITY;
    maskW inside = MASK_TRUE;
    UNROLL for (int i = 0; i < N; ++i) {
        realW below = centre[i] - half_width[i] - o[i], above = centre[i] + half_width[i] - o[i];
        const maskW parallel = d[i] == 0; /* to this slab: inside it or not at all */
        inside = inside && !(parallel && (below > 0 || above < 0));
        realW a = below / d[i], b = above / d[i];
        lo = SELECT(fmax(lo, fmin(a, b)), lo, parallel);
        hi = SELECT(fmin(hi, fmax(a, b)), hi, parallel);
    }
    *t0 = lo;
    *t1 = hi;
    return inside && hi > lo;
}
#endif

#if CLIP_NONE
/* No clip shape: where roots can be, around the ray's point nearest the clip centre as far as
 * Fujiwara's bound reaches (root_bound, trace.cl), with some slack so a root at the bound stays
 * inside; from t = 0 on. Each ray needs the bound's coefficients once more: not free. */
maskW clip_to_bound(const Scene *s, const realW *o, const realW *d, realW *t0, realW *t1)
{
    realW oc[N], p[N];
    UNROLL for (int i = 0; i < N; ++i) oc[i] = o[i] - s->camera[CAM_CENTRE + i];
    const realW dd = dot_lanes(d, d);
    const realW tc = fmax(-dot_lanes(oc, d) / dd, (realW)0);
    UNROLL for (int i = 0; i < N; ++i) p[i] = o[i] + tc * d[i];
    realW reach = root_bound(p, d, s->prm) * (1 + 16 * REAL_EPS);
    reach += (real)1e-3 * (reach + tc) + (real)1e-6 / sqrt(dd);
    *t0 = fmax(tc - reach, (realW)0);
    *t1 = tc + reach;
    return dd > 0 && isfinite(*t1) && *t1 > *t0;
}
#endif

#if CUT_PLANES
/* Narrow (t0, t1] to where the ray keeps n.x <= c: a cut plane removes the half-space its normal
 * n points into. */
maskW cut_by_plane(const realW *o, const realW *d, __global const real *plane, realW *t0, realW *t1)
{
    realW no = 0, nd = 0;
    UNROLL for (int i = 0; i < N; ++i) {
        no += plane[i] * o[i];
        nd += plane[i] * d[i];
    }
    realW f = no - plane[N]; /* n.x - c at the ray's start */
    realW t = -f / nd;
    *t1 = SELECT(*t1, fmin(*t1, t), nd > 0);
    *t0 = SELECT(*t0, fmax(*t0, t), nd < 0);
    return SELECT(*t1 > *t0, f <= 0, nd == 0);
}
#endif

/* The interval (t0, t1], t0 >= 0, of the ray o + t d inside the clip region; false if empty. */
maskW clip_ray(const Scene *s, const realW *o, const realW *d, realW *t0, realW *t1)
{
    maskW inside = MASK_TRUE;
#if CLIP_SPHERE
    inside = clip_to_sphere(o, d, s->camera + CAM_CENTRE, s->camera[CAM_RADIUS], t0, t1);
#endif
#if CLIP_BOX
    inside = clip_to_box(o, d, s->camera + CAM_CENTRE, s->camera + CAM_BOX, t0, t1);
#endif
#if CLIP_NONE
    inside = clip_to_bound(s, o, d, t0, t1);
#endif
#if CUT_PLANES
    for (int k = 0; k < CUT_PLANES && ANY(inside); ++k)
        inside = inside && cut_by_plane(o, d, s->planes + k * PLANE_SIZE, t0, t1);
#endif
    return inside;
}
