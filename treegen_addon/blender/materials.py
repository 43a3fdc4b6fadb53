"""Bark and leaf materials: Principled BSDF node trees fed by a generated or user image.

Contract for callers that must be able to undo (the tree builder on a failed build):

* ``build_bark_material`` / ``build_leaf_material`` always make a new material and return
  ``(material, created)``; ``created`` lists every datablock this call added to
  ``bpy.data`` (the material, and the image if it was not there before). Removing them
  with ``remove_datablocks(created)`` leaves ``bpy.data`` as it was.
* ``ensure_bark_material`` / ``ensure_leaf_material`` return an existing TreeGen material
  of that name, kind and image source if there is one (so regenerating a tree does not
  pile up ``Bark.001``, ``Bark.002`` ...) and otherwise build one.
* ``set_material_image(mat, path, texture)`` re-points an existing TreeGen material
  (keeping an artist's other edits) and returns the datablocks it created;
  ``image_path_of(mat)`` reports the current source, or None once that image has been
  removed again, and ``texture_of(mat)`` the generated texture it asks for.
  ``needs_image(mat, path, texture)`` says whether it must be re-pointed, and
  ``image_state(mat)`` returns a function that puts its image back (for a rollback).
* A bad image path raises ``ValueError`` naming the parameter (``bark_image`` /
  ``leaf_image``), a bad kind, tint or colour names ``bark_kind`` / ``leaf_kind`` /
  ``leaf_tint`` / ``leaf_color``, before anything is created, so a failure leaves nothing
  behind.

Generated textures: the image depends on the kind (and, for leaves, the tint and, when
the tint is custom, the colour, quantised to 8 bits). ``bark_texture_key(kind)`` and
``leaf_texture_key(kind, tint, color)`` give its key ("furrowed", "birch", "needles_autumn",
"broad_custom_3a6b1a"); the default key keeps the plain image name (``TreeGen_Bark``,
``TreeGen_Leaves``), any other is appended (``TreeGen_Bark_birch``,
``TreeGen_Leaves_needles_autumn``). The key, kind and tint are tagged on the image, reuse
and the session's PNG cache go by (part, key), so each variant is generated once.

Every material carries ``mat["treegen"] = "bark" | "leaves"``,
``mat["treegen_image"] = <the image path as given, "" for generated>`` and
``mat["treegen_texture"] = <the generated texture's key>`` (used when the path is "");
generated images carry ``image["treegen"]`` and ``image["treegen_texture"]`` too (images
and materials from before kinds existed have no key and count as the default). Textures
use the mesh's default UV map (the mesh writer names it "UVMap").

The leaf alpha goes through Math GREATER_THAN 160/255 before the BSDF Alpha: Blender's
glTF exporter recognises exactly this pattern and writes ``alphaMode: MASK`` with that
``alphaCutoff`` (a direct link would export as BLEND, with sorting artefacts). Blender's
FBX exporter, on the other hand, writes an opacity texture only for an image linked
straight into Alpha: ``fbx_opacity_links()`` makes that link while TreeGen writes an FBX.

Generated materials also carry maps painted from the same relief as the colour
(core/textures): the bark a normal and a roughness map, the leaves a normal map
(``MAPS``; images ``TreeGen_Bark_Normal``, ``TreeGen_Bark_Roughness``,
``TreeGen_Leaves_Normal``, ``TreeGen_Bark_birch_Normal`` ..., packed, non-colour, tagged
``image["treegen_map"]``). The normal map goes through a tangent-space Normal Map node into
the BSDF's Normal, the roughness straight into Roughness: what glTF reads as
``normalTexture`` and ``metallicRoughnessTexture``, and FBX as its NormalMap texture. A
user's image brings no maps: the map nodes stay, unlinked. Leaves let a quarter of the
light through (Transmission Weight, glTF ``KHR_materials_transmission``), so a leaf lit
from behind glows.
"""

from __future__ import annotations

import contextlib
import os

import bpy
import numpy as np

from ..core import textures
from ..core.textures import normals
from ..formats import texture_cache
from . import texture_store

