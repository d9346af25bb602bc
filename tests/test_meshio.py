"""Mesh files: the trimesh loaders, our glTF reader and GLB writer, against trimesh and the validator."""

from __future__ import annotations

import json

import numpy as np
import pytest
from gltf_check import assert_valid, join_glb, split_glb
from PIL import Image

from bumptool.preprocess import meshio
from bumptool.preprocess.mesh import MeshData


def sphere_with_uvs(subdivisions: int = 2) -> MeshData:
    import trimesh

    s = trimesh.creation.icosphere(subdivisions)
    p = np.asarray(s.vertices)
    uv = np.c_[0.5 + np.arctan2(p[:, 1], p[:, 0]) / (2 * np.pi), 0.5 + np.arcsin(p[:, 2]) / np.pi]
    return MeshData(p, s.faces, normals=s.vertex_normals, uvs=uv, name="ball")


def gradient_image(width: int = 16, height: int = 8) -> Image.Image:
    y, x = np.mgrid[0:height, 0:width]
    rgb = np.stack([x * 255 // (width - 1), y * 255 // (height - 1), (x + y) % 256], -1)
    return Image.fromarray(rgb.astype(np.uint8), "RGB")


def raw_accessor(path, name: str) -> np.ndarray:
    """Read an attribute of the first primitive straight from the GLB bytes (no reader involved)."""
    doc, binary = split_glb(path.read_bytes())
    acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"][name]]
    view = doc["bufferViews"][acc["bufferView"]]
    ncomp = {"VEC2": 2, "VEC3": 3, "VEC4": 4}[acc["type"]]
    start = view["byteOffset"] + acc.get("byteOffset", 0)
    return np.frombuffer(binary, np.float32, acc["count"] * ncomp, start).reshape(-1, ncomp)


def test_glb_writer_output_passes_the_validator_and_round_trips(tmp_path):
    mesh = sphere_with_uvs()
    rng = np.random.default_rng(0)
    t = np.cross(mesh.normals, [0.0, 0.0, 1.0]) + 1e-3
    tangents = np.c_[t / np.linalg.norm(t, axis=1, keepdims=True), np.where(rng.random(len(t)) < .5, -1.0, 1.0)]
    mesh = mesh.copy(tangents=tangents)
    out = meshio.write_glb(tmp_path / "ball.glb", [mesh])
    assert_valid(out)
    back = meshio.load_meshes(out)
    assert len(back) == 1 and back[0].name == "ball"
    np.testing.assert_allclose(back[0].positions, mesh.positions, atol=1e-7)
    np.testing.assert_array_equal(back[0].faces, mesh.faces)
    np.testing.assert_allclose(back[0].normals, mesh.normals, atol=1e-6)
    np.testing.assert_allclose(back[0].uvs, mesh.uvs, atol=1e-6)
    np.testing.assert_allclose(back[0].tangents, mesh.tangents, atol=1e-6)  # TANGENT kept on load
    assert back[0].extras["tangents_from_file"] and back[0].extras["uvs_from_file"]
    # the file stores glTF v = 1 - v
    np.testing.assert_allclose(raw_accessor(out, "TEXCOORD_0")[:, 1], 1 - mesh.uvs[:, 1], atol=1e-6)


def test_uvs_are_v_up_like_trimesh_reads_them(tmp_path):
    """trimesh flips glTF v on load (uv = 1 - v); our reader agrees with it, on trimesh's file."""
    import trimesh

    mesh = sphere_with_uvs(1)
    material = trimesh.visual.material.PBRMaterial(baseColorTexture=gradient_image())
    tm = trimesh.Trimesh(mesh.positions, mesh.faces, process=False,
                         visual=trimesh.visual.TextureVisuals(uv=mesh.uvs, material=material))
    path = tmp_path / "trimesh.glb"
    path.write_bytes(tm.export(file_type="glb"))
    stored_v = raw_accessor(path, "TEXCOORD_0")[:, 1]
    np.testing.assert_allclose(stored_v, 1 - mesh.uvs[:, 1], atol=1e-6)  # trimesh wrote 1 - v
    ours = meshio.load_meshes(path)[0]
    theirs = next(iter(trimesh.load(path).geometry.values()))
    np.testing.assert_allclose(ours.uvs, mesh.uvs, atol=1e-6)
    np.testing.assert_allclose(np.asarray(theirs.visual.uv), mesh.uvs, atol=1e-6)
    # and trimesh reads our file the same way
    meshio.write_glb(tmp_path / "ours.glb", [ours])
    again = next(iter(trimesh.load(tmp_path / "ours.glb").geometry.values()))
    np.testing.assert_allclose(np.asarray(again.visual.uv), mesh.uvs, atol=1e-6)


def test_materials_and_textures_round_trip(tmp_path):
    base = gradient_image()
    normal = Image.fromarray(np.full((4, 4, 3), (128, 128, 255), np.uint8))
    material = meshio.Material(
        name="painted", base_color_factor=(1.0, 0.5, 0.25, 1.0),
        base_color_texture=meshio.Texture(base, sampler={"wrapS": 33071, "wrapT": 33648}),
        normal_texture=meshio.Texture(normal), normal_scale=0.5,
        metallic_factor=0.0, roughness_factor=0.7, double_sided=True,
    )
    mesh = sphere_with_uvs(1)
    t = np.cross(mesh.normals, [0.0, 0.0, 1.0]) + 1e-3  # a normal texture needs TANGENT
    mesh = mesh.copy(material=material, tangents=np.c_[t / np.linalg.norm(t, axis=1, keepdims=True),
                                                       np.ones(len(t))])
    out = meshio.write_glb(tmp_path / "m.glb", [mesh, mesh.copy(name="twin")])
    assert_valid(out)
    back = meshio.load_meshes(out)
    assert [m.name for m in back] == ["ball", "twin"]
    got = back[0].material
    assert back[1].material is got  # one glTF material shared by both meshes
    assert got.name == "painted"
    assert got.base_color_factor == pytest.approx((1.0, 0.5, 0.25, 1.0))
    assert (got.metallic_factor, got.roughness_factor, got.normal_scale) == pytest.approx((0, 0.7, .5))
    assert got.double_sided
    np.testing.assert_array_equal(np.asarray(got.base_color_texture.image), np.asarray(base))
    np.testing.assert_array_equal(np.asarray(got.normal_texture.image), np.asarray(normal))
    assert got.base_color_texture.sampler["wrapS"] == 33071
    assert got.base_color_texture.sampler["wrapT"] == 33648
    doc, _ = split_glb(out.read_bytes())
    assert len(doc["images"]) == 2 and all(i["mimeType"] == "image/png" for i in doc["images"])


def test_scene_nodes_stay_separate_with_their_transforms(tmp_path):
    mesh = sphere_with_uvs(1)
    glb = meshio.glb_bytes([mesh])
    doc, binary = split_glb(glb)
    doc["nodes"] = [
        {"name": "left", "mesh": 0, "translation": [-3, 0, 0]},
        {"name": "parent", "translation": [0, 5, 0], "children": [2]},
        # a child, rotated 90° about z and mirrored in x: its winding must be reversed
        {"name": "mirrored", "mesh": 0, "rotation": [0, 0, np.sqrt(.5), np.sqrt(.5)], "scale": [-2, 2, 2]},
    ]
    doc["scenes"] = [{"nodes": [0, 1]}]
    path = tmp_path / "scene.glb"
    path.write_bytes(join_glb(doc, binary))
    left, mirrored = meshio.load_meshes(path)
    assert (left.name, mirrored.name) == ("left", "mirrored")
    np.testing.assert_allclose(left.positions, mesh.positions + [-3, 0, 0], atol=1e-6)
    p = mesh.positions.astype(np.float64)
    expected = np.c_[-2 * p[:, 1], -2 * p[:, 0], 2 * p[:, 2]] + [0, 5, 0]  # R_z(90°) · S(-2, 2, 2)
    np.testing.assert_allclose(mirrored.positions, expected, atol=1e-5)
    for m in (left, mirrored):
        tri = m.positions[m.faces.astype(np.int64)]
        face_n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        centre = m.positions.mean(axis=0)
        assert (np.einsum("ij,ij->i", face_n, tri.mean(axis=1) - centre) > 0).all()  # outward, CCW
        assert (np.einsum("ij,ij->i", m.normals, m.positions - centre) > 0).all()


def test_triangle_strips_and_fans(tmp_path):
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 2, 0]], np.float32)
    idx = np.arange(5, dtype=np.uint16)
    binary = positions.tobytes() + idx.tobytes()
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": len(binary) + (-len(binary) % 4)}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 60},
                        {"buffer": 0, "byteOffset": 60, "byteLength": 10}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 5, "type": "VEC3"},
                      {"bufferView": 1, "componentType": 5123, "count": 5, "type": "SCALAR"}],
        "meshes": [{"name": "strip", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 5}]},
                   {"name": "fan", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "mode": 6}]}],
        "nodes": [{"mesh": 0}, {"mesh": 1}],
        "scenes": [{"nodes": [0, 1]}],
    }
    path = tmp_path / "strips.glb"
    path.write_bytes(join_glb(doc, binary))
    strip, fan = meshio.load_meshes(path)
    np.testing.assert_array_equal(strip.faces, [[0, 1, 2], [1, 3, 2], [2, 3, 4]])
    np.testing.assert_array_equal(fan.faces, [[0, 1, 2], [0, 2, 3], [0, 3, 4]])
    assert not strip.extras["normals_from_file"]
    np.testing.assert_allclose(strip.normals, np.tile([0, 0, 1], (5, 1)), atol=1e-6)


