"""Infix expressions of the model format (docs/model-format.md, "Expressions").

A small tokeniser and recursive-descent parser build a tree of tuples; `compile_expr` turns a
tree into a Python closure that evaluates it against an environment. Scalars are Python or numpy
numbers, vectors numpy 3-vectors; points and bodies are opaque tokens that only the kinematic
functions accept. Written for the reference only: it shares nothing with src/model/.

Tree nodes:
  ("num", value) ("name", text) ("neg", a) ("bin", op, a, b) with op in + - * / ^
  ("cmp", op, a, b) with op in < <= > >= (only as the first argument of if)
  ("call", fname, [args])
"""

import re

import numpy as np


class ExprError(ValueError):
    """A syntax or type error in an expression, with the text it came from."""


_TOKEN = re.compile(r"""
    \s*(?:
      (?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
    | (?P<name>[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)
    | (?P<op><=|>=|[-+*/^(),<>])
    )""", re.X)


def tokenize(text):
    toks, pos = [], 0
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            raise ExprError(f"unexpected character {text[pos:].strip()[:1]!r} in {text!r}")
        pos = m.end()
        kind = m.lastgroup
        toks.append((kind, m.group(kind)))
    toks.append(("end", ""))
    return toks


SCALAR_FUNCS = {
    "sin": (1, np.sin), "cos": (1, np.cos), "tan": (1, np.tan), "asin": (1, np.arcsin),
    "acos": (1, np.arccos), "atan": (1, np.arctan), "atan2": (2, np.arctan2),
    "sqrt": (1, np.sqrt), "exp": (1, np.exp), "log": (1, np.log), "abs": (1, np.abs),
    "sign": (1, np.sign), "min": (2, min), "max": (2, max),
}
VECTOR_FUNCS = {"dot": 2, "cross": 2, "mag": 1}
KIN_FUNCS = {"pos": 1, "vel": 1, "angvel": 1}
# the mechanical energy of the whole model at the state (no arguments)
ENERGY_FUNCS = {"kinetic", "gravity_potential"}
ALL_FUNCS = set(SCALAR_FUNCS) | set(VECTOR_FUNCS) | set(KIN_FUNCS) | ENERGY_FUNCS | {"if"}


class _Parser:
    def __init__(self, text):
        self.text = text
        self.toks = tokenize(text)
        self.i = 0

    def peek(self):
        return self.toks[self.i]

    def take(self):
        t = self.toks[self.i]
        self.i += 1
        return t

    def expect(self, op):
        t = self.take()
        if t != ("op", op):
            raise ExprError(f"expected {op!r}, found {t[1] or 'end'!r} in {self.text!r}")

    def error(self, what):
        t = self.peek()
        raise ExprError(f"{what}, found {t[1] or 'end'!r} in {self.text!r}")

    # cond := add [cmp add]  (only where a condition is allowed)
    def cond(self):
        a = self.add()
        t = self.peek()
        if t[0] == "op" and t[1] in ("<", "<=", ">", ">="):
            self.take()
            return ("cmp", t[1], a, self.add())
        return a

    def add(self):
        a = self.mul()
        while self.peek() in (("op", "+"), ("op", "-")):
            op = self.take()[1]
            a = ("bin", op, a, self.mul())
        return a

    def mul(self):
        a = self.unary()
        while self.peek() in (("op", "*"), ("op", "/")):
            op = self.take()[1]
            a = ("bin", op, a, self.unary())
        return a

    # unary minus binds looser than ^ (-a^2 = -(a^2)); the exponent may itself be signed
    def unary(self):
        if self.peek() == ("op", "-"):
            self.take()
            return ("neg", self.unary())
        if self.peek() == ("op", "+"):
            self.take()
            return self.unary()
        return self.power()

    def power(self):
        a = self.primary()
        if self.peek() == ("op", "^"):
            self.take()
            return ("bin", "^", a, self.unary())  # right associative
        return a

    def primary(self):
        kind, text = self.take()
        if kind == "num":
            return ("num", float(text))
        if kind == "name":
            if self.peek() == ("op", "("):
                if text not in ALL_FUNCS:
                    raise ExprError(f"unknown function {text!r} in {self.text!r}")
                self.take()
                args = []
                if self.peek() != ("op", ")"):
                    while True:
                        first = text == "if" and not args
                        args.append(self.cond() if first else self.add())
                        if self.peek() == ("op", ","):
                            self.take()
                            continue
                        break
                self.expect(")")
                return ("call", text, args)
            return ("name", text)
        if (kind, text) == ("op", "("):
            a = self.add()
            self.expect(")")
            return a
        self.i -= 1
        self.error("expected a number, a name or '('")


def parse(text):
    """One expression (no top-level comma)."""
    p = _Parser(text)
    node = p.add()
    if p.peek()[0] != "end":
        p.error("unexpected text after the expression")
    return node


def parse_list(text, count=None):
    """A comma-separated list of expressions, e.g. cm="0, 0, -L"."""
    p = _Parser(text)
    items = [p.add()]
    while p.peek() == ("op", ","):
        p.take()
        items.append(p.add())
    if p.peek()[0] != "end":
        p.error("unexpected text after the list")
    if count is not None and len(items) != count:
        raise ExprError(f"expected {count} comma-separated values, found {len(items)} in {text!r}")
    return items


def names_in(node, acc=None):
    """Every name a tree mentions (not function names)."""
    acc = set() if acc is None else acc
    kind = node[0]
    if kind == "name":
        acc.add(node[1])
    elif kind == "neg":
        names_in(node[1], acc)
    elif kind in ("bin", "cmp"):
        names_in(node[2], acc)
        names_in(node[3], acc)
    elif kind == "call":
        for a in node[2]:
            names_in(a, acc)
    return acc


