"""Bad mesh inputs through the real CLI (`python -m bumptool bake mesh ...` in a subprocess).

Every case must exit with code 2, print exactly one line on stderr that names the file and the
problem, show no traceback, leave nothing at the output path (and no temporary file beside it),
and leave the input's bytes untouched (tests/cli_contract.py checks all of it).
"""

from __future__ import annotations

import json
import os
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest
from cli_contract import assert_refused, run_bumptool, snapshot
from gltf_check import join_glb, split_glb

from bumptool.preprocess import meshio
from bumptool.preprocess.mesh import MeshData

RANDOM = np.random.default_rng(7).bytes(3000)
TEXT = b"This is a plain text note, not a mesh.\nSecond line.\n"


def good_glb() -> bytes:
    import trimesh

    s = trimesh.creation.icosphere(1)
    return meshio.glb_bytes([MeshData(s.vertices, s.faces, name="ball")])


def patched_glb(change) -> bytes:
    doc, binary = split_glb(good_glb())
    binary = bytearray(binary)
    change(doc, binary)
    return join_glb(doc, bytes(binary))


def nan_positions(doc, binary):
    view = doc["bufferViews"][doc["accessors"][0]["bufferView"]]
    binary[view["byteOffset"] : view["byteOffset"] + 4] = struct.pack("<f", float("nan"))


def index_out_of_range(doc, binary):
    acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["indices"]]
    view = doc["bufferViews"][acc["bufferView"]]
    binary[view["byteOffset"] : view["byteOffset"] + 2] = struct.pack("<H", 999)


def points_mode(doc, binary):
    doc["meshes"][0]["primitives"][0]["mode"] = 0


def empty_indices(doc, binary):
    doc["accessors"][doc["meshes"][0]["primitives"][0]["indices"]]["count"] = 0


def meshopt(doc, binary):
    doc["extensionsUsed"] = doc["extensionsRequired"] = ["EXT_meshopt_compression"]


