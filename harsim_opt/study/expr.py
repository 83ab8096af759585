"""Design-variable references in a study's scenario template.

A number anywhere in ``[scenario]`` may be written as a string that names design
variables, ``"${table_height}"``, or a simple arithmetic expression of them,
``"${table_height} - 0.02"``, ``"max(0, ${seat_height} - 0.40) * 2"``. Allowed: numbers,
``${name}`` references, ``+ - * /``, unary minus, parentheses and the functions
``min(a, b, ...)``, ``max(a, b, ...)`` and ``abs(x)``. References are the
study's variables and the person's body dimensions, ``${person.elbow_height}`` (m; every
name of :class:`harsim_opt.anthropometry.Dimensions`, plus ``person.mass_kg``).

A string that is exactly one reference (``"${strategy}"``) is replaced by the variable's
value as it is, so a categorical variable may supply a string. ``$${`` writes a literal
``${``. Expressions are parsed with :mod:`ast` and walked over a whitelist of node types;
nothing is ever passed to ``eval``.
"""

from __future__ import annotations

import ast
import operator
import re
from collections.abc import Mapping

from ..errors import InputError

_REF = re.compile(r"(?<!\$)\$\{\s*([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)?)\s*\}")
_ONLY_REF = re.compile(r"^\s*\$\{\s*([A-Za-z_][A-Za-z0-9_.]*)\s*\}\s*$")
_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
        ast.Div: operator.truediv}
_FUNCTIONS = {"min": min, "max": max, "abs": abs}
ALLOWED = ("numbers, ${name} references, + - * /, unary minus, parentheses, min(), max(), "
           "abs(), e.g. \"${table_height} - 0.02\"")


def is_expression(value: object) -> bool:
    """True if ``value`` is a string holding at least one ``${...}`` reference."""
    return isinstance(value, str) and _REF.search(value) is not None


def references(value: str) -> list[str]:
    """Names referenced by an expression string, in order of appearance."""
    return _REF.findall(value)


def evaluate(text: str, values: Mapping[str, object], field: str = "expression"):
    """Value of an expression string given the referenced ``values``.

    Raises
    ------
    InputError
        The text is not an allowed expression, names an unknown reference, or uses a
        non-numeric value in arithmetic (or divides by zero).
    """
    only = _ONLY_REF.match(text)
    if only:
        name = only.group(1)
        if name not in values:
            raise InputError(field, text, f"unknown reference ${{{name}}}; known: "
                                          f"{', '.join(sorted(values)) or 'none'}")
        return values[name]
    names: dict[str, str] = {}

    def placeholder(m: re.Match) -> str:
        key = f"_v{len(names)}"
        names[key] = m.group(1)
        return key

    source = _REF.sub(placeholder, text).replace("$${", "${")
    try:
        tree = ast.parse(source.strip(), mode="eval")
    except SyntaxError:
        raise InputError(field, text, f"not an expression; allowed: {ALLOWED}") from None
    except (RecursionError, MemoryError):
        raise InputError(field, f"{text[:60]}...", "is nested too deeply to read") from None

    def walk(node):
        if isinstance(node, ast.Expression):
            return walk(node.body)
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return node.value
        if isinstance(node, ast.Name) and node.id in names:
            ref = names[node.id]
            if ref not in values:
                raise InputError(field, text, f"unknown reference ${{{ref}}}; known: "
                                              f"{', '.join(sorted(values)) or 'none'}")
            v = values[ref]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(field, text, f"${{{ref}}} = {v!r} is not a number and "
                                              "cannot be used in arithmetic")
            return v
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                and node.func.id in _FUNCTIONS and not node.keywords and node.args
                and (node.func.id != "abs" or len(node.args) == 1)):
            return _FUNCTIONS[node.func.id](*(walk(a) for a in node.args))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = walk(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            left, right = walk(node.left), walk(node.right)
            if isinstance(node.op, ast.Div) and right == 0:
                raise InputError(field, text, "divides by zero")
            return _OPS[type(node.op)](left, right)
        raise InputError(field, text, f"not an allowed expression; allowed: {ALLOWED}")

    try:
        return float(walk(tree))
    except RecursionError:
        raise InputError(field, f"{text[:60]}...", "is nested too deeply to evaluate") from None
