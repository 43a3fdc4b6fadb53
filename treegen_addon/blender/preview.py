"""A headless Cycles preview of a tree: evaluated bounds, a camera that frames them, a sun
and a plain world, and the manual's studio that puts them together (``studio_scene``,
``frame_tree``). Used by ``make demo`` (preview.png) and the manual's pictures
(tools/render_docs_images.py), so the demo's picture is lit and framed as the manual's."""

from __future__ import annotations

import math

import bpy
import numpy as np
from mathutils import Matrix, Vector

# The manual's studio: a neutral grey world that lights the tree too, a sun from the front
# left, a 50 mm lens on a 24 mm (vertical) sensor, 6 % of the half frame kept free.
STUDIO_BACKGROUND = (0.42, 0.42, 0.42)
STUDIO_SUN = dict(energy=3.5, angle_deg=6.0, rotation_deg=(40.0, 0.0, -35.0))
STUDIO_LENS_MM, STUDIO_SENSOR_MM, STUDIO_MARGIN = 50.0, 24.0, 0.06
# Degrees the camera looks down: more than half the vertical field of view (13.5 degrees at
# 50 mm on a 24 mm sensor), so the horizon (and the ground's far edge) is above the frame.
STUDIO_ELEVATION = 15.0


def evaluated_points(mesh_objects) -> np.ndarray:
    """(N, 3) world positions of the objects' vertices as evaluated (posed by the armature:
    what the render sees)."""
    depsgraph = bpy.context.evaluated_depsgraph_get()
    chunks = []
    for ob in mesh_objects:
        evaluated = ob.evaluated_get(depsgraph)
        me = evaluated.to_mesh()
        try:
            co = np.empty(len(me.vertices) * 3, dtype=np.float32)
            me.vertices.foreach_get("co", co)
        finally:
            evaluated.to_mesh_clear()
        m = np.array(evaluated.matrix_world, dtype=np.float64)
        chunks.append(co.reshape(-1, 3).astype(np.float64) @ m[:3, :3].T + m[:3, 3])
    return np.concatenate(chunks)


def read_square_png(path: str, size: int) -> np.ndarray:
    """The (size, size, 4) float pixels of a square render written to ``path`` (rows bottom
    first, as Blender keeps them); the image is loaded and removed again."""
    image = bpy.data.images.load(path)
    try:
        pixels = np.empty(size * size * 4, np.float32)
        image.pixels.foreach_get(pixels)
    finally:
        bpy.data.images.remove(image)
    return pixels.reshape(size, size, 4)


def denoiser_available() -> bool:
    """OpenImageDenoise when this Cycles build has it (the PyPI wheels do); else no denoise."""
    try:
        import _cycles
    except ImportError:
        return False
    return bool(getattr(_cycles, "with_openimagedenoise", False))


