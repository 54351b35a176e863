/* Transparency: see through the surface to its later layers, front to back, the way surf and
 * SURFER show the inside of a closed surface. Only in programs whose scene has an opacity below 1.
 */

/* The colour c_0 seen at a ray's first layer (at x, on factor `part`, side `front`) becomes
 *     a_0 c_0 + (1 - a_0) (a_1 c_1 + (1 - a_1) (... + (1 - a_k) background))
 * over up to LAYERS layers, a_k being the opacity of the side the ray meets at layer k. Each later
 * layer is the next root along the same ray, found from just past the last one (next_hit divides
 * the root there out); t_left is what remains of the ray's clipped interval. In the lanes of `hit`;
 * a lane goes on while it still sees through and finds a layer. */
void see_through(const Scene *s, const realW *x0, const realW *d, intW part, realW t_left, realW path,
                 maskW front, maskW hit, realW *rgb)
{
    realW alpha = side_value(s, M_OPACITY, front);
    realW transmit = 1 - alpha; /* how much of what lies behind still shows */
    UNROLL for (int c = 0; c < 3; ++c) rgb[c] *= alpha;
    realW x[N];
    UNROLL for (int i = 0; i < N; ++i) x[i] = x0[i];
    maskW on = hit && transmit > 0;
    for (int layer = 1; layer < LAYERS && ANY(on); ++layer) {
        intW next = part;
        const realW t = next_hit(x, d, SELECT((realW)0, t_left, on), part, s->prm, s->tol, &next);
        on = on && isfinite(t);
        if (!ANY(on)) break;
        const realW step = SELECT((realW)0, t, on);
        UNROLL for (int i = 0; i < N; ++i) x[i] += step * d[i];
        t_left -= step;
        path += step;
        part = SELECT(part, next, on);
        realW c[3], nrm[3];
        maskW side;
        surface_colour(s, x, d, part, path, on, c, nrm, &side);
        front = SELECT(front, side, on);
        alpha = side_value(s, M_OPACITY, front);
        UNROLL for (int k = 0; k < 3; ++k) rgb[k] += SELECT((realW)0, transmit * alpha * c[k], on);
        transmit = SELECT(transmit, transmit * (1 - alpha), on);
        on = on && transmit > 0;
    }
    UNROLL for (int c = 0; c < 3; ++c) rgb[c] += transmit * s->material[M_BACKGROUND + c];
}
