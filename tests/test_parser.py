"""Tests for mitsuba_algebraic.surfaces.parser: expansion against independent arithmetic, exact
cancellation, every rejected input with its message, and a fuzz run."""
import math
import random

import numpy as np
import pytest

from mitsuba_algebraic import settings
from mitsuba_algebraic.surfaces import parser
from mitsuba_algebraic.surfaces.polynomial import Surface

PHI = (1 + math.sqrt(5)) / 2


# --- independent reference: random expression trees rendered both as text and as a
# --- Python closure (plain float arithmetic, no parser, no eval) -------------------
def _random_tree(rng, depth):
    """(text, closure, degree bound) of a random polynomial expression."""
    if depth == 0 or rng.random() < 0.25:
        choice = rng.randrange(5)
        if choice < 3:
            v = "xyz"[choice]
            return v, (lambda p, i=choice: p[i]), 1
        if choice == 3:
            c = rng.choice([2, 3, 0.5, 1.25, 7])
            return repr(c), (lambda p, c=c: c), 0
        return "phi", (lambda p: PHI), 0
    op = rng.choice(["+", "-", "*", "^", "u-"])
    if op == "u-":
        t, f, d = _random_tree(rng, depth - 1)
        return f"-({t})", (lambda p, f=f: -f(p)), d
    if op == "^":
        t, f, d = _random_tree(rng, depth - 1)
        n = rng.randrange(0, 4)
        return f"({t})^{n}", (lambda p, f=f, n=n: f(p) ** n), d * n
    (ta, fa, da), (tb, fb, db) = _random_tree(rng, depth - 1), _random_tree(rng, depth - 1)
    if op == "+":
        return f"({ta}) + ({tb})", (lambda p: fa(p) + fb(p)), max(da, db)
    if op == "-":
        return f"({ta}) - ({tb})", (lambda p: fa(p) - fb(p)), max(da, db)
    return f"({ta})*({tb})", (lambda p: fa(p) * fb(p)), da + db


def _eval_terms(terms, p):
    return sum(c * p[0] ** i * p[1] ** j * p[2] ** k for (i, j, k), c in terms.items())


def test_random_expressions_match_python_arithmetic():
    rng = random.Random(7)
    points = np.random.default_rng(3).uniform(-1.5, 1.5, size=(8, 3))
    checked = 0
    while checked < 150:
        text, f, bound = _random_tree(rng, 4)
        if not 1 <= bound <= settings.MAX_DEGREE:
            continue
        try:
            terms = parser.parse(text)
        except ValueError as e:
            assert "constant polynomial" in str(e)  # the tree cancelled down to a number
            continue
        for p in points:
            ref = f(p)
            # Scale: sum of |terms|, bounds the float rounding of both evaluations.
            scale = sum(abs(c) * abs(p[0]) ** i * abs(p[1]) ** j * abs(p[2]) ** k
                        for (i, j, k), c in terms.items()) + abs(ref) + 1
            assert _eval_terms(terms, p) == pytest.approx(ref, abs=1e-11 * scale), text
        checked += 1


def test_binomial_expansion_matches_numpy_polynomial():
    terms = parser.parse("(2*x - 3)^7")
    ref = np.polynomial.polynomial.polypow([-3.0, 2.0], 7)
    assert terms == {(i, 0, 0): ref[i] for i in range(8)}


