"""What algcl accepts, in one place: each limit bounds the work or the memory of a stage, and every
refusal it causes is listed in docs/errors.md."""

from __future__ import annotations

import os

# The root finders' highest degree: no irreducible factor of P the compiler finds may pass it.
MAX_DEGREE = 40
# The degree of P as written, and of every power and product on the way to it: (x^2 + y^2 + z^2 - 1)^13
# is P of degree 26, drawn as the sphere it is; a factor of degree 41 is refused after factoring.
MAX_WRITTEN_DEGREE = 4 * MAX_DEGREE
# Bits of an exact constant such as 3^96: far beyond double precision already.
MAX_NUMBER_BITS = 4096
# Terms of the expanded P and of every polynomial on the way to it (a degree-24 surface in 3
# coordinates has at most 2925); ALGCL_MAX_TERMS raises it for big surfaces in many coordinates.
MAX_TERMS = int(os.environ.get("ALGCL_MAX_TERMS", "20000"))
# Numbers, names and operators in one file: the parser and every walk over the tree take time and
# memory in proportion (docs/errors.md has the figures). A polynomial within the CSE limit, written
# out expanded, has fewer than 10,000 terms: some 100,000 tokens.
MAX_TOKENS = 250_000
# Coordinates, parameters and distinct irrational constants (sqrt(2), pi, ...) together: each is a
# generator of every polynomial ring the compiler works in, and the ray ring has 2 per coordinate.
MAX_SYMBOLS = 32
# The work limits below are set so that each stage ends within about a minute at its limit on one
# core; docs/errors.md has the cost of a unit of each.
# Products of two terms in expanding P, bounded from the tree before any is made.
MAX_EXPANSION_WORK = 10_000_000
# Factoring P, where a line's image shows it may have factors: its terms x total degree x that
# image's factors (SymPy's multivariate Hensel lifting grows with each).
MAX_FACTOR_WORK = 1_000_000
# Terms of one factor with the ray substituted, before they are collected by powers of t.
MAX_RAY_TERMS = 100 * MAX_TERMS
# Arithmetic operations of one factor's ray coefficients (and, apart, of its gradient) before CSE.
MAX_CSE_OPERATIONS = 200_000
# Products of coefficients the tree form makes, bounded from the tree (Chmutov's 16th-degree
# surface makes 25,000).
MAX_TREE_WORK = 200_000
