/* Rays that start on the surface: shadow rays, reflected rays, and the continuation of a ray
 * past a layer it sees through. Only in programs whose scene has one of those effects.
 *
 * Such a ray's polynomial has a root at its start, s = 0, up to rounding: a_0 = f(x) is the
 * rounding residue of the hit. A solver may well report that root as a tiny positive s, and the
 * surface then shadows or reflects itself in speckles (the "shadow acne" POV-Ray shows on Barth's
 * sextic). Moving the start off the surface by a tolerance trades that for missed hits in thin
 * places and near the nodes, where sheets of the surface meet, and no one offset suits every
 * scale. Instead the root is divided out: f(s) = a_0 + s (a_1 + a_2 s + ... + a_n s^(n-1)), and
 * with a_0 dropped the quotient a_1..a_n, of degree n - 1, has exactly the other roots (moved by
 * about a_0 / f', rounding's size). surface_next_root (generated in algcl/program.py) does that for
 * the factor the ray starts on, with the same solvers at degree n - 1, and runs the other factors
 * as first_hit does. Lane-generic (kernels/lanes.cl): in a packet each lane starts on its own factor.
 */

/* The N-coordinate vector whose coordinates in the flat's basis B are v (3 values). */
void from_flat(__global const real *B, const realW *v, realW *out)
{
    UNROLL for (int i = 0; i < N; ++i) out[i] = B[i] * v[0] + B[N + i] * v[1] + B[2 * N + i] * v[2];
}

/* The first hit t in (0, t1] along x + t d from a point x on factor `from` of the surface, x itself
 * not counted; INFINITY if none (and in the lanes of a packet with t1 <= 0). Like first_hit, the
 * ray is re-expressed on its interval (here it starts at x, so only the direction is scaled): s in
 * (0, 1]. A lane without an interval takes no part in the solving (surface_next_root's `live`).
 *
 * As a primary ray's chord, the interval is cut into RENDER_PIECES pieces: the first, from x, is
 * searched deflated, the others as first_hit_in_pieces searches them. A root of the deflated first
 * piece stands only where P may vanish next to it (no_root_near): at high degree the quotient's
 * coefficients cancel on a grazing ray and make up roots where P is far from zero (speckled
 * shadows on a convex surface); past a made-up root the search goes on, as first_hit_in_pieces'. */
realW next_hit(const realW *x, const realW *d, realW t1, intW from, __global const real *prm, real tol,
               intW *part)
{
    const maskW live = t1 > 0;
    const realW first = t1 / RENDER_PIECES;
    const realW scale = SELECT((realW)1, first, live);
    realW ds[N];
    UNROLL for (int i = 0; i < N; ++i) ds[i] = scale * d[i];
    const realW s = surface_next_root(x, ds, prm, tol, from, live, part);
    realW t = SELECT((realW)INFINITY, s * first, live && s <= 1);
    const maskW hit = isfinite(t);
    const realW h = t1 * (real)(1.0 / (1 << CONFIRM_LEVELS));
    maskW made_up = MASK_FALSE;
    if (ANY(hit)) made_up = no_root_near(x, d, fmax(t - h, (realW)0), fmin(t + h, t1), t, *part, prm, hit);
    const maskW rest = live && (made_up || (!hit && RENDER_PIECES > 1));
    if (ANY(rest)) {
        intW at = 0;
        const realW a = SELECT(t1, SELECT(first, fmin(t + h, t1), made_up), rest);
        const realW found = first_hit_in_pieces(x, d, a, t1, prm, tol, RENDER_PIECES, 1, &at);
        t = SELECT(t, found, rest);
        *part = SELECT(*part, at, rest);
    }
    return t;
}
