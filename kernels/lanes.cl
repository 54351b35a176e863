/* Ray packets: LANES rays per work-item as OpenCL vectors. A lane-generic function is written once
 * on the lane types realW / maskW / intW and the macros below, and is the scalar function at
 * LANES 1 (realW = real, maskW = bool, SELECT = ?:). The host picks LANES per device and precision
 * (algcl/program.py: lanes_for); a program defines LANES, and real (common.cl), before this file.
 *
 * Masks are what comparisons of the vector types give: -1 (true) or 0 per lane, combined with
 * !, && and || (element-wise on vectors; never ~, which is not a negation at LANES 1). A ray that is
 * done keeps computing with its lane masked off: lanes run in step, a loop runs while ANY lane needs
 * it.
 */
#define VECTOR_(type, n) type##n
#define VECTOR(type, n) VECTOR_(type, n) /* VECTOR(double, 4): double4 */

#if LANES == 1
typedef real realW;
typedef int intW;
typedef int exponentW; /* what ilogb() gives and ldexp() takes */
typedef bool maskW;
typedef uint uintW;
typedef long longW; /* 64-bit integers whatever the precision (descartes-fixed) */
typedef ulong ulongW;
#define SELECT(a, b, m) ((m) ? (b) : (a)) /* b where m, else a */
#define ANY(m) (m)
#define LANE(v, i) (v) /* the value of lane i of a realW */
#define LANE_INT(v, i) (v)
#define LANE_LONG(v, i) (v)
#define LANE_ULONG(v, i) (v)
#define SET_LANE(v, i, x) ((v) = (x)) /* lane i of the realW variable v set to x */
#define SET_LANE_INT(v, i, x) ((v) = (x))
#define SET_LANE_LONG(v, i, x) ((v) = (x))
#define SET_LANE_ULONG(v, i, x) ((v) = (x))
#define TO_REALW(v) ((real)(v))
#define TO_UINTW(v) ((uint)(v))
#define TO_LONGW(v) ((long)(v))
#define TO_EXPONENTW(v) ((int)(v))
#define AS_LONGW(v) ((long)(v)) /* the same bits */
#define AS_ULONGW(v) ((ulong)(v))
#define LONG_MASK(m) (m) /* a maskW as the mask of longW values ... */
#define MASK_OF_LONG(m) (m) /* ... and back */
#define LANE_INDEX 0
#else
#ifdef REAL_DOUBLE
typedef VECTOR(double, LANES) realW;
typedef VECTOR(long, LANES) intW; /* the lane width of realW, as the conditional operator wants */
typedef long lane_int;
#define TO_REALW(v) VECTOR(convert_double, LANES)(v)
#define LONG_MASK(m) (m) /* maskW is already 64 bits a lane */
#define MASK_OF_LONG(m) (m)
#else
typedef VECTOR(float, LANES) realW;
typedef VECTOR(int, LANES) intW;
typedef int lane_int;
#define TO_REALW(v) VECTOR(convert_float, LANES)(v)
#define LONG_MASK(m) VECTOR(convert_long, LANES)(m) /* -1 and 0 convert exactly */
#define MASK_OF_LONG(m) VECTOR(convert_int, LANES)(m)
#endif
typedef VECTOR(int, LANES) exponentW;
typedef VECTOR(uint, LANES) uintW;
typedef intW maskW;
typedef VECTOR(long, LANES) longW;
typedef VECTOR(ulong, LANES) ulongW;
#define TO_UINTW(v) VECTOR(convert_uint, LANES)(v)
#define TO_LONGW(v) VECTOR(convert_long, LANES)(v)
#define TO_EXPONENTW(v) VECTOR(convert_int, LANES)(v)
#define AS_LONGW(v) VECTOR(as_long, LANES)(v)
#define AS_ULONGW(v) VECTOR(as_ulong, LANES)(v)
/* Lane i of a vector, read through a union of the vector and an array of its elements (C99 and
 * OpenCL C define reading a union member other than the one last stored as reinterpreting its
 * bytes; a pointer of the element type to the vector would break the aliasing rules, which a newer
 * compiler may rely on), and written as a blend: no memory, and nothing undefined. */
