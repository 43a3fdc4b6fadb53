"""Impostor far LOD, the Blender half: render the full-detail tree (rest pose, alpha) from the
views core/geometry/impostor.py plans, pack the renders into one atlas image, and give the card mesh
its alpha-clipped material.

Rendering uses a scene of its own (the tree's armature and full-detail mesh linked in, an
orthographic camera, a white world), so the user's scene, its objects and render settings
are never touched; that scene, its camera and world are removed again whatever happens.
Cycles on the CPU with a few samples: under the bpy module it is the engine that renders
headless quickly (EEVEE takes tens of seconds), and its light from a uniform white world
gives the leaves' and bark's own colours with soft occlusion, which suits a card that the
engine lights again.
"""

from __future__ import annotations

import os
import tempfile
import time

import bpy
import numpy as np
from mathutils import Matrix, Vector

from ..core.geometry import impostor
from . import materials
from .preview import read_square_png

SAMPLES = 8
# A white world this bright shows an unshaded leaf at about its albedo (it sees half the sky).
WORLD_STRENGTH = 2.0
MATERIAL_NAME = "Impostor"
IMAGE_NAME = "TreeGen_Impostor"


def render_views(arm_ob, mesh_ob, views: list, resolution: int) -> list[np.ndarray]:
    """One (res, res, 4) float RGBA array per view, bottom row first."""
    scene = bpy.data.scenes.new("TreeGen Impostor")
    cam_data = bpy.data.cameras.new("TreeGen Impostor")
    cam = bpy.data.objects.new("TreeGen Impostor", cam_data)
    world = bpy.data.worlds.new("TreeGen Impostor")
    pose = arm_ob.data.pose_position
    folder = tempfile.mkdtemp(prefix="treegen_impostor_")
    out = []
    try:
        for ob in (arm_ob, mesh_ob, cam):
            scene.collection.objects.link(ob)
        scene.camera = cam
        _setup(scene, world, resolution)
        arm_ob.data.pose_position = 'REST'
        cam_data.type = 'ORTHO'
        to_world = arm_ob.matrix_world.copy()
        for k, view in enumerate(views):
            distance = view.size * 2.0 + 1.0
            cam_data.ortho_scale = view.size
            cam_data.clip_start, cam_data.clip_end = 0.01, 2.0 * distance + view.size
            up = np.array([0.0, 0.0, 1.0])
            centre = view.right * view.centre[0] + up * view.centre[1]
            basis = Matrix([list(view.right) + [0.0], [0.0, 0.0, 1.0, 0.0],
                            list(view.normal) + [0.0], [0.0, 0.0, 0.0, 1.0]]).transposed()
            basis.translation = Vector(centre + view.normal * distance)
            cam.matrix_world = to_world @ basis
            path = os.path.join(folder, f"view_{k}.png")
            scene.render.filepath = path
            bpy.ops.render.render(write_still=True, scene=scene.name)
            out.append(read_square_png(path, resolution))
    finally:
        arm_ob.data.pose_position = pose
        bpy.data.objects.remove(cam)
        bpy.data.cameras.remove(cam_data)
        bpy.data.scenes.remove(scene)
        bpy.data.worlds.remove(world)
        for name in os.listdir(folder):
            os.remove(os.path.join(folder, name))
        os.rmdir(folder)
    return out


def _setup(scene, world, resolution: int) -> None:
    r = scene.render
    r.engine = 'CYCLES'
    r.resolution_x = r.resolution_y = resolution
    r.resolution_percentage = 100
    r.film_transparent = True
    r.use_persistent_data = True
    r.image_settings.file_format = 'PNG'
    r.image_settings.color_mode = 'RGBA'
    r.image_settings.color_depth = '8'
    scene.view_settings.view_transform = 'Standard'
    c = scene.cycles
    c.device = 'CPU'
    c.samples = SAMPLES
    c.use_denoising = False
    c.use_adaptive_sampling = False
    c.max_bounces = 2
    c.diffuse_bounces = 1
    c.glossy_bounces = 0
    c.transmission_bounces = 0
    c.transparent_max_bounces = 16
    c.pixel_filter_type = 'BOX'
    if world.node_tree is None:     # 4.2; 5.0 gives a new world its node tree
        world.use_nodes = True
    background = next(n for n in world.node_tree.nodes if n.type == 'BACKGROUND')
    background.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    background.inputs["Strength"].default_value = WORLD_STRENGTH
    scene.world = world


def atlas_pixels(renders: list, resolution: int) -> np.ndarray:
    """The renders in one (rows x res, cols x res, 4) image, view k in cell (k % cols,
    k // cols) counted from the bottom left; empty cells transparent."""
    cols, rows = impostor.atlas_grid(len(renders))
    atlas = np.zeros((rows * resolution, cols * resolution, 4), np.float32)
    for k, px in enumerate(renders):
        col, row = k % cols, k // cols
        atlas[row * resolution:(row + 1) * resolution,
              col * resolution:(col + 1) * resolution] = px
    return atlas


def build_impostor(arm_ob, mesh_ob, model, views: int, resolution: int):
    """Render, then (card arrays, atlas pixels, seconds spent rendering)."""
    plan = impostor.plan_views(model.mesh.positions, views)
    started = time.perf_counter()
    renders = render_views(arm_ob, mesh_ob, plan, resolution)
    seconds = time.perf_counter() - started
    boxes = [impostor.alpha_box(px[:, :, 3]) for px in renders]
    card = impostor.card_mesh(plan, boxes, resolution, root_bone=0)
    if model.mesh.wind_color is not None:
        impostor.card_wind(card, float(model.mesh.positions[:, 2].max()))
    return card, atlas_pixels(renders, resolution), seconds


def impostor_material(atlas: np.ndarray) -> tuple:
    """The packed atlas image and the material "Impostor" that shows it: base colour from
    the atlas, alpha through Math GREATER_THAN 0.5 (glTF alphaMode MASK), two-sided.
    Returns (material, [created datablocks])."""
    height, width = atlas.shape[:2]
    image = bpy.data.images.new(IMAGE_NAME, width, height, alpha=True)
    created = [image]
    try:
        image.pixels.foreach_set(np.ascontiguousarray(atlas, np.float32).ravel())
        image.pack()
        mat = bpy.data.materials.new(MATERIAL_NAME)
        created.append(mat)
        mat["treegen"] = "impostor"
        tree = materials._fresh_node_tree(mat)
        bsdf = materials._principled(tree, roughness=0.9)
        tex = materials._image_node(tree, image, "EXTEND")
        tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
        clip = tree.nodes.new("ShaderNodeMath")
        clip.operation = "GREATER_THAN"
        clip.inputs[1].default_value = impostor.ALPHA_OPAQUE
        tree.links.new(tex.outputs["Alpha"], clip.inputs[0])
        tree.links.new(clip.outputs["Value"], bsdf.inputs["Alpha"])
        mat.use_backface_culling = False
        mat.surface_render_method = "DITHERED"
    except Exception:
        materials.remove_datablocks(created)
        raise
    return mat, created