GENERATED_SIZE = 512
GENERATED_IMAGE_NAMES = {"bark": "TreeGen_Bark", "leaves": "TreeGen_Leaves"}
# The texture key whose image keeps the plain name: today's bark and broad leaves.
DEFAULT_TEXTURES = {"bark": "furrowed", "leaves": "broad"}
# The parameter (TreeGrowthProperties field) each kind's image path comes from.
IMAGE_FIELDS = {"bark": "bark_image", "leaves": "leaf_image"}
IMAGE_NODE_NAME = "TreeGen Image"
# The maps generated with each part's colour, from the same relief (core/textures), and the
# image node that shows each. A user image has no maps of ours: their nodes stay, unlinked.
MAPS = {"bark": ("normal", "roughness"), "leaves": ("normal",)}
MAP_NODE_NAMES = {"normal": "TreeGen Normal", "roughness": "TreeGen Roughness"}
NORMAL_MAP_NODE_NAME = "TreeGen Normal Map"
MAP_IMAGE_SUFFIXES = {"normal": "_Normal", "roughness": "_Roughness"}
# How much of the light a leaf lets through (Principled Transmission Weight; glTF
# KHR_materials_transmission): a leaf lit from behind glows.
LEAF_TRANSMISSION = 0.25
# Viewport (Solid mode) colours for user images, whose mean we do not compute.
VIEWPORT_COLOURS = {"bark": (0.12, 0.08, 0.05, 1.0), "leaves": (0.08, 0.2, 0.04, 1.0)}


# --- public API -----------------------------------------------------------------------------


def bark_texture_key(kind: str = "furrowed") -> str:
    """The key of the generated bark of ``kind``; ValueError naming ``bark_kind`` if unknown."""
    if kind not in textures.BARK_KINDS:
        raise ValueError(f"bark_kind: unknown bark kind {kind!r}; expected one of "
                         f"{', '.join(textures.BARK_KINDS)}")
    return kind


def leaf_texture_key(kind: str = "broad", tint: str = "none",
                     color=textures.DEFAULT_LEAF_COLOR) -> str:
    """The key of the generated leaf card of ``kind`` and ``tint`` (``color``, sRGB 0..1,
    only counts for the custom tint); ValueError naming the bad parameter."""
    if kind not in textures.LEAF_KINDS:
        raise ValueError(f"leaf_kind: unknown leaf kind {kind!r}; expected one of "
                         f"{', '.join(textures.LEAF_KINDS)}")
    if tint not in textures.TINTS:
        raise ValueError(f"leaf_tint: unknown leaf tint {tint!r}; expected one of "
                         f"{', '.join(textures.TINTS)}")
    if tint == "none":
        return kind
    if tint != "custom":
        return f"{kind}_{tint}"
    try:
        rgb = [float(c) for c in color]
    except (TypeError, ValueError):
        rgb = []
    if len(rgb) != 3 or not all(0.0 <= c <= 1.0 for c in rgb):
        raise ValueError(f"leaf_color: expected three values in 0..1, got {color!r}")
    return f"{kind}_custom_" + "".join(f"{round(c * 255):02x}" for c in rgb)


def build_bark_material(name: str = "Bark", image_path: str = "",
                        kind: str = "furrowed") -> tuple[bpy.types.Material, list]:
    """A new bark material and the datablocks created for it (see the module contract).

    ``image_path`` "" uses the generated, packed bark image of ``kind`` ("TreeGen_Bark" for
    the default, reused if present). Raises ValueError mentioning ``bark_image`` if the
    file cannot be read, ``bark_kind`` for an unknown kind.
    """
    return _build("bark", name, image_path, bark_texture_key(kind), _wire_bark)


def build_leaf_material(name: str = "Leaves", image_path: str = "", kind: str = "broad",
                        tint: str = "none", color=textures.DEFAULT_LEAF_COLOR
                        ) -> tuple[bpy.types.Material, list]:
    """A new alpha-clipped, double-sided leaf material and the datablocks created for it.

    ``image_path`` "" uses the generated, packed leaf card of ``kind`` and ``tint``
    ("TreeGen_Leaves" for the default, reused if present). Raises ValueError mentioning
    ``leaf_image`` if the file cannot be read, or the bad kind, tint or colour parameter.
    """
    return _build("leaves", name, image_path, leaf_texture_key(kind, tint, color), _wire_leaves)


