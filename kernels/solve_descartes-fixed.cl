// algcl solver: max degree 24
/* The paper's isolator on integers of fixed size, its open wish (Hanrahan 1983, sec. 5: "a
 * systematic method of performing the computations with integers of fixed size would be very
 * desirable"): the Collins-Uspensky isolation of solve_descartes.cl (Descartes' rule of signs on
 * (0, 1), leftmost interval first, right halves on a small fixed stack) with the coefficients held
 * as 64-bit integers (`long`), so that the isolation uses shifts and adds only and every count of
 * sign variations is exact for the integer polynomial it is taken of. The isolated root is then
 * refined by Illinois regula falsi on the original floating-point coefficients.
 *
 * Quantisation. With n = DEG and B = FIXED_BITS = 62 - n, M = max |a_k| and e the power of two with
 * 2^(B-1) <= M 2^e < 2^B, q_k = rint(a_k 2^e) and p_q(s) = 2^-e sum q_k s^k. Each coefficient moves
 * by at most 2^(-e-1) <= 2^-B M, so on [0, 1]
 *     |p(s) - p_q(s)| <= (n + 1) 2^-B M =: E.
 * If p has a simple root r and |p'| >= m on [r - d, r + d] with d > E/m, then |p(r +- d)| > E with
 * opposite signs, which p_q = p + (p_q - p) keeps: p_q has a root within E/m of r (and vice versa).
 * The quantisation moves a simple root by at most (n + 1) 2^-B M / |p'| in s (tests/test_certified.py
 * checks this on the kernel's own p_q). Relative to M that is 2^-38 (degree 24) to 2^-58 (degree
 * 4) against double's unit roundoff 2^-53 per coefficient, but it is one scale for all: a small
 * a_k next to a large M keeps few bits (at degree 16, a0 = 0.03 next to M = 3e12 becomes 0). A
 * double root may split into a complex pair about sqrt(E / |p''/2|) off the axis, ~ sqrt((n+1)
 * 2^-B), and vanish from the counts: as in solve_descartes.cl, a half of a split interval without
 * sign variations is searched for a double root of the floating-point p (hidden_double_root_lanes).
 *
 * Headroom. The Descartes transform (reverse, then a Taylor shift by 1) and the Taylor shift that
 * makes a right half take every intermediate to at most C(n+1, j+1) max|q| < 2^(n+1) max|q| (all
 * weights are binomials, all additions); with max|q| <= 2^B = 2^(62-n) that stays below 2^63: no
 * overflow, no check. This is why B depends on the degree, and why the degree stops at 24 (38 bits).
 *
 * Subdivision keeps the polynomial normalised: left half q_k <- q_k 2^(n-k) (the exact integer form
 * of 2^n q(s/2)) and right half q(s+1) (exact), each followed by one common shift so that the
 * largest coefficient has B bits again: a left shift (exact) or a right shift rounding to nearest
 * (ties away from zero, on the magnitude: no shift of a negative value). Each rounding moves a
 * coefficient by at most half a unit, i.e. 2^-B of that subinterval's largest coefficient M_l, so
 * the polynomial whose signs are counted at depth L is within (n + 1) 2^-B (M + M_1 + ... + M_L) of
 * p on that subinterval (M_l <= 2^n M by the Taylor-shift bound; in practice M_l <= M and falls with
 * the width near a root). Positions, levels and the hidden double roots are as in solve_descartes.cl;
 * the pending halves are on a stack a lane (lane_stack.cl's LongStack).
 *
 * Floating point enters only to quantise and after isolation: regula falsi when p's own values
 * bracket the isolated root; otherwise (the quantisation moved the root across an end, or made one
 * up from a near miss) the interval is followed down to the tolerance, Newton steps polish the
 * midpoint, and it is a root only if p is zero there within rounding. So a root of p_q that p does
 * not have is not reported, but a root of p that p_q lost is not found.
 *
 * Re-quantising. One scale for all coefficients loses the small ones next to a large M: on
 * Chmutov's 16-ic, whose ray polynomials have coefficients 1e13 times their values, a0 = -0.027 next
 * to M = 3e12 quantised to 0, so a root near s = 0 went (2 rays in 300 got a later root). The
 * intervals [0, 2^-L] of the leftmost chain are therefore quantised afresh from p(2^-L x), whose
 * coefficients a_k 2^-kL are exact in floating point and whose largest is near the values p takes
 * there: one more quantisation (n operations) per level of that chain, shifts and adds as before.
 *
 * Limits. Roots closer to each other than about the displacement bound may still become a complex
 * pair of p_q, and the isolator then refines a later root. Double roots as in solve_descartes.cl
 * (hidden_double_root_lanes). In float the 24-bit coefficients, not the quantisation, limit the accuracy.
 *
 * Lane-synchronous (kernels/lanes.cl): every lane takes one step of its own search at once, each
 * with its own integer polynomial, interval and stack, until the packet's last lane has its answer; a
 * push or a pop copies lane by lane. The integers are 64 bits a lane in both
 * precisions (longW), so in float their masks are converted to and from the 32-bit maskW. Each lane
 * does the scalar isolator's operations, so a packet's answers are the scalar ones.
 *
 * Cost: docs/solvers.md; the 64-bit additions cost about what double additions do, and the
 * normalising shifts are extra.
 */

