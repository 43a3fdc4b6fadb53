"""Operators: Add > Tree (with its redo panel), Regenerate, New Seed, Convert to Plain Rig,
Mark as Asset, and the preset actions of the N-panel."""

from __future__ import annotations

import random

import bpy

from pathlib import Path

from ..blender import asset, build, clip_tracks, render_settings
from ..blender.render_settings import raised_text
from ..formats import asset_catalogs, presets
from ..blender.properties import (parameter_annotations, params_from, params_into,
                                  updates_muted)
from ..core.params import SECTIONS, field_infos
from . import live
from .live import USER_ERRORS
from .preset_paths import (DEFAULTS_ID, forget_preset_list, load_params, preset_enum_items,
                           user_preset_dir, user_preset_enum_items)


def draw_parameter_sections(layout, holder, id_prefix):
    """Parameters in collapsible sections (Trunk, Splitting, ...), as the dataclass groups
    them. ``layout.panel`` exists from Blender 4.1 on."""
    layout.use_property_split = True
    layout.use_property_decorate = False
    for section in SECTIONS:
        header, body = layout.panel(f"{id_prefix}_{section}", default_closed=section != "Trunk")
        header.label(text=section)
        if body is None:
            continue
        for f in field_infos():
            if f.metadata["section"] == section:
                body.prop(holder, f.name)


class OBJECT_OT_treegen_add(bpy.types.Operator):
    """Grow a procedural tree, rigged with bones and a looping wind sway"""

    bl_idname = "object.treegen_add"
    bl_label = "Tree"
    bl_options = {'REGISTER', 'UNDO'}

    __annotations__ = {
        **parameter_annotations(),
        "preset": bpy.props.EnumProperty(
            name="Preset", items=preset_enum_items,
            description="Load a built-in or saved preset before growing"),
        # Which preset the current values came from, so a redo only reloads the preset
        # when the artist picks another one (and keeps their slider edits otherwise).
        "applied_preset": bpy.props.StringProperty(options={'HIDDEN', 'SKIP_SAVE'}),
    }

    @classmethod
    def poll(cls, context):
        return context.mode == 'OBJECT'

    def execute(self, context):
        # Nothing applied yet counts as the defaults, so values passed by a script are kept
        # unless a preset is named; picking another preset in the redo panel reloads.
        if self.preset != (self.applied_preset or DEFAULTS_ID):
            try:
                params_into(self, load_params(self.preset))
            except USER_ERRORS as err:
                self.report({'ERROR'}, str(err))
                return {'CANCELLED'}
            self.applied_preset = self.preset
        try:
            trees = _grow_trees(self, context)
        except USER_ERRORS as err:
            self.report({'ERROR'}, str(err))
            return {'CANCELLED'}
        for ob in context.view_layer.objects.selected:
            ob.select_set(False)
        for ob, _ in trees:
            ob.select_set(True)
        arm_ob, model = trees[0]
        context.view_layer.objects.active = arm_ob
        s = model.stats
        message = f"Tree: {s['bones']} bones, {s['vertices']} vertices, seed {s['seed']}"
        if len(trees) > 1:
            message = f"Grove of {len(trees)} trees; first {message}"
        change = fit_render_settings(context, arm_ob)
        self.report({'INFO'}, message + (f"; {raised_text(change)}" if change else ""))
        return {'FINISHED'}

    def draw(self, context):
        self.layout.prop(self, "preset")
        draw_parameter_sections(self.layout, self, "treegen_add")


def _grow_trees(operator, context) -> list:
    """Add Tree's trees: one, or a grove (grove_columns x grove_rows, grove_positions, or
    the vertices of the sidebar's grove object, which fill grove_positions)."""
    from ..blender import surroundings
    from ..core.grove import is_grove
    if not operator.grove_positions.strip():
        places = surroundings.grove_positions_text(context, context.scene.cursor.location)
        if places:
            operator.grove_positions = places
    params = params_from(operator)
    if is_grove(params):
        return build.create_grove(context, params)
    return [build.create_tree(context, params)]