typedef union { realW whole; real lane[LANES]; } realW_lanes;
typedef union { intW whole; lane_int lane[LANES]; } intW_lanes;
typedef union { longW whole; long lane[LANES]; } longW_lanes;
typedef union { ulongW whole; ulong lane[LANES]; } ulongW_lanes;
#define LANE(v, i) (((realW_lanes){ (v) }).lane[i])
#define LANE_INT(v, i) (((intW_lanes){ (v) }).lane[i])
#define LANE_LONG(v, i) (((longW_lanes){ (v) }).lane[i])
#define LANE_ULONG(v, i) (((ulongW_lanes){ (v) }).lane[i])
#define SET_LANE(v, i, x) ((v) = SELECT((v), (realW)(x), LANE_INDEX == (i)))
#define SET_LANE_INT(v, i, x) ((v) = SELECT((v), (intW)(x), LANE_INDEX == (i)))
#define SET_LANE_LONG(v, i, x) ((v) = SELECT((v), (longW)(x), LONG_MASK(LANE_INDEX == (i))))
#define SET_LANE_ULONG(v, i, x) ((v) = SELECT((v), (ulongW)(x), LONG_MASK(LANE_INDEX == (i))))
/* Not select(), any() and all(), which PoCL makes library calls: the conditional operator on
 * vectors is one blend, OR-ing halves a few instructions. Where the implementation inlines any()
 * (ANY_BUILTIN, a switch of algcl/program.py's PLATFORMS table: Intel's runtimes), ANY is any(): a
 * test of the lanes' sign bits. ANY's argument is a mask, every lane -1 or 0 (a comparison, or
 * masks joined by &&, || and !), on which the two forms agree. */
#define SELECT(a, b, m) ((m) ? (b) : (a))
#if ANY_BUILTIN
#define ANY(m) any(m)
#else
#define ANY_2(m) (((m).s0 | (m).s1) != 0)
#define ANY_4(m) ANY_2((m).lo | (m).hi)
#define ANY_8(m) ANY_4((m).lo | (m).hi)
#define ANY_16(m) ANY_8((m).lo | (m).hi)
#define ANY(m) VECTOR(ANY_, LANES)(m)
#endif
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

/* A real's bit pattern as an unsigned integer of its width, per lane (maths.cl's cube root guess
 * and exact powers of two). */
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
typedef BITS_TYPE bitsW;
#define AS_BITSW BITS_OF
#define FROM_BITSW REAL_FROM_BITS
#define BITSW_OF_INT(v) ((BITS_TYPE)(v)) /* an intW's value (an int at LANES 1) */
#else
typedef VECTOR(BITS_TYPE, LANES) bitsW;
#define AS_BITSW VECTOR(BITS_OF, LANES)
#define FROM_BITSW VECTOR(REAL_FROM_BITS, LANES)
#define BITSW_OF_INT(v) AS_BITSW(v) /* intW has realW's lane width: its bits, for values >= 0 */
#endif

/* Rays stored one after another, `stride` values each: value p[0] of rays first .. first + LANES - 1,
 * one per lane ... */
realW load_lanes(__global const real *p, size_t first, int stride)
{
    realW v = 0;
    UNROLL for (int j = 0; j < LANES; ++j) SET_LANE(v, j, p[(first + j) * stride]);
    return v;
}

/* ... and back. */
void store_lanes(__global real *p, size_t first, int stride, realW v)
{
    UNROLL for (int j = 0; j < LANES; ++j) p[(first + j) * stride] = LANE(v, j);
}

realW dot_lanes(const realW *a, const realW *b)
{
    realW s = 0;
    UNROLL for (int i = 0; i < N; ++i) s += a[i] * b[i];
    return s;
}

