/* Exact stand-ins for PoCL's builtins that have an instruction or a comparison to stand for them.
 * PoCL 3.0's builtins are library calls, not instructions: measured per double4 call on the 2-core
 * CPU device, fabs 9 ns (the instruction: a bit mask, ~0), isfinite 5-14 ns, cbrt 60 ns, pow 170 ns,
 * acos 40 ns, cos 53 ns, against 0.5-1.5 ns for an arithmetic operation. The replacements that
 * approximate (the cube root, cos(acos(x) / 3), integer powers) and the exact power-of-two scalings
 * are lane-generic, so they are in kernels/lanes.cl after the lane types, each with its error bound
 * (tests/test_packets.py checks them on the device).
 */

#ifndef ALGCL_MATHS /* a solver's text may bring this file with it (as lanes.cl) */
#define ALGCL_MATHS

/* fabs, fmin and fmax as clang's element-wise builtins: the instructions themselves (llvm.fabs,
 * llvm.minnum, llvm.maxnum), with exactly the OpenCL functions' results, NaN handling included:
 * no error. For every program; other compilers keep their own. Both arguments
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
/* isfinite and isinf as comparisons of |x| (PoCL's are library calls, one per lane of a vector):
 * the same results, NaN included (false for both). */
#undef isfinite
#undef isinf
#define isfinite(x) (fabs(x) < INFINITY)
#define isinf(x) (fabs(x) == INFINITY)
#endif
#endif

#endif
