"""Hostile mesh inputs built here, through the real `bake mesh` CLI: paths a model names stay in
its folder tree (glTF URIs, OBJ mtllib, MTL maps), and odd files get one true line, exit 2."""

from __future__ import annotations

import base64
import json
import os
from pathlib import Path

import numpy as np
import pytest
from cli_contract import assert_refused, snapshot
from gltf_check import split_glb
from PIL import Image
from test_image_errors import bomb_header_png
from test_mesh_errors import good_glb, run_bake

from bumptool.errors import InputError
from bumptool.fileio import confined_path

SECRET = b"SECRET-BYTES-" * 8  # 104 bytes: enough for the 36-byte buffer below


def gltf_with_buffer(uri: str) -> str:
    return json.dumps({
        "asset": {"version": "2.0"}, "buffers": [{"uri": uri, "byteLength": 36}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}],
    })


def gltf_with_image(uri: str) -> str:
    """The good GLB as a .gltf with an inline buffer and one base-colour image at ``uri``."""
    doc, binary = split_glb(good_glb())
    doc["buffers"] = [{"uri": "data:application/octet-stream;base64," + base64.b64encode(binary).decode(),
                       "byteLength": len(binary)}]
    doc["images"] = [{"uri": uri}]
    doc["textures"] = [{"source": 0}]
    doc["materials"] = [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}]
    doc["meshes"][0]["primitives"][0]["material"] = 0
    return json.dumps(doc)


def setup_outside(tmp_path: Path) -> Path:
    """A secret file beside (outside) the model folder, and a PNG there."""
    (tmp_path / "secret.bin").write_bytes(SECRET)
    Image.fromarray(np.zeros((2, 2, 3), np.uint8)).save(tmp_path / "secret.png")
    return tmp_path / "in"


# a textured PLY naming {texture} (trimesh reads its texture through our checked resolver only)
PLY = ("ply\nformat ascii 1.0\ncomment TextureFile {texture}\nelement vertex 3\nproperty float x\n"
       "property float y\nproperty float z\nproperty float s\nproperty float t\nelement face 1\n"
       "property list uchar int vertex_indices\nend_header\n0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n")


