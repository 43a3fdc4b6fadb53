"""Reading option values: a --set value by its field's kind, the --set list, and seed lists
such as ``1,2,5-9``. Every problem is a UsageError naming the option."""

from __future__ import annotations

import difflib

from ..core.params import field_kind
from .common import (FALSE_WORDS, KIND_TEXT, MAX_TREES, PROG, TRUE_WORDS, UsageError,
                     fields_by_name)


def parse_value(f, text: str):
    """A --set value as the field's kind wants it (JSON-like: vectors as lists)."""
    kind = field_kind(f)
    raw = text.strip()
    try:
        if kind == "bool":
            word = raw.lower()
            if word in TRUE_WORDS:
                return True
            if word in FALSE_WORDS:
                return False
            raise ValueError
        if kind == "int":
            return int(raw, 10)
        if kind == "float":
            return float(raw)
        if kind == "vector":
            parts = [p.strip() for p in raw.split(",")]
            if len(parts) != 3:
                raise ValueError
            return [float(p) for p in parts]
        return text
    except ValueError:
        raise UsageError(f"--set {f.name}={text}: expected {KIND_TEXT[kind]}") from None


def parse_overrides(items) -> dict:
    fields = fields_by_name()
    values, problems = {}, []
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            problems.append(f"--set {item!r}: expected FIELD=VALUE")
            continue
        if name not in fields:
            close = difflib.get_close_matches(name, list(fields), n=3)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            problems.append(f"--set {name}: unknown parameter{hint}; `{PROG} params` lists "
                            "them")
            continue
        try:
            values[name] = parse_value(fields[name], text)
        except UsageError as err:
            problems.extend(err.problems)
    if problems:
        raise UsageError(problems)
    return values


def parse_seed_list(text: str) -> list[int]:
    """'1,2,5-9' -> [1, 2, 5, 6, 7, 8, 9]."""
    seeds, problems = [], []
    for item in text.split(","):
        item = item.strip()
        lo, sep, hi = item.partition("-")
        try:
            if sep:
                a, b = int(lo, 10), int(hi, 10)
                if a > b:
                    problems.append(f"--seeds: range {item!r} runs backwards")
                    continue
                if b - a >= MAX_TREES:
                    problems.append(f"--seeds: range {item!r} has more than {MAX_TREES} seeds")
                    continue
                seeds.extend(range(a, b + 1))
            else:
                seeds.append(int(item, 10))
        except ValueError:
            problems.append(f"--seeds: {item!r} is not a seed or a range A-B")
    if problems:
        raise UsageError(problems)
    if not seeds:
        raise UsageError("--seeds: no seeds given")
    return seeds



def seed_list_text(seeds) -> str:
    """[1, 2, 3, 5, 7, 8] -> '1-3,5,7-8' (the reverse of parse_seed_list; order kept)."""
    parts, start, prev = [], None, None
    for seed in seeds:
        if start is not None and seed == prev + 1:
            prev = seed
            continue
        if start is not None:
            parts.append(str(start) if start == prev else f"{start}-{prev}")
        start = prev = seed
    if start is not None:
        parts.append(str(start) if start == prev else f"{start}-{prev}")
    return ",".join(parts)
