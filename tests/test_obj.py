"""OBJ/MTL input: every corner keeps the file's UV and normal through `bake mesh`, and each MTL
input becomes the material the MTL says (or a notice), checked on files written here by hand."""

from __future__ import annotations

import io
import json
import os
from pathlib import Path

import numpy as np
import pytest
from cli_contract import run_bumptool
from gltf_check import assert_valid, split_glb
from PIL import Image

from bumptool.errors import InputError
from bumptool.preprocess import meshio, obj

# A cube (Blender's 8 corners) with hard edges: each face its own normal (normal seams), a
# cross-shaped UV layout (UV seams), sides in "Red" and top/bottom in "Blue"; a wedge with a
# pentagon (fan triangulation), smooth normals and negative (relative) indices in "Blue"; and a
# loose triangle under `g` with material "Red" again, so "Red" spans two objects.
CUBE_V = [(-1, -1, -1), (1, -1, -1), (1, 1, -1), (-1, 1, -1),
          (-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1)]
CUBE_VT = [(0.25, 0.0), (0.5, 0.0), (0.25, 0.25), (0.5, 0.25), (0.0, 0.25), (0.75, 0.25),
           (0.0, 0.5), (0.25, 0.5), (0.5, 0.5), (0.75, 0.5), (1.0, 0.25), (1.0, 0.5),
           (0.25, 0.75), (0.5, 0.75), (0.25, 1.0), (0.5, 1.0)]
CUBE_VN = [(0, 0, -1), (0, 0, 1), (0, -1, 0), (1, 0, 0), (0, 1, 0), (-1, 0, 0)]
# (material, [(v, vt, vn), ...]) with 1-based indices
CUBE_F = [
    ("Red", [(1, 3, 3), (2, 4, 3), (6, 9, 3), (5, 8, 3)]),      # -y
    ("Red", [(2, 4, 4), (3, 6, 4), (7, 10, 4), (6, 9, 4)]),     # +x
    ("Red", [(3, 6, 5), (4, 11, 5), (8, 12, 5), (7, 10, 5)]),   # +y (wraps to u = 1)
    ("Red", [(4, 5, 6), (1, 3, 6), (5, 8, 6), (8, 7, 6)]),      # -x
    ("Blue", [(5, 8, 2), (6, 9, 2), (7, 14, 2), (8, 13, 2)]),   # +z
    ("Blue", [(4, 1, 1), (3, 2, 1), (2, 4, 1), (1, 3, 1)]),     # -z
]
WEDGE_V = [(3, 0, 0), (4, 0, 0), (4.5, 1, 0), (3.5, 1.8, 0.2), (2.6, 1, 0), (3.5, 0.5, 1)]
WEDGE_VT = [(0.0, 0.0), (1.0, 0.0), (1.0, 0.6), (0.5, 1.0), (0.0, 0.6), (0.5, 0.4)]
S3 = 1 / np.sqrt(3)
WEDGE_VN = [(0, 0, -1), (S3, -S3, S3), (-S3, S3, S3)]


def _fmt(values) -> str:
    return " ".join(f"{x:.9g}" for x in values)


