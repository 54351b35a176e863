// algcl solver: max degree 24
/* The paper's root finder: Collins-Uspensky (Vincent-Collins-Akritas) isolation by Descartes' rule
 * of signs, leftmost interval first, then Illinois regula falsi inside the isolating interval.
 *
 * Work is on (0, 1). Descartes' rule is applied to b(x) = (x+1)^n q(1/(x+1)) (reverse the
 * coefficients, then a Taylor shift by 1, additions only); sign variations of b bound the roots of q
 * in (0, 1) and equal them when 0 or 1. Halves: qL(s) = q(s/2) (a scaling by powers of two) and
 * qR(s) = qL(s + 1) (a Taylor shift). Right halves wait on a small fixed stack.
 */

/* p(x) <- p(x + 1) in place: n(n+1)/2 additions (Taylor shift by 1). */
void taylor_shift1(real *c)
{
    for (int i = 0; i < DEG; ++i)
        for (int j = DEG - 1; j >= i; --j)
            c[j] += c[j + 1];
}

/* Sign variations of the Descartes transform of q on (0, 1). */
int descartes_variations(const real *q)
{
    real b[DEG + 1];
    for (int k = 0; k <= DEG; ++k)
        b[k] = q[DEG - k];
    taylor_shift1(b);
    return sign_variations(b, DEG);
}

/* Scale q by a power of two so its largest coefficient is near 1 (exact: no rounding). */
void normalize_by_power_of_two(real *q)
{
    real big = 0;
    for (int k = 0; k <= DEG; ++k)
        big = fmax(big, fabs(q[k]));
    if (big > 0) {
        int e = ilogb(big);
        for (int k = 0; k <= DEG; ++k)
            q[k] = ldexp(q[k], -e);
    }
}

/* The smallest root in (0, 1] of sum a[k] s^k, or NO_ROOT. A cluster of roots narrower than tol
 * (a multiple root: tangent rays, singular points) is reported at its midpoint. Rounding often hides
 * a double root from Descartes' rule (a complex pair a hair off the axis, or two real roots too close
 * for the shifted coefficients): a half of a split interval without sign variations is searched for
 * one (hidden_double_root in common.cl). */
real first_root(const real *a, real tol)
{
    real q[DEG + 1], stack[MAXDEPTH][DEG + 1];
    ulong stack_pos[MAXDEPTH];
    int stack_level[MAXDEPTH], top = 0;
    int max_level = 0;
    while (max_level < MAXDEPTH && ldexp((real)1, -max_level) > tol) ++max_level;

    for (int k = 0; k <= DEG; ++k) q[k] = a[k];
    normalize_by_power_of_two(q);
    if (horner(q, DEG, 1) == 0 && q[0] != 0 && descartes_variations(q) == 0) return 1;
    int level = 0;
    ulong pos = 0; /* this interval is [pos, pos + 1] * 2^-level */
    for (;;) {
        real width = ldexp((real)1, -level);
        if (pos > 0 && q[0] == 0) /* a root exactly where the interval starts */
            return (real)pos * width;
        int v = descartes_variations(q);
        if (v == 0 && level > 0) { /* a half of an interval that held roots: was one hidden? */
            real s = hidden_double_root(a, DEG, (real)pos * width, (real)(pos + 1) * width, tol);
            if (s != NO_ROOT) return s;
        }
        if (v == 1)
            return ((real)pos + illinois_root(q, DEG, 0, 1, q[0], horner(q, DEG, 1), tol / width)) * width;
        if (v > 1 && level >= max_level)
            return ((real)pos + (real)0.5) * width;
        if (v > 1) {
            /* Bisect: continue in the left half, keep the right half for later. */
            real scale = 1;
            for (int k = 0; k <= DEG; ++k, scale *= (real)0.5) q[k] *= scale;
            normalize_by_power_of_two(q);
            for (int k = 0; k <= DEG; ++k) stack[top][k] = q[k];
            taylor_shift1(stack[top]);
            stack_pos[top] = 2 * pos + 1;
            stack_level[top] = level + 1;
            ++top;
            pos *= 2;
            ++level;
            continue;
        }
        if (top == 0) return NO_ROOT;
        --top;
        for (int k = 0; k <= DEG; ++k) q[k] = stack[top][k];
        pos = stack_pos[top];
        level = stack_level[top];
    }
}
