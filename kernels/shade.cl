/* Shading a hit: Blinn-Phong under directional and point lights, optionally shadowed, with the
 * intersection curves drawn over it. Lane-generic (kernels/lanes.cl), shadow rays included.
 * Shading happens in the 3-flat that the image's rays span (for 3 coordinates, the space itself):
 * the gradient, view and point-light vectors are projected onto its orthonormal basis B (a
 * directional light comes projected from the host: algcl/render.py), so a slice of a hypersurface
 * is lit like the 3-D surface it is.
 */

/* Add a light of colour c from the unit direction L to the diffuse and specular sums, in the lanes
 * of `on` (lanes facing away from the light add nothing). */
void add_light(const realW *L, __global const real *c, const realW *nrm, const realW *view, int shininess,
               maskW on, realW *diffuse, realW *specular)
{
    realW ln = 0, hn = 0, hh = 0;
    UNROLL for (int k = 0; k < 3; ++k) {
        realW h = L[k] + view[k];
        ln += L[k] * nrm[k];
        hn += h * nrm[k];
        hh += h * h;
    }
    const maskW lit = on && ln > 0;
    if (ANY(lit)) {
        const realW highlight = SELECT((realW)0, pow_int(hn / sqrt(hh), shininess), lit && hn > 0);
        ln = SELECT((realW)0, ln, lit);
        UNROLL for (int k = 0; k < 3; ++k) {
            diffuse[k] += c[k] * ln;
            specular[k] += c[k] * highlight;
        }
    }
}

#if SHADOWS
/* Where the surface blocks the way from x (a hit on factor `part`) towards a light: along L (in
 * the flat's coordinates) up to t = t_light, or to where the ray leaves the clip region, in the
 * lanes of `on`. A facing-away point is in its own shadow and needs no ray. The shadow ray runs
 * through the same factors and solvers as a primary ray, with the root at x divided out
 * (next_hit). Shadows are hard and opaque. */
maskW in_shadow(const Scene *s, const realW *x, intW part, const realW *nrm, const realW *L, realW t_light,
                maskW on)
{
    maskW ask = on && dot3(L, nrm) > 0;
    if (!ANY(ask)) return MASK_FALSE;
    realW dir[N], t0, t1;
    from_flat(s->camera + CAM_BASIS, L, dir);
    ask = ask && clip_ray(s, x, dir, &t0, &t1);
    if (!ANY(ask)) return MASK_FALSE;
    intW blocker = 0;
    return ask && isfinite(next_hit(x, dir, SELECT((realW)0, fmin(t1, t_light), ask), part, s->prm, s->tol,
                                    &blocker));
}
#endif

#if CURVES
/* Whether x lies on one of the intersection curves of the surface with the curve planes n.x = c,
 * drawn M_CURVE_WIDTH pixels wide whatever the surface's slant: the band |f| <= w/2 |grad f| where
 * f = n.x - c is taken as a function of the pixel position. A step of one pixel moves the ray by
 * du = path * U * 2/width (perspective; a parallel ray moves by U * 2/width) and the hit, which
 * stays on the surface, by du - r (nrm.du) / (nrm.r) along the ray r. `path` is the ray parameter
 * from the eye (for reflections: summed over the bounces, which is exact for flat mirrors). */
