"""Hostile and broken input: the only outcomes are a scene or algcl's own error (AlgclError, or
EqError at a place in the file), within a time bound, with nothing evaluated, no file touched, and on
the command line no traceback and no partial output.

The fuzz tests run with small work limits (`small_limits`), so that a compile of any input they
make takes well under a second and refusals are met often; the tests marked slow check the real
limits at their size."""

import builtins
import contextlib
import importlib
import io
import json
import os
import re
import signal
import subprocess
import sys
import time
from datetime import timedelta
from pathlib import Path
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import algcl
import algcl.compiler as compiler
from algcl import cprint, program
from algcl.cli import main
from algcl.compiler import compile_surface
from algcl.errors import AlgclError, EqError
from algcl.parse import VIEW_KEYS, parse_source
from algcl.progress import reporting
from algcl.scene import Scene

parse_module = importlib.import_module("algcl.parse")  # algcl.parse, the attribute, is a function

# CI runs a fixed budget; ALGCL_FUZZ_EXAMPLES=200000 for a longer run before a release.
EXAMPLES = int(os.environ.get("ALGCL_FUZZ_EXAMPLES", "1500"))
TOKENS = ["x", "y", "z", "w", "mu", "sqrt", "sin", "pi", "e", "in", "vars", "param", "view", "light",
          "dir", "eye", "clip", "projection", "parallel", "0", "1", "2.5", "3/4", "1e308", "1e-400",
          "99999999999999999999", "+", "-", "*", "/", "^", "**", "(", ")", "=", ",", "[", "]", "\n",
          "#", " ", "\t", ".", "@", "é", "\x00", "x^2", "(x+y+z)^30", "^-1", "^0.5"]
# Shipped surfaces that compile in well under a second, so that their mutations do too.
CHEAP = ("butterfly", "cayley", "chmutov-octic", "clebsch", "cusp", "kummer", "kummer-4d", "kummer-family",
         "sphere", "steiner", "swallowtail", "torus")
REAL_FILES = [p.read_text() for p in algcl.shipped_surfaces() if p.stem in CHEAP]
FUZZ = settings(deadline=timedelta(seconds=20), suppress_health_check=[HealthCheck.too_slow,
                                                                       HealthCheck.data_too_large])
SMALL_LIMITS = {"MAX_EXPANSION_WORK": 200_000, "MAX_FACTOR_WORK": 20_000, "MAX_RAY_TERMS": 20_000,
                "MAX_CSE_OPERATIONS": 3_000, "MAX_TREE_WORK": 20_000}


@contextlib.contextmanager
def small_limits():
    """The compiler's work limits cut down for fuzzing (the fuzz checks the kinds of outcome, not
    where the limits lie)."""
    with contextlib.ExitStack() as stack:
        for name, value in SMALL_LIMITS.items():
            stack.enter_context(mock.patch.object(compiler, name, value))
        yield


@contextlib.contextmanager
def no_evaluation_and_no_files():
    """Nothing in parsing or compiling may parse text with SymPy (sympify of a string goes through
    parse_expr, which evaluates it) or touch the file system. (SymPy's rings run exec on code they
    generate themselves, so exec and eval cannot be forbidden wholesale; the source scan below
    shows algcl calls neither.)"""
    def forbidden(*args, **kwargs):
        raise AssertionError(f"forbidden call with {args[:1]!r}")

    import sympy.parsing.sympy_parser

    with mock.patch.dict(os.environ, {"ALGCL_NO_CACHE": "1"}), \
            mock.patch.object(builtins, "open", forbidden), \
            mock.patch.object(sympy.parsing.sympy_parser, "parse_expr", forbidden):
        yield


