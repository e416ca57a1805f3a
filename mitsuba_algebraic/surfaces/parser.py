"""Equation strings -> exact sparse monomials {(i, j, k): c} for c * x^i y^j z^k.

A hand-written tokenizer and recursive-descent parser; scene text is never passed to
``eval``/``exec``/``sympify``. Grammar (``^`` and ``**`` are the same operator)::

    expr    := term (('+' | '-') term)*
    term    := unary (('*' | '/') unary)*
    unary   := ('+' | '-')* power
    power   := primary (('^' | '**') exponent)?
    exponent:= INTEGER | '(' INTEGER ')'
    primary := NUMBER | 'x' | 'y' | 'z' | CONSTANT | PARAMETER | '(' expr ')'

``PARAMETER`` (any other identifier) is accepted by :func:`parse_parametric` only: coefficients are
then polynomials in the parameters (no division by a parameter; parameter degree at most
``settings.MAX_DEGREE``); the degree of the surface counts x, y, z only.

Rules
-----
- Exponents are **non-negative integer literals** (``x^3``, ``x^(3)``, ``x^3.0``);
  expressions, negative, fractional and chained (``x^2^3``) exponents are rejected.
- Multiplication must be written (``2*x``, not ``2x``); there are no function calls.
- Division is allowed only by a nonzero constant (``x/2``, ``x/(1+phi)``).
- Constants: ``phi`` (golden ratio), ``sqrt5``, ``pi``, ``sqrt2``.
- Arithmetic is exact: rational literals are Fractions, ``phi``/``sqrt5`` live in
  Q(sqrt5) as a + b*sqrt5 with rational a, b (so ``phi^2 - phi - 1`` is exactly 0).
  ``pi`` and ``sqrt2`` are float64; any coefficient touched by them becomes float64.
- Terms that cancel are removed and do not count toward the degree; the result must
  have total degree 1..``settings.MAX_DEGREE`` (14). The degree is bounded while
  parsing, so ``x^99999999`` or ``(x+y+z)^1000`` fail before anything is expanded
  (an intermediate above the limit is an error even if it would cancel later).
- Every nonzero coefficient must be a normal float32 number (1.18e-38 <= |c| <= 3.4e38),
  the precision the renderer evaluates in.
- Limits against hostile input: at most ``MAX_LENGTH`` characters, ``MAX_NESTING``
  levels of parentheses, and ``MAX_WORK`` term products per parse.
"""
import math
import re
from fractions import Fraction

from .. import settings

#: Input limits (see settings.py, section "parser").
MAX_LENGTH = settings.PARSER_MAX_LENGTH
MAX_NESTING = settings.PARSER_MAX_NESTING
MAX_WORK = settings.PARSER_MAX_WORK
#: Largest bit length of the numerator or denominator of an exact intermediate.
MAX_BITS = 4096
#: Largest finite float32.
FLOAT32_MAX = 3.4028234663852886e38
#: Smallest normal float32.
FLOAT32_TINY = 1.1754943508222875e-38

_SQRT5 = math.sqrt(5.0)
#: Internal monomial keys are (i, j, k, params), ``params`` a sorted tuple of (name, exponent).
_ONE = (0, 0, 0, ())
_VARIABLES = {"x": (1, 0, 0, ()), "y": (0, 1, 0, ()), "z": (0, 0, 1, ())}
_TOKEN = re.compile(
    r"(?P<ws>\s+)"
    r"|(?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)"
    r"|(?P<name>[A-Za-z_][A-Za-z_0-9]*)"
    r"|(?P<op>\*\*|[-+*/^()])",
    re.ASCII,
)


