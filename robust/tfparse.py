"""Transfer functions written as text, e.g. ``"(0.01s+0.5)/(0.005s+1)"``.

The grammar is the one engineers write on paper: numbers (``2``, ``0.5``, ``1e-3``), the
variable ``s`` (or ``z`` for a discrete system), ``+ - * /``, powers ``^`` or ``**`` with an
integer exponent, parentheses, and implicit multiplication (``0.01s``, ``2(s+1)``,
``(s+1)(s+2)``)::

    expr  := term (("+" | "-") term)*
    term  := unary (("*" | "/") unary | <implicit> power)*
    unary := ("+" | "-") unary | power
    power := atom (("^" | "**") ["-"] integer)?
    atom  := number | variable | "(" expr ")"

The expression is evaluated exactly as a ratio of polynomials; no pole-zero cancellation is
attempted, so the result has the degrees the text has. A syntax error names the column and
repeats the text with a caret under the offending character.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import control
import numpy as np

from ilcbase.errors import ConfigError

__all__ = ["parse_tf"]

_NUMBER = re.compile(r"(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
_MAX_POWER = 64


@dataclass(frozen=True)
class _Token:
    kind: str  # "num", "var", "op", "(", ")", "end"
    text: str
    col: int  # 0-based position in the text


def parse_tf(text: str, dt: float | bool = 0.0, *, name: str = "transfer function") -> control.TransferFunction:
    """Parse a SISO transfer function written as text.

    Parameters
    ----------
    text : str
        The expression, in ``s`` for a continuous system (``dt == 0``) or in ``z`` for a
        discrete one, e.g. ``"(0.01s+0.5)/(0.005s+1)"`` or ``"0.2(z-0.9)/(z-0.5)"``.
    dt : float or True, optional
        Sample time; 0 (default) for continuous time.
    name : str, optional
        What the text is (used in error messages), e.g. ``"--w2"``.

    Returns
    -------
    TransferFunction
        Numerator and denominator as written (leading zero coefficients dropped).

    Raises
    ------
    ConfigError
        On a syntax error (message shows the column and a caret), an exponent that is not
        an integer, a division by the zero polynomial, or the wrong variable for ``dt``.
    """
    if not isinstance(text, str):
        raise ConfigError(f"{name}: expected a string, got {type(text).__name__}")
    if not (dt is True or (isinstance(dt, (int, float)) and np.isfinite(dt) and dt >= 0)):
        raise ConfigError(f"{name}: 'dt' must be 0 (continuous), a positive sample time or True, got {dt!r}")
    variable = "z" if dt is True or dt > 0 else "s"
    parser = _Parser(text, variable, name)
    num, den = parser.parse()
    return control.tf(num, den, dt)


class _Parser:
    """Recursive-descent evaluator; values are (numerator, denominator) coefficient arrays."""

    def __init__(self, text: str, variable: str, name: str):
        self.text = text
        self.variable = variable
        self.name = name
        self.tokens = self._tokenize()
        self.pos = 0

    # ----- errors and tokens -------------------------------------------------------------
    def error(self, message: str, col: int) -> ConfigError:
        caret = " " * col + "^"
        return ConfigError(f"{self.name} {self.text!r}, column {col + 1}: {message}\n  {self.text}\n  {caret}")

    def _tokenize(self) -> list[_Token]:
        tokens, i, text = [], 0, self.text
        while i < len(text):
            ch = text[i]
            if ch.isspace():
                i += 1
            elif ch.isdigit() or ch == ".":
                match = _NUMBER.match(text, i)
                if match is None:
                    raise self.error("malformed number", i)
                tokens.append(_Token("num", match.group(0), i))
                i = match.end()
            elif text.startswith("**", i):
                tokens.append(_Token("op", "^", i))
                i += 2
            elif ch in "+-*/^":
                tokens.append(_Token("op", ch, i))
                i += 1
            elif ch in "()":
                tokens.append(_Token(ch, ch, i))
                i += 1
            elif ch in "sz":
                if ch != self.variable:
                    hint = "pass dt=0 for a continuous system" if ch == "s" else "pass the sample time dt"
                    raise self.error(f"variable '{ch}' but the system is in '{self.variable}' ({hint})", i)
                tokens.append(_Token("var", ch, i))
                i += 1
            else:
                raise self.error(f"unexpected character {ch!r}; expected a number, '{self.variable}', "
                                 "an operator or a parenthesis", i)
        tokens.append(_Token("end", "", len(text)))
        return tokens

    def peek(self) -> _Token:
        return self.tokens[self.pos]

    def take(self) -> _Token:
        token = self.tokens[self.pos]
        self.pos += 1
        return token

    # ----- grammar -----------------------------------------------------------------------
    def parse(self) -> tuple[np.ndarray, np.ndarray]:
        if self.peek().kind == "end":
            raise self.error("empty expression", 0)
        value = self.expr()
        token = self.peek()
        if token.kind != "end":
            raise self.error(f"unexpected {token.text!r}; expected an operator or the end", token.col)
        num, den = (np.trim_zeros(np.atleast_1d(c), "f") for c in value)
        return (num if num.size else np.zeros(1)), den

    def expr(self):
        value = self.term()
        while self.peek().kind == "op" and self.peek().text in "+-":
            op = self.take()
            right = self.term()
            value = _add(value, right if op.text == "+" else _neg(right))
        return value

    def term(self):
        value = self.unary()
        while True:
            token = self.peek()
            if token.kind == "op" and token.text in "*/":
                self.take()
                right = self.unary()
                value = _mul(value, right) if token.text == "*" else self._div(value, right, token)
            elif token.kind in ("var", "("):
                value = _mul(value, self.power())
            elif token.kind == "num":
                raise self.error(f"number {token.text!r} directly after a factor; write '*' between them",
                                 token.col)
            else:
                return value

    def unary(self):
        token = self.peek()
        if token.kind == "op" and token.text in "+-":
            self.take()
            value = self.unary()
            return _neg(value) if token.text == "-" else value
        return self.power()

    def power(self):
        base = self.atom()
        token = self.peek()
        if not (token.kind == "op" and token.text == "^"):
            return base
        self.take()
        negative = self.peek().kind == "op" and self.peek().text == "-"
        if negative:
            self.take()
        exponent = self.take()
        if exponent.kind != "num" or not exponent.text.isdigit():
            raise self.error(f"exponent must be an integer, got {exponent.text or 'nothing'!r}", exponent.col)
        k = int(exponent.text)
        if k > _MAX_POWER:
            raise self.error(f"exponent {k} is larger than {_MAX_POWER}", exponent.col)
        num, den = base
        if negative:
            if not np.any(num):
                raise self.error("zero raised to a negative power", exponent.col)
            num, den = den, num
        return _polypow(num, k), _polypow(den, k)

    def atom(self):
        token = self.take()
        if token.kind == "num":
            return np.array([float(token.text)]), np.array([1.0])
        if token.kind == "var":
            return np.array([1.0, 0.0]), np.array([1.0])
        if token.kind == "(":
            value = self.expr()
            closing = self.take()
            if closing.kind != ")":
                raise self.error(f"expected ')' to close the '(' of column {token.col + 1}", closing.col)
            return value
        found = "the end" if token.kind == "end" else repr(token.text)
        raise self.error(f"expected a number, '{self.variable}' or '(', found {found}", token.col)

    def _div(self, left, right, token: _Token):
        if not np.any(right[0]):
            raise self.error("division by zero", token.col)
        return _mul(left, (right[1], right[0]))


def _polypow(p: np.ndarray, k: int) -> np.ndarray:
    out = np.array([1.0])
    for _ in range(k):
        out = np.polymul(out, p)
    return out


def _neg(value):
    return -value[0], value[1]


def _mul(a, b):
    return np.polymul(a[0], b[0]), np.polymul(a[1], b[1])


def _add(a, b):
    # Same denominator (the common case "s + 1", where both are 1): keep the degree low.
    if a[1].shape == b[1].shape and np.array_equal(a[1], b[1]):
        return np.polyadd(a[0], b[0]), a[1]
    return np.polyadd(np.polymul(a[0], b[1]), np.polymul(b[0], a[1])), np.polymul(a[1], b[1])
