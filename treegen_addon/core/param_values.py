"""The machinery behind core/params.py: what a parameter's value may be, and the checks.

core/params.py declares the parameters (``TreeGrowthProperties``, one field each, its
metadata saying default, unit, range, choices and section); this module reads that
metadata: a field's kind (``field_kind``), the coercion of a JSON value to it
(``coerce``), its range as people read it (``range_text``), the JSON round trip
(``json_dict``, ``values_from_json``), the rounding to single precision, and the checks:
each field against its own range and the relations between fields (``problems_of``). The
package imports these names from core.params, which re-exports them.
"""

from __future__ import annotations

import dataclasses
import math
import struct
from typing import Any

from .clip_list import parse_clip_list
from .numbers import value_text


class ParameterError(ValueError):
    """A parameter (or a preset / JSON document of parameters) is invalid.

    ``problems`` lists every message, each naming its field; ``str()`` joins them.
    """

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


def problems_of(p) -> list[str]:
    """Every invalid value of parameters ``p``: each field's range, then the relations."""
    return _range_problems(p) + _relation_problems(p)


def json_dict(p) -> dict:
    """Parameters ``p`` as a JSON-like dict: field name to value, vectors as lists."""
    out = {}
    for f in dataclasses.fields(p):
        v = getattr(p, f.name)
        out[f.name] = list(v) if isinstance(v, tuple) else v
    return out


def values_from_json(fields, data: Any) -> dict:
    """The values of a JSON-like dict for a dataclass with ``fields``, each coerced to its
    field's kind; unknown keys and wrong types are errors (all listed in one
    ParameterError), missing keys are left out."""
    if not isinstance(data, dict):
        raise ParameterError([f"parameters must be a JSON object, not {type(data).__name__}"])
    values, problems = coerced_values(fields, data)
    if problems:
        raise ParameterError(problems)
    return values


def coerced_values(fields, data: dict) -> tuple[dict, list]:
    """(the values of ``data`` that coerce to their field's kind, the problems of the
    others: unknown keys and wrong types), for callers that go on to check more."""
    known = {f.name: f for f in fields}
    problems = [f"{k}: unknown parameter" for k in data if k not in known]
    values = {}
    for name, value in data.items():
        if name not in known:
            continue
        try:
            values[name] = coerce(known[name], value)
        except ParameterError as err:
            problems.extend(err.problems)
    return values, problems


def single_precision_changes(p) -> dict:
    """Every real number of parameters ``p`` (floats and vectors) rounded to 32-bit float,
    by field name."""
    changes = {}
    for f in dataclasses.fields(p):
        kind = field_kind(f)
        value = getattr(p, f.name)
        if kind == "float":
            changes[f.name] = _f32(value)
        elif kind == "vector":
            changes[f.name] = tuple(_f32(c) for c in value)
    return changes


def _f32(x: float) -> float:
    return struct.unpack("f", struct.pack("f", float(x)))[0]


def field_kind(f: dataclasses.Field) -> str:
    """'bool', 'int', 'float', 'vector', 'choice' or 'str' - the shape of a parameter's value."""
    default = f.default
    if f.metadata.get("choices"):
        return "choice"
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int):
        return "int"
    if isinstance(default, float):
        return "float"
    if isinstance(default, tuple):
        return "vector"
    return "str"


def coerce(f: dataclasses.Field, value: Any):
    """Check a JSON value against a field's kind (no silent conversions but int -> float)."""
    kind = field_kind(f)
    name = f.name
    if kind == "bool":
        if isinstance(value, bool):
            return value
    elif kind == "int":
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
    elif kind == "float":
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif kind == "vector":
        if (isinstance(value, (list, tuple)) and len(value) == 3
                and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in value)):
            return tuple(float(c) for c in value)
        raise ParameterError([f"{name}: expected a list of 3 numbers, got {value!r}"])
    elif kind in ("str", "choice"):
        if isinstance(value, str):
            return value
    raise ParameterError([f"{name}: expected {kind}, got {type(value).__name__} {value!r}"])


def range_text(f) -> str:
    """A field's allowed range as people read it: "[0, 100]%", "[0, 100] m", "{a, b}" for a
    choice; "" if none."""
    if f.metadata.get("choices"):
        return "{" + ", ".join(f.metadata["choices"]) + "}"
    lo, hi, unit = f.metadata["min"], f.metadata["max"], f.metadata["unit"]
    if lo is None and hi is None:
        return ""
    suffix = "%" if unit == "%" else (f" {unit}" if unit else "")
    return f"[{lo}, {hi}]{suffix}"


def _range_problems(p) -> list[str]:
    problems = []
    for f in dataclasses.fields(p):
        value = getattr(p, f.name)
        kind = field_kind(f)
        if kind == "bool":
            if not isinstance(value, bool):
                problems.append(f"{f.name}: expected true or false, got {value!r}")
            continue
        if kind == "str":
            if not isinstance(value, str):
                problems.append(f"{f.name}: expected a string, got {value!r}")
            continue
        if kind == "choice":
            if value not in f.metadata["choices"]:
                problems.append(f"{f.name}: {value!r} is not one of "
                                f"{', '.join(f.metadata['choices'])}")
            continue
        comps = value if kind == "vector" else (value,)
        if kind == "vector" and (not isinstance(value, (tuple, list)) or len(value) != 3):
            problems.append(f"{f.name}: expected 3 numbers, got {value!r}")
            continue
        if kind == "int" and (isinstance(value, bool) or not isinstance(value, int)):
            problems.append(f"{f.name}: expected a whole number, got {value!r}")
            continue
        if not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in comps):
            problems.append(f"{f.name}: expected numbers, got {value!r}")
            continue
        if not all(math.isfinite(c) for c in comps):
            problems.append(f"{f.name}: must be finite, got {value!r}")
            continue
        lo, hi = f.metadata["min"], f.metadata["max"]
        if (lo is not None and min(comps) < lo) or (hi is not None and max(comps) > hi):
            problems.append(f"{f.name}: {value_text(value)} is outside the allowed range "
                            f"{range_text(f)}")
    return problems


