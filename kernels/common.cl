/* Shared by every algcl program. The host defines REAL_DOUBLE (or not), DEG and N before this. */
#ifdef REAL_DOUBLE
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double real;
#define REAL_EPS DBL_EPSILON
#define MAXDEPTH 52 /* bisection levels: below 2^-52 of the interval nothing is resolved */
#define LOST_PAIR_WIDTH 1e-6 /* how far off the axis rounding moves a double root: hidden_double_root */
#define HIDDEN_ROOT_SPAN 4e-6
#else
typedef float real;
#define REAL_EPS FLT_EPSILON
#define MAXDEPTH 23
#define LOST_PAIR_WIDTH 3e-4
#define HIDDEN_ROOT_SPAN 3e-4
#endif
#define ZERO_SLACK 64 /* a value within ZERO_SLACK * REAL_EPS of its terms' size is zero */

/* What a solver returns when the polynomial has no root in (0, 1]. */
#define NO_ROOT ((real)2)

/* The bodies of Horner's rule and of the rounding test, written once for a value type T: for real
 * here, for the lane types in lanes.cl (`horner` names the Horner function of the same type). */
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
#define ZERO_WITHIN_ROUNDING(T, horner)                                                             \
{                                                                                                   \
    T size = 0, power = 1;                                                                          \
    for (int k = 0; k <= degree; ++k, power *= s) size += fabs(a[k]) * power;                       \
    return fabs(horner(a, degree, s)) <= ZERO_SLACK * REAL_EPS * size;                              \
}

/* p(s) = sum a[k] s^k by Horner's rule. */
real horner(const real *a, int degree, real s) HORNER(real)

/* p(s) and p'(s) together. */
real horner_with_derivative(const real *a, int degree, real s, real *dp) HORNER_WITH_DERIVATIVE(real)

/* Whether p(s) is zero as far as rounding in p's coefficients can tell. */
bool zero_within_rounding(const real *a, int degree, real s) ZERO_WITHIN_ROUNDING(real, horner)

/* The root of p in (lo, hi), given p(lo) = flo and p(hi) = fhi of opposite signs: Illinois
 * regula falsi (the paper found regula falsi faster than bisection inside an isolating interval;
 * the Illinois rule halves a stale end's value so convergence stays superlinear). */
real illinois_root(const real *a, int degree, real lo, real hi, real flo, real fhi, real tol)
{
    int side = 0;
    for (int it = 0; it < 100 && hi - lo > tol; ++it) {
        real s = (lo * fhi - hi * flo) / (fhi - flo);
        if (!(s > lo && s < hi)) s = (real)0.5 * (lo + hi);
        real fs = horner(a, degree, s);
        if (fs == 0) return s;
        if ((fs < 0) == (flo < 0)) {
            lo = s; flo = fs;
            if (side == -1) fhi *= (real)0.5;
            side = -1;
        } else {
            hi = s; fhi = fs;
            if (side == 1) flo *= (real)0.5;
            side = 1;
        }
    }
    return (real)0.5 * (lo + hi);
}

/* A Newton step from s, kept only when it lowers |p| (so a good root is never made worse). */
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

/* A double root of p in [lo, hi] that rounding hid (Descartes' rule then counts no sign change
 * there), or NO_ROOT. Rounding either splits a double root into two real roots closer than the
 * transforms can resolve or turns it into a complex pair a hair off the axis; either way p has a
 * critical point x (a sign change of p') where p is zero within rounding, and the pair, near
 * x +- sqrt(-p(x) / c2) with c2 = p''(x)/2, lies within LOST_PAIR_WIDTH of the axis. The second
 * test rejects shallow extrema of polynomials whose values are small against their terms. Only
 * intervals narrower than HIDDEN_ROOT_SPAN are searched: a pair is lost from the counts at about
 * its distance from the axis, and wider searches took near misses for hits (measured on the
 * certified suite: in float, 1.2e-3 lost 0.3% of Steiner's random rays and 1.5e-4 two thirds of
 * the tangent rays; in double, 5e-7 missed Steiner's double lines, 4e-6 finds them all). */
real hidden_double_root(const real *a, int degree, real lo, real hi, real tol)
{
    real da[MAXDEG];
    for (int k = 0; k < degree; ++k) da[k] = (k + 1) * a[k + 1];
    real flo = horner(da, degree - 1, lo), fhi = horner(da, degree - 1, hi);
    if (hi - lo > HIDDEN_ROOT_SPAN || degree < 2 || flo == 0 || fhi == 0 || (flo < 0) == (fhi < 0)) return NO_ROOT;
    real x = illinois_root(da, degree - 1, lo, hi, flo, fhi, tol), d2;
    horner_with_derivative(da, degree - 1, x, &d2);
    real v = horner(a, degree, x);
    bool near = fabs(v) <= (real)0.5 * fabs(d2) * (real)LOST_PAIR_WIDTH * (real)LOST_PAIR_WIDTH;
    return near && zero_within_rounding(a, degree, x) ? x : NO_ROOT;
}

real dot_n(const real *a, const real *b)
{
    real s = 0;
    for (int i = 0; i < N; ++i) s += a[i] * b[i];
    return s;
}
