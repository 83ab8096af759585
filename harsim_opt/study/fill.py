"""Filling a study's scenario template for one design: categorical ``when`` patches
deep-merged, then every ``${...}`` expression (:mod:`harsim_opt.study.expr`) replaced by
its value.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

from . import expr

if TYPE_CHECKING:
    from .model import Variable


def deep_merge(base: dict, patch: Mapping) -> dict:
    """``base`` updated by ``patch`` in place: tables merge, arrays of tables append,
    anything else is replaced. Returns ``base``."""
    for k, v in patch.items():
        if isinstance(v, Mapping) and isinstance(base.get(k), dict):
            deep_merge(base[k], v)
        elif (isinstance(v, list) and v and all(isinstance(x, Mapping) for x in v)
              and isinstance(base.get(k), list)):
            base[k] = base[k] + copy.deepcopy(v)
        else:
            base[k] = copy.deepcopy(v)
    return base


def _substitute(node, values: Mapping, where: str):
    if isinstance(node, dict):
        return {k: _substitute(v, values, f"{where}.{k}") for k, v in node.items()}
    if isinstance(node, list):
        return [_substitute(v, values, f"{where}[{i}]") for i, v in enumerate(node)]
    if expr.is_expression(node):
        return expr.evaluate(node, values, where)
    return node


def fill_template(template: Mapping, variables: Sequence[Variable], design: Mapping,
                  refs: Mapping) -> dict:
    """Scenario data of one design: categorical patches merged, then every ``${...}``
    replaced by its value (``design`` by variable name, ``refs`` the ``person.*``
    values)."""
    data = copy.deepcopy(dict(template))
    for v in variables:
        if v.kind == "categorical" and v.when:
            patch = v.when.get(value_key(design[v.name]))
            if patch:
                deep_merge(data, patch)
    values = {**refs, **{v.name: design[v.name] for v in variables}}
    return _substitute(data, values, "scenario")


def value_key(value) -> str:
    """TOML table key of a categorical value (keys are strings)."""
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value).lower() if isinstance(value, bool) else str(value)


def walk_refs(node, where: str, out: list):
    """Append ``(field, text, referenced names)`` to ``out`` for every expression in
    ``node`` (``where`` names ``node``'s field)."""
    if isinstance(node, dict):
        for k, v in node.items():
            walk_refs(v, f"{where}.{k}", out)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            walk_refs(v, f"{where}[{i}]", out)
    elif expr.is_expression(node):
        out.append((where, node, expr.references(node)))

