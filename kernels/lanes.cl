/* Ray packets: LANES rays per work-item as OpenCL vectors (issue 10). PoCL's CPU device does not
 * vectorise a one-ray-per-work-item kernel (its remarks blame every builtin call), so the program
 * does it itself: a lane-generic function is written once on realW / maskW / intW with the macros
 * below and is the scalar function it always was at LANES 1 (realW = real, maskW = bool, SELECT =
 * ?:). The host picks LANES per device and precision (algcl/kernel.py: lanes_for).
 *
 * Masks are what comparisons of the vector types give: -1 (true) or 0 per lane, combined with
 * !, && and || (element-wise on vectors; never ~, which is not a negation at LANES 1). A ray that is
 * done keeps computing with its lane masked off: lanes run in step, a loop runs while ANY lane needs
 * it.
 *
 * A solver's text stands alone (tests build common.cl + one solver), so it brings this file with it:
 * the guard keeps one copy per program.
 */
#ifndef ALGCL_LANES
#define ALGCL_LANES
#ifndef LANES
#define LANES 1
#endif

#if LANES == 1
#define realW real
#define intW int
#define exponentW int /* what ilogb() gives and ldexp() takes */
#define maskW bool
#define SELECT(a, b, m) ((m) ? (b) : (a)) /* b where m, else a */
#define ANY(m) (m)
#define LANE(v, i) (v) /* lane i of a realW, an lvalue */
#define LANE_INT(v, i) (v)
#define TO_REALW(v) ((real)(v))
#define uintW uint
#define TO_UINTW(v) ((uint)(v))
#define LANE_INDEX 0
#define longW long /* 64-bit integers whatever the precision (descartes-fixed) */
#define ulongW ulong
#define LANE_LONG(v, i) (v)
#define LANE_ULONG(v, i) (v)
#define TO_LONGW(v) ((long)(v))
#define TO_EXPONENTW(v) ((int)(v))
#define AS_LONGW(v) ((long)(v)) /* the same bits */
#define AS_ULONGW(v) ((ulong)(v))
#define LONG_MASK(m) (m) /* a maskW as the mask of longW values ... */
#define MASK_OF_LONG(m) (m) /* ... and back */
#else
#define VECTOR_(type, n) type##n
#define VECTOR(type, n) VECTOR_(type, n)
#ifdef REAL_DOUBLE
#define realW VECTOR(double, LANES)
#define intW VECTOR(long, LANES) /* same lane width as realW, as select() wants */
#define lane_int long
#define TO_REALW(v) VECTOR(convert_double, LANES)(v)
#else
#define realW VECTOR(float, LANES)
#define intW VECTOR(int, LANES)
#define lane_int int
#define TO_REALW(v) VECTOR(convert_float, LANES)(v)
#endif
#define exponentW VECTOR(int, LANES)
#define uintW VECTOR(uint, LANES)
#define TO_UINTW(v) VECTOR(convert_uint, LANES)(v)
#define maskW intW
#define longW VECTOR(long, LANES)
#define ulongW VECTOR(ulong, LANES)
#define LANE_LONG(v, i) (((long *)&(v))[i])
#define LANE_ULONG(v, i) (((ulong *)&(v))[i])
#define TO_LONGW(v) VECTOR(convert_long, LANES)(v)
#define TO_EXPONENTW(v) VECTOR(convert_int, LANES)(v)
#define AS_LONGW(v) VECTOR(as_long, LANES)(v)
#define AS_ULONGW(v) VECTOR(as_ulong, LANES)(v)
#ifdef REAL_DOUBLE
#define LONG_MASK(m) (m) /* maskW is already 64 bits a lane */
#define MASK_OF_LONG(m) (m)
#else
#define LONG_MASK(m) VECTOR(convert_long, LANES)(m) /* -1 and 0 convert exactly */
#define MASK_OF_LONG(m) VECTOR(convert_int, LANES)(m)
#endif
/* Not select(), any() and all(): PoCL's are library calls (select 3 ns a double4 call, the
 * conditional operator on vectors is one blend instruction); OR-ing halves is a few instructions. */
