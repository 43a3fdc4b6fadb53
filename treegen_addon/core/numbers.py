"""How a parameter value is printed: the one formatter of messages, listings and manifests.

A tree is grown from single-precision parameters (``TreeGrowthProperties.single_precision``,
and Blender properties are 32-bit), so a value such as ``min_split_size = 0.08`` reaches
error messages as ``0.07999999821186066``. ``number_text`` prints the shortest decimal that
reads back to the same 32-bit float (``0.08``): the value as the user typed it, and enough
to grow the same tree again. Integers print as they are.

    number_text(0.07999999821186066) == "0.08"      number_text(2.0) == "2"
    value_text((0.2, 0.2, 0.26)) == "(0.2, 0.2, 0.26)"
    json_value(0.07999999821186066) == 0.08         (a JSON number: manifests, records)

No bpy here (core).
"""

from __future__ import annotations

import math

import numpy as np

F32_MAX = float(np.finfo(np.float32).max)


def number_text(x) -> str:
    """An int as it is; a float as the shortest decimal that reads back to the same
    32-bit float (``repr`` for values beyond float32's range, ``inf`` and ``nan``)."""
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
        return repr(x)
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    x = float(x)
    if not math.isfinite(x) or abs(x) > F32_MAX:
        return repr(x)
    f = np.float32(x)
    if f == 0 or 1e-4 <= abs(f) < 1e16:
        return np.format_float_positional(f, unique=True, trim="-")
    return np.format_float_scientific(f, unique=True, trim="-")


def value_text(v) -> str:
    """Any parameter value as messages print it: numbers by :func:`number_text`, vectors
    as ``(x, y, z)``, booleans as ``true``/``false``, text quoted."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (tuple, list)):
        return "(" + ", ".join(value_text(c) for c in v) + ")"
    if isinstance(v, str):
        return repr(v)
    return number_text(v)


def json_value(v):
    """A parameter value for JSON: floats as the number :func:`number_text` prints (so the
    document shows ``0.08``), vectors as lists; everything else unchanged."""
    if isinstance(v, bool):
        return v
    if isinstance(v, float):
        text = number_text(v)
        try:
            return float(text)
        except ValueError:
            return v
    if isinstance(v, (tuple, list)):
        return [json_value(c) for c in v]
    return v


def json_params(params: dict) -> dict:
    """A ``to_dict()`` of parameters with every value through :func:`json_value`."""
    return {k: json_value(v) for k, v in params.items()}