#define FIXED_BITS (62 - DEG)

/* The number of bits of x (0 for 0). */
longW SOLVER_FN(bit_length)(ulongW x)
{
    return (longW)64 - AS_LONGW(clz(x));
}

ulongW SOLVER_FN(magnitude)(longW x)
{
    return SELECT(AS_ULONGW(x), (ulongW)0 - AS_ULONGW(x), x < 0);
}

/* x 2^s for a shift s of either sign: left shifts are exact (no overflow by the headroom rule),
 * right shifts round the magnitude to nearest, ties away from zero. The result's bit pattern. Both
 * are computed in every lane, with shift counts kept in [0, 63]. */
ulongW SOLVER_FN(shifted)(longW x, longW s)
{
    const ulongW up = AS_ULONGW(max(s, (longW)0)), down = AS_ULONGW(max(-s, (longW)0));
    const ulongW rounding = SELECT((ulongW)0, (ulongW)1 << (max(down, (ulongW)1) - 1), down > 0);
    const ulongW mag = (SOLVER_FN(magnitude)(x) + rounding) >> down;
    return SELECT(SELECT(mag, (ulongW)0 - mag, x < 0), AS_ULONGW(x) << up, s >= 0);
}

/* One common shift so that the largest |q_k| has FIXED_BITS bits (q = 0 stays 0). */
void SOLVER_FN(normalise_fixed)(longW *q)
{
    ulongW bits = 0;
    UNROLL for (int k = 0; k <= DEG; ++k) bits |= SOLVER_FN(magnitude)(q[k]);
    const longW s = SELECT((longW)FIXED_BITS - SOLVER_FN(bit_length)(bits), (longW)0, bits == 0);
    UNROLL for (int k = 0; k <= DEG; ++k) q[k] = AS_LONGW(SOLVER_FN(shifted)(q[k], s));
}

/* The left half, normalised: q_k 2^(n-k-r), r chosen so that the largest has FIXED_BITS bits. The
 * largest bit length of q_k 2^(n-k) is n + bit_length(OR of |q_k| >> k) (coefficients below 2^k are
 * below 2^n after the shift, and a normalised q has one of FIXED_BITS > n bits). */
void SOLVER_FN(halve_fixed)(longW *q)
{
    ulongW bits = 0;
    UNROLL for (int k = 0; k <= DEG; ++k) bits |= SOLVER_FN(magnitude)(q[k]) >> k;
    const longW r = DEG + SOLVER_FN(bit_length)(bits) - FIXED_BITS;
    UNROLL for (int k = 0; k <= DEG; ++k) q[k] = AS_LONGW(SOLVER_FN(shifted)(q[k], DEG - k - r));
}

/* p(x) <- p(x + 1) in place: n(n+1)/2 additions, exact within the headroom. */
void SOLVER_FN(taylor_shift1_fixed)(longW *c)
{
    UNROLL for (int i = 0; i < DEG; ++i)
        for (int j = DEG - 1; j >= i; --j)
            c[j] += c[j + 1];
}

/* Sign variations of the Descartes transform (x+1)^n q(1/(x+1)) of q on (0, 1): exact. */
intW SOLVER_FN(fixed_variations)(const longW *q)
{
    longW b[DEG + 1];
    UNROLL for (int k = 0; k <= DEG; ++k) b[k] = q[DEG - k];
    SOLVER_FN(taylor_shift1_fixed)(b);
    intW count = 0;
    longW last = 0;
    UNROLL for (int k = 0; k <= DEG; ++k) {
        const longW nonzero = b[k] != 0; /* a mask of longs, as comparisons of longs give */
        count = SELECT(count, count + 1, MASK_OF_LONG(nonzero && last != 0 && (b[k] < 0) != (last < 0)));
        last = SELECT(last, b[k], nonzero);
    }
    return count;
}

/* q_k = rint(a_k 2^e) with 2^(B-1) <= max|a_k| 2^e < 2^B; false (and q = 0) if a is zero or not
 * finite. */
maskW SOLVER_FN(quantise_fixed)(const realW *a, longW *q)
{
    realW big = 0;
    UNROLL for (int k = 0; k <= DEG; ++k) big = fmax(big, fabs(a[k]));
    const maskW finite = big > 0 && !isinf(big);
    const exponentW e = FIXED_BITS - 1 - ilogb(SELECT((realW)1, big, finite));
    UNROLL for (int k = 0; k <= DEG; ++k)
        q[k] = SELECT((longW)0, TO_LONGW(rint(ldexp(a[k], e))), LONG_MASK(finite));
    return finite;
}

/* Newton steps from x that must lower |p|, kept inside (0, 1]. */
realW SOLVER_FN(fixed_polished)(const realW *a, realW x)
{
    const realW s = polish_root_lanes(a, DEG, x);
    return SELECT(x, s, s > 0 && s <= 1);
}

