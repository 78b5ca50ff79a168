"""Numbers as probe prints them: shortest exact decimals, vectors, JSON-ready values."""

from __future__ import annotations

import math

import numpy as np

from x3dtrace.model.nodes import Node


def num(x: float, digits: int = 6) -> str:
    """A number for reading: ``digits`` significant digits, no ``-0``."""
    x = float(x)
    if x == 0:
        return "0"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.{digits}g}"


def vec(v, digits: int = 6) -> str:
    return "(" + ", ".join(num(c, digits) for c in np.asarray(v).ravel()) + ")"


def format_value(value, digits: int = 17) -> str:
    """A field value as X3D writes it: ``0 0 0``, ``TRUE``, ``"text"``, ``NULL``.

    Numbers get up to 17 significant digits (enough to read a float64 back
    exactly), without trailing zeros.
    """
    if value is None:
        return "NULL"
    if isinstance(value, (bool, np.bool_)):
        return "TRUE" if value else "FALSE"
    if isinstance(value, Node):
        return value.label()
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (int, float, np.integer, np.floating)):
        return _exact(value, digits)
    if isinstance(value, np.ndarray):
        if value.ndim <= 1:
            return " ".join(_exact(v, digits) for v in value)
        return ", ".join(" ".join(_exact(v, digits) for v in row) for row in value)
    if isinstance(value, tuple):
        if len(value) == 4 and isinstance(value[3], np.ndarray):          # SFImage
            w, h, c, pixels = value
            return " ".join([str(w), str(h), str(c)] + [hex(int(p)) for p in pixels])
        return "[" + ", ".join(format_value(v, digits) for v in value) + "]"
    return str(value)


def _exact(x, digits: int) -> str:
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    x = float(x)
    if x == 0:
        return "0"
    return f"{x:.{digits}g}" if digits < 17 else repr(x).removesuffix(".0")


def value_json(value):
    if isinstance(value, Node):
        return value.label()
    if isinstance(value, tuple) and len(value) == 4 and isinstance(value[3], np.ndarray):
        return list(value[:3]) + [value[3].tolist()]
    if isinstance(value, tuple):
        return [value_json(v) for v in value]
    return value


def jsonable(obj):
    """Lists, floats and ints for ``json.dumps``; non-finite floats become None (null)."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) + 0.0 if math.isfinite(obj) else None     # + 0.0: no -0.0
    if isinstance(obj, Node):
        return obj.label()
    return obj