#define SELECT(a, b, m) ((m) ? (b) : (a))
#define ANY_2(m) (((m).s0 | (m).s1) != 0)
#define ANY_4(m) ANY_2((m).lo | (m).hi)
#define ANY_8(m) ANY_4((m).lo | (m).hi)
#define ANY_16(m) ANY_8((m).lo | (m).hi)
#define ANY(m) VECTOR(ANY_, LANES)(m)
#define LANE(v, i) (((real *)&(v))[i])
#define LANE_INT(v, i) (((lane_int *)&(v))[i])
#if LANES == 2
#define LANE_INDEX ((intW)(0, 1))
#elif LANES == 4
#define LANE_INDEX ((intW)(0, 1, 2, 3))
#elif LANES == 8
#define LANE_INDEX ((intW)(0, 1, 2, 3, 4, 5, 6, 7))
#elif LANES == 16
#define LANE_INDEX ((intW)(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15))
#else
#error "LANES must be 1, 2, 4, 8 or 16"
#endif
#endif
#define MASK_TRUE ((maskW)-1)
#define MASK_FALSE ((maskW)0)

/* A real's bit pattern as an unsigned integer of its width, per lane (cbrt_newton's first guess, the
 * exact powers of two below). */
#ifdef REAL_DOUBLE
#define BITS_TYPE ulong
#define BITS_OF as_ulong
#define REAL_FROM_BITS as_double
#else
#define BITS_TYPE uint
#define BITS_OF as_uint
#define REAL_FROM_BITS as_float
#endif
#if LANES == 1
#define bitsW BITS_TYPE
#define AS_BITSW BITS_OF
#define FROM_BITSW REAL_FROM_BITS
#define BITSW_OF_INT(v) ((BITS_TYPE)(v)) /* an intW's value (an int at LANES 1) */
#else
#define bitsW VECTOR(BITS_TYPE, LANES)
#define AS_BITSW VECTOR(BITS_OF, LANES)
#define FROM_BITSW VECTOR(REAL_FROM_BITS, LANES)
#define BITSW_OF_INT(v) AS_BITSW(v) /* intW has realW's lane width: its bits, for values >= 0 */
#endif

/* p(s) = sum a[k] s^k by Horner's rule. */
realW horner_lanes(const realW *a, int degree, realW s)
{
    realW v = a[degree];
    for (int k = degree - 1; k >= 0; --k)
        v = v * s + a[k];
    return v;
}

/* p(s) and p'(s) together. */
realW horner_with_derivative_lanes(const realW *a, int degree, realW s, realW *dp)
{
    realW v = a[degree], dv = 0;
    for (int k = degree - 1; k >= 0; --k) {
        dv = dv * s + v;
        v = v * s + a[k];
    }
    *dp = dv;
    return v;
}

/* Whether p(s) is zero as far as rounding in p's coefficients can tell. */
maskW zero_within_rounding_lanes(const realW *a, int degree, realW s)
{
    realW size = 0, power = 1;
    for (int k = 0; k <= degree; ++k, power *= s) size += fabs(a[k]) * power;
    return fabs(horner_lanes(a, degree, s)) <= ZERO_SLACK * REAL_EPS * size;
}

/* Up to two Newton steps from s, each kept only where it lowers |p|, so that a good root is never
 * made worse (a lane whose first step is refused refuses the second, from the same s, too). */
realW polish_root_lanes(const realW *a, int degree, realW s)
{
    for (int it = 0; it < 2; ++it) {
        realW dp;
        const realW v = horner_with_derivative_lanes(a, degree, s, &dp);
        const realW next = s - v / dp;
        s = SELECT(s, next, dp != 0 && v != 0 && fabs(horner_lanes(a, degree, next)) < fabs(v));
    }
    return s;
}

/* Sign changes along c[0..n] per lane, zeros skipped: Descartes' rule bounds the roots by this count. */
intW sign_variations_lanes(const realW *c, int n)
{
    intW count = 0;
    realW last = 0;
    for (int k = 0; k <= n; ++k) {
        const maskW nonzero = c[k] != 0;
        count = SELECT(count, count + 1, nonzero && last != 0 && (c[k] < 0) != (last < 0));
        last = SELECT(last, c[k], nonzero);
    }
    return count;
}

/* The root of p in (lo, hi), given p(lo) = flo and p(hi) = fhi of opposite signs: Illinois
 * regula falsi (the paper found regula falsi faster than bisection inside an isolating interval;
 * the Illinois rule halves a stale end's value so convergence stays superlinear).
 * In the lanes of `todo`, every lane stepping at once. */
