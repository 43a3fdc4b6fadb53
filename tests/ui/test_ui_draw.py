"""The redo panel and the N-panel draw every parameter, in its section, without errors.

Headless Blender has no UI to draw into, so the draw functions get a recording layout that
checks every property and operator they name exists."""

import types

import bpy

from treegen_addon.core.params import SECTIONS, field_infos
from treegen_addon.ui import operators, panels


class RecordingLayout:
    """Enough of bpy.types.UILayout for our draw code; records what is drawn."""

    def __init__(self, log, open_panels=True):
        self.log = log
        self.open_panels = open_panels
        self.use_property_split = False
        self.use_property_decorate = True
        self.alert = False

    def _child(self):
        return RecordingLayout(self.log, self.open_panels)

    def prop(self, holder, name, **kw):
        assert hasattr(holder, name), name
        self.log.append(("prop", name))

    def label(self, text="", **kw):
        self.log.append(("label", text))

    def operator(self, idname, **kw):
        module, name = idname.split(".")
        assert hasattr(getattr(bpy.ops, module), name), idname
        self.log.append(("operator", idname))
        # The operator's properties, as the button will call it (recorded as they are set).
        button = types.SimpleNamespace(**kw)
        self.log.append(("button", button))
        return button

    def operator_menu_enum(self, idname, prop, **kw):
        self.operator(idname)

    def panel(self, idname, default_closed=False):
        self.log.append(("panel", idname))
        return self._child(), (self._child() if self.open_panels else None)

    def row(self, **kw):
        return self._child()

    column = box = row

    def separator(self, **kw):
        pass


class Holder:
    """Stands in for the operator or panel instance a draw method gets as ``self``: its
    layout, the class's own helpers, and (for an operator) its properties."""

    def __init__(self, cls, layout, properties=None):
        self.cls, self.layout, self.properties = cls, layout, properties

    def __getattr__(self, name):
        if self.properties is not None and hasattr(self.properties, name):
            return getattr(self.properties, name)
        return getattr(self.cls, name)


def drawn_props(log):
    return [name for kind, name in log if kind == "prop"]


def test_redo_panel_draws_every_parameter_in_sections(scene):
    assert bpy.ops.object.treegen_add(seed=2) == {'FINISHED'}
    log = []
    cls = operators.OBJECT_OT_treegen_add
    props = bpy.context.window_manager.operator_properties_last("object.treegen_add")
    cls.draw(Holder(cls, RecordingLayout(log), props), bpy.context)
    assert drawn_props(log) == ["preset"] + [f.name for s in SECTIONS for f in field_infos()
                                             if f.metadata["section"] == s]
    assert [name for kind, name in log if kind == "panel"] == [f"treegen_add_{s}"
                                                              for s in SECTIONS]


def test_n_panel_draws_the_active_tree(scene):
    assert bpy.ops.object.treegen_add(seed=2) == {'FINISHED'}
    log = []
    cls = panels.VIEW3D_PT_treegen
    cls.draw(Holder(cls, RecordingLayout(log)), bpy.context)
    ops = {name for kind, name in log if kind == "operator"}
    assert {"object.treegen_regenerate", "object.treegen_new_seed",
            "object.treegen_convert_plain", "object.treegen_load_preset",
            "object.treegen_save_preset", "object.treegen_delete_preset",
            "object.treegen_mark_asset"} <= ops
    labels = [text for kind, text in log if kind == "label"]
    stats = bpy.context.active_object.treegen.stats()
    assert f"Bones: {stats['bones']}" in labels
    assert any(text.startswith("Build time:") for text in labels)
    assert set(f.name for f in field_infos()) <= set(drawn_props(log))


def test_n_panel_offers_add_tree_without_a_tree(scene):
    log = []
    cls = panels.VIEW3D_PT_treegen
    cls.draw(Holder(cls, RecordingLayout(log)), bpy.context)
    assert ("operator", "object.treegen_add") in log
    # No tree parameters; only the scene's surroundings to pick before adding one.
    assert set(drawn_props(log)) == {"treegen_obstacles", "treegen_grove_object"}


def test_n_panel_shows_auto_regenerate_and_a_pending_rebuild(scene, monkeypatch):
    from treegen_addon.ui import live
    assert bpy.ops.object.treegen_add(seed=2) == {'FINISHED'}
    arm_ob = bpy.context.active_object
    cls = panels.VIEW3D_PT_treegen

    def labels():
        log = []
        cls.draw(Holder(cls, RecordingLayout(log)), bpy.context)
        assert "auto_regenerate" in drawn_props(log)
        return [text for kind, text in log if kind == "label"]

    assert not any(text.startswith("Rebuild pending") for text in labels())
    monkeypatch.setattr(live, "DEFAULT_THRESHOLD_SECONDS", 0.0)  # a slow tree
    try:
        arm_ob.treegen.max_iteration_count = 12
        assert "Rebuild pending (Max Iteration Count)" in labels()
        live.tick(now=live.clock() + live.SETTLE_SECONDS + 1)
        assert not any(text.startswith("Rebuild pending") for text in labels())
    finally:
        live.cancel_all()


def test_n_panel_switches_between_a_trees_clips(scene):
    assert bpy.ops.object.treegen_add(seed=2, animation_clips="calm,storm,grow") == {'FINISHED'}
    log = []
    cls = panels.VIEW3D_PT_treegen
    cls.draw(Holder(cls, RecordingLayout(log)), bpy.context)
    buttons = [b for kind, b in log if kind == "button" and hasattr(b, "clip")]
    assert [(b.text, b.clip, b.depress) for b in buttons] == [
        ("Calm", "calm", True), ("Storm", "storm", False), ("Grow", "grow", False)]
    assert bpy.ops.object.treegen_set_clip(clip=buttons[1].clip) == {'FINISHED'}
    log.clear()
    cls.draw(Holder(cls, RecordingLayout(log)), bpy.context)
    assert [b.depress for kind, b in log if kind == "button" and hasattr(b, "clip")] == [
        False, True, False]


def test_n_panel_draws_no_clip_switch_for_one_clip(scene):
    assert bpy.ops.object.treegen_add(seed=2) == {'FINISHED'}
    log = []
    cls = panels.VIEW3D_PT_treegen
    cls.draw(Holder(cls, RecordingLayout(log)), bpy.context)
    assert not [b for kind, b in log if kind == "button" and hasattr(b, "clip")]
