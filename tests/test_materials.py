"""Material inputs on the render side (issue 7 §2, §3): the base-colour factor (glTF, MTL Kd),
KHR_texture_transform on the UVs, a missing height map as a flat relief with a notice,
DirectX and two-channel normal maps, EXIF orientation. Inputs are made here; the lighting is
one far light along the view, no ambient, no specular, no tone map, so a pixel is sRGB(base
colour x intensity)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from cli_contract import run_bumptool
from colour_check import srgb_decode, srgb_encode
from PIL import Image

from bumptool.preprocess import primitives
from bumptool.render.camera import OrbitCamera
from bumptool.render.scene import Light, Lighting, Scene, SceneObject, Transform

FACING = Transform(rotation=(90.0, 0.0, 0.0))  # the plane stood up: u along +X, v along +Y, facing +Z
FOV = 30.0
DISTANCE = 4.5  # the whole 2 x 2 plane in view
HALF = DISTANCE * math.tan(math.radians(FOV / 2.0))  # world half-extent of the frame at z = 0
CAMERA = OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=0.0, elevation=0.0, distance=DISTANCE, fov=FOV)
HEAD_ON = Light(position=(0.0, 0.0, 100.0), intensity=1.0, attenuation=(1.0, 0.0, 0.0))


@pytest.fixture
def renderer(egl_renderer):
    return egl_renderer


def lit(objects, lights=(HEAD_ON,)) -> Scene:
    return Scene(objects=list(objects), lights=list(lights), background=(0.0, 0.0, 0.0),
                 lighting=Lighting(ambient=0.0, specular=0.0, diffuse=1.0, tone_map=False))


def draw(renderer, scene, size=(160, 160), camera=CAMERA, technique=None) -> np.ndarray:
    image, stats = renderer.render_image(scene, size, camera, technique=technique)
    for entry in stats.objects:
        assert entry.error is None, entry.error
    return image


def centre(image: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    return image[h // 2 - 2:h // 2 + 2, w // 2 - 2:w // 2 + 2].reshape(-1, 3).astype(float).mean(axis=0)


def facing_plane_mesh(material=None, subdivisions: int = 1):
    """The built-in plane's mesh with its positions turned to face +Z (identity transform)."""
    mesh = primitives.plane(subdivisions=subdivisions)
    rotate = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], np.float32)  # +Y -> +Z, -Z -> +Y
    return mesh.copy(positions=mesh.positions @ rotate.T, normals=mesh.normals @ rotate.T,
                     material=material, name="card")


# ------------------------------------------------------------------------ base colour factor


def test_gltf_base_color_factor_multiplies_the_base_colour(renderer, tmp_path):
    """A GLB (the project's writer) with baseColorFactor and no texture renders that colour;
    with a texture, texture x factor (linear)."""
    from bumptool.preprocess.meshio import Material, Texture, write_glb
    from bumptool.render.scene_reader import scene_from_mesh

    brown = (0.6, 0.3, 0.1, 1.0)
    write_glb(tmp_path / "brown.glb", [facing_plane_mesh(Material(base_color_factor=brown))])
    scene = scene_from_mesh(tmp_path / "brown.glb")
    (obj,) = scene.objects
    assert obj.base_color_factor == pytest.approx(brown)
    value = centre(draw(renderer, lit([obj])))
    assert np.all(np.abs(value - 255.0 * srgb_encode(brown[:3])) <= 1.0), value

    grey = Image.fromarray(np.full((4, 4, 3), 128, np.uint8))
    write_glb(tmp_path / "tinted.glb", [facing_plane_mesh(Material(base_color_factor=brown,
                                                                   base_color_texture=Texture(image=grey)))])
    (obj,) = scene_from_mesh(tmp_path / "tinted.glb").objects
    value = centre(draw(renderer, lit([obj])))
    expected = 255.0 * srgb_encode(srgb_decode(128 / 255) * np.asarray(brown[:3]))
    assert np.all(np.abs(value - expected) <= 1.0), (value, expected)