def ensure_bark_material(name: str = "Bark", image_path: str = "",
                         kind: str = "furrowed") -> bpy.types.Material:
    """The TreeGen bark material called ``name`` with this image source; built if missing."""
    return (_existing("bark", name, image_path, bark_texture_key(kind))
            or build_bark_material(name, image_path, kind)[0])


def ensure_leaf_material(name: str = "Leaves", image_path: str = "", kind: str = "broad",
                         tint: str = "none", color=textures.DEFAULT_LEAF_COLOR
                         ) -> bpy.types.Material:
    """The TreeGen leaf material called ``name`` with this image source; built if missing."""
    return (_existing("leaves", name, image_path, leaf_texture_key(kind, tint, color))
            or build_leaf_material(name, image_path, kind, tint, color)[0])


def material_is_treegen(mat, kind: str | None = None) -> bool:
    """True if ``mat`` was made by this module (and is of ``kind``, if given)."""
    if mat is None:
        return False
    tag = mat.get("treegen")
    return tag in GENERATED_IMAGE_NAMES if kind is None else tag == kind


def image_path_of(mat) -> str | None:
    """The image source ``mat`` uses: a path as given, "" for the generated texture.

    None if the material's image node has lost its image (for example because the
    caller removed the image ``set_material_image`` returned, on a rollback), so that a
    comparison with any path says "needs setting".
    """
    node = _treegen_image_node(mat)
    if node is not None and node.image is None:
        return None
    return mat.get("treegen_image")


def texture_of(mat) -> str:
    """The key of the generated texture ``mat`` asks for (shown when its path is "")."""
    return mat.get("treegen_texture", DEFAULT_TEXTURES.get(mat.get("treegen"), ""))


def needs_image(mat, image_path: str, texture: str) -> bool:
    """Whether a TreeGen material must be re-pointed to show ``image_path`` (or, for "",
    the generated ``texture``)."""
    if image_path_of(mat) != image_path:
        return True
    return not image_path and texture_of(mat) != texture


def set_material_image(mat, image_path: str, texture: str | None = None) -> list:
    """Point a TreeGen material's image node at ``image_path`` ("" = the generated texture
    ``texture``, a key from ``bark_texture_key`` / ``leaf_texture_key``; None keeps the one
    the material asks for).

    Returns the datablocks created (the image, if it was not loaded before). A bad path
    raises ValueError naming the parameter and changes nothing. If an artist removed the
    image node, their node tree is left alone and only the recorded source changes. The
    Solid-mode colour follows a generated image unless an artist changed it.
    """
    kind = mat.get("treegen")
    if kind not in IMAGE_FIELDS:
        raise ValueError(f"material {mat.name!r} was not made by TreeGen")
    texture = texture_of(mat) if texture is None else texture
    node = _treegen_image_node(mat)
    created = []
    if node is not None:
        image, is_new = _image(kind, image_path, texture)
        created = [image] if is_new else []
        try:
            maps = {} if image_path else _generated_maps(kind, texture, created)
        except Exception:
            remove_datablocks(created)
            raise
        old = node.image
        node.image = image
        if old is not None and _same_colour(mat.diffuse_color, _viewport_colour(kind, old)):
            mat.diffuse_color = _viewport_colour(kind, image)
        _set_maps(mat, maps)
    mat["treegen_image"] = image_path
    mat["treegen_texture"] = texture
    return created


def image_state(mat):
    """A function that puts ``mat``'s image, recorded source and Solid-mode colour back as
    they are now: a rollback calls it before removing the images created since."""
    node = _treegen_image_node(mat)
    image = node.image if node is not None else None
    maps = map_images(mat)
    path, texture = mat.get("treegen_image"), mat.get("treegen_texture")
    colour = tuple(mat.diffuse_color)

    def restore():
        if node is not None:
            node.image = image
            _set_maps(mat, {m: i for m, i in maps.items() if i is not None})
        for key, value in (("treegen_image", path), ("treegen_texture", texture)):
            if value is None:
                mat.pop(key, None)
            else:
                mat[key] = value
        mat.diffuse_color = colour
    return restore


def map_images(mat) -> dict:
    """{map: image or None} for the map nodes (``MAPS``) ``mat`` still has."""
    nodes = mat.node_tree.nodes if mat.node_tree is not None else {}
    out = {}
    for name in MAPS.get(mat.get("treegen"), ()):
        node = nodes.get(MAP_NODE_NAMES[name])
        if node is not None:
            out[name] = node.image
    return out