def frame_camera(scene, points: np.ndarray, size, *, azimuth_deg: float, elevation_deg: float,
                 margin: float = 0.06, lens_mm: float = 50.0, sensor_mm: float = 24.0):
    """A camera looking from ``azimuth`` (degrees about Z, 0 = from -Y toward +Y) and
    ``elevation`` above the horizon, moved back until every point fits inside a ``size``
    frame keeping ``margin`` of the half frame free, and shifted so the points are centred."""
    w, h = size
    scene.render.resolution_x, scene.render.resolution_y = w, h
    cam_data = bpy.data.cameras.new("Camera")
    cam_data.sensor_fit = 'VERTICAL'
    cam_data.sensor_height = sensor_mm
    cam_data.lens = lens_mm
    cam = bpy.data.objects.new("Camera", cam_data)
    scene.collection.objects.link(cam)
    scene.camera = cam

    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    forward = np.array([math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), -math.sin(el)])
    right = np.cross(forward, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    ty = (sensor_mm / 2.0) / lens_mm * (1.0 - margin)
    tx = ty * w / h

    def distance(target):
        """Camera distance that fits every point, and the points' (x, y, depth)."""
        rel = points - target
        x, y, z = rel @ right, rel @ up, rel @ forward
        return max(np.max(np.abs(x) / tx - z), np.max(np.abs(y) / ty - z)), x, y, z

    target = (points.min(0) + points.max(0)) / 2.0
    for _ in range(3):  # fit, centre, fit again
        dist, x, y, z = distance(target)
        u, v = x / (z + dist), y / (z + dist)
        target = target + (right * (u.max() + u.min()) + up * (v.max() + v.min())) / 2.0 * dist
    dist = distance(target)[0]
    location = target - forward * dist
    rot = Matrix(np.column_stack([right, up, -forward]).tolist())
    cam.matrix_world = Matrix.Translation(Vector(location.tolist())) @ rot.to_4x4()
    cam_data.clip_start = max(0.01, dist * 0.01)
    cam_data.clip_end = dist * 100.0
    return cam


def add_sun(scene, *, energy: float = 3.0, angle_deg: float = 3.0,
            rotation_deg=(40.0, 0.0, -30.0)):
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", 'SUN'))
    sun.data.energy = energy
    sun.data.angle = math.radians(angle_deg)
    sun.rotation_euler = tuple(math.radians(a) for a in rotation_deg)
    scene.collection.objects.link(sun)
    return sun


def plain_world(scene, colour, strength: float = 1.0, name: str = "World"):
    """A uniform background colour (which also lights the tree)."""
    world = bpy.data.worlds.new(name)
    if world.node_tree is None:  # 4.2; 5.0 gives new worlds a node tree already
        world.use_nodes = True
    background = next(n for n in world.node_tree.nodes if n.type == 'BACKGROUND')
    background.inputs["Color"].default_value = (*colour, 1.0)
    background.inputs["Strength"].default_value = strength
    scene.world = world
    return world


def studio_scene(scene, samples: int):
    """Set ``scene`` up as the manual's pictures are made: Cycles on the CPU with adaptive
    sampling and OpenImageDenoise (when this build has it), the Standard view transform, the
    grey world, the sun and a shadow-catcher ground (scaled to the tree by ``frame_tree``),
    so only the tree and its shadow show."""
    scene.render.engine = 'CYCLES'
    cy = scene.cycles
    cy.device = 'CPU'
    cy.samples = samples
    cy.use_adaptive_sampling = True
    cy.adaptive_threshold = 0.05        # the flat grey background settles at once
    cy.max_bounces = 4
    cy.diffuse_bounces = 2
    cy.glossy_bounces = 1
    cy.transmission_bounces = 2
    # transparent_max_bounces stays as it is: building the tree raised it to what its crown
    # needs (render_settings.raise_transparent_bounces).
    cy.use_denoising = denoiser_available()
    if cy.use_denoising:
        cy.denoiser = 'OPENIMAGEDENOISE'
        # The default (accurate prefilter, high quality) costs as much as 16 samples.
        for name, value in (("denoising_prefilter", 'FAST'), ("denoising_quality", 'BALANCED')):
            if hasattr(cy, name):
                setattr(cy, name, value)
    scene.render.film_transparent = False
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = 'PNG'
    scene.view_settings.view_transform = 'Standard'
    scene.view_settings.look = 'None'
    plain_world(scene, STUDIO_BACKGROUND, 1.0, name="Studio")
    add_sun(scene, **STUDIO_SUN)
    plane = bpy.data.meshes.new("Ground")
    plane.from_pydata([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)], [], [(0, 1, 2, 3)])
    ground = bpy.data.objects.new("Ground", plane)
    ground.is_shadow_catcher = True
    scene.collection.objects.link(ground)
    return scene


def frame_tree(scene, points: np.ndarray, size, *, azimuth_deg: float,
               elevation_deg: float = STUDIO_ELEVATION):
    """The studio's ground fitted under ``points`` and a camera framing them (the manual's
    lens and margin). The ground reaches far past the frame: its far edge and the horizon
    leave a faint seam, so both stay out of the picture."""
    lo, hi = points.min(0), points.max(0)
    extent = float(max(hi - lo))
    ground = scene.objects.get("Ground")
    if ground is not None:
        ground.location = (float(lo[0] + hi[0]) / 2.0, float(lo[1] + hi[1]) / 2.0, 0.0)
        ground.scale = (extent * 200.0, extent * 200.0, 1.0)
    return frame_camera(scene, points, size, azimuth_deg=azimuth_deg,
                        elevation_deg=elevation_deg, margin=STUDIO_MARGIN,
                        lens_mm=STUDIO_LENS_MM, sensor_mm=STUDIO_SENSOR_MM)
