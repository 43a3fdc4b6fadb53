"""The options TreeGen asks of Blender's glTF, FBX and USD exporters, filtered by what the
running Blender's operator has (``get_rna_type().properties``): option names differ
between the lines, and a name that does not exist would be an error.

What each tested line's operators lack of ours (measured on bpy 4.2.23, 4.5.18, 5.0.1 and
5.3.1; docs/install.md, "The Blender lines"):

- 4.2: glTF ``export_merge_animation`` and ``export_sampling_interpolation_fallback``
  (TreeGen's clips do not go through the exporter's animation path: gltf_clip writes
  them); USD ``convert_scene_units``, ``meters_per_unit``, ``merge_parent_xform``,
  ``export_points`` and ``export_textures_mode`` (it has ``export_textures`` instead).
- 4.5: nothing.
- 5.0 and 5.3: USD ``visible_objects_only`` and ``export_textures`` (``export_textures_mode``
  'KEEP' replaces the latter; render visibility, evaluation_mode 'RENDER', decides what
  goes out either way).
"""

from __future__ import annotations

import bpy

# What we ask of the glTF exporter. Names missing from the running Blender's operator are
# dropped (see gltf_options); the comment says why each value matters.
GLTF_WANTED = {
    # Scene content: the tree only, in glTF's Y-up frame, modifiers not applied (the
    # Armature modifier would bake the pose into the mesh).
    "use_selection": False, "use_visible": False, "use_renderable": False,
    "use_active_collection": False, "use_active_scene": False,
    "export_cameras": False, "export_lights": False, "export_extras": False,
    "export_yup": True, "export_apply": False, "export_gn_mesh": False,
    "export_gpu_instances": False, "export_morph": False,
    "export_draco_mesh_compression_enable": False, "export_use_gltfpack": False,
    # Materials: Principled BSDF -> metallic-roughness; images keep their format (PNG) and
    # go into the file (GLB buffer / data URI). Leaves come out as alphaMode MASK because
    # the material feeds alpha through Math GREATER_THAN (see blender/materials.py).
    # Tangents go with the normal maps (normalTexture): without them the viewer computes
    # its own, and the validator warns MESH_PRIMITIVE_GENERATED_TANGENT_SPACE.
    "export_materials": 'EXPORT', "export_image_format": 'AUTO',
    "export_texcoords": True, "export_normals": True, "export_tangents": True,
    "export_unused_images": False, "export_unused_textures": False,
    # No COLOR_0: viewers multiply it into the base colour. The shader-wind data
    # (core/motion/vertex_wind.py) travels in the UV maps WindUV..WindUV3 (TEXCOORD_1..3).
    "export_vertex_color": 'NONE', "export_all_vertex_colors": False,
    "export_active_vertex_color_when_no_material": False,
    # Skin: one skin for the armature, at most 4 influences (ours are rigid: 1 joint,
    # weight 1.0). The armature object node is dropped when the rig has one root bone, so
    # the skinned mesh node is a scene root (else the validator warns
    # NODE_SKINNED_MESH_NON_ROOT); the exporter keeps it for multi-root rigs, and
    # write_gltf then moves the meshes to the root (gltf_json.hoist_skinned_meshes).
    "export_skins": True, "export_influence_nb": 4, "export_all_influences": False,
    "export_def_bones": False, "export_leaf_bone": False,
    "export_armature_object_remove": True, "export_hierarchy_flatten_bones": False,
    "export_rest_position_armature": True,
    # Animation (TreeGen's own axis-angle wind turns export_animations off and is written by
    # gltf_clip instead, 3-4x faster than this path; these options are for other rigs):
    # every action as its own clip (renamed to "Wind"), over the action's own frame range
    # (use_frame_range: exactly one loop, first key to the closing key), not the scene's.
    # No forced sampling for quaternion bones: keys go out as they are, Bezier as
    # CUBICSPLINE; write_gltf forces it when a bone is in another rotation mode. The keys
    # start at frame 0 (reset_scene), since slide-to-zero only applies to sampled channels.
    # Constant channels (the bones' translation and scale) shrink to two keys.
    "export_animations": True, "export_animation_mode": 'ACTIONS',
    "export_frame_range": False, "export_frame_step": 1, "export_force_sampling": False,
    "export_sampling_interpolation_fallback": 'LINEAR',
    "export_anim_slide_to_zero": True, "export_negative_frame": 'SLIDE',
    "export_bake_animation": False, "export_anim_single_armature": True,
    "export_reset_pose_bones": True, "export_current_frame": False,
    "export_optimize_animation_size": True,
    "export_optimize_animation_keep_anim_armature": True,
    "export_nla_strips": True, "export_merge_animation": 'ACTION',
    "export_pointer_animation": False,
    # No copyright text and no settings stored in the scene: the file depends only on the
    # tree.
    "export_copyright": "", "will_save_settings": False, "check_existing": False,
}

