"""The N-panel: a ``Tree`` tab in the 3D viewport sidebar for the active tree."""

from __future__ import annotations

import bpy

from ..blender import build, clip_tracks
from ..core.clip_list import clip_title
from . import live
from .operators import draw_parameter_sections, needs_more_bounces

STAT_ROWS = (("Nodes", "nodes"), ("Branches", "branches"), ("Bones", "bones"),
             ("Vertices", "vertices"), ("Triangles", "triangles"), ("Fronds", "fronds"))


class VIEW3D_PT_treegen(bpy.types.Panel):
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "Tree"
    bl_label = "TreeGen"

    def draw(self, context):
        layout = self.layout
        ob = context.active_object
        if not build.is_tree(ob):
            layout.label(text="Select a TreeGen tree, or add one:")
            layout.operator("object.treegen_add", text="Add Tree", icon='ADD')
            self._draw_surroundings(layout, context)
            return
        settings = ob.treegen
        row = layout.row(align=True)
        row.operator("object.treegen_regenerate", text="Regenerate", icon='FILE_REFRESH')
        row.operator("object.treegen_new_seed", text="New Seed", icon='RNDCURVE')
        layout.prop(settings, "auto_regenerate")
        waiting = live.pending(ob)
        if waiting is not None:
            layout.label(text=f"Rebuild pending ({live.label_of(settings, waiting.name)})",
                         icon='TIME')
        layout.prop(settings, "seed", text="Seed in use")
        if settings.last_error:
            box = layout.box()
            box.alert = True
            box.label(text="Last regenerate failed, tree kept:", icon='ERROR')
            box.label(text=settings.last_error[:200])
        self._draw_render_settings(layout, context, ob)
        self._draw_stats(layout, settings.stats())
        self._draw_clips(layout, ob)
        row = layout.row(align=True)
        row.operator_menu_enum("object.treegen_load_preset", "preset", text="Load Preset")
        row.operator("object.treegen_save_preset", text="", icon='ADD')
        row.operator_menu_enum("object.treegen_delete_preset", "preset", text="", icon='REMOVE')
        draw_parameter_sections(layout, settings, "treegen_panel")
        self._draw_surroundings(layout, context)
        layout.separator()
        layout.operator("object.treegen_mark_asset", icon='ASSET_MANAGER')
        layout.operator("object.treegen_convert_plain", icon='ARMATURE_DATA')

    @staticmethod
    def _draw_surroundings(layout, context):
        """What the scene offers a tree to grow into (not parameters: scene objects)."""
        box = layout.box()
        box.prop(context.scene, "treegen_obstacles")
        box.prop(context.scene, "treegen_grove_object")
        if context.mode == 'POSE':
            box.operator("pose.treegen_prune", icon='X')

    @staticmethod
    def _draw_render_settings(layout, context, ob):
        """A scene whose Cycles transparent bounces are fewer than the crown needs."""
        low = needs_more_bounces(context, ob)
        if low is None:
            return
        box = layout.box()
        box.label(text=f"Cycles transparent bounces: {low[0]}, this tree needs {low[1]}",
                  icon='ERROR')
        box.operator("object.treegen_fit_render_settings", icon='SHADING_RENDERED')

    @staticmethod
    def _draw_clips(layout, ob):
        """One button per clip the tree has (more than one): the active one pressed."""
        names = clip_tracks.clip_names(ob)
        if len(names) < 2:
            return
        active = clip_tracks.active_clip(ob)
        layout.label(text="Animation clip:")
        row = layout.row(align=True)
        for name in names:
            op = row.operator("object.treegen_set_clip", text=clip_title(name),
                              depress=name == active)
            op.clip = name

    @staticmethod
    def _draw_stats(layout, stats):
        header, body = layout.panel("treegen_panel_stats", default_closed=False)
        header.label(text="Statistics")
        if body is None:
            return
        col = body.column(align=True)
        for label, key in STAT_ROWS:
            col.label(text=f"{label}: {stats.get(key, '-')}")
        if "build_seconds" in stats:
            col.label(text=f"Build time: {stats['build_seconds'] * 1000:.0f} ms")


def draw_add_menu(self, context):
    self.layout.operator("object.treegen_add", text="Tree", icon='OUTLINER_OB_ARMATURE')


classes = (VIEW3D_PT_treegen,)