class Q5:
    """Exact number a + b*sqrt(5) with rational a, b (the field Q(sqrt5)).

    Mixed with a ``float`` it degrades to ``float``; with an int/Fraction it stays exact.
    """

    __slots__ = ("a", "b")

    def __init__(self, a, b):
        self.a = Fraction(a)
        self.b = Fraction(b)

    @staticmethod
    def make(a, b):
        """a + b*sqrt5, collapsed to a Fraction when b == 0."""
        return Q5(a, b) if b else Fraction(a)

    def __float__(self):
        a, b = self.a, self.b
        if (a >= 0) == (b >= 0):
            return float(a) + float(b) * _SQRT5
        # Opposite signs cancel; (a^2 - 5 b^2) / (a - b sqrt5) does not.
        return float(a * a - 5 * b * b) / (float(a) - float(b) * _SQRT5)

    def __bool__(self):
        return bool(self.a) or bool(self.b)

    def __neg__(self):
        return Q5(-self.a, -self.b)

    def __add__(self, other):
        if isinstance(other, Q5):
            return Q5.make(self.a + other.a, self.b + other.b)
        if isinstance(other, (int, Fraction)):
            return Q5(self.a + other, self.b)
        if isinstance(other, float):
            return float(self) + other
        return NotImplemented

    __radd__ = __add__

    def __sub__(self, other):
        return self + (-other)

    def __rsub__(self, other):
        return (-self) + other

    def __mul__(self, other):
        if isinstance(other, Q5):
            return Q5.make(self.a * other.a + 5 * self.b * other.b, self.a * other.b + self.b * other.a)
        if isinstance(other, (int, Fraction)):
            return Q5.make(self.a * other, self.b * other)
        if isinstance(other, float):
            return float(self) * other
        return NotImplemented

    __rmul__ = __mul__

    def inverse(self):
        """1 / (a + b sqrt5) = (a - b sqrt5) / (a^2 - 5 b^2); the norm is nonzero for x != 0."""
        norm = self.a * self.a - 5 * self.b * self.b
        return Q5.make(self.a / norm, -self.b / norm)

    def __repr__(self):
        return f"Q5({self.a}, {self.b})"


_PHI = Q5(Fraction(1, 2), Fraction(1, 2))
_CONSTANTS = {"phi": _PHI, "sqrt5": Q5(0, 1), "pi": math.pi, "sqrt2": math.sqrt(2.0)}
_ACCEPTED_NAMES = "x, y, z, " + ", ".join(_CONSTANTS)


def _too_big(c):
    """Whether an exact coefficient has grown past MAX_BITS (float ones are checked at the end)."""
    if isinstance(c, Q5):
        return _too_big(c.a) or _too_big(c.b)
    if isinstance(c, Fraction):
        return c.numerator.bit_length() > MAX_BITS or c.denominator.bit_length() > MAX_BITS
    return False


def _degree(poly):
    """Total degree in x, y, z (parameters do not count)."""
    return max((sum(m[:3]) for m in poly), default=0)


def _parameter_degree(poly):
    return max((sum(e for _, e in m[3]) for m in poly), default=0)


def _times(m1, m2):
    """Product of two internal monomial keys."""
    params = dict(m1[3])
    for name, e in m2[3]:
        params[name] = params.get(name, 0) + e
    return (m1[0] + m2[0], m1[1] + m2[1], m1[2] + m2[2], tuple(sorted(params.items())))


