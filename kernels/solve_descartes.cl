// algcl solver: max degree 40
/* The paper's root finder: Collins-Uspensky (Vincent-Collins-Akritas) isolation by Descartes' rule
 * of signs, leftmost interval first, then Illinois regula falsi inside the isolating interval.
 *
 * Work is on (0, 1). Descartes' rule is applied to b(x) = (x+1)^n q(1/(x+1)) (reverse the
 * coefficients, then a Taylor shift by 1, additions only); sign variations of b bound the roots of q
 * in (0, 1) and equal them when 0 or 1. Halves: qL(s) = q(s/2) (a scaling by powers of two) and
 * qR(s) = qL(s + 1) (a Taylor shift). Right halves wait on a small fixed stack.
 *
 * Lane-synchronous (kernels/lanes.cl): every lane takes one step of its own search at once (the
 * Descartes transform of its interval, then an answer, a bisection or a pop), each with its own
 * polynomial, interval and stack, until the packet's last lane has its answer. The stacks are the
 * one place lanes index by their own count: a push or a pop copies lane by lane. With STACK_PATH
 * (lane_stack.cl) a pop rebuilds the interval's polynomial by `replay`.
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

/* The smallest root in (0, 1] of sum a[k] s^k, or NO_ROOT. A cluster of roots narrower than tol
 * (a multiple root: tangent rays, singular points) is reported at its midpoint. Rounding often hides
 * a double root from Descartes' rule (a complex pair a hair off the axis, or two real roots too close
 * for the shifted coefficients): a half of a split interval without sign variations is searched for
 * one (hidden_double_root_lanes in polynomial.cl). */
realW SOLVER_FN(first_root)(const realW *a, real tol)
{
    /* Per lane: q on the interval [pos, pos + 1] * width, width = 2^-level, and the right halves
     * still to search. */
    realW q[DEG + 1];
    RealStack stack;
    intW top = 0, level = 0;
    realW pos = 0;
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
    while (ANY(active)) {
        const realW width = half_power(level);
        /* A root exactly where the interval starts. */
        const maskW at_start = active && pos > 0 && q[0] == 0;
        result = SELECT(result, pos * width, at_start);
        active = active && !at_start;
        const intW v = SOLVER_FN(descartes_variations)(q);
        /* A half of an interval that held roots: was one hidden? */
        const realW hidden = hidden_double_root_lanes(a, DEG, pos * width, (pos + 1) * width, tol,
                                                      active && v == 0 && level > 0);
        result = SELECT(result, hidden, hidden != NO_ROOT);
        active = active && hidden == NO_ROOT;
        const maskW isolated = active && v == 1;
        if (ANY(isolated)) {
            const realW s = illinois_root_lanes(q, DEG, (realW)0, (realW)1, q[0], horner_lanes(q, DEG, 1),
                                                tol / width, isolated);
            result = SELECT(result, (pos + s) * width, isolated);
            active = active && !isolated;
        }
        const maskW cluster = active && v > 1 && level >= max_level;
        result = SELECT(result, (pos + (real)0.5) * width, cluster);
        active = active && !cluster;
        /* Bisect: continue in the left half, keep the right half for later. */
        const maskW bisect = active && v > 1;
        if (ANY(bisect)) {
            realW left[DEG + 1], right[DEG + 1];
            SOLVER_FN(halves)(q, left, right);
            push_RealStack(&stack, bisect, &top, right, DEG, 2 * pos + 1, level + 1);
            UNROLL for (int k = 0; k <= DEG; ++k) q[k] = SELECT(q[k], left[k], bisect);
            pos = SELECT(pos, 2 * pos, bisect);
            level = SELECT(level, level + 1, bisect);
        }
        /* No root here: the next right half, or none left. */
#if STACK_PATH
        const maskW popped = active && !bisect && top > 0;
#endif
        active = next_from_RealStack(&stack, active, !bisect, &top, q, DEG, &pos, &level);
#if STACK_PATH
        SOLVER_FN(replay)(first, q, pos * half_power(level), level, popped);
#endif
    }
    return result;
}
