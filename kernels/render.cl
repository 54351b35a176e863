/* Primary rays through the image plane R + uU + vV (Hanrahan, eq. 6), clipped to the clip region
 * and shaded. One work-item per tile of TILE_X x TILE_Y pixels, a ray packet of LANES rays
 * (kernels/lanes.cl; a tile of one pixel in a scalar program); the host launches a band of rows at
 * a time. Normals are written in the coordinates of the flat's basis B (shade.cl).
 *
 * The program holds only what its scene asks for: the `#if SWITCH` blocks here and in the other
 * render pieces are on the program's defines (algcl/program.py: Effects), and the effect files
 * (layers.cl, mirror.cl, secondary.cl) are included only when used.
 */

#if MODE_NORMALS
/* The normals mode's colours: the unit normal's components from [-1, 1] to [0, 1]. */
void normal_colours(const realW *nrm, realW *colour)
{
    UNROLL for (int c = 0; c < 3; ++c) colour[c] = (real)0.5 + (real)0.5 * nrm[c];
}
#endif

/* The ray from the eye through the image point (u, v): its origin o and direction d. */
void camera_ray(const Scene *s, realW u, realW v, realW *o, realW *d)
{
    const bool perspective = s->camera[CAM_PERSPECTIVE] != 0;
    UNROLL for (int i = 0; i < N; ++i) {
        realW q = s->camera[CAM_R + i] + u * s->camera[CAM_U + i] + v * s->camera[CAM_V + i];
        o[i] = perspective ? (realW)s->camera[CAM_E + i] : q;
        d[i] = perspective ? q - s->camera[CAM_E + i] : (realW)s->camera[CAM_D + i];
    }
}

/* The image point (u, v) of pixel (px, py) of a width x height image, at the pixel's centre. */
void pixel_point(realW px, realW py, int width, int height, realW *u, realW *v)
{
    *u = (2 * (px + (real)0.5)) / width - 1;
    *v = 1 - (2 * (py + (real)0.5)) / height;
}

/* The first hit t of the ray o + t d in its clip interval (t0, t1] (INFINITY where there is none,
 * or where the ray misses the clip region: `inside` false), *part the factor hit. */
realW primary_hit(const Scene *s, const realW *o, const realW *d, realW t0, realW t1, maskW inside, intW *part)
{
    realW t = INFINITY;
    /* A packet whose rays all miss the clip region solves nothing. */
    if (ANY(inside))
        t = SELECT(t, first_hit_in_pieces(o, d, t0, SELECT(t0, t1, inside), s->prm, s->tol, RENDER_PIECES,
                                          0, part), inside);
    return t;
}

/* A primary ray o + t d whose first hit is t (INFINITY on a miss) on factor *part*, in its clip
 * interval (t0, t1] (`inside`: whether it meets the clip region): its colour (rgb), the distance to
 * the hit (INFINITY on a miss) and the unit normal there, in the flat, facing the viewer. */
void shade_primary(const Scene *s, const realW *o, const realW *d, realW t, intW part, realW t0, realW t1,
                   maskW inside, realW *rgb, realW *dist, realW *nrm)
{
    *dist = t * sqrt(dot_lanes(d, d));
    UNROLL for (int k = 0; k < 3; ++k) nrm[k] = 0;
#if MODE_SHADED
    UNROLL for (int c = 0; c < 3; ++c) rgb[c] = s->material[M_BACKGROUND + c];
#endif
#if !MODE_SHADED
    UNROLL for (int c = 0; c < 3; ++c) rgb[c] = 0;
#endif
    const maskW hit = isfinite(t);
    if (ANY(hit)) {
        realW x[N], colour[3], normal[3];
        const realW at = SELECT((realW)0, t, hit); /* a missing lane shades its origin, unseen */
        UNROLL for (int i = 0; i < N; ++i) x[i] = o[i] + at * d[i];
#if MODE_SHADED
        maskW front;
        surface_colour(s, x, d, part, t, hit, colour, normal, &front);
#if TRANSPARENCY
        see_through(s, x, d, part, t1 - t, t, front, hit, colour);
#endif
#if REFLECTION
        mirror(s, x, d, part, t, front, hit, normal, colour);
#endif
        select3(rgb, colour, hit);
        select3(nrm, normal, hit);
#endif
#if MODE_NORMALS
        realW view[3];
        facing_normal(s, x, d, part, normal, view);
        select3(nrm, normal, hit);
        normal_colours(nrm, colour);
        select3(rgb, colour, hit);
#endif
#if MODE_DEPTH
        /* Near is white, far black. */
        const real near = s->material[M_DEPTH_RANGE], far = s->material[M_DEPTH_RANGE + 1];
        UNROLL for (int c = 0; c < 3; ++c) colour[c] = clamp((far - *dist) / (far - near), (real)0, (real)1);
        select3(rgb, colour, hit);
#endif
#if MODE_MASK
        UNROLL for (int c = 0; c < 3; ++c) rgb[c] = SELECT(rgb[c], (realW)1, hit);
#endif
    }
#if CLIP_SURFACE
    /* The clip region's boundary where the ray enters it, a film over everything behind. */
    const maskW entered = inside && t0 > 0;
    UNROLL for (int c = 0; c < 3; ++c)
        rgb[c] += SELECT((realW)0, s->material[M_CLIP_OPACITY] * (s->material[M_CLIP_COLOUR + c] - rgb[c]),
                         entered);
#endif
}