def test_mtl_kd_renders_as_the_base_colour(renderer, tmp_path):
    """An OBJ whose MTL gives Kd 0.6 0.3 0.1 and no map_Kd renders brown, not white."""
    from bumptool.render.scene_reader import scene_from_mesh

    (tmp_path / "card.mtl").write_text("newmtl brown\nKd 0.6 0.3 0.1\n")
    (tmp_path / "card.obj").write_text(
        "mtllib card.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
        "vn 0 0 1\nusemtl brown\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n")
    (obj,) = scene_from_mesh(tmp_path / "card.obj").objects
    assert obj.base_color_factor[:3] == pytest.approx((0.6, 0.3, 0.1), abs=1 / 255)
    value = centre(draw(renderer, lit([obj])))
    assert np.all(np.abs(value - 255.0 * srgb_encode((0.6, 0.3, 0.1))) <= 1.5), value


# ---------------------------------------------------------------------- KHR_texture_transform


QUADRANTS = {(0, 0): (255, 0, 0), (1, 0): (0, 0, 255), (0, 1): (0, 255, 0), (1, 1): (255, 255, 255)}


def quadrant_image(size: int = 8) -> Image.Image:
    """Image quadrants by (right half?, bottom half?): red, blue / green, white (row 0 = top)."""
    image = np.zeros((size, size, 3), np.uint8)
    half = size // 2
    for (right, bottom), colour in QUADRANTS.items():
        image[bottom * half:(bottom + 1) * half, right * half:(right + 1) * half] = colour
    return Image.fromarray(image)


def expected_texture_colours(transform: dict, size: int):
    """For each pixel of the frame: the quadrant colour the KHR_texture_transform definition
    gives (uv' = T R S uv in glTF's UV space, image x = u', image row = v'), and whether the
    pixel is clear of quadrant edges; computed from the extension's text, not bumptool's code."""
    centres = (np.arange(size) + 0.5) / size * 2.0 - 1.0
    x = centres[None, :] * HALF
    y = -centres[:, None] * HALF
    u_g = np.broadcast_to((x + 1.0) / 2.0, (size, size))
    v_g = np.broadcast_to(1.0 - (y + 1.0) / 2.0, (size, size))  # glTF v runs down the image
    (ox, oy), r, (sx, sy) = transform.get("offset", (0, 0)), transform.get("rotation", 0.0), transform.get("scale", (1, 1))
    su, sv = sx * u_g, sy * v_g
    u2 = math.cos(r) * su + math.sin(r) * sv + ox
    v2 = -math.sin(r) * su + math.cos(r) * sv + oy
    fu, fv = u2 % 1.0, v2 % 1.0
    inside = (np.abs(x) < 0.97) & (np.abs(y) < 0.97)
    clear = inside & (np.minimum(fu % 0.5, 0.5 - fu % 0.5) > 0.09) & (np.minimum(fv % 0.5, 0.5 - fv % 0.5) > 0.09)
    colours = np.zeros((size, size, 3))
    for (right, bottom), colour in QUADRANTS.items():
        colours[((fu >= 0.5) == bool(right)) & ((fv >= 0.5) == bool(bottom))] = colour
    return colours, clear


@pytest.mark.parametrize("transform", [
    {"scale": [4.0, 4.0]},
    {"scale": [4.0, 2.0], "offset": [0.5, 0.25]},
    {"rotation": math.pi / 2, "scale": [2.0, 3.0], "offset": [0.1, 0.0]},
    {"rotation": 0.6, "scale": [1.5, 1.5]},
])
def test_khr_texture_transform_moves_the_texture(renderer, transform):
    """Every clear pixel of a quadrant texture shows the colour the extension's definition
    puts there (offset, rotation, scale; the 4 x 4 tiling case first)."""
    from bumptool.preprocess.meshio import Material, Texture
    from bumptool.render.scene_reader import scene_from_meshes

    texture = Texture(image=quadrant_image())
    texture.transform = dict(transform)  # what the glTF reader carries (preprocess: Texture.transform)
    scene = scene_from_meshes([facing_plane_mesh(Material(base_color_texture=texture), subdivisions=4)])
    assert scene.notices == []
    size = 160
    image = draw(renderer, lit(scene.objects), size=(size, size))
    expected, clear = expected_texture_colours(transform, size)
    assert clear.sum() > 0.2 * size * size
    wrong = np.abs(image.astype(float) - expected).max(axis=2) > 2.0
    assert not (wrong & clear).any(), f"{int((wrong & clear).sum())} of {int(clear.sum())} pixels differ"


