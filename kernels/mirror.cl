/* Mirror reflection, to BOUNCES bounces. Only in programs whose scene has a reflectivity above 0.
 * A loop, not recursion: each bounce follows one reflected ray, so no stack is needed.
 */

/* The colour c_0 seen at a ray's first hit (at x, on factor `part`, side `front`, unit normal nrm
 * in the flat facing the ray) becomes
 *     (1 - r_0) c_0 + r_0 ((1 - r_1) c_1 + r_1 (... c_k))
 * r_j being the reflectivity of the side hit at bounce j and c_j the colour seen there (with
 * transparency, through that hit's layers); a reflected ray that leaves the clip region sees the
 * background, and the last bounce's colour counts whole. In the lanes of `hit`; a lane goes on
 * while its reflected ray finds the surface. */
void mirror(const Scene *s, const realW *x0, const realW *d0, intW part, realW path, maskW front,
            maskW hit, const realW *nrm0, realW *rgb)
{
    __global const real *B = s->camera + CAM_BASIS;
    /* of what the next bounce sees */
    realW weight = side_value(s, M_REFLECT, front);
    UNROLL for (int c = 0; c < 3; ++c) rgb[c] *= 1 - weight;
    realW x[N], d[N], nrm[3];
    UNROLL for (int i = 0; i < N; ++i) {
        x[i] = x0[i];
        d[i] = d0[i];
    }
    UNROLL for (int k = 0; k < 3; ++k) nrm[k] = nrm0[k];
    maskW on = hit && weight > 0;
    for (int bounce = 1; bounce <= BOUNCES && ANY(on); ++bounce) {
        /* r = d - 2 (d.n) n in the flat: the reflected ray stays in it, and |r| = |d|. */
        realW d_flat[3];
        to_flat(B, d, d_flat);
        const realW dn = dot3(d_flat, nrm);
        UNROLL for (int k = 0; k < 3; ++k) d_flat[k] -= 2 * dn * nrm[k];
        from_flat(B, d_flat, d);
        realW t0 = 0, t1 = 0, t = INFINITY;
        intW next = part;
        const maskW inside = on && clip_ray(s, x, d, &t0, &t1);
        if (ANY(inside))
            t = SELECT(t, next_hit(x, d, SELECT((realW)0, t1, inside), part, s->prm, s->tol, &next), inside);
        /* Out of the clip region or no hit: the background. */
        const maskW gone = on && !isfinite(t);
        UNROLL for (int c = 0; c < 3; ++c)
            rgb[c] += SELECT((realW)0, weight * s->material[M_BACKGROUND + c], gone);
        on = on && !gone;
        if (!ANY(on)) return;
        const realW step = SELECT((realW)0, t, on);
        UNROLL for (int i = 0; i < N; ++i) x[i] += step * d[i];
        path += step;
        part = SELECT(part, next, on);
        realW c[3], normal[3];
        maskW side;
        surface_colour(s, x, d, part, path, on, c, normal, &side);
        select3(nrm, normal, on);
        front = SELECT(front, side, on);
#if TRANSPARENCY
        see_through(s, x, d, part, t1 - t, path, front, on, c);
#endif
        const realW r = bounce < BOUNCES ? side_value(s, M_REFLECT, front) : (realW)0;
        UNROLL for (int k = 0; k < 3; ++k) rgb[k] += SELECT((realW)0, weight * (1 - r) * c[k], on);
        weight = SELECT(weight, weight * r, on);
        on = on && weight > 0;
    }
}
