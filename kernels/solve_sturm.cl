// algcl solver: max degree 24; falls back on bernstein
/* Sturm sequences with bisection, then regula falsi: the method of POV-Ray's `sturm` option.
 *
 * p0 = p, p1 = p', p(k+1) = -rem(p(k-1), p(k)). The number of sign changes V(x) of the sequence at x
 * drops by the number of distinct real roots in (a, b] between a and b, multiple roots counted once.
 * Bisection keeps the leftmost half that still holds a root until one simple root is bracketed, then
 * Illinois regula falsi refines it. A remainder whose coefficients are all below STURM_ZERO of the
 * dividend's is taken as zero: the sequence then ends at gcd(p, p'), which keeps counting multiple
 * roots (tangent rays) once each. The sequence is computed in the working precision; it is the
 * numerically weakest of the isolators at high degree (see docs/solvers.md), and near a close pair
 * of simple roots a remainder below STURM_ZERO makes it count them once. A count that p's own signs
 * contradict (p changes sign between 0 and the interval taken as the first root's, or between 0
 * and 1 when the counts say no root) sends the ray to the Bernstein isolator (solve_bernstein.cl).
 */
#ifdef REAL_DOUBLE
#define STURM_ZERO 1e-10
#else
#define STURM_ZERO 1e-5
#endif

/* Builds the sequence in seq (row k: coefficients of p_k, degree deg[k]); returns its length. */
int sturm_sequence(const real *a, real seq[DEG + 1][DEG + 1], int *deg)
{
    real big = 0;
    for (int k = 0; k <= DEG; ++k) big = fmax(big, fabs(a[k]));
    if (big == 0) return 0;
    deg[0] = DEG;
    for (int k = 0; k <= DEG; ++k) seq[0][k] = a[k] / big;
    while (deg[0] > 0 && fabs(seq[0][deg[0]]) <= REAL_EPS) --deg[0];
    if (deg[0] == 0) return 1;
    deg[1] = deg[0] - 1;
    for (int k = 0; k < deg[0]; ++k) seq[1][k] = (k + 1) * seq[0][k + 1];
    int count = 2;
    while (count <= DEG && deg[count - 1] > 0) {
        const int du = deg[count - 2], dv = deg[count - 1];
        real r[DEG + 1];
        for (int k = 0; k <= du; ++k) r[k] = seq[count - 2][k];
        const real *v = seq[count - 1];
        for (int i = du - dv; i >= 0; --i) {
            real q = r[dv + i] / v[dv];
            for (int j = 0; j <= dv; ++j) r[i + j] -= q * v[j];
        }
        real scale = 0, rbig = 0;
        for (int k = 0; k <= du; ++k) scale = fmax(scale, fabs(seq[count - 2][k]));
        int dr = dv - 1;
        for (int k = 0; k <= dr; ++k) rbig = fmax(rbig, fabs(r[k]));
        if (rbig <= STURM_ZERO * scale) break; /* zero remainder: p has a multiple root */
        while (dr > 0 && fabs(r[dr]) <= STURM_ZERO * rbig) --dr;
        for (int k = 0; k <= dr; ++k) seq[count][k] = -r[k] / rbig;
        deg[count] = dr;
        ++count;
    }
    return count;
}

int sturm_sign_changes(real seq[DEG + 1][DEG + 1], const int *deg, int count, real x)
{
    int changes = 0;
    real last = 0;
    for (int k = 0; k < count; ++k) {
        real v = horner(seq[k], deg[k], x);
        if (v != 0) {
            if (last != 0 && (v < 0) != (last < 0)) ++changes;
            last = v;
        }
    }
    return changes;
}

/* Whether p's values contradict "no root of p in (0, x)": its sign at 0 and at x differ. */
bool sign_change_before(const real *a, real x)
{
    real fx = horner(a, DEG, x);
    return a[0] != 0 && fx != 0 && (a[0] < 0) != (fx < 0);
}

real first_root(const real *a, real tol)
{
    real seq[DEG + 1][DEG + 1];
    int deg[DEG + 1];
    const int count = sturm_sequence(a, seq, deg);
    if (count < 2) return NO_ROOT;
    real lo = 0, hi = 1;
    int vlo = sturm_sign_changes(seq, deg, count, lo), vhi = sturm_sign_changes(seq, deg, count, hi);
    if (vlo - vhi <= 0) return sign_change_before(a, 1) ? fallback_first_root(a, tol) : NO_ROOT;
    for (int it = 0; it < 200; ++it) {
        if (vlo - vhi == 1) {
            real flo = horner(a, DEG, lo), fhi = horner(a, DEG, hi);
            if (flo != 0 && fhi != 0 && (flo < 0) != (fhi < 0))
                return sign_change_before(a, lo) ? fallback_first_root(a, tol)
                                                 : illinois_root(a, DEG, lo, hi, flo, fhi, tol);
        }
        if (hi - lo <= tol) break; /* a root of even multiplicity, or a cluster */
        real mid = (real)0.5 * (lo + hi);
        int vmid = sturm_sign_changes(seq, deg, count, mid);
        if (vlo - vmid >= 1) { hi = mid; vhi = vmid; }
        else { lo = mid; vlo = vmid; }
    }
    return sign_change_before(a, lo) ? fallback_first_root(a, tol) : (real)0.5 * (lo + hi);
}