class _ActiveTreeOperator:
    @classmethod
    def poll(cls, context):
        return context.mode == 'OBJECT' and build.is_tree(context.active_object)


def fit_render_settings(context, arm_ob, *, always: bool = False):
    """Raise the scene's Cycles transparent bounces to what ``arm_ob``'s crown needs, unless
    the preference says never (``always``: the user asked); (before, after) or None. The
    caller reports it: TreeGen never changes a scene silently."""
    if not (always or live.may_raise_transparent_bounces(context)):
        return None
    needed = arm_ob.treegen.stats().get("transparent_bounces", 0)
    return render_settings.raise_transparent_bounces(context.scene, needed)


def regenerate(operator, context, arm_ob) -> set:
    """One rebuild from the tree's parameters (the operator's undo step records it)."""
    error = live.regrow(context, arm_ob)
    if error is not None:
        operator.report({'ERROR'}, f"Tree kept as it was: {error}")
        return {'CANCELLED'}
    change = fit_render_settings(context, arm_ob)
    if change:
        operator.report({'INFO'}, raised_text(change))
    return {'FINISHED'}


class OBJECT_OT_treegen_fit_render_settings(_ActiveTreeOperator, bpy.types.Operator):
    """Raise the scene's Cycles transparent bounces to what the active tree's leaf cards
    need, so Cycles renders the crown without black patches"""

    bl_idname = "object.treegen_fit_render_settings"
    bl_label = "Raise Transparent Bounces"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return super().poll(context) and needs_more_bounces(context, context.active_object)

    def execute(self, context):
        change = fit_render_settings(context, context.active_object, always=True)
        if change:
            self.report({'INFO'}, raised_text(change))
        return {'FINISHED'}


def needs_more_bounces(context, arm_ob) -> tuple[int, int] | None:
    """(the scene's transparent bounces, what the tree needs) when the scene's are fewer."""
    current = render_settings.transparent_bounces(context.scene)
    needed = arm_ob.treegen.stats().get("transparent_bounces", 0)
    return (current, needed) if current is not None and current < needed else None


class OBJECT_OT_treegen_regenerate(_ActiveTreeOperator, bpy.types.Operator):
    """Rebuild the active tree from its parameters, in place"""

    bl_idname = "object.treegen_regenerate"
    bl_label = "Regenerate Tree"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        return regenerate(self, context, context.active_object)


class OBJECT_OT_treegen_new_seed(_ActiveTreeOperator, bpy.types.Operator):
    """Grow the active tree again from a new random seed"""

    bl_idname = "object.treegen_new_seed"
    bl_label = "New Seed"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        arm_ob = context.active_object
        previous = arm_ob.treegen.seed
        # A new seed grows another tree, whose node numbers name other branches: its
        # prunes (pruned_branches) do not carry over.
        pruned = arm_ob.treegen.pruned_branches
        with updates_muted():  # one rebuild, below, not one more for the seed's change
            arm_ob.treegen.seed = random.SystemRandom().randint(1, 2**31 - 1)
            arm_ob.treegen.pruned_branches = ""
        result = regenerate(self, context, arm_ob)
        if result == {'CANCELLED'}:
            with updates_muted():
                arm_ob.treegen.seed = previous
                arm_ob.treegen.pruned_branches = pruned
        elif pruned:
            self.report({'INFO'}, "New seed: the pruned branches of the old tree were cleared")
        return result


class OBJECT_OT_treegen_convert(_ActiveTreeOperator, bpy.types.Operator):
    """Keep the armature and meshes as an ordinary rig and drop TreeGen's parameters"""

    bl_idname = "object.treegen_convert_plain"
    bl_label = "Convert to Plain Rig"
    bl_options = {'REGISTER', 'UNDO'}

    def execute(self, context):
        build.convert_to_plain_rig(context.active_object)
        return {'FINISHED'}