def blender_obj(folder: Path) -> tuple[Path, dict[str, list]]:
    """Write the test OBJ/MTL/texture; return the OBJ and, per output mesh name, its expected
    triangles as lists of (position, uv, normal) corners, fan-triangulated by hand."""
    Image.fromarray(np.full((4, 4, 3), (200, 40, 40), np.uint8)).save(folder / "blue.png")
    (folder / "scene.mtl").write_text(
        "# Blender 4.1.1 MTL File: 'scene.blend'\n# www.blender.org\n\n"
        "newmtl Red\nNs 250.000000\nKa 1.000000 1.000000 1.000000\nKd 0.800000 0.050000 0.050000\n"
        "Ks 0.500000 0.500000 0.500000\nKe 0.000000 0.000000 0.000000\nNi 1.450000\nd 1.000000\n"
        "illum 2\n\nnewmtl Blue\nNs 250.000000\nKa 1.000000 1.000000 1.000000\n"
        "Kd 1.000000 1.000000 1.000000\nKs 0.500000 0.500000 0.500000\nKe 0.000000 0.000000 0.000000\n"
        "Ni 1.450000\nd 1.000000\nillum 2\nmap_Kd blue.png\n"
    )
    lines = ["# Blender 4.1.1", "# www.blender.org", "mtllib scene.mtl", "o Cube"]
    lines += [f"v {_fmt(p)}" for p in CUBE_V]
    lines += [f"vn {_fmt(n)}" for n in CUBE_VN]
    lines += [f"vt {_fmt(t)}" for t in CUBE_VT]
    lines.append("s off")
    expected: dict[str, list] = {}
    current = None
    for material, corners in CUBE_F:
        if material != current:
            lines.append(f"usemtl {material}")
            current = material
        lines.append("f " + " ".join(f"{v}/{t}/{n}" for v, t, n in corners))
        for i in range(1, len(corners) - 1):
            tri = [corners[0], corners[i], corners[i + 1]]
            expected.setdefault(f"Cube.{material}", []).append(
                [(CUBE_V[v - 1], CUBE_VT[t - 1], CUBE_VN[n - 1]) for v, t, n in tri])
    lines += ["o Wedge"] + [f"v {_fmt(p)}" for p in WEDGE_V]
    lines += [f"vn {_fmt(n)}" for n in WEDGE_VN] + [f"vt {_fmt(t)}" for t in WEDGE_VT]
    lines += ["s 1", "usemtl Blue"]
    # pentagon 1..5 with normal 1, then a triangle to the apex; negative indices count back
    pentagon = [(-6, -6, -3), (-5, -5, -3), (-4, -4, -3), (-3, -3, -3), (-2, -2, -3)]
    apex = [(-6, -6, -2), (-5, -5, -2), (-1, -1, -1)]
    for corners in (pentagon, apex):
        lines.append("f " + " ".join(f"{v}/{t}/{n}" for v, t, n in corners))
        resolved = [(6 + v, 6 + t, 3 + n) for v, t, n in corners]  # 0-based within the wedge
        for i in range(1, len(resolved) - 1):
            tri = [resolved[0], resolved[i], resolved[i + 1]]
            expected.setdefault("Wedge", []).append(
                [(WEDGE_V[v], WEDGE_VT[t], WEDGE_VN[n]) for v, t, n in tri])
    lines += ["g loose", "usemtl Red", "v 0 3 0", "v 1 3 0", "v 0 4 0", "vt 0 0", "vt 1 0",
              "vt 0 1", "f -3/-3/2 -2/-2/2 -1/-1/2"]
    expected["Wedge/loose"] = [[((0, 3, 0), (0, 0), CUBE_VN[1]), ((1, 3, 0), (1, 0), CUBE_VN[1]),
                                ((0, 4, 0), (0, 1), CUBE_VN[1])]]
    path = folder / "scene.obj"
    path.write_text("\n".join(lines) + "\n")
    return path, expected


def corner_table(mesh) -> np.ndarray:
    """(faces, 3, 8) position, uv, normal of every corner."""
    f = mesh.faces.astype(np.int64)
    return np.concatenate([mesh.positions[f], mesh.uvs[f], mesh.normals[f]], axis=2)


def expected_table(triangles) -> np.ndarray:
    return np.array([[np.r_[p, t, n] for p, t, n in tri] for tri in triangles], dtype=np.float64)


def test_every_corner_keeps_the_files_uv_and_normal_through_bake_mesh(tmp_path):
    src, expected = blender_obj(tmp_path)
    out = tmp_path / "scene.glb"
    result = run_bumptool(["bake", "mesh", str(src), "-o", str(out), "--json"], timeout=300, env=dict(os.environ))
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert_valid(out)
    assert {m["name"] for m in report["meshes"]} == set(expected)
    assert all(m["normals"] == "file" and not m["unwrapped"] for m in report["meshes"])
    # read the GLB back and compare every corner with the file, triangle by triangle
    back = {m.name: m for m in meshio.load_meshes(out)}
    assert set(back) == set(expected)
    for name, triangles in expected.items():
        np.testing.assert_allclose(corner_table(back[name]), expected_table(triangles), atol=2e-7,
                                   err_msg=name)
    # the seams are real: the cube's 8 positions become 24 (hard normals) + UV seam copies
    assert report["meshes"][0]["vertices_in"] == 16 and back["Cube.Blue"].vertex_count >= 8
    doc, _ = split_glb(out.read_bytes())
    materials = {m["name"]: m for m in doc["materials"]}
    assert materials["Red"]["pbrMetallicRoughness"]["baseColorFactor"] == pytest.approx([0.8, 0.05, 0.05, 1])
    assert "baseColorTexture" in materials["Blue"]["pbrMetallicRoughness"]
    assert "baseColorTexture" not in materials["Red"]["pbrMetallicRoughness"]
    # Blender writes specular (Ks, Ns) the renderer does not use: named once, in the notes
    unused = [n for n in report["notes"] if "the renderer does not use" in n]
    assert len(unused) == 1 and "Ks" in unused[0] and "Ns" in unused[0] and "Ke" not in unused[0]


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text)
    return path


