/* Cheap replacements for PoCL's slow maths builtins. PoCL 3.0's builtins are library calls, not
 * instructions: measured per double4 call on the 2-core CPU device, fabs 9 ns (the instruction: a
 * bit mask, ~0), cbrt 60 ns, pow 170 ns, acos 18-27 ns, cos 28-37 ns, against 0.5-1.5 ns for an
 * arithmetic operation. Each replacement states its error bound; tests/test_packets.py checks the
 * approximate ones on the device. Integer powers: pow_int (kernels/lanes.cl), repeated squaring.
 */

#ifndef ALGCL_MATHS /* a solver's text may bring this file with it (as lanes.cl) */
#define ALGCL_MATHS

/* fabs, fmin and fmax as clang's element-wise builtins: the instructions themselves (llvm.fabs,
 * llvm.minnum, llvm.maxnum), with exactly the OpenCL functions' results, NaN handling included:
 * no error. For every program (scalar solvers too); other compilers keep their own. Both arguments
 * of fmin and fmax must have the same type (no vector-with-scalar form). */
#if defined(__clang__) && defined(__has_builtin)
#if __has_builtin(__builtin_elementwise_abs) && __has_builtin(__builtin_elementwise_min) \
    && __has_builtin(__builtin_elementwise_max)
#undef fabs
#undef fmin
#undef fmax
#define fabs(x) __builtin_elementwise_abs(x)
#define fmin(x, y) __builtin_elementwise_min(x, y)
#define fmax(x, y) __builtin_elementwise_max(x, y)
#endif
#endif

/* The real cube root, for the closed-form cubic: a first guess from the exponent bits (the bit
 * pattern divided by 3 plus a constant, W. Kahan's trick: within 3.5% of the root), then Newton
 * steps y -= (y^3 - |x|) / (3 y^2), each squaring the relative error. Error measured over
 * 4e5 normal arguments of both signs in 1e-30..1e30 (double) and 1e-12..1e12 (float): at most 0.8 ulp
 * after 4 steps in double and 0.75 ulp after 3 in float (one fewer step: 4600 ulp and 9 ulp). Zero,
 * infinities and NaN come back as they are; subnormal arguments get a worse first guess and are not
 * covered by the bound. */
#ifdef REAL_DOUBLE
#define CBRT_STEPS 4
#define CBRT_MAGIC 0x2a9f7893782da1ceUL
#define AS_BITS as_ulong
#define FROM_BITS as_double
#else
#define CBRT_STEPS 3
#define CBRT_MAGIC 709958130u
#define AS_BITS as_uint
#define FROM_BITS as_float
#endif
real cbrt_newton(real x)
{
    const real a = fabs(x);
    if (a == 0 || !isfinite(a)) return x;
    real y = FROM_BITS(AS_BITS(a) / 3 + CBRT_MAGIC);
    for (int it = 0; it < CBRT_STEPS; ++it) y -= (y * y * y - a) / (3 * y * y);
    return copysign(y, x);
}
#endif