# FBX for game engines (Unity, Unreal): Y up / -Z forward, real-world scale baked in
# (FBX_SCALE_ALL: unit scale 1 in the file, no 100x on the root), no leaf bones, deform
# bones only, one baked take per action over the action's frame range (not the scene's),
# start and end always keyed so the loop closes, textures embedded in the file; every UV
# map (the shader-wind data's too, core/motion/vertex_wind.py); vertex colours, if a user adds
# some, as they are stored, linear.
FBX_WANTED = {
    "use_selection": False, "use_visible": False, "use_active_collection": False,
    "object_types": {'ARMATURE', 'MESH'},
    "global_scale": 1.0, "apply_unit_scale": True, "apply_scale_options": 'FBX_SCALE_ALL',
    "use_space_transform": True, "bake_space_transform": False,
    "axis_forward": '-Z', "axis_up": 'Y',
    "use_mesh_modifiers": True, "mesh_smooth_type": 'FACE', "use_tspace": False,
    "use_triangles": False, "use_custom_props": False, "colors_type": 'LINEAR',
    "add_leaf_bones": False, "primary_bone_axis": 'Y', "secondary_bone_axis": 'X',
    "use_armature_deform_only": True, "armature_nodetype": 'NULL',
    "bake_anim": True, "bake_anim_use_all_bones": True, "bake_anim_use_nla_strips": False,
    "bake_anim_use_all_actions": True, "bake_anim_force_startend_keying": True,
    "bake_anim_step": 1.0, "bake_anim_simplify_factor": 1.0,
    "path_mode": 'COPY', "embed_textures": True, "batch_mode": 'OFF',
    "use_metadata": True, "check_existing": False,
}


def _supported(operator, wanted: dict) -> dict:
    """``wanted`` without the options the running Blender's operator does not have."""
    names = {p.identifier for p in operator.get_rna_type().properties}
    return {k: v for k, v in wanted.items() if k in names}


def gltf_options(fmt: str) -> dict:
    """The glTF exporter options we pass on this Blender version, for ``glb`` or ``gltf``."""
    options = _supported(bpy.ops.export_scene.gltf, GLTF_WANTED)
    options["export_format"] = 'GLB' if fmt == "glb" else 'GLTF_EMBEDDED'
    return options


def fbx_options() -> dict:
    return _supported(bpy.ops.export_scene.fbx, FBX_WANTED)


# USD for film, VFX and Omniverse pipelines (Blender's own exporter, 4.2 to 5.3): Z up in
# metres as in Blender; the armature as a UsdSkel Skeleton with the meshes bound to it
# (joint indices and weights), the wind as its SkelAnimation sampled every frame; materials
# as UsdPreviewSurface reading the textures write_usd puts in textures/ beside the file
# (KEEP / export_textures off: the exporter references them rather than writing its own,
# which Blender 5.0.1 names differently from the paths it writes into the file). Render
# visibility decides what goes out, so the render-hidden collision capsules stay out.
USD_WANTED = {
    "selected_objects_only": False, "visible_objects_only": False,
    "export_animation": True, "export_hair": False, "export_uvmaps": True,
    "rename_uvmaps": True, "export_mesh_colors": False, "export_normals": True,
    "export_materials": True, "export_subdivision": 'IGNORE', "export_armatures": True,
    "only_deform_bones": True, "export_shapekeys": False, "use_instancing": False,
    "evaluation_mode": 'RENDER', "generate_preview_surface": True,
    "generate_materialx_network": False, "convert_orientation": False,
    "export_textures": False, "export_textures_mode": 'KEEP', "overwrite_textures": False,
    "relative_paths": True, "xform_op_mode": 'TRS', "root_prim_path": "/root",
    "export_custom_properties": False, "author_blender_name": False,
    "convert_world_material": False, "allow_unicode": False, "export_meshes": True,
    "export_lights": False, "export_cameras": False, "export_curves": False,
    "export_points": False, "export_volumes": False, "triangulate_meshes": False,
    "merge_parent_xform": False, "convert_scene_units": 'METERS', "meters_per_unit": 1.0,
    "check_existing": False,
}


def usd_options() -> dict:
    return _supported(bpy.ops.wm.usd_export, USD_WANTED)
