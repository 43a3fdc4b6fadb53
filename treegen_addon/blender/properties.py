"""Blender properties generated from the TreeGrowthProperties dataclass.

The same annotations serve the operator (its redo panel) and the PropertyGroup stored on a
tree's armature object (``ob.treegen``), so a parameter is declared once, in core/params.py.
"""

from __future__ import annotations

import dataclasses
import json
from contextlib import contextmanager

import bpy

from ..core.params import TreeGrowthProperties, field_infos, field_kind
from . import surroundings


def _label(f) -> str:
    return f.metadata.get("label") or f.name.replace("_", " ").title()


def _description(f) -> str:
    meta = f.metadata
    text = meta["doc"]
    if meta.get("unit"):
        text += f" ({meta['unit']})"
    if meta.get("seed_name"):
        text += f". Seed: {meta['seed_name']}"
    return text


def _bounds(f, cast):
    out = {}
    if f.metadata.get("min") is not None:
        out["min"] = cast(f.metadata["min"])
    if f.metadata.get("max") is not None:
        out["max"] = cast(f.metadata["max"])
    return out


def blender_property(f, update=None):
    """The bpy.props definition of one dataclass field; ``update(holder, context)``, when
    given, runs after each change of the value."""
    kind = field_kind(f)
    common = {"name": _label(f), "description": _description(f)}
    if update is not None:
        common["update"] = update
    unit = f.metadata.get("unit")
    if kind == "bool":
        return bpy.props.BoolProperty(default=f.default, **common)
    if kind == "int":
        return bpy.props.IntProperty(default=f.default, **_bounds(f, int), **common)
    if kind == "float":
        extra = {}
        if unit == "m":
            extra = {"subtype": 'DISTANCE', "unit": 'LENGTH'}
        elif unit == "%":
            extra = {"subtype": 'PERCENTAGE'}
        elif unit == "s":
            extra = {"unit": 'TIME_ABSOLUTE'}
        return bpy.props.FloatProperty(default=f.default, precision=3, **_bounds(f, float),
                                       **extra, **common)
    if kind == "vector":
        subtype = 'XYZ_LENGTH' if unit == "m" else 'XYZ'
        return bpy.props.FloatVectorProperty(default=f.default, size=3, subtype=subtype,
                                             **_bounds(f, float), **common)
    if kind == "choice":
        items = [(c, c.replace("_", " ").title(), "") for c in f.metadata["choices"]]
        return bpy.props.EnumProperty(items=items, default=f.default, **common)
    return bpy.props.StringProperty(default=f.default, subtype='FILE_PATH', **common)


def parameter_annotations(update=None) -> dict:
    """bpy.props for every parameter; ``update(name)``, when given, makes the update
    callback of the parameter ``name`` (the PropertyGroup's; the operator has none)."""
    return {f.name: blender_property(f, None if update is None else update(f.name))
            for f in field_infos()}


def params_from(holder) -> TreeGrowthProperties:
    """Read the parameters from an operator or a PropertyGroup carrying the annotations."""
    source = _direct(holder)
    values = {}
    for f in field_infos():
        value = getattr(source, f.name)
        if field_kind(f) == "vector":
            value = tuple(float(c) for c in value)
        values[f.name] = value
    return TreeGrowthProperties(**values)


def params_into(holder, params: TreeGrowthProperties):
    """Write all parameters; TreeGen's own writes are not edits (see updates_muted)."""
    target = _direct(holder)
    with updates_muted():
        for f in dataclasses.fields(params):
            setattr(target, f.name, getattr(params, f.name))


def _direct(holder):
    """What holds ``holder``'s property values: an operator's properties struct (its own
    attribute reads and writes go through bpy's Operator.__getattribute__ and __setattr__,
    which look each name up among its properties in Python, ~5 us a parameter: about 1 ms
    of every Add Tree), else the holder itself. The same values either way."""
    return holder.properties if isinstance(holder, bpy.types.Operator) else holder


# A parameter edit on a tree's PropertyGroup calls ``_listener(settings, context, name)``
# (ui.live sets it while registered) unless TreeGen itself is writing the values.
_listener = None
_muted = 0


def set_parameter_listener(listener):
    global _listener
    _listener = listener


@contextmanager
def updates_muted():
    """Writes inside this block (presets, New Seed, the seed a build picked) do not count as
    edits: no listener call, so no rebuild from within a rebuild."""
    global _muted
    _muted += 1
    try:
        yield
    finally:
        _muted -= 1


def _settings_update(name):
    def update(settings, context):
        if _listener is not None and not _muted:
            _listener(settings, context, name)
    return update


class TreeGenSettings(bpy.types.PropertyGroup):
    """A tree's parameters and state, on its armature object."""

    __annotations__ = {
        **parameter_annotations(update=_settings_update),
        "auto_regenerate": bpy.props.BoolProperty(
            name="Auto-Regenerate", default=True,
            description="Regrow the tree whenever one of its parameters changes in the "
                        "sidebar (slow trees once the value settles). Off: only Regenerate "
                        "rebuilds"),
        "is_tree": bpy.props.BoolProperty(
            name="Is TreeGen Tree", default=False,
            description="This armature is a TreeGen tree that can be regenerated"),
        "stats_json": bpy.props.StringProperty(
            name="Statistics", default="{}",
            description="Counts and build time of the last build (JSON)"),
        "last_error": bpy.props.StringProperty(
            name="Last Error", default="",
            description="Why the last regenerate failed (the previous tree was kept)"),
    }

    def stats(self) -> dict:
        try:
            return json.loads(self.stats_json)
        except ValueError:
            return {}


classes = (TreeGenSettings,)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Object.treegen = bpy.props.PointerProperty(type=TreeGenSettings)
    surroundings.register()   # the scene's obstacle collection and grove object


def unregister():
    surroundings.unregister()
    del bpy.types.Object.treegen
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