def test_khr_texture_transform_from_a_glb_file(renderer, tmp_path):
    """The same through a file: a GLB whose baseColorTexture has KHR_texture_transform 4 x 4."""
    from gltf_check import join_glb, split_glb

    from bumptool.preprocess.meshio import Material, Texture, glb_bytes
    from bumptool.render.scene_reader import scene_from_mesh

    mesh = facing_plane_mesh(Material(base_color_texture=Texture(image=quadrant_image())), subdivisions=4)
    doc, binary = split_glb(glb_bytes([mesh]))
    transform = {"scale": [4.0, 4.0], "offset": [0.5, 0.0]}
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] = {"KHR_texture_transform": transform}
    doc["extensionsUsed"] = sorted(set(doc.get("extensionsUsed", [])) | {"KHR_texture_transform"})
    (tmp_path / "tiled.glb").write_bytes(join_glb(doc, binary))
    scene = scene_from_mesh(tmp_path / "tiled.glb")
    image = draw(renderer, lit(scene.objects))
    expected, clear = expected_texture_colours(transform, 160)
    wrong = np.abs(image.astype(float) - expected).max(axis=2) > 2.0
    assert clear.sum() > 0.2 * 160 * 160 and not (wrong & clear).any()


def test_texture_transform_turns_given_tangents_like_regenerated_ones():
    """A rotation in UV space turns +u on the surface: the file's tangents are turned the way
    MikkTSpace would compute them from the transformed UVs."""
    from bumptool.preprocess.tangents import generate_tangents
    from bumptool.render.assets import texture_transform_matrix, transform_uvs

    mesh, _ = generate_tangents(primitives.uv_sphere())
    for transform in ({"rotation": math.pi / 2}, {"rotation": 0.7, "scale": [2.0, 2.0]}, {"scale": [-1.0, 1.0]}):
        moved = transform_uvs(mesh, texture_transform_matrix(transform))
        fresh, _ = generate_tangents(moved.copy(tangents=None))
        dots = np.einsum("ij,ij->i", moved.tangents[:, :3], fresh.tangents[:, :3])
        assert np.median(dots) > 0.999, transform
        assert np.mean(moved.tangents[:, 3] == fresh.tangents[:, 3]) > 0.99, transform


def test_texture_transform_notices():
    """A second UV set (texCoord 1) and differing transforms are announced, not silently dropped."""
    from bumptool.preprocess.meshio import Material, Texture
    from bumptool.render.scene_reader import scene_from_meshes

    base = Texture(image=quadrant_image())
    base.transform = {"scale": [4.0, 4.0], "texCoord": 1}
    normal = Texture(image=Image.new("RGB", (4, 4), (128, 128, 255)))
    scene = scene_from_meshes([facing_plane_mesh(Material(base_color_texture=base, normal_texture=normal))])
    text = "\n".join(scene.notices)
    assert "texCoord 1 names a second UV set" in text
    assert "drawn with the diffuse texture's (normal differ)" in text


# ------------------------------------------------------------------------ missing height map


@pytest.mark.parametrize("technique", ["parallax", "displacement", "blinn_bump"])
def test_missing_height_is_a_flat_relief_with_a_notice(renderer, technique):
    """Without a height map a relief technique shows the mesh flat (as basic does, seen at 50
    degrees), not the default h = 0 read as the deepest point; one notice says so."""
    checker = np.kron(np.indices((4, 4)).sum(axis=0) % 2, np.ones((8, 8)))[..., None] * np.array([200, 40, 40])
    checker = checker.astype(np.uint8) + 30
    camera = OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=50.0, elevation=0.0, distance=3.5, fov=FOV)
    obj = SceneObject(name="wall", mesh="plane", transform=FACING, textures={"diffuse": checker},
                      technique=technique, relief_depth=0.2, params={"height_scale": 0.3})
    light = Light(position=(0.0, 0.0, 100.0), intensity=0.8, attenuation=(1.0, 0.0, 0.0))
    flat = draw(renderer, lit([obj.copy(technique="basic")], [light]), camera=camera).astype(float)
    renderer.assets.notices.clear()
    image, stats = renderer.render_image(lit([obj], [light]), (160, 160), camera)
    assert stats.objects[0].error is None and stats.objects[0].relief["depth"] == 0.0
    differs = np.abs(image.astype(float) - flat).max(axis=2) > 3.0
    assert differs.mean() < 0.01, f"{differs.mean():.1%} of the pixels differ from the flat mesh"
    notices = [n for n in renderer.assets.notices if "no height map" in n]
    assert notices == [f"object 'wall' ({technique}): no height map, so the relief is flat (depth 0); "
                       "give one (textures.height, --texture height=PATH) to see it"]