def test_trivariate_product_matches_numpy_polymul_along_a_line():
    # On the line (x, y, z) = (t, 2t + 1, -t) the expansion must equal numpy's product.
    terms = parser.parse("(x + y + z + 1)^3 * (x - 2*y)")
    t_values = np.linspace(-2, 2, 9)
    a = np.polynomial.polynomial.polypow([2.0, 2.0], 3)  # x + y + z + 1 = 2 + 2t
    b = np.array([-2.0, -3.0])  # x - 2y = -2 - 3t
    ref = np.polynomial.polynomial.polyval(t_values, np.polynomial.polynomial.polymul(a, b))
    got = [_eval_terms(terms, (t, 2 * t + 1, -t)) for t in t_values]
    np.testing.assert_allclose(got, ref, rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize("text, expected", [
    ("x^3 - x^3 + y^2 + z", {(0, 2, 0): 1.0, (0, 0, 1): 1.0}),
    ("(x + y)*(x - y) + y^2", {(2, 0, 0): 1.0}),
    ("phi^2*x^3 - phi*x^3 - x^3 + y", {(0, 1, 0): 1.0}),  # exact in Q(sqrt5)
    ("sqrt5^2*x^4 - 5*x^4 + z", {(0, 0, 1): 1.0}),
    ("(phi - 1)*phi*x", {(1, 0, 0): 1.0}),  # 1/phi = phi - 1
    ("x^2 - (x^2 - 0.1) + y - 0.1", {(0, 1, 0): 1.0}),  # 0.1 is exact 1/10, not binary
])
def test_cancelled_terms_vanish_exactly_and_do_not_count(text, expected):
    terms = parser.parse(text)
    assert terms == expected
    assert Surface(terms).degree == max(sum(m) for m in expected)


def test_numbers_constants_and_operators():
    t = parser.parse("1.5e2*x + .5*y + 2.*z + 1E-3 + pi*x^2 + phi*y^2 + x/2*z + y/(1 + phi)*z")
    assert t[(1, 0, 0)] == 150.0 and t[(0, 1, 0)] == 0.5 and t[(0, 0, 1)] == 2.0
    assert t[(0, 0, 0)] == 0.001 and t[(2, 0, 0)] == math.pi
    assert t[(0, 2, 0)] == pytest.approx(PHI, rel=1e-16)
    assert t[(1, 0, 1)] == 0.5 and t[(0, 1, 1)] == pytest.approx(1 / PHI ** 2, rel=1e-15)
    assert parser.parse("x**3 + y") == parser.parse("x^3 + y") == parser.parse("x^(3) + y")
    assert parser.parse("x^3.0 + y") == parser.parse("x^3 + y")
    assert parser.parse("-x^2 + y") == {(2, 0, 0): -1.0, (0, 1, 0): 1.0}  # -(x^2)
    assert parser.parse("--+-x") == {(1, 0, 0): -1.0}
    assert parser.parse("x^0*y") == {(0, 1, 0): 1.0}
    assert parser.parse("x^14") == {(14, 0, 0): 1.0}  # MAX_DEGREE itself is accepted


def test_round_trip_through_surface_to_string():
    s = Surface.from_equation("4*(phi^2*x^2 - y^2)*(phi^2*y^2 - z^2)*(phi^2*z^2 - x^2) - pi*(x^2+y^2+z^2-1)^2")
    assert parser.parse(s.to_string()) == s.terms


@pytest.mark.parametrize("text, message", [
    ("", "empty text"),
    ("   \n\t", "empty text"),
    ("w", "unknown name 'w'"),
    ("x + w", "column 5"),
    ("e*x", "unknown name 'e'"),
    ("sin(x)", "function call sin"),
    ("x^-1", "negative exponent"),
    ("x^(-2)", "negative exponent"),
    ("x^2.5", "non-integer exponent"),
    ("x^y", "non-negative integer literal"),
    ("x^(1+1)", "integer literal"),
    ("(x+y)**(10**10)", "integer literal"),
    ("x^2^3", "chained exponents"),
    ("x/y", "division by a non-constant"),
    ("x/(x+1)", "division by a non-constant"),
    ("x/0", "division by zero"),
    ("x/(phi^2 - phi - 1)", "division by zero"),
    ("(x + 1", "is not closed"),
    ("x + 1)", "without a matching '('"),
    ("()", "unbalanced parentheses or empty"),
    ("x $ y", "unexpected character '$'"),
    ("x + y # comment", "unexpected character '#'"),
    ("x\u00b2 + y", "unexpected character"),
    ("3", "constant polynomial"),
    ("x - x + 2", "constant polynomial"),
    ("x^15", "exceeds the maximum 14"),
    ("x^13*y^12", "exceeds the maximum 14"),
    ("x^99999999", "far above the maximum degree"),
    ("(x+y+z)^1000", "exceeds the maximum 14"),
    ("1e39*x", "not finite in float32"),
    ("pi^80*x", "not finite in float32"),
    ("1e200^2*x", "not finite in float32"),
    ("1e-45*x + y", "underflows float32"),
    ("1e500*x", "number out of range"),
    ("2^5000*x", "beyond the supported size"),
    ("2^100000*x", "far above the maximum degree"),
    ("2x", "implicit multiplication"),
    ("x y", "implicit multiplication"),
    ("(x)(y)", "implicit multiplication"),
    ("x +", "expression expected"),
    ("* x", "operand expected"),
    ("x = 1", "unexpected character '='"),
    ("(" * 65 + "x" + ")" * 65, "nested deeper than 64"),
    ("x" * 100_001, "at most 100000"),
])
def test_bad_equation_raises_value_error_naming_the_problem(text, message):
    with pytest.raises(ValueError, match="equation") as info:
        parser.parse(text)
    assert message in str(info.value)


def test_non_string_is_a_type_error():
    with pytest.raises(TypeError, match="str"):
        parser.parse(b"x")


def test_expansion_work_is_bounded():
    # 25 products of dense degree-7 polynomials (120^2 term products each) exceed
    # MAX_WORK; one dense degree-14 (MAX_DEGREE) power alone does not.
    big = " + ".join(["((x+y+z+1)^7)*((x+y+z+1)^7)"] * 25)
    assert parser.MAX_WORK < 25 * 120 ** 2
    with pytest.raises(ValueError, match="too expensive"):
        parser.parse(f"{big} + x")
    assert len(parser.parse("(x+y+z+1)^14")) == math.comb(17, 3)


MALICIOUS = [
    "__import__('os')", "__import__('os').system('ls')", "().__class__", "().__class__.__bases__[0]",
    "lambda: 0", "x**99999999", "(x+y)**(10**10)", "x**(10**10)", "9**9**9**9", "1e308*1e308*x",
    "x" + "^2" * 50, "(" * 10_000 + "x" + ")" * 10_000, "-" * 50_000 + "x", "x" + "+x" * 20_000,
    "exec('1')", "eval('x')", "open('/etc/passwd')", "x.real", "x[0]", "{x}", "x;y", "x,y", "x if y else z",
    "\u0445 + y", "x\u200b+y", "\U0001F600", "\x00x", "x\n+\ny", "ｘ+1", "x @ y", "x % 2", "x // 2", "~x",
    "x & y", "x == y", "not x", "x and y", "'x'", '"x"', "0x10*x", "1_000*x", "1j*x", "nan*x", "inf*x",
    "(x+y+z+1)^24", "((x+y+z+1)^12)^2",
]


def test_fuzz_only_surfaces_or_value_errors():
    rng = random.Random(2026)
    pieces = ["x", "y", "z", "phi", "pi", "sqrt2", "(", ")", "+", "-", "*", "/", "^", "**", "2", "0.5",
              "1e3", "3.", ".7", "99999999", "1e-50", "24", "0", " ", "w", "sin", "__import__", ".",
              "'", ":", "lambda", "[", "]", "\u00e9", "\u2211", "\\", "e", "1e400"]
    cases = list(MALICIOUS)
    for _ in range(2500):
        cases.append("".join(rng.choice(pieces) for _ in range(rng.randrange(1, 25))))
    base = "4*(phi^2*x^2 - y^2)*(phi^2*y^2 - z^2)*(phi^2*z^2 - x^2) - (1 + 2*phi)*(x^2 + y^2 + z^2 - 1)^2"
    for _ in range(500):  # mutations of a valid equation
        s = list(base)
        for _ in range(rng.randrange(1, 4)):
            i = rng.randrange(len(s))
            s[i] = rng.choice(pieces) if rng.random() < 0.7 else ""
        cases.append("".join(s))
    for _ in range(200):
        cases.append("".join(chr(rng.randrange(1, 0x3000)) for _ in range(rng.randrange(1, 12))))
    outcomes = {"surface": 0, "error": 0}
    for text in cases:
        try:
            surface = Surface.from_equation(text)
        except ValueError as e:
            assert str(e).startswith("equation:") or str(e).startswith("Surface:"), (text[:60], e)
            outcomes["error"] += 1
        else:
            assert 1 <= surface.degree <= settings.MAX_DEGREE
            outcomes["surface"] += 1
    assert outcomes["surface"] > 20 and outcomes["error"] > 2000  # both paths were exercised


# --- named parameters ------------------------------------------------------------------------
TORUS_PARAMETRIC = "(x^2 + y^2 + z^2 + R^2 - r^2)^2 - 4*R^2*(x^2 + y^2)"


def _substitute(names, terms, values):
    return {m: sum(c * np.prod([values[n] ** e for n, e in zip(names, exps)]) for exps, c in poly.items())
            for m, poly in terms.items()}


@pytest.mark.parametrize("R, r", [(1.0, 0.4), (1.25, 0.5), (3.0, 2.0)])
def test_parametric_coefficients_equal_the_literal_equation(R, r):
    names, terms = parser.parse_parametric(TORUS_PARAMETRIC)
    assert names == ("R", "r")
    # Reference: the same text with the values written in as literals, parsed exactly.
    literal = parser.parse(TORUS_PARAMETRIC.replace("R", repr(R)).replace("r", repr(r)))
    got = {m: c for m, c in _substitute(names, terms, {"R": R, "r": r}).items() if c != 0.0}
    assert got.keys() == literal.keys()
    for m, c in literal.items():
        assert got[m] == pytest.approx(c, rel=1e-12)


def test_degree_counts_only_x_y_z():
    names, terms = parser.parse_parametric("a^5*x^2 + b*y - c^3")
    assert names == ("a", "b", "c")
    assert max(sum(m) for m in terms) == 2
    assert terms[(0, 0, 0)] == {(0, 0, 3): -1.0}


@pytest.mark.parametrize("text, message", [
    ("x/R", "division by a non-constant"),
    ("x + R^25", "in the parameters exceeds"),
    ("R^2 - 1", "constant polynomial"),
])
def test_parametric_errors(text, message):
    with pytest.raises(ValueError, match=message):
        parser.parse_parametric(text)


def test_plain_parse_rejects_parameters_naming_them():
    with pytest.raises(ValueError, match="unknown name 'R'.*parameters"):
        parser.parse("x^2 - R")