def broken_image(doc, binary):
    binary += b"\x89PNG\r\n\x1a\n broken"
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(binary) - 16, "byteLength": 16})
    doc["buffers"][0]["byteLength"] = len(binary)
    doc["images"] = [{"bufferView": len(doc["bufferViews"]) - 1, "mimeType": "image/png"}]
    doc["textures"] = [{"source": 0}]
    doc["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
    doc["meshes"][0]["primitives"][0]["material"] = 0


def truncated_glb() -> bytes:
    data = good_glb()
    return data[: len(data) // 2]


def truncated_chunk_glb() -> bytes:
    """Cut in half with the header's length patched: the BIN chunk then runs past the end."""
    data = bytearray(good_glb()[: len(good_glb()) // 2])
    data[8:12] = struct.pack("<I", len(data))
    return bytes(data)


def obj_text(*lines: str) -> bytes:
    return ("\n".join(lines) + "\n").encode()


def point_cloud_ply() -> bytes:
    import trimesh

    return trimesh.PointCloud(np.random.default_rng(0).random((20, 3))).export(file_type="ply")


TRIANGLE = ("v 0 0 0", "v 1 0 0", "v 0 1 0")

# (case id, file name, file bytes (None: create nothing; "dir": a folder), expected problem text)
CASES = [
    ("missing", "absent.obj", None, "no such file"),
    ("directory", "folder.glb", "dir", "is a directory"),
    ("zero-bytes-obj", "empty.obj", b"", "is empty (0 bytes)"),
    ("zero-bytes-glb", "empty.glb", b"", "is empty (0 bytes)"),
    ("text-glb", "note.glb", TEXT, "is not a GLB file"),
    ("text-gltf", "note.gltf", TEXT, "is not valid glTF JSON"),
    ("text-obj", "note.obj", TEXT, "contains no mesh"),
    ("text-ply", "note.ply", TEXT, "is not a valid PLY file"),
    ("text-stl", "note.stl", TEXT, "is not a valid STL file"),
    ("text-off", "note.off", TEXT, "could not be read as OFF"),
    ("random-glb", "noise.glb", RANDOM, "is not a GLB file"),
    ("random-gltf", "noise.gltf", RANDOM, "is not valid glTF JSON"),
    ("random-obj", "noise.obj", RANDOM, "is not a valid OBJ file"),
    ("random-ply", "noise.ply", RANDOM, "is not a valid PLY file"),
    ("random-stl", "noise.stl", RANDOM, "is not a valid STL file"),
    ("random-off", "noise.off", RANDOM, "is not a valid OFF file"),
    ("truncated-glb", "cut.glb", truncated_glb, "is truncated"),
    ("truncated-glb-chunk", "cut2.glb", truncated_chunk_glb, "is truncated"),
    ("no-faces-off", "flat.off", b"OFF\n3 0 0\n0 0 0\n1 0 0\n0 1 0\n", "has no faces"),
    ("no-faces-glb", "flat.glb", lambda: patched_glb(empty_indices), "has no faces"),
    ("point-cloud-ply", "cloud.ply", point_cloud_ply, "is a point cloud"),
    ("point-cloud-obj", "cloud.obj", obj_text(*TRIANGLE), "is a point cloud"),
    ("point-cloud-glb", "cloud.glb", lambda: patched_glb(points_mode), "is a point cloud"),
    ("nan-obj", "nan.obj", obj_text("v nan 0 0", *TRIANGLE[1:], "f 1 2 3"), "NaN or infinite"),
    ("inf-obj", "inf.obj", obj_text("v inf 0 0", *TRIANGLE[1:], "f 1 2 3"), "NaN or infinite"),
    ("nan-glb", "nan.glb", lambda: patched_glb(nan_positions), "NaN or infinite"),
    ("bad-index-glb", "index.glb", lambda: patched_glb(index_out_of_range), "face indices past"),
    ("meshopt-glb", "meshopt.glb", lambda: patched_glb(meshopt), "EXT_meshopt_compression"),  # Draco: test_formats.py
    ("broken-texture-glb", "texture.glb", lambda: patched_glb(broken_image), "image 0 could not be decoded"),
    ("missing-buffer-gltf", "ext.gltf",
     json.dumps({"asset": {"version": "2.0"}, "buffers": [{"uri": "gone.bin", "byteLength": 36}],
                 "bufferViews": [{"buffer": 0, "byteLength": 36}],
                 "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],
                 "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
                 "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}]}).encode(),
     "refers to buffer 0 file 'gone.bin', which does not exist"),
    ("malformed-gltf", "odd.gltf",
     b'{"asset": {"version": "2.0"}, "scene": "zero", "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}]}',
     "is a malformed glTF file"),
    ("unsupported-suffix", "mesh.xyz", b"0 0 0\n1 0 0\n0 1 0\n", "unsupported mesh format"),
]


def run_bake(src: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    return run_bumptool(["bake", "mesh", str(src), "-o", str(out), *extra], timeout=120, env=dict(os.environ))


@pytest.mark.parametrize("name, content, problem", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_mesh_input(tmp_path, name, content, problem):
    src_dir, out_dir = tmp_path / "in", tmp_path / "out"
    src_dir.mkdir()
    out_dir.mkdir()
    src = src_dir / name
    if content == "dir":
        src.mkdir()
    elif content is not None:
        src.write_bytes(content() if callable(content) else content)
    out = out_dir / "result.glb"
    before = snapshot(tmp_path)  # the input as it was, the output folder empty
    assert_refused(run_bake(src, out), src.name, problem, stdout="", unchanged=before, absent=(out,))


def test_output_equal_to_input_is_refused(tmp_path):
    src = tmp_path / "ball.glb"
    src.write_bytes(good_glb())
    before = snapshot(tmp_path)
    assert_refused(run_bake(src, src, "--force"), str(src), "the output path is the input file", unchanged=before)


@pytest.mark.parametrize(
    "out_name, problem",
    [("result.obj", "the output must be a .glb file"),
     ("missing-folder/result.glb", "the output folder does not exist")],
)
def test_unusable_output_path_is_refused(tmp_path, out_name, problem):
    src = tmp_path / "in" / "ball.glb"
    src.parent.mkdir()
    src.write_bytes(good_glb())
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out = out_dir / out_name
    before = snapshot(tmp_path)
    assert_refused(run_bake(src, out), problem, unchanged=before, absent=(out,))


def test_debug_shows_the_traceback(tmp_path):
    src = tmp_path / "noise.glb"
    src.write_bytes(RANDOM)
    result = run_bumptool(["--debug", "bake", "mesh", str(src), "-o", str(tmp_path / "out.glb")], timeout=120)
    assert result.returncode != 0
    assert "Traceback" in result.stderr and "InputError" in result.stderr
