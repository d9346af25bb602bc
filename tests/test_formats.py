"""Formats artists use: OpenEXR heights and normals in and out, Draco/meshopt GLBs, FBX refused.

EXR float32 heights come through bit for bit and float normals go out unquantised; a corrupt
EXR is refused with one line. Draco GLBs (compressed here with DracoPy) decode to the same mesh;
meshopt GLBs and FBX files are refused with a line saying how to convert them.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from cli_contract import assert_refused, run_bumptool, snapshot

from bumptool.errors import InputError
from bumptool.preprocess import imageio, normalmap, pngwrite


def bumptool(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return run_bumptool(args, cwd=cwd, timeout=120)


def random_heights(shape=(33, 47), seed=0) -> np.ndarray:
    """float32 heights in [0, 1] that no 8- or 16-bit code can hold (random mantissas)."""
    return np.random.default_rng(seed).random(shape, dtype=np.float32)


def test_exr_float_heights_are_read_exactly(tmp_path):
    heights = random_heights()
    imageio.write_exr(tmp_path / "h.exr", heights)
    read, notices = imageio.read_height(tmp_path / "h.exr")
    assert read.dtype == np.float32 and np.array_equal(read, heights) and notices == []


def test_exr_half_and_rgb_channels(tmp_path):
    import OpenEXR

    half = random_heights(seed=1).astype(np.float16)
    OpenEXR.File({"type": OpenEXR.scanlineimage}, {"Z": half}).write(str(tmp_path / "z.exr"))
    assert np.array_equal(imageio.read_height(tmp_path / "z.exr")[0], half.astype(np.float32))
    rgb = np.stack([random_heights(seed=s) for s in range(3)], axis=-1)
    imageio.write_exr(tmp_path / "rgb.exr", rgb)
    assert np.array_equal(imageio.read_exr(tmp_path / "rgb.exr"), rgb)
    green, _ = imageio.read_height(tmp_path / "rgb.exr", channel="g")
    assert np.array_equal(green, rgb[..., 1])


def test_bake_normal_exr_to_exr_writes_float_normals(tmp_path):
    heights = random_heights()
    imageio.write_exr(tmp_path / "h.exr", heights)
    result = bumptool("bake", "normal", str(tmp_path / "h.exr"), "-o", str(tmp_path / "n.exr"),
                      "--strength", "5", "--convention", "directx")
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == f"wrote {tmp_path / 'n.exr'} (47x33, 32-bit)"
    written = imageio.read_exr(tmp_path / "n.exr")
    expected = normalmap.height_to_normal(heights, strength=5.0) * np.float32(0.5)
    expected[..., 1] *= -1
    expected += np.float32(0.5)
    assert written.dtype == np.float32 and np.array_equal(written, expected)
    # and a PNG from the same EXR: the 8-bit codes bake normal gives any height array
    png = bumptool("bake", "normal", str(tmp_path / "h.exr"), "-o", str(tmp_path / "n.png"))
    assert png.returncode == 0, png.stderr
    from PIL import Image

    assert np.array_equal(np.asarray(Image.open(tmp_path / "n.png")),
                          normalmap.encode_normal(normalmap.height_to_normal(heights)))


def test_bake_height_reads_and_writes_exr(tmp_path):
    y, x = np.mgrid[0:64, 0:64].astype(np.float32) * np.float32(2 * np.pi / 64)
    heights = (0.5 + 0.2 * np.sin(x) * np.cos(2 * y) + 0.1 * np.cos(3 * x + y)).astype(np.float32)
    normals = normalmap.height_to_normal(heights, strength=2.0, filter="sobel")
    imageio.write_exr(tmp_path / "n.exr", normalmap.encode_normal_float(normals))
    result = bumptool("bake", "height", str(tmp_path / "n.exr"), "-o", str(tmp_path / "h.exr"),
                      "--strength", "2", "--filter", "sobel", "--json")
    assert result.returncode == 0, result.stderr
    back = imageio.read_exr(tmp_path / "h.exr")
    assert back.dtype == np.float32 and back.min() == 0.0 and back.max() == 1.0
    # float in, float out: the integral matches the original heights up to scale and offset
    import json

    report = json.loads(result.stdout)
    restored = back * np.float32(report["range"]) + np.float32(report["minimum"])
    assert report["bits"] == 32
    assert np.abs(restored - (heights - heights.mean())).max() < 1e-4


def corrupt_exrs(tmp_path: Path) -> dict[str, Path]:
    imageio.write_exr(tmp_path / "good.exr", random_heights((64, 64)))
    data = (tmp_path / "good.exr").read_bytes()
    cases = {
        "truncated.exr": data[: len(data) // 2],
        "garbage.exr": imageio.EXR_MAGIC + b"not really an EXR header" * 4,
        "magic-only.exr": imageio.EXR_MAGIC,
    }
    for name, payload in cases.items():
        (tmp_path / name).write_bytes(payload)
    return {name: tmp_path / name for name in cases}


def test_corrupt_exr_is_refused_with_one_line(tmp_path):
    for name, path in corrupt_exrs(tmp_path).items():
        before = snapshot(tmp_path)
        result = bumptool("bake", "normal", str(path), "-o", str(tmp_path / f"{name}.png"))
        line = assert_refused(result, "corrupt", stdout="", unchanged=before)
        assert line.startswith(f"error: {path}: is "), (name, line)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["good.exr", *corrupt_exrs(tmp_path)])


def test_exr_pixel_budget_from_the_header(tmp_path, monkeypatch):
    imageio.write_exr(tmp_path / "h.exr", random_heights((40, 50)))
    monkeypatch.setenv(imageio.MAX_PIXELS_ENV, "1999")
    with pytest.raises(InputError, match="claims 50x40 = 2000 pixels, over the limit of 1999"):
        imageio.read_height(tmp_path / "h.exr")


# ------------------------------------------------------------------------------ compressed GLBs


def quad_mesh():
    from bumptool.preprocess.mesh import MeshData

    positions = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0], [0, 0, 1]], np.float64)
    faces = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4]], np.int64)
    uvs = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.25, 0.75]], np.float64)
    normals = np.array([[0, 0, 1]] * 4 + [[-1, 0, 0]], np.float64)
    return MeshData(positions=positions, faces=faces, normals=normals, uvs=uvs, name="quad")


def draco_glb(mesh) -> bytes:
    """A GLB whose one primitive is KHR_draco_mesh_compression data encoded here with DracoPy;
    its accessors keep count/type/min/max but no bufferView (the data is only in Draco)."""
    import DracoPy
    from gltf_check import join_glb, split_glb

    from bumptool.preprocess.gltf import glb_bytes

    doc, binary = split_glb(glb_bytes([mesh]))
    uv = mesh.uvs.astype(np.float64)
    uv[:, 1] = 1.0 - uv[:, 1]  # stored as glTF stores it
    encoded = DracoPy.encode(mesh.positions.astype(np.float64), mesh.faces.astype(np.uint32), quantization_bits=16,
                             tex_coord=uv, normals=mesh.normals.astype(np.float64), preserve_order=True)
    decoded = DracoPy.decode(encoded)
    ids = {attribute["attribute_type"]: attribute["unique_id"] for attribute in decoded.attributes}
    binary = binary + b"\0" * (-len(binary) % 4)
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(binary), "byteLength": len(encoded)})
    binary += encoded
    doc["buffers"][0]["byteLength"] = len(binary)
    prim = doc["meshes"][0]["primitives"][0]
    for name in ("POSITION", "NORMAL", "TEXCOORD_0", "TANGENT"):
        if name in prim["attributes"]:
            doc["accessors"][prim["attributes"][name]].pop("bufferView", None)
    prim["attributes"].pop("TANGENT", None)
    doc["accessors"][prim["indices"]].pop("bufferView", None)
    prim["extensions"] = {"KHR_draco_mesh_compression": {
        "bufferView": len(doc["bufferViews"]) - 1,
        "attributes": {"POSITION": ids[0], "NORMAL": ids[1], "TEXCOORD_0": ids[3]}}}
    doc["extensionsUsed"] = doc["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    return join_glb(doc, binary)


def test_draco_glb_is_decoded(tmp_path):
    from bumptool.preprocess import meshio

    mesh = quad_mesh()
    (tmp_path / "draco.glb").write_bytes(draco_glb(mesh))
    [loaded] = meshio.load_meshes(tmp_path / "draco.glb")
    assert np.array_equal(loaded.faces, mesh.faces)
    assert np.abs(loaded.positions - mesh.positions).max() <= 2.0 / (2**16 - 1)  # 16-bit quantisation
    assert np.allclose(loaded.uvs, mesh.uvs, atol=1e-6) and np.allclose(loaded.normals, mesh.normals, atol=1e-6)
    result = bumptool("bake", "mesh", str(tmp_path / "draco.glb"), "-o", str(tmp_path / "out.glb"), "--json")
    assert result.returncode == 0, result.stderr
    import json

    report = json.loads(result.stdout)
    assert (report["faces"], report["unwrapped"]) == (3, False)
    [baked] = meshio.load_meshes(tmp_path / "out.glb")
    assert np.allclose(baked.uvs[baked.faces], loaded.uvs[loaded.faces], atol=1e-6)


def test_broken_draco_data_is_refused(tmp_path):
    data = bytearray(draco_glb(quad_mesh()))
    from gltf_check import join_glb, split_glb

    doc, binary = split_glb(bytes(data))
    view = doc["bufferViews"][doc["meshes"][0]["primitives"][0]["extensions"]["KHR_draco_mesh_compression"]["bufferView"]]
    binary = bytearray(binary)
    binary[view["byteOffset"] : view["byteOffset"] + 8] = b"notdraco"
    (tmp_path / "bad.glb").write_bytes(join_glb(doc, bytes(binary)))
    result = bumptool("bake", "mesh", str(tmp_path / "bad.glb"), "-o", str(tmp_path / "out.glb"))
    assert result.returncode == 2
    line, = result.stderr.splitlines()
    assert line.startswith(f"error: {tmp_path / 'bad.glb'}: mesh 0 primitive 0: its KHR_draco_mesh_compression "
                           "data cannot be decoded")
    assert "gltf-transform" in line and not (tmp_path / "out.glb").exists()


def test_meshopt_fallback_buffer_is_refused_with_how_to_decompress(tmp_path):
    from gltf_check import join_glb, split_glb

    from bumptool.preprocess.gltf import glb_bytes

    doc, binary = split_glb(glb_bytes([quad_mesh()]))
    doc["buffers"].append({"byteLength": 64, "extensions": {"EXT_meshopt_compression": {"fallback": True}}})
    doc["bufferViews"][0]["buffer"] = 1
    doc["extensionsUsed"] = ["EXT_meshopt_compression"]  # used, not required: a fallback file
    (tmp_path / "m.glb").write_bytes(join_glb(doc, binary))
    result = bumptool("bake", "mesh", str(tmp_path / "m.glb"), "-o", str(tmp_path / "out.glb"))
    assert result.returncode == 2
    line, = result.stderr.splitlines()
    assert "EXT_meshopt_compression, which bumptool does not decode" in line
    assert "`gltfpack -noq -i IN.glb -o OUT.glb`" in line


def test_fbx_is_refused_with_how_to_convert(tmp_path):
    (tmp_path / "model.fbx").write_bytes(b"Kaydara FBX Binary  \x00\x1a\x00" + b"\0" * 40)
    result = bumptool("bake", "mesh", str(tmp_path / "model.fbx"), "-o", str(tmp_path / "model.glb"))
    assert result.returncode == 2
    assert result.stderr.splitlines() == [f"error: {tmp_path / 'model.fbx'}: is an FBX file, which bumptool "
                                          "does not read (a closed format without a maintained Python reader); "
                                          "convert it to glTF first, e.g. in Blender: File > Import > FBX (.fbx), "
                                          "then File > Export > glTF 2.0 (.glb)"]
    assert not (tmp_path / "model.glb").exists()


# ------------------------------------------------------------------------------ 16-bit PNG


def sub_filtered_png(codes: np.ndarray) -> bytes:
    """A grayscale PNG whose every row uses filter 1 (Sub), built by hand."""
    import struct
    import zlib

    raw = codes.astype(">u2").view(np.uint8).reshape(codes.shape[0], -1) if codes.dtype == np.uint16 else codes
    step = codes.dtype.itemsize
    sub = raw.copy()
    sub[:, step:] = raw[:, step:] - raw[:, :-step]  # uint8 arithmetic wraps, as PNG's does
    stream = zlib.compress(np.hstack([np.ones((len(raw), 1), np.uint8), sub]).tobytes())

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", codes.shape[1], codes.shape[0], 8 * step, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", stream) + chunk(b"IEND", b"")


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_grayscale_png_fast_path_matches_pillow(tmp_path, dtype):
    from PIL import Image

    top = np.iinfo(dtype).max
    codes = np.random.default_rng(3).integers(0, top + 1, (29, 31), dtype=dtype)
    (tmp_path / "sub.png").write_bytes(sub_filtered_png(codes))
    pngwrite.write_png(tmp_path / "up.png", codes)
    Image.fromarray(codes).save(tmp_path / "pillow.png")  # adaptive filters (Paeth...): Pillow reads it
    for name in ("sub.png", "up.png", "pillow.png"):
        assert np.array_equal(np.asarray(Image.open(tmp_path / name)).astype(dtype), codes), name
        height, notices = imageio.read_height(tmp_path / name)
        assert np.array_equal(height, codes.astype(np.float32) / np.float32(top)) and notices == [], name
    assert np.array_equal(imageio.read_png_simple(tmp_path / "sub.png"), codes)
    assert np.array_equal(imageio.read_png_simple(tmp_path / "up.png"), codes)