def test_formats_through_trimesh_keep_normals_uvs_and_materials(tmp_path):
    (tmp_path / "tex.png").write_bytes(b"")
    gradient_image().save(tmp_path / "tex.png")
    (tmp_path / "quad.mtl").write_text("newmtl paint\nKd 1.0 0.5 0.25\nmap_Kd tex.png\n")
    (tmp_path / "quad.obj").write_text(
        "mtllib quad.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        "vn 0 0 1\nusemtl paint\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n"
    )
    (quad,) = meshio.load_meshes(tmp_path / "quad.obj")
    assert quad.extras["normals_from_file"] and quad.extras["uvs_from_file"]
    np.testing.assert_allclose(quad.uvs[:, 1], quad.positions[:, 1], atol=1e-7)  # OBJ v is up
    assert quad.material.base_color_factor[:3] == pytest.approx((1.0, 0.5, 0.25), abs=1 / 255)
    assert quad.material.metallic_factor == 0.0  # an MTL material is not a metal
    np.testing.assert_array_equal(
        np.asarray(quad.material.base_color_texture.image.convert("RGB")), np.asarray(gradient_image())
    )
    # no mtl: no placeholder material
    (tmp_path / "bare.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n")
    assert meshio.load_meshes(tmp_path / "bare.obj")[0].material is None


