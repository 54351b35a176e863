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
 * Lane-synchronous (kernels/lanes.cl), as solve_descartes.cl: every lane takes one step of its own
 * search at once (an answer, a bisection or a pop), each with its own coefficients, interval and
 * stack, until the packet's last lane has its answer; a push or a pop copies lane by lane. The
 * arithmetic of each lane is the scalar isolator's, so a packet's answers are the scalar ones.
 * With STACK_PATH (lane_stack.cl) a pop rebuilds the interval's coefficients by `replay`.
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

/* The smallest root in (0, 1] of sum a[k] s^k, or NO_ROOT. A cluster of roots narrower than tol
 * (a multiple root: tangent rays, singular points) is reported at its midpoint; a half of a split
 * interval without sign variations is searched for a double root that rounding hid
 * (hidden_double_root_lanes in polynomial.cl). */
realW SOLVER_FN(first_root)(const realW *a, real tol)
{
    /* Per lane: b on the interval [lo, lo + width], width = 2^-level, and the right halves still
     * to search. */
    realW b[DEG + 1];
    RealStack stack; /* position: lo */
    intW top = 0, level = 0;
    realW lo = 0;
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
    while (ANY(active)) {
        const realW width = half_power(level), hi = lo + width;
        /* A root exactly where the interval starts. */
        const maskW at_start = active && lo > 0 && b[0] == 0;
        result = SELECT(result, lo, at_start);
        active = active && !at_start;
        const intW v = sign_variations_lanes(b, DEG);
        /* A half of an interval that held roots: was one hidden? */
        const realW hidden = hidden_double_root_lanes(a, DEG, lo, hi, tol, active && v == 0 && level > 0);
        result = SELECT(result, hidden, hidden != NO_ROOT);
        active = active && hidden == NO_ROOT;
        /* A root exactly at s = 1 (elsewhere the next interval starts there and reports it). */
        const maskW at_one = active && v == 0 && b[DEG] == 0 && hi >= 1;
        result = SELECT(result, (realW)1, at_one);
        active = active && !at_one;
        /* One root, bracketed by p's own values. */
        maskW bracketed = active && v == 1;
        if (ANY(bracketed)) {
            const realW flo = horner_lanes(a, DEG, lo), fhi = horner_lanes(a, DEG, hi);
            bracketed = bracketed && flo != 0 && fhi != 0 && (flo < 0) != (fhi < 0);
            if (ANY(bracketed)) {
                const realW s = newton_root_lanes(a, DEG, lo, hi, flo, fhi, (realW)tol, bracketed);
                result = SELECT(result, s, bracketed);
                active = active && !bracketed;
            }
        }
        /* Several roots, or rounding broke the bracket: look closer, down to the tolerance, where
         * a cluster (a multiple root: tangent rays, singular points) is reported. */
        const maskW cluster = active && v >= 1 && level >= max_level;
        result = SELECT(result, lo + (real)0.5 * width, cluster);
        active = active && !cluster;
        const maskW bisect = active && v >= 1;
        if (ANY(bisect)) {
            /* The left half stays in b, the right half goes on the stack. */
            realW left[DEG + 1], right[DEG + 1];
            SOLVER_FN(halves)(b, left, right);
            push_RealStack(&stack, bisect, &top, right, DEG, lo + (real)0.5 * width, level + 1);
            UNROLL for (int k = 0; k <= DEG; ++k) b[k] = SELECT(b[k], left[k], bisect);
            level = SELECT(level, level + 1, bisect);
        }
        /* No root here: the next right half, or none left. */
#if STACK_PATH
        const maskW popped = active && !bisect && top > 0;
#endif
        active = next_from_RealStack(&stack, active, !bisect, &top, b, DEG, &lo, &level);
#if STACK_PATH
        SOLVER_FN(replay)(first, b, lo, level, popped);
#endif
    }
    return result;
}