realW illinois_root_lanes(const realW *a, int degree, realW lo, realW hi, realW flo, realW fhi, realW tol,
                          maskW todo)
{
    intW side = 0;
    realW exact = 0;
    maskW running = todo && hi - lo > tol, found = MASK_FALSE;
    for (int it = 0; it < 100 && ANY(running); ++it) {
        realW s = (lo * fhi - hi * flo) / (fhi - flo);
        s = SELECT((real)0.5 * (lo + hi), s, s > lo && s < hi);
        const realW fs = horner_lanes(a, degree, s);
        const maskW zero = running && fs == 0;
        exact = SELECT(exact, s, zero);
        found = found || zero;
        running = running && !zero;
        const maskW same = (fs < 0) == (flo < 0), left = running && same, right = running && !same;
        lo = SELECT(lo, s, left);
        flo = SELECT(flo, fs, left);
        fhi = SELECT(fhi, fhi * (real)0.5, left && side == -1);
        hi = SELECT(hi, s, right);
        fhi = SELECT(fhi, fs, right);
        flo = SELECT(flo, flo * (real)0.5, right && side == 1);
        side = SELECT(SELECT(side, (intW)-1, left), (intW)1, right);
        running = running && hi - lo > tol;
    }
    return SELECT((real)0.5 * (lo + hi), exact, found);
}

/* A double root of p in [lo, hi] that rounding hid (Descartes' rule then counts no sign change
 * there), or NO_ROOT. Rounding either splits a double root into two real roots closer than the
 * transforms can resolve or turns it into a complex pair a hair off the axis; either way p has a
 * critical point x (a sign change of p') where p is zero within rounding, and the pair, near
 * x +- sqrt(-p(x) / c2) with c2 = p''(x)/2, lies within LOST_PAIR_WIDTH of the axis. The second
 * test rejects shallow extrema of polynomials whose values are small against their terms. Only
 * intervals narrower than HIDDEN_ROOT_SPAN are searched: a pair is lost from the counts at about
 * its distance from the axis, and wider searches took near misses for hits (measured on the
 * certified suite: in float, 1.2e-3 lost 0.3% of Steiner's random rays and 1.5e-4 two thirds of
 * the tangent rays; in double, 5e-7 missed Steiner's double lines, 4e-6 finds them all).
 * In the lanes of `todo`. */
realW hidden_double_root_lanes(const realW *a, int degree, realW lo, realW hi, real tol, maskW todo)
{
    if (!ANY(todo)) return NO_ROOT;
    realW da[MAXDEG];
    for (int k = 0; k < degree; ++k) da[k] = (k + 1) * a[k + 1];
    const realW flo = horner_lanes(da, degree - 1, lo), fhi = horner_lanes(da, degree - 1, hi);
    const maskW search = todo && !(hi - lo > HIDDEN_ROOT_SPAN) && degree >= 2 && flo != 0 && fhi != 0
                         && (flo < 0) != (fhi < 0);
    if (!ANY(search)) return NO_ROOT;
    realW d2;
    const realW x = illinois_root_lanes(da, degree - 1, lo, hi, flo, fhi, (realW)tol, search);
    horner_with_derivative_lanes(da, degree - 1, x, &d2);
    const realW v = horner_lanes(a, degree, x);
    const maskW near = fabs(v) <= (real)0.5 * fabs(d2) * (real)LOST_PAIR_WIDTH * (real)LOST_PAIR_WIDTH;
    return SELECT((realW)NO_ROOT, x, search && near && zero_within_rounding_lanes(a, degree, x));
}

/* Rays stored one after another, `stride` values each: value p[0] of rays first .. first + LANES - 1,
 * one per lane ... */
realW load_lanes(__global const real *p, size_t first, int stride)
{
    realW v;
    UNROLL for (int j = 0; j < LANES; ++j) LANE(v, j) = p[(first + j) * stride];
    return v;
}

/* ... and back. */
void store_lanes(__global real *p, size_t first, int stride, realW v)
{
    UNROLL for (int j = 0; j < LANES; ++j) p[(first + j) * stride] = LANE(v, j);
}

/* x^n for a whole n >= 0, by repeated squaring: exact for n <= 2 and within about (2 log2 n) ulps
 * of the rounded x^n otherwise (each multiplication rounds once); pow() would cost 170 ns
 * (kernels/maths.cl). */
realW pow_int(realW x, int n)
{
    realW result = 1;
    for (; n > 0; n >>= 1, x *= x)
        if (n & 1) result *= x;
    return result;
}


