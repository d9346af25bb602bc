"""Scenes as data: the default scene, TOML scene files and their errors, mesh files shown alone,
cameras, and the asset resolution the renderer relies on (no GL here)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

from bumptool.errors import InputError
from bumptool.preprocess import primitives
from bumptool.render import assets
from bumptool.render.camera import (
    Camera,
    OrbitCamera,
    angles_from_forward,
    forward_from_angles,
    look_at,
)
from bumptool.render.registry import load_plugins
from bumptool.render.scene import (
    LIGHTING_PARAMS,
    MAX_LIGHTS,
    Lighting,
    Transform,
    default_scene,
)
from bumptool.render.scene_reader import load_scene, load_scene_or_mesh, scene_from_mesh


@pytest.fixture(scope="module")
def registry():
    return load_plugins()


def write(path, text: str):
    path.write_text(text)
    return path


# --------------------------------------------------------------------------------- default


def test_default_scene(registry):
    scene = default_scene()
    assert [o.mesh for o in scene.objects] == ["plane", "sphere", "teapot"]
    xs = [o.transform.position[0] for o in scene.objects]
    assert xs == sorted(xs) and min(np.diff(xs)) > 2.0  # side by side, left to right
    assert len({o.texture_set for o in scene.objects}) == 3
    assert all(o.technique in registry for o in scene.objects)
    assert all(o.repetitions[0] >= 1 and o.repetitions[1] >= 1 for o in scene.objects)
    assert len(scene.lights) >= 2
    copy = scene.copy()
    copy.objects[0].params["height_scale"] = 0.2
    copy.lights[0].intensity = 5.0
    assert "height_scale" not in scene.objects[0].params and scene.lights[0].intensity != 5.0


def test_lighting_params_match_the_dataclass():
    lighting = Lighting()
    for param in LIGHTING_PARAMS:
        assert param.coerce(param.default) == param.default  # a valid default (these are host uniforms)
        assert getattr(lighting, param.name) == param.default


# ------------------------------------------------------------------------------------ TOML


GOOD = """
background = [0.1, 0.1, 0.1]

[camera]
mode = "orbit"
target = [0, 0.5, 0]
azimuth = 30
elevation = 15
distance = 7

[lighting]
ambient = 0.2
shininess = 64
specular_color = [1, 0.9, 0.8]

[[lights]]
position = [1, 2, 3]
color = [1, 0.5, 0.25]
intensity = 2
attenuation = [1, 0, 0]

[[objects]]
name = "floor"
mesh = "plane"
position = [0, -1, 0]
rotation = [0, 45, 0]
scale = 3
texture_set = "tiles"
repetitions = [6, 6]
technique = "parallax"
debug_view = "pom_layers"

[objects.params]
height_scale = 0.05
max_layers = 48