QUAD = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"


def quad_obj(folder: Path, mtl: str, *, usemtl: str = "m") -> Path:
    write(folder, "q.mtl", mtl)
    return write(folder, "q.obj", f"mtllib q.mtl\n{QUAD}usemtl {usemtl}\nf 1/1/1 2/2/1 3/3/1 4/4/1\n")


def load(path: Path) -> tuple[list, list[str]]:
    notices: list[str] = []
    return meshio.load_meshes(path, notice=notices.append), notices


def normal_map_image(size: int = 16) -> Image.Image:
    y, x = np.mgrid[0:size, 0:size] / size
    n = np.stack([0.3 * np.sin(6 * x), 0.3 * np.cos(5 * y), np.ones_like(x)], -1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return Image.fromarray(np.round((n * 0.5 + 0.5) * 255).astype(np.uint8), "RGB")


def height_image(size: int = 16, mode: str = "L") -> Image.Image:
    y, x = np.mgrid[0:size, 0:size]
    return Image.fromarray(((x * 13 + y * 7) % 256).astype(np.uint8), "L").convert(mode)


@pytest.mark.parametrize(
    "statement, image, kind",
    [
        ("map_Bump -bm 0.5 n.png", normal_map_image, "normal"),  # Blender's normal maps
        ("bump -bm 0.5 n.png", lambda: height_image(), "height"),  # classic height bump
        ("map_Bump -bm 0.5 n.png", lambda: height_image(mode="RGB"), "height"),  # grey RGB
        ("norm -bm 0.5 n.png", lambda: height_image(mode="RGB"), "normal"),  # norm says so
    ],
)
def test_bump_statements_become_the_normal_or_height_map(tmp_path, statement, image, kind):
    img = image()
    img.save(tmp_path / "n.png")
    (quad,), notices = load(quad_obj(tmp_path, f"newmtl m\nKd 0.5 0.25 1\n{statement}\n"))
    mat = quad.material
    assert mat.base_color_factor == pytest.approx((0.5, 0.25, 1.0, 1.0))
    assert mat.base_color_texture is None
    got = mat.normal_texture if kind == "normal" else mat.height_texture
    other = mat.height_texture if kind == "normal" else mat.normal_texture
    assert got is not None and other is None
    assert len(notices) == (kind == "height")  # the renderer does not read a material height map
    np.testing.assert_array_equal(np.asarray(got.image), np.asarray(img))
    assert (mat.normal_scale if kind == "normal" else mat.height_scale) == 0.5


def test_classify_bump_map_on_coloured_non_normal_images():
    rng = np.random.default_rng(1)
    noise = Image.fromarray((rng.random((16, 16, 3)) * 255).astype(np.uint8), "RGB")
    assert obj.classify_bump_map(noise) == "height"  # mean z about 0, not a normal map
    assert obj.classify_bump_map(normal_map_image()) == "normal"
    assert obj.classify_bump_map(height_image(mode="I;16")) == "height"


def test_each_material_keeps_its_own_maps_and_the_height_map_survives_the_glb(tmp_path):
    normal_map_image().save(tmp_path / "a_n.png")
    height_image().save(tmp_path / "b_h.png")
    Image.fromarray(np.full((2, 2, 3), 9, np.uint8)).save(tmp_path / "a.png")
    write(tmp_path, "two.mtl", "newmtl A\nmap_Kd a.png\nmap_Bump a_n.png\n"
                               "newmtl B\nKd 0.1 0.2 0.3\nbump -bm 0.25 b_h.png\n"
                               "map_Kd -s 2 2 a.png\n")  # a.png again, tiled
    src = write(tmp_path, "two.obj", f"mtllib two.mtl\n{QUAD}o P\nusemtl A\nf 1/1/1 2/2/1 3/3/1\n"
                                     "usemtl B\nf 1/1/1 3/3/1 4/4/1\n")
    (a, b), notices = load(src)
    assert (a.name, b.name) == ("P.A", "P.B")
    # the height map is used (the relief's h); its -bm scale is not (the relief depth is the scene's)
    assert notices == ["two.obj: material inputs the renderer does not use: height map scale -bm "
                       "0.25 (the renderer takes the relief depth from relief_depth) in B"]
    assert a.material.normal_texture is not None and a.material.height_texture is None
    assert a.material.base_color_texture is not None
    assert b.material.height_texture is not None and b.material.normal_texture is None
    assert b.material.base_color_texture.transform["scale"] == [2.0, 2.0]
    assert a.material.base_color_texture.transform is None
    out = meshio.write_glb(tmp_path / "two.glb", [a, b])
    doc, _ = split_glb(out.read_bytes())
    assert len(doc["images"]) == 3  # a.png, a_n.png, b_h.png: each once
    back = meshio.load_meshes(out)
    assert back[1].material.height_scale == 0.25
    np.testing.assert_array_equal(np.asarray(back[1].material.height_texture.image),
                                  np.asarray(height_image()))
    assert back[0].material.height_texture is None


def test_missing_mtl_and_texture_files_are_notices_not_placeholders(tmp_path):
    src = write(tmp_path, "a.obj", f"mtllib gone.mtl\n{QUAD}usemtl m\nf 1/1/1 2/2/1 3/3/1\n")
    (mesh,), notices = load(src)
    assert mesh.material is None
    assert len(notices) == 1 and "material library 'gone.mtl' not found" in notices[0]
    (mesh,), notices = load(quad_obj(tmp_path, "newmtl m\nKd 0.2 0.4 0.6\nmap_Kd nothere.png\n"))
    assert mesh.material.base_color_texture is None  # no grey 2x2 stand-in
    assert mesh.material.base_color_factor == pytest.approx((0.2, 0.4, 0.6, 1.0))  # not 0.4 grey
    assert len(notices) == 1 and "map_Kd file 'nothere.png' not found" in notices[0]


def test_a_textured_ply_gets_no_colour_factor(tmp_path):
    Image.fromarray(np.full((2, 2, 3), 77, np.uint8)).save(tmp_path / "t.png")
    header = ("ply\nformat ascii 1.0\ncomment TextureFile t.png\nelement vertex 3\n"
              "property float x\nproperty float y\nproperty float z\nproperty float s\n"
              "property float t\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n")
    src = write(tmp_path, "t.ply", header + "0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n3 0 1 2\n")
    (mesh,), notices = load(src)
    assert mesh.material.base_color_factor == (1.0, 1.0, 1.0, 1.0)
    assert mesh.material.base_color_texture is not None and notices == []
    (tmp_path / "t.png").unlink()
    (mesh,), notices = load(src)
    assert mesh.material is None and len(notices) == 1 and "'t.png' not found" in notices[0]


def test_jpeg_textures_stay_jpeg_bytes_through_bake_mesh(tmp_path):
    rng = np.random.default_rng(0)
    buf = io.BytesIO()
    Image.fromarray((rng.random((32, 32, 3)) * 255).astype(np.uint8)).save(buf, format="JPEG", quality=80)
    (tmp_path / "wood.jpg").write_bytes(buf.getvalue())
    src = quad_obj(tmp_path, "newmtl m\nmap_Kd -s 4 2 1 -o 0.5 0.25 wood.jpg\n")
    out = tmp_path / "q.glb"
    result = run_bumptool(["bake", "mesh", str(src), "-o", str(out)], timeout=300)
    assert result.returncode == 0, result.stderr
    assert_valid(out)
    doc, binary = split_glb(out.read_bytes())
    (image,) = doc["images"]
    view = doc["bufferViews"][image["bufferView"]]
    assert image["mimeType"] == "image/jpeg"
    assert binary[view["byteOffset"]: view["byteOffset"] + view["byteLength"]] == buf.getvalue()
    # -s / -o became KHR_texture_transform in glTF's v-down space: offset_v = 1 - s_v - o_v
    info = doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]
    transform = info["extensions"]["KHR_texture_transform"]
    assert transform == {"offset": [0.5, 1 - 2 - 0.25], "scale": [4.0, 2.0]}
    assert doc["extensionsUsed"] == ["KHR_texture_transform"]