/* The real cube root (PoCL's cbrt: 60 ns a call): a first guess from the exponent bits (the bit
 * pattern divided by 3 plus a constant, W. Kahan's trick: within 3.5% of the root), then Newton
 * steps y -= (y^3 - |x|) / (3 y^2), each squaring the relative error, every lane at once. Error
 * measured over 4e5 normal arguments of both signs in 1e-30..1e30 (double) and 1e-12..1e12 (float):
 * at most 0.8 ulp after 4 steps in double and 0.75 ulp after 3 in float (one fewer step: 4600 ulp
 * and 9 ulp). Zero, infinities and NaN come back as they are; subnormal arguments get a worse first
 * guess and are not covered by the bound. */
#ifdef REAL_DOUBLE
#define CBRT_STEPS 4
#define CBRT_MAGIC 0x2a9f7893782da1ceUL
#else
#define CBRT_STEPS 3
#define CBRT_MAGIC 709958130u
#endif
realW cbrt_newton(realW x)
{
    const realW a = fabs(x);
    realW y = FROM_BITSW(AS_BITSW(a) / 3 + CBRT_MAGIC);
    UNROLL for (int it = 0; it < CBRT_STEPS; ++it) y -= (y * y * y - a) / (3 * y * y);
    return SELECT(SELECT(y, -y, x < 0), x, a == 0 || !isfinite(a));
}

/* cos(acos(x) / 3) for x in [-1, 1], the trigonometric form of a cubic's largest root, without
 * PoCL's acos and cos (40 and 50 ns a double4 call). With s = sqrt((1 + x) / 2) it is
 * cos(2/3 acos(s)), analytic on [0, 1]: 1/2 + s q(s) with q of degree 7 (a least-squares Chebyshev
 * fit; exact at x = -1) is within 3.4e-8 of it. In double one Newton step on the triple-angle
 * equation 4c^3 - 3c = x follows: the result is within 1.6e-15 + 2 eps / (12c^2 - 3) of the true
 * value, the second term being how far moving x by a few ulps moves c. It matters only near x = -1,
 * where that equation has a double root (the cubic's two larger roots meet), and there the cubic's
 * own coefficients' rounding moves its roots as far. In float the polynomial alone, within
 * 1.2e-7 (a step would add rounding there). Measured on the device at 4e4 points, half of them
 * within 0.1 of x = -1 (tests/test_packets.py). */
realW cos_third_acos(realW x)
{
    const realW s = sqrt((real)0.5 + (real)0.5 * x);
    realW q = (real)-0.0008613709217848487;
    q = q * s + (real)0.0045527554578712395;
    q = q * s + (real)-0.011625096610662246;
    q = q * s + (real)0.020709542138880713;
    q = q * s + (real)-0.03241300321767934;
    q = q * s + (real)0.05339459960891294;
    q = q * s + (real)-0.11110768344579433;
    q = q * s + (real)0.5773502237213514;
    realW c = (real)0.5 + s * q;
#ifdef REAL_DOUBLE
    const realW slope = 12 * c * c - 3;
    c = SELECT(c, c - (4 * c * c * c - 3 * c - x) / slope, slope > 0);
#endif
    return c;
}

/* 2^-ilogb(x) for a normal x > 0 below the top binade, from the exponent bits: PoCL's ilogb and
 * ldexp are library calls, one per lane (11% of Barth's render in the Descartes isolator).
 * Multiplying by it is exact, as ldexp is. Elsewhere (the top binade, a subnormal x, inf, NaN) the
 * exponent is clamped: a partial scaling, still exact. */
#ifdef REAL_DOUBLE
#define EXPONENT_SHIFT 52
#define EXPONENT_MASK 0x7ff
#else
#define EXPONENT_SHIFT 23
#define EXPONENT_MASK 0xff
#endif
realW inverse_power_of_two(realW x)
{
    bitsW biased = (AS_BITSW(x) >> EXPONENT_SHIFT) & EXPONENT_MASK;
    biased = SELECT(biased, (bitsW)1, biased < 1);
    biased = SELECT(biased, (bitsW)(EXPONENT_MASK - 2), biased > EXPONENT_MASK - 2);
    return FROM_BITSW((bitsW)(EXPONENT_MASK - 1 - biased) << EXPONENT_SHIFT);
}

/* 2^-level for 0 <= level <= MAXDEPTH, exactly, from the exponent bits (ldexp is a library call
 * per lane). */
