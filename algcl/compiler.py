"""Stage 2: the surface compiler. Expression tree -> exact polynomials -> OpenCL C.

As in Hanrahan's compiler, every coordinate x_i is replaced by the ray o_i + t*d_i and the tree is
evaluated with exact polynomial arithmetic (SymPy's sparse ``ring``; ``Expr.expand`` is far slower),
giving P*(t) = sum a_k t^k with each a_k a polynomial in o, d and the parameters. The coefficients and
the gradient dP/dx_i are then printed as C after common-subexpression elimination (``sympy.cse``).

`compile_surface` runs these passes, one function each:

1. `Facts.scalar_subtrees` (algcl.classify): constants that are not rational (``sqrt(5)``, ``pi``)
   and reciprocals of parameter expressions (``1/(3 - mu^2)``) become extra symbols ("scalars")
   that the kernel computes once per call, so the algebra stays exact over the rationals;
2. `_exact_polynomial`: the tree evaluated to P, over the coordinates, parameters and scalars;
3. `_irreducible_factors`: P's square-free irreducible factors, each drawn on its own;
4. `_scalar_definitions`: the scalars' C definitions and values;
5. per factor f, `_ray_coefficients`: f(o + t d) collected by powers of t; `_gradient`: df/dx;
6. `c_block` (algcl.cprint): CSE and C printing; `_factor_functions`: the two C functions.

Every pass that could take long is bounded before it starts, from sizes known by then (the limits
are in algcl.limits, the refusals in docs/errors.md): expanding P by the terms its tree can give,
factoring by P's terms, degree and number of factors, substituting the ray by the terms it gives,
CSE by the operations it starts from. Each shows a progress line where the caller asked for them
(`algcl.progress.reporting`) and it runs for more than a second; Ctrl-C stops any of them.

The coefficients come in one of two forms (``compile_surface(..., coefficients=...)``): "expanded",
the paper's, above; or "tree", the alternative the paper believed slower but never built: C that
evaluates the equation's own expression tree on polynomials in t for each ray (`algcl.tree_code`), so
that products such as Barth's stay factored. "auto" picks the tree where a measured cost model says
it is clearly cheaper (`TREE_OP_WEIGHT`, `TREE_MARGIN`; docs/performance.md).

>>> from algcl.parse import parse_source
>>> surface = compile_surface(parse_source("x^2 + y^2 + z^2 - 1"))
>>> surface.degree, surface.counts["coefficients"]["after"] <= surface.counts["coefficients"]["before"]
(2, True)
"""

from __future__ import annotations

import hashlib
import json
import math
import random
from dataclasses import dataclass
from fractions import Fraction
from typing import TYPE_CHECKING

from . import cache, limits
from .classify import Facts, start
from .errors import AlgclError
from .limits import (
    MAX_CSE_OPERATIONS,
    MAX_DEGREE,
    MAX_EXPANSION_WORK,
    MAX_FACTOR_WORK,
    MAX_NUMBER_BITS,
    MAX_RAY_TERMS,
    MAX_SYMBOLS,
    MAX_TERMS,
    MAX_TREE_WORK,
    MAX_WRITTEN_DEGREE,
)
from .parse import CONSTANTS, Binary, Call, Name, Node, Num, Step, SurfaceSource, Unary, constant_value, run
from .progress import stage

# SymPy (and algcl.cprint and algcl.tree_code, which print with it) is imported by the functions
# that compile: a surface that comes from the cache (`compile_surface`) needs none of it, and
# importing SymPy is most of `import algcl`'s time (docs/performance.md).
if TYPE_CHECKING:
    import sympy
    from sympy.polys.rings import PolyElement

__all__ = ["COEFFICIENT_FORMS", "MAX_DEGREE", "MAX_NUMBER_BITS", "MAX_TERMS", "TREE_MARGIN", "TREE_OP_WEIGHT",
           "CompiledSurface", "compile_surface", "operation_count"]

VERSION = "9"  # part of the cache key: bump when the generated code changes
COEFFICIENT_FORMS = ("auto", "expanded", "tree")
# The cost model of "auto": the tree form is chosen when TREE_OP_WEIGHT x its operations are fewer
# than the expanded form's after CSE. The weight is the cost of a tree operation against an expanded
# one (the median ns/op ratio over the suite, benchmarks/coefficients.py): a tree operation is no
# dearer, and the expanded form's long blocks of temporaries cost more per operation.
# docs/performance.md has the figures.
TREE_OP_WEIGHT = 0.8
# ... and only by a margin: where the two are within it (the quartics, the cusp) their renders run
# at the same speed, and the expanded form keeps the certified suite's float figures
# (docs/performance.md).
TREE_MARGIN = 1.5