def test_mtl_transform_maps_the_same_texel_as_the_obj_would():
    """u' = s u + o (v up) must equal the glTF transform applied to (u, 1 - v), flipped back."""
    scale, offset = (4.0, 2.0), (0.5, 0.25)
    gl = {"offset": [offset[0], 1 - scale[1] - offset[1]], "scale": list(scale)}
    u, v = 0.3, 0.7
    mtl_v = scale[1] * v + offset[1]
    gltf_v = gl["scale"][1] * (1 - v) + gl["offset"][1]
    assert 1 - gltf_v == pytest.approx(mtl_v)
    assert gl["scale"][0] * u + gl["offset"][0] == pytest.approx(scale[0] * u + offset[0])


def test_parse_map_options_and_file_names_with_spaces():
    assert obj.parse_map("-bm 1.0 my file.png") == ("my file.png", {"-bm": ["1.0"]})
    assert obj.parse_map("-s 2 2 -clamp on tex.png") == ("tex.png", {"-s": ["2", "2"], "-clamp": ["on"]})
    assert obj.parse_map("-o 1 tex.png") == ("tex.png", {"-o": ["1"]})
    assert obj.parse_map("tex.png") == ("tex.png", {})


def test_negative_indices_polygons_and_partial_attributes(tmp_path):
    src = write(tmp_path, "p.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 1.5 0\n"
                                   "f -5 -4 -3 -2 -1\nf 1 2 3\n")
    (mesh,), notices = load(src)
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 1, 2]])
    assert mesh.uvs is None and not mesh.extras["normals_from_file"]
    src = write(tmp_path, "q.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.5 0.5\nf 1/1 2 3\n")
    (mesh,), notices = load(src)
    assert any("2 of 3 vertices have no UV" in n for n in notices)
    np.testing.assert_array_equal(mesh.uvs, [[0.5, 0.5], [0, 0], [0, 0]])