class _Parser:
    """Recursive-descent parser over the token list; polynomials are dicts monomial -> coeff."""

    def __init__(self, text, parameters=False):
        self.text = text
        self.parameters = parameters
        self.tokens = self._tokenize(text)
        self.pos = 0
        self.depth = 0
        self.work = 0

    # --- tokens -------------------------------------------------------------------
    @staticmethod
    def _tokenize(text):
        tokens = []
        i = 0
        while i < len(text):
            m = _TOKEN.match(text, i)
            if m is None:
                raise ValueError(f"equation: column {i + 1}: unexpected character {text[i]!r} "
                                 "(allowed: numbers, x y z, constants, + - * / ^ ** and parentheses)")
            if m.lastgroup != "ws":
                tokens.append((m.lastgroup, m.group(), i + 1))
            i = m.end()
        tokens.append(("end", "", len(text) + 1))
        return tokens

    def peek(self):
        return self.tokens[self.pos]

    def advance(self):
        tok = self.tokens[self.pos]
        self.pos += 1
        return tok

    def fail(self, message, tok=None):
        kind, value, col = tok or self.peek()
        where = "end of text" if kind == "end" else excerpt(value)
        raise ValueError(f"equation: column {col} ({where}): {message}")

    # --- polynomial arithmetic ------------------------------------------------------
    def _clean(self, poly, tok):
        out = {}
        for m, c in poly.items():
            if c:
                if _too_big(c):
                    self.fail("a coefficient grows beyond the supported size", tok)
                out[m] = c
        return out

    def add(self, p, q, sign, tok):
        out = dict(p)
        for m, c in q.items():
            out[m] = out.get(m, 0) + (c if sign > 0 else -c)
        return self._clean(out, tok)

    def mul(self, p, q, tok):
        if _degree(p) + _degree(q) > settings.MAX_DEGREE:
            self.fail(f"degree {_degree(p) + _degree(q)} exceeds the maximum {settings.MAX_DEGREE}", tok)
        if _parameter_degree(p) + _parameter_degree(q) > settings.MAX_DEGREE:
            self.fail(f"degree {_parameter_degree(p) + _parameter_degree(q)} in the parameters exceeds the "
                      f"maximum {settings.MAX_DEGREE}", tok)
        self.work += len(p) * len(q)
        if self.work > MAX_WORK:
            self.fail(f"the expression is too expensive to expand (more than {MAX_WORK} term products)", tok)
        out = {}
        for m1, c1 in p.items():
            for m2, c2 in q.items():
                m = _times(m1, m2)
                out[m] = out.get(m, 0) + c1 * c2
        return self._clean(out, tok)

    def power(self, p, n, tok):
        d = _degree(p)
        if d * n > settings.MAX_DEGREE:
            self.fail(f"degree {d}*{n} = {d * n} exceeds the maximum {settings.MAX_DEGREE}", tok)
        dp = _parameter_degree(p)
        if dp * n > settings.MAX_DEGREE:
            self.fail(f"degree {dp}*{n} = {dp * n} in the parameters exceeds the maximum {settings.MAX_DEGREE}", tok)
        if d == 0 and dp == 0:
            c = p.get(_ONE, 0)
            # Exact constants only: a float power overflows to inf, caught at the end.
            if c and not isinstance(c, float) and n * _bits(c) > MAX_BITS:
                self.fail("a constant power grows beyond the supported size", tok)
        result, base = {_ONE: Fraction(1)}, p
        while n:  # binary exponentiation
            if n & 1:
                result = self.mul(result, base, tok)
            n >>= 1
            if n:
                base = self.mul(base, base, tok)
        return result

    # --- grammar ------------------------------------------------------------------
    def parse(self):
        poly = self.expr()
        tok = self.peek()
        if tok[0] != "end":
            if tok[1] == ")":
                self.fail("unbalanced parentheses: ')' without a matching '('", tok)
            self.fail("missing operator (implicit multiplication is not supported; write '*')", tok)
        return poly

    def expr(self):
        poly = self.term()
        while self.peek()[1] in ("+", "-"):
            tok = self.advance()
            poly = self.add(poly, self.term(), 1 if tok[1] == "+" else -1, tok)
        return poly

    def term(self):
        poly = self.unary()
        while self.peek()[1] in ("*", "/"):
            tok = self.advance()
            rhs = self.unary()
            if tok[1] == "*":
                poly = self.mul(poly, rhs, tok)
            else:
                if any(m != _ONE for m in rhs):
                    self.fail("division by a non-constant expression "
                              "(only division by a nonzero constant is allowed, not by x, y, z or a parameter)",
                              tok)
                c = rhs.get(_ONE, 0)
                if not c:
                    self.fail("division by zero", tok)
                inv = c.inverse() if isinstance(c, Q5) else 1 / c if isinstance(c, float) else 1 / Fraction(c)
                poly = self.mul(poly, {_ONE: inv}, tok)
        return poly

    def unary(self):
        sign = 1
        while self.peek()[1] in ("+", "-"):  # iterative: '------x' costs no recursion
            if self.advance()[1] == "-":
                sign = -sign
        poly = self.power_()
        return poly if sign > 0 else {m: -c for m, c in poly.items()}

    def power_(self):
        base = self.primary()
        if self.peek()[1] in ("^", "**"):
            op = self.advance()
            n = self.exponent(op)
            base = self.power(base, n, op)
            if self.peek()[1] in ("^", "**"):
                self.fail("chained exponents are ambiguous; add parentheses around the base")
        return base

    def exponent(self, op):
        tok = self.peek()
        paren = tok[1] == "("
        if paren:
            self.advance()
            tok = self.peek()
        if tok[1] == "-":
            self.fail("negative exponent (exponents must be non-negative integers)", tok)
        if tok[0] != "num":
            self.fail(f"exponent after {op[1]!r} must be a non-negative integer literal", tok)
        self.advance()
        value = _number(tok, self)
        if value.denominator != 1:
            self.fail("non-integer exponent (exponents must be non-negative integers)", tok)
        if paren:
            if self.peek()[1] != ")":
                self.fail("exponent must be an integer literal, optionally in parentheses")
            self.advance()
        n = value.numerator
        if n > settings.MAX_DEGREE * MAX_BITS:
            self.fail(f"exponent {n} is far above the maximum degree {settings.MAX_DEGREE}", tok)
        return n

    def primary(self):
        tok = self.advance()
        kind, value, _ = tok
        if kind == "num":
            return self._clean({_ONE: _number(tok, self)}, tok)
        if kind == "name":
            if self.peek()[1] == "(":
                self.fail(f"function call {value}(...) is not supported (no functions are defined)", tok)
            if value in _VARIABLES:
                return {_VARIABLES[value]: Fraction(1)}
            if value in _CONSTANTS:
                return {_ONE: _CONSTANTS[value]}
            if self.parameters:
                return {(0, 0, 0, ((value, 1),)): Fraction(1)}
            self.fail(f"unknown name {value!r}; accepted names are {_ACCEPTED_NAMES} (other names are "
                      "parameters, accepted by parse_parametric and the algebraic shape)", tok)
        if value == "(":
            self.depth += 1
            if self.depth > MAX_NESTING:
                self.fail(f"parentheses nested deeper than {MAX_NESTING} levels", tok)
            poly = self.expr()
            if self.peek()[1] != ")":
                self.fail(f"unbalanced parentheses: '(' opened at column {tok[2]} is not closed")
            self.advance()
            self.depth -= 1
            return poly
        if kind == "end":
            self.fail("expression expected", tok)
        if value == ")":
            self.fail("unbalanced parentheses or empty '()'", tok)
        self.fail("operand expected", tok)


