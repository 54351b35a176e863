// algcl solver: max degree 24
/* Descartes' rule on Bernstein coefficients, with de Casteljau subdivision: the numerically gentler
 * form of the paper's isolator that the SURFER family of renderers uses.
 *
 * On (0, 1) the polynomial is sum b[i] C(n,i) s^i (1-s)^(n-i); the sign variations of b bound its
 * roots there (and equal them when 0 or 1), b[0] and b[n] are its values at the ends, and de Casteljau's
 * algorithm at 1/2 gives the coefficients of both halves with averages only. Leftmost half first; right
 * halves wait on a small stack. An isolated root is refined by Illinois regula falsi on the power
 * form in the whole interval's coordinate.
 */

real first_root(const real *a, real tol)
{
    real b[DEG + 1], stack[MAXDEPTH][DEG + 1], stack_lo[MAXDEPTH];
    int stack_level[MAXDEPTH], top = 0, max_level = 0;
    while (max_level < MAXDEPTH && ldexp((real)1, -max_level) > tol) ++max_level;
    /* Power to Bernstein basis on [0, 1]: b[i] = sum_{j<=i} C(i,j)/C(n,j) a[j]. */
    for (int i = 0; i <= DEG; ++i) {
        real sum = 0, c_ij = 1, c_nj = 1; /* C(i, j) and C(n, j), from j = 0 */
        for (int j = 0; j <= i; ++j) {
            sum += c_ij / c_nj * a[j];
            c_ij = c_ij * (i - j) / (j + 1);
            c_nj = c_nj * (DEG - j) / (j + 1);
        }
        b[i] = sum;
    }
    real lo = 0;
    int level = 0;
    for (;;) {
        real width = ldexp((real)1, -level);
        if (lo > 0 && b[0] == 0) return lo; /* a root exactly where the interval starts */
        int v = sign_variations(b, DEG);
        if (v == 0 && level > 0) { /* a half of an interval that held roots: was one hidden? */
            real s = hidden_double_root(a, DEG, lo, lo + width, tol);
            if (s != NO_ROOT) return s;
        }
        bool split = false;
        real flo, fhi;
        if (v == 0 && b[DEG] == 0 && lo + width >= 1) {
            return 1; /* a root exactly at s = 1 (elsewhere the next interval starts there and reports it) */
        } else if (v == 1 && (flo = horner(a, DEG, lo)) != 0 && (fhi = horner(a, DEG, lo + width)) != 0
                   && (flo < 0) != (fhi < 0)) {
            return illinois_root(a, DEG, lo, lo + width, flo, fhi, tol);
        } else if (v >= 1) {
            /* Several roots, or rounding broke the bracket: look closer, down to the tolerance,
             * where a cluster (a multiple root: tangent rays, singular points) is reported. */
            if (level >= max_level) return lo + (real)0.5 * width;
            split = true;
        }
        if (split) {
            /* de Casteljau at 1/2: row r of the triangle starts the left half's b[r] and ends the
             * right half's b[n - r]. The left half stays in b, the right half goes on the stack. */
            real row[DEG + 1];
            for (int i = 0; i <= DEG; ++i) row[i] = b[i];
            for (int r = 0; r <= DEG; ++r) {
                b[r] = row[0];
                stack[top][DEG - r] = row[DEG - r];
                for (int i = 0; i < DEG - r; ++i) row[i] = (real)0.5 * (row[i] + row[i + 1]);
            }
            stack_lo[top] = lo + (real)0.5 * width;
            stack_level[top] = level + 1;
            ++top;
            ++level;
            continue;
        }
        if (top == 0) return NO_ROOT;
        --top;
        for (int i = 0; i <= DEG; ++i) b[i] = stack[top][i];
        lo = stack_lo[top];
        level = stack_level[top];
    }
}
