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
 * sign variations is searched for a double root of the floating-point p (hidden_double_root).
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
 * the width near a root). Everything else (positions, the stack) is as in solve_descartes.cl.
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
 * (hidden_double_root). In float the 24-bit coefficients, not the quantisation, limit the accuracy.
 *
 * Cost (benchmarks/solvers.py, PoCL on 2 shared CPU cores, the solver alone on a render's rays):
 * 0.65 to 1.1 times descartes' rate, mostly 0.85 to 1.0, from degree 2 to 16: the 64-bit additions
 * cost about what double additions do, and the normalising shifts are extra.
 */

#define FIXED_BITS (62 - DEG)

/* The number of bits of x (0 for 0). */
int bit_length(ulong x)
{
    return 64 - (int)clz(x);
}

/* x 2^s for a shift s of either sign: left shifts are exact (no overflow by the headroom rule),
 * right shifts round the magnitude to nearest, ties away from zero. The result's bit pattern. */
ulong shifted(long x, int s)
{
    if (s >= 0) return (ulong)x << s;
    ulong mag = x < 0 ? (ulong)0 - (ulong)x : (ulong)x;
    mag = (mag + ((ulong)1 << (-s - 1))) >> -s;
    return x < 0 ? (ulong)0 - mag : mag;
}

ulong magnitude(long x)
{
    return x < 0 ? (ulong)0 - (ulong)x : (ulong)x;
}

/* One common shift so that the largest |q_k| has FIXED_BITS bits (q = 0 stays 0). */
void normalise_fixed(long *q)
{
    ulong bits = 0;
    for (int k = 0; k <= DEG; ++k) bits |= magnitude(q[k]);
    if (bits == 0) return;
    int s = FIXED_BITS - bit_length(bits);
    for (int k = 0; k <= DEG; ++k) q[k] = (long)shifted(q[k], s);
}

/* The left half, normalised: q_k 2^(n-k-r), r chosen so that the largest has FIXED_BITS bits. The
 * largest bit length of q_k 2^(n-k) is n + bit_length(OR of |q_k| >> k) (coefficients below 2^k are
 * below 2^n after the shift, and a normalised q has one of FIXED_BITS > n bits). */
void halve_fixed(long *q)
{
    ulong bits = 0;
    for (int k = 0; k <= DEG; ++k) bits |= magnitude(q[k]) >> k;
    int r = DEG + bit_length(bits) - FIXED_BITS;
    for (int k = 0; k <= DEG; ++k) q[k] = (long)shifted(q[k], DEG - k - r);
}

/* p(x) <- p(x + 1) in place: n(n+1)/2 additions, exact within the headroom. */
void taylor_shift1_fixed(long *c)
{
    for (int i = 0; i < DEG; ++i)
        for (int j = DEG - 1; j >= i; --j)
            c[j] += c[j + 1];
}

/* Sign variations of the Descartes transform (x+1)^n q(1/(x+1)) of q on (0, 1): exact. */
int fixed_variations(const long *q)
{
    long b[DEG + 1];
    for (int k = 0; k <= DEG; ++k) b[k] = q[DEG - k];
    taylor_shift1_fixed(b);
    int count = 0;
    long last = 0;
    for (int k = 0; k <= DEG; ++k) {
        if (b[k] != 0) {
            if (last != 0 && (b[k] < 0) != (last < 0)) ++count;
            last = b[k];
        }
    }
    return count;
}

/* q_k = rint(a_k 2^e) with 2^(B-1) <= max|a_k| 2^e < 2^B; false if a is zero or not finite. */
bool quantise_fixed(const real *a, long *q)
{
    real big = 0;
    for (int k = 0; k <= DEG; ++k) big = fmax(big, fabs(a[k]));
    if (!(big > 0) || isinf(big)) return false;
    int e = FIXED_BITS - 1 - ilogb(big);
    for (int k = 0; k <= DEG; ++k) q[k] = (long)rint(ldexp(a[k], e));
    return true;
}

/* Newton steps from x that must lower |p|, kept inside (0, 1]. */
real fixed_polished(const real *a, real x)
{
    real s = polish_root(a, DEG, x);
    return s > 0 && s <= 1 ? s : x;
}

/* The smallest root in (0, 1] of sum a[k] s^k, or NO_ROOT (see the top of the file). */
real first_root(const real *a, real tol)
{
    long q[DEG + 1], stack[MAXDEPTH][DEG + 1];
    ulong stack_pos[MAXDEPTH];
    int stack_level[MAXDEPTH], top = 0;
    int max_level = 0;
    while (max_level < MAXDEPTH && ldexp((real)1, -max_level) > tol) ++max_level;

    if (!quantise_fixed(a, q)) return NO_ROOT;
    if (horner(a, DEG, 1) == 0 && a[0] != 0 && fixed_variations(q) == 0) return 1;
    int level = 0;
    ulong pos = 0; /* this interval is [pos, pos + 1] * 2^-level */
    for (;;) {
        real width = ldexp((real)1, -level);
        real lo = (real)pos * width;
        if (pos > 0 && q[0] == 0) { /* the integer polynomial has a root where the interval starts */
            real x = fixed_polished(a, lo);
            if (zero_within_rounding(a, DEG, x)) return x;
        }
        int v = fixed_variations(q);
        if (v == 0 && level > 0) { /* a half of an interval that held roots: was one hidden? */
            real s = hidden_double_root(a, DEG, lo, lo + width, tol);
            if (s != NO_ROOT) return s;
        }
        bool split = v > 1;
        if (v == 1) {
            real hi = lo + width, flo = horner(a, DEG, lo), fhi = horner(a, DEG, hi);
            if (flo != 0 && fhi != 0 && (flo < 0) != (fhi < 0))
                return illinois_root(a, DEG, lo, hi, flo, fhi, tol);
            if (flo == 0 && lo > 0) return lo; /* a root of p where the interval starts: the first */
            /* Else the quantisation moved the root across an end, or p is zero at hi and the root
             * counted inside comes first (it does when p(hi) = 0 exactly): look closer. */
            split = true;
        }
        if (split && level >= max_level) {
            /* A cluster narrower than tol, or a root the floating-point values never bracket:
             * after Newton steps, a root if p is zero there within rounding; else one that the
             * quantisation made up (a near miss pushed across zero) and no root. */
            real x = fixed_polished(a, lo + (real)0.5 * width);
            if (zero_within_rounding(a, DEG, x)) return x;
            split = false;
        }
        if (split) {
            /* Bisect: continue in the left half, keep the right half for later. */
            halve_fixed(q);
            for (int k = 0; k <= DEG; ++k) stack[top][k] = q[k];
            taylor_shift1_fixed(stack[top]);
            normalise_fixed(stack[top]);
            stack_pos[top] = 2 * pos + 1;
            stack_level[top] = level + 1;
            ++top;
            pos *= 2;
            ++level;
            if (pos == 0) { /* [0, 2^-level]: quantise p(2^-level x) afresh (see the top of the file) */
                real scaled[DEG + 1];
                for (int k = 0; k <= DEG; ++k) scaled[k] = ldexp(a[k], -k * level);
                quantise_fixed(scaled, q);
            }
            continue;
        }
        if (top == 0) return NO_ROOT;
        --top;
        for (int k = 0; k <= DEG; ++k) q[k] = stack[top][k];
        pos = stack_pos[top];
        level = stack_level[top];
    }
}
