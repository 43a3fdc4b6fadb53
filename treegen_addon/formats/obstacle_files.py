"""Obstacle meshes read from files for `treegen generate --obstacles` (no bpy).

Formats, by extension:

* ``.obj`` - Wavefront OBJ: ``v`` and ``f`` lines (polygons fanned into triangles, negative
  indices counted from the end); read as Y up, as Blender's OBJ exporter writes by default.
* ``.stl`` - binary or ASCII STL, read as Z up (STL has no convention; Blender's own STL
  exporter writes Z up).
* ``.glb`` / ``.gltf`` - glTF 2.0 (buffers in the glb, embedded as data URIs, or in files
  beside the .gltf): every mesh primitive of triangles of the default scene, with its
  nodes' transforms; glTF is Y up.

Y-up coordinates become Blender's Z up as Blender's importers turn them: (x, y, z) ->
(x, -z, y). Every triangle is returned in metres in the tree's space (the tree at the
origin). A file that cannot be read or holds no triangles raises ObstacleFileError naming
the file and what is wrong.
"""

from __future__ import annotations

import base64
import json
import math
import struct
from pathlib import Path

import numpy as np

from .gltf_json import read_glb

FORMATS = (".obj", ".stl", ".glb", ".gltf")
MAX_BYTES = 512 * 1024 * 1024
MAX_TRIANGLES = 5_000_000


class ObstacleFileError(ValueError):
    """An obstacle file that cannot be used."""


