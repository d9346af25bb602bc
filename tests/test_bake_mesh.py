"""`bumptool bake mesh` through the real CLI: each --unwrap mode, materials, scenes, the report,
the Khronos validator on every output, the 82k icosphere that crashes raw xatlas, a worker crash."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_contract import assert_refused, run_bumptool, snapshot
from gltf_check import assert_valid
from PIL import Image

from bumptool.preprocess import meshio
from bumptool.preprocess.mesh import MeshData

REPORT_KEYS = {
    "faces": int, "vertices_in": int, "vertices_out": int, "uv_charts": int, "unwrapped": bool,
    "mirrored_triangles": int, "degenerate_uv_triangles": int, "seconds": float,
}


def bumptool(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return run_bumptool(args, timeout=300, env={**os.environ, **(env or {})})


def bake(src: Path, out: Path, *extra: str, env: dict | None = None) -> dict:
    result = bumptool("bake", "mesh", str(src), "-o", str(out), "--json", *extra, env=env)
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""  # no progress bar when stderr is not a terminal
    report = json.loads(result.stdout)  # exactly one JSON object on stdout
    for key, kind in REPORT_KEYS.items():
        assert isinstance(report[key], kind), (key, report[key])
    assert report["output"] == str(out)
    assert_valid(out)
    return report


def grid(n: int = 12) -> MeshData:
    """A wavy n×n grid with UVs = (x, y): every UV triangle is healthy and unmirrored."""
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    z = 0.1 * np.sin(3 * x) * np.cos(2 * y)
    i = np.arange(n - 1)
    ii, jj = np.meshgrid(i, i)
    a = (jj * n + ii).ravel()
    faces = np.r_[np.c_[a, a + 1, a + n + 1], np.c_[a, a + n + 1, a + n]]
    return MeshData(np.c_[x.ravel(), y.ravel(), z.ravel()], faces, uvs=np.c_[x.ravel(), y.ravel()],
                    name="grid")


def write_obj(path: Path, mesh: MeshData, *, uvs: bool = True) -> Path:
    lines = [f"v {p[0]:.9g} {p[1]:.9g} {p[2]:.9g}" for p in mesh.positions]
    if uvs and mesh.uvs is not None:
        lines += [f"vt {u:.9g} {v:.9g}" for u, v in mesh.uvs]
        lines += [f"f {a}/{a} {b}/{b} {c}/{c}" for a, b, c in mesh.faces.astype(np.int64) + 1]
    else:
        lines += [f"f {a} {b} {c}" for a, b, c in mesh.faces.astype(np.int64) + 1]
    path.write_text("\n".join(lines) + "\n")
    return path


def sphere_glb(path: Path, subdivisions: int = 2) -> Path:
    """An icosphere GLB without UVs (read by our own glTF reader: no trimesh import, faster)."""
    import trimesh

    s = trimesh.creation.icosphere(subdivisions)
    return meshio.write_glb(path, [MeshData(s.vertices, s.faces, name="ball")])


def sphere_ply(path: Path, subdivisions: int = 2) -> Path:
    import trimesh

    trimesh.creation.icosphere(subdivisions).export(path)
    return path


def corner_uvs(mesh: MeshData) -> np.ndarray:
    return mesh.uvs[mesh.faces.astype(np.int64)]


def check_tangent_frames(mesh: MeshData) -> None:
    t = mesh.tangents
    np.testing.assert_allclose(np.linalg.norm(t[:, :3], axis=1), 1.0, atol=1e-5)
    assert set(np.unique(t[:, 3])) <= {-1.0, 1.0}
    assert np.abs(np.einsum("ij,ij->i", t[:, :3], mesh.normals)).max() < 1e-3


def test_auto_keeps_good_uvs(tmp_path):
    src = write_obj(tmp_path / "grid.obj", grid())
    report = bake(src, tmp_path / "grid.glb")
    assert report["unwrapped"] is False
    assert report["uv_charts"] == 1
    assert report["faces"] == 242 and report["vertices_in"] == 144
    assert report["mirrored_triangles"] == 0 and report["degenerate_uv_triangles"] == 0
    (out,) = meshio.load_meshes(tmp_path / "grid.glb")
    (inp,) = meshio.load_meshes(src)
    np.testing.assert_allclose(corner_uvs(out), corner_uvs(inp), atol=1e-6)  # the file's UVs
    np.testing.assert_allclose(out.positions[out.faces], inp.positions[inp.faces], atol=1e-6)
    check_tangent_frames(out)
    # tangents follow +u = +x on this grid
    assert (out.tangents[:, 0] > 0.9).all() and (out.tangents[:, 3] == 1).all()


def test_auto_unwraps_a_mesh_without_uvs(tmp_path):
    report = bake(sphere_ply(tmp_path / "ball.ply"), tmp_path / "ball.glb")
    assert report["unwrapped"] is True
    (entry,) = report["meshes"]
    assert entry["unwrap_reason"] == "the file has no UVs"
    assert entry["normals"] == "computed (angle-weighted)"
    assert report["uv_charts"] >= 6
    (out,) = meshio.load_meshes(tmp_path / "ball.glb")
    assert out.uvs.min() >= 0 and out.uvs.max() <= 1
    assert report["vertices_out"] == out.vertex_count > report["vertices_in"] == 162
    assert report["mirrored_triangles"] == 0  # the unwrap makes every chart wind counter-clockwise
    check_tangent_frames(out)


@pytest.mark.parametrize(
    "make_uvs, reason",
    [
        (lambda m: np.full((m.vertex_count, 2), 0.25), "all UVs are equal"),
        # a top-down projection of a box: the four sides get zero-area UV triangles
        (lambda m: m.positions[:, :2] + 0.5, "of the surface has zero-area UV triangles"),
    ],
)
def test_auto_unwraps_unusable_uvs(tmp_path, make_uvs, reason):
    import trimesh

    box = trimesh.creation.box()
    mesh = MeshData(box.vertices, box.faces, name="box")
    mesh = mesh.copy(uvs=make_uvs(mesh))
    report = bake(write_obj(tmp_path / "box.obj", mesh), tmp_path / "box.glb")
    assert report["unwrapped"] is True
    assert reason in report["meshes"][0]["unwrap_reason"]
    assert report["uv_charts"] == 6


def test_always_unwraps_even_good_uvs(tmp_path):
    src = meshio.write_glb(tmp_path / "grid_in.glb", [grid()])
    report = bake(src, tmp_path / "grid.glb", "--unwrap", "always")
    assert report["unwrapped"] is True and report["meshes"][0]["unwrap_reason"] == "--unwrap always"
    (out,) = meshio.load_meshes(tmp_path / "grid.glb")
    (inp,) = meshio.load_meshes(src)
    assert np.abs(corner_uvs(out) - corner_uvs(inp)).max() > 1e-3  # new UVs


def test_never_keeps_uvs_and_refuses_a_mesh_without_them(tmp_path):
    report = bake(meshio.write_glb(tmp_path / "grid_in.glb", [grid()]), tmp_path / "grid.glb",
                  "--unwrap", "never")
    assert report["unwrapped"] is False
    src = sphere_glb(tmp_path / "ball_in.glb")
    out = tmp_path / "ball.glb"
    before = snapshot(tmp_path)
    result = bumptool("bake", "mesh", str(src), "-o", str(out), "--unwrap", "never")
    assert_refused(result, str(src), "has no UVs", "--unwrap never", unchanged=before, absent=(out,))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ball_in.glb", "grid.glb", "grid_in.glb"]


def test_degenerate_and_mirrored_uv_triangles_are_counted(tmp_path):
    g = grid(13)  # a vertex column at x = 0.5
    uvs = g.uvs.copy()
    right = g.positions[:, 0] > 0.5 + 1e-9
    uvs[right, 0] = 1.0 - uvs[right, 0]  # the right half of the UVs mirrored onto the left half
    mirrored = right[g.faces.astype(np.int64)].any(axis=1)
    # plus three separate triangles whose corners share one UV: zero UV area
    extra_positions = np.array([[2, 0, 0], [3, 0, 0], [2, 1, 0]], float)[None] + np.arange(3)[:, None, None]
    n = g.vertex_count
    mesh = MeshData(
        np.r_[g.positions, extra_positions.reshape(-1, 3)],
        np.r_[g.faces, n + np.arange(9).reshape(3, 3)],
        uvs=np.r_[uvs, np.full((9, 2), 0.5)],
        name="grid",
    )
    report = bake(write_obj(tmp_path / "grid.obj", mesh), tmp_path / "grid.glb", "--unwrap", "never")
    assert report["unwrapped"] is False
    assert report["degenerate_uv_triangles"] == 3
    assert report["mirrored_triangles"] == int(mirrored.sum()) == 144
    (out,) = meshio.load_meshes(tmp_path / "grid.glb")
    check_tangent_frames(out)
    face_w = out.tangents[out.faces.astype(np.int64), 3][: g.face_count]
    assert (face_w[mirrored] == -1).all() and (face_w[~mirrored] == 1).all()


def test_materials_are_carried_over(tmp_path):
    """A GLB made by trimesh with a base-colour texture: factor, texture pixels and maps survive."""
    import trimesh

    rng = np.random.default_rng(3)
    texture = Image.fromarray((rng.random((32, 32, 3)) * 255).astype(np.uint8), "RGB")
    mr = Image.fromarray((rng.random((8, 8, 3)) * 255).astype(np.uint8), "RGB")
    material = trimesh.visual.material.PBRMaterial(
        name="painted", baseColorTexture=texture, baseColorFactor=[255, 128, 64, 255],
        metallicFactor=0.25, roughnessFactor=0.75, metallicRoughnessTexture=mr,
    )
    g = grid()
    tm = trimesh.Trimesh(g.positions, g.faces, process=False,
                         visual=trimesh.visual.TextureVisuals(uv=g.uvs, material=material))
    src = tmp_path / "painted.glb"
    src.write_bytes(tm.export(file_type="glb"))
    report = bake(src, tmp_path / "out.glb")
    assert report["unwrapped"] is False
    (out,) = meshio.load_meshes(tmp_path / "out.glb")
    mat = out.material
    assert mat.name == "painted"
    assert mat.base_color_factor == pytest.approx((1.0, 128 / 255, 64 / 255, 1.0), abs=1e-3)
    assert (mat.metallic_factor, mat.roughness_factor) == pytest.approx((0.25, 0.75))
    np.testing.assert_array_equal(np.asarray(mat.base_color_texture.image.convert("RGB")), np.asarray(texture))
    np.testing.assert_array_equal(
        np.asarray(mat.metallic_roughness_texture.image.convert("RGB")), np.asarray(mr)
    )
    # trimesh reads the texture back from our file too
    back = next(iter(trimesh.load(tmp_path / "out.glb").geometry.values()))
    np.testing.assert_array_equal(
        np.asarray(back.visual.material.baseColorTexture.convert("RGB")), np.asarray(texture)
    )


def test_scene_meshes_are_kept_separate(tmp_path):
    import trimesh

    scene = trimesh.Scene()
    g = grid()
    ball = trimesh.creation.icosphere(2)
    scene.add_geometry(trimesh.Trimesh(g.positions, g.faces, process=False,
                                       visual=trimesh.visual.TextureVisuals(uv=g.uvs)),
                       node_name="floor", geom_name="floor")
    scene.add_geometry(ball, node_name="ball_a", geom_name="ball",
                       transform=trimesh.transformations.translation_matrix([3, 0, 0]))
    scene.add_geometry(ball, node_name="ball_b", geom_name="ball",
                       transform=trimesh.transformations.translation_matrix([0, 0, 4]))
    src = tmp_path / "scene.glb"
    src.write_bytes(scene.export(file_type="glb"))
    report = bake(src, tmp_path / "out.glb")
    names = [m["name"] for m in report["meshes"]]
    assert sorted(names) == ["ball_a", "ball_b", "floor"]
    by_name = {m["name"]: m for m in report["meshes"]}
    assert by_name["floor"]["unwrapped"] is False and by_name["ball_a"]["unwrapped"] is True
    assert report["faces"] == 242 + 2 * 320
    out = {m.name: m for m in meshio.load_meshes(tmp_path / "out.glb")}
    np.testing.assert_allclose(out["ball_a"].positions.mean(0), [3, 0, 0], atol=0.05)
    np.testing.assert_allclose(out["ball_b"].positions.mean(0), [0, 0, 4], atol=0.05)


def test_the_82k_icosphere_unwraps_through_the_cli(tmp_path):
    """Raw xatlas segfaults on this mesh (test_unwrap); bake mesh cuts it and finishes."""
    src = sphere_ply(tmp_path / "ico6.ply", subdivisions=6)
    report = bake(src, tmp_path / "ico6.glb")
    assert report["faces"] == 81920 and report["unwrapped"] is True
    assert report["uv_charts"] > 0 and report["meshes"][0]["unwrap_retries"] == []
    (out,) = meshio.load_meshes(tmp_path / "ico6.glb")
    assert out.uvs.min() >= 0.0 and out.uvs.max() <= 1.0
    assert report["mirrored_triangles"] == 0


def test_a_worker_crash_is_a_clear_error_with_no_output(tmp_path):
    src = sphere_glb(tmp_path / "ball_in.glb")
    out = tmp_path / "ball.glb"
    before = snapshot(tmp_path)  # the input alone
    result = bumptool("bake", "mesh", str(src), "-o", str(out),
                      env={"BUMPTOOL_XATLAS_TEST_CRASH": "abort"})
    assert_refused(result, str(src), "xatlas crashed (SIGABRT)", unchanged=before, absent=(out,))
    assert [p.name for p in tmp_path.iterdir()] == ["ball_in.glb"]


def test_human_report_and_force(tmp_path):
    src = meshio.write_glb(tmp_path / "grid_in.glb", [grid()])
    out = tmp_path / "grid.glb"
    first = bumptool("bake", "mesh", str(src), "-o", str(out))
    assert first.returncode == 0, first.stderr
    assert first.stdout.startswith(f"wrote {out}: 1 mesh, 242 faces")
    assert "grid: 242 faces; UVs from the file: 1 charts" in first.stdout
    again = bumptool("bake", "mesh", str(src), "-o", str(out))
    assert again.returncode == 2 and "already exists (use --force to overwrite)" in again.stderr
    forced = bumptool("bake", "mesh", str(src), "-o", str(out), "--force", "--json")
    assert forced.returncode == 0 and json.loads(forced.stdout)["faces"] == 242


def test_progress_bar_on_a_terminal(tmp_path):
    """On a terminal (a pty here), stderr shows a rich progress bar with the unwrap stage."""
    pty = pytest.importorskip("pty")
    src = sphere_glb(tmp_path / "ball_in.glb", subdivisions=3)
    out = tmp_path / "ball.glb"
    master, slave = pty.openpty()
    proc = subprocess.Popen(
        [sys.executable, "-m", "bumptool", "bake", "mesh", str(src), "-o", str(out)],
        stdin=slave, stdout=slave, stderr=slave, env={**os.environ, "COLUMNS": "120", "TERM": "xterm"},
    )
    os.close(slave)
    captured = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:  # EIO once the child has closed the pty
            break
        if not chunk:
            break
        captured += chunk
    os.close(master)
    assert proc.wait(timeout=120) == 0
    text = captured.decode("utf-8", "replace")
    assert "ball: unwrapping (xatlas)" in text and "100%" in text
    assert "\x1b[2K" in text  # the bar is redrawn in place (and erased at the end)
    assert f"wrote {out}" in text


def test_a_files_tangents_are_kept_unless_regenerate(tmp_path):
    g = grid()
    from bumptool.preprocess.geometry import vertex_normals

    normals = vertex_normals(g.positions, g.faces)
    along_v = np.cross(normals, [1.0, 0.0, 0.0])  # deliberately not MikkTSpace's +u tangent
    along_v /= np.linalg.norm(along_v, axis=1, keepdims=True)
    tangents = np.c_[along_v, -np.ones(len(along_v))]
    src = meshio.write_glb(tmp_path / "in.glb", [g.copy(normals=normals, tangents=tangents)])
    report = bake(src, tmp_path / "kept.glb")
    assert report["meshes"][0]["tangents"] == "file"
    assert report["vertices_out"] == report["vertices_in"] == 144
    (kept,) = meshio.load_meshes(tmp_path / "kept.glb")
    np.testing.assert_allclose(kept.tangents, tangents, atol=1e-6)
    assert report["mirrored_triangles"] == 242  # w = -1 everywhere, as the file says
    report = bake(src, tmp_path / "new.glb", "--tangents", "regenerate")
    assert report["meshes"][0]["tangents"] == "MikkTSpace"
    (new,) = meshio.load_meshes(tmp_path / "new.glb")
    assert (new.tangents[:, 0] > 0.9).all() and (new.tangents[:, 3] == 1).all()  # +u = +x
    # unwrapping makes new UVs: the file's tangents no longer fit them and are regenerated
    report = bake(src, tmp_path / "unwrapped.glb", "--unwrap", "always")
    assert report["meshes"][0]["tangents"] == "MikkTSpace"


def test_texture_transform_is_kept_and_unused_inputs_are_named_once(tmp_path):
    from gltf_check import join_glb, split_glb

    texture = Image.fromarray(np.arange(48, dtype=np.uint8).reshape(4, 4, 3), "RGB")
    material = meshio.Material(name="tiled", base_color_texture=meshio.Texture(texture),
                               occlusion_texture=meshio.Texture(texture),
                               metallic_roughness_texture=meshio.Texture(texture))
    doc, binary = split_glb(meshio.glb_bytes([grid().copy(material=material)]))
    transform = {"offset": [0.25, 0.5], "scale": [4.0, 4.0], "rotation": 0.5}
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] = {
        "KHR_texture_transform": transform}
    doc["extensionsUsed"] = doc["extensionsRequired"] = ["KHR_texture_transform"]  # carried over
    doc["materials"][0]["emissiveFactor"] = [1.0, 0.5, 0.0]
    src = tmp_path / "tiled.glb"
    src.write_bytes(join_glb(doc, binary))
    report = bake(src, tmp_path / "out.glb")
    out_doc, _ = split_glb((tmp_path / "out.glb").read_bytes())
    info = out_doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]
    assert info["extensions"]["KHR_texture_transform"] == transform
    assert out_doc["extensionsUsed"] == ["KHR_texture_transform"]
    (note,) = [n for n in report["notes"] if "tiled.glb:" in n and "pbr" in n]  # one notice for the file
    pbr_part = note.split('used only with shading = "pbr": ', 1)[1]
    for part in ("metallic-roughness texture (tiled)", "occlusion texture (tiled)", "emissive (tiled)"):
        assert part in pbr_part


def test_a_missing_gltf_image_is_a_notice_and_the_mesh_still_bakes(tmp_path):
    import base64

    from gltf_check import split_glb

    material = meshio.Material(name="m", base_color_texture=meshio.Texture(
        Image.fromarray(np.zeros((2, 2, 3), np.uint8))))
    doc, binary = split_glb(meshio.glb_bytes([grid().copy(material=material)]))
    doc["buffers"] = [{"uri": "data:application/octet-stream;base64," + base64.b64encode(binary).decode(),
                       "byteLength": len(binary)}]
    doc["images"] = [{"uri": "gone.png"}]
    src = tmp_path / "m.gltf"
    src.write_text(json.dumps(doc))
    result = bumptool("bake", "mesh", str(src), "-o", str(tmp_path / "m.glb"))
    assert result.returncode == 0, result.stderr
    assert "note: m.gltf: image 0 file 'gone.png' not found" in result.stdout
    (out,) = meshio.load_meshes(tmp_path / "m.glb")
    assert out.material.base_color_texture is None