# (id, model file name, model text, extra setup(folder), problem)
CASES = [
    ("gltf-absolute", "m.gltf", gltf_with_buffer("/etc/passwd"), None,
     "names the absolute path '/etc/passwd'"),
    ("gltf-proc", "m.gltf", gltf_with_buffer("/proc/self/environ"), None, "absolute path '/proc/self/environ'"),
    ("gltf-dotdot", "m.gltf", gltf_with_buffer("../secret.bin"), None, "outside the model's folder"),
    ("gltf-encoded-dotdot", "m.gltf", gltf_with_buffer("..%2Fsecret.bin"), None,
     "URI '..%2Fsecret.bin': names '../secret.bin', which lies outside the model's folder"),
    ("gltf-encoded-absolute", "m.gltf", gltf_with_buffer("%2Fetc%2Fpasswd"), None, "absolute path"),
    ("gltf-file-uri", "m.gltf", gltf_with_buffer("file:///etc/passwd"), None, "only relative file paths"),
    ("gltf-symlink-escape", "m.gltf", gltf_with_buffer("link.bin"),
     lambda d: os.symlink(d.parent / "secret.bin", d / "link.bin"), "outside the model's folder"),
    ("gltf-symlink-device", "m.gltf", gltf_with_buffer("zero.bin"),
     lambda d: os.symlink("/dev/zero", d / "zero.bin"), "outside the model's folder"),
    ("gltf-fifo", "m.gltf", gltf_with_buffer("pipe.bin"), lambda d: os.mkfifo(d / "pipe.bin"), "is a FIFO"),
    ("gltf-image-absolute", "m.gltf", gltf_with_image("/PLACEHOLDER/secret.png"), None, "absolute path"),
    ("gltf-image-dotdot", "m.gltf", gltf_with_image("../secret.png"), None, "outside the model's folder"),
    ("gltf-image-bomb", "m.gltf", gltf_with_image("bomb.png"),
     lambda d: (d / "bomb.png").write_bytes(bomb_header_png(13000, 13000)),
     "image 0: image header claims 13000x13000 = 169000000 pixels, over the limit"),
    ("ply-texture-fifo", "p.ply", PLY.format(texture=" pipe.png"), lambda d: os.mkfifo(d / "pipe.png"),
     "names 'pipe.png', which is a FIFO"),
    ("ply-texture-dotdot", "p.ply", PLY.format(texture="../secret.png"), None,
     "names '../secret.png', which lies outside the model's folder"),
    ("ply-texture-bomb", "p.ply", PLY.format(texture="bomb.png"),
     lambda d: (d / "bomb.png").write_bytes(bomb_header_png(13000, 13000)),
     "texture 'bomb.png': image header claims 13000x13000"),
    ("obj-mtllib-dotdot", "m.obj", "mtllib ../evil.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
     lambda d: (d.parent / "evil.mtl").write_text("newmtl x\n"), "'../evil.mtl', which lies outside"),
    ("obj-mtllib-absolute", "m.obj", "mtllib /etc/passwd\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", None,
     "absolute path '/etc/passwd'"),
    ("obj-face-index-0", "z.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", None,
     "face index 0 (v); OBJ indices start at 1"),
    ("obj-polyline", "l.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3 1\n", None, "polylines only"),
    ("obj-huge-coordinates", "big.obj", "v 1e20 0 0\nv 0 1e20 0\nv 0 0 1e20\nf 1 2 3\n", None,
     "coordinates up to 1e+20, beyond 1e+12"),
    ("obj-collapsed-extent", "far.obj", "v 1e9 0 0\nv 1000000000.001 0 0\nv 1e9 0.001 0\nf 1 2 3\n",
     None, "float32 steps, so its faces collapse"),
    ("obj-one-point", "dot.obj", "v 0 0 0\nv 0 0 0\nv 0 0 0\nf 1 2 3\n", None,
     "has all its vertices at one point (zero extent)"),
]