class OBJECT_OT_treegen_mark_asset(_ActiveTreeOperator, bpy.types.Operator):
    """Mark the active tree as an asset for the Asset Browser: a collection of its objects
    with tags (species, seed, bones, triangles), the species' catalog and a rendered
    preview"""

    bl_idname = "object.treegen_mark_asset"
    bl_label = "Mark as Asset"
    bl_options = {'REGISTER', 'UNDO'}

    species: bpy.props.StringProperty(
        name="Species", default="",
        description="Tag and catalog (TreeGen/<species>) of the asset; empty: the tree's "
                    "name")

    def execute(self, context):
        arm_ob = context.active_object
        species = self.species.strip() or arm_ob.name
        catalog = asset_catalogs.species_catalog(species)
        existing = {c.as_pointer() for c in bpy.data.collections}
        coll = asset.collection_for(arm_ob)
        try:
            pixels = asset.render_preview(coll, arm_ob)
        except RuntimeError as err:    # the render failed: the file stays as it was
            if coll.as_pointer() not in existing:
                bpy.data.collections.remove(coll)
            self.report({'ERROR'}, f"No asset made: the preview render failed: {err}")
            return {'CANCELLED'}
        asset.mark(coll, arm_ob, species=species, catalog=catalog)
        asset.set_preview(coll, pixels)
        self.report({'INFO'}, f"{coll.name} marked as an asset; "
                    + file_catalog(context, catalog))
        return {'FINISHED'}


def file_catalog(context, catalog) -> str:
    """File the species' catalog in the asset library this .blend is saved in (its
    blender_assets.cats.txt, merged); what happened, for the report."""
    if not bpy.data.filepath:
        return "save the file in an asset library folder to browse it there"
    here = Path(bpy.path.abspath(bpy.data.filepath)).resolve()
    for library in context.preferences.filepaths.asset_libraries:
        root = Path(bpy.path.abspath(library.path)).resolve()
        if root in here.parents:
            try:
                asset_catalogs.update(root, [catalog])
            except (OSError, asset_catalogs.CatalogError) as err:
                return f"its catalog {catalog[1]} was not filed: {err}"
            return f"catalog {catalog[1]} in the asset library {library.name}"
    return "this file is in no asset library of the Preferences"


class OBJECT_OT_treegen_set_clip(_ActiveTreeOperator, bpy.types.Operator):
    """Make this clip the tree's active action; the one playing before goes to a muted NLA
    track of its own"""

    bl_idname = "object.treegen_set_clip"
    bl_label = "Play Clip"
    bl_options = {'REGISTER', 'UNDO'}

    clip: bpy.props.StringProperty(name="Clip", description="calm, breeze, storm or grow")

    def execute(self, context):
        arm_ob = context.active_object
        try:
            clip_tracks.set_active_clip(arm_ob, self.clip)
        except (KeyError, ValueError) as err:
            self.report({'ERROR'}, str(err.args[0]))
            return {'CANCELLED'}
        action = arm_ob.animation_data.action
        start, end = (int(round(f)) for f in action.frame_range)
        if end - 1 > start:   # the scene plays the clip (a wind loop wraps before its last key)
            last = end - 1 if action.use_cyclic else end
            context.scene.frame_start, context.scene.frame_end = start, last
        return {'FINISHED'}


class OBJECT_OT_treegen_load_preset(_ActiveTreeOperator, bpy.types.Operator):
    """Load a preset into the active tree and regenerate it"""

    bl_idname = "object.treegen_load_preset"
    bl_label = "Load Preset"
    bl_options = {'REGISTER', 'UNDO'}

    preset: bpy.props.EnumProperty(name="Preset", items=preset_enum_items)

    def execute(self, context):
        arm_ob = context.active_object
        try:
            params = load_params(self.preset)
        except USER_ERRORS as err:
            self.report({'ERROR'}, str(err))
            return {'CANCELLED'}
        before = params_from(arm_ob.treegen)
        params_into(arm_ob.treegen, params)  # muted: one rebuild, below, not one per field
        result = regenerate(self, context, arm_ob)
        if result == {'CANCELLED'}:
            params_into(arm_ob.treegen, before)
        return result