/* One ray from the eye through the image point (u, v): its colour (rgb), the distance to its first
 * hit (INFINITY on a miss) and the unit normal there, in the flat, facing the viewer. */
void primary_ray(const Scene *s, realW u, realW v, realW *rgb, realW *dist, realW *nrm)
{
    realW o[N], d[N], t0, t1;
    intW part = 0;
    camera_ray(s, u, v, o, d);
    const maskW inside = clip_ray(s, o, d, &t0, &t1);
    const realW t = primary_hit(s, o, d, t0, t1, inside, &part);
    shade_primary(s, o, d, t, part, t0, t1, inside, rgb, dist, nrm);
}

#if SUPERSAMPLE
/* A number in [0, 1) from a pixel and a sample number: a fixed integer hash, so a render repeats. */
realW jitter(uintW px, uintW py, uint k)
{
    uintW h = (px * 0x8da6b343u) ^ (py * 0xd8163841u) ^ (k * 0xcb1ab31fu);
    h ^= h >> 16;
    h *= 0x7feb352du;
    h ^= h >> 15;
    h *= 0x846ca68bu;
    h ^= h >> 16;
    return TO_REALW(h >> 8) * (real)(1.0 / 16777216); /* 24 bits: exact in float too */
}

/* AA x AA stratified samples: the pixel is cut into an AA x AA grid and each cell gets one ray at
 * a jittered place in it. Returns their mean colour and the fraction that hit (the pixel's
 * coverage); dist and nrm are the nearest hit's. */
realW supersample(const Scene *s, uintW px, uintW py, int width, int height, realW *rgb, realW *dist,
                  realW *nrm)
{
    realW hits = 0;
    *dist = INFINITY;
    UNROLL for (int c = 0; c < 3; ++c) rgb[c] = nrm[c] = 0;
    for (int k = 0; k < AA * AA; ++k) {
        const realW fx = (k % AA + jitter(px, py, 2 * k)) / AA;
        const realW fy = (k / AA + jitter(px, py, 2 * k + 1)) / AA;
        realW c[3], t, n[3];
        const realW u = (2 * (TO_REALW(px) + fx)) / width - 1, v = 1 - (2 * (TO_REALW(py) + fy)) / height;
        primary_ray(s, u, v, c, &t, n);
        UNROLL for (int j = 0; j < 3; ++j) rgb[j] += c[j] / (AA * AA);
        hits += SELECT((realW)0, (realW)1, isfinite(t));
        const maskW nearer = t < *dist;
        *dist = SELECT(*dist, t, nearer);
        select3(nrm, n, nearer);
    }
    return hits / (AA * AA);
}
#endif

/* Lane i's colour, coverage, distance and normal into pixel `pixel` of the buffers, as float32. */
void write_lane(size_t pixel, int i, const realW *rgb, realW coverage, realW dist, const realW *nrm,
                __global float *rgba, __global float *depth, __global float *normal)
{
    UNROLL for (int c = 0; c < 3; ++c) rgba[4 * pixel + c] = (float)LANE(rgb[c], i);
    rgba[4 * pixel + 3] = (float)LANE(coverage, i);
    depth[pixel] = (float)LANE(dist, i);
    UNROLL for (int c = 0; c < 3; ++c) normal[3 * pixel + c] = (float)LANE(nrm[c], i);
}

/* A tile's pixels into this band's buffers: the tile at column x0, row y0 of the band that starts
 * at image row row0; lane i is pixel (x0 + i % TILE_X, y0 + i / TILE_X) of the band. */
void write_tile(int width, int height, int row0, int x0, int y0, const realW *rgb, realW coverage, realW dist,
                const realW *nrm, __global float *rgba, __global float *depth, __global float *normal)
{
    UNROLL for (int i = 0; i < LANES; ++i) {
        const int x = x0 + i % TILE_X, y = y0 + i / TILE_X;
        if (x >= width || row0 + y >= height) continue; /* a tile cut by the image's edge */
        write_lane((size_t)y * width + x, i, rgb, coverage, dist, nrm, rgba, depth, normal);
    }
}

__kernel void render(int width, int height, int row0, __global const real *camera,
                     __global const real *prm, real tol, __global const real *lights,
                     __global const real *material, __global const real *planes,
                     __global float *rgba, __global float *depth, __global float *normal)
{
    /* The tile's first pixel: column x0, row y0 of this band; lane i is pixel (x0 + i % TILE_X,
     * row0 + y0 + i / TILE_X) of the image. */
    const int x0 = get_global_id(0) * TILE_X, y0 = get_global_id(1) * TILE_Y;
    if (x0 >= width || row0 + y0 >= height) return;
    const Scene s = {camera, prm, lights, material, planes, tol};
    realW rgb[3], dist, nrm[3];
#if SUPERSAMPLE
    const realW coverage = supersample(&s, TO_UINTW(x0 + LANE_INDEX % TILE_X),
                                       TO_UINTW(row0 + y0 + LANE_INDEX / TILE_X), width, height, rgb,
                                       &dist, nrm);
#endif
#if !SUPERSAMPLE
    realW u, v, px = x0 + TO_REALW(LANE_INDEX % TILE_X), py = row0 + y0 + TO_REALW(LANE_INDEX / TILE_X);
    pixel_point(px, py, width, height, &u, &v);
    primary_ray(&s, u, v, rgb, &dist, nrm);
    const realW coverage = SELECT((realW)0, (realW)1, isfinite(dist));
#endif
    write_tile(width, height, row0, x0, y0, rgb, coverage, dist, nrm, rgba, depth, normal);
}