def _bits(c):
    if isinstance(c, Q5):
        return max(_bits(c.a), _bits(c.b))
    return max(c.numerator.bit_length(), c.denominator.bit_length())


def _number(tok, parser):
    """Exact value of a numeric literal; absurd decimal exponents are rejected before expansion."""
    text = tok[1]
    mantissa, _, exp = text.lower().partition("e")
    if exp and abs(int(exp)) > 400:
        parser.fail("number out of range (decimal exponent beyond +-400)", tok)
    if len(mantissa) > 400:
        parser.fail("numeric literal longer than 400 digits", tok)
    return Fraction(text)


def parse(text):
    """Parse a polynomial equation in x, y, z into exact expanded sparse monomials.

    Parameters
    ----------
    text : str
        The polynomial, e.g. ``"x^2 + y^2 + z^2 - 1"`` (the surface is its zero set;
        no ``=`` sign). See the module docstring for the grammar and limits.

    Returns
    -------
    dict[tuple[int, int, int], float]
        ``{(i, j, k): c}`` for the terms c * x^i y^j z^k with c != 0, coefficients rounded
        once from their exact value to float64.

    Raises
    ------
    TypeError
        If ``text`` is not a ``str``.
    ValueError
        Naming the problem and its column for: empty text, unknown names, function
        calls, bad exponents, division by a variable or by zero, unbalanced
        parentheses, stray characters, a constant polynomial, degree above
        ``settings.MAX_DEGREE``, coefficients outside the normal float32 range, text
        longer than ``MAX_LENGTH`` or nested deeper than ``MAX_NESTING``.

    Notes
    -----
    Recursive descent over a regular-expression tokenizer (Aho, Lam, Sethi, Ullman,
    *Compilers*, 2nd ed., Sec. 4.4). Coefficients are exact in Q(sqrt5) until ``pi`` or
    ``sqrt2`` appear.
    """
    exact = _parse_exact(text, parameters=False)
    terms = {m[:3]: _float32_coefficient(c, m) for m, c in exact.items()}
    _check_degree(terms, text)
    return terms