@dataclass
class CompiledSurface:
    """The generated OpenCL C for one surface, and what the compiler learned about it."""

    variables: tuple[str, ...]
    params: tuple[str, ...]
    degree: int  # of P
    part_degrees: list[int]  # of each irreducible factor of P, drawn separately
    multiplicities: list[int]  # each factor's power in P
    # C defining partK_coefficients() and partK_gradient() for each factor K, on the lane types of
    # kernels/lanes.cl: every per-ray value a realW, the parameters read as real from prm.
    code: str
    # {"coefficients"|"gradient": {"before", "after"}} for the code as emitted, and the coefficients'
    # counts in each form: "expanded" (before/after CSE), "tree" (before/after sharing equal subtrees;
    # only where the tree form applies).
    counts: dict[str, dict[str, int]]
    # P(x) exactly: (exponents of coordinates, parameters, scalars; numerator; denominator); None
    # where expanding P passes algcl's limits (a high power of a factor: part_terms hold the factors)
    terms: list[tuple[list[int], int, int]] | None
    part_terms: list[list[tuple[list[int], int, int]]]  # each factor's, likewise
    scalars: dict[str, str]  # scalar symbol (c0, c1, ...) -> its C definition
    # Each scalar: a float constant, or the terms of a divisor over (parameters, earlier scalars).
    scalar_values: list[float | list[tuple[list[int], int, int]]]
    coefficients: str = "auto"  # the form asked for: auto, expanded or tree
    coefficient_forms: list[str] | None = None  # the form each factor's coefficients take

    @property
    def dimension(self) -> int:
        return len(self.variables)

    def exact_polynomial(self, params=(), part: int | None = None) -> dict[tuple[int, ...], Fraction]:
        """P's coefficients (or those of its factor *part*) by exponents of the coordinates, as exact
        rationals, for these parameter values (floats, in declaration order): the surface exactly as
        a double-precision kernel sees it, each float taken as the dyadic rational it is.

        >>> from algcl.parse import parse_source
        >>> compile_surface(parse_source("x^2 + y^2 + z^2 - 1/4")).exact_polynomial()[(0, 0, 0)]
        Fraction(-1, 4)
        """
        if part is None and self.terms is None:
            raise AlgclError("P expanded would pass algcl's limits on terms and work; its irreducible "
                             f"factors are there: exact_polynomial(part=k), k < {len(self.part_degrees)}")
        values = [Fraction(float(v)) for v in params]
        if len(values) != len(self.params):
            raise ValueError(f"need {len(self.params)} parameter values, got {len(values)}")
        for s in self.scalar_values:
            if isinstance(s, float):
                values.append(Fraction(s))
            else:
                values.append(1 / _evaluate_terms(s, values))
        n, out = self.dimension, {}
        for exps, num, den in self.terms if part is None else self.part_terms[part]:
            key = tuple(exps[:n])
            out[key] = out.get(key, 0) + Fraction(num, den) * _evaluate_terms([(exps[n:], 1, 1)], values)
        return {k: v for k, v in out.items() if v != 0}

    @property
    def max_part_degree(self) -> int:
        """The highest degree a root finder meets on this surface."""
        return max(self.part_degrees)


class _Evaluator:
    """Evaluates an expression tree in a polynomial ring, given what each name maps to; on an explicit
    stack (any depth), each run of sums and signs added up in one pass."""

    def __init__(self, source: SurfaceSource, facts: Facts, names: dict[str, PolyElement], scalars: dict,
                 ring_, coordinate_degree):
        self.source, self.facts, self.names, self.scalars, self.ring = source, facts, names, scalars, ring_
        self.coordinate_degree = coordinate_degree  # a function: polynomial -> its degree in x

    def value(self, node: Node) -> PolyElement:
        return run(self._value(node))

    def _value(self, node: Node) -> Step[PolyElement]:
        import sympy

        R, facts = self.ring, self.facts
        if isinstance(node, Num):
            return R(sympy.Rational(node.value.numerator, node.value.denominator))
        if isinstance(node, Name):
            if node.name in self.names:
                return self.names[node.name]
            if node.name in CONSTANTS:
                return self.scalars[facts.key(node)]
            known = ", ".join(self.source.variables + tuple(self.source.params))
            raise self.source.error(f"unknown name '{node.name}' (coordinates and parameters: {known})", node)
        if isinstance(node, Call):
            return self.scalars[facts.key(node)]
        if isinstance(node, Unary) or node.op in "+-":
            return (yield self._sum(node))
        if node.op == "/":
            divisor = facts.kind(node.right)
            if divisor == "rational":
                d = facts.rational(node.right)
                if d == 0:
                    raise self.source.error("division by zero", node)
                return (yield self._value(node.left)) * R(sympy.Rational(d.denominator, d.numerator))
            if divisor == "coordinate":
                raise self.source.error(
                    "division by an expression of the coordinates is not a polynomial", node.right)
            return (yield self._value(node.left)) * self.scalars[facts.key(node)]
        if node.op == "^":
            if not facts.is_integer(node.right):
                if facts.kind(node) == "constant":
                    return self.scalars[facts.key(node)]
                raise self.source.error("the exponent must be a non-negative integer", start(node.right))
            e = int(facts.rational(node.right))
            if e < 0:
                raise self.source.error(f"the exponent {e} is negative: not a polynomial", node.right)
            if facts.big_power(node):
                return self.scalars[facts.key(node)]
            base = yield self._value(node.left)
            if self.coordinate_degree(base) * e > MAX_WRITTEN_DEGREE or e > 4 * MAX_DEGREE:
                raise self.source.error(
                    f"the power ^{e} gives a degree above algcl's limit of {MAX_WRITTEN_DEGREE} for the "
                    f"equation as written (its irreducible factors: {MAX_DEGREE})", node.right)
            result = self.ring(1)
            for _ in range(e):
                result = self.product(result, base, node)
            return result
        a = yield self._value(node.left)
        b = yield self._value(node.right)
        if self.coordinate_degree(a) + self.coordinate_degree(b) > MAX_WRITTEN_DEGREE:
            raise self.source.error(f"the product has a degree above algcl's limit of {MAX_WRITTEN_DEGREE} "
                                    f"for the equation as written (its irreducible factors: {MAX_DEGREE})",
                                    node)
        return self.product(a, b, node)

    def _sum(self, node: Node) -> Step[PolyElement]:
        """A run of sums, differences and signs, added term by term into one polynomial (the
        operands in the order they are written), refused where it passes the limit on terms."""
        total = self.ring.zero.copy()
        zero = self.ring.domain.zero
        for sign, operand in _summands(node):
            for monom, coeff in (yield self._value(operand)).items():
                c = total.get(monom, zero) + (coeff if sign > 0 else -coeff)
                if c:
                    total[monom] = c
                else:
                    del total[monom]
        if len(total) > MAX_TERMS:
            raise self.source.error(f"expanded, this has {len(total)} terms, above algcl's limit of "
                                    f"{MAX_TERMS} (ALGCL_MAX_TERMS)", node)
        return total

    def product(self, a: PolyElement, b: PolyElement, node: Node) -> PolyElement:
        """a * b, refused before the work when it could pass the limit on expanded terms."""
        if len(a) * len(b) > 50 * MAX_TERMS:
            raise self.source.error(f"expanding this product could give up to {len(a) * len(b)} terms, "
                                    f"above algcl's limit of {MAX_TERMS} (ALGCL_MAX_TERMS)", node)
        result = a * b
        if len(result) > MAX_TERMS:
            raise self.source.error(f"expanded, this has {len(result)} terms, above algcl's limit of "
                                    f"{MAX_TERMS} (ALGCL_MAX_TERMS)", node)
        return result


