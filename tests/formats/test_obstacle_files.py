"""Obstacle meshes read from files (formats/obstacle_files.py): OBJ, STL, glTF/GLB."""

from __future__ import annotations

import base64
import json
import struct

import numpy as np
import pytest

from treegen_addon.formats.obstacle_files import ObstacleFileError, read_obstacle_file, read_obstacles

TRI_Z_UP = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 3.0]]])


def _y_up(t):   # Blender Z up -> Y up file coordinates: (x, y, z) -> (x, z, -y)
    return np.stack([t[..., 0], t[..., 2], -t[..., 1]], axis=-1)


def test_obj_is_read_y_up_with_polygons_fanned(tmp_path):
    v = _y_up(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]]))
    path = tmp_path / "quad.obj"
    path.write_text("# quad\n" + "".join(f"v {a} {b} {c}\n" for a, b, c in v)
                    + "vn 0 1 0\nf 1//1 2//1 3//1 -1//1\n")
    tris = read_obstacle_file(path)
    assert tris.shape == (2, 3, 3)
    assert np.allclose(tris[0], [[0, 0, 0], [1, 0, 0], [1, 1, 0]])
    assert np.allclose(tris[1], [[0, 0, 0], [1, 1, 0], [0, 1, 0]])


def test_stl_binary_and_ascii_are_read_z_up(tmp_path):
    binary = tmp_path / "b.stl"
    binary.write_bytes(b"\0" * 80 + struct.pack("<I", 1)
                       + struct.pack("<12fH", 0, 0, 1, *TRI_Z_UP.ravel(), 0))
    ascii_ = tmp_path / "a.stl"
    ascii_.write_text("solid t\nfacet normal 0 0 1\nouter loop\n"
                      + "".join(f"vertex {a} {b} {c}\n" for a, b, c in TRI_Z_UP[0])
                      + "endloop\nendfacet\nendsolid t\n")
    for path in (binary, ascii_):
        assert np.allclose(read_obstacle_file(path), TRI_Z_UP)


def _gltf_doc(translation):
    pos = _y_up(TRI_Z_UP[0]).astype(np.float32).tobytes()
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"translation": translation, "children": [1]}, {"mesh": 0}],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],
           "bufferViews": [{"buffer": 0, "byteLength": len(pos)}],
           "buffers": [{"byteLength": len(pos)}]}
    return doc, pos


def test_gltf_and_glb_apply_node_transforms(tmp_path):
    doc, pos = _gltf_doc([5.0, 0.0, 0.0])
    doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(pos).decode()
    gltf = tmp_path / "t.gltf"
    gltf.write_text(json.dumps(doc))
    doc, pos = _gltf_doc([5.0, 0.0, 0.0])
    body = json.dumps(doc).encode()
    body += b" " * (-len(body) % 4)
    glb = tmp_path / "t.glb"
    glb.write_bytes(struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(body) + 8 + len(pos))
                    + struct.pack("<I4s", len(body), b"JSON") + body
                    + struct.pack("<I4s", len(pos), b"BIN\0") + pos)
    for path in (gltf, glb):
        assert np.allclose(read_obstacle_file(path), TRI_Z_UP + [5.0, 0.0, 0.0])
    assert read_obstacles([gltf, glb]).shape == (2, 3, 3)


@pytest.mark.parametrize("name, content, message", [
    ("wall.ply", b"ply", "not a mesh file TreeGen reads"),
    ("missing.obj", None, "cannot read it"),
    ("empty.obj", b"v 0 0 0\n", "holds no triangles"),
    ("bad.obj", b"v 0 0 0\nf 1 2 3\n", "vertex that does not exist"),
    ("bad.glb", b"not a glb at all", "not a readable GLB file"),
    ("nan.obj", b"v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", "not finite"),
])
def test_bad_files_name_the_file_and_the_problem(tmp_path, name, content, message):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(ObstacleFileError, match=message) as err:
        read_obstacle_file(path)
    assert name in str(err.value) and "--obstacles" in str(err.value)
