"""PBR shading as a choice (issue 7 §7): the shared library's metallic-roughness model (GGX,
Smith height-correlated visibility, Schlick Fresnel; glTF 2.0 Appendix B) checked against the
same formulas evaluated here in numpy, under every technique. Tone mapping is off where a value
is checked exactly, so the frame holds sRGB(linear colour)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from cli_contract import run_bumptool
from colour_check import srgb_decode, srgb_encode

from bumptool.render.camera import OrbitCamera
from bumptool.render.scene import Light, Lighting, Scene, SceneObject, Transform

FACING = Transform(rotation=(90.0, 0.0, 0.0))  # the built-in plane stood up to face +Z
CAMERA = OrbitCamera(target=(0.0, 0.0, 0.0), azimuth=0.0, elevation=0.0, distance=3.0, fov=30.0)
FAR = 100.0  # a light this far gives one direction over the frame's centre
WHITE = np.full((4, 4, 3), 255, np.uint8)


@pytest.fixture
def renderer(egl_renderer):
    return egl_renderer


# ------------------------------------------------------------------------------ references


def brdf_pi(n, v, to_light, base, metallic, roughness):
    """pi x the glTF metallic-roughness BRDF (Appendix B), written from the specification."""
    n, v, w = (np.asarray(x, float) / np.linalg.norm(x) for x in (n, v, to_light))
    base = np.asarray(base, float)
    h = (w + v) / np.linalg.norm(w + v)
    n_l, n_v, n_h, v_h = (max(float(np.dot(a, b)), 0.0) for a, b in ((n, w), (n, v), (n, h), (v, h)))
    alpha = roughness ** 2
    a2 = alpha ** 2
    d = a2 / (math.pi * (n_h ** 2 * (a2 - 1.0) + 1.0) ** 2)
    vis = 0.5 / (n_l * math.sqrt(n_v ** 2 * (1 - a2) + a2) + n_v * math.sqrt(n_l ** 2 * (1 - a2) + a2))
    f0 = 0.04 * (1 - metallic) + base * metallic
    fresnel = f0 + (1 - f0) * (1 - v_h) ** 5
    c_diff = base * (1 - metallic)
    return (1 - fresnel) * c_diff + math.pi * fresnel * d * vis


def wall(**fields) -> SceneObject:
    values = dict(name="wall", mesh="plane", transform=FACING, textures={"diffuse": WHITE}, technique="basic",
                  shading="pbr", metallic_factor=0.0, roughness_factor=1.0)
    values.update(fields)
    return SceneObject(**values)


def lit_scene(obj: SceneObject, lights, ambient: float = 0.0) -> Scene:
    return Scene(objects=[obj], lights=list(lights),
                 lighting=Lighting(ambient=ambient, specular=0.0, diffuse=1.0, tone_map=False),
                 background=(0.0, 0.0, 0.0))


def centre(renderer, scene: Scene, technique: str | None = None, size=(64, 64), camera=CAMERA) -> np.ndarray:
    """Mean RGB (0..255) of the 4 x 4 pixels at the frame's centre."""
    image, stats = renderer.render_image(scene, size, camera, technique=technique)
    for entry in stats.objects:
        assert entry.error is None, entry.error
    h, w = image.shape[:2]
    return image[h // 2 - 2:h // 2 + 2, w // 2 - 2:w // 2 + 2].reshape(-1, 3).astype(float).mean(axis=0)


def far_light(direction, intensity: float) -> Light:
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    return Light(position=tuple(FAR * d), intensity=intensity, attenuation=(1.0, 0.0, 0.0))


# ------------------------------------------------------------------------------------- tests


def test_white_dielectric_head_on_is_lambert_times_its_fresnel_factor(renderer):
    """Metallic 0, roughness 1, white, lit and seen along the normal: the diffuse lobe is
    (1 - F0) = 0.96 of Lambert's E N.L and the GGX lobe adds pi F0 D V = 0.04 x 1 x 1/4 = 0.01,
    so PBR shows 0.97 E where Blinn-Phong (diffuse 1, no specular) shows E."""
    intensity = 0.5
    pbr = centre(renderer, lit_scene(wall(), [far_light((0, 0, 1), intensity)]))
    expected = 255.0 * srgb_encode(0.97 * intensity)
    assert np.all(np.abs(pbr - expected) <= 1.0), (pbr, expected)
    phong = centre(renderer, lit_scene(wall(shading="blinn_phong"), [far_light((0, 0, 1), intensity)]))
    assert np.all(np.abs(phong - 255.0 * srgb_encode(intensity)) <= 1.0), phong
    ratio = srgb_decode(pbr / 255.0) / srgb_decode(phong / 255.0)
    assert np.all(np.abs(ratio - 0.97) < 0.01), ratio


@pytest.mark.parametrize("base, metallic, roughness, direction", [
    ((1.0, 1.0, 1.0), 0.0, 1.0, (0.0, 0.6, 0.8)),     # Lambert's cosine (0.8), a brighter Fresnel
    ((0.9, 0.6, 0.3), 0.0, 0.5, (0.3, 0.0, 1.0)),     # a coloured dielectric, a glossier lobe
    ((0.95, 0.64, 0.54), 1.0, 0.4, (0.0, 0.7, 1.0)),  # copper-like metal: no diffuse, tinted F0
    ((0.8, 0.8, 0.8), 0.5, 0.7, (-0.5, 0.2, 1.0)),
])
def test_pbr_matches_the_specification_formulas(renderer, base, metallic, roughness, direction):
    """The centre pixel against pi x BRDF x E x N.L evaluated here (view along +Z)."""
    intensity = 0.4
    obj = wall(base_color_factor=(*base, 1.0), metallic_factor=metallic, roughness_factor=roughness)
    value = centre(renderer, lit_scene(obj, [far_light(direction, intensity)]))
    to_light = np.asarray(direction, float) / np.linalg.norm(direction)
    linear = intensity * to_light[2] * brdf_pi((0, 0, 1), (0, 0, 1), to_light, base, metallic, roughness)
    expected = 255.0 * srgb_encode(linear)
    assert np.all(np.abs(value - expected) <= 1.5), (value, expected)


def test_metallic_highlight_narrows_as_roughness_drops(renderer):
    """A metallic sphere (F0 = 0.9) lit from the eye: the highlight's peak, where n = v = l, is
    I pi F0 D V = I 0.9 / (4 alpha^2); each roughness gets the intensity that puts it at 0.5, and
    the area above half the peak shrinks as roughness goes 0.7 -> 0.45 -> 0.25."""
    areas = []
    camera = OrbitCamera(distance=4.0, elevation=0.0, fov=35.0)
    for roughness in (0.7, 0.45, 0.25):
        alpha = roughness ** 2
        intensity = 0.5 / (0.9 / (4.0 * alpha ** 2))
        obj = SceneObject(name="ball", mesh="sphere", textures={"diffuse": WHITE}, technique="basic",
                          shading="pbr", metallic_factor=1.0, roughness_factor=roughness,
                          base_color_factor=(0.9, 0.9, 0.9, 1.0))
        eye = tuple(float(c) for c in camera.camera().position)
        scene = lit_scene(obj, [Light(position=eye, intensity=intensity, attenuation=(1.0, 0.0, 0.0))])
        image, _ = renderer.render_image(scene, (192, 192), camera)
        linear = srgb_decode(image[..., 1] / 255.0)
        # (at roughness 0.25 the lobe spans a few pixels: the brightest pixel's interpolated
        # normal misses n = v by up to half a pixel, a few per cent below the peak)
        assert abs(float(linear.max()) - 0.5) < 0.03, (roughness, linear.max())
        areas.append(int((linear > 0.25).sum()))
    assert areas[0] > areas[1] > areas[2] > 0, areas
    assert areas[0] > 3 * areas[2], areas


def test_every_technique_renders_under_either_model(renderer):
    """Every registered technique on a flat wall with neither a height nor a normal map (flat
    relief) shades through the library: each gives Blinn-Phong's E under blinn_phong and 0.97 E
    under pbr at the centre, the value from the specification."""
    intensity = 0.5
    names = renderer.runnable_techniques()
    assert {"basic", "blinn_bump", "normal", "parallax", "displacement"} <= set(names)
    for shading, factor in (("blinn_phong", 1.0), ("pbr", 0.97)):
        expected = 255.0 * srgb_encode(factor * intensity)
        for name in names:
            scene = lit_scene(wall(shading=shading, technique=name), [far_light((0, 0, 1), intensity)])
            value = centre(renderer, scene, technique=name)
            assert np.all(np.abs(value - expected) <= 1.5), (shading, name, value, expected)


def test_emissive_factor_adds_exactly_its_value(renderer):
    """Tone map off: the emissive factor adds its linear value to the lit colour, unlit too."""
    emissive = (0.2, 0.05, 0.4)
    dark = centre(renderer, lit_scene(wall(base_color_factor=(0, 0, 0, 1), emissive_factor=emissive), []))
    assert np.all(np.abs(dark - 255.0 * srgb_encode(emissive)) <= 1.0), dark
    light = [far_light((0, 0, 1), 0.3)]
    lit = centre(renderer, lit_scene(wall(emissive_factor=emissive), light))
    expected = 255.0 * srgb_encode(0.97 * 0.3 + np.asarray(emissive))
    assert np.all(np.abs(lit - expected) <= 1.0), (lit, expected)


def test_material_maps_are_sampled_and_multiply_their_factors(renderer):
    """metallicRoughness (B = metallic, G = roughness), occlusion (R) and emissive (sRGB) maps."""
    # a white metal (B = 255) at roughness 1 head-on: F = 1, no diffuse: pi D V = 1/4 of E
    metal = np.zeros((4, 4, 3), np.uint8)
    metal[..., 1] = metal[..., 2] = 255
    obj = wall(metallic_factor=1.0, textures={"diffuse": WHITE, "metallic_roughness": metal})
    value = centre(renderer, lit_scene(obj, [far_light((0, 0, 1), 0.8)]))
    assert np.all(np.abs(value - 255.0 * srgb_encode(0.25 * 0.8)) <= 1.0), value
    # the occlusion map darkens the ambient term only: ambient 0.5 x ao (128 / 255), no lights
    ao = np.full((4, 4, 3), 128, np.uint8)
    obj = wall(textures={"diffuse": WHITE, "occlusion": ao})
    value = centre(renderer, lit_scene(obj, [], ambient=0.5))
    assert np.all(np.abs(value - 255.0 * srgb_encode(0.5 * 128 / 255)) <= 1.0), value
    obj = wall(textures={"diffuse": WHITE, "occlusion": ao}, occlusion_strength=0.0)
    value = centre(renderer, lit_scene(obj, [], ambient=0.5))
    assert np.all(np.abs(value - 255.0 * srgb_encode(0.5)) <= 1.0), value
    # the emissive map is sRGB colour: 128 decodes to 0.216, times the factor
    glow = np.full((4, 4, 3), 128, np.uint8)
    obj = wall(base_color_factor=(0, 0, 0, 1), emissive_factor=(1.0, 0.5, 0.0),
               textures={"diffuse": WHITE, "emissive": glow})
    value = centre(renderer, lit_scene(obj, []))
    expected = 255.0 * srgb_encode(srgb_decode(128 / 255) * np.array([1.0, 0.5, 0.0]))
    assert np.all(np.abs(value - expected) <= 1.0), (value, expected)


def test_shading_is_chosen_per_scene_and_object(tmp_path):
    from bumptool.errors import InputError
    from bumptool.render.commands import RenderRequest, build_scene
    from bumptool.render.registry import default_registry
    from bumptool.render.scene_reader import load_scene

    path = tmp_path / "scene.toml"
    path.write_text('shading = "pbr"\n[[objects]]\nmesh = "plane"\n[[objects]]\nmesh = "sphere"\n'
                    'shading = "blinn_phong"\nmetallic_factor = 1.0\nroughness_factor = 0.2\n'
                    'emissive_factor = [0.1, 0.2, 0.3]\nbase_color_factor = [0.5, 0.4, 0.3, 1.0]\n')
    scene = load_scene(path)
    plane, sphere = scene.objects
    assert [scene.shading_of(o) for o in scene.objects] == ["pbr", "blinn_phong"]
    assert (sphere.metallic_factor, sphere.roughness_factor) == (1.0, 0.2)
    assert sphere.emissive_factor == (0.1, 0.2, 0.3) and sphere.base_color_factor == (0.5, 0.4, 0.3, 1.0)
    scene, _ = build_scene(RenderRequest(source=path, shading="blinn_phong"), default_registry())
    assert [scene.shading_of(o) for o in scene.objects] == ["blinn_phong", "blinn_phong"]
    path.write_text('shading = "cook-torrance"\n[[objects]]\nmesh = "plane"\n')
    with pytest.raises(InputError, match=r"shading: must be one of 'blinn_phong', 'pbr'"):
        load_scene(path)
    path.write_text('[[objects]]\nmesh = "plane"\nroughness_factor = 1.5\n')
    with pytest.raises(InputError, match=r"objects\[0\]\.roughness_factor: must lie in \[0, 1\]"):
        load_scene(path)


def test_render_shading_option(tmp_path):
    """--shading pbr on `render`; a wrong name is one line and exit code 2."""
    out = tmp_path / "pbr.png"
    run = run_bumptool(["render", "--technique", "basic", "--shading", "pbr", "--size", "96x64", "--out", str(out),
                        "--json"])
    assert run.returncode == 0, run.stderr
    assert out.stat().st_size > 0
    import json

    assert {o["shading"] for o in json.loads(run.stdout)["objects"]} == {"pbr"}
    run = run_bumptool(["render", "--shading", "phong", "--json"])
    assert run.returncode == 2
    assert run.stderr.strip().splitlines()[-1].endswith("--shading: unknown lighting model 'phong' (known: blinn_phong, pbr)")


def test_a_third_party_technique_shades_under_either_model():
    """The fixture plugin 'toon' (tests/data/plugins) calls shade_world like the built-ins: a
    metal (no diffuse lobe under PBR) comes out far darker under pbr than under Blinn-Phong."""
    from pathlib import Path

    from bumptool.testing import render_technique, use_plugin

    toon = Path(__file__).parent / "data" / "plugins" / "bumptool_fixture_toon"
    means = {}
    with use_plugin(toon):
        for shading in ("blinn_phong", "pbr"):
            obj = SceneObject(name="ball", mesh="sphere", textures={"diffuse": WHITE}, technique="toon",
                              shading=shading, metallic_factor=1.0, roughness_factor=0.3)
            scene = lit_scene(obj, [far_light((0.3, 0.4, 1.0), 1.0)], ambient=0.1)
            image = render_technique("toon", scene, size=(96, 96))
            means[shading] = float(image.mean())
    assert means["pbr"] < 0.6 * means["blinn_phong"], means
