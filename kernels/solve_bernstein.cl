// algcl solver: max degree 40
/* Descartes' rule on Bernstein coefficients, with de Casteljau subdivision: the numerically gentler
 * form of the paper's isolator that the SURFER family of renderers uses.
 *
 * On (0, 1) the polynomial is sum b[i] C(n,i) s^i (1-s)^(n-i); the sign variations of b bound its
 * roots there (and equal them when 0 or 1), b[0] and b[n] are its values at the ends, and de Casteljau's
 * algorithm at 1/2 gives the coefficients of both halves with averages only. Leftmost half first; right
 * halves wait on a small stack. An isolated root is refined by Newton's method kept inside its
 * bracket (newton_root_lanes in polynomial.cl) on the power form in the whole interval's coordinate.
 *
 * Lane-generic (kernels/lanes.cl): a packet's lanes walk one tree of intervals (first_root), each
 * lane deciding on its own search's intervals only, so a packet's answers are the scalar ones. With
 * STACK_PATH (lane_stack.cl) a pending interval keeps its position only and its coefficients are
 * rebuilt by `replay`.
 */

/* de Casteljau at 1/2: row r of the triangle starts the left half's b[r] and ends the right
 * half's b[n - r]. */
void SOLVER_FN(halves)(const realW *b, realW *left, realW *right)
{
    realW row[DEG + 1];
    UNROLL for (int i = 0; i <= DEG; ++i) row[i] = b[i];
    UNROLL for (int r = 0; r <= DEG; ++r) {
        left[r] = row[0];
        right[DEG - r] = row[DEG - r];
        UNROLL for (int i = 0; i < DEG - r; ++i) row[i] = (real)0.5 * (row[i] + row[i + 1]);
    }
}

#if STACK_PATH
DEFINE_REPLAY
#endif

/* The packet's intervals still to search: right halves, one for every lane at once (the packet walks
 * one tree of intervals: below). With STACK_PATH the coefficients are rebuilt by `replay`. */
typedef struct {
#if !STACK_PATH
    realW b[MAXDEPTH][DEG + 1];
#endif
    real lo[MAXDEPTH], width[MAXDEPTH];
    int level[MAXDEPTH];
} SOLVER_FN(Pending);

/* The smallest root in (0, 1] of sum a[k] s^k, or NO_ROOT. A cluster of roots narrower than tol
 * (a multiple root: tangent rays, singular points) is reported at its midpoint; a half of a split
 * interval without sign variations is searched for a double root that rounding hid
 * (hidden_double_root_lanes in polynomial.cl).
 *
 * The packet's lanes walk one tree of dyadic intervals, depth first, left half first: an interval
 * is split where some lane needs it split, and a lane without sign variations on an interval is
 * quiet below it (it has no root there) until the walk leaves that interval. So each lane decides on
 * exactly the intervals of its own search, with the coefficients its own halvings give, in the same
 * order: its answer is the one-lane search's, bit for bit; a lane ends where its own search would
 * (no pending half of its search left). The interval, its level and the pending halves are the
 * packet's, held once: the pending halves are right siblings of the current interval's ancestors,
 * at most one a level, and splits stop at max_level <= MAXDEPTH. The walk takes at least the trips
 * of its slowest lane's search and at most the sum of its lanes' trips. */