realW half_power(intW level)
{
    return FROM_BITSW(BITSW_OF_INT((intW)(EXPONENT_MASK >> 1) - level) << EXPONENT_SHIFT);
}

/* The fewest halvings of (0, 1] that reach tol, the least L with 2^-L <= tol: -ilogb(tol) for a
 * normal tol, read from its exponent bits (a loop of halvings cost 6% of Barth's render), at most
 * MAXDEPTH. */
int bisection_levels(real tol)
{
    const int e = (int)((BITS_OF(tol) >> EXPONENT_SHIFT) & EXPONENT_MASK) - (EXPONENT_MASK >> 1);
    return tol > 0 && -e < MAXDEPTH ? (-e > 0 ? -e : 0) : MAXDEPTH;
}

/* The isolators' stacks of right halves still to search, one stack per lane: an interval's
 * coefficients, its position and its level. A lane indexes its stack by its own count, so a push
 * or a pop copies lane by lane. Written once for the coefficient and position types and the depth:
 * RealStack (descartes, bernstein) and LongStack (descartes-fixed's 64-bit integers), MAXDEPTH
 * deep; mixed.cl's PieceStack. */
#define LANE_STACK(Stack, C, P, LANE_C, LANE_P, DEPTH)                                             \
typedef struct {                                                                                    \
    C c[DEPTH][MAXDEG + 1];                                                                         \
    P pos[DEPTH];                                                                                   \
    intW level[DEPTH];                                                                              \
} Stack;                                                                                            \
                                                                                                    \
/* In the lanes of m: c[0..degree], pos and level onto the lane's stack, whose top grows by one. */ \
void push_##Stack(Stack *s, maskW m, intW *top, const C *c, int degree, P pos, intW level)         \
{                                                                                                   \
    UNROLL for (int i = 0; i < LANES; ++i) {                                                        \
        if (!LANE_INT(m, i)) continue;                                                              \
        const int t = LANE_INT(*top, i);                                                            \
        for (int k = 0; k <= degree; ++k) LANE_C(s->c[t][k], i) = LANE_C(c[k], i);                  \
        LANE_P(s->pos[t], i) = LANE_P(pos, i);                                                      \
        LANE_INT(s->level[t], i) = LANE_INT(level, i);                                              \
    }                                                                                               \
    *top = SELECT(*top, *top + 1, m);                                                               \
}                                                                                                   \
                                                                                                    \
/* Where the active lanes of `done` have searched their interval: the next right half off the      \
 * lane's stack into c, pos and level, or, on an empty stack, the end of that lane's search.        \
 * Returns the lanes still searching. */                                                            \
maskW next_from_##Stack(Stack *s, maskW active, maskW done, intW *top, C *c, int degree, P *pos,   \
                        intW *level)                                                                \
{                                                                                                   \
    const maskW pop = active && done && *top > 0;                                                   \
    if (ANY(pop)) {                                                                                 \
        *top = SELECT(*top, *top - 1, pop);                                                         \
        UNROLL for (int i = 0; i < LANES; ++i) {                                                    \
            if (!LANE_INT(pop, i)) continue;                                                        \
            const int t = LANE_INT(*top, i);                                                        \
            for (int k = 0; k <= degree; ++k) LANE_C(c[k], i) = LANE_C(s->c[t][k], i);              \
            LANE_P(*pos, i) = LANE_P(s->pos[t], i);                                                 \
            LANE_INT(*level, i) = LANE_INT(s->level[t], i);                                         \
        }                                                                                           \
    }                                                                                               \
    return active && !(done && !pop);                                                               \
}
LANE_STACK(RealStack, realW, realW, LANE, LANE, MAXDEPTH)
LANE_STACK(LongStack, longW, ulongW, LANE_LONG, LANE_ULONG, MAXDEPTH)

/* p = a[0..degree] in the lanes of m, the constant 1 elsewhere: a polynomial without roots, which
 * every solver dismisses at once, for a solver run on a whole packet on behalf of some lanes. */
void only_in_lanes(const realW *a, int degree, maskW m, realW *p)
{
    for (int k = 0; k <= degree; ++k) p[k] = SELECT((realW)(k == 0 ? 1 : 0), a[k], m);
}

realW dot_lanes(const realW *a, const realW *b)
{
    realW s = 0;
    UNROLL for (int i = 0; i < N; ++i) s += a[i] * b[i];
    return s;
}
#endif