@contextlib.contextmanager
def fbx_opacity_links():
    """For the duration, every TreeGen leaf material takes its Alpha straight from the
    image, so that Blender's FBX exporter writes the leaf opacity texture
    (TransparencyFactor): it reads a texture only from an image linked straight into a
    Principled BSDF socket, while glTF's alphaMode MASK needs the clip node between them
    (the module docstring). The clip's link is put back afterwards."""
    swapped = []
    for mat in bpy.data.materials:
        if mat.get("treegen") != "leaves" or mat.node_tree is None:
            continue
        nodes = mat.node_tree.nodes
        clip, image = nodes.get("TreeGen Alpha Clip"), nodes.get(IMAGE_NODE_NAME)
        bsdf = next((n for n in nodes if n.bl_idname == "ShaderNodeBsdfPrincipled"), None)
        if clip is None or image is None or bsdf is None or image.image is None:
            continue
        alpha = bsdf.inputs["Alpha"]
        if not alpha.is_linked or alpha.links[0].from_node != clip:
            continue   # an artist's own alpha: theirs to export
        mat.node_tree.links.new(image.outputs["Alpha"], alpha)
        swapped.append((mat, clip, alpha))
    try:
        yield
    finally:
        for mat, clip, alpha in swapped:
            mat.node_tree.links.new(clip.outputs["Value"], alpha)


def remove_datablocks(blocks) -> None:
    """Remove datablocks (as returned in ``created``) from bpy.data, most recent first."""
    for block in reversed(list(blocks)):
        collection = bpy.data.materials if isinstance(block, bpy.types.Material) else bpy.data.images
        if block.name in collection and collection[block.name] == block:
            collection.remove(block)


# --- building -------------------------------------------------------------------------------


def _build(kind: str, name: str, image_path: str, texture: str, wire
           ) -> tuple[bpy.types.Material, list]:
    created: list = []
    # The image first: it is the step that can fail on user input, and failing before
    # the material exists means there is nothing to clean up.
    image, image_is_new = _image(kind, image_path, texture)
    if image_is_new:
        created.append(image)
    try:
        maps = {} if image_path else _generated_maps(kind, texture, created)
        mat = bpy.data.materials.new(name)
        created.append(mat)
        mat["treegen"] = kind
        mat["treegen_image"] = image_path
        mat["treegen_texture"] = texture
        tree = _fresh_node_tree(mat)
        wire(mat, tree, image)
        _map_nodes(tree, kind)
        _set_maps(mat, maps)
    except Exception:
        remove_datablocks(created)
        raise
    return mat, created


def _existing(kind: str, name: str, image_path: str, texture: str):
    mat = bpy.data.materials.get(name)
    if (material_is_treegen(mat, kind) and mat.get("treegen_image") == image_path
            and (image_path or texture_of(mat) == texture)):
        return mat
    return None


def _fresh_node_tree(mat: bpy.types.Material) -> bpy.types.ShaderNodeTree:
    """The material's node tree, emptied.

    Blender 5.0 gives every new material a node tree and deprecates ``use_nodes``
    (touching it warns); 4.2 needs ``use_nodes = True`` to create the tree.
    """
    if bpy.app.version < (5, 0, 0):
        mat.use_nodes = True
    tree = mat.node_tree
    tree.nodes.clear()   # we build the whole graph, so start from a known state
    return tree


def _treegen_image_node(mat):
    """The image node this module made (by name), else the first image node, else None."""
    if mat.node_tree is None:
        return None
    nodes = mat.node_tree.nodes
    node = nodes.get(IMAGE_NODE_NAME)
    if node is None:
        node = next((n for n in nodes if n.bl_idname == "ShaderNodeTexImage"
                     and n.name not in MAP_NODE_NAMES.values()), None)
    return node


def _principled(tree, *, roughness: float):
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    out.location = (400, 0)
    bsdf = tree.nodes.new("ShaderNodeBsdfPrincipled")
    bsdf.location = (100, 0)
    # Specular stays at the default 0.5: anything else adds KHR_materials_specular.
    bsdf.inputs["Roughness"].default_value = roughness
    tree.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return bsdf