maskW on_curve(const Scene *s, const realW *x, const realW *nrm, const realW *view, realW path)
{
    __global const real *B = s->camera + CAM_BASIS;
    const realW reach = s->camera[CAM_PERSPECTIVE] != 0 ? path : (realW)1;
    realW U[N], V[N], du[3], dv[3];
    UNROLL for (int i = 0; i < N; ++i) {
        U[i] = s->camera[CAM_U + i];
        V[i] = s->camera[CAM_V + i];
    }
    to_flat(B, U, du);
    to_flat(B, V, dv);
    const realW nv = dot3(nrm, view);
    const realW su = dot3(nrm, du) / nv, sv = dot3(nrm, dv) / nv;
    UNROLL for (int k = 0; k < 3; ++k) {
        du[k] = reach * s->material[M_PIXEL] * (du[k] - su * view[k]);
        dv[k] = reach * s->material[M_PIXEL + 1] * (dv[k] - sv * view[k]);
    }
    const real band = s->material[M_CURVE_WIDTH] / 2; /* pixels either side */
    maskW on = MASK_FALSE;
    for (int k = 0; k < CURVES; ++k) {
        __global const real *plane = s->planes + (CUT_PLANES + k) * PLANE_SIZE;
        realW n_n[N], n[3];
        UNROLL for (int i = 0; i < N; ++i) n_n[i] = plane[i];
        to_flat(B, n_n, n);
        const realW f = dot_lanes(n_n, x) - plane[N], fu = dot3(n, du), fv = dot3(n, dv);
        on = on || f * f <= band * band * (fu * fu + fv * fv);
    }
    return nv != 0 && on; /* seen edge-on: no step along the surface to measure */
}
#endif

/* The colour of the surface at x, hit on factor `part` by a ray along d, `path` along it from the
 * eye; also the unit normal there (in the flat, facing the ray) and which side was hit. Only the
 * lanes of `hit` matter (the others' values are computed, but no shadow ray is traced for them). */
void surface_colour(const Scene *s, const realW *x, const realW *d, intW part, realW path, maskW hit,
                    realW *rgb, realW *nrm, maskW *front)
{
    realW view[3];
    *front = facing_normal(s, x, d, part, nrm, view);
    const int shininess = (int)s->material[M_SHININESS];
    realW diffuse[3], specular[3];
    UNROLL for (int k = 0; k < 3; ++k) {
        diffuse[k] = s->material[M_AMBIENT];
        specular[k] = 0;
    }
#if DIR_LIGHTS
    for (int l = 0; l < DIR_LIGHTS; ++l) { /* not unrolled: with shadows each holds a solve */
        __global const real *light = s->lights + l * LIGHT_SIZE;
        realW L[3];
        UNROLL for (int k = 0; k < 3; ++k) L[k] = light[k];
        maskW lit = hit;
#if SHADOWS
        lit = lit && !in_shadow(s, x, part, nrm, L, (realW)INFINITY, lit);
#endif
        add_light(L, light + N, nrm, view, shininess, lit, diffuse, specular);
    }
#endif
#if POINT_LIGHTS
    for (int l = 0; l < POINT_LIGHTS; ++l) {
        __global const real *light = s->lights + (DIR_LIGHTS + l) * LIGHT_SIZE;
        realW L_n[N], L[3];
        UNROLL for (int i = 0; i < N; ++i) L_n[i] = light[i] - x[i];
        /* Towards the light's place seen in the flat; no fall-off with distance. */
        to_flat(s->camera + CAM_BASIS, L_n, L);
        const realW Llen = sqrt(dot3(L, L));
        maskW lit = hit;
#if SHADOWS
        /* unnormalised, L reaches the light at 1 */
        lit = lit && !in_shadow(s, x, part, nrm, L, (realW)1, lit);
#endif
        UNROLL for (int k = 0; k < 3; ++k) L[k] = SELECT((realW)0, L[k] / Llen, Llen > 0);
        add_light(L, light + N, nrm, view, shininess, lit, diffuse, specular);
    }
#endif
    UNROLL for (int c = 0; c < 3; ++c) {
        const realW colour = SELECT((realW)s->material[M_BACK + c], (realW)s->material[M_FRONT + c], *front);
        rgb[c] = colour * diffuse[c] + s->material[M_SPECULAR] * specular[c];
    }
#if CURVES
    const maskW curve = on_curve(s, x, nrm, view, path);
    UNROLL for (int c = 0; c < 3; ++c) rgb[c] = SELECT(rgb[c], (realW)s->material[M_CURVE_COLOUR + c], curve);
#endif
}