realW SOLVER_FN(first_root)(const realW *a, real tol)
{
    realW b[DEG + 1]; /* per lane, on [lo, lo + 2^-level] */
    SOLVER_FN(Pending) pending;
    int top = 0, level = 0;
    real lo = 0, width = 1; /* width = 2^-level */
    const int max_level = bisection_levels(tol);
    /* Power to Bernstein basis on [0, 1]: b[i] = sum_{j<=i} C(i,j)/C(n,j) a[j]. */
    UNROLL for (int i = 0; i <= DEG; ++i) {
        realW sum = 0;
        real c_ij = 1, c_nj = 1; /* C(i, j) and C(n, j), from j = 0 */
        for (int j = 0; j <= i; ++j) {
            sum += c_ij / c_nj * a[j];
            c_ij = c_ij * (i - j) / (j + 1);
            c_nj = c_nj * (DEG - j) / (j + 1);
        }
        b[i] = sum;
    }
#if STACK_PATH
    realW first[DEG + 1];
    UNROLL for (int i = 0; i <= DEG; ++i) first[i] = b[i];
#endif
    realW result = NO_ROOT;
    maskW active = MASK_TRUE; /* lanes without their answer */
    /* A lane is quiet below the interval of this level that holds the current one (MAXDEPTH + 1: not
     * quiet). */
    intW quiet_from = MAXDEPTH + 1;
    for (;;) {
        const real hi = lo + width;
        maskW here = active && quiet_from >= level; /* the lanes whose search holds this interval */
        /* A root exactly where the interval starts. */
        const maskW at_start = here && lo > 0 && b[0] == 0;
        result = SELECT(result, (realW)lo, at_start);
        active = active && !at_start;
        here = here && !at_start;
        const intW v = sign_variations_lanes(b, DEG);
        /* A half of an interval that held roots: was one hidden? */
        const realW hidden = hidden_double_root_lanes(a, DEG, (realW)lo, (realW)hi, tol,
                                                      here && v == 0 && level > 0);
        const maskW found_hidden = hidden != NO_ROOT;
        result = SELECT(result, hidden, found_hidden);
        active = active && !found_hidden;
        here = here && !found_hidden;
        /* A root exactly at s = 1 (elsewhere the next interval starts there and reports it). */
        const maskW at_one = here && v == 0 && b[DEG] == 0 && hi >= 1;
        result = SELECT(result, (realW)1, at_one);
        active = active && !at_one;
        here = here && !at_one;
        /* One root, bracketed by p's own values. */
        maskW bracketed = here && v == 1;
        if (ANY(bracketed)) {
            const realW flo = horner_lanes(a, DEG, (realW)lo), fhi = horner_lanes(a, DEG, (realW)hi);
            bracketed = bracketed && flo != 0 && fhi != 0 && (flo < 0) != (fhi < 0);
            if (ANY(bracketed)) {
                const realW s = newton_root_lanes(a, DEG, (realW)lo, (realW)hi, flo, fhi, (realW)tol, bracketed);
                result = SELECT(result, s, bracketed);
                active = active && !bracketed;
                here = here && !bracketed;
            }
        }
        /* Several roots, or rounding broke the bracket: look closer, down to the tolerance, where
         * a cluster (a multiple root: tangent rays, singular points) is reported. */
        const maskW cluster = here && v >= 1 && level >= max_level;
        result = SELECT(result, (realW)(lo + (real)0.5 * width), cluster);
        active = active && !cluster;
        here = here && !cluster;
        /* No root here for these lanes: quiet until the walk leaves this interval. */
        quiet_from = SELECT(quiet_from, (intW)level, here && v == 0);
        if (!ANY(active)) break;
        if (ANY(here && v >= 1)) {
            /* The left half stays in b, the right half is pending. */
            realW left[DEG + 1], right[DEG + 1];
            SOLVER_FN(halves)(b, left, right);
#if !STACK_PATH
            UNROLL for (int k = 0; k <= DEG; ++k) pending.b[top][k] = right[k];
#endif
            width *= (real)0.5;
            pending.lo[top] = lo + width;
            pending.width[top] = width;
            pending.level[top] = ++level;
            ++top;
            UNROLL for (int k = 0; k <= DEG; ++k) b[k] = left[k];
            continue;
        }
        /* No lane needs this interval split: every lane still searching is quiet here. The latest
         * pending half that some such lane's own search holds (one outside the interval it is quiet
         * on: at that interval's level or deeper), or the end, where those lanes have no root. */
        while (top > 0 && !ANY(active && quiet_from >= pending.level[top - 1])) --top;
        if (top == 0) break;
        --top;
        lo = pending.lo[top];
        width = pending.width[top];
        level = pending.level[top];
#if STACK_PATH
        SOLVER_FN(replay)(first, b, (realW)lo, (intW)level, MASK_TRUE);
#else
        UNROLL for (int k = 0; k <= DEG; ++k) b[k] = pending.b[top][k];
#endif
        /* The lanes quiet on an interval the walk has now left search again. */
        quiet_from = SELECT(quiet_from, (intW)(MAXDEPTH + 1), quiet_from >= level);
    }
    return result;
}