def test_gltf_with_external_buffer_and_image(tmp_path):
    """A .gltf whose buffer and texture are separate files next to it."""
    import base64

    base = gradient_image()
    mesh = sphere_with_uvs(1).copy(material=meshio.Material(base_color_texture=meshio.Texture(base)))
    glb = meshio.glb_bytes([mesh])
    doc, binary = split_glb(glb)
    image_view = doc["bufferViews"][doc["images"][0]["bufferView"]]
    png = binary[image_view["byteOffset"] : image_view["byteOffset"] + image_view["byteLength"]]
    (tmp_path / "tex.png").write_bytes(png)
    doc["images"] = [{"uri": "tex.png"}]
    (tmp_path / "data file.bin").write_bytes(binary)
    doc["buffers"] = [{"uri": "data%20file.bin", "byteLength": len(binary)}]
    (tmp_path / "ball.gltf").write_text(json.dumps(doc))
    assert_valid(tmp_path / "ball.gltf")
    (loaded,) = meshio.load_meshes(tmp_path / "ball.gltf")
    np.testing.assert_allclose(loaded.uvs, mesh.uvs, atol=1e-6)
    np.testing.assert_array_equal(np.asarray(loaded.material.base_color_texture.image), np.asarray(base))
    # the same buffer as a base64 data URI
    doc["buffers"] = [{"uri": "data:application/octet-stream;base64," + base64.b64encode(binary).decode(),
                       "byteLength": len(binary)}]
    (tmp_path / "inline.gltf").write_text(json.dumps(doc))
    (inline,) = meshio.load_meshes(tmp_path / "inline.gltf")
    np.testing.assert_array_equal(inline.faces, mesh.faces)


def test_jpeg_and_png_bytes_pass_through_a_glb_unchanged(tmp_path):
    import io

    rng = np.random.default_rng(5)
    buf = io.BytesIO()
    Image.fromarray((rng.random((16, 16, 3)) * 255).astype(np.uint8)).save(buf, format="JPEG")
    jpeg = meshio.texture_from_bytes(buf.getvalue(), "test image", tmp_path / "x.jpg")
    assert jpeg.mime_type == "image/jpeg" and jpeg.data == buf.getvalue()
    mesh = sphere_with_uvs(1).copy(material=meshio.Material(base_color_texture=jpeg))
    first = meshio.write_glb(tmp_path / "a.glb", [mesh])
    assert_valid(first)
    (back,) = meshio.load_meshes(first)
    second = meshio.write_glb(tmp_path / "b.glb", [back])
    for path in (first, second):
        doc, binary = split_glb(path.read_bytes())
        (image,) = doc["images"]
        view = doc["bufferViews"][image["bufferView"]]
        assert image["mimeType"] == "image/jpeg"
        assert binary[view["byteOffset"]: view["byteOffset"] + view["byteLength"]] == buf.getvalue()
    # an image without encoded bytes (made in memory) is written as PNG
    doc, _ = split_glb(meshio.glb_bytes([mesh.copy(material=meshio.Material(
        base_color_texture=meshio.Texture(gradient_image())))]))
    assert doc["images"][0]["mimeType"] == "image/png"