@pytest.mark.parametrize(
    "text, problem",
    [
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "line 4: face index 0 (v); OBJ indices start at 1"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "line 4: face index 4 refers to a 'v' that does not exist"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/1 2/1 3/1\n", "refers to a 'vt' that does not exist (0 defined)"),
        ("v 0 0 0\nv 1 0\nv 0 1 0\nf 1 2 3\n", "line 2: 'v 1 0' is not 'v x y z'"),
        ("v 0 0 0\nv 1 0 zero\nv 0 1 0\nf 1 2 3\n", "line 2: 'v 1 0 zero' is not 'v x y z'"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3.5\n", "line 4: 'f 1 2 3.5' is not a face"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2 3\n", "has no faces (polylines only: 1 'l' line)"),
    ],
)
def test_malformed_obj_is_one_clear_error(tmp_path, text, problem):
    with pytest.raises(InputError) as error:
        meshio.load_meshes(write(tmp_path, "bad.obj", text))
    assert problem in str(error.value)


def test_what_the_obj_holds_but_bumptool_drops_is_announced(tmp_path):
    src = write(tmp_path, "c.obj", "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nusemtl paint\nf 1 2 3\n")
    (mesh,), notices = load(src)
    assert mesh.material is None
    assert any("vertex colours (v x y z r g b) are not used" in n for n in notices)
    assert any("uses material(s) paint but names no material library" in n for n in notices)
    np.testing.assert_array_equal(mesh.positions, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])


def test_a_face_index_too_large_for_int64_is_one_clear_error(tmp_path):
    src = write(tmp_path, "big.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n")
    with pytest.raises(InputError) as error:
        meshio.load_meshes(src)
    assert "face index too large" in str(error.value)