def _image_node(tree, image, extension: str):
    # No Vector input: the node samples the object's active (default) UV map.
    node = tree.nodes.new("ShaderNodeTexImage")
    node.name = node.label = IMAGE_NODE_NAME
    node.location = (-500, 0)
    node.image = image
    node.extension = extension
    return node


def _wire_bark(mat, tree, image) -> None:
    bsdf = _principled(tree, roughness=0.9)
    tex = _image_node(tree, image, "REPEAT")   # U wraps round the branch, V tiles along it
    # The relief comes as a tangent-space normal map (``_map_nodes``), never as a Bump node
    # from the colour: the glTF exporter would write the colour image as normalTexture.
    tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    mat.surface_render_method = "DITHERED"
    mat.diffuse_color = _viewport_colour("bark", image)


def _wire_leaves(mat, tree, image) -> None:
    bsdf = _principled(tree, roughness=0.55)
    bsdf.inputs["Transmission Weight"].default_value = LEAF_TRANSMISSION
    # EXTEND, not REPEAT: the quad spans the image once, and wrapping would blend the
    # transparent top row into the stalk pixels at the bottom edge.
    tex = _image_node(tree, image, "EXTEND")
    tree.links.new(tex.outputs["Color"], bsdf.inputs["Base Color"])
    clip = tree.nodes.new("ShaderNodeMath")
    clip.name = clip.label = "TreeGen Alpha Clip"
    clip.location = (-150, -250)
    clip.operation = "GREATER_THAN"
    clip.inputs[1].default_value = textures.ALPHA_CUTOFF
    tree.links.new(tex.outputs["Alpha"], clip.inputs[0])
    tree.links.new(clip.outputs["Value"], bsdf.inputs["Alpha"])
    # Fronds are single quads seen from both sides; glTF gets doubleSided from this.
    mat.use_backface_culling = False
    mat.surface_render_method = "DITHERED"
    mat.diffuse_color = _viewport_colour("leaves", image)


def _map_nodes(tree, kind: str) -> None:
    """The image nodes for ``kind``'s maps (images set by ``_set_maps``): the normal map
    through a tangent-space Normal Map node into the BSDF's Normal, the roughness straight
    into its Roughness. Both exporters read exactly this: glTF writes normalTexture and
    the roughness into metallicRoughnessTexture (green), FBX a NormalMap texture. Same UV
    map as the colour (the default one), same extension."""
    colour = tree.nodes[IMAGE_NODE_NAME]
    for i, name in enumerate(MAPS[kind]):
        node = tree.nodes.new("ShaderNodeTexImage")
        node.name = node.label = MAP_NODE_NAMES[name]
        node.location = (-500, -300 * (i + 1))
        node.extension = colour.extension
        if name == "normal":
            normal = tree.nodes.new("ShaderNodeNormalMap")
            normal.name = normal.label = NORMAL_MAP_NODE_NAME
            normal.location = (-200, -300)
            normal.space = "TANGENT"
            tree.links.new(node.outputs["Color"], normal.inputs["Color"])


def _map_targets(mat):
    """(map, image node, output socket, BSDF input) for each map node ``mat`` still has."""
    nodes = mat.node_tree.nodes
    bsdf = next((n for n in nodes if n.bl_idname == "ShaderNodeBsdfPrincipled"), None)
    out = []
    for name in MAPS.get(mat.get("treegen"), ()):
        node = nodes.get(MAP_NODE_NAMES[name])
        if node is None or bsdf is None:
            continue
        if name == "normal":
            normal = nodes.get(NORMAL_MAP_NODE_NAME)
            if normal is None:
                continue
            out.append((name, node, normal.outputs["Normal"], bsdf.inputs["Normal"]))
        else:
            out.append((name, node, node.outputs["Color"], bsdf.inputs["Roughness"]))
    return out


def _set_maps(mat, images: dict) -> None:
    """Show ``images`` ({map: image}) in ``mat``'s map nodes and link each into the BSDF;
    a map without an image (a user's colour image) is unlinked, so the BSDF falls back to
    its flat normal and its Roughness value. Nodes an artist removed are left alone."""
    links = mat.node_tree.links
    for name, node, output, target in _map_targets(mat):
        image = images.get(name)
        node.image = image
        linked = [link for link in target.links if link.from_socket == output]
        if image is None:
            for link in linked:
                links.remove(link)
        elif not target.is_linked:
            links.new(output, target)