[[objects]]
mesh = "teapot.obj"
technique = "normal"
textures = { height = "h.png" }
"""


@pytest.fixture
def scene_folder(tmp_path):
    import trimesh

    trimesh.creation.box().export(tmp_path / "teapot.obj")
    Image.fromarray(np.zeros((8, 8), np.uint8)).save(tmp_path / "h.png")
    return tmp_path


def test_load_good_scene(scene_folder, registry):
    scene = load_scene(write(scene_folder / "s.toml", GOOD), registry)
    assert scene.background == (0.1, 0.1, 0.1)
    assert isinstance(scene.camera, OrbitCamera) and scene.camera.distance == 7.0
    assert scene.lighting.ambient == 0.2 and scene.lighting.shininess == 64.0
    assert scene.lighting.specular_colour == (1.0, 0.9, 0.8) and scene.lighting.diffuse == Lighting().diffuse
    assert scene.notices == [  # GOOD spells colour the other way: read, with a notice
        "s.toml: lighting.specular_color read as 'specular_colour' (bumptool spells it 'colour')",
        "s.toml: lights[0].color read as 'colour' (bumptool spells it 'colour')",
    ]
    (light,) = scene.lights
    assert light.colour == (1.0, 0.5, 0.25) and light.intensity == 2.0 and light.attenuation == (1.0, 0.0, 0.0)
    floor, mesh = scene.objects
    assert floor.name == "floor" and floor.transform.scale == (3.0, 3.0, 3.0)
    assert floor.transform.rotation == (0.0, 45.0, 0.0) and floor.repetitions == (6.0, 6.0)
    assert floor.params == {"height_scale": 0.05, "max_layers": 48} and isinstance(floor.params["max_layers"], int)
    assert floor.debug_view == "pom_layers"
    assert mesh.mesh == scene_folder / "teapot.obj" and mesh.name == "teapot-1"
    assert mesh.textures == {"height": scene_folder / "h.png"}  # relative to the scene file
    assert scene.source == scene_folder / "s.toml"


def test_scene_without_lights_gets_the_default_lights(tmp_path):
    scene = load_scene(write(tmp_path / "s.toml", '[[objects]]\nmesh = "sphere"\n'))
    assert len(scene.lights) >= 2 and scene.camera is None
    free = load_scene(write(tmp_path / "f.toml", '[camera]\nmode = "free"\nposition = [0, 0, 5]\ntarget = [0, 0, 0]\n'
                            '[[objects]]\nmesh = "sphere"\n'))
    assert isinstance(free.camera, Camera) and abs(free.camera.yaw) < 1e-9 and abs(free.camera.pitch) < 1e-9


@pytest.mark.parametrize(
    "text, key, problem",
    [
        ("[[objects]]\nmesh = 'sphere'\ncolour = 1\n", "objects[0].colour", "unknown key"),
        ("[[objects]]\nname = 'x'\n", "objects[0].mesh", "is required"),
        ("[[objects]]\nmesh = 'missing.obj'\n", "objects[0].mesh", "no such file"),
        ("[[objects]]\nmesh = 'sphere'\ntechnique = 'toon'\n", "objects[0].technique", "unknown technique 'toon'"),
        ("[[objects]]\nmesh = 'sphere'\ntechnique = 'parallax'\nparams = { depth = 1 }\n",
         "objects[0].params.depth", "no parameter 'depth'"),
        ("[[objects]]\nmesh = 'sphere'\ntechnique = 'parallax'\nparams = { max_layers = 1000 }\n",
         "objects[0].params.max_layers", "above the maximum 256"),
        ("[[objects]]\nmesh = 'sphere'\nposition = [1, 2]\n", "objects[0].position", "list of 3 numbers"),
        ("[[objects]]\nmesh = 'sphere'\nrepetitions = 'many'\n", "objects[0].repetitions", "list of 2 numbers"),
        ("[[objects]]\nmesh = 'sphere'\ntexture_set = 'marble'\n", "objects[0].texture_set", "unknown texture set"),
        ("[[objects]]\nmesh = 'sphere'\ntextures = { albedo = 'a.png' }\n", "objects[0].textures.albedo", "unknown key"),
        ("[[objects]]\nmesh = 'sphere'\ndebug_view = 'xray'\n", "objects[0].debug_view", "unknown debug view"),
        ("[[objects]]\nmesh = 'sphere'\n[[objects]]\nmesh = 'plane'\nname = 'sphere'\n", "objects[1].name", "duplicate"),
        ("[[lights]]\nposition = [0, 0, 'up']\n[[objects]]\nmesh = 'sphere'\n", "lights[0].position", "list of 3 numbers"),
        ("[[lights]]\nintensity = -1\n[[objects]]\nmesh = 'sphere'\n", "lights[0].intensity", "must be >= 0"),
        ("[camera]\nmode = 'fisheye'\n[[objects]]\nmesh = 'sphere'\n", "camera.mode", "\"orbit\" or \"free\""),
        ("[camera]\ndistance = 0\n[[objects]]\nmesh = 'sphere'\n", "camera.distance", "must be >="),
        ("[lighting]\nshininess = 0\n[[objects]]\nmesh = 'sphere'\n", "lighting.shininess", "below the minimum"),
        ("[lighting]\ngamma = 2.2\n[[objects]]\nmesh = 'sphere'\n", "lighting.gamma", "unknown key"),
        ("background = [0, 0, 2]\n[[objects]]\nmesh = 'sphere'\n", "background", "values must lie in"),
        ("title = 'x'\n[[objects]]\nmesh = 'sphere'\n", "title", "unknown key"),
        ("[camera]\n", "objects", "no objects"),
        ("objects = 3\n", "objects", "array of tables"),
        ("[[objects]\nmesh = 'sphere'\n", None, "is not valid TOML"),
    ],
)
def test_scene_errors_name_the_file_and_key(tmp_path, registry, text, key, problem):
    path = write(tmp_path / "bad.toml", text)
    with pytest.raises(InputError) as caught:
        load_scene(path, registry)
    message = str(caught.value)
    assert str(path) in message and problem in message
    if key is not None:
        assert f": {key}:" in message


def test_too_many_lights(tmp_path):
    text = "[[lights]]\n" * (MAX_LIGHTS + 1) + "[[objects]]\nmesh = 'sphere'\n"
    with pytest.raises(InputError, match=f"at most {MAX_LIGHTS} lights"):
        load_scene(write(tmp_path / "s.toml", text))


def test_scene_or_mesh_dispatch(tmp_path):
    assert [o.name for o in load_scene_or_mesh(None).objects] == ["plane", "sphere", "teapot"]
    with pytest.raises(InputError, match="no such file"):
        load_scene_or_mesh(tmp_path / "absent.toml")
    notes = write(tmp_path / "notes.txt", "hello")
    with pytest.raises(InputError, match="neither a scene file"):
        load_scene_or_mesh(notes)
    with pytest.raises(InputError, match="is a directory"):
        load_scene_or_mesh(tmp_path)


# ------------------------------------------------------------------------------ mesh files


def test_mesh_file_alone_uses_its_material_and_tangents(tmp_path):
    from bumptool.preprocess import meshio

    mesh = primitives.plane()
    tangents = np.tile(np.array([0.0, 0.0, 1.0, -1.0], np.float32), (mesh.vertex_count, 1))  # deliberately odd
    colour = np.zeros((4, 4, 4), np.uint8)
    colour[..., 0], colour[..., 3] = 200, 255
    normal = np.full((4, 4, 3), (128, 128, 255), np.uint8)
    material = meshio.Material(
        name="m",
        base_color_texture=meshio.Texture(Image.fromarray(colour, "RGBA")),
        normal_texture=meshio.Texture(Image.fromarray(normal, "RGB")),
    )
    path = meshio.write_glb(tmp_path / "plane.glb", [mesh.copy(tangents=tangents, material=material, name="quad")])
    scene = scene_from_mesh(path)
    (obj,) = scene.objects
    assert obj.name == "quad" and obj.technique == "normal"
    assert set(obj.textures) == {"diffuse", "normal"}
    assert obj.textures["diffuse"][..., 0].max() == 200 and obj.textures["normal"].shape[2] == 3
    assert len(scene.lights) >= 2 and scene.camera is None
    prepared = assets.AssetCache().mesh(obj)
    assert np.allclose(prepared.tangents[:, 3], -1.0) and np.allclose(prepared.tangents[:, :3], (0, 0, 1))


def test_mesh_file_without_tangents_gets_them_from_the_bake_module(tmp_path):
    import trimesh

    box = trimesh.creation.box()
    box.visual = trimesh.visual.TextureVisuals(uv=np.random.default_rng(1).random((len(box.vertices), 2)))
    path = tmp_path / "box.obj"
    box.export(path)
    scene = scene_from_mesh(path)
    (obj,) = scene.objects
    assert obj.technique == "basic"  # no normal map in the file
    prepared = assets.AssetCache().mesh(obj)
    assert prepared.tangents is not None and set(np.unique(prepared.tangents[:, 3])) <= {-1.0, 1.0}
    assert np.allclose(np.linalg.norm(prepared.tangents[:, :3], axis=1), 1.0, atol=1e-5)


# ------------------------------------------------------------------------------- assets


def test_texture_sources_and_derived_normal_map(tmp_path, monkeypatch):
    from bumptool.render.scene import SceneObject

    monkeypatch.setenv("BUMPTOOL_CACHE", str(tmp_path / "cache"))
    cache = assets.AssetCache()
    height = np.linspace(0, 1, 64, dtype=np.float32)[None, :].repeat(64, axis=0)
    obj = SceneObject("x", "plane", textures={"height": height})
    assert set(cache.texture_sources(obj)) == {"height"}  # nothing derived unless needed
    sources = cache.texture_sources(obj, frozenset({"normal"}))
    derived = sources["normal"].path
    assert derived.parent == tmp_path / "cache" / "derived-normals"
    rgb = np.asarray(Image.open(derived))
    # h rises to the right (+x): the normal leans to -x (red below 128), green stays at 128.
    assert rgb[32, 10:50, 0].max() < 128 and abs(int(rgb[32, 30, 1]) - 128) <= 1
    again = assets.AssetCache().texture_sources(obj, frozenset({"normal"}))["normal"].path
    assert again == derived  # cached by content
    stronger = obj.copy(normal_strength=20.0)
    assert cache.texture_sources(stronger, frozenset({"normal"}))["normal"].path != derived

    textured = SceneObject("y", "plane", texture_set="bricks", textures={"height": height})
    roles = cache.texture_sources(textured, frozenset({"normal"}))
    assert roles["diffuse"].path.name == "diffuse.png"  # from the set
    assert roles["normal"].path == derived  # the set's normal map belongs to the set's height map


def test_missing_texture_file(tmp_path):
    from bumptool.render.scene import SceneObject

    obj = SceneObject("x", "plane", textures={"diffuse": tmp_path / "nope.png"})
    with pytest.raises(InputError, match="no such texture file"):
        assets.AssetCache().texture_sources(obj)


def test_welded_attributes_make_seams_consistent():
    sphere, _ = assets.prepare_mesh(primitives.uv_sphere(rings=6, segments=8))
    welded = assets.welded_attributes(sphere)
    north = sphere.positions[:, 1] > 0.99999
    assert north.sum() == 8 and len(np.unique(welded.uv[north], axis=0)) == 1
    seam = np.isclose(sphere.positions[:, 0], 0.0, atol=1e-6) & (sphere.positions[:, 2] < 0) & ~north
    seam &= sphere.positions[:, 1] > -0.99999
    assert len(np.unique(sphere.uvs[seam][:, 0])) == 2  # u = 0 and u = 1 copies
    rows = {tuple(np.round(p, 5)): tuple(uv) for p, uv in zip(sphere.positions[seam], welded.uv[seam])}
    for p, uv in zip(sphere.positions[seam], welded.uv[seam]):
        assert rows[tuple(np.round(p, 5))] == tuple(uv)
    # Every edge's two faces agree on its endpoint UVs.
    faces = sphere.faces
    seen = {}
    for f in range(len(faces)):
        for i in range(3):
            a, b = faces[f, (i + 1) % 3], faces[f, (i + 2) % 3]
            ka, kb = tuple(np.round(sphere.positions[a], 5)), tuple(np.round(sphere.positions[b], 5))
            record = {ka: tuple(welded.edge_uvs[f, i, 0]), kb: tuple(welded.edge_uvs[f, i, 1])}
            key = frozenset((ka, kb))
            if key in seen:
                assert seen[key] == record
            seen[key] = record


# ------------------------------------------------------------------------------ cameras


def test_orbit_and_free_cameras_share_one_view_matrix():
    orbit = OrbitCamera(target=(1.0, 0.5, -2.0), azimuth=40.0, elevation=25.0, distance=5.0)
    free = orbit.camera()
    assert np.allclose(free.position, orbit.position)
    assert np.allclose(orbit.view_matrix(), look_at(orbit.position, orbit.target), atol=1e-6)
    target_in_view = orbit.view_matrix() @ np.array([*orbit.target, 1.0])
    assert np.allclose(target_in_view[:3], (0.0, 0.0, -5.0), atol=1e-5)  # straight ahead
    yaw, pitch = angles_from_forward(forward_from_angles(123.0, -33.0))
    assert math.isclose(yaw, 123.0, abs_tol=1e-9) and math.isclose(pitch, -33.0, abs_tol=1e-9)
    fly = Camera(position=(0.0, 0.0, 0.0), yaw=90.0)
    assert np.allclose(fly.forward, (1.0, 0.0, 0.0), atol=1e-12)  # yaw 90: looking along +X
    fly.move(forward=2.0, right=1.0, up=0.5)
    assert np.allclose(fly.position, (2.0, 0.5, 1.0), atol=1e-12)
    fly.turn(0.0, 120.0)
    assert fly.pitch == 89.0


def test_transform_matrix():
    m = Transform(position=(1, 2, 3), rotation=(90, 0, 0), scale=(2, 2, 2)).matrix()
    assert np.allclose(m @ np.array([0, 1, 0, 1.0]), (1, 2, 5, 1), atol=1e-12)  # +Y -> +Z, scaled, moved


# ------------------------------------------------------ confinement and hostile scene files


def _texture_scene(folder, diffuse: str, mesh: str = "plane"):
    return write(folder / "scene.toml", f'[[objects]]\nmesh = "{mesh}"\ntextures = {{ diffuse = "{diffuse}" }}\n')


@pytest.fixture
def scene_tree(tmp_path):
    """tmp_path/outside.png, tmp_path/scene/ (the scene's folder) with sub/inner.png, a symlink
    out of the folder and one within it, and a FIFO."""
    import os

    from bumptool.preprocess.pngwrite import write_png

    folder = tmp_path / "scene"
    (folder / "sub").mkdir(parents=True)
    image = np.full((8, 8), 200, np.uint8)
    write_png(tmp_path / "outside.png", image)
    write_png(folder / "sub" / "inner.png", image)
    (folder / "out-link.png").symlink_to(tmp_path / "outside.png")
    (tmp_path / "outdir").mkdir()
    (folder / "dirlink").symlink_to(tmp_path / "outdir")  # "dirlink/.." is tmp_path, not the folder
    (folder / "in-link.png").symlink_to(folder / "sub" / "inner.png")
    os.mkfifo(folder / "pipe.png")
    return folder


@pytest.mark.parametrize("diffuse", ["sub/inner.png", "./sub/../sub/inner.png", "in-link.png"])
def test_scene_paths_inside_the_folder_are_allowed(scene_tree, diffuse):
    scene = load_scene(_texture_scene(scene_tree, diffuse))
    assert scene.objects[0].textures["diffuse"].resolve() == (scene_tree / "sub" / "inner.png").resolve()


@pytest.mark.parametrize(("diffuse", "problem"), [
    ("../outside.png", "lies outside the scene's folder"),
    ("sub/../../outside.png", "lies outside the scene's folder"),
    ("{tmp}/outside.png", "lies outside the scene's folder"),
    ("out-link.png", "resolves to {tmp}/outside.png), which lies outside"),
    ("dirlink/../outside.png", "resolves to {tmp}/outside.png), which lies outside"),
    ("/etc/hostname", "lies outside the scene's folder"),
    ("/dev/zero", "lies outside the scene's folder"),
    ("pipe.png", "which is a FIFO; refused"),
])
def test_scene_paths_outside_the_folder_are_refused(scene_tree, diffuse, problem):
    tmp = str(scene_tree.parent.resolve())
    path = _texture_scene(scene_tree, diffuse.format(tmp=tmp))
    with pytest.raises(InputError, match="objects\\[0\\].textures.diffuse: ") as caught:
        load_scene(path)
    assert problem.format(tmp=tmp) in str(caught.value)
    assert str(caught.value).startswith(str(path))


def test_mesh_paths_are_confined_too_and_no_confine_lifts_it(scene_tree):
    from bumptool.render.scene_reader import scene_paths_confined

    (scene_tree.parent / "model.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    path = write(scene_tree / "mesh.toml", '[[objects]]\nmesh = "../model.obj"\n')
    with pytest.raises(InputError, match="objects\\[0\\].mesh: .* lies outside the scene's folder"):
        load_scene(path)
    with scene_paths_confined(False):
        assert load_scene(path).objects[0].mesh == scene_tree / "../model.obj"
        assert load_scene(_texture_scene(scene_tree, "../outside.png")).objects[0].textures["diffuse"].name == "outside.png"
    with pytest.raises(InputError, match="lies outside"):  # the default comes back after the block
        load_scene(path)


@pytest.mark.parametrize("scale", ["[0, 0, 0]", "[1, 0, 1]", "0", "[1, 1e-9, 1]", "[1, 1, 1e9]", "[-0.0, 1, 1]"])
def test_singular_or_absurd_scale_is_refused(tmp_path, scale):
    path = write(tmp_path / "s.toml", f'[[objects]]\nmesh = "plane"\nscale = {scale}\n')
    with pytest.raises(InputError, match=r"objects\[0\].scale: every component's size must lie in \[1e-06, 1e\+06\]"):
        load_scene(path)


def test_mirroring_and_small_scales_are_kept(tmp_path):
    path = write(tmp_path / "s.toml", '[[objects]]\nmesh = "plane"\nscale = [-1, 0.001, 2000]\n')
    scale = load_scene(path).objects[0].transform.scale
    assert scale == (-1.0, 0.001, 2000.0)
    assert abs(np.linalg.det(load_scene(path).objects[0].transform.matrix())) == pytest.approx(2.0)


@pytest.mark.parametrize("shape", ["array", "inline-table"])
def test_toml_nested_50k_deep_is_one_error(tmp_path, shape):
    depth = 50_000
    value = "[" * depth + "]" * depth if shape == "array" else "{a = " * depth + "1" + "}" * depth
    path = write(tmp_path / "deep.toml", f"x = {value}\n")
    with pytest.raises(InputError, match="is nested too deeply to read"):
        load_scene(path)


@pytest.mark.parametrize(("mesh", "problem"), [
    ("a\\u0000b.obj", "contains a NUL character"),
    ("x" * 300 + ".obj", "cannot be used (File name too long)"),
    ("loop.obj", "is a dangling symbolic link or a symlink loop"),
    ("gone.obj", "is a dangling symbolic link or a symlink loop"),
])
def test_odd_mesh_paths_are_one_error(tmp_path, mesh, problem):
    (tmp_path / "loop.obj").symlink_to(tmp_path / "loop.obj")
    (tmp_path / "gone.obj").symlink_to(tmp_path / "nothing-here.obj")
    path = write(tmp_path / "s.toml", f'[[objects]]\nmesh = "{mesh}"\n')
    with pytest.raises(InputError, match=r"objects\[0\].mesh: ") as caught:
        load_scene(path)
    assert problem in str(caught.value)


def test_a_key_spelled_both_ways_is_refused(tmp_path):
    text = '[[objects]]\nmesh = "sphere"\n[[lights]]\ncolour = [1, 1, 1]\ncolor = [1, 0, 0]\n'
    with pytest.raises(InputError, match=r"lights\[0\]\.color: given twice, as 'colour' and 'color'"):
        load_scene(write(tmp_path / "s.toml", text))
