// algcl solver: max degree 40
/* The paper's root finder: Collins-Uspensky (Vincent-Collins-Akritas) isolation by Descartes' rule
 * of signs, leftmost interval first, then Illinois regula falsi inside the isolating interval.
 *
 * Work is on (0, 1). Descartes' rule is applied to b(x) = (x+1)^n q(1/(x+1)) (reverse the
 * coefficients, then a Taylor shift by 1, additions only); sign variations of b bound the roots of q
 * in (0, 1) and equal them when 0 or 1. Halves: qL(s) = q(s/2) (a scaling by powers of two) and
 * qR(s) = qL(s + 1) (a Taylor shift). Right halves wait on a small fixed stack.
 *
 * Lane-generic (kernels/lanes.cl): a packet's lanes walk one tree of intervals (first_root), each
 * lane deciding on its own search's intervals only, so a packet's answers are the scalar ones. With
 * STACK_PATH (lane_stack.cl) a pending interval keeps its position only and its polynomial is
 * rebuilt by `replay`.
 */

/* p(x) <- p(x + 1) in place: n(n+1)/2 additions (Taylor shift by 1). */
void SOLVER_FN(taylor_shift1)(realW *c)
{
    UNROLL for (int i = 0; i < DEG; ++i)
        UNROLL for (int j = DEG - 1; j >= i; --j)
            c[j] += c[j + 1];
}

/* Sign variations of the Descartes transform of q on (0, 1). */
intW SOLVER_FN(descartes_variations)(const realW *q)
{
    realW b[DEG + 1];
    UNROLL for (int k = 0; k <= DEG; ++k)
        b[k] = q[DEG - k];
    SOLVER_FN(taylor_shift1)(b);
    return sign_variations_lanes(b, DEG);
}

/* Scale q by a power of two so its largest coefficient is near 1 (exact: no rounding). */
void SOLVER_FN(normalize_by_power_of_two)(realW *q)
{
    realW big = 0;
    UNROLL for (int k = 0; k <= DEG; ++k)
        big = fmax(big, fabs(q[k]));
    const realW scale = inverse_power_of_two(SELECT((realW)1, big, big > 0)); /* a zero q stays as it is */
    UNROLL for (int k = 0; k <= DEG; ++k)
        q[k] *= scale;
}

/* The halves of q's interval: qL(s) = q(s/2), normalised, and qR(s) = qL(s + 1). */
void SOLVER_FN(halves)(const realW *q, realW *left, realW *right)
{
    realW scale = 1;
    UNROLL for (int k = 0; k <= DEG; ++k, scale *= (real)0.5) left[k] = q[k] * scale;
    SOLVER_FN(normalize_by_power_of_two)(left);
    UNROLL for (int k = 0; k <= DEG; ++k) right[k] = left[k];
    SOLVER_FN(taylor_shift1)(right);
}

#if STACK_PATH
DEFINE_REPLAY
#endif

/* The packet's intervals still to search: right halves, one for every lane at once (the packet walks
 * one tree of intervals: below). With STACK_PATH the polynomials are rebuilt by `replay`. */
typedef struct {
#if !STACK_PATH
    realW q[MAXDEPTH][DEG + 1];
#endif
    real pos[MAXDEPTH], width[MAXDEPTH];
    int level[MAXDEPTH];
} SOLVER_FN(Pending);

/* The smallest root in (0, 1] of sum a[k] s^k, or NO_ROOT. A cluster of roots narrower than tol
 * (a multiple root: tangent rays, singular points) is reported at its midpoint. Rounding often hides
 * a double root from Descartes' rule (a complex pair a hair off the axis, or two real roots too close
 * for the shifted coefficients): a half of a split interval without sign variations is searched for
 * one (hidden_double_root_lanes in polynomial.cl).
 *
 * The packet's lanes walk one tree of intervals, as solve_bernstein.cl's: an interval is split where
 * some lane needs it split, and a lane without sign variations on an interval is quiet below it
 * until the walk leaves it, so each lane decides on its own search's intervals only, in the same
 * order and with the same polynomials: its answer is the one-lane search's, bit for bit (the bounds
 * of solve_bernstein.cl's walk hold here too). */