def _viewport_colour(kind: str, image):
    mean = image.get("treegen_mean")
    return tuple(mean) if mean is not None else VIEWPORT_COLOURS[kind]


def _same_colour(a, b) -> bool:
    return all(abs(x - y) < 1e-6 for x, y in zip(a, b))


# --- images ---------------------------------------------------------------------------------


def _image(kind: str, image_path: str, texture: str):
    """(image, created_now) for ``kind``: the user's file, or the generated texture."""
    if image_path:
        return _load_user_image(kind, image_path)
    return _generated_image(kind, texture)


def _load_user_image(kind: str, image_path: str):
    field = IMAGE_FIELDS[kind]
    path = bpy.path.abspath(image_path)   # allow Blender's "//" blend-relative paths
    if not os.path.isfile(path):
        raise ValueError(f"{field}: image file not found: {image_path!r}")
    count = len(bpy.data.images)
    try:
        image = bpy.data.images.load(path, check_existing=True)
    except RuntimeError as exc:
        raise ValueError(f"{field}: cannot read image file {image_path!r}: {exc}") from None
    created = len(bpy.data.images) > count
    # Loading is lazy: an unreadable file still yields a datablock, with no pixels.
    if image.size[0] == 0 or image.size[1] == 0:
        if created:
            bpy.data.images.remove(image)
        raise ValueError(f"{field}: not a readable image file: {image_path!r}")
    return image, created


# Generating and PNG-encoding a 512 px texture costs 0.3-1.5 s; loading its PNG back takes
# under a millisecond. The first generated image of each (part, key) in a session fills this
# cache, from the disk cache (formats/texture_cache.py) when that has it, else by painting.
_png_cache: dict = {}
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _image_name(kind: str, texture: str, name: str = "color") -> str:
    base = GENERATED_IMAGE_NAMES[kind]
    base = base if texture == DEFAULT_TEXTURES[kind] else f"{base}_{texture}"
    return base + MAP_IMAGE_SUFFIXES.get(name, "")


def _texture_spec(texture: str) -> tuple[str, str, tuple]:
    """(kind, tint, color) from a texture key (see ``leaf_texture_key``)."""
    kind, _, rest = texture.partition("_")
    tint, _, hex_colour = rest.partition("_")
    color = textures.DEFAULT_LEAF_COLOR
    if hex_colour:
        color = tuple(int(hex_colour[i:i + 2], 16) / 255 for i in (0, 2, 4))
    return kind, tint or "none", color


def _generated_image(kind: str, texture: str, name: str = "color"):
    """(image, created_now) of the generated map ``name`` ("color" or one of ``MAPS``)."""
    for image in bpy.data.images:
        if (image.get("treegen") == kind and image.get("treegen_size") == GENERATED_SIZE
                and image.get("treegen_texture", DEFAULT_TEXTURES[kind]) == texture
                and image.get("treegen_map", "color") == name):
            return image, False
    if (kind, texture, name) not in _png_cache:
        _fill_cache(kind, texture, name)
    try:
        return _image_from_png(kind, texture, name, *_png_cache[kind, texture, name]), True
    except ValueError:   # bytes Blender cannot read back: paint them again, not from disk
        texture_store.forget(_disk_key(kind, texture, name))
        _fill_cache(kind, texture, name, from_disk=False)
        return _image_from_png(kind, texture, name, *_png_cache[kind, texture, name]), True


def _generated_maps(kind: str, texture: str, created: list) -> dict:
    """{map: image} of ``kind``'s generated maps, appending new images to ``created``."""
    out = {}
    for name in MAPS[kind]:
        image, is_new = _generated_image(kind, texture, name)
        if is_new:
            created.append(image)
        out[name] = image
    return out


def _surface(kind: str, texture: str) -> dict:
    """{map: RGBA pixels} of a generated texture: the colour and its maps, from one
    painting (core/textures ``bark_surface`` / ``leaf_surface``)."""
    name, tint, color = _texture_spec(texture)
    if kind == "bark":
        s = textures.bark_surface(GENERATED_SIZE, seed=0, kind=name)
        return {"color": s.color, "normal": s.normal, "roughness": normals.grey(s.roughness)}
    s = textures.leaf_surface(name, GENERATED_SIZE, seed=0, tint=tint, color=color)
    return {"color": s.color, "normal": s.normal}


