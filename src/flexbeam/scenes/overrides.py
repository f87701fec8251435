"""``--set key=value``: values (:func:`parse_value`, arithmetic allowed) and dotted/indexed keys.

Part of :mod:`flexbeam.scenes` (its docstring has the scene format and the conventions).
"""

from __future__ import annotations

import ast
import math
import operator
import re
import tomllib
from typing import Any, Iterable, Mapping


from flexbeam.scenes.checks import _is_real, _scene_error

# ============================================================================================
# --set values and keys
# ============================================================================================
_BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}
_UNOPS = {ast.UAdd: operator.pos, ast.USub: operator.neg}
_NAMES = {"pi": math.pi, "e": math.e, "inf": math.inf}


def _eval_expr(node: ast.AST) -> float:
    if isinstance(node, ast.Expression):
        return _eval_expr(node.body)
    if isinstance(node, ast.Constant) and _is_real(node.value):
        return float(node.value)
    if isinstance(node, ast.Name) and node.id in _NAMES:
        return _NAMES[node.id]
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        return _BINOPS[type(node.op)](_eval_expr(node.left), _eval_expr(node.right))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNOPS:
        return _UNOPS[type(node.op)](_eval_expr(node.operand))
    raise ValueError("not an arithmetic expression")


def parse_value(text: str) -> Any:
    """Parse a ``--set`` value: a TOML literal, arithmetic with pi/e, or else the bare string."""
    s = text.strip()
    if not s:
        return s
    try:
        return tomllib.loads(f"v = {s}")["v"]
    except tomllib.TOMLDecodeError:
        pass
    try:
        value = _eval_expr(ast.parse(s, mode="eval"))
    except (SyntaxError, ValueError, TypeError, ZeroDivisionError, OverflowError, RecursionError):
        return s
    return value


def parse_set_options(items: Iterable[str]) -> dict[str, str]:
    """Split ``--set`` strings ``key=value`` into a dict (later keys win)."""
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = str(item).partition("=")
        key = key.strip()
        if not sep or not key:
            raise _scene_error(f"--set {item!r} is not allowed: expected key=value "
                               "(e.g. --set fac=1.2, --set beam.mass=700, --set load[1].fy.t1=4)",
                               "--set", item)
        _split_key(key, item)  # syntax check
        out[key] = value.strip()
    return out


def _overrides_mapping(overrides: Mapping[str, Any] | Iterable[str] | None) -> dict[str, Any]:
    if overrides is None:
        return {}
    if isinstance(overrides, Mapping):
        return dict(overrides)
    if isinstance(overrides, str):
        return dict(parse_set_options([overrides]))
    return dict(parse_set_options(overrides))


_SEG_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\s*[0-9]+\s*\])*)$")


def _split_key(key: str, original: str | None = None) -> list[str | int]:
    """'load[2].fy.t1' or 'load.2.fy.t1' -> ['load', 2, 'fy', 't1'] (indices 1-based)."""
    parts: list[str | int] = []
    for seg in key.strip().split("."):
        seg = seg.strip()
        if seg.isdigit():
            parts.append(int(seg))
            continue
        m = _SEG_RE.match(seg)
        if not m:
            raise _scene_error(
                f"--set {original or key!r} is not allowed: {key!r} is not a key path (use "
                "dotted names with 1-based [index] for arrays, e.g. load[2].fy.t1)", "--set", key)
        parts.append(m.group(1))
        parts.extend(int(i.strip()) for i in re.findall(r"\[\s*([0-9]+)\s*\]", m.group(2)))
    if any(isinstance(p, int) and p < 1 for p in parts):
        raise _scene_error(f"--set {original or key!r} is not allowed: array indices start at 1",
                           "--set", key)
    if isinstance(parts[0], int):
        raise _scene_error(f"--set {original or key!r} is not allowed: a key path must start "
                           "with a name", "--set", key)
    return parts


def _join(parts: Iterable[str | int]) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def _apply_override(doc: dict, key: str, value: Any, source: str) -> str:
    parts = _split_key(key)
    node: Any = doc
    for i, part in enumerate(parts[:-1]):
        nxt = parts[i + 1]
        here = _join(parts[: i + 1])
        if isinstance(part, int):
            if not isinstance(node, list) or not 1 <= part <= len(node):
                count = len(node) if isinstance(node, list) else 0
                raise _scene_error(f"--set {key}: {here} does not exist in {source} (it has "
                                   f"{count} entr{'y' if count == 1 else 'ies'})", here, value)
            node = node[part - 1]
        else:
            if not isinstance(node, dict):
                raise _scene_error(f"--set {key}: {_join(parts[:i]) or 'the document'} is not a "
                                   "table", here, value)
            if part not in node:
                if isinstance(nxt, int):
                    raise _scene_error(f"--set {key}: {source} has no {part!r} array", here, value)
                node[part] = {}
            node = node[part]
    last = parts[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or not 1 <= last <= len(node):
            raise _scene_error(f"--set {key}: {_join(parts)} does not exist in {source}",
                               _join(parts), value)
        node[last - 1] = value
    else:
        if not isinstance(node, dict):
            raise _scene_error(f"--set {key}: {_join(parts[:-1])} is not a table", _join(parts),
                               value)
        node[last] = value
    return _join(parts)