realW SOLVER_FN(first_root)(const realW *a, real tol)
{
    /* Per lane: q on the interval [pos, pos + 1] * width, width = 2^-level (the packet's). */
    realW q[DEG + 1];
    SOLVER_FN(Pending) pending;
    int top = 0, level = 0;
    real pos = 0, width = 1;
    const int max_level = bisection_levels(tol);

    UNROLL for (int k = 0; k <= DEG; ++k) q[k] = a[k];
    SOLVER_FN(normalize_by_power_of_two)(q);
#if STACK_PATH
    realW first[DEG + 1];
    UNROLL for (int k = 0; k <= DEG; ++k) first[k] = q[k];
#endif
    const maskW at_one = horner_lanes(q, DEG, 1) == 0 && q[0] != 0 && SOLVER_FN(descartes_variations)(q) == 0;
    realW result = SELECT((realW)NO_ROOT, (realW)1, at_one);
    maskW active = !at_one; /* lanes without their answer */
    /* A lane is quiet below the interval of this level that holds the current one (MAXDEPTH + 1: not
     * quiet). */
    intW quiet_from = MAXDEPTH + 1;
    while (ANY(active)) {
        maskW here = active && quiet_from >= level; /* the lanes whose search holds this interval */
        /* A root exactly where the interval starts. */
        const maskW at_start = here && pos > 0 && q[0] == 0;
        result = SELECT(result, (realW)(pos * width), at_start);
        active = active && !at_start;
        here = here && !at_start;
        const intW v = SOLVER_FN(descartes_variations)(q);
        /* A half of an interval that held roots: was one hidden? */
        const realW hidden = hidden_double_root_lanes(a, DEG, (realW)(pos * width), (realW)((pos + 1) * width),
                                                      tol, here && v == 0 && level > 0);
        const maskW found_hidden = hidden != NO_ROOT;
        result = SELECT(result, hidden, found_hidden);
        active = active && !found_hidden;
        here = here && !found_hidden;
        const maskW isolated = here && v == 1;
        if (ANY(isolated)) {
            const realW s = illinois_root_lanes(q, DEG, (realW)0, (realW)1, q[0], horner_lanes(q, DEG, 1),
                                                tol / width, isolated);
            result = SELECT(result, (pos + s) * width, isolated);
            active = active && !isolated;
            here = here && !isolated;
        }
        const maskW cluster = here && v > 1 && level >= max_level;
        result = SELECT(result, (realW)((pos + (real)0.5) * width), cluster);
        active = active && !cluster;
        here = here && !cluster;
        /* No root here for these lanes: quiet until the walk leaves this interval. */
        quiet_from = SELECT(quiet_from, (intW)level, here && v == 0);
        if (!ANY(active)) break;
        if (ANY(here && v > 1)) {
            /* Bisect: continue in the left half, keep the right half for later. */
            realW left[DEG + 1], right[DEG + 1];
            SOLVER_FN(halves)(q, left, right);
#if !STACK_PATH
            UNROLL for (int k = 0; k <= DEG; ++k) pending.q[top][k] = right[k];
#endif
            width *= (real)0.5;
            pos *= 2;
            pending.pos[top] = pos + 1;
            pending.width[top] = width;
            pending.level[top] = ++level;
            ++top;
            UNROLL for (int k = 0; k <= DEG; ++k) q[k] = left[k];
            continue;
        }
        /* No lane needs this interval split: every lane still searching is quiet here. The latest
         * pending half that some such lane's own search holds (one outside the interval it is quiet
         * on: at that interval's level or deeper), or the end, where those lanes have no root. */
        while (top > 0 && !ANY(active && quiet_from >= pending.level[top - 1])) --top;
        if (top == 0) break;
        --top;
        pos = pending.pos[top];
        width = pending.width[top];
        level = pending.level[top];
#if STACK_PATH
        SOLVER_FN(replay)(first, q, (realW)(pos * width), (intW)level, MASK_TRUE);
#else
        UNROLL for (int k = 0; k <= DEG; ++k) q[k] = pending.q[top][k];
#endif
        /* The lanes quiet on an interval the walk has now left search again. */
        quiet_from = SELECT(quiet_from, (intW)(MAXDEPTH + 1), quiet_from >= level);
    }
    return result;
}