def outcome(text: str, scene: bool = False) -> str:
    """What algcl makes of *text*: "parse error", "compile error" (each an EqError with a place),
    "scene error" (another AlgclError, from the view settings) or "scene". Any other exception
    fails the test."""
    with no_evaluation_and_no_files(), small_limits():
        try:
            src = parse_source(text, "fuzz.eq")
        except EqError as err:
            assert err.filename == "fuzz.eq" and err.line >= 1 and err.col >= 1
            return "parse error"
        try:
            if scene:
                Scene(src)
            else:
                compile_surface(src)
        except EqError as err:
            assert err.line >= 1 and err.col >= 1
            return "compile error"
        except AlgclError:
            return "scene error"
        return "scene"


@settings(FUZZ, max_examples=EXAMPLES)
@given(st.lists(st.sampled_from(TOKENS), max_size=40))
def test_random_token_streams(tokens):
    outcome(" ".join(tokens))


@pytest.mark.slow
@settings(FUZZ, max_examples=max(EXAMPLES // 25, 20))
@given(st.sampled_from(REAL_FILES), st.lists(st.tuples(st.integers(0, 10**6), st.sampled_from(TOKENS + [""])),
                                                min_size=1, max_size=6))
def test_mutated_real_files(text, edits):
    for position, token in edits:
        i = position % (len(text) + 1)
        text = text[:i] + token + text[i + 1:]
    outcome(text)


# --- structure: trees, depth, width, symbols, numbers, view settings ----------------------------
NUMBERS = ["0", "1", "2", "0.5", "3/4", "1e308", "1e-320", "1e-400", "1e400", "4.9e-324",
           "1.7976931348623157e308", "99999999999999999999", "1" + "0" * 99, "1" * 101,
           "123456789012345678901234567890.5"]
LEAVES = st.sampled_from(["x", "y", "z", "w", "mu", "nu", "pi", "e", "q"] + NUMBERS)
EXPONENTS = st.sampled_from(["0", "1", "2", "3", "5", "24", "25", "97", "-1", "0.5", "(1/2)", "1e308", "x",
                             "mu", "99999999999999999999"])
FUNCTIONS = st.sampled_from(["sqrt", "cbrt", "sin", "exp", "log"])


def _trees(children):
    return st.one_of(
        st.tuples(children, st.sampled_from(["+", "-", "*", "/", " ", "**"]), children).map(
            lambda t: f"({t[0]} {t[1]} {t[2]})"),
        children.map(lambda c: f"-{c}"),
        st.tuples(children, EXPONENTS).map(lambda t: f"({t[0]})^{t[1]}"),
        st.tuples(FUNCTIONS, children).map(lambda t: f"{t[0]}({t[1]})"),
    )


EXPRESSIONS = st.recursive(LEAVES, _trees, max_leaves=25)


@settings(FUZZ, max_examples=max(EXAMPLES // 5, 40))
@given(EXPRESSIONS, EXPRESSIONS, st.booleans())
def test_expression_trees(left, right, declare):
    head = "vars x y z w\nparam mu = 1.5 in [0, 2]\nparam nu = -1e-300\n" if declare else ""
    outcome(f"{head}{left} = {right}")


def deep(shape: str, depth: int) -> str:
    """An equation with a tree *depth* levels deep, of one of the shapes a machine may write."""
    return {
        "parens": "(" * depth + "x" + ")" * depth + "^2 + y^2 + z^2 - 1",
        "right sum": "x + (" * depth + "y" + ")" * depth + " + z^2",
        "left sum": " + ".join(["x"] * depth) + " + y^2 - z",
        "alternating": "x - (y - (" * (depth // 2) + "z" + "))" * (depth // 2) + " + x y",
        "signs": "-(" * depth + "x" + ")" * depth + " + y^2 + z^3",
        "bare signs": "- + " * (depth // 2) + "x + y^2 + z^2",
        "power chain": "x" + "^1" * depth + " + y^2 + z^2 - 1",
        "power tower": "x" + "^2" * depth,
        "products": "x * (" * depth + "1" + ")" * depth + " + y z",
        "divisions": "x / (" + "2 / (" * depth + "3" + ")" * (depth + 1) + " + y z",
        "constant": "x y z - " + "sqrt(" * depth + "2" + ")" * depth,
        "constant sum": "x y + z + " + "(1 + " * depth + "1" + ")" * depth,
        "view": "view clip = " + "(" * depth + "2" + ")" * depth + "\nx^2 + y^2 + z^2 - 1",
        "param": "param mu = " + "-(" * depth + "1" + ")" * depth + "\nx^2 + y^2 + z^2 - mu",
    }[shape]


DEEP_SHAPES = ["parens", "right sum", "left sum", "alternating", "signs", "bare signs", "power chain",
               "power tower", "products", "divisions", "constant", "constant sum", "view", "param"]


REFUSALS = {"power tower": "constants that are not exact rationals",  # 2^2^2^...: constants
            "products": "degree above algcl's limit"}  # x^depth
TOKENS_A_LEVEL = {"parens": 2, "right sum": 4, "left sum": 2, "alternating": 4, "signs": 3, "bare signs": 1,
                  "power chain": 2, "power tower": 2, "products": 4, "divisions": 4, "constant": 3,
                  "constant sum": 4, "view": 2, "param": 3}


def deep_outcome(shape: str, depth: int) -> str:
    with no_evaluation_and_no_files():
        try:
            Scene(parse_source(deep(shape, depth), "deep.eq"))
        except EqError as err:
            assert err.line >= 1 and err.col >= 1
            return err.message
    return "scene"


@pytest.mark.parametrize("shape", DEEP_SHAPES)
def test_deep_trees(shape):
    """5000 levels of each shape: a surface or a refusal at a place, never a RecursionError."""
    result = deep_outcome(shape, 5000)
    assert (REFUSALS[shape] in result) if shape in REFUSALS else result == "scene", result


@pytest.mark.slow
@pytest.mark.parametrize("shape", DEEP_SHAPES)
def test_deep_trees_as_deep_as_the_token_limit_allows(shape):
    """200,000 tokens of each shape (100,000 levels of parentheses): the same outcomes."""
    result = deep_outcome(shape, 200_000 // TOKENS_A_LEVEL[shape])
    assert (REFUSALS[shape] in result) if shape in REFUSALS else result == "scene", result


@settings(FUZZ, max_examples=max(EXAMPLES // 100, 8), deadline=timedelta(seconds=60))
@given(st.sampled_from(DEEP_SHAPES), st.integers(500, 6000))
def test_deep_trees_of_any_depth(shape, depth):
    outcome(deep(shape, depth))


@settings(FUZZ, max_examples=max(EXAMPLES // 50, 20))
@given(st.integers(2, 40), st.integers(0, 40), st.lists(st.integers(0, 80), min_size=1, max_size=30),
       st.sampled_from(["sqrt", "pi", ""]))
def test_many_coordinates_and_parameters(n, k, used, constant):
    coordinates = [f"x{i}" for i in range(n)]
    params = [f"p{j}" for j in range(k)]
    names = coordinates + params
    terms = [f"{names[u % len(names)]}^2" for u in used] + [coordinates[0]]
    if constant == "sqrt":
        terms += [f"sqrt({i + 2}) {coordinates[i % n]}" for i in range(len(used))]
    elif constant:
        terms.append(f"pi {coordinates[1]}")
    lines = [f"vars {' '.join(coordinates)}"] + [f"param {p} = {j / 7}" for j, p in enumerate(params)]
    outcome("\n".join(lines + [" + ".join(terms) + " - 1"]))


# Mostly usable values, so that most files reach the scene's own checks; extreme and broken ones often.
VALUES = st.sampled_from(
    ["0", "1", "-1", "2", "0.5", "3", "10", "-2.5", "mu", "2 mu", "sqrt(2)", "1/3"] * 12
    + ["1e308", "-1e308", "1e-320", "-1e-320", "4.9e-324", "99999999999999999999", "1e300", "-0", "1e-300",
       "180", "179.999", "10000", "32768"] * 3
    + ["1/0", "x", "log(0)", "1e400", "(-1)^(1/2)", "nu"])
WORDS = {"projection": ["perspective", "parallel"], "solver": ["auto", "closed", "descartes", "bernstein",
                                                               "sturm", "yuksel", "descartes-fixed"],
         "precision": ["float", "double", "mixed"], "shadows": ["on", "off"], "clip_surface": ["on", "off"],
         "clip_shape": ["sphere", "box", "none"], "mode": ["shaded", "depth", "normals", "mask"]}


def view_lines(draw) -> list[str]:
    """View, light, cut and curve lines: mostly the right number of values, mostly usable ones."""
    lines = []
    for key in draw(st.lists(st.sampled_from(sorted(VIEW_KEYS)), max_size=6)):
        count = VIEW_KEYS[key]
        if count == 0:
            word = draw(st.one_of(st.sampled_from(WORDS.get(key, ["on"])), st.sampled_from(["nope", "x"])))
            lines.append(f"view {key} = {word}")
        else:
            want = -count * 3 if count < 0 else count
            size = draw(st.sampled_from([want] * 8 + [want - 1, want + 1]))
            lines.append(f"view {key} = {', '.join(draw(st.lists(VALUES, min_size=size, max_size=size)))}")
    for kind in draw(st.lists(st.sampled_from(["light dir", "light point", "cut plane", "curve plane"]),
                              max_size=3)):
        want = 3 if kind.startswith("light") else 4
        size = draw(st.sampled_from([want] * 4 + [want - 1]))
        values = draw(st.lists(VALUES, min_size=size, max_size=size))
        colour = f" colour {', '.join(draw(st.lists(VALUES, min_size=3, max_size=3)))}" \
            if kind.startswith("light") and draw(st.booleans()) else ""
        lines.append(f"{kind} = {', '.join(values)}{colour}")
    return lines


@settings(FUZZ, max_examples=max(EXAMPLES // 10, 40))
@given(st.data())
def test_every_view_setting_with_hostile_values(data):
    lines = ["param mu = 1.25 in [0, 2]"] + view_lines(data.draw)
    outcome("\n".join(lines + ["x^2 + y^2 + z^2 - mu"]), scene=True)


@pytest.mark.slow
@settings(FUZZ, max_examples=max(EXAMPLES // 75, 10), deadline=timedelta(seconds=300))
@given(st.data())
def test_hostile_view_settings_render_or_refuse(data):
    """The scenes the view fuzz accepts render (a few pixels, each program built once) or refuse."""
    lines = ["param mu = 1.25 in [0, 2]"] + view_lines(data.draw)
    try:
        scene = Scene(parse_source("\n".join(lines + ["x^2 + y^2 + z^2 - mu"]), "view.eq"))
        image = scene.render(4, 3)
    except AlgclError:
        return
    assert image.rgba.shape == (3, 4, 4) and not np.isnan(image.rgba).any()


@settings(FUZZ, max_examples=max(EXAMPLES // 500, 3), deadline=timedelta(seconds=60))
@given(st.integers(500, 3000), st.integers(0, 2000), st.integers(0, 200000))
def test_long_lines_and_long_files(terms, comments, spaces):
    monomials = [f"{k % 97 + 1} x^{k % 3} y^{k // 3 % 3} z^{k // 9 % 3}" for k in range(terms)]
    text = "# a comment\n" * comments + " " * spaces + " + ".join(monomials) + " - 1\n" + "\n" * comments
    outcome(text)


@pytest.mark.parametrize("text, words", [
    ("x^2 + 1e300 y^2 + z^2 - 1", None),  # a surface: the kernel's coefficients fit doubles
    ("x^2 + 1e308 y^2 + z^2 - 1", "span more than doubles"),  # with room for the powers of o and d
    ("x^2 + 1e-320 y + z^2 - 1", "span more than doubles"),
    ("x^2 + y^2 + z^2 - " + "9" * 100, None),
    ("x^2 + y^2 + z^2 - " + "9" * 101, "out of range"),
    ("x + 1e400 y", "span more than doubles"),
    ("x + 1e401 y", "out of range"),
    ("x y z - 4.9e-324", "span more than doubles"),
    ("x^2 + (10^30)^96 y", "more than 4096 bits"),
    ("x^2 + 2^(10^30) y", "too large or not real"),
    ("x^2 + y^2 - sqrt(1e308) z", None),
    # coefficients past Python's 4300 digits for str(int) (1e308^24 ~ 10^7392): said, not raised
    ("x = -((x + 1e308))^24", "reach about 10^7391"),
    ("(x + 1e308 y)^24 - z", "span more than doubles"),
])
def test_extreme_numbers(text, words):
    with no_evaluation_and_no_files():
        if words is None:
            assert compile_surface(parse_source(text)).degree >= 1
        else:
            with pytest.raises(EqError, match=re.escape(words)):
                compile_surface(parse_source(text))


# --- limits: each refusal at its place, before the work ----------------------------------------
def test_a_file_past_the_token_limit_is_refused_at_the_token(monkeypatch):
    monkeypatch.setattr(parse_module, "MAX_TOKENS", 1000)
    parse_source(" + ".join(["x"] * 500))  # 999 tokens
    with pytest.raises(EqError, match="passes algcl's limit of 1000 numbers, names and operators") as info:
        parse_source("# comment\n" + " + ".join(["x"] * 501))
    assert (info.value.line, info.value.col) == (2, 1 + 4 * 500)


@pytest.mark.slow
def test_the_token_limit_is_met_in_seconds():
    start = time.perf_counter()
    with pytest.raises(EqError, match="passes algcl's limit of 250000"):
        parse_source("x + " * 600_000)
    assert time.perf_counter() - start < 60
    text = "x + " * 124_990 + "y^2 - z"  # just under the limit: parsed and compiled
    assert compile_surface(parse_source(text)).degree == 2
    assert time.perf_counter() - start < 120


@pytest.mark.parametrize("text, line, first, words", [
    ("vars " + " ".join(f"a{i}" for i in range(40)) + "\na0", 1, " a32 ", "'vars' declares 40 coordinates"),
    ("vars " + " ".join(f"a{i}" for i in range(31)) + "\nparam p = 1\nparam q = 2\na0 + p + q", 3, " q ",
     "parameter 'q' is one too many"),
    (" + ".join(f"sqrt({k}) x" for k in range(2, 40)) + " + y z", 1, " sqrt(31) ", "needs 38 symbols"),
])
def test_symbols_are_limited_at_their_place(text, line, first, words):
    """32 coordinates, parameters and constants at most: the first past the limit is named."""
    with pytest.raises(EqError, match=re.escape(words)) as info:
        compile_surface(parse_source(text))
    shown = text.split("\n")[line - 1]
    assert (info.value.line, info.value.col) == (line, (" " + shown + " ").index(first) + 1), str(info.value)


def test_factoring_is_bounded_before_it_starts():
    """(x + y + z + w + 1)^20 - 1 has 10625 terms of degree 20 and a line's image of it 6 factors:
    past the limit, refused before any factoring."""
    start = time.perf_counter()
    with pytest.raises(EqError, match="terms x degree x factors = 1275000, above algcl's limit of 1000000"):
        compile_surface(parse_source("vars x y z w\n(x + y + z + w + 1)^20 - 1"))
    assert time.perf_counter() - start < 20


def test_an_irreducible_equation_is_not_factored(monkeypatch):
    """A line's image proves (x + y + z + 1)^16 - 1 + x irreducible, so SymPy's factoring (whose own
    images along the axes are all reducible) is never called. Its ray coefficients are then past the
    limit on CSE, refused before the CSE."""
    from sympy.polys.rings import PolyElement

    monkeypatch.setattr(PolyElement, "factor_list", lambda self: pytest.fail("factored"))
    with pytest.raises(EqError, match="CSE of this surface's ray coefficients would start from \\d+ "
                                      "arithmetic operations, above algcl's limit of 200000"):
        compile_surface(parse_source("(x + y + z + 1)^16 - 1 + x"))


def test_the_tree_form_is_bounded(monkeypatch):
    monkeypatch.setattr(compiler, "MAX_TREE_WORK", 10)
    text = "(x^2 + y^2 + z^2 - 1)^2 - z"
    assert compile_surface(parse_source(text)).coefficient_forms == ["expanded"]  # auto: not weighed
    with pytest.raises(EqError, match="the tree form of this equation could take"):
        compile_surface(parse_source(text), coefficients="tree")


@pytest.mark.slow
@pytest.mark.parametrize("text", ["vars x y z w v\n(x + y + z + w + v + 1)^14 - 1", "(x + y + z + 1)^24 - 1"])
def test_work_under_the_limits_ends_with_progress_shown(text, monkeypatch):
    """The issue's examples, within the limits: they compile, each long stage showing its line."""
    monkeypatch.setenv("ALGCL_NO_CACHE", "1")
    stream = io.StringIO()
    with reporting(stream):
        surface = compile_surface(parse_source(text, "big.eq"))
    assert surface.degree in (14, 24)
    assert re.search(r"algcl: big.eq: factoring P \(\d+ terms of degree \d+, up to \d+ factors\) \.\.\. "
                     r"done, [\d.]+ s\n", stream.getvalue()), stream.getvalue()


# --- progress and Ctrl-C ------------------------------------------------------------------------
def test_progress_is_shown_only_when_asked_for(capsys, monkeypatch):
    monkeypatch.setenv("ALGCL_NO_CACHE", "1")
    compile_surface(parse_source("(x^2 + y^2 + z^2 - 1)^2 - z", "quiet.eq"))
    assert capsys.readouterr().err == ""
    stream = io.StringIO()
    with reporting(stream, after=0):
        compile_surface(parse_source("(x^2 + y^2 + z^2 - 1)^2 - z", "shown.eq"))
    lines = stream.getvalue().splitlines()
    assert "algcl: shown.eq: expanding the equation ... done" in "\n".join(lines)
    assert any(re.fullmatch(r"algcl: shown.eq: eliminating common subexpressions \(\d+ operations\) \.\.\. "
                            r"done, [\d.]+ s", line) for line in lines), lines
    assert capsys.readouterr().err == ""


def test_ctrl_c_in_a_stage_ends_its_line_and_the_command(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("ALGCL_CACHE_DIR", str(tmp_path))
    monkeypatch.delenv("ALGCL_NO_CACHE", raising=False)
    path = tmp_path / "k.eq"
    path.write_text("(x^2 + y^2 + z^2 - 1)^2 - z\n")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(cprint, "c_block", interrupted)  # the compiler imports it when it compiles
    stream = io.StringIO()
    with reporting(stream, after=0):
        assert main(["compile", str(path)]) == 130
    assert capsys.readouterr().err == "algcl: interrupted; nothing was written\n"
    assert stream.getvalue().endswith(" ... interrupted, " + stream.getvalue().rsplit(", ", 1)[1])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k.eq"]  # no cache entry, no temporary file


@pytest.mark.slow
def test_ctrl_c_stops_a_long_compile(tmp_path):
    """A real SIGINT in the middle of factoring: exit status 130, one line, nothing written."""
    path = tmp_path / "big.eq"
    path.write_text("vars x y z w\n(x + y + z + w + 1)^14 - 1\n")  # within the limits, factored
    code = ("import sys, algcl.cli\nprint('ready', flush=True)\n"
            f"sys.exit(algcl.cli.main(['compile', {str(path)!r}]))")
    env = {**os.environ, "ALGCL_CACHE_DIR": str(tmp_path / "cache")}
    env.pop("ALGCL_NO_CACHE", None)
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True, env=env)
    assert child.stdout.readline() == "ready\n"
    time.sleep(2)
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=60)
    assert child.returncode == 130, err
    *stages, last = err.splitlines()  # stage lines (one may say interrupted), then the command's
    assert last == "algcl: interrupted; nothing was written" and out == ""
    assert all(" ... " in line for line in stages), err
    assert not (tmp_path / "cache").exists() or not list((tmp_path / "cache").iterdir())


# --- the command line ---------------------------------------------------------------------------
def test_the_issue_file_renders(tmp_path):
    """algcl render deep.eq -o d.png, deep.eq 1000 parentheses deep: a picture, exit status 0."""
    (tmp_path / "deep.eq").write_text("(" * 1000 + "x" + ")" * 1000 + "^2 - 1\n")
    command = [sys.executable, "-m", "algcl.cli", "render", "deep.eq", "-o", "d.png", "--size", "16x16"]
    r = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    assert (tmp_path / "d.png").stat().st_size > 0


@pytest.mark.parametrize("text, words", [
    ("(" * 20000 + "x" + ")" * 20000 + "^50 + y", "degree above algcl's limit"),
    ("vars x y z w\n(x + y + z + w + 1)^20 - 1", "factoring"),
    ("(x + y +\n", "expected"),
])
def test_refusals_on_the_command_line_are_one_error_and_no_file(tmp_path, monkeypatch, capsys, text, words):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("ALGCL_NO_CACHE", "1")
    (tmp_path / "bad.eq").write_text(text)
    assert main(["render", "bad.eq", "-o", "out.png"]) == 1
    lines = capsys.readouterr().err.splitlines()
    # Progress lines of stages that ran over a second ("algcl: FILE: stage ... done, 1.4 s"), then the
    # error: the message, the line, a caret.
    first = next(i for i, line in enumerate(lines) if line.startswith("algcl: error:"))
    assert all(" ... " in line for line in lines[:first]), lines
    assert lines[first].startswith("algcl: error: bad.eq:") and words in lines[first]
    assert "Traceback" not in "\n".join(lines) and len(lines) == first + 3
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.eq"]


def test_no_eval_anywhere_in_the_source():
    package = Path(algcl.__file__).parent
    for path in package.glob("*.py"):
        code = path.read_text()
        assert not re.search(r"\b(eval|exec|sympify|parse_expr)\s*\(", code), path.name


def test_a_failed_build_saves_the_source(monkeypatch):
    scene = algcl.parse("x^2 + y^2 + z^2 - 1")
    source = program.Program.source
    broken = "\nthis is a syntax error;\n"  # in this scene's program only, not the device's probe
    monkeypatch.setattr(program.Program, "source",
                        lambda self: source(self) + (broken if self.surface is scene.surface else ""))
    with pytest.raises(AlgclError, match="the OpenCL build failed; the source is saved at (\\S+)") as info:
        scene.render(8, 8)
    path = re.search(r"saved at (\S+)", str(info.value)).group(1)
    assert "syntax error" in Path(path).read_text()
    os.unlink(path)


def test_read_only_cache_is_not_an_error(tmp_path, monkeypatch):
    monkeypatch.delenv("ALGCL_NO_CACHE", raising=False)
    folder = tmp_path / "cache"
    folder.mkdir()
    folder.chmod(0o500)
    monkeypatch.setenv("ALGCL_CACHE_DIR", str(folder))
    try:
        assert compile_surface(parse_source("x^3 + y^2 + z - 7")).degree == 3
    finally:
        folder.chmod(0o700)


@pytest.mark.slow
def test_two_processes_share_the_cache(tmp_path, monkeypatch):
    env = {**os.environ, "ALGCL_CACHE_DIR": str(tmp_path)}
    env.pop("ALGCL_NO_CACHE", None)
    code = ("from algcl.compiler import compile_surface; from algcl.parse import parse_source\n"
            "for k in range(3, 9): compile_surface(parse_source(f'x^{k} + y^{k} + z^{k} - 1'))")
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, cwd=tmp_path) for _ in range(2)]
    assert all(p.wait(timeout=300) == 0 for p in procs)
    entries = list(tmp_path.glob("surface-*.json"))
    assert len(entries) == 6 and not list(tmp_path.glob(".*tmp"))
    for entry in entries:
        json.loads(entry.read_text())
