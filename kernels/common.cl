/* Shared by every algcl program. The host defines REAL_DOUBLE (or not), DEG and N before this. */
#ifdef REAL_DOUBLE
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double real;
#define REAL_EPS DBL_EPSILON
#define MAXDEPTH 52 /* bisection levels: below 2^-52 of the interval nothing is resolved */
#define LOST_PAIR_WIDTH 1e-6 /* how far off the axis rounding moves a double root: hidden_double_root_lanes */
#define HIDDEN_ROOT_SPAN 4e-6
#else
typedef float real;
#define REAL_EPS FLT_EPSILON
#define MAXDEPTH 23
#define LOST_PAIR_WIDTH 3e-4
#define HIDDEN_ROOT_SPAN 3e-4
#endif
/* Vectors wider than the machine's (descartes-fixed's 8 longs a float packet on AVX2) are passed in
 * memory between functions: clang warns that this "changes the ABI", which is harmless inside one
 * program, and the warning would reach every user as pyopencl's CompilerWarning. */
#ifdef __clang__
#pragma clang diagnostic ignored "-Wpsabi"
#endif

/* PoCL 3.0 unrolls no loop by itself; a loop over a count fixed when the program is built (N, DEG,
 * LANES, 3 colours, ...) asks for it, so that its values stay in registers instead of an array on
 * the stack (Kummer's render: 1.25x in double and in float). */
#define UNROLL _Pragma("unroll")
#define ZERO_SLACK 64 /* a value within ZERO_SLACK * REAL_EPS of its terms' size is zero */

/* What a solver returns when the polynomial has no root in (0, 1]. */
#define NO_ROOT ((real)2)

/* The bodies of Horner's rule, written once for a value type T: for real here, for the lane types
 * in lanes.cl. */
#define HORNER(T)                                                                                   \
{                                                                                                   \
    T v = a[degree];                                                                                \
    for (int k = degree - 1; k >= 0; --k)                                                           \
        v = v * s + a[k];                                                                           \
    return v;                                                                                       \
}
#define HORNER_WITH_DERIVATIVE(T)                                                                   \
{                                                                                                   \
    T v = a[degree], dv = 0;                                                                        \
    for (int k = degree - 1; k >= 0; --k) {                                                         \
        dv = dv * s + v;                                                                            \
        v = v * s + a[k];                                                                           \
    }                                                                                               \
    *dp = dv;                                                                                       \
    return v;                                                                                       \
}

/* p(s) = sum a[k] s^k by Horner's rule. */
real horner(const real *a, int degree, real s) HORNER(real)

/* p(s) and p'(s) together. */
real horner_with_derivative(const real *a, int degree, real s, real *dp) HORNER_WITH_DERIVATIVE(real)

/* Up to two Newton steps from s, each kept only when it lowers |p| (so a good root is never made
 * worse). */
real polish_root(const real *a, int degree, real s)
{
    for (int it = 0; it < 2; ++it) {
        real dp, v = horner_with_derivative(a, degree, s, &dp);
        if (dp == 0 || v == 0) break;
        real s2 = s - v / dp;
        if (!(fabs(horner(a, degree, s2)) < fabs(v))) break;
        s = s2;
    }
    return s;
}

real dot_n(const real *a, const real *b)
{
    real s = 0;
    for (int i = 0; i < N; ++i) s += a[i] * b[i];
    return s;
}