@pytest.mark.parametrize("name, text, setup, problem", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_hostile_model_paths_and_geometry(tmp_path, name, text, setup, problem):
    folder = setup_outside(tmp_path)
    folder.mkdir()
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    if setup is not None:
        setup(folder)
    src = folder / name
    src.write_text(text.replace("/PLACEHOLDER", str(tmp_path)))
    before = snapshot(tmp_path)  # the input and what lies around it as they were, the output folder empty
    result = run_bake(src, out_dir / "result.glb")
    assert_refused(result, src.name, problem, stdout="", unchanged=before, absent=(out_dir / "result.glb",))
    assert SECRET.decode()[:12] not in result.stderr


def test_an_mtl_map_outside_the_folder_is_refused_naming_the_mtl(tmp_path):
    folder = setup_outside(tmp_path)
    folder.mkdir()
    (folder / "m.mtl").write_text("newmtl x\nmap_Kd ../secret.png\n")
    src = folder / "m.obj"
    src.write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl x\nf 1/1 2/2 3/3\n")
    out = tmp_path / "out.glb"
    assert_refused(run_bake(src, out), str(folder / "m.mtl"), "'../secret.png', which lies outside", absent=(out,))


def glb_with(change) -> bytes:
    from gltf_check import join_glb

    doc, binary = split_glb(good_glb())
    change(doc)
    return join_glb(doc, binary)


def deep_json(doc):
    doc["extras"] = "DEEP"


def two_parents(doc):
    doc["nodes"] = [{"children": [2]}, {"children": [2]}, {"mesh": 0}]
    doc["scenes"] = [{"nodes": [0, 1]}]


def cycle(doc):
    doc["nodes"] = [{"children": [1]}, {"mesh": 0, "children": [0]}]  # each has one parent
    doc["scenes"] = [{"nodes": [0]}]


@pytest.mark.parametrize(
    "change, problem",
    [(deep_json, "nested too deeply"),
     (two_parents, "node 2 has two parents (nodes 0 and 1)"),
     (cycle, "has a cycle in its node hierarchy (node 0)")],
    ids=["json-100k-deep", "two-parents", "cycle"],
)
def test_hostile_glb_structure(tmp_path, change, problem):
    data = glb_with(change)
    if change is deep_json:  # 100,000 nested arrays in the JSON chunk
        doc, binary = split_glb(data)
        text = json.dumps(doc).replace('"DEEP"', "[" * 100_000 + "]" * 100_000).encode()
        text += b" " * (-len(text) % 4)
        import struct

        binary += b"\0" * (-len(binary) % 4)
        data = (struct.pack("<4sII", b"glTF", 2, 28 + len(text) + len(binary))
                + struct.pack("<II", len(text), 0x4E4F534A) + text
                + struct.pack("<II", len(binary), 0x004E4942) + binary)
    (tmp_path / "in").mkdir()
    (tmp_path / "out").mkdir()
    src = tmp_path / "in" / "m.glb"
    src.write_bytes(data)
    out = tmp_path / "out" / "r.glb"
    before = snapshot(tmp_path)
    assert_refused(run_bake(src, out), src.name, problem, stdout="", unchanged=before, absent=(out,))


def test_confined_path_accepts_the_folder_tree_and_names_what_it_refuses(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "a.png").write_bytes(b"x")
    os.symlink(tmp_path / "sub" / "a.png", tmp_path / "inside.png")  # a symlink that stays inside
    assert confined_path(tmp_path, "sub/a.png") == (tmp_path / "sub" / "a.png").resolve()
    assert confined_path(tmp_path, "sub/../sub/a.png") == (tmp_path / "sub" / "a.png").resolve()
    assert confined_path(tmp_path, "inside.png") == (tmp_path / "sub" / "a.png").resolve()
    assert confined_path(tmp_path, "missing.png") == tmp_path.resolve() / "missing.png"
    for bad, text in [("../x", "outside"), ("/etc/hosts", "absolute"), ("C:/x.png", "absolute"),
                      ("sub", "is a folder"), ("a\0b", "invalid path")]:
        with pytest.raises(InputError) as error:
            confined_path(tmp_path, bad, source=tmp_path / "model.gltf")
        assert text in error.value.problem and error.value.path == tmp_path / "model.gltf"


def test_mutated_obj_and_mtl_files_load_or_fail_with_one_input_error(tmp_path):
    """200 seeded random mutations of the Blender-style guard OBJ and its MTL (bytes flipped,
    cut out and inserted from an alphabet of OBJ syntax): each loads, or raises InputError,
    with no other exception and no warning."""
    import random
    import warnings

    from test_obj import blender_obj

    from bumptool.preprocess import meshio

    src, _ = blender_obj(tmp_path)
    base, mtl = src.read_bytes(), (tmp_path / "scene.mtl").read_bytes()
    rng = random.Random(20261215)
    alphabet = b" \n\t/-#\\0123456789.evfntlogusmrbp\r\x00\xff"
    outcomes = {"loaded": 0, "refused": 0}
    for i in range(200):
        data = bytearray(base)
        for _ in range(rng.randint(1, 8)):
            pos = rng.randrange(len(data))
            op = rng.random()
            if op < 0.4:
                data[pos] = rng.choice(alphabet)
            elif op < 0.7:
                del data[pos: pos + rng.randint(1, 20)]
            else:
                data[pos:pos] = bytes(rng.choice(alphabet) for _ in range(rng.randint(1, 5)))
        if i % 3 == 0:
            cut = rng.randrange(len(mtl))
            (tmp_path / "scene.mtl").write_bytes(mtl[:cut] + bytes(rng.choice(alphabet) for _ in range(3))
                                                 + mtl[cut:])
        path = tmp_path / f"m{i}.obj"
        path.write_bytes(bytes(data))
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            try:
                meshio.load_meshes(path, notice=lambda message: None)
                outcomes["loaded"] += 1
            except InputError as error:
                assert error.path is not None and "\n" not in str(error)
                outcomes["refused"] += 1
    print(outcomes)
    assert outcomes["loaded"] > 20 and outcomes["refused"] > 20, outcomes  # both paths exercised
