"""The generated textures' disk cache in Blender: a new session (an empty session cache)
takes a texture from disk without painting it, and a damaged entry is painted again,
never a failure (materials.py, render_settings.py, blender/texture_store.py)."""

import bpy
import numpy as np
import pytest

from treegen_addon.blender import materials, render_settings, texture_store
from treegen_addon.core import textures
from treegen_addon.formats import texture_cache


@pytest.fixture
def cache(tmp_path, monkeypatch, clean_scene):
    """An empty disk cache in ``tmp_path`` and an empty session cache."""
    monkeypatch.setenv(texture_cache.CACHE_DIR_ENV, str(tmp_path))
    monkeypatch.setattr(materials, "_png_cache", {})
    render_settings.kind_opaque_share.cache_clear()
    yield tmp_path
    render_settings.kind_opaque_share.cache_clear()


def _new_session(monkeypatch):
    """What a new Blender session starts with: no images, nothing in the session cache."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    monkeypatch.setattr(materials, "_png_cache", {})
    render_settings.kind_opaque_share.cache_clear()


def _no_painting(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("painted although the disk cache has it")
    monkeypatch.setattr(materials, "_surface", refuse)
    monkeypatch.setattr(textures, "leaf_texture", refuse)


def _pixels(image):
    out = np.empty(len(image.pixels), np.float32)
    image.pixels.foreach_get(out)
    return out


def _bark_images():
    mat, _ = materials.build_bark_material("Bark", "", "plated")
    return {name: _pixels(node.image) for name, node in
            (("color", mat.node_tree.nodes[materials.IMAGE_NODE_NAME]),
             *((m, mat.node_tree.nodes[materials.MAP_NODE_NAMES[m]])
               for m in materials.MAPS["bark"]))}


def test_a_new_session_takes_the_textures_from_disk(cache, monkeypatch):
    painted = _bark_images()
    expected = textures.bark_texture(materials.GENERATED_SIZE, seed=0, kind="plated").ravel()
    assert np.abs(painted["color"] - expected).max() <= 1.0 / 255 + 1e-6
    assert len(list(cache.glob("*.bin"))) == 3          # the colour and its two maps
    _new_session(monkeypatch)
    _no_painting(monkeypatch)
    again = _bark_images()
    assert again.keys() == painted.keys()
    assert all(np.array_equal(again[name], painted[name]) for name in painted)
    image = bpy.data.images["TreeGen_Bark_plated"]
    assert image["treegen_kind"] == "plated" and image.packed_file is not None


@pytest.mark.parametrize("damage", ["not a png", "bad checksum", "bad mean"])
def test_a_damaged_entry_is_painted_again(cache, monkeypatch, damage):
    painted = _bark_images()
    key = materials._disk_key("bark", "plated", "color")
    png, values = texture_store.read(key)
    if damage == "not a png":     # a sound entry whose bytes are no image
        texture_cache.write(cache, key, b"GIF89a" + png[6:], values)
    elif damage == "bad checksum":
        body = next(p for p in cache.glob("*.bin") if p.read_bytes() == png)
        body.write_bytes(png[:100])
    else:
        texture_cache.write(cache, key, png, {"mean": "grey"})
    _new_session(monkeypatch)
    again = _bark_images()
    assert all(np.array_equal(again[name], painted[name]) for name in painted)
    # The entry is sound again: the next session takes it from disk.
    assert texture_store.read(key)[0] == png
    _new_session(monkeypatch)
    _no_painting(monkeypatch)
    assert np.array_equal(_bark_images()["color"], painted["color"])


def test_the_leaf_share_is_kept_too(cache, monkeypatch):
    share = render_settings.kind_opaque_share("needles")
    assert 0.0 < share < 1.0
    _new_session(monkeypatch)
    _no_painting(monkeypatch)
    assert render_settings.kind_opaque_share("needles") == share
    monkeypatch.undo()
    monkeypatch.setenv(texture_cache.CACHE_DIR_ENV, str(cache))
    key = texture_cache.make_key(what="opaque_share", kind="needles",
                                 size=render_settings.COVERAGE_SIZE,
                                 cutoff=textures.ALPHA_CUTOFF)
    texture_cache.write(cache, key, b"", {"share": 7.0})   # out of range: computed again
    render_settings.kind_opaque_share.cache_clear()
    assert render_settings.kind_opaque_share("needles") == share


def test_a_folder_that_cannot_be_written_still_builds(cache, monkeypatch, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the folder should be")
    monkeypatch.setenv(texture_cache.CACHE_DIR_ENV, str(blocker / "textures"))
    painted = _bark_images()
    expected = textures.bark_texture(materials.GENERATED_SIZE, seed=0, kind="plated").ravel()
    assert np.abs(painted["color"] - expected).max() <= 1.0 / 255 + 1e-6