def test_windows_files_byte_order_marks_crlf_tabs_comments_and_continuations(tmp_path):
    write(tmp_path, "w.mtl", "\ufeffnewmtl m\r\nKd 0.25 0.5 0.75 # grey-blue\r\n")
    data = ("\ufeffmtllib w.mtl\r\n# a comment\r\n  v 0 0 0\r\nv\t1 0 0\r\nv 1 1 0 # tip\r\n"
            "v 0 1 \\\r\n 0\r\nusemtl m\r\nf 1 2 \\\r\n 3 4\r\n").encode("utf-8")
    (tmp_path / "w.obj").write_bytes(data)
    (mesh,), notices = load(tmp_path / "w.obj")
    assert notices == []
    np.testing.assert_array_equal(mesh.positions, [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    np.testing.assert_array_equal(mesh.faces, [[0, 1, 2], [0, 2, 3]])
    assert mesh.material.base_color_factor == pytest.approx((0.25, 0.5, 0.75, 1.0))


def test_values_past_float32_are_refused_or_replaced_without_numpy_warnings(tmp_path):
    huge = write(tmp_path, "huge.obj", "v 1e39 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\n")
    result = run_bumptool(["bake", "mesh", str(huge), "-o", str(tmp_path / "h.glb")], timeout=120)
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert "NaN or infinite coordinates" in result.stderr and "RuntimeWarning" not in result.stderr
    src = write(tmp_path, "n.obj", "v 1 0 0\nv 0 1 0\nv 0 0 1\nvn 1e300 1e300 0\nf 1//1 2//1 3//1\n")
    (mesh,), notices = load(src)
    assert notices == ["mesh 'n': the file's normals are unusable (NaN, infinite or too few); "
                       "computed (angle-weighted)"]
    np.testing.assert_allclose(mesh.normals, np.full((3, 3), 1 / np.sqrt(3)), atol=1e-6)


def test_an_absolute_windows_map_path_is_not_read_but_its_name_is_found_beside_the_model(tmp_path):
    Image.fromarray(np.full((2, 2, 3), 50, np.uint8)).save(tmp_path / "wood.png")
    (mesh,), notices = load(quad_obj(tmp_path, "newmtl m\nmap_Kd C:\\Users\\art\\tex\\wood.png\n"))
    assert mesh.material.base_color_texture is not None
    assert notices == ["q.mtl: map_Kd 'C:/Users/art/tex/wood.png' is an absolute path, not read; "
                       "using 'wood.png' from the model's folder"]
    with pytest.raises(InputError) as error:  # not beside the model: refused, not looked for
        load(quad_obj(tmp_path, "newmtl m\nmap_Kd C:\\Users\\art\\tex\\oak.png\n"))
    assert "names the absolute path 'C:/Users/art/tex/oak.png'" in str(error.value)


@pytest.mark.parametrize("form", ["{v}", "{v}/{t}", "{v}//{n}", "{v}/{t}/{n}"])
def test_the_one_form_fast_path_reads_what_the_per_corner_path_reads(form):
    rng = np.random.default_rng(len(form))
    faces = [[form.format(v=rng.integers(-9, 30) or 1, t=rng.integers(1, 40), n=rng.integers(-5, 9) or 2)
              for _ in range(rng.integers(3, 7))] for _ in range(50)]
    chunk = "".join("f " + " ".join(corners) + "\n" for corners in faces).encode()
    index, given, counts = obj._uniform_corners(chunk, len(faces))
    tokens = np.array(b" ".join(line[2:] for line in chunk.splitlines()).split())
    lines = obj._Lines(chunk)
    slow_index, slow_given = obj._corner_indices(lines, np.arange(len(faces)), tokens, Path("t.obj"))
    np.testing.assert_array_equal(index, slow_index)
    np.testing.assert_array_equal(given, slow_given)
    np.testing.assert_array_equal(counts, [len(c) for c in faces])
    # mixed forms, a '-' inside an index or a stray character leave it to the per-corner path
    for odd in (b"f 1/2/3 4 5\n", b"f 1 2-3 4\n", b"f 1 2 3a\n"):
        assert obj._uniform_corners(odd, 1) is None