# ------------------------------------------------------------------------ normal conventions


def tilted_normal_map(green: int) -> np.ndarray:
    """A constant normal map leaning along v (green > 128: towards +v in OpenGL's convention)."""
    y = (green / 255.0) * 2.0 - 1.0
    z = math.sqrt(max(0.0, 1.0 - y * y))
    return np.tile(np.array([128, green, round((z * 0.5 + 0.5) * 255)], np.uint8), (8, 8, 1))


def test_directx_normal_map_is_flipped_to_opengl(renderer):
    """A DirectX map (green = -v) marked directx renders exactly like its OpenGL twin; read as
    OpenGL it leans the other way (lit from above: darker)."""
    opengl = tilted_normal_map(200)
    directx = opengl.copy()
    directx[..., 1] = 255 - directx[..., 1]
    above = Light(position=(0.0, 70.0, 70.0), intensity=1.0, attenuation=(1.0, 0.0, 0.0))

    def normal_wall(normal, convention):
        return SceneObject(name="wall", mesh="plane", transform=FACING, technique="normal",
                           textures={"diffuse": np.full((4, 4, 3), 180, np.uint8), "normal": normal},
                           normal_convention=convention)

    reference = draw(renderer, lit([normal_wall(opengl, "opengl")], [above]))
    flipped = draw(renderer, lit([normal_wall(directx, "directx")], [above]))
    wrong = draw(renderer, lit([normal_wall(directx, "opengl")], [above]))
    assert np.abs(reference.astype(int) - flipped).max() <= 1
    assert centre(reference).mean() > centre(wrong).mean() + 20


def test_normal_convention_from_toml_and_the_texture_option(tmp_path):
    from bumptool.cli.options import parse_texture_options
    from bumptool.errors import InputError
    from bumptool.render.scene_reader import load_scene

    Image.fromarray(tilted_normal_map(200)).save(tmp_path / "n.png")
    path = tmp_path / "scene.toml"
    path.write_text('[[objects]]\nmesh = "plane"\nnormal_convention = "directx"\ntextures = { normal = "n.png" }\n'
                    '[[objects]]\nmesh = "plane"\ntextures = { normal = "n.png", normal_convention = "directx" }\n'
                    '[[objects]]\nmesh = "plane"\ntextures = { normal = "n.png" }\n')
    assert [o.normal_convention for o in load_scene(path).objects] == ["directx", "directx", "opengl"]
    path.write_text('[[objects]]\nmesh = "plane"\nnormal_convention = "dx"\n')
    with pytest.raises(InputError, match=r"objects\[0\]\.normal_convention: must be one of 'opengl', 'directx'"):
        load_scene(path)
    textures, convention = parse_texture_options([f"normal={tmp_path / 'n.png'}:directx"])
    assert textures == {"normal": tmp_path / "n.png"} and convention == "directx"
    assert parse_texture_options([f"normal={tmp_path / 'n.png'}"])[1] is None
    with pytest.raises(InputError, match="a convention is given for normal maps only"):
        parse_texture_options([f"diffuse={tmp_path / 'n.png'}:directx"])