def _summands(node: Node) -> list[tuple[int, Node]]:
    """The operands of the run of +, - and signs at *node*, left to right, each with its sign:
    x - (y - -z) gives (1, x), (-1, y), (-1, z)."""
    out, stack = [], [(1, node)]
    while stack:
        sign, n = stack.pop()
        if isinstance(n, Unary):
            stack.append((-sign if n.op == "-" else sign, n.arg))
        elif isinstance(n, Binary) and n.op in "+-":
            stack.append((-sign if n.op == "-" else sign, n.right))
            stack.append((sign, n.left))
        else:
            out.append((sign, n))
    return out


def _evaluate_terms(terms, values: list[Fraction]) -> Fraction:
    """sum num/den * prod values^exps, exactly (values may be shorter: later exponents are 0)."""
    total = Fraction(0)
    for exps, num, den in terms:
        term = Fraction(num, den)
        for v, e in zip(values, exps):
            if e:
                term *= v**e
        total += term
    return total



def operation_count(exprs) -> int:
    """Additions and multiplications needed to evaluate the SymPy expressions *exprs* as written
    (`algcl.cprint.operation_count`; x^k costs k-1).

    >>> import sympy
    >>> x, y = sympy.symbols("x y")
    >>> operation_count([x**2 + x*y])
    3
    """
    from .cprint import operation_count as count

    return count(exprs)