/* The smallest root in (0, 1] of sum a[k] s^k, or NO_ROOT (see the top of the file). */
realW SOLVER_FN(first_root)(const realW *a, real tol)
{
    /* Per lane: q on the interval [pos, pos + 1] * 2^-level, and the right halves still to search. */
    longW q[DEG + 1];
    ulongW pos = 0;
    LongStack stack;
    intW top = 0, level = 0;
    const int max_level = bisection_levels(tol);

    const maskW quantised = SOLVER_FN(quantise_fixed)(a, q);
    const maskW at_one = quantised && horner_lanes(a, DEG, 1) == 0 && a[0] != 0 && SOLVER_FN(fixed_variations)(q) == 0;
    realW result = SELECT((realW)NO_ROOT, (realW)1, at_one);
    maskW active = quantised && !at_one; /* lanes without their answer */
    while (ANY(active)) {
        const realW width = half_power(level);
        const realW lo = TO_REALW(pos) * width, hi = lo + width;
        /* The integer polynomial has a root where the interval starts: p's, if p is zero there. */
        maskW at_start = active && MASK_OF_LONG(pos > 0 && q[0] == 0);
        if (ANY(at_start)) {
            const realW x = SOLVER_FN(fixed_polished)(a, lo);
            at_start = at_start && zero_within_rounding_lanes(a, DEG, x);
            result = SELECT(result, x, at_start);
            active = active && !at_start;
        }
        const intW v = SOLVER_FN(fixed_variations)(q);
        /* A half of an interval that held roots: was one hidden? */
        const realW hidden = hidden_double_root_lanes(a, DEG, lo, hi, tol, active && v == 0 && level > 0);
        result = SELECT(result, hidden, hidden != NO_ROOT);
        active = active && hidden == NO_ROOT;
        maskW split = active && v > 1;
        const maskW one = active && v == 1;
        if (ANY(one)) {
            const realW flo = horner_lanes(a, DEG, lo), fhi = horner_lanes(a, DEG, hi);
            const maskW bracketed = one && flo != 0 && fhi != 0 && (flo < 0) != (fhi < 0);
            if (ANY(bracketed)) {
                const realW s = illinois_root_lanes(a, DEG, lo, hi, flo, fhi, (realW)tol, bracketed);
                result = SELECT(result, s, bracketed);
                active = active && !bracketed;
            }
            const maskW p_at_start = one && !bracketed && flo == 0 && lo > 0; /* a root of p: the first */
            result = SELECT(result, lo, p_at_start);
            active = active && !p_at_start;
            /* Else the quantisation moved the root across an end, or p is zero at hi and the root
             * counted inside comes first (it does when p(hi) = 0 exactly): look closer. */
            split = split || (active && one);
        }
        const maskW deepest = split && level >= max_level;
        if (ANY(deepest)) {
            /* A cluster narrower than tol, or a root the floating-point values never bracket:
             * after Newton steps, a root if p is zero there within rounding; else one that the
             * quantisation made up (a near miss pushed across zero) and no root. */
            const realW x = SOLVER_FN(fixed_polished)(a, lo + (real)0.5 * width);
            const maskW root = deepest && zero_within_rounding_lanes(a, DEG, x);
            result = SELECT(result, x, root);
            active = active && !root;
            split = split && !deepest;
        }
        if (ANY(split)) {
            /* Bisect: continue in the left half, keep the right half for later. */
            longW left[DEG + 1], right[DEG + 1];
            UNROLL for (int k = 0; k <= DEG; ++k) left[k] = q[k];
            SOLVER_FN(halve_fixed)(left);
            UNROLL for (int k = 0; k <= DEG; ++k) right[k] = left[k];
            SOLVER_FN(taylor_shift1_fixed)(right);
            SOLVER_FN(normalise_fixed)(right);
            push_LongStack(&stack, split, &top, right, DEG, 2 * pos + 1, level + 1);
            UNROLL for (int k = 0; k <= DEG; ++k) q[k] = SELECT(q[k], left[k], LONG_MASK(split));
            pos = SELECT(pos, 2 * pos, LONG_MASK(split));
            level = SELECT(level, level + 1, split);
            /* [0, 2^-level]: quantise p(2^-level x) afresh (see the top of the file). */
            const maskW leftmost = split && MASK_OF_LONG(pos == 0);
            if (ANY(leftmost)) {
                realW scaled[DEG + 1];
                longW fresh[DEG + 1];
                UNROLL for (int k = 0; k <= DEG; ++k) scaled[k] = ldexp(a[k], TO_EXPONENTW(-k * level));
                const longW take = LONG_MASK(leftmost && SOLVER_FN(quantise_fixed)(scaled, fresh));
                UNROLL for (int k = 0; k <= DEG; ++k) q[k] = SELECT(q[k], fresh[k], take);
            }
        }
        /* No root here: the next right half, or none left. */
        active = next_from_LongStack(&stack, active, !split, &top, q, DEG, &pos, &level);
    }
    return result;
}
#undef FIXED_BITS