def box_triangles(lo, hi) -> np.ndarray:
    """(12, 3, 3) triangles of the axis-aligned box from corner ``lo`` to corner ``hi``
    (metres, Z up): the wall or roof a tree is grown beside, made without a file."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = np.array([[x, y, z] for z in (lo[2], hi[2]) for y in (lo[1], hi[1])
                  for x in (lo[0], hi[0])])
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    return np.array([t for a, b, cc, d in quads for t in ((c[a], c[b], c[cc]), (c[a], c[cc], c[d]))])


def read_obstacles(paths) -> np.ndarray:
    """The triangles (T, 3, 3) of every file in ``paths``, in order."""
    parts = [read_obstacle_file(Path(p)) for p in paths]
    tris = np.concatenate(parts) if parts else np.zeros((0, 3, 3))
    if len(tris) > MAX_TRIANGLES:
        raise ObstacleFileError(f"--obstacles: {len(tris)} triangles in all; at most "
                                f"{MAX_TRIANGLES} are allowed")
    return tris


def read_obstacle_file(path: Path) -> np.ndarray:
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ObstacleFileError(f"--obstacles {str(path)!r}: not a mesh file TreeGen reads "
                                f"(it reads {', '.join(FORMATS)})")
    try:
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise ObstacleFileError(f"--obstacles {str(path)!r}: {size} bytes; at most "
                                    f"{MAX_BYTES} are read")
        data = path.read_bytes()
    except OSError as err:
        raise ObstacleFileError(f"--obstacles {str(path)!r}: cannot read it "
                                f"({err.strerror or err})") from None
    try:
        if suffix == ".obj":
            tris = _y_up(_obj(data.decode("utf-8", errors="replace")))
        elif suffix == ".stl":
            tris = _stl(data)
        else:
            tris = _y_up(_gltf(data, suffix, path.parent))
    except ObstacleFileError:
        raise
    except (ValueError, KeyError, IndexError, TypeError, struct.error) as err:
        raise ObstacleFileError(f"--obstacles {str(path)!r}: not a readable "
                                f"{suffix[1:].upper()} file ({err})") from None
    if len(tris) == 0:
        raise ObstacleFileError(f"--obstacles {str(path)!r}: holds no triangles")
    if not np.isfinite(tris).all():
        raise ObstacleFileError(f"--obstacles {str(path)!r}: has coordinates that are not "
                                "finite numbers")
    return tris


def _y_up(tris: np.ndarray) -> np.ndarray:
    return np.stack([tris[..., 0], -tris[..., 2], tris[..., 1]], axis=-1)


def _obj(text: str) -> np.ndarray:
    verts, tris = [], []
    for line in text.splitlines():
        words = line.split()
        if not words:
            continue
        if words[0] == "v":
            verts.append([float(w) for w in words[1:4]])
        elif words[0] == "f":
            idx = []
            for w in words[1:]:
                i = int(w.split("/")[0])
                idx.append(i - 1 if i > 0 else len(verts) + i)
            for k in range(1, len(idx) - 1):
                tris.append((idx[0], idx[k], idx[k + 1]))
    if not tris:
        return np.zeros((0, 3, 3))
    v = np.array(verts, dtype=np.float64)
    t = np.array(tris, dtype=np.int64)
    if t.min() < 0 or t.max() >= len(v):
        raise ValueError("a face names a vertex that does not exist")
    return v[t]


def _stl(data: bytes) -> np.ndarray:
    if len(data) >= 84:
        count = struct.unpack_from("<I", data, 80)[0]
        if len(data) == 84 + 50 * count:
            rec = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)),
                                                      ("a", "<u2")]), count=count, offset=84)
            return rec["v"].astype(np.float64)
    text = data.decode("ascii", errors="strict")
    if not text.lstrip().startswith("solid"):
        raise ValueError("neither binary nor ASCII STL")
    verts = [[float(w) for w in line.split()[1:4]] for line in text.splitlines()
             if line.strip().startswith("vertex")]
    if len(verts) % 3:
        raise ValueError("a facet without three vertices")
    return np.array(verts, dtype=np.float64).reshape(-1, 3, 3)


_COMPONENTS = {5120: "i1", 5121: "u1", 5122: "<i2", 5123: "<u2", 5125: "<u4", 5126: "<f4"}
_WIDTH = {"SCALAR": 1, "VEC3": 3}


def _gltf(data: bytes, suffix: str, folder: Path) -> np.ndarray:
    if suffix == ".glb":
        doc, chunk = read_glb(data)
    else:
        doc, chunk = json.loads(data.decode("utf-8")), None
    buffers = []
    for i, buf in enumerate(doc.get("buffers", [])):
        uri = buf.get("uri")
        if uri is None:
            buffers.append(chunk or b"")
        elif uri.startswith("data:"):
            buffers.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            buffers.append((folder / uri).read_bytes())

    def accessor(index):
        acc = doc["accessors"][index]
        view = doc["bufferViews"][acc["bufferView"]]
        dtype = np.dtype(_COMPONENTS[acc["componentType"]])
        width = _WIDTH[acc["type"]]
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        stride = view.get("byteStride", dtype.itemsize * width)
        raw = buffers[view["buffer"]]
        rows = [np.frombuffer(raw, dtype=dtype, count=width, offset=start + r * stride)
                for r in range(acc["count"])] if stride != dtype.itemsize * width else None
        if rows is None:
            out = np.frombuffer(raw, dtype=dtype, count=acc["count"] * width, offset=start)
        else:
            out = np.concatenate(rows) if rows else np.zeros(0, dtype=dtype)
        return out.reshape(acc["count"], width) if width > 1 else out

    parts = []
    scene = doc.get("scenes", [{}])[doc.get("scene", 0)] if doc.get("scenes") else {}
    stack = [(n, np.eye(4)) for n in scene.get("nodes", range(len(doc.get("nodes", []))))]
    while stack:
        index, parent = stack.pop()
        node = doc["nodes"][index]
        matrix = parent @ _node_matrix(node)
        if "mesh" in node:
            for prim in doc["meshes"][node["mesh"]]["primitives"]:
                if prim.get("mode", 4) != 4:
                    continue
                pos = accessor(prim["attributes"]["POSITION"]).astype(np.float64)
                pos = pos @ matrix[:3, :3].T + matrix[:3, 3]
                idx = (accessor(prim["indices"]).astype(np.int64) if "indices" in prim
                       else np.arange(len(pos)))
                parts.append(pos[idx.reshape(-1, 3)])
        stack.extend((c, matrix) for c in node.get("children", []))
    return np.concatenate(parts) if parts else np.zeros((0, 3, 3))


def _node_matrix(node: dict) -> np.ndarray:
    if "matrix" in node:
        return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T
    t = node.get("translation", [0.0, 0.0, 0.0])
    x, y, z, w = node.get("rotation", [0.0, 0.0, 0.0, 1.0])
    s = node.get("scale", [1.0, 1.0, 1.0])
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3] = r * np.array(s)[None, :]
    m[:3, 3] = t
    if not all(math.isfinite(v) for v in m.ravel()):
        raise ValueError("a node transform that is not finite")
    return m