def _disk_key(kind: str, texture: str, name: str) -> dict:
    return texture_cache.make_key(what="image", part=kind, texture=texture, map=name,
                                  size=GENERATED_SIZE)


def _fill_cache(kind: str, texture: str, name: str, *, from_disk: bool = True) -> None:
    """Put map ``name`` of (kind, texture) into the session's cache as PNG bytes: from the
    disk cache (blender/texture_store.py) when it holds a sound entry, else painted, with
    the part's other maps (one painting gives them all), and written to the disk cache."""
    found = texture_store.read(_disk_key(kind, texture, name)) if from_disk else None
    mean = found[1].get("mean") if found is not None else None
    if (isinstance(mean, list) and len(mean) == 4
            and all(isinstance(c, (int, float)) for c in mean)):
        _png_cache[kind, texture, name] = (found[0], [float(c) for c in mean])
        return
    for map_name, pixels in _surface(kind, texture).items():
        image = _render_generated(kind, texture, map_name, pixels)
        try:
            png, mean = bytes(image.packed_file.data), list(image["treegen_mean"])
        finally:
            bpy.data.images.remove(image)
        _png_cache[kind, texture, map_name] = (png, mean)
        texture_store.write(_disk_key(kind, texture, map_name), png, {"mean": mean})


def _render_generated(kind: str, texture: str, name: str, pixels: np.ndarray):
    height, width = pixels.shape[:2]
    image = bpy.data.images.new(_image_name(kind, texture, name), width, height,
                                alpha=name == "color")
    try:
        if name != "color":
            image.colorspace_settings.name = "Non-Color"   # data, not colours
        image.pixels.foreach_set(np.ascontiguousarray(pixels, np.float32).ravel())
        # Packing stores the pixels in the .blend (as PNG) and lets glTF embed them.
        image.pack()
        _tag_generated(image, kind, texture, name, _mean_colour(pixels))
    except Exception:
        bpy.data.images.remove(image)
        raise
    return image


def _image_from_png(kind: str, texture: str, map_name: str, png: bytes, mean: list):
    """A packed image from cached PNG bytes: a new image given the bytes as its packed
    file, then read as a file (Blender decodes it lazily, on first use, from the packed
    bytes). Half the time of images.load through a temporary file (0.23 ms an image, not
    0.5), with the same packed bytes, so the same pixels and the same exported files."""
    name = _image_name(kind, texture, map_name)
    # Blender decodes an image lazily (image.size would decode it: ~17 ms at 512 px), so
    # the bytes are checked for a PNG's signature and header here instead.
    if png[:8] != PNG_SIGNATURE or png[12:16] != b"IHDR":
        raise ValueError(f"cached image {name!r} is not a PNG")
    image = bpy.data.images.new(name, 1, 1)   # its size comes from the PNG once decoded
    try:
        image.pack(data=png, data_len=len(png))
        image.source = 'FILE'
        if map_name != "color":
            image.colorspace_settings.name = "Non-Color"
        image.filepath_raw = f"//{name}.png"
        _tag_generated(image, kind, texture, map_name, mean)
    except Exception:
        bpy.data.images.remove(image)
        raise
    return image


def _tag_generated(image, kind: str, texture: str, map_name: str, mean: list):
    name, tint, _ = _texture_spec(texture)
    image["treegen"] = kind
    if map_name != "color":
        image["treegen_map"] = map_name
    image["treegen_size"] = GENERATED_SIZE
    image["treegen_mean"] = mean
    image["treegen_texture"] = texture
    image["treegen_kind"] = name
    image["treegen_tint"] = tint


def _mean_colour(pixels: np.ndarray) -> list[float]:
    """Alpha-weighted mean colour, for the material's Solid-mode viewport colour."""
    a = pixels[..., 3:]
    rgb = (pixels[..., :3] * a).sum(axis=(0, 1)) / max(float(a.sum()), 1e-9)
    # Viewport colours are linear; the texture is sRGB.
    lin = np.where(rgb <= 0.04045, rgb / 12.92, ((rgb + 0.055) / 1.055) ** 2.4)
    return [float(c) for c in lin] + [1.0]