def test_two_channel_normal_maps_get_z_reconstructed(renderer, tmp_path):
    """LA and RG (blue 0) PNGs: z = sqrt(1 - x^2 - y^2), so they render as their RGB twin."""
    from bumptool.render.assets import file_source, load_normal

    u = np.linspace(0, 1, 16)
    x = np.round(128 + 70 * np.sin(2 * np.pi * u))[None, :].repeat(16, 0).astype(np.uint8)
    y = np.round(128 + 50 * np.cos(2 * np.pi * u))[:, None].repeat(16, 1).astype(np.uint8)
    fx, fy = x / 255.0 * 2 - 1, y / 255.0 * 2 - 1
    z = np.sqrt(1 - fx ** 2 - fy ** 2) * 0.5 + 0.5
    Image.fromarray(np.stack([x, y], axis=2), "LA").save(tmp_path / "la.png")
    Image.fromarray(np.stack([x, y, np.zeros_like(x)], axis=2)).save(tmp_path / "rg.png")
    rgb = np.stack([x, y, np.round(z * 255).astype(np.uint8)], axis=2)
    for name in ("la.png", "rg.png"):
        loaded = load_normal(file_source(tmp_path / name))
        assert loaded.shape == (16, 16, 3)
        assert np.allclose(loaded[..., 0], x / 255.0, atol=1e-6) and np.allclose(loaded[..., 1], y / 255.0, atol=1e-6)
        assert np.allclose(loaded[..., 2], z, atol=1e-6), name
    above = Light(position=(30.0, 60.0, 70.0), intensity=1.0, attenuation=(1.0, 0.0, 0.0))
    images = []
    for normal in (rgb, tmp_path / "la.png", tmp_path / "rg.png"):
        obj = SceneObject(name="wall", mesh="plane", transform=FACING, technique="normal",
                          textures={"diffuse": np.full((4, 4, 3), 180, np.uint8), "normal": normal})
        images.append(draw(renderer, lit([obj], [above])).astype(int))
    assert np.abs(images[1] - images[0]).max() <= 1 and np.abs(images[2] - images[0]).max() <= 1
    assert centre(images[1]).mean() > 40  # not the near-black of a z = 0 map


# ---------------------------------------------------------------------------- EXIF orientation


def test_exif_orientation_is_honoured(tmp_path):
    """A JPEG stored sideways with orientation 6 (turn 90 degrees clockwise) loads upright, for
    textures and for height maps (bake normal)."""
    from bumptool.preprocess.imageio import read_height
    from bumptool.render.assets import file_source, load_colour

    stored = np.zeros((16, 32, 3), np.uint8)
    stored[:, :16] = (250, 20, 20)
    stored[:, 16:] = (20, 20, 250)
    exif = Image.Exif()
    exif[0x0112] = 6
    Image.fromarray(stored).save(tmp_path / "turned.jpg", quality=95, exif=exif)
    upright = np.rot90(stored, k=-1)  # clockwise: the left (red) half goes to the top
    loaded = load_colour(file_source(tmp_path / "turned.jpg"))
    assert loaded.shape == (32, 16, 3)
    assert np.abs(loaded.astype(int)[2:14] - upright.astype(int)[2:14]).max() < 30
    assert np.abs(loaded.astype(int)[18:30] - upright.astype(int)[18:30]).max() < 30
    height, _ = read_height(tmp_path / "turned.jpg")
    assert height.shape == (32, 16)
    assert height[:14].mean() > height[18:].mean() + 0.1  # red is brighter than blue in luminance


# --------------------------------------------------------------------------------------- viewer


@pytest.mark.window
def test_viewer_shading_option_and_appearance_combos(tmp_path, xvfb_env):
    """`view --shading pbr --texture normal=PATH:directx` draws every object with PBR and that
    DirectX map; the Object appearance panel has the shading and normal-map convention combos."""
    import json

    Image.fromarray(tilted_normal_map(200)).save(tmp_path / "n.png")
    scene = tmp_path / "scene.toml"
    scene.write_text('[[objects]]\nmesh = "plane"\ntechnique = "normal"\n')
    state = tmp_path / "state.json"
    shot = tmp_path / "shot.png"
    script = tmp_path / "events.jsonl"  # hold SPACE (GUI mode), click the roughness slider at 90 %
    events = [{"frame": 2, "type": "key_down", "key": "SPACE"},
              {"frame": 3, "type": "mouse_move", "widget": "Object appearance/roughness", "fx": 0.9, "fy": 0.5},
              {"frame": 4, "type": "mouse_button", "button": "left", "action": "press"},
              {"frame": 5, "type": "mouse_button", "button": "left", "action": "release"},
              {"frame": 6, "type": "key_up", "key": "SPACE"}]
    script.write_text("".join(json.dumps(e) + "\n" for e in events))
    run = run_bumptool(
        ["view", str(scene), "--size", "900x600", "--fps-cap", "0",
         "--exit-after", "9", "--input-script", str(script),
         "--dump-state", str(state), "--screenshot", str(shot), "--shading", "pbr",
         "--texture", f"normal={tmp_path / 'n.png'}:directx"],
        env=xvfb_env, timeout=300, cwd=tmp_path, flavour="view",
    )
    assert run.returncode == 0, run.stderr[-3000:]
    data = json.loads(state.read_text())
    (obj,) = data["objects"]
    assert obj["shading"] == "pbr" and obj["normal_convention"] == "directx"
    assert obj["textures"]["normal"] == str(tmp_path / "n.png")
    # (ImGui maps the slider minus its grab width: 90 % of the widget lands near 0.93)
    assert obj["roughness_factor"] == pytest.approx(0.9, abs=0.05)  # was the default 0.5
    assert {"Object appearance/shading", "Object appearance/normal convention", "Object appearance/metallic",
            "Object appearance/roughness"} <= set(data["widgets"])


