// Counts the arithmetic a solver does: kernels/common.cl and a solver's text (at LANES 1), compiled
// as C++ on the host with `real` a number type that counts every +, -, *, / and every square root,
// cube root, trigonometric call and hypot as one operation (algcl/opcount.py). Comparisons, fabs,
// copysign, fmin/fmax, clamp, rint and ldexp (an exponent change, a shift in the paper's hardware)
// count nothing; nor does integer arithmetic (descartes-fixed's shifts and adds). The values are
// computed in the kernel's precision (COUNTED_TYPE), so the branches are the kernel's own.
#include <cfloat>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

typedef uint64_t ulong;
typedef uint32_t uint;
#define __global
#define __constant const

static unsigned long long counted_ops = 0;

struct Counted {
    COUNTED_TYPE v;
    Counted() : v(0) {}
    Counted(double x) : v((COUNTED_TYPE)x) {}
    explicit operator double() const { return v; }
    explicit operator long() const { return (long)v; }
    explicit operator int() const { return (int)v; }
    Counted operator-() const { return Counted(-v); }
    Counted &operator+=(Counted o) { ++counted_ops; v += o.v; return *this; }
    Counted &operator-=(Counted o) { ++counted_ops; v -= o.v; return *this; }
    Counted &operator*=(Counted o) { ++counted_ops; v *= o.v; return *this; }
    Counted &operator/=(Counted o) { ++counted_ops; v /= o.v; return *this; }
    friend Counted operator+(Counted a, Counted b) { return a += b; }
    friend Counted operator-(Counted a, Counted b) { return a -= b; }
    friend Counted operator*(Counted a, Counted b) { return a *= b; }
    friend Counted operator/(Counted a, Counted b) { return a /= b; }
    friend bool operator<(Counted a, Counted b) { return a.v < b.v; }
    friend bool operator>(Counted a, Counted b) { return a.v > b.v; }
    friend bool operator<=(Counted a, Counted b) { return a.v <= b.v; }
    friend bool operator>=(Counted a, Counted b) { return a.v >= b.v; }
    friend bool operator==(Counted a, Counted b) { return a.v == b.v; }
    friend bool operator!=(Counted a, Counted b) { return a.v != b.v; }
};

static Counted counted(COUNTED_TYPE v) { ++counted_ops; return Counted(v); }
static Counted sqrt(Counted x) { return counted(std::sqrt(x.v)); }
static Counted cbrt(Counted x) { return counted(std::cbrt(x.v)); }
static Counted acos(Counted x) { return counted(std::acos(x.v)); }
static Counted cos(Counted x) { return counted(std::cos(x.v)); }
static Counted pow(Counted x, Counted y) { return counted(std::pow(x.v, y.v)); }
static Counted hypot(Counted x, Counted y) { return counted(std::hypot(x.v, y.v)); }
static Counted fabs(Counted x) { return Counted(std::fabs(x.v)); }
static Counted copysign(Counted x, Counted y) { return Counted(std::copysign(x.v, y.v)); }
static Counted fmax(Counted x, Counted y) { return Counted(std::fmax(x.v, y.v)); }
static Counted fmin(Counted x, Counted y) { return Counted(std::fmin(x.v, y.v)); }
static Counted clamp(Counted x, Counted lo, Counted hi) { return fmin(fmax(x, lo), hi); }
static Counted rint(Counted x) { return Counted(std::rint(x.v)); }
static Counted ldexp(Counted x, int e) { return Counted(std::ldexp(x.v, e)); }
static int ilogb(Counted x) { return std::ilogb(x.v); }
static bool isfinite(Counted x) { return std::isfinite(x.v); }
static bool isnan(Counted x) { return std::isnan(x.v); }
static bool isinf(Counted x) { return std::isinf(x.v); }
static ulong clz(ulong x) { return x ? __builtin_clzll(x) : 64; }
// Reinterpreting a value's bits (maths.cl's cube root guesses from them): no arithmetic.
template <class To, class From> static To bits_as(From x) { To y; std::memcpy(&y, &x, sizeof y); return y; }
static ulong as_ulong(Counted x) { return bits_as<ulong>((double)x.v); }
static uint as_uint(Counted x) { return bits_as<uint>((float)x.v); }
static Counted as_double(ulong x) { return Counted(bits_as<double>(x)); }
static Counted as_float(uint x) { return Counted(bits_as<float>(x)); }
template <class T> static T min(T a, T b) { return a < b ? a : b; }
template <class T> static T max(T a, T b) { return a > b ? a : b; }

typedef Counted real;