def _length(v) -> float:
    return math.sqrt(sum(c * c for c in v))


def _relation_problems(p) -> list[str]:
    """Checks between fields; skipped for fields that already failed their own range."""
    problems = []
    t = value_text
    try:
        if p.min_split_iteration > p.max_split_iteration:
            problems.append(f"min_split_iteration ({t(p.min_split_iteration)}) must not "
                            f"exceed max_split_iteration ({t(p.max_split_iteration)})")
        if p.min_split_size > p.max_split_size:
            problems.append(f"min_split_size ({t(p.min_split_size)}) must not exceed "
                            f"max_split_size ({t(p.max_split_size)})")
        for group in ("segment", "split"):
            lo = getattr(p, f"{group}_deviation_min_cone")
            hi = getattr(p, f"{group}_deviation_max_cone")
            if lo > hi:
                problems.append(f"{group}_deviation_min_cone ({t(lo)}) must not exceed "
                                f"{group}_deviation_max_cone ({t(hi)})")
        if any(a > b for a, b in zip(p.frond_min_size, p.frond_max_size)):
            problems.append(f"frond_min_size {t(p.frond_min_size)} must not exceed "
                            f"frond_max_size {t(p.frond_max_size)} in any component")
        if p.root_dimensions[0] <= 0 or p.root_dimensions[1] <= 0 or p.root_dimensions[2] <= 0:
            problems.append(f"root_dimensions {t(p.root_dimensions)}: all three must be "
                            "greater than 0 m")
        if _length(p.initial_direction) < 1e-9:
            problems.append("initial_direction: must not be the zero vector")
        if p.segdev_growth_dir_weight > 0 and _length(p.growth_dir) < 1e-9:
            problems.append("growth_dir: must not be the zero vector while "
                            "segdev_growth_dir_weight is above 0")
        if 0 < p.max_bones < p.initial_branch_count:
            problems.append(f"max_bones ({t(p.max_bones)}) must be 0 (no limit) or at least "
                            f"initial_branch_count ({t(p.initial_branch_count)}): every trunk "
                            "keeps its root bone")
        if p.impostor and p.one_object_per_branch:
            problems.append("impostor: the impostor level of detail needs the single mesh; "
                            "switch one_object_per_branch off or impostor off")
        if p.lod > 0 and p.one_object_per_branch:
            problems.append("lod: levels of detail need the single mesh; switch "
                            "one_object_per_branch off or set lod to 0")
        try:
            parse_clip_list(p.animation_clips)
        except ValueError as error:
            problems.append(f"animation_clips {p.animation_clips!r}: {error}")
        w = p.wind_direction
        wl = _length(w)
        if wl < 1e-9:
            problems.append("wind_direction: must not be the zero vector")
        elif math.hypot(w[0], w[1]) / wl < 1e-6:
            problems.append(f"wind_direction {t(w)}: must not be vertical (parallel to up, "
                            "the sway axis up x wind would be undefined)")
        problems += _surroundings_problems(p)
    except (TypeError, IndexError):
        pass  # a type or length problem is already reported by _range_problems
    return problems


def _surroundings_problems(p) -> list[str]:
    problems = []
    if p.light and p.light_sky_weight > 0 and _length(p.light_sky_direction) < 1e-9:
        problems.append("light_sky_direction: must not be the zero vector while "
                        "light_sky_weight is above 0")
    if isinstance(p.grove_positions, str) and p.grove_positions.strip():
        try:
            _grove_places(p.grove_positions)
        except ValueError as err:
            problems.append(str(err))
    if p.grove_columns * p.grove_rows > 256:
        problems.append(f"grove_columns x grove_rows ({p.grove_columns * p.grove_rows}) must "
                        "not exceed 256 trees")
    pruned = p.pruned_branches if isinstance(p.pruned_branches, str) else ""
    for word in pruned.replace(",", " ").split():
        if not (word.isascii() and word.isdigit()):
            problems.append(f"pruned_branches: {word!r} is not a node number (expected "
                            "whole numbers >= 0 separated by commas)")
            break
    return problems


def _grove_places(text: str) -> list[tuple[float, float]]:
    """The x,y pairs of a grove_positions value ("0,0; 3,0.5"); ValueError names the field."""
    places = []
    for item in text.split(";"):
        if not item.strip():
            continue
        parts = item.split(",")
        try:
            x, y = (float(v) for v in parts)
        except ValueError:
            raise ValueError(f"grove_positions: {item.strip()!r} is not an x,y pair of "
                             "numbers (pairs are separated by ';')") from None
        if not (math.isfinite(x) and math.isfinite(y)) or max(abs(x), abs(y)) > 1e5:
            raise ValueError(f"grove_positions: {item.strip()!r} must be finite and within "
                             "100 km of the origin")
        places.append((x, y))
    if len(places) > 256:
        raise ValueError(f"grove_positions: {len(places)} places; a grove has at most 256 trees")
    return places
