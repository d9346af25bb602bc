"""Debug views as data: a technique declares its own views (DebugView), the host numbers them,
defines DEBUG_<NAME> for its shaders and explains them with their meaning."""

from __future__ import annotations

import types

import numpy as np
import pytest

from bumptool import DebugView, Technique, TechniqueError, hookimpl

FRAGMENT = """#version 410 core
#include "lib/fragment.glsl"
#include "lib/lights.glsl"
#include "lib/material.glsl"
#include "lib/debug.glsl"

void main() {
    vec3 n = normalize(v_normal);
    // no #ifdef: the stage compiles only if the host defines both names
    if (u_debug_view == DEBUG_HOT) { f_color = vec4(heat_map(1.0), 1.0); return; }
    if (u_debug_view == DEBUG_GREEN_UV) { f_color = vec4(0.0, 1.0, 0.0, 1.0); return; }
    f_color = surface_output(shade_world(n, n, v_world_pos, vec3(1.0)), n, v_tangent, n, v_uv);
}
"""

VIEWS = (
    DebugView("hot", "Hot", "always the top of the heat map", heat=True),
    "pom_layers",
    DebugView("green_uv", meaning="pure green where drawn"),
)


def _technique(folder, views=VIEWS) -> Technique:
    (folder / "own.frag").write_text(FRAGMENT)
    return Technique(name="own_views", label="Own views", description="", shader_dir=folder,
                     fragment="own.frag", debug_views=views)


def test_the_host_numbers_a_techniques_own_views_and_keeps_the_librarys(tmp_path):
    technique = _technique(tmp_path)
    technique.validate()
    assert technique.all_debug_views[-3:] == ("hot", "pom_layers", "green_uv")
    assert technique.debug_view_ids()["pom_layers"] == 7 and technique.debug_view_ids()["normal"] == 3
    assert technique.debug_view_defines() == {"DEBUG_HOT": 100, "DEBUG_GREEN_UV": 101}
    from bumptool.viewer.legends import legend

    assert legend("hot", technique) == ("always the top of the heat map", True)
    assert legend("green_uv", technique) == ("pure green where drawn", False)
    assert legend("pom_layers", technique)[1] and legend("pom_layers", technique)[0].startswith("parallax layers")


@pytest.mark.parametrize(
    "views, message",
    [
        ((DebugView("normal"),), "one of the library's"),
        ((DebugView("Bad name"),), "must match"),
        ((DebugView("x"), DebugView("x")), "duplicate debug view 'x'"),
        (("nosuch",), "declare a view of the technique's own with DebugView"),
    ],
)
def test_bad_debug_view_declarations_are_refused(tmp_path, views, message):
    with pytest.raises(TechniqueError, match=message):
        _technique(tmp_path, views).validate()


def test_a_techniques_own_views_draw_what_its_shader_says(tmp_path):
    from bumptool.render.renderer import Renderer
    from bumptool.render.scene import default_scene
    from bumptool.testing import headless_context, use_plugin

    technique = _technique(tmp_path)
    plugin = types.SimpleNamespace(register_techniques=hookimpl(lambda register: register(technique)))
    ctx = headless_context()
    with use_plugin(plugin, "own_views_plugin", entry_points=False) as registry:
        renderer = Renderer(ctx, registry)
        try:
            scene = default_scene()
            for obj in scene.objects:
                obj.technique = "own_views"
            images = {}
            for view in ("none", "hot", "green_uv", "normal"):
                image, stats = renderer.render_image(scene, (96, 64), debug_view=view)
                assert all(o.error is None for o in stats.objects), [o.error for o in stats.objects]
                images[view] = image.reshape(-1, 3).astype(int)
        finally:
            renderer.release()
    assert ctx.error == "GL_NO_ERROR"
    red = (images["hot"][:, 0] > 240) & (images["hot"][:, 1] < 10) & (images["hot"][:, 2] < 10)
    green = (images["green_uv"][:, 1] > 240) & (images["green_uv"][:, 0] < 10) & (images["green_uv"][:, 2] < 10)
    assert red.sum() > 300 and green.sum() > 300
    assert red.sum() == green.sum()  # the same surface pixels, each its view's colour
    assert not ((images["none"][:, 0] > 240) & (images["none"][:, 1] < 10)).sum() > 300  # lit is not red
    assert not np.array_equal(images["normal"], images["none"])  # the library's views still work