def _structure_key(source: SurfaceSource, facts: Facts, coefficients: str) -> str:
    # The limits are in the key: they decide what is exact (a number to a power up to 4 x MAX_DEGREE)
    # and what is refused, so a cached surface stands for one set of them.
    limits_now = {name: value for name, value in vars(limits).items() if name.isupper()}
    text = json.dumps([VERSION, coefficients, TREE_OP_WEIGHT, TREE_MARGIN, source.variables,
                       list(source.params), facts.digest(), limits_now], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def compile_surface(source: SurfaceSource, coefficients: str = "auto") -> CompiledSurface:
    """Compile a parsed surface to OpenCL C (cached under a hash of its structure and *coefficients*).

    *coefficients* is the form of the ray coefficients: "expanded" (P(o + t d) expanded exactly and
    CSE'd, as in the paper), "tree" (the equation's own tree evaluated on polynomials in t per ray;
    only where P is irreducible and square-free up to a rational constant, other surfaces keep the
    expanded form) or "auto" (the tree where the cost model says it is clearly cheaper). Work past
    algcl's limits (algcl.limits) is refused before it starts, with an `EqError` at the place in the
    file; within ``algcl.progress.reporting()`` the stages that take over a second show a line.

    >>> from algcl.parse import parse_source
    >>> compile_surface(parse_source("x*y*z - 1")).degree
    3
    >>> compile_surface(parse_source("(x^2 + y^2 - 1)^3 - z"), coefficients="tree").coefficient_forms
    ['tree']
    """
    if coefficients not in COEFFICIENT_FORMS:
        raise AlgclError(f"unknown coefficient form '{coefficients}' (known: {', '.join(COEFFICIENT_FORMS)})")
    facts = Facts(source)
    with stage(f"{source.filename}: reading the equation's structure"):
        cache_key = _structure_key(source, facts, coefficients)
    cached = cache.load("surface", cache_key)
    if cached is not None:
        return CompiledSurface(**{**cached, "variables": tuple(cached["variables"]),
                                  "params": tuple(cached["params"])})
    surface = _compile(source, facts, coefficients)
    cache.store("surface", cache_key, surface.__dict__)
    return surface


@dataclass
class _Symbols:
    """The names of the generators: coordinates x_i (o_i, d_i on a ray), parameters p_j, scalars c_i."""

    n: int  # coordinates
    params: list[str]  # p0, p1, ...
    scalars: list[str]  # c0, c1, ...

    @property
    def origins(self) -> list[str]:
        return [f"o{i}" for i in range(self.n)]

    @property
    def directions(self) -> list[str]:
        return [f"d{i}" for i in range(self.n)]


def _compile(source: SurfaceSource, facts: Facts, coefficients: str) -> CompiledSurface:
    import sympy
    from sympy.polys.rings import ring

    from .cprint import c_block, ring_expr
    from .tree_code import TreeCode

    name = source.filename
    with stage(f"{name}: finding the constants and bounding the work"):
        scalars = facts.scalar_subtrees()
        _check_symbols(source, scalars)
        _check_expansion(source, facts, scalars)
    names = _Symbols(len(source.variables), [f"p{j}" for j in range(len(source.params))],
                     [f"c{i}" for i in range(len(scalars))])
    with stage(f"{name}: expanding the equation"):
        P, parts, degree = _exact_polynomial(source, facts, scalars, names)
    factors = _factors_of_product(_multiplicands(source.equation, facts)[0], parts, source, names.n)
    scalar_c, scalar_values, constant, reciprocals = _scalar_definitions(source, facts, scalars, names)
    prologue = "\n".join([f"    const realW {p} = prm[{j}];" for j, p in enumerate(names.params)]
                         + [f"    const realW {s} = {c};" for s, c in scalar_c.items()])
    # Each factor's coefficients over the ray ring: t, then o, d, parameters and scalars.
    R, *gens = ring(["t"] + names.origins + names.directions + names.params + names.scalars, sympy.QQ)
    counts = {part: {"before": 0, "after": 0} for part in ("coefficients", "expanded", "gradient")}
    # The tree form computes P itself, so it serves a factor only where that factor is all of P but a
    # rational constant; a factored P keeps the expanded form for every factor.
    tree_scale = _tree_scale(P, factors, names.n) if P is not None else None
    code, part_degrees, forms = [], [], []
    for k, (f, multiplicity) in enumerate(factors):
        part = f"{name}: factor {k + 1} of {len(factors)}" if len(factors) > 1 else name
        with stage(f"{part}: substituting the ray ({len(f)} terms)"):
            a = _ray_coefficients(f, R, gens, source)
        gradient = _gradient(f, names.n)
        cb = sum(_operations(c) for c in a)
        gb = sum(_operations(g) for g in gradient)
        for what, ops in (("ray coefficients", cb), ("gradient", gb)):
            if ops > MAX_CSE_OPERATIONS:
                raise source.error(f"CSE of this surface's {what} would start from {ops} arithmetic "
                                   f"operations, above algcl's limit of {MAX_CSE_OPERATIONS}",
                                   start(source.equation))
        rest = [sympy.Integer(1)] + [sympy.Symbol(s) for s in names.origins + names.directions
                                     + names.params + names.scalars]
        with stage(f"{part}: eliminating common subexpressions ({cb} operations)"):
            coeff_code, cb, ca = c_block([ring_expr(c, rest) for c in a], [f"a[{j}]" for j in range(len(a))])
        eb, ea = cb, ca
        xsyms = [sympy.Symbol(f"x{i}") for i in range(names.n)] + [sympy.Symbol(s) for s in names.params
                                                                     + names.scalars]
        with stage(f"{part}: eliminating common subexpressions in the gradient ({gb} operations)"):
            grad_code, gb, ga = c_block([ring_expr(g, xsyms) for g in gradient],
                                        [f"g[{i}]" for i in range(names.n)])
        form, how = "expanded", "P(o + t d) expanded exactly, after CSE"
        if tree_scale is not None and _tree_fits(source, facts, len(a) - 1, coefficients):
            tree = TreeCode(source, facts, len(a) - 1,
                            {x: [sympy.Symbol(o), sympy.Symbol(d)] for x, o, d in
                             zip(source.variables, names.origins, names.directions)}, constant, reciprocals)
            with stage(f"{name}: the tree form"):
                tree_code = tree.coefficients(tree_scale)
            counts["tree"] = {"before": tree.unshared, "after": tree.operations}
            cheaper = TREE_MARGIN * TREE_OP_WEIGHT * tree.operations < ca
            if coefficients == "tree" or (coefficients == "auto" and cheaper):
                form, how = "tree", ("P's own expression tree on polynomials in t (vN_k: coefficient k "
                                     "of the subexpression vN)")
                coeff_code, cb, ca = tree_code, tree.unshared, tree.operations
                tree_grad, tb, ta = _tree_gradient(source, facts, names.n, constant, reciprocals, tree_scale)
                if ta < ga:  # the tree's forward derivative, where it costs less than the expanded one
                    grad_code, gb, ga = tree_grad, tb, ta
        forms.append(form)
        for part, before, after in (("coefficients", cb, ca), ("expanded", eb, ea), ("gradient", gb, ga)):
            counts[part]["before"] += before
            counts[part]["after"] += after
        part_degrees.append(len(a) - 1)
        code.append(_factor_functions(k, len(a) - 1, multiplicity, how, prologue, names.n, coeff_code,
                                      grad_code))
    return CompiledSurface(
        variables=source.variables, params=tuple(source.params), degree=degree,
        part_degrees=part_degrees, multiplicities=[e for _, e in factors], code="\n".join(code),
        counts=counts, terms=_terms(P) if P is not None else None,
        part_terms=[_terms(f) for f, _ in factors], scalars=scalar_c,
        scalar_values=scalar_values, coefficients=coefficients, coefficient_forms=forms)


def _check_symbols(source: SurfaceSource, scalars: dict) -> None:
    """Refuse more than MAX_SYMBOLS coordinates, parameters and scalars: each is a generator of every
    ring, and a monomial costs one number per generator."""
    symbols = len(source.variables) + len(source.params) + len(scalars)
    if symbols > MAX_SYMBOLS:
        node = list(scalars.values())[MAX_SYMBOLS - len(source.variables) - len(source.params)][1]
        raise source.error(f"the equation needs {len(scalars)} symbols for its constants that are not "
                           "exact rationals (such as sqrt(2), pi, 5^(1/2), 2^100, 1/(mu + 1)): "
                           f"{symbols} with its coordinates and parameters, above algcl's limit of "
                           f"{MAX_SYMBOLS}", node)


def _check_expansion(source: SurfaceSource, facts: Facts, scalars: dict) -> None:
    """Refuse, before any work, an equation whose subtrees to expand (`_multiplicands`: the
    products and powers it is written as are factored apart, never expanded to be factored) could
    take more than MAX_EXPANSION_WORK products of two terms: a bound from the tree alone
    (`_expansion_bound`), named at the product or power that contributes most."""
    work: list[tuple[int, Node]] = []
    index = {k: i for i, k in enumerate(scalars)}
    for node, _ in _multiplicands(source.equation, facts)[1]:
        run(_expansion_bound(node, source, facts, index, work))
    total = sum(w for w, _ in work)
    if total > MAX_EXPANSION_WORK:
        biggest = max(work, key=lambda wn: wn[0])[1]
        raise source.error(f"expanding the equation could take up to {total} products of two terms, above "
                           f"algcl's limit of {MAX_EXPANSION_WORK}; the largest share is this one", biggest)


_HUGE = 10**18  # a bound past every limit: bounds are cut here so that they stay small numbers


def _monomials(degree: int, generators: int) -> int:
    """How many monomials of total degree <= *degree* there are in so many generators."""
    return math.comb(min(degree, 10**6) + generators, generators)


def _expansion_bound(node: Node, source: SurfaceSource, facts: Facts, scalar_index: dict,
                     work: list) -> Step[tuple[int, int, int]]:
    """(terms, total degree, generators as bits): bounds for the polynomial `_Evaluator` makes of
    *node*, found without multiplying anything; each product's cost, its terms times terms (the
    repeated products of a power, each), is added to *work* with its node. Trees the evaluator
    refuses get bounds of one term: its own error then names them."""
    n, params = len(source.variables), list(source.params)
    if isinstance(node, Num):
        return 1, 0, 0
    if isinstance(node, Name):
        if node.name in source.variables:
            return 1, 1, 1 << source.variables.index(node.name)
        if node.name in source.params:
            return 1, 1, 1 << (n + params.index(node.name))
        if node.name in CONSTANTS:
            return 1, 1, 1 << (n + len(params) + scalar_index[facts.key(node)])
        return 1, 0, 0
    if isinstance(node, Call):
        return 1, 1, 1 << (n + len(params) + scalar_index[facts.key(node)])
    if isinstance(node, Unary):
        return (yield _expansion_bound(node.arg, source, facts, scalar_index, work))
    left = yield _expansion_bound(node.left, source, facts, scalar_index, work)
    if node.op == "/":
        if facts.kind(node.right) in ("rational", "coordinate"):
            return left
        yield _expansion_bound(node.right, source, facts, scalar_index, work)  # in the scalars' ring
        bit = 1 << (n + len(params) + scalar_index[facts.key(node)])
        return left[0], left[1] + 1, left[2] | bit
    if node.op == "^":
        if facts.key(node) in scalar_index:
            return 1, 1, 1 << (n + len(params) + scalar_index[facts.key(node)])
        if not facts.is_integer(node.right) or not 0 <= facts.rational(node.right) <= 4 * MAX_DEGREE:
            return 1, 0, 0
        e = int(facts.rational(node.right))
        terms, degree, bits = left
        power, cost = 1, 0
        for k in range(1, e + 1):
            cost += power * terms
            power = min(power * terms, _monomials(degree * k, bits.bit_count()), _HUGE)
        work.append((cost, node))
        return power, degree * e, bits
    right = yield _expansion_bound(node.right, source, facts, scalar_index, work)
    bits = left[2] | right[2]
    if node.op in "+-":
        degree = max(left[1], right[1])
        return min(left[0] + right[0], _monomials(degree, bits.bit_count()), _HUGE), degree, bits
    work.append((left[0] * right[0], node))
    degree = left[1] + right[1]
    return min(left[0] * right[0], _monomials(degree, bits.bit_count()), _HUGE), degree, bits


def _multiplicands(equation: Node, facts: Facts) -> tuple[int, list[tuple[Node, int]]]:
    """The equation as a sign times a product of subtrees to powers, from its written structure
    alone: the operands of its products, the bases of its whole powers (their exponents multiplied
    in), signs, and a right side of 0 set aside. -(x^2 + y^2 - 1)^3 (x - z) = 0 gives -1 and
    (x^2 + y^2 - 1, 3), (x - z, 1)."""
    sign, out, stack = 1, [], [(equation, 1)]
    while stack:
        node, e = stack.pop()
        if isinstance(node, Unary):
            sign *= -1 if node.op == "-" and e % 2 else 1
            stack.append((node.arg, e))
        elif isinstance(node, Binary) and node.op == "-" and facts.kind(node.right) == "rational" \
                and facts.rational(node.right) == 0:
            stack.append((node.left, e))
        elif isinstance(node, Binary) and node.op == "*":
            stack += [(node.right, e), (node.left, e)]
        elif isinstance(node, Binary) and node.op == "^" and facts.is_integer(node.right) \
                and 1 <= facts.rational(node.right) <= 4 * MAX_DEGREE and not facts.big_power(node):
            stack.append((node.left, e * int(facts.rational(node.right))))
        else:
            out.append((node, e))
    return sign, out


def _exact_polynomial(source: SurfaceSource, facts: Facts, scalars: dict,
                      names: _Symbols) -> tuple[PolyElement | None, list[tuple[Node, int, PolyElement]], int]:
    """P: the equation evaluated exactly, over the coordinates, parameters and scalars, where its
    expansion is within MAX_EXPANSION_WORK and MAX_TERMS (else None: a high power of a factor is
    drawn from the factor alone); the product it is written as (`_multiplicands`), each subtree
    evaluated; and P's degree. Refused where P is constant."""
    import sympy
    from sympy.polys.rings import ring

    n, params = names.n, list(source.params)
    Rx, *xgens = ring(list(source.variables) + names.params + names.scalars, sympy.QQ)
    xs, xps, xcs = xgens[:n], xgens[n:n + len(params)], xgens[n + len(params):]
    plain = _Evaluator(source, facts, dict(zip(source.variables, xs)) | dict(zip(params, xps)),
                       dict(zip(scalars, xcs)), Rx, lambda p: _coordinate_degree(p, n))
    sign, written = _multiplicands(source.equation, facts)
    parts = [(node, e, plain.value(node)) for node, e in written]
    degree = sum(e * _coordinate_degree(f, n) for _, e, f in parts)
    if any(f == 0 for _, _, f in parts):
        raise source.error("the equation is 0 = 0 everywhere: it defines no surface", start(source.equation))
    if degree < 1:
        raise source.error("the equation does not depend on the coordinates: it defines no surface",
                           start(source.equation))
    if degree > MAX_WRITTEN_DEGREE:
        raise source.error(f"the equation has a degree above algcl's limit of {MAX_WRITTEN_DEGREE} as "
                           f"written (its irreducible factors: {MAX_DEGREE})", start(source.equation))
    P, work = Rx(sign), 0
    for _, e, f in parts:
        for _ in range(e):
            work += len(P) * len(f)
            if work > MAX_EXPANSION_WORK or len(P) * len(f) > 50 * MAX_TERMS:
                return None, parts, degree
            P = P * f
            if len(P) > MAX_TERMS:
                return None, parts, degree
    return P, parts, degree


def _factors_of_product(sign: int, parts: list[tuple[Node, int, PolyElement]], source: SurfaceSource,
                        n: int) -> list[tuple[PolyElement, int]]:
    """The irreducible factors, with their powers, of P = sign x the product of *parts* (subtrees
    to powers: `_multiplicands`), as `_irreducible_factors` gives them: each subtree factored on
    its own (its power multiplies the factors'), so that a power is never expanded to be factored.
    Every factor must be within MAX_DEGREE: refused at the subtree holding one that is not."""
    if len(parts) == 1 and parts[0][1] == 1:
        found = _irreducible_factors(sign * parts[0][2], source, n)
        where = [parts[0][0]] * len(found)
    else:
        merged: dict[tuple, list] = {}
        for node, e, f in parts:
            if _coordinate_degree(f, n) < 1:
                continue
            for g, m in _irreducible_factors(f, source, n):
                g = g if g.LC > 0 else -g
                entry = merged.setdefault(tuple(sorted(g.terms())), [g, 0, node])
                entry[1] += m * e
        for _, e, f in parts:  # each part is c prod g^m with g's leading coefficient positive
            sign *= -1 if f.LC < 0 and e % 2 else 1
        found = sorted(((sign * g, m) for g, m, _ in merged.values()),
                       key=lambda fe: (_coordinate_degree(fe[0], n), str(fe[0])))
        nodes = {tuple(sorted((sign * g).terms())): node for g, _, node in merged.values()}
        where = [nodes[tuple(sorted(f.terms()))] for f, _ in found]
    for (f, _), node in zip(found, where):
        degree = _coordinate_degree(f, n)
        if degree > MAX_DEGREE:
            raise source.error(f"an irreducible factor of the equation has a degree above algcl's limit of "
                               f"{MAX_DEGREE}: {degree} (the solvers' limit)", start(node))
    return found


def _irreducible_factors(P: PolyElement, source: SurfaceSource, n: int) -> list[tuple[PolyElement, int]]:
    """P's irreducible factors over the rationals that depend on the coordinates, each once with its
    power in P, by degree: (x^2+y^2+z^2-1)^2 is drawn as the sphere it is, and each factor is
    intersected on its own, at its own lower degree. The constant factor's sign goes to every
    factor, so "front" (where the factor is positive) is where P is positive for a surface of one
    factor.

    P is irreducible where a line's image of it is (`_factor_count`): then no factoring is done.
    Otherwise SymPy factors it, once its cost bound, terms x degree x factors, is within
    MAX_FACTOR_WORK."""
    with stage(f"{source.filename}: looking for factors of P ({len(P)} terms)"):
        count, square_free = _factor_count(P, n)
    if count == 1 and square_free:
        content, found_factors = _as_irreducible(P)
    else:
        degree = max(sum(m) for m in P.monoms())
        work = len(P) * degree * count
        if work > MAX_FACTOR_WORK:
            raise source.error(
                f"factoring the equation's {len(P)} terms of degree {degree} into its {count} or fewer "
                f"factors could take too long: terms x degree x factors = {work}, above algcl's limit "
                f"of {MAX_FACTOR_WORK}", start(source.equation))
        with stage(f"{source.filename}: factoring P ({len(P)} terms of degree {degree}, up to {count} "
                   "factors)"):
            content, found_factors = P.factor_list()
    sign = 1 if content > 0 else -1
    factors = [(sign * f, e) for f, e in found_factors if _coordinate_degree(f, n) >= 1]
    factors.sort(key=lambda fe: (_coordinate_degree(fe[0], n), str(fe[0])))
    for f, _ in factors:  # primitive, integer coefficients: the kernel's, which must fit a double
        bits = max(abs(int(c)) for c in f.coeffs()).bit_length()
        if bits > 1000:  # (with room for the powers of o and d they multiply)
            # The decimal exponent from the bit length: str() of an integer past 4300 digits raises.
            raise source.error(
                f"the equation's coefficients span more than doubles can hold (a factor's integer "
                f"coefficients reach about 10^{math.floor((bits - 1) * math.log10(2))}): rescale it",
                start(source.equation))
    return factors


def _factor_count(P: PolyElement, n: int) -> tuple[int, bool]:
    """An upper bound on the number of P's irreducible factors (with their powers), and whether P is
    known to be square-free. Parameters and scalars are set to small integers and the coordinates
    run along a line with small integer offsets and slopes: a factorisation of P (primitive in the
    coordinates) gives one of this univariate image of the same degree, so the image's factors
    bound P's, and an irreducible square-free image of full degree proves P irreducible and
    square-free. Seeded: the same P always gets the same lines."""
    import sympy
    from sympy.polys.factortools import dup_factor_list

    degree = _coordinate_degree(P, n)
    if not _primitive_in_coordinates(P, n):  # a factor in the parameters alone: no bound from a line
        return max(sum(m) for m in P.monoms()), False
    rng = random.Random(len(P))
    best: tuple[int, bool] | None = None
    for _ in range(3):
        image = _line_image(P, n, degree, rng)
        if image is None:  # the line met P's leading form at a zero: its degree dropped
            continue
        _, found = dup_factor_list([sympy.ZZ(c) for c in image], sympy.ZZ)
        count, square_free = sum(e for _, e in found), all(e == 1 for _, e in found)
        if best is None or (count, not square_free) < (best[0], not best[1]):
            best = (count, square_free)
        if best == (1, True):
            break
    return best if best is not None else (max(sum(m) for m in P.monoms()), False)


def _primitive_in_coordinates(P: PolyElement, n: int) -> bool:
    """Whether P's coefficients as a polynomial in the coordinates (polynomials in the parameters
    and scalars) have no common factor but a constant."""
    if P.ring.ngens == n:
        return True
    R = P.ring
    by_monomial: dict[tuple, PolyElement] = {}
    for monom, coeff in P.terms():
        rest = by_monomial.setdefault(monom[:n], R.zero.copy())
        rest[(0,) * n + monom[n:]] = coeff
    common = None
    for c in sorted(by_monomial.values(), key=len):
        common = c if common is None else common.gcd(c)
        if all(not any(m) for m in common.monoms()):
            return True
    return False


def _line_image(P: PolyElement, n: int, degree: int, rng: random.Random) -> list | None:
    """P on a random line, parameters and scalars at random small integers, as a univariate
    polynomial with integer coefficients (highest first, for sympy's dense functions), found from
    its values at degree + 1 points; None where its degree is below P's degree in the coordinates."""
    ngens = P.ring.ngens
    offsets = [rng.randint(-9, 9) for _ in range(ngens)]
    slopes = [rng.choice((-1, 1)) * rng.randint(1, 9) for _ in range(n)]
    scale = math.lcm(*(int(c.denominator) for c in P.coeffs()))
    terms = [(monom, int(c.numerator) * (scale // int(c.denominator))) for monom, c in P.terms()]
    values = []
    for u in range(degree + 1):
        point = [offsets[i] + slopes[i] * u for i in range(n)] + offsets[n:]
        powers: dict[tuple[int, int], int] = {}
        total = 0
        for monom, c in terms:
            for i, e in enumerate(monom):
                if e:
                    p = powers.get((i, e))
                    if p is None:
                        p = powers[(i, e)] = point[i] ** e
                    c *= p
            total += c
        values.append(total)
    coeffs = _interpolate(values)
    if coeffs[-1] == 0:
        return None
    common = math.lcm(*(c.denominator for c in coeffs))
    return [int(c * common) for c in reversed(coeffs)]


def _interpolate(values: list[int]) -> list[Fraction]:
    """The coefficients (lowest first) of the polynomial of degree < len(values) through
    (0, values[0]), (1, values[1]), ...: Newton's divided differences, exactly."""
    m = len(values)
    diffs = [Fraction(v) for v in values]
    for j in range(1, m):
        for i in range(m - 1, j - 1, -1):
            diffs[i] = (diffs[i] - diffs[i - 1]) / j
    coeffs = [Fraction(0)] * m
    for i in range(m - 1, -1, -1):  # Horner on the Newton basis u (u - 1) ... (u - i + 1)
        shifted = [Fraction(0)] * m
        for k in range(m - 1):
            shifted[k + 1] += coeffs[k]
            shifted[k] -= i * coeffs[k]
        coeffs = shifted
        coeffs[0] += diffs[i]
    return coeffs


def _as_irreducible(P: PolyElement) -> tuple:
    """P.factor_list() for an irreducible P, without the factoring: the factor is P over the
    rationals made primitive with integer coefficients and a positive leading coefficient."""
    scale = math.lcm(*(int(c.denominator) for c in P.coeffs()))
    common = math.gcd(*(int(c.numerator) * (scale // int(c.denominator)) for c in P.coeffs()))
    f = P * P.ring.domain(scale, common)
    if f.LC < 0:
        f = -f
    return P.LC / f.LC, [(f, 1)]


def _scalar_definitions(source: SurfaceSource, facts: Facts, scalars: dict, names: _Symbols):
    """Each scalar's C definition (constants by value, reciprocals from the divisor's polynomial in
    the parameters) and value; a function giving the exact value of a subtree without coordinates
    (as SymPy, over p_j and c_i); and the reciprocals' symbols by the structure key of x / divisor."""
    import sympy
    from sympy.polys.rings import ring

    from .cprint import CPrinter, ring_expr

    Rs, *sgens = ring(names.params + names.scalars, sympy.QQ)
    params = list(source.params)
    sp = _Evaluator(source, facts, dict(zip(params, sgens[:len(params)])),
                    dict(zip(scalars, sgens[len(params):])), Rs, lambda p: 0)
    printer = CPrinter()
    scalar_c: dict[str, str] = {}
    scalar_values: list = []
    ssyms = [sympy.Symbol(s) for s in names.params + names.scalars]
    reciprocals = {k: sympy.Symbol(sym) for k, sym, (what, _) in zip(scalars, names.scalars, scalars.values())
                   if what == "reciprocal"}
    for sym, (what, node) in zip(names.scalars, scalars.values()):
        if what == "value":
            v = constant_value(node, source)
            if not math.isfinite(v):
                raise source.error("this constant is not finite", node)
            scalar_c[sym] = repr(v)
            scalar_values.append(v)
        else:
            divisor = sp.value(node.right)
            if divisor == 0:
                raise source.error("division by zero", node.right)
            scalar_c[sym] = f"1.0 / ({printer.doprint(ring_expr(divisor, ssyms))})"
            scalar_values.append(_terms(divisor))
    return scalar_c, scalar_values, lambda node: ring_expr(sp.value(node), ssyms), reciprocals


def _ray_coefficients(f: PolyElement, R, gens: list[PolyElement], source: SurfaceSource) -> list[PolyElement]:
    """The coefficients a_0 .. a_deg of f(o + t d) = sum a_j t^j, over o, d, parameters and scalars
    (the ring R's generators after t); refused before the work where substituting would blow up."""
    n = len(source.variables)
    # Each x^e of a monomial becomes (o + t d)^e: e + 1 terms. Refuse before a blow-up.
    work = sum(math.prod(e + 1 for e in m[:n]) for m in f.monoms())
    if work > MAX_RAY_TERMS:
        raise source.error(f"substituting the ray would give about {work} terms, above algcl's limit "
                           f"of {MAX_RAY_TERMS} (100 x ALGCL_MAX_TERMS)", start(source.equation))
    t, os_, ds = gens[0], gens[1:1 + n], gens[1 + n:1 + 2 * n]
    fstar = _substitute(f, [o + t * d for o, d in zip(os_, ds)] + gens[1 + 2 * n:], R)
    by_power = [R.zero.copy() for _ in range(fstar.degree(t) + 1)]
    for monom, coeff in fstar.terms():
        by_power[monom[0]][(0,) + monom[1:]] = coeff
    return by_power


def _gradient(f: PolyElement, n: int) -> list[PolyElement]:
    """df/dx_i for each coordinate, over the coordinates, parameters and scalars."""
    return [f.diff(x) for x in f.ring.gens[:n]]


def _operations(p: PolyElement) -> int:
    """`operation_count` of p as `ring_expr` writes it, from its terms alone: the additions between
    terms, and per term its factors' products (a coefficient other than +-1 is one) and powers."""
    ops = max(len(p) - 1, 0)
    for monom, coeff in p.terms():
        factors = sum(1 for e in monom if e) + (abs(coeff) != 1)
        ops += max(factors - 1, 0) + sum(e - 1 for e in monom if e > 1)
    return ops


def _tree_fits(source: SurfaceSource, facts: Facts, degree: int, coefficients: str) -> bool:
    """Whether the tree form's work, bounded from the tree (products of coefficient lists, each at
    most degree + 1 long), is within MAX_TREE_WORK; refused past it where the tree form was asked
    for, skipped where "auto" would only have weighed it."""
    work = _tree_work(source.equation, facts, degree)
    if work <= MAX_TREE_WORK:
        return True
    if coefficients == "tree":
        raise source.error(f"the tree form of this equation could take {work} products of coefficients, "
                           f"above algcl's limit of {MAX_TREE_WORK}; the expanded form has no such limit",
                           start(source.equation))
    return False


def _tree_work(root: Node, facts: Facts, degree: int) -> int:
    """A bound on the products of coefficients `TreeCode` makes: per product of subtrees over the
    coordinates, (their degrees in t, at most *degree*, + 1) multiplied; per power, its squarings."""
    work, stack, degrees = 0, [(root, False)], {}
    while stack:  # after its children, each node's degree in t
        node, seen = stack.pop()
        if facts.kind(node) != "coordinate":
            degrees[id(node)] = 0
            continue
        if isinstance(node, Unary):
            children = [node.arg]
        else:
            children = [node.left, node.right] if isinstance(node, Binary) else []
        if not seen and children:
            stack.append((node, True))
            stack.extend((c, False) for c in children)
            continue
        if isinstance(node, Name):
            degrees[id(node)] = 1
        elif isinstance(node, Unary):
            degrees[id(node)] = degrees[id(node.arg)]
        elif node.op in "+-":
            degrees[id(node)] = max(degrees[id(node.left)], degrees[id(node.right)])
        elif node.op == "/":
            degrees[id(node)] = degrees[id(node.left)]
        elif node.op == "^":
            e = int(facts.rational(node.right))
            d = min(degrees[id(node.left)] * e, degree)
            work += 2 * e.bit_length() * (d + 1) ** 2
            degrees[id(node)] = d
        else:
            a, b = min(degrees[id(node.left)], degree), min(degrees[id(node.right)], degree)
            work += (a + 1) * (b + 1)
            degrees[id(node)] = min(a + b, degree)
    return work


def _tree_gradient(source: SurfaceSource, facts: Facts, n: int, constant, reciprocals,
                   scale) -> tuple[str, int, int]:
    """C for g = scale x grad P at x from P's own tree: the tree form (`TreeCode`) at degree 1 along
    each axis, P(x + t e_i) = P(x) + t dP/dx_i + ..., whose values at t^0 are the same in every pass and
    named once. Returns the code and its operation counts before and after sharing."""
    import sympy

    from .tree_code import TreeCode

    tree = TreeCode(source, facts, 1, {}, constant, reciprocals)
    slopes = []
    for i in range(n):
        tree.coordinates = {x: [sympy.Symbol(f"x{j}"), sympy.Integer(int(i == j))]
                            for j, x in enumerate(source.variables)}
        value = tree.value(source.equation) + [sympy.Integer(0)] * 2
        slopes.append(scale * value[1])
    count = operation_count(slopes)
    lines = [f"    g[{i}] = {tree.printer.doprint(s)};" for i, s in enumerate(slopes)]
    return "\n".join(tree.lines + lines), tree.unshared + count, tree.operations + count


def _factor_functions(k: int, deg: int, multiplicity: int, how: str, prologue: str, n: int, coeff_code: str,
                      grad_code: str) -> str:
    """The C functions part{k}_coefficients and part{k}_gradient of factor k."""
    power = f" (it appears to the power {multiplicity} in P)" if multiplicity > 1 else ""
    unpack_o = "\n".join(f"    const realW o{i} = o[{i}], d{i} = d[{i}];" for i in range(n))
    unpack_x = "\n".join(f"    const realW x{i} = x[{i}];" for i in range(n))
    return f"""\
/* Factor {k} of P, degree {deg}{power}: the coefficients a[j] of f(o + t d) = sum a[j] t^j,
 * from {how} ... */
void part{k}_coefficients(const realW *o, const realW *d, __global const real *prm, realW *a)
{{
{prologue}
{unpack_o}
{coeff_code}
}}

/* ... and its gradient g = df/dx at x. */
void part{k}_gradient(const realW *x, __global const real *prm, realW *g)
{{
{prologue}
{unpack_x}
{grad_code}
}}
"""


def _substitute(f: PolyElement, images: list[PolyElement], R) -> PolyElement:
    """f with its i-th generator replaced by images[i] (powers of each image computed once)."""
    powers: list[dict[int, PolyElement]] = [{} for _ in images]
    total, zero = R.zero.copy(), R.domain.zero
    for monom, coeff in f.terms():
        term = R(coeff)
        for j, e in enumerate(monom):
            if e:
                if e not in powers[j]:
                    powers[j][e] = images[j] ** e
                term *= powers[j][e]
        for m, c in term.items():  # added in place: the sum grows to the substituted f's size
            c += total.get(m, zero)
            if c:
                total[m] = c
            else:
                del total[m]
    return total


def _terms(p: PolyElement) -> list[tuple[list[int], int, int]]:
    return [(list(m), int(c.numerator), int(c.denominator)) for m, c in p.terms()]


def _tree_scale(P: PolyElement, factors: list, n: int) -> sympy.Rational | None:
    """r such that r P is the only factor the kernel solves, if P is one irreducible square-free
    factor times a rational constant; else None (the tree form does not apply)."""
    import sympy

    if len(factors) != 1 or factors[0][1] != 1:
        return None
    content, remainder = divmod(P, factors[0][0])
    if remainder or any(any(m) for m in content.monoms()):  # a constant in the parameters or scalars
        return None
    c = content.LC
    return sympy.Rational(c.denominator, c.numerator)


def _coordinate_degree(p: PolyElement, n: int) -> int:
    return max((sum(m[:n]) for m in p.monoms()), default=0) if p else 0