def test_texture_option_directx_on_render_and_bench(tmp_path):
    """`render --texture normal=PATH:directx` draws a DirectX map exactly as its OpenGL twin;
    `bench` takes the same option."""
    import json

    opengl = tilted_normal_map(200)
    directx = opengl.copy()
    directx[..., 1] = 255 - directx[..., 1]
    Image.fromarray(opengl).save(tmp_path / "gl.png")
    Image.fromarray(directx).save(tmp_path / "dx.png")
    common = ["--technique", "normal", "--size", "96x64", "--camera", "0,40,4"]
    images = []
    for name, spec in (("a.png", "gl.png"), ("b.png", "dx.png:directx"), ("c.png", "dx.png")):
        run = run_bumptool(["render", *common, "--texture", f"normal={tmp_path / spec}", "--out", str(tmp_path / name)])
        assert run.returncode == 0, run.stderr
        images.append(np.asarray(Image.open(tmp_path / name)).astype(int))
    assert np.abs(images[0] - images[1]).max() <= 1
    assert np.abs(images[0] - images[2]).max() > 20
    run = run_bumptool(["bench", "--size", "64x48", "--frames", "1", "--json", "--shading", "pbr",
                        "--texture", f"normal={tmp_path / 'dx.png'}:directx"])
    assert run.returncode == 0, run.stderr
    assert {entry["technique"] for entry in json.loads(run.stdout)} >= {"basic", "normal", "parallax"}


def test_gltf_normal_scale_is_the_strength_override(renderer):
    """normalTexture.scale multiplies the map's slope: 0 shows the unperturbed surface, 1 the map."""
    from bumptool.preprocess.meshio import Material, Texture
    from bumptool.render.scene_reader import scene_from_meshes

    above = Light(position=(0.0, 70.0, 70.0), intensity=1.0, attenuation=(1.0, 0.0, 0.0))
    values = {}
    for scale in (0.0, 1.0):
        material = Material(normal_texture=Texture(image=Image.fromarray(tilted_normal_map(200))), normal_scale=scale)
        (obj,) = scene_from_meshes([facing_plane_mesh(material)]).objects
        assert obj.technique == "normal" and obj.params.get("strength") == (None if scale == 1.0 else 0.0)
        values[scale] = centre(draw(renderer, lit([obj], [above])))
    flat = centre(draw(renderer, lit([SceneObject(name="card", mesh=facing_plane_mesh(), technique="basic")], [above])))
    assert np.all(np.abs(values[0.0] - flat) <= 1.0), (values, flat)
    assert values[1.0].mean() > flat.mean() + 20  # tilted towards the light above


def test_material_factors_reach_the_object():
    """Every factor of a glTF material lands on the scene object (emissive strength folded in)."""
    from bumptool.preprocess.meshio import Material
    from bumptool.render.scene_reader import scene_from_meshes

    material = Material(base_color_factor=(0.2, 0.4, 0.6, 0.8), metallic_factor=0.7, roughness_factor=0.3,
                        emissive_factor=(0.1, 0.2, 0.0))
    material.emissive_strength = 3.0  # KHR_materials_emissive_strength, where the reader carries it
    (obj,) = scene_from_meshes([facing_plane_mesh(material)]).objects
    assert obj.base_color_factor == pytest.approx((0.2, 0.4, 0.6, 0.8))
    assert (obj.metallic_factor, obj.roughness_factor) == pytest.approx((0.7, 0.3))
    assert obj.emissive_factor == pytest.approx((0.3, 0.6, 0.0))