# --- evaluation -----------------------------------------------------------------------------

class Point:
    """A point argument of pos()/vel(): the body it is fixed in (-1 = N) and where."""

    def __init__(self, name, body, at):
        self.name, self.body, self.at = name, body, at


class BodyRef:
    """A body argument of angvel() (-1 = N)."""

    def __init__(self, name, body):
        self.name, self.body = name, body


def is_vec(x):
    return isinstance(x, np.ndarray)


def _scalar(x, what):
    if isinstance(x, (Point, BodyRef)) or is_vec(x) or isinstance(x, bool):
        raise ExprError(f"{what}: a scalar is needed")
    return x


def _vector(x, what):
    if not is_vec(x):
        raise ExprError(f"{what}: a vector is needed")
    return x


def _binop(op, a, b):
    if isinstance(a, (Point, BodyRef)) or isinstance(b, (Point, BodyRef)):
        raise ExprError(f"a point or body is only an argument of pos, vel or angvel (in {op})")
    va, vb = is_vec(a), is_vec(b)
    if op in "+-":
        if va != vb:
            raise ExprError(f"'{op}' between a scalar and a vector")
        return a + b if op == "+" else a - b
    if op == "*":
        if va and vb:
            raise ExprError("'*' between two vectors (use dot or cross)")
        return a * b
    if op == "/":
        if vb:
            raise ExprError("division by a vector")
        return a / b
    if op == "^":
        if va or vb:
            raise ExprError("'^' needs scalars")
        return a ** b
    raise ExprError(f"unknown operator {op}")


_CMP = {"<": lambda a, b: a < b, "<=": lambda a, b: a <= b,
        ">": lambda a, b: a > b, ">=": lambda a, b: a >= b}


def compile_expr(node):
    """A function env -> value. env.name(text) resolves names; env.pos/vel/angvel the kinematic
    functions of a Point/BodyRef."""
    kind = node[0]
    if kind == "num":
        v = node[1]
        return lambda env: v
    if kind == "name":
        text = node[1]
        return lambda env: env.name(text)
    if kind == "neg":
        f = compile_expr(node[1])

        def neg(env):
            x = f(env)
            if isinstance(x, (Point, BodyRef)):
                raise ExprError("a point or body cannot be negated")
            return -x
        return neg
    if kind == "bin":
        op, fa, fb = node[1], compile_expr(node[2]), compile_expr(node[3])
        return lambda env: _binop(op, fa(env), fb(env))
    if kind == "cmp":
        raise ExprError("a comparison is only allowed as the first argument of if()")
    if kind == "call":
        return _compile_call(node[1], node[2])
    raise ExprError(f"bad node {node!r}")


def _compile_call(fname, args):
    n = len(args)
    if fname == "if":
        if n != 3:
            raise ExprError("if() takes 3 arguments")
        c = args[0]
        if c[0] != "cmp":
            raise ExprError("the first argument of if() must be a comparison")
        cmp, fl, fr = _CMP[c[1]], compile_expr(c[2]), compile_expr(c[3])
        fa, fb = compile_expr(args[1]), compile_expr(args[2])

        def if_(env):
            l, r = _scalar(fl(env), "if condition"), _scalar(fr(env), "if condition")
            a = _scalar(fa(env), "if branch")  # both evaluated: both must be scalars
            b = _scalar(fb(env), "if branch")
            return a if cmp(l, r) else b
        return if_
    fs = [compile_expr(a) for a in args]
    if fname in SCALAR_FUNCS:
        arity, fn = SCALAR_FUNCS[fname]
        if n != arity:
            raise ExprError(f"{fname}() takes {arity} argument(s)")
        if arity == 1:
            f0 = fs[0]
            return lambda env: fn(_scalar(f0(env), fname))
        f0, f1 = fs
        return lambda env: fn(_scalar(f0(env), fname), _scalar(f1(env), fname))
    if fname in VECTOR_FUNCS:
        if n != VECTOR_FUNCS[fname]:
            raise ExprError(f"{fname}() takes {VECTOR_FUNCS[fname]} argument(s)")
        if fname == "dot":
            f0, f1 = fs
            return lambda env: _dot(_vector(f0(env), "dot"), _vector(f1(env), "dot"))
        if fname == "cross":
            f0, f1 = fs
            return lambda env: _cross(_vector(f0(env), "cross"), _vector(f1(env), "cross"))
        f0 = fs[0]
        return lambda env: _mag(_vector(f0(env), "mag"))
    if fname in ENERGY_FUNCS:
        if n != 0:
            raise ExprError(f"{fname}() takes no arguments")
        if fname == "kinetic":
            return lambda env: env.kinetic()
        return lambda env: env.gravity_potential()
    if fname in KIN_FUNCS:
        if n != 1:
            raise ExprError(f"{fname}() takes 1 argument")
        f0 = fs[0]
        if fname == "angvel":
            def angvel(env):
                b = f0(env)
                if not isinstance(b, BodyRef):
                    raise ExprError("angvel() takes a body")
                return env.angvel(b)
            return angvel

        def pointfn(env, _f=fname):
            p = f0(env)
            if not isinstance(p, Point):
                raise ExprError(f"{_f}() takes a point")
            return env.pos(p) if _f == "pos" else env.vel(p)
        return pointfn
    raise ExprError(f"unknown function {fname!r}")


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _mag(a):
    return np.sqrt(_dot(a, a))
