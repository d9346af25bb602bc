"""displacement: hardware tessellation (patches of 3) displaced by the height map (built-in plugin)."""

from __future__ import annotations

import math

from bumptool import hookimpl
from bumptool.render.technique import Param, Technique
from bumptool.resources import shaders_dir

MAX_LEVEL = 64  # GL's guaranteed minimum of GL_MAX_TESS_GEN_LEVEL
LOD_MODES = ("screen", "distance")


def tess_triangles(level: int) -> int:
    """Triangles one triangle becomes with every level = ``level`` (an integer: whole segments)."""
    n = max(int(level), 1)
    return (3 * n * n) // 2 if n % 2 == 0 else (3 * n * n - 1) // 2


def level_range(faces: int, min_triangles: float, max_triangles: float, max_level: int = MAX_LEVEL) -> tuple[int, int]:
    """(level_min, level_max), both odd (fractional odd spacing), keeping ``faces`` faces
    within the budget (as levels.glsl does)."""
    faces = max(int(faces), 1)
    top = max_level if max_level % 2 else max_level - 1
    lo = math.ceil(math.sqrt((min_triangles / faces + 0.5) / 1.5) - 1e-4)
    hi = math.floor(math.sqrt((max_triangles / faces + 0.5) / 1.5) + 1e-4)
    lo = min(max(lo if lo % 2 else lo + 1, 1), top)
    hi = min(max(hi if hi % 2 else hi - 1, 1), top)
    return lo, max(hi, lo)


def max_patch_vertices(params, face_count) -> int:
    """Vertices one patch tessellates into at most: every level at level_max (odd, so fractional
    odd spacing covers an edge with at most level_max segments), (n + 1)(n + 2) / 2."""
    _, hi = level_range(face_count, params["min_triangles"], params["max_triangles"])
    return (hi + 1) * (hi + 2) // 2


def describe(params, face_count):
    lo, hi = level_range(face_count, params["min_triangles"], params["max_triangles"])
    mode = params["lod_mode"]
    return {
        "lod": f"{mode}" + (f" ({params['target_edge_px']:g} px edges)" if mode == "screen" else ""),
        "tess levels": f"{lo}-{hi}",
        "triangles": f"{face_count * tess_triangles(lo)}-{face_count * tess_triangles(hi)}"
        + (" before culling" if params["cull_patches"] else ""),
    }


@hookimpl
def register_techniques(register):
    register(
        Technique(
            name="displacement",
            label="Displacement (tessellation)",
            description=(
                "Hardware tessellation of 3-vertex patches; each edge's level from its projected "
                "length in pixels (or, in distance mode, the camera distance), per edge so "
                "neighbours agree (crack-free), fractional odd spacing (no popping), clamped to "
                "the range a triangle budget allows for the face count; patches off screen or "
                "facing away are dropped; vertices moved along the normal onto "
                "the object's relief, by (h - midlevel) x depth; normals recomputed with Blinn's "
                "method from the same relief."
            ),
            shader_dir=shaders_dir() / "techniques" / "displacement",
            vertex="displacement.vert",
            tess_control="displacement.tesc",
            tess_evaluation="displacement.tese",
            fragment="displacement.frag",
            params=(
                Param(
                    "height_scale",
                    "float",
                    None,
                    min=0.0,
                    max=0.5,
                    step=0.001,
                    label="Height scale (override)",
                    group="Relief",
                    help="Unset: the object's relief depth. Set: the relief depth in world units; "
                    "the same meaning as in parallax.",
                ),
                Param(
                    "midlevel",
                    "float",
                    None,
                    min=0.0,
                    max=1.0,
                    step=0.01,
                    label="Midlevel (override)",
                    group="Relief",
                    help="Unset: the object's midlevel. Set: the height that stays on the mesh "
                    "(0 raises the relief out, 1 carves it in).",
                ),
                Param("lod_mode", "choice", "screen", choices=LOD_MODES, label="LOD mode", group="Tessellation budget",
                      help="screen: each edge's level from its projected length over target_edge_px; "
                      "distance: the report's LOD, from lod_near (level max) to lod_far (level min)."),
                Param("target_edge_px", "float", 3.0, min=0.5, max=64.0, step=0.5, label="Target edge (px)", group="Tessellation budget",
                      help="screen mode: the projected length, in pixels, a tessellated edge aims at."),
                Param("cull_patches", "bool", True, label="Cull patches", group="Tessellation budget",
                      help="Drop patches whose displaced volume is off screen, or that face away where back "
                      "faces cannot show."),
                Param("min_triangles", "int", 5000, min=1, max=10_000_000, step=1000, label="Min triangles", group="Tessellation budget"),
                Param("max_triangles", "int", 500_000, min=1, max=10_000_000, step=1000, label="Max triangles", group="Tessellation budget"),
                Param("lod_near", "float", 2.0, min=0.0, max=1000.0, step=0.1, label="LOD near distance", group="Tessellation budget", help="distance mode: at this camera distance or closer, the maximum level."),
                Param("lod_far", "float", 20.0, min=0.0, max=1000.0, step=0.1, label="LOD far distance", group="Tessellation budget", help="distance mode: at this camera distance or farther, the minimum level."),
            ),
            needs=frozenset({"uvs", "tangents", "diffuse", "height", "welded"}),
            primitive="patches",
            patch_vertices=3,
            min_gl=410,
            order=50,
            debug_views=("tess_level",),
            describe=describe,
            max_patch_vertices=max_patch_vertices,
        )
    )