class OBJECT_OT_treegen_save_preset(_ActiveTreeOperator, bpy.types.Operator):
    """Save the active tree's parameters as a preset in the extension's user folder"""

    bl_idname = "object.treegen_save_preset"
    bl_label = "Save Preset"

    name: bpy.props.StringProperty(name="Name", description="Preset id: a-z, 0-9 and _")
    description: bpy.props.StringProperty(name="Description")
    overwrite: bpy.props.BoolProperty(name="Overwrite", default=False)

    def invoke(self, context, event):
        return context.window_manager.invoke_props_dialog(self)

    def execute(self, context):
        try:
            path = presets.save_preset(self.name, params_from(context.active_object.treegen),
                                       description=self.description,
                                       user_dir=user_preset_dir(), overwrite=self.overwrite)
        except USER_ERRORS as err:
            self.report({'ERROR'}, str(err))
            return {'CANCELLED'}
        finally:
            forget_preset_list()
        self.report({'INFO'}, f"Saved preset {path}")
        return {'FINISHED'}


class OBJECT_OT_treegen_delete_preset(bpy.types.Operator):
    """Delete one of your saved presets (built-in presets cannot be deleted)"""

    bl_idname = "object.treegen_delete_preset"
    bl_label = "Delete Preset"

    preset: bpy.props.EnumProperty(name="Preset", items=user_preset_enum_items)

    def invoke(self, context, event):
        return context.window_manager.invoke_props_dialog(self)

    def execute(self, context):
        if self.preset == DEFAULTS_ID:
            self.report({'ERROR'}, "There are no saved presets to delete")
            return {'CANCELLED'}
        try:
            presets.delete_preset(self.preset, user_dir=user_preset_dir())
        except USER_ERRORS as err:
            self.report({'ERROR'}, str(err))
            return {'CANCELLED'}
        finally:
            forget_preset_list()
        return {'FINISHED'}


class POSE_OT_treegen_prune(bpy.types.Operator):
    """Cut off the selected bones' branches (and what grows from them); the cut is stored in
    the tree's pruned_branches, so Regenerate, presets and the command line repeat it"""

    bl_idname = "pose.treegen_prune"
    bl_label = "Prune"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return (context.mode == 'POSE' and build.is_tree(context.active_object)
                and bool(context.selected_pose_bones))

    def execute(self, context):
        from ..core.growth.surroundings import pruned_uids
        arm_ob = context.active_object
        settings = arm_ob.treegen
        picked, roots = set(), []
        for pb in context.selected_pose_bones:
            if pb.id_data != arm_ob or not pb.name.startswith("Branch_"):
                continue
            if pb.parent is None:
                roots.append(pb.name)   # a trunk's root: the whole tree would go
                continue
            picked.add(int(pb.name[len("Branch_"):]))
        if not picked:
            self.report({'ERROR'}, "Nothing to prune: select branch bones (a trunk's root "
                        "bone cannot be pruned)")
            return {'CANCELLED'}
        previous = settings.pruned_branches
        with updates_muted():
            settings.pruned_branches = ", ".join(
                str(u) for u in sorted(set(pruned_uids(previous)) | picked))
        bpy.ops.object.mode_set(mode='OBJECT')
        result = regenerate(self, context, arm_ob)
        if result == {'CANCELLED'}:
            with updates_muted():
                settings.pruned_branches = previous
        bpy.ops.object.mode_set(mode='POSE')
        if result == {'FINISHED'}:
            note = f" (kept trunk roots {', '.join(roots)})" if roots else ""
            self.report({'INFO'}, f"Pruned {len(picked)} branches{note}")
        return result


classes = (
    OBJECT_OT_treegen_add,
    POSE_OT_treegen_prune,
    OBJECT_OT_treegen_regenerate,
    OBJECT_OT_treegen_fit_render_settings,
    OBJECT_OT_treegen_new_seed,
    OBJECT_OT_treegen_convert,
    OBJECT_OT_treegen_mark_asset,
    OBJECT_OT_treegen_set_clip,
    OBJECT_OT_treegen_load_preset,
    OBJECT_OT_treegen_save_preset,
    OBJECT_OT_treegen_delete_preset,
)