def parse_parametric(text):
    """Parse an equation whose coefficients are polynomials in named parameters.

    Every identifier other than ``x``, ``y``, ``z`` and the constants (``phi``, ``sqrt5``, ``pi``,
    ``sqrt2``) is a parameter, e.g. ``R`` and ``r`` in
    ``"(x^2 + y^2 + z^2 + R^2 - r^2)^2 - 4*R^2*(x^2 + y^2)"``. Parameters may be multiplied and
    raised to integer powers (total degree in the parameters at most ``settings.MAX_DEGREE``) but
    not divided by. The degree of the surface counts ``x``, ``y``, ``z`` only.

    Parameters
    ----------
    text : str
        The equation (same grammar and limits as :func:`parse`).

    Returns
    -------
    names : tuple of str
        The parameters in sorted order (empty if there are none).
    terms : dict[tuple[int, int, int], dict[tuple[int, ...], float]]
        ``{(i, j, k): {(e_1, ..., e_n): c}}``: the coefficient of ``x^i y^j z^k`` is
        ``sum c * p_1^e_1 ... p_n^e_n`` over its entries (``p`` in the order of ``names``).

    Raises
    ------
    TypeError, ValueError
        As :func:`parse`; a constant polynomial means degree 0 in x, y, z for every parameter value.
    """
    exact = _parse_exact(text, parameters=True)
    names = tuple(sorted({name for m in exact for name, _ in m[3]}))
    terms = {}
    for m, c in exact.items():
        powers = dict(m[3])
        key = tuple(powers.get(name, 0) for name in names)
        terms.setdefault(m[:3], {})[key] = _float32_coefficient(c, m)
    _check_degree(terms, text)
    return names, terms


def _parse_exact(text, parameters):
    if not isinstance(text, str):
        raise TypeError(f"equation must be a str, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ValueError(f"equation: text is {len(text)} characters long; at most {MAX_LENGTH} are accepted")
    if not text.strip():
        raise ValueError("equation: empty text (expected a polynomial in x, y, z such as 'x^2 + y^2 + z^2 - 1')")
    try:
        return _Parser(text, parameters).parse()
    except RecursionError:  # belt and braces: MAX_NESTING keeps us well below the limit
        raise ValueError(f"equation: expression nested too deeply (limit {MAX_NESTING})") from None


def _float32_coefficient(c, m):
    """The exact coefficient ``c`` of internal monomial ``m`` rounded to float64, checked against float32."""
    try:
        value = float(c)
    except OverflowError:  # an exact coefficient beyond float64
        value = math.inf
    if not math.isfinite(value) or abs(value) > FLOAT32_MAX:
        raise ValueError(f"equation: coefficient {value!r} of {_monomial_name(m)} is not finite in float32 "
                         f"(|c| must be at most {FLOAT32_MAX:.7g})")
    if abs(value) < FLOAT32_TINY:
        raise ValueError(f"equation: coefficient {value!r} of {_monomial_name(m)} underflows float32 "
                         f"(nonzero |c| must be at least {FLOAT32_TINY:.7g})")
    return value


def _check_degree(terms, text):
    if max((sum(m) for m in terms), default=0) == 0:
        raise ValueError(f"equation: {excerpt(text.strip())} is a constant polynomial (degree 0) after expansion; "
                         "its zero set is not a surface")


def excerpt(text):
    """``repr`` of ``text`` cut to at most ``settings.ERROR_EXCERPT_CHARS`` characters (with its
    length when cut), so that an error never repeats a huge input."""
    limit = settings.ERROR_EXCERPT_CHARS
    if len(text) <= limit:
        return repr(text)
    return f"{text[:limit]!r}... ({len(text)} characters)"


def _monomial_name(m):
    parts = [f"{v}^{e}" if e > 1 else v for v, e in zip("xyz", m[:3]) if e]
    parts += [f"{v}^{e}" if e > 1 else v for v, e in (m[3] if len(m) > 3 else ())]
    return "*".join(parts) or "the constant term"
